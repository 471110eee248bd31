"""Compiled kernels of the dynamic guaranteed search (section 5.5, and its joint form of
section 6.3): eq. 5.2's deterministic occupancy evolution along a candidate path, its value
and simulated annealing over it (numba).

The occupancy maps are held as rows of 64-bit words, ``rows[lam, j, q]`` bit ``b`` being cell
``(i, j)`` with ``i = 64 q + b`` (cells ``c = j nx + i`` as in :mod:`ssm.grid`). A footprint
Delta, the (2k+1)^2 block of :meth:`ssm.grid.Grid.footprint`, touches 2k+1 rows and a spread
(eq. 3.10) is a shift-and-or of every row, so a step costs a few word operations per target,
against whole-map operations in :class:`ssm.occupancy.PackedLayout` (which the evader and the
fixed pattern keep using; the tests hold both to the set-based computation).

The pursuers' footprint centres per step are centre codes (:meth:`ssm.grid.Grid.sensing_centres`):
a cell inside the grid, a negative code outside it, where a vehicle of the vehicle path
model (rc > 0, docs/decisions.md D63-D66) senses only the cells its footprint overlaps.
"""

from __future__ import annotations

import math

import numpy as np

from ssm.planners import kernels
from ssm.planners.curve_kernels import CURVE, SEARCH, fly_l1, predicts_flight
from ssm.planners.jit import kernel

_ONE = np.uint64(1)
_ZERO = np.uint64(0)
_ALL = np.uint64(0xFFFFFFFFFFFFFFFF)
_M1 = np.uint64(0x5555555555555555)
_M2 = np.uint64(0x3333333333333333)
_M4 = np.uint64(0x0F0F0F0F0F0F0F0F)
_H01 = np.uint64(0x0101010101010101)
_S2 = np.uint64(2)
_S4 = np.uint64(4)
_S56 = np.uint64(56)
_S63 = np.uint64(63)


def pack_rows(maps: np.ndarray, nx: int, ny: int) -> np.ndarray:
    """Boolean maps (n_targets, nx * ny) as row words (n_targets, ny, ceil(nx / 64))."""
    maps = np.asarray(maps, dtype=bool)
    n = maps.shape[0]
    nw = (nx + 63) // 64
    padded = np.zeros((n, ny, nw * 64), dtype=bool)
    padded[:, :, :nx] = maps.reshape(n, ny, nx)
    words = np.packbits(padded, axis=2, bitorder="little").view("<u8")
    return np.ascontiguousarray(words.astype(np.uint64))


@kernel
def _popcount(x):
    x = x - ((x >> _ONE) & _M1)
    x = (x & _M2) + ((x >> _S2) & _M2)
    x = (x + (x >> _S4)) & _M4
    return np.int64((x * _H01) >> _S56)


@kernel
def _span(lo, hi, q):
    """The bits of columns lo..hi (inclusive) that fall in word q."""
    a = max(lo - 64 * q, 0)
    b = min(hi - 64 * q, 63)
    if a > b:
        return _ZERO
    width = b - a + 1
    bits = _ALL if width == 64 else (_ONE << np.uint64(width)) - _ONE
    return bits << np.uint64(a)


@kernel
def _spread(m, tmp, valid, lo, hi):
    """One N1 dilation (eq. 3.10) in place of a map whose rows outside lo..hi are empty;
    returns its new size and row bounds."""
    ny, nw = m.shape
    jl = max(lo - 1, 0)
    jh = min(hi + 1, ny - 1)
    count = 0
    for j in range(jl, jh + 1):
        for q in range(nw):
            w = m[j, q]
            v = w | (w << _ONE) | (w >> _ONE)
            if q > 0:
                v |= m[j, q - 1] >> _S63
            if q + 1 < nw:
                v |= m[j, q + 1] << _S63
            if j > 0:
                v |= m[j - 1, q]
            if j + 1 < ny:
                v |= m[j + 1, q]
            tmp[j, q] = v & valid[q]
    for j in range(jl, jh + 1):
        for q in range(nw):
            m[j, q] = tmp[j, q]
            count += _popcount(tmp[j, q])
    return count, jl, jh


@kernel
def _centre_ij(c, nx, k):
    """The cell indices (i, j) of centre code ``c`` (:meth:`ssm.grid.Grid.centres_ij`)."""
    if c >= 0:
        return c % nx, c // nx
    p = k + 1
    q = -1 - c
    return q % (nx + 2 * p) - p, q // (nx + 2 * p) - p


@kernel
def _centre_code(x, y, h, nx, ny, k):
    """The centre code of a vehicle at (x, y) over or outside the arena
    (:meth:`ssm.grid.Grid.sensing_centres`: on the edge it is over the edge cell)."""
    i = math.floor(x / h)
    j = math.floor(y / h)
    if 0.0 <= x <= nx * h:
        i = min(i, nx - 1)
    if 0.0 <= y <= ny * h:
        j = min(j, ny - 1)
    if 0 <= i < nx and 0 <= j < ny:
        return j * nx + i
    p = k + 1
    ic = min(max(i, -p), nx - 1 + p) + p
    jc = min(max(j, -p), ny - 1 + p) + p
    return -1 - (jc * (nx + 2 * p) + ic)


@kernel
def _row_empty(m, j):
    for q in range(m.shape[1]):  # noqa: SIM110 -- an explicit loop for numba
        if m[j, q] != _ZERO:
            return False
    return True


def uncertainty_steps(rows0, cells, t0, tx, nx, k, out):
    """sum_lam E_lam at the steps t0+1 .. t0+H along the pursuers' cells ``cells`` (H, m), into
    ``out`` (H,): the deterministic evolution of Theorem 5.4's proof, as
    :meth:`ssm.occupancy.PackedLayout.trajectory` with ``detect=True`` -- spread at t = i T_x
    (eq. 3.10), clear the union footprint (eq. 3.11), and a map that would lose all its
    cells is the foresight evader found: it keeps its cells, which all lie inside Delta."""
    _steps(rows0, cells, t0, tx, nx, k, out, _workspace(rows0, cells.shape[1], k), _rule())


@kernel
def _workspace(rows0, m, k):
    """Scratch arrays of :func:`_steps`, allocated once per annealing run."""
    n, ny, nw = rows0.shape
    size = m * (2 * k + 1) * nw
    return (np.empty_like(rows0), np.empty((ny, nw), dtype=np.uint64),
            np.empty(n, dtype=np.int64), np.empty(size, dtype=np.uint64),
            np.empty(size, dtype=np.int64), np.empty(size, dtype=np.int64),
            np.empty((m, nw), dtype=np.uint64), np.empty((m, 2), dtype=np.int64),
            np.empty((n, 2), dtype=np.int64))


@kernel
def _load_maps(rows0, maps, count, bounds):
    """Copy the maps ``rows0`` into ``maps`` with each one's size and the rows lo..hi outside
    which it is empty (lo > hi: an empty map)."""
    n, ny, nw = rows0.shape
    for lam in range(n):
        c = 0
        lo, hi = ny, -1
        for j in range(ny):
            for q in range(nw):
                w = rows0[lam, j, q]
                maps[lam, j, q] = w
                if w != _ZERO:
                    c += _popcount(w)
                    lo = min(lo, j)
                    hi = j
        count[lam] = c
        bounds[lam, 0], bounds[lam, 1] = lo, hi


# Rejecting a candidate before its sums are all in (grids one word a row). Algorithm 5
# draws its uniform only for a downhill candidate, after the evaluation; the annealing makes
# that same draw as soon as the candidate is surely downhill, and stops evolving it once the
# draw rejects even the best value its remaining steps allow. The decisions, and the draws,
# are those of evaluating every candidate to the end. A rule is a float array:
_FLOOR, _V_CUR, _TEMP, _DRAWN, _U, _THR, _BOUND = range(7)


@kernel
def _rule(floor=0, v_cur=-math.inf, temp=1.0):
    """A rejection rule against the current value ``v_cur`` at temperature ``temp``; every
    step's sum is at least ``floor``. The default never rejects (a full evaluation)."""
    rule = np.zeros(7)
    rule[_FLOOR], rule[_V_CUR], rule[_TEMP] = floor, v_cur, temp
    return rule


@kernel
def _draw(rule):
    """Algorithm 5's uniform for a downhill candidate, and the value below which it rejects
    (approximately: the exact test is :func:`_accept`'s)."""
    r = kernels.uniform()
    rule[_DRAWN], rule[_U] = 1.0, r
    thr = rule[_V_CUR] + rule[_TEMP] * math.log(r) if r > 0.0 else -math.inf
    rule[_THR] = thr + 1e-9 * (1.0 + abs(thr))


@kernel
def _accept(v, rule):
    """:func:`ssm.planners.kernels.accept` (k_B = 1) of value v, with the uniform drawn
    early if it was."""
    if v >= rule[_V_CUR]:
        return True
    if rule[_DRAWN] == 0.0:
        _draw(rule)
    return kernels.downhill_accepted(v, rule[_V_CUR], rule[_TEMP], rule[_U])


@kernel
def _rejected(part, u, H, rule):
    """Whether the candidate whose sums through step u add to ``part`` is surely rejected:
    its value is at most -(part + floor (H - 1 - u)) / H, since no map empties (a map
    pushed to clear keeps its cells), and the test rejects that bound (kept in the rule)."""
    v_up = -float(part + int(rule[_FLOOR]) * (H - 1 - u)) / H
    if v_up >= rule[_V_CUR]:
        return False
    if rule[_DRAWN] == 0.0:
        _draw(rule)
    if v_up > rule[_THR] or _accept(v_up, rule):
        return False
    rule[_BOUND] = v_up
    return True


@kernel
def _new_memo(size):
    """:func:`ssm.planners.kernels.new_memo` whose entries are values or, for candidates
    stopped early, the bounds they were rejected on (``exact`` False)."""
    index, second, values = kernels.new_memo(size)
    return index, second, values, np.zeros(values.shape[0], dtype=np.bool_)


@kernel
def _keep(memo, key, slot, v, exact):
    """Keep v under ``key``, as :func:`ssm.planners.kernels.store` does, or at ``slot`` if
    the key has one (a bound: a value, or a later bound, replaces it)."""
    if slot < 0:
        slot = kernels.store(memo, key, v)
        if slot < 0:
            return
    memo[2][slot] = v
    memo[3][slot] = exact


@kernel
def _rejected_on(memo, slot, rule):
    """Whether a candidate stopped early before is rejected on the bound it was stopped on
    (below the current value the draw is due; a bound that no longer rejects is evaluated)."""
    bound = memo[2][slot]
    return bound < rule[_V_CUR] and not _accept(bound, rule)


@kernel
def _nonempty(rows0):
    """The number of non-empty maps: the least sum of any step of eq. 5.2."""
    c = 0
    for lam in range(rows0.shape[0]):
        for j in range(rows0.shape[1]):
            if not _row_empty(rows0[lam], j):
                c += 1
                break
    return c


@kernel
def _steps(rows0, cells, t0, tx, nx, k, out, ws, rule):
    """Eq. 5.2's sums into ``out``; returns how many steps were evolved (H unless ``rule``
    rejected the plan first, on grids one word a row)."""
    if rows0.shape[2] == 1:
        return _steps_one_word(rows0, cells, t0, tx, nx, k, out, ws, rule)
    _steps_words(rows0, cells, t0, tx, nx, k, out, ws)
    return cells.shape[0]


@kernel
def _steps_one_word(rows0, cells, t0, tx, nx, k, out, ws, rule):
    """:func:`_steps_words` for grids at most 64 cells wide (every grid of the thesis), the
    same sums in about half the time (:func:`_step_one_word`)."""
    maps, union, count, _, _, _, _, _, bounds = _start_one_word(rows0, ws)
    valid = _span(0, nx - 1, 0)
    H = cells.shape[0]
    part = 0
    for u in range(H):
        out[u] = _step_one_word(maps, count, bounds, union, cells, u, (t0 + u + 1) % tx == 0,
                                valid, nx, k)
        part += out[u]
        if _rejected(part, u, H, rule):
            return u + 1
    return H


@kernel
def _start_one_word(rows0, ws):
    """The maps ``rows0`` into the workspace of :func:`_step_one_word` (the spread's scratch
    rows hold the union footprint, all zero); returns the workspace."""
    maps, union, count, _, _, _, _, _, bounds = ws
    for j in range(union.shape[0]):
        union[j, 0] = _ZERO
    _load_maps(rows0, maps, count, bounds)
    return ws


@kernel
def _step_one_word(maps, count, bounds, union, cells, u, spread, valid, nx, k):
    """Step u of eq. 5.2 in place on maps of one word a row; returns sum_lam E_lam. The
    step's union footprint is built once, as one word a row, and cleared from every map in
    a single pass; the spread runs in place. The maps are indexed element by element, since a
    row view costs a reference count each time. ``union`` is all zero between steps."""
    n, ny, _ = maps.shape
    ulo, uhi = ny, -1  # the union footprint's rows
    for a in range(cells.shape[1]):
        ci, cj = _centre_ij(cells[u, a], nx, k)
        jl = max(cj - k, 0)
        jh = min(cj + k, ny - 1)
        if jl > jh:  # a vehicle too far outside the arena to sense any of it
            continue
        bits = _span(ci - k, ci + k, 0)
        for j in range(jl, jh + 1):
            union[j, 0] |= bits
        ulo = min(ulo, jl)
        uhi = max(uhi, jh)
    total = 0
    for lam in range(n):
        lo, hi = bounds[lam, 0], bounds[lam, 1]
        if lo > hi:  # an empty map stays empty
            continue
        if spread:  # eq. 3.10, carrying each row's old word to the next row
            lo, hi = max(lo - 1, 0), min(hi + 1, ny - 1)
            above = _ZERO  # row lo - 1 is empty
            c = 0
            for j in range(lo, hi + 1):
                w = maps[lam, j, 0]
                v = w | (w << _ONE) | (w >> _ONE) | above
                if j + 1 < ny:
                    v |= maps[lam, j + 1, 0]
                v &= valid
                above = w
                maps[lam, j, 0] = v
                c += _popcount(v)
            count[lam] = c
        jl, jh = max(ulo, lo), min(uhi, hi)
        removed = 0
        for j in range(jl, jh + 1):
            removed += _popcount(maps[lam, j, 0] & union[j, 0])
        # removed == count: pushed to clear, the evader is found and keeps its cells
        if 0 < removed < count[lam]:
            for j in range(jl, jh + 1):
                maps[lam, j, 0] &= ~union[j, 0]
            count[lam] -= removed
            while maps[lam, lo, 0] == _ZERO:
                lo += 1
            while maps[lam, hi, 0] == _ZERO:
                hi -= 1
        bounds[lam, 0], bounds[lam, 1] = lo, hi
        total += count[lam]
    for j in range(ulo, uhi + 1):
        union[j, 0] = _ZERO
    return total


# Resuming eq. 5.2 (one word a row): the annealing keeps a reference plan's maps every
# CHECKPOINT steps (the current plan's, as of the last accepted evaluation), and a candidate
# whose cells first differ from the reference's at step s is evolved from the last checkpoint
# at or before s. Rows outside a checkpoint's bounds hold stale words.
CHECKPOINT = 5


@kernel
def _save(saved, c, maps, count, bounds):
    words, sizes, spans = saved
    for lam in range(maps.shape[0]):
        lo, hi = bounds[lam, 0], bounds[lam, 1]
        for j in range(lo, hi + 1):
            words[c, lam, j] = maps[lam, j, 0]
        sizes[c, lam] = count[lam]
        spans[c, lam, 0], spans[c, lam, 1] = lo, hi


@kernel
def _restore(saved, c, maps, count, bounds):
    """Checkpoint c into the workspace, zero outside its bounds."""
    words, sizes, spans = saved
    n, ny, _ = maps.shape
    for lam in range(n):
        lo, hi = spans[c, lam, 0], spans[c, lam, 1]
        for j in range(ny):
            maps[lam, j, 0] = words[c, lam, j] if lo <= j <= hi else _ZERO
        count[lam] = sizes[c, lam]
        bounds[lam, 0], bounds[lam, 1] = lo, hi


@kernel
def _resume(saved, s, record, cells, t0, tx, nx, k, ref_out, out, ws, rule):
    """Eq. 5.2's sums ``out`` along ``cells``, which equal the reference plan's cells before
    step s, from the reference's last checkpoint at or before s (its sums before that are
    in ``ref_out``). With ``record`` the cells become the reference: their sums and
    checkpoints from there on replace its. Returns how many steps' sums are in ``out`` (H
    unless ``rule`` rejected the plan first)."""
    maps, union, count, _, _, _, _, _, bounds = ws
    H = cells.shape[0]
    valid = _span(0, nx - 1, 0)
    c0 = s // CHECKPOINT
    _restore(saved, c0, maps, count, bounds)
    part = 0
    for u in range(c0 * CHECKPOINT):
        out[u] = ref_out[u]
        part += out[u]
    for u in range(c0 * CHECKPOINT, H):
        total = _step_one_word(maps, count, bounds, union, cells, u, (t0 + u + 1) % tx == 0,
                               valid, nx, k)
        out[u] = total
        part += total
        if record:
            ref_out[u] = total
            if (u + 1) % CHECKPOINT == 0:
                _save(saved, (u + 1) // CHECKPOINT, maps, count, bounds)
        if _rejected(part, u, H, rule):
            return u + 1
    return H


@kernel
def _steps_words(rows0, cells, t0, tx, nx, k, out, ws):
    maps, tmp, count, taken, where_j, where_q, spans, rows, bounds = ws
    n, ny, nw = rows0.shape
    H, m = cells.shape
    valid = np.empty(nw, dtype=np.uint64)
    for q in range(nw):
        valid[q] = _span(0, nx - 1, q)
    _load_maps(rows0, maps, count, bounds)
    for u in range(H):
        t = t0 + u + 1
        for a in range(m):  # the footprint of pursuer a: rows[a], columns in spans[a]
            ci, cj = _centre_ij(cells[u, a], nx, k)
            rows[a, 0] = max(cj - k, 0)
            rows[a, 1] = min(cj + k, ny - 1)
            for q in range(nw):
                spans[a, q] = _span(ci - k, ci + k, q)
        total = 0
        for lam in range(n):
            lo, hi = bounds[lam, 0], bounds[lam, 1]
            if lo > hi:  # an empty map stays empty
                continue
            if t % tx == 0:
                count[lam], lo, hi = _spread(maps[lam], tmp, valid, lo, hi)
            removed = 0
            nt = 0  # words taken away from the map, to give back if it was pushed to clear
            for a in range(m):
                for j in range(max(rows[a, 0], lo), min(rows[a, 1], hi) + 1):
                    for q in range(nw):
                        bits = maps[lam, j, q] & spans[a, q]
                        if bits != _ZERO:
                            maps[lam, j, q] &= ~bits
                            removed += _popcount(bits)
                            taken[nt] = bits
                            where_j[nt] = j
                            where_q[nt] = q
                            nt += 1
            if removed == count[lam]:  # pushed to clear: detected, keeps its part in Delta
                for e in range(nt):
                    maps[lam, where_j[e], where_q[e]] |= taken[e]
            elif removed > 0:
                count[lam] -= removed
                while lo <= hi and _row_empty(maps[lam], lo):
                    lo += 1
                while hi >= lo and _row_empty(maps[lam], hi):
                    hi -= 1
            bounds[lam, 0], bounds[lam, 1] = lo, hi
            total += count[lam]
        out[u] = total


@kernel
def joint_cells(seqs, n, cand_x, cand_y, x0, y0, th0, rc, H, step, h, nx, ny, k):
    """The vehicles' footprint centres at steps 1..H (H, m). Agile path model (rc = 0):
    agent a flies straight from (x0[a], y0[a]) through the candidate centres
    ``seqs[a, :n[a]]`` at ``step`` metres per step and holds at the last one (the kinematic
    vehicle of section 3.2.1, like :func:`ssm.occupancy.planned_cells`). Vehicle path model
    (rc > 0): where the guidance matters, the vehicle's predicted flight of them from course
    th0[a] (:func:`_flight_centres`)."""
    m = n.shape[0]
    out = np.empty((H, m), dtype=np.int64)
    for a in range(m):
        _agent_cells(seqs[a], n[a], cand_x, cand_y, x0[a], y0[a], th0[a], rc, step, h, nx,
                     ny, k, out[:, a])
    return out


@kernel
def _agent_cells(seq, na, cand_x, cand_y, x0, y0, th0, rc, step, h, nx, ny, k, out):
    vx = np.empty(na)
    vy = np.empty(na)
    for s in range(na):
        vx[s] = cand_x[seq[s]]
        vy[s] = cand_y[seq[s]]
    if rc > 0.0:
        _flight_centres(seq, na, vx, vy, cand_x, cand_y, x0, y0, th0, rc, step, h, nx, ny, k,
                        out)
        return
    px, py, seg = x0, y0, 0
    for u in range(out.shape[0]):
        px, py, seg = kernels._advance(px, py, seg, vx, vy, na, step)
        i, j = kernels._cell(px, py, h, nx, ny)
        out[u] = j * nx + i


@kernel
def _flight_centres(seq, na, vx, vy, cand_x, cand_y, x0, y0, th0, rc, step, h, nx, ny, k,
                    out):
    """:func:`_agent_cells` for the vehicle path model (D66): the waypoints ``v[:na]`` (of
    the candidates ``seq[:na]``) the flight can use within the horizon (:func:`key_length`,
    :func:`reached_vertices`) flown by the vehicle's L1 guidance
    (:func:`ssm.planners.curve_kernels.fly_l1`) for rc of a step or more -- its position
    after each step is where the footprint is centred then (physically: outside the arena
    it covers what it overlaps) --, else as the polyline."""
    H = out.shape[0]
    used = reached_vertices(seq, na, cand_x, cand_y, x0, y0, key_length(H, step, rc))
    if not predicts_flight(rc, step):
        px, py, seg = x0, y0, 0
        for u in range(H):
            px, py, seg = kernels._advance(px, py, seg, vx, vy, used, step)
            out[u] = _centre_code(px, py, h, nx, ny, k)
        return
    kinds = np.full(used, SEARCH, dtype=np.int64)
    cap_f = H + used + 8  # the steps, then every waypoint once
    fx = np.empty(cap_f)
    fy = np.empty(cap_f)
    fk = np.empty(cap_f, dtype=np.int64)
    fc = np.empty(cap_f, dtype=np.int64)
    nf = fly_l1(x0, y0, th0, rc, step, H, vx, vy, kinds, seq, used, fx, fy, fk, fc, cap_f)
    u = 0
    for p in range(nf):  # the points after each step carry the CURVE mark
        if fc[p] == CURVE and u < H:
            out[u] = _centre_code(fx[p], fy[p], h, nx, ny, k)
            u += 1


@kernel
def _update_cells(cells, trial, n_trial, cur, n_cur, cand_x, cand_y, x0, y0, th0, rc, step,
                  h, nx, ny, k):
    """``cells`` holds the current plan's cells: recompute the columns of the agents whose
    sequence the mutation changed (one, or two after a segment swap)."""
    for a in range(n_trial.shape[0]):
        same = n_trial[a] == n_cur[a]
        s = 0
        while same and s < n_cur[a]:
            same = trial[a, s] == cur[a, s]
            s += 1
        if not same:
            _agent_cells(trial[a], n_trial[a], cand_x, cand_y, x0[a], y0[a], th0[a], rc,
                         step, h, nx, ny, k, cells[:, a])


@kernel
def _value(seqs, n, cand_x, cand_y, x0, y0, th0, rc, H, step, h, nx, ny, k, rows0, t0, tx,
           out, ws):
    cells = joint_cells(seqs, n, cand_x, cand_y, x0, y0, th0, rc, H, step, h, nx, ny, k)
    _steps(rows0, cells, t0, tx, nx, k, out, ws, _rule())
    return -float(out.sum()) / H


def dynamic_value(seqs, n, cand_x, cand_y, x0, y0, th0, rc, H, step, h, nx, ny, k, rows0,
                  t0, tx):
    """V(chi) of section 5.3.1, -(dT / T) sum_{s=1..H} sum_lam E_lam(t_i + s), of the joint
    plan ``seqs[a, :n[a]]`` (one agent: the single-pursuer value)."""
    out = np.empty(H, dtype=np.int64)
    ws = _workspace(rows0, n.shape[0], k)
    return _value(seqs, n, cand_x, cand_y, x0, y0, th0, rc, H, step, h, nx, ny, k, rows0,
                  t0, tx, out, ws)


@kernel
def _key(seqs, n, cand_x, cand_y, x0, y0, need):
    """The memo key (:func:`ssm.planners.kernels.mix`) of the part of a plan its value
    depends on: each agent's vertices up to the one it heads for when it has flown ``need``
    metres (the horizon; for the vehicle path model a margin more, :func:`key_length`), the
    rest never being reached."""
    a, b = kernels.HASH0
    for ag in range(n.shape[0]):
        for s in range(reached_vertices(seqs[ag], n[ag], cand_x, cand_y, x0[ag], y0[ag], need)):
            a, b = kernels.mix(a, b, seqs[ag, s] + 1)
        a, b = kernels.mix(a, b, 0)  # the end of one agent's part
    return a, b


@kernel
def reached_vertices(seq, n, cand_x, cand_y, x0, y0, need):
    """How many of the candidates ``seq[:n]`` a route from (x0, y0) uses within ``need``
    metres: up to the one it heads for then (the straight legs; the memo key and the
    vehicle path model's flight take the same ones, so a key determines the value)."""
    used, px, py, dist = 0, x0, y0, 0.0
    while used < n and dist < need:
        c = seq[used]
        dist += math.hypot(cand_x[c] - px, cand_y[c] - py)
        px, py = cand_x[c], cand_y[c]
        used += 1
    return used


@kernel
def key_length(H, step, rc):
    """How far along its waypoints (m) a plan's value can depend on: the horizon's H steps;
    for the vehicle path model (rc > 0) also the acceptance radius rc within which the
    guidance turns to the next waypoint, with as much again to spare (the flight, shorter
    than its waypoints' legs only where it cuts a corner, uses no waypoint beyond)."""
    return H * step + (4.0 * rc if rc > 0.0 else 0.0)


@kernel
def _cells_key(cells):
    """The memo key of cells per step."""
    a, b = kernels.HASH0
    H, m = cells.shape
    for u in range(H):
        for g in range(m):
            a, b = kernels.mix(a, b, cells[u, g])
    return a, b


@kernel
def _first_change(cells, ref_cells):
    """The first step at which any agent's cell differs from the reference plan's (H: none)."""
    H, m = cells.shape
    for u in range(H):
        for a in range(m):
            if cells[u, a] != ref_cells[u, a]:
                return u
    return H


@kernel
def anneal_dynamic(seqs0, n0, cap, iterations, t_start, t_end, cand_x, cand_y, x0, y0, th0, rc,
                   H, step, h, nx, ny, k, rows0, t0, tx, resume=True, early=True):
    """Algorithm 5 on the dynamic objective (:func:`dynamic_value`) with the joint mutation
    of section 6.2.4 (one agent: the mutations of section 4.4.2) and a geometric temperature
    schedule; returns the best plan seen, its lengths, its value (never worse than ``seqs0``)
    and the number of evaluations of eq. 5.2 begun (candidates whose cells per step -- all
    the value depends on, see :func:`_key` -- were met before in this run take their value
    from a memo). On grids at most 64 cells wide an evaluation resumes from a checkpoint of
    the last accepted plan that was evaluated, the last one before the first step where the
    candidate's cells differ from that plan's, and stops once the candidate is surely
    rejected (:func:`_rejected`; a memo keeps the bound it was rejected on). Neither changes
    a decision or a draw; ``resume=False`` evolves every candidate from the start and
    ``early=False`` to the end, for the tests."""
    m = n0.shape[0]
    n_cand = cand_x.shape[0]
    out = np.empty(H, dtype=np.int64)
    ws = _workspace(rows0, m, k)
    one_word = rows0.shape[2] == 1
    resume = resume and one_word
    early = early and one_word
    floor = _nonempty(rows0)
    n = rows0.shape[0]
    n_saved = H // CHECKPOINT + 1 if resume else 1
    saved = (np.empty((n_saved, n, ny), dtype=np.uint64), np.empty((n_saved, n), dtype=np.int64),
             np.empty((n_saved, n, 2), dtype=np.int64))
    ref_out = np.empty(H, dtype=np.int64)  # the reference plan's sums
    # values (or the bounds of candidates stopped early) on the plan's reachable vertices
    # (cheap to key) and on its cells per step (different vertices can give the same cells)
    plans = _new_memo(iterations + 1)
    paths = _new_memo(iterations + 1)
    cur = np.empty((m, cap), dtype=np.int64)
    n_cur = n0.copy()
    kernels.copy_plan(cur, n_cur, seqs0, n0)
    need = key_length(H, step, rc)
    # the cells of the plan the checkpoints are of, and the current plan's while known (a
    # memo hit leaves an accepted plan's cells uncomputed)
    ref_cells = joint_cells(cur, n_cur, cand_x, cand_y, x0, y0, th0, rc, H, step, h, nx, ny, k)
    full = _rule()
    if resume:
        maps, _, count, _, _, _, _, _, bounds = _start_one_word(rows0, ws)
        _save(saved, 0, maps, count, bounds)
        _resume(saved, 0, True, ref_cells, t0, tx, nx, k, ref_out, out, ws, full)
    else:
        _steps(rows0, ref_cells, t0, tx, nx, k, out, ws, full)
    cur_cells = ref_cells.copy()
    cur_known = True
    v_cur = -float(out.sum()) / H
    cur_key = _key(cur, n_cur, cand_x, cand_y, x0, y0, need)
    _keep(plans, cur_key, -1, v_cur, True)
    evaluations = 1
    best = cur.copy()
    n_best = n_cur.copy()
    v_best = v_cur
    trial = np.empty((m, cap), dtype=np.int64)
    n_trial = np.empty(m, dtype=np.int64)
    cells = np.empty((H, m), dtype=np.int64)
    rule = _rule(floor)  # this iteration's acceptance test
    for it in range(iterations):
        kernels.copy_plan(trial, n_trial, cur, n_cur)
        kernels.mutate_joint(trial, n_trial, cap, n_cand)
        rule[_V_CUR] = v_cur
        rule[_TEMP] = kernels.temperature(t_start, t_end, it, iterations)
        rule[_DRAWN] = 0.0
        key = _key(trial, n_trial, cand_x, cand_y, x0, y0, need)
        slot = kernels.slot_of(plans, key)
        found = slot >= 0 and plans[3][slot]
        v = plans[2][slot] if found else 0.0
        rejected = slot >= 0 and not found and _rejected_on(plans, slot, rule)
        evaluated = have_cells = False
        s = H
        if not found and not rejected:
            have_cells = True
            if cur_known:
                cells[:] = cur_cells
                _update_cells(cells, trial, n_trial, cur, n_cur, cand_x, cand_y, x0, y0, th0,
                              rc, step, h, nx, ny, k)
            else:
                cells[:] = joint_cells(trial, n_trial, cand_x, cand_y, x0, y0, th0, rc, H,
                                       step, h, nx, ny, k)
            cells_key = _cells_key(cells)
            at = kernels.slot_of(paths, cells_key)
            found = at >= 0 and paths[3][at]
            if found:
                v = paths[2][at]
            else:
                rejected = at >= 0 and _rejected_on(paths, at, rule)
                if not rejected:
                    stop = rule if early else full
                    if resume:
                        s = _first_change(cells, ref_cells)
                        done = _resume(saved, s, False, cells, t0, tx, nx, k, ref_out, out,
                                       ws, stop)
                    else:
                        done = _steps(rows0, cells, t0, tx, nx, k, out, ws, stop)
                    evaluations += 1
                    rejected = done < H
                    if rejected:  # under both keys, as the values are
                        _keep(plans, key, slot, stop[_BOUND], False)
                        _keep(paths, cells_key, at, stop[_BOUND], False)
                    else:
                        v = -float(out.sum()) / H
                        evaluated = True
                        _keep(paths, cells_key, at, v, True)
            if not rejected:
                _keep(plans, key, slot, v, True)
        if not rejected and _accept(v, rule):
            kernels.copy_plan(cur, n_cur, trial, n_trial)
            v_cur = v
            # the same key: the same reachable vertices, so the same cells
            if key[0] != cur_key[0] or key[1] != cur_key[1]:
                cur_key = key
                cur_known = have_cells
                if have_cells:
                    cur_cells[:] = cells
                if evaluated and resume:  # the accepted plan becomes the reference
                    _resume(saved, s, True, cells, t0, tx, nx, k, ref_out, out, ws, full)
                    ref_cells[:] = cells
            if v > v_best:
                kernels.copy_plan(best, n_best, trial, n_trial)
                v_best = v
    return best, n_best, v_best, evaluations
