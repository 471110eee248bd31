"""Compiled kernels of the chapter 4 planning model (numba): timing a base trajectory along
its straight segments, the FSOA expectation, the heuristic reactive rollouts, the hybrid
policy's sampled first branching event, the trajectory mutations and simulated annealing.

The planning model (sections 4.3.2 and 4.4.1, docs/planning-model.md) over the steps
u = u0+1 .. H of the horizon, the vehicle's cell at step u being c(u):

- *search*: the cells of F(c(u)) not covered before in this horizon hold the frozen unknown
  mass m(u) = sum P_u (simplification 3, no area counted twice); a target found at u is
  worth B*(u' - u) at every later step u' (it is not re-checked within the horizon: x_hat
  and the monitoring cells are frozen at planning time, simplifications 4 and 5);
- *monitoring*: a known target lambda whose x_hat lies in F(c(u)) is checked (perfect
  sensor, simplification 1): re-detected with probability B*(u - a_lambda), a_lambda the
  step of its last detection, or lost;
- a known target is worth B*(u - a_lambda) at step u, 0 once lost; B* is zero where it falls
  below the loss threshold (the loop's belief-threshold loss).

Values are sums of rewards over the steps; the planners divide by the number of steps
(the Delta T / T of the objective of section 4.2).
"""

from __future__ import annotations

import math

import numpy as np
from numba import types
from numba.typed import Dict

from ssm.planners.curve_kernels import (  # SEARCH: the kind of a search vertex
    CURVE,
    SEARCH,
    course_at,
    fly_l1,
    leg_end,
    predicts_flight,
    shortest_leg,
)
from ssm.planners.jit import kernel

# Memo keys: two independent 64-bit hashes (FNV-1a and a multiply-xorshift mix) of a sequence
# of integers; a memo hit needs both to agree.
HASH0 = (np.uint64(0xCBF29CE484222325), np.uint64(0x9E3779B97F4A7C15))
_FNV = np.uint64(0x100000001B3)
_GOLD = np.uint64(0x9E3779B97F4A7C15)
_MIX = np.uint64(0xBF58476D1CE4E5B9)
_S29 = np.uint64(29)
MEMO_SIZE = 1 << 20  # most values one memo keeps (16 MB)


@kernel
def seed(value: int) -> None:
    """Seed numba's own generator (used by the mutations and the acceptance test)."""
    np.random.seed(value)


@kernel
def _cell(x, y, h, nx, ny):
    i = math.floor(x / h)
    j = math.floor(y / h)
    i = min(max(i, 0), nx - 1)
    j = min(max(j, 0), ny - 1)
    return i, j


@kernel
def _cell_of(x, y, h, nx, ny, rc):
    """The vehicle's cell: :func:`_cell` for the agile path model (rc = 0); for the vehicle
    path model (rc > 0) the cell it is really over, which may lie outside the grid (its
    footprint then covers only the grid's cells within k of it, or none)."""
    if rc <= 0.0:
        return _cell(x, y, h, nx, ny)
    return math.floor(x / h), math.floor(y / h)


@kernel
def _advance(px, py, seg, vx, vy, n, dist):
    """Move ``dist`` metres along the polyline from (px, py) towards vertex ``seg``; the
    vehicle holds at the last vertex once it is reached."""
    while seg < n and dist > 0.0:
        dx = vx[seg] - px
        dy = vy[seg] - py
        d = math.sqrt(dx * dx + dy * dy)
        if d <= dist:
            dist -= d
            px = vx[seg]
            py = vy[seg]
            seg += 1
        else:
            px += dx / d * dist
            py += dy / d * dist
            dist = 0.0
    while seg < n and vx[seg] == px and vy[seg] == py:
        seg += 1  # a vertex reached exactly is passed
    return px, py, seg


@kernel
def _sweep(ci, cj, k, nx, ny, covered, pu):
    """Mark F(c) covered; return the unknown mass of the cells it newly covers."""
    mass = 0.0
    for jj in range(max(0, cj - k), min(ny, cj + k + 1)):
        for ii in range(max(0, ci - k), min(nx, ci + k + 1)):
            c = jj * nx + ii
            if not covered[c]:
                covered[c] = True
                mass += pu[c]
    return mass


@kernel
def _b(bstar, s):
    n = bstar.shape[0]
    return bstar[s] if s < n else bstar[n - 1]


@kernel
def _cum(cumb, s):
    # sum_{r < s} B*(r), extended with the table's last value
    n = cumb.shape[0] - 1
    if s <= n:
        return cumb[s]
    return cumb[n] + (s - n) * (cumb[n] - cumb[n - 1])


@kernel
def polyline_length(x0, y0, vx, vy, n):
    total = 0.0
    px, py = x0, y0
    for s in range(n):
        total += math.sqrt((vx[s] - px) ** 2 + (vy[s] - py) ** 2)
        px, py = vx[s], vy[s]
    return total


@kernel
def build_path(idx, n, cand_x, cand_y, cand_kind, alive, x0, y0, need, out_x, out_y, out_kind,
               out_cand, cap=-1):
    """Vertices of the candidate sequence ``idx[:n]``, extended by the *complement* rule when
    shorter than ``need`` metres: a polyline through its own monitoring vertices (of targets
    still known), in their order, repeated (section 4.3.3.4, 2c). Returns the vertex count."""
    cap = out_x.shape[0] if cap < 0 else min(cap, out_x.shape[0])
    m = 0
    for s in range(min(n, cap)):
        c = idx[s]
        out_x[m] = cand_x[c]
        out_y[m] = cand_y[c]
        out_kind[m] = cand_kind[c]
        out_cand[m] = c
        m += 1
    length = polyline_length(x0, y0, out_x, out_y, m)
    if length >= need:
        return m
    n_mon = 0
    for s in range(m):
        if out_kind[s] >= 0 and alive[out_kind[s]]:
            n_mon += 1
    if n_mon == 0:
        return m
    px = out_x[m - 1] if m > 0 else x0
    py = out_y[m - 1] if m > 0 else y0
    base = m
    progressed = True
    while length < need and m < cap and progressed:
        progressed = False
        for s in range(base):
            if length >= need or m >= cap:
                break
            if out_kind[s] < 0 or not alive[out_kind[s]]:
                continue
            d = math.sqrt((out_x[s] - px) ** 2 + (out_y[s] - py) ** 2)
            if d == 0.0:
                continue
            out_x[m] = out_x[s]
            out_y[m] = out_y[s]
            out_kind[m] = out_kind[s]
            out_cand[m] = out_cand[s]
            length += d
            px, py = out_x[s], out_y[s]
            m += 1
            progressed = True
    return m


@kernel
def nearest_tour(cand_x, cand_y, allowed, x0, y0, need, cap, th0=0.0, r=0.0, rho=0.0):
    """Nearest allowed candidate next, each once, until the path is ``need`` metres long;
    with a turning radius ``r`` > 0 nearest by the turning vehicle's shortest way from the
    pose (x0, y0, th0) (a cell behind the vehicle is a U-turn away, not a few metres)."""
    out = np.empty(cap, dtype=np.int64)
    left = allowed.copy()
    px, py, th = x0, y0, th0
    length = 0.0
    m = 0
    while length < need and m < cap:
        best, best_d = -1, np.inf
        b_run, b_side, b_turn, b_str = 0.0, 1.0, 0.0, 0.0
        for c in range(cand_x.shape[0]):
            if left[c]:
                if r > 0.0:
                    d, run, side, turn, straight = shortest_leg(px, py, th, r, cand_x[c],
                                                                cand_y[c], rho)
                else:
                    d = math.sqrt((cand_x[c] - px) ** 2 + (cand_y[c] - py) ** 2)
                    run, side, turn, straight = 0.0, 1.0, 0.0, 0.0
                if d < best_d:
                    best, best_d = c, d
                    b_run, b_side, b_turn, b_str = run, side, turn, straight
        if best < 0:
            break
        out[m] = best
        m += 1
        left[best] = False
        length += best_d
        if r > 0.0:
            px, py, th = leg_end(px, py, th, r, b_run, b_side, b_turn, b_str)
        else:
            px, py = cand_x[best], cand_y[best]
    if m == 0:
        out[0] = 0
        m = 1
    return out[:m]


@kernel
def fsoa_sum_joint(x0, y0, vx, vy, start, n, u0, H, step, h, nx, ny, k, pu, covered0, bstar,
                   cumb, ti, tj, anchor0, q0, found_t, n_found, rc=0.0):
    """Expected sum of rewards over steps u0+1..H of the joint FSOA in which agent a flies
    the polyline from (x0[a], y0[a]) through ``v[a, start[a]:n[a]]`` (Algorithm 2, and the
    joint fixed paths of section 6.2.2; exact under the planning model). Agents share the
    covered cells and a target is checked once per step however many agents cover it, so no
    reward is counted twice (assumption 6).

    ``q0`` is the probability that each known target is still known at u0, ``anchor0`` the
    step of its last detection; ``found_t`` the steps at which targets were found earlier in
    this horizon (worth B*(u - t) each, never re-checked)."""
    m = x0.shape[0]
    covered = covered0.copy()
    anchor = anchor0.copy()
    q = q0.copy()
    n_known = ti.shape[0]
    total = 0.0
    for f in range(n_found):
        total += _cum(cumb, H - found_t[f] + 1) - _cum(cumb, u0 - found_t[f] + 1)
    px = x0.copy()
    py = y0.copy()
    seg = start.copy()
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    for u in range(u0 + 1, H + 1):
        for a in range(m):
            px[a], py[a], seg[a] = _advance(px[a], py[a], seg[a], vx[a], vy[a], n[a], step)
            ci[a], cj[a] = _cell_of(px[a], py[a], h, nx, ny, rc)
            mass = _sweep(ci[a], cj[a], k, nx, ny, covered, pu)
            total += mass * _cum(cumb, H - u + 1)
        for lam in range(n_known):
            if q[lam] == 0.0:
                continue
            b = _b(bstar, u - anchor[lam])
            if _checker(ti[lam], tj[lam], ci, cj, k) >= 0:
                q[lam] *= b
                anchor[lam] = u
                total += q[lam]
            else:
                total += q[lam] * b
    return total


@kernel
def _checker(ti, tj, ci, cj, k):
    """The first agent whose footprint covers cell (ti, tj), or -1."""
    for a in range(ci.shape[0]):
        if abs(ti - ci[a]) <= k and abs(tj - cj[a]) <= k:
            return a
    return -1


@kernel
def _known_sum(bstar, u, anchor, alive):
    r = 0.0
    for lam in range(anchor.shape[0]):
        if alive[lam]:
            r += _b(bstar, u - anchor[lam])
    return r


@kernel
def _branch_on_loss(px, py, seg, bx, by, bkind, bcand, nb, lost, alive, mon_x, mon_y,
                    mon_kind, n_mon, out_x, out_y, out_kind, out_cand):
    """Algorithm 4 on the loss of targets ``lost``: from the remaining path chi^r (vertices
    ``b[seg:nb]`` from (px, py)) build chi^rsc -- prune the lost targets' monitoring
    vertices, straighten, and complement with the original monitoring sequence of targets
    still known, truncated to the length l_c that straightening saved. Returns its count,
    or -1 when the route holds no monitoring vertex of a lost target (chi^rsc = chi^r)."""
    cap = out_x.shape[0]
    len_r = polyline_length(px, py, bx[seg:nb], by[seg:nb], nb - seg)
    m = 0
    for s in range(seg, nb):
        kd = bkind[s]
        if kd >= 0 and lost[kd]:
            continue
        if m < cap:
            out_x[m] = bx[s]
            out_y[m] = by[s]
            out_kind[m] = kd
            out_cand[m] = bcand[s]
            m += 1
    if m == nb - seg:
        return -1  # nothing to prune: chi^rsc is chi^r
    len_rs = polyline_length(px, py, out_x, out_y, m)
    lc = len_r - len_rs
    if lc <= 1e-9:
        return m
    ex = out_x[m - 1] if m > 0 else px
    ey = out_y[m - 1] if m > 0 else py
    added = 0.0
    usable = 0
    for s in range(n_mon):
        if alive[mon_kind[s]]:
            usable += 1
    if usable == 0:
        return m
    progressed = True
    while added < lc and m < cap and progressed:
        progressed = False
        for s in range(n_mon):
            if added >= lc or m >= cap:
                break
            if not alive[mon_kind[s]]:
                continue
            d = math.sqrt((mon_x[s] - ex) ** 2 + (mon_y[s] - ey) ** 2)
            if d == 0.0:
                continue
            progressed = True
            if added + d <= lc:
                out_x[m] = mon_x[s]
                out_y[m] = mon_y[s]
                out_kind[m] = mon_kind[s]
                out_cand[m] = -1
                ex, ey = mon_x[s], mon_y[s]
                added += d
            else:  # truncate P_l at length l_c: a plain point, not a monitoring vertex
                f = (lc - added) / d
                out_x[m] = ex + f * (mon_x[s] - ex)
                out_y[m] = ey + f * (mon_y[s] - ey)
                out_kind[m] = SEARCH
                out_cand[m] = -1
                added = lc
            m += 1
    return m


@kernel
def reactive_sum_joint(x0, y0, vx, vy, vkind, vcand, n, H, step, h, nx, ny, k, pu, covered0,
                       bstar, cumb, ti, tj, anchor0, alive0, uniforms, rc, cand_x, cand_y):
    """Mean over the rollouts (rows of ``uniforms``) of the sum of rewards over steps 1..H of
    the joint heuristic reactive policy: agent a flies base trajectory ``v[a, :n[a]]`` and
    reacts by Algorithm 4 to its *own* observations only (a loss it observed, or a belief
    below the threshold), the others keep their routes (Algorithms 1 and 4, eq. 4.16,
    section 6.2.3's partial open-loop feedback). One agent: the policy of chapter 4.

    Monitoring checks are sampled with the rollout's uniforms (common random numbers across
    candidate trajectories); the search term enters as its conditional expectation, which
    does not depend on the check outcomes before the next branching (docs/decisions.md).

    Rollouts whose check outcomes have agreed so far are in the same state, so they are
    flown once, as a group that splits where their outcomes part (docs/decisions.md D48).
    Each rollout's sum is still built by the same additions, and the mean adds them in
    rollout order, so the value is the per-rollout one bit for bit.

    With the vehicle path model (turning radius ``rc`` > 0) the routes are the vehicle's
    predicted flights of its waypoints (:func:`flights`), and a route re-planned on a loss is
    flown again from the vehicle's pose then (through its vertices' cells, ``cand_x``,
    ``cand_y``)."""
    m = x0.shape[0]
    n_known = ti.shape[0]
    m_roll = uniforms.shape[0]
    if m_roll == 0:
        raise ValueError("the reactive value needs at least one rollout")
    cap = max(2 * np.max(n) + 2 * H + 8, 16)  # the routes' points (``cap_c``: a branch's)
    cap_c = cap
    if rc > 0.0 and predicts_flight(rc, step):
        # a predicted flight holds its steps, the vertices it passes and those it does not,
        # and a branch's flight the steps left and the vertices of its route
        cap = np.max(n) + 3 * H + 16
        cap_c = cap + H + 16
    # each agent's original monitoring sequence (for its complement)
    mon_x = np.empty((m, cap))
    mon_y = np.empty((m, cap))
    mon_kind = np.empty((m, cap), dtype=np.int64)
    n_mon = np.zeros(m, dtype=np.int64)
    for a in range(m):
        for s in range(n[a]):
            if vkind[a, s] >= 0:
                r = n_mon[a]
                mon_x[a, r] = vx[a, s]
                mon_y[a, r] = vy[a, s]
                mon_kind[a, r] = vkind[a, s]
                n_mon[a] += 1
    tx = np.empty((m, cap))
    ty = np.empty((m, cap))
    c1x = np.empty(cap_c)
    c1y = np.empty(cap_c)
    c1k = np.empty(cap_c, dtype=np.int64)
    c1c = np.empty(cap_c, dtype=np.int64)
    r1x = np.empty(cap_c if rc > 0.0 else 1)  # the vertices of a route to fly again
    r1y = np.empty(cap_c if rc > 0.0 else 1)
    r1k = np.empty(cap_c if rc > 0.0 else 1, dtype=np.int64)
    r1c = np.empty(cap_c if rc > 0.0 else 1, dtype=np.int64)
    lost = np.zeros((m, n_known), dtype=np.bool_)
    reacts = np.zeros(m, dtype=np.bool_)
    q = np.zeros(n_known)
    no_found = np.zeros(1, dtype=np.int64)
    ci = np.empty(m, dtype=np.int64)
    cj = np.empty(m, dtype=np.int64)
    t_start = np.empty(m, dtype=np.int64)
    t_n = np.empty(m, dtype=np.int64)
    # Until an agent first re-plans, every rollout flies the base trajectories: time them,
    # sweep them and price their search term once (it does not depend on the checks).
    base_x = np.empty((H + 1, m))
    base_y = np.empty((H + 1, m))
    base_seg = np.empty((H + 1, m), dtype=np.int64)
    search_add = np.zeros(H + 1)
    first_cover = np.full(covered0.shape[0], H + 1, dtype=np.int64)
    swept = covered0.copy()
    px0 = x0.copy()
    py0 = y0.copy()
    seg0 = np.zeros(m, dtype=np.int64)
    for u in range(1, H + 1):
        for a in range(m):
            px0[a], py0[a], seg0[a] = _advance(px0[a], py0[a], seg0[a], vx[a], vy[a], n[a],
                                               step)
            ci[a], cj[a] = _cell_of(px0[a], py0[a], h, nx, ny, rc)
            base_x[u, a], base_y[u, a], base_seg[u, a] = px0[a], py0[a], seg0[a]
            for jj in range(max(0, cj[a] - k), min(ny, cj[a] + k + 1)):
                for ii in range(max(0, ci[a] - k), min(nx, ci[a] + k + 1)):
                    if not swept[jj * nx + ii]:
                        first_cover[jj * nx + ii] = u
            search_add[u] += _sweep(ci[a], cj[a], k, nx, ny, swept, pu) * _cum(cumb, H - u + 1)
    # One slot per live group of rollouts (at most one per rollout): its routes, poses,
    # belief and running sum, the step it is at and its members, members[lo:hi].
    g_x = np.empty((m_roll, m, cap))
    g_y = np.empty((m_roll, m, cap))
    g_kind = np.empty((m_roll, m, cap), dtype=np.int64)
    g_cand = np.empty((m_roll, m, cap), dtype=np.int64)
    g_nb = np.empty((m_roll, m), dtype=np.int64)
    g_px = np.empty((m_roll, m))
    g_py = np.empty((m_roll, m))
    g_seg = np.empty((m_roll, m), dtype=np.int64)
    g_cov = np.empty((m_roll, covered0.shape[0]), dtype=np.bool_)
    g_base = np.empty(m_roll, dtype=np.bool_)  # still on the base routes (g_cov unused)
    g_anchor = np.empty((m_roll, n_known), dtype=np.int64)
    g_alive = np.empty((m_roll, n_known), dtype=np.bool_)
    g_draw = np.empty(m_roll, dtype=np.int64)
    g_total = np.empty(m_roll)
    g_u = np.empty(m_roll, dtype=np.int64)
    g_moved = np.empty(m_roll, dtype=np.bool_)  # step g_u's move is done, its checks are not
    g_lo = np.empty(m_roll, dtype=np.int64)
    g_hi = np.empty(m_roll, dtype=np.int64)
    members = np.arange(m_roll)
    scratch = np.empty(m_roll, dtype=np.int64)
    bounds = np.empty(m_roll + 1, dtype=np.int64)
    check_draw = np.empty(max(n_known, 1), dtype=np.int64)
    check_b = np.empty(max(n_known, 1))
    totals = np.empty(m_roll)
    free = np.arange(1, m_roll + 1)  # free[:n_free] are free; slot 0 holds all rollouts
    n_free = m_roll - 1
    pending = np.empty(m_roll, dtype=np.int64)
    for a in range(m):
        g_nb[0, a] = n[a]
        for s in range(n[a]):
            g_x[0, a, s] = vx[a, s]
            g_y[0, a, s] = vy[a, s]
            g_kind[0, a, s] = vkind[a, s]
            g_cand[0, a, s] = vcand[a, s]
        g_px[0, a], g_py[0, a], g_seg[0, a] = x0[a], y0[a], 0
    g_base[0] = True
    g_anchor[0] = anchor0
    g_alive[0] = alive0
    g_draw[0], g_total[0], g_u[0], g_moved[0], g_lo[0], g_hi[0] = 0, 0.0, 1, False, 0, m_roll
    pending[0] = 0
    n_pending = 1
    while n_pending > 0:
        n_pending -= 1
        g = pending[n_pending]
        bx, by, bkind, bcand, nb = g_x[g], g_y[g], g_kind[g], g_cand[g], g_nb[g]
        px, py, seg = g_px[g], g_py[g], g_seg[g]
        covered, anchor, alive = g_cov[g], g_anchor[g], g_alive[g]
        on_base, draw, total, lo, hi = g_base[g], g_draw[g], g_total[g], g_lo[g], g_hi[g]
        moved = g_moved[g]
        for u in range(g_u[g], H + 1):
            if moved:  # a group split off at this step's checks
                for a in range(m):
                    ci[a], cj[a] = _cell_of(px[a], py[a], h, nx, ny, rc)
                moved = False
            else:
                if on_base:
                    for a in range(m):
                        px[a], py[a], seg[a] = base_x[u, a], base_y[u, a], base_seg[u, a]
                        ci[a], cj[a] = _cell_of(px[a], py[a], h, nx, ny, rc)
                    total += search_add[u]
                else:
                    for a in range(m):
                        px[a], py[a], seg[a] = _advance(px[a], py[a], seg[a], bx[a], by[a],
                                                        nb[a], step)
                        ci[a], cj[a] = _cell_of(px[a], py[a], h, nx, ny, rc)
                        mass = _sweep(ci[a], cj[a], k, nx, ny, covered, pu)
                        total += mass * _cum(cumb, H - u + 1)
                if hi - lo > 1:  # the group splits where its members' check outcomes part
                    n_checks = 0
                    for lam in range(n_known):
                        if not alive[lam]:
                            continue
                        b = _b(bstar, u - anchor[lam])
                        if b != 0.0 and _checker(ti[lam], tj[lam], ci, cj, k) >= 0:
                            check_draw[n_checks] = draw + n_checks
                            check_b[n_checks] = b
                            n_checks += 1
                    n_groups = _split(members, lo, hi, uniforms, check_draw, check_b,
                                      n_checks, bounds, scratch)
                    for part in range(1, n_groups):
                        n_free -= 1
                        f = free[n_free]
                        _copy_group(g, f, m, on_base, g_x, g_y, g_kind, g_cand, g_nb, g_px,
                                    g_py, g_seg, g_cov, g_anchor, g_alive)
                        g_base[f], g_draw[f], g_total[f], g_u[f] = on_base, draw, total, u
                        g_moved[f], g_lo[f], g_hi[f] = True, bounds[part], bounds[part + 1]
                        pending[n_pending] = f
                        n_pending += 1
                    hi = bounds[1]
            roll = members[lo]  # every member has this rollout's outcomes so far
            for a in range(m):
                reacts[a] = False
            for lam in range(n_known):
                for a in range(m):
                    lost[a, lam] = False
                if not alive[lam]:
                    continue
                b = _b(bstar, u - anchor[lam])
                if b == 0.0:  # belief below the threshold: every agent learns of it
                    alive[lam] = False
                    for a in range(m):
                        lost[a, lam] = True
                        reacts[a] = True
                    continue
                who = _checker(ti[lam], tj[lam], ci, cj, k)
                if who >= 0:
                    if uniforms[roll, draw] < b:
                        anchor[lam] = u
                    else:  # every agent whose footprint covers x_hat observed the loss
                        alive[lam] = False
                        for a in range(who, m):
                            if abs(ti[lam] - ci[a]) <= k and abs(tj[lam] - cj[a]) <= k:
                                lost[a, lam] = True
                                reacts[a] = True
                    draw += 1
            total += _known_sum(bstar, u, anchor, alive)
            if u >= H:
                continue
            for a in range(m):
                if not reacts[a]:
                    continue
                if on_base:  # leave the shared base: the covered cells as of step u
                    for c in range(covered.shape[0]):
                        covered[c] = covered0[c] or first_cover[c] <= u
                    on_base = False
                m1 = _branch_on_loss(px[a], py[a], seg[a], bx[a], by[a], bkind[a], bcand[a],
                                     nb[a], lost[a], alive, mon_x[a], mon_y[a], mon_kind[a],
                                     n_mon[a], c1x, c1y, c1k, c1c)
                if m1 < 0:  # eq. 4.9 between equal routes: keep chi^r
                    continue
                if rc > 0.0:
                    m1 = _reflight(px[a], py[a], course_at(px[a], py[a], seg[a], bx[a], by[a],
                                                            nb[a], 0.0),
                                   rc, step, H - u, c1x, c1y, c1k, c1c, m1, r1x, r1y, r1k, r1c,
                                   cand_x, cand_y, ti, tj, h)
                m1 = min(m1, cap)  # past the horizon: the tail of unreached vertices
                for lam in range(n_known):
                    q[lam] = 1.0 if alive[lam] else 0.0
                v_r = fsoa_sum_joint(px, py, bx, by, seg, nb, u, H, step, h, nx, ny, k, pu,
                                     covered, bstar, cumb, ti, tj, anchor, q, no_found, 0, rc)
                for b2 in range(m):  # the same joint state with agent a on chi^rsc
                    t_start[b2] = seg[b2]
                    t_n[b2] = nb[b2]
                    for s in range(seg[b2], nb[b2]):
                        tx[b2, s] = bx[b2, s]
                        ty[b2, s] = by[b2, s]
                for s in range(m1):
                    tx[a, s] = c1x[s]
                    ty[a, s] = c1y[s]
                t_start[a] = 0
                t_n[a] = m1
                v_s = fsoa_sum_joint(px, py, tx, ty, t_start, t_n, u, H, step, h, nx, ny, k,
                                     pu, covered, bstar, cumb, ti, tj, anchor, q, no_found, 0,
                                     rc)
                if v_s > v_r:  # eq. 4.9
                    for s in range(m1):
                        bx[a, s] = c1x[s]
                        by[a, s] = c1y[s]
                        bkind[a, s] = c1k[s]
                        bcand[a, s] = c1c[s]
                    nb[a] = m1
                else:
                    w = 0
                    for s in range(seg[a], nb[a]):
                        bx[a, w] = bx[a, s]
                        by[a, w] = by[a, s]
                        bkind[a, w] = bkind[a, s]
                        bcand[a, w] = bcand[a, s]
                        w += 1
                    nb[a] = w
                seg[a] = 0
        for i in range(lo, hi):
            totals[members[i]] = total
        free[n_free] = g
        n_free += 1
    grand = 0.0
    for roll in range(m_roll):
        grand += totals[roll]
    return grand / m_roll


@kernel
def _split(members, lo, hi, uniforms, check_draw, check_b, n_checks, bounds, scratch):
    """Reorder ``members[lo:hi]`` into runs of equal outcomes of this step's checks (check
    c passes for rollout r when ``uniforms[r, check_draw[c]] < check_b[c]``); the runs are
    ``members[bounds[i]:bounds[i + 1]]``. Returns their count."""
    bounds[0], bounds[1] = lo, hi
    n_runs = 1
    for c in range(n_checks):
        d, b = check_draw[c], check_b[c]
        run = 0
        while run < n_runs:
            s0, s1 = bounds[run], bounds[run + 1]
            w = s0
            for i in range(s0, s1):  # passes first, in order, then failures
                if uniforms[members[i], d] < b:
                    scratch[w] = members[i]
                    w += 1
            cut = w
            for i in range(s0, s1):
                if not uniforms[members[i], d] < b:
                    scratch[w] = members[i]
                    w += 1
            if s0 < cut < s1:
                for i in range(s0, s1):
                    members[i] = scratch[i]
                for r in range(n_runs, run, -1):
                    bounds[r + 1] = bounds[r]
                bounds[run + 1] = cut
                n_runs += 1
                run += 1
            run += 1
    return n_runs


@kernel
def _copy_group(g, f, m, on_base, g_x, g_y, g_kind, g_cand, g_nb, g_px, g_py, g_seg, g_cov,
                g_anchor, g_alive):
    """Slot f becomes a copy of slot g's routes, poses and belief."""
    for a in range(m):
        nb = g_nb[g, a]
        g_nb[f, a] = nb
        g_x[f, a, :nb] = g_x[g, a, :nb]
        g_y[f, a, :nb] = g_y[g, a, :nb]
        g_kind[f, a, :nb] = g_kind[g, a, :nb]
        g_cand[f, a, :nb] = g_cand[g, a, :nb]
        g_px[f, a], g_py[f, a], g_seg[f, a] = g_px[g, a], g_py[g, a], g_seg[g, a]
    if not on_base:
        g_cov[f] = g_cov[g]
    g_anchor[f] = g_anchor[g]
    g_alive[f] = g_alive[g]


@kernel
def first_event(x0, y0, vx, vy, n, u0, H, step, h, nx, ny, k, pu, covered, bstar, ti, tj,
                anchor, alive, found_t, n_found, uniforms, rc=0.0):
    """Fly ``v[:n]`` from step u0 until the first branching event (hybrid policy, eq. 4.14):
    a detection (probability min(m(u), 1)), a re-detection or a loss, all outcomes of that
    step included. ``covered``, ``anchor``, ``alive`` and ``found_t`` are updated in place to
    the branching state. Returns (t_x, sum of rewards over u0+1..t_x, x, y, next vertex,
    n_found); t_x = H when nothing happens."""
    n_known = ti.shape[0]
    px, py, seg = x0, y0, 0
    total = 0.0
    draw = 0
    for u in range(u0 + 1, H + 1):
        px, py, seg = _advance(px, py, seg, vx, vy, n, step)
        ci, cj = _cell_of(px, py, h, nx, ny, rc)
        mass = _sweep(ci, cj, k, nx, ny, covered, pu)
        event = False
        if mass > 0.0:
            if uniforms[draw] < mass:
                found_t[n_found] = u
                n_found += 1
                event = True
            draw += 1
        for lam in range(n_known):
            if not alive[lam]:
                continue
            b = _b(bstar, u - anchor[lam])
            if b == 0.0:
                alive[lam] = False
                event = True
            elif abs(ti[lam] - ci) <= k and abs(tj[lam] - cj) <= k:
                if uniforms[draw] < b:
                    anchor[lam] = u
                else:
                    alive[lam] = False
                event = True
                draw += 1
        total += _known_sum(bstar, u, anchor, alive)
        for f in range(n_found):
            total += _b(bstar, u - found_t[f])
        if event:
            return u, total, px, py, seg, n_found
    return H, total, px, py, seg, n_found


@kernel
def mutate(seq, n, cap, n_cand):
    """One mutation of section 4.4.2 on ``seq[:n]`` in place: add, prune, swap (two vertices,
    or one with a new candidate) or null, chosen uniformly. Returns the new length."""
    kind = np.random.randint(4)
    if kind == 0 and n < cap:
        pos = np.random.randint(n + 1)
        for s in range(n, pos, -1):
            seq[s] = seq[s - 1]
        seq[pos] = np.random.randint(n_cand)
        return n + 1
    if kind == 1 and n > 1:
        pos = np.random.randint(n)
        for s in range(pos, n - 1):
            seq[s] = seq[s + 1]
        return n - 1
    if kind == 2 and n >= 1:
        if n >= 2 and np.random.random() < 0.5:
            a = np.random.randint(n)
            b = np.random.randint(n)
            seq[a], seq[b] = seq[b], seq[a]
        else:
            seq[np.random.randint(n)] = np.random.randint(n_cand)
    return n


@kernel
def mutate_joint(seqs, n, cap, n_cand):
    """One mutation of a joint plan in place (section 6.2.4): with several agents, a
    *segment swap* (the tails of two agents' sequences exchanged, Fig. 6.1) one time in
    five, else a mutation of section 4.4.2 on one agent's sequence; one agent: exactly
    :func:`mutate`."""
    m = n.shape[0]
    if m == 1:
        n[0] = mutate(seqs[0], n[0], cap, n_cand)
        return
    if np.random.random() < 0.2:
        a = np.random.randint(m)
        b = np.random.randint(m - 1)
        if b >= a:
            b += 1
        i = np.random.randint(n[a] + 1)
        j = np.random.randint(n[b] + 1)
        la, lb = i + n[b] - j, j + n[a] - i
        if 1 <= la <= cap and 1 <= lb <= cap:
            tail_a = seqs[a, i:n[a]].copy()
            tail_b = seqs[b, j:n[b]].copy()
            seqs[a, i:la] = tail_b
            seqs[b, j:lb] = tail_a
            n[a], n[b] = la, lb
        return
    a = np.random.randint(m)
    n[a] = mutate(seqs[a], n[a], cap, n_cand)


@kernel
def evaluate_joint(mode, seqs, n, cand_x, cand_y, cand_kind, x0, y0, u0, H, step, h, nx, ny,
                   k, pu, covered, bstar, cumb, ti, tj, anchor, alive, found_t, n_found,
                   uniforms, th0, rc):
    """Objective of a joint plan (agent a's candidate sequence ``seqs[a, :n[a]]``): mode 0
    the FSOA value (Algorithm 2), mode 1 the heuristic reactive value (eq. 4.16); per step
    (divided by H - u0). ``rc`` > 0: each agent's route is valued on its predicted flight at
    turning radius ``rc`` from its course ``th0[a]`` (the vehicle path model, :func:`flights`)."""
    if mode == 1 and (u0 != 0 or n_found != 0):
        raise ValueError("the reactive value is defined from the planning state at t_i only")
    m = n.shape[0]
    cap = 2 * np.max(n) + 2 * H + 8
    vx = np.empty((m, cap))
    vy = np.empty((m, cap))
    vk = np.empty((m, cap), dtype=np.int64)
    vc = np.empty((m, cap), dtype=np.int64)
    nv = np.empty(m, dtype=np.int64)
    need = (H - u0) * step
    for a in range(m):  # each agent's path as :meth:`PlanModel.vertices` builds it alone
        nv[a] = build_path(seqs[a], n[a], cand_x, cand_y, cand_kind, alive, x0[a], y0[a], need,
                           vx[a], vy[a], vk[a], vc[a], 2 * n[a] + 2 * H + 8)
    if rc > 0.0:
        vx, vy, vk, vc = flights(x0, y0, th0, rc, step, H - u0, vx, vy, vk, vc, nv)
    if mode == 0:
        q = np.zeros(ti.shape[0])
        for lam in range(ti.shape[0]):
            q[lam] = 1.0 if alive[lam] else 0.0
        s = fsoa_sum_joint(x0, y0, vx, vy, np.zeros(m, dtype=np.int64), nv, u0, H, step, h,
                           nx, ny, k, pu, covered, bstar, cumb, ti, tj, anchor, q, found_t,
                           n_found, rc)
    else:
        s = reactive_sum_joint(x0, y0, vx, vy, vk, vc, nv, H, step, h, nx, ny, k, pu, covered,
                               bstar, cumb, ti, tj, anchor, alive, uniforms, rc, cand_x,
                               cand_y)
    return s / (H - u0)


@kernel
def flights(x0, y0, th0, rc, step, steps, vx, vy, vk, vc, nv):
    """Every agent's route ``v[a, :nv[a]]`` (its waypoints) as the vehicle path model values
    it (docs/decisions.md D66): where the guidance matters (:func:`predicts_flight`) the
    flight the vehicle's guidance makes of the waypoints over ``steps`` steps (``nv`` is
    updated to the point counts); else the waypoints (a vehicle that turns within a step
    flies the polyline, as the agile model)."""
    if steps <= 0 or not predicts_flight(rc, step):
        return vx, vy, vk, vc
    m = nv.shape[0]
    cap_f = steps + np.max(nv) + 8  # the steps, then every vertex once
    fx = np.empty((m, cap_f))
    fy = np.empty((m, cap_f))
    fk = np.empty((m, cap_f), dtype=np.int64)
    fc = np.empty((m, cap_f), dtype=np.int64)
    for a in range(m):
        nv[a] = fly_l1(x0[a], y0[a], th0[a], rc, step, steps, vx[a], vy[a], vk[a], vc[a], nv[a],
                       fx[a], fy[a], fk[a], fc[a], cap_f)
    return fx, fy, fk, fc


@kernel
def _reflight(px, py, th, rc, step, steps, bx, by, bk, bc, nb, tx, ty, tk, tc, cand_x, cand_y,
              ti, tj, h):
    """Route ``b[:nb]`` in place as the vehicle path model flies it from pose (px, py, th)
    for ``steps`` steps (as :func:`flights`) through its planned vertices, aimed at their
    cells' centres again (a monitoring vertex's x_hat, a search vertex's candidate; the
    points an earlier flight added are dropped); ``t`` is scratch. Returns the new count."""
    w = 0
    for s in range(nb):
        if bc[s] == CURVE:
            continue
        tx[w], ty[w], tk[w], tc[w] = bx[s], by[s], bk[s], bc[s]
        if bk[s] >= 0:
            tx[w], ty[w] = (ti[bk[s]] + 0.5) * h, (tj[bk[s]] + 0.5) * h
        elif bc[s] >= 0:
            tx[w], ty[w] = cand_x[bc[s]], cand_y[bc[s]]
        w += 1
    if not predicts_flight(rc, step):
        for s in range(w):
            bx[s], by[s], bk[s], bc[s] = tx[s], ty[s], tk[s], tc[s]
        return w
    return fly_l1(px, py, th, rc, step, steps, tx, ty, tk, tc, w, bx, by, bk, bc, bx.shape[0])


@kernel
def anneal_joint(mode, seqs0, n0, cap, iterations, t_start, t_end, k_b, cand_x, cand_y,
                 cand_kind, x0, y0, u0, H, step, h, nx, ny, k, pu, covered, bstar, cumb, ti,
                 tj, anchor, alive, found_t, n_found, uniforms, th0, rc):
    """Simulated annealing over joint plans (Algorithm 5 with the joint mutation of section
    6.2.4) with a geometric temperature schedule from ``t_start`` to ``t_end``; returns the
    best joint plan seen, its lengths and its value (never worse than ``seqs0``)."""
    m = n0.shape[0]
    n_cand = cand_x.shape[0]
    cur = np.empty((m, cap), dtype=np.int64)
    n_cur = n0.copy()
    copy_plan(cur, n_cur, seqs0, n0)
    v_cur = evaluate_joint(mode, cur, n_cur, cand_x, cand_y, cand_kind, x0, y0, u0, H, step, h,
                           nx, ny, k, pu, covered, bstar, cumb, ti, tj, anchor, alive, found_t,
                           n_found, uniforms, th0, rc)
    best = cur.copy()
    n_best = n_cur.copy()
    v_best = v_cur
    trial = np.empty((m, cap), dtype=np.int64)
    n_trial = np.empty(m, dtype=np.int64)
    memo = new_memo(iterations + 1)  # the value is deterministic (common random numbers)
    store(memo, plan_key(cur, n_cur), v_cur)
    for it in range(iterations):
        copy_plan(trial, n_trial, cur, n_cur)
        mutate_joint(trial, n_trial, cap, n_cand)
        key = plan_key(trial, n_trial)
        v, found = recall(memo, key)
        if not found:
            v = evaluate_joint(mode, trial, n_trial, cand_x, cand_y, cand_kind, x0, y0, u0, H,
                               step, h, nx, ny, k, pu, covered, bstar, cumb, ti, tj, anchor,
                               alive, found_t, n_found, uniforms, th0, rc)
            store(memo, key, v)
        if accept(v, v_cur, k_b, temperature(t_start, t_end, it, iterations)):
            copy_plan(cur, n_cur, trial, n_trial)
            v_cur = v
            if v > v_best:
                copy_plan(best, n_best, trial, n_trial)
                v_best = v
    return best, n_best, v_best


@kernel
def mix(a, b, value):
    """The memo key ``(a, b)`` extended by one integer."""
    v = np.uint64(value)
    a = (a ^ v) * _FNV
    b = (b ^ (v + _GOLD)) * _MIX
    return a, b ^ (b >> _S29)


@kernel
def plan_key(seqs, n):
    """The memo key of a whole joint plan ``seqs[a, :n[a]]``."""
    a, b = HASH0
    for g in range(n.shape[0]):
        for s in range(n[g]):
            a, b = mix(a, b, seqs[g, s] + 1)
        a, b = mix(a, b, 0)
    return a, b


@kernel
def new_memo(size):
    """An empty memo of values by key, holding at most ``min(size, MEMO_SIZE)``."""
    size = min(size, MEMO_SIZE)
    return (Dict.empty(key_type=types.uint64, value_type=types.int64),
            np.empty(size, dtype=np.uint64), np.empty(size))


@kernel
def slot_of(memo, key):
    """The slot of ``key`` in the memo, or -1."""
    index, second = memo[0], memo[1]
    a, b = key
    slot = index[a] if a in index else -1  # noqa: SIM401 -- get() is Optional in numba
    return slot if slot >= 0 and second[slot] == b else -1


@kernel
def recall(memo, key):
    """(value, True) if ``key`` is in the memo, else (0.0, False)."""
    slot = slot_of(memo, key)
    if slot >= 0:
        return memo[2][slot], True
    return 0.0, False


@kernel
def store(memo, key, v):
    """Keep v under ``key`` unless its first hash is taken (by a different second one: then
    nothing is kept) or the memo is full; returns its slot (-1: not kept)."""
    index, second, values = memo[0], memo[1], memo[2]
    a, b = key
    if a in index or len(index) >= second.shape[0]:
        return -1
    slot = len(index)
    index[a] = slot
    second[slot] = b
    values[slot] = v
    return slot


@kernel
def copy_plan(dst, n_dst, src, n_src):
    """Copy the joint plan ``src[a, :n_src[a]]`` into ``dst`` and ``n_dst``."""
    for a in range(n_src.shape[0]):
        dst[a, :n_src[a]] = src[a, :n_src[a]]
        n_dst[a] = n_src[a]


@kernel
def temperature(t_start, t_end, it, iterations):
    """The geometric schedule of Algorithm 5: t_start at the first iteration, t_end at the
    last (the one schedule of every annealing loop)."""
    return t_start * (t_end / t_start) ** (it / max(iterations - 1, 1))


@kernel
def uniform():
    """One draw from numba's generator (seeded by :func:`seed`), in [0, 1)."""
    return np.random.random()


@kernel
def accept(v, v_cur, k_b, temp):
    """Algorithm 5's acceptance test (maximising): always uphill, else with probability
    exp(-(v_cur - v) / (k_B T))."""
    return v >= v_cur or downhill_accepted(v, v_cur, k_b * temp, uniform())


@kernel
def downhill_accepted(v, v_cur, kt, u):
    """Algorithm 5's test of a downhill value v against v_cur at k_B T = ``kt``, given its
    uniform ``u`` (drawn only for a downhill candidate): u <= exp(-(v_cur - v) / kt). The
    one acceptance formula of every annealing loop (compiled, evasive, Python)."""
    return u <= math.exp(-(v_cur - v) / kt)


@kernel
def evaluate(mode, seq, n, cand_x, cand_y, cand_kind, x0, y0, u0, H, step, h, nx, ny, k,
             pu, covered, bstar, cumb, ti, tj, anchor, alive, found_t, n_found, uniforms,
             th0=0.0, rc=0.0):
    """:func:`evaluate_joint` for one agent's sequence ``seq[:n]`` from (x0, y0) on course
    ``th0``."""
    seqs = np.empty((1, max(n, 1)), dtype=np.int64)
    seqs[0, :n] = seq[:n]
    return evaluate_joint(mode, seqs, np.array([n]), cand_x, cand_y, cand_kind, np.array([x0]),
                          np.array([y0]), u0, H, step, h, nx, ny, k, pu, covered, bstar, cumb,
                          ti, tj, anchor, alive, found_t, n_found, uniforms, np.array([th0]),
                          rc)


@kernel
def anneal(mode, seq0, n0, cap, iterations, t_start, t_end, k_b, cand_x, cand_y, cand_kind,
           x0, y0, u0, H, step, h, nx, ny, k, pu, covered, bstar, cumb, ti, tj, anchor, alive,
           found_t, n_found, uniforms, th0=0.0, rc=0.0):
    """:func:`anneal_joint` for one agent (Algorithm 5); returns (sequence, length, value)."""
    seqs = np.empty((1, cap), dtype=np.int64)
    seqs[0, :n0] = seq0[:n0]
    best, n_best, v = anneal_joint(mode, seqs, np.array([n0]), cap, iterations, t_start, t_end,
                                   k_b, cand_x, cand_y, cand_kind, np.array([x0]),
                                   np.array([y0]), u0, H, step, h, nx, ny, k, pu, covered,
                                   bstar, cumb, ti, tj, anchor, alive, found_t, n_found,
                                   uniforms, np.array([th0]), rc)
    return best[0], n_best[0], v
