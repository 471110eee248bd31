"""Compiled POMCP (Silver and Veness, "Monte-Carlo planning in large POMDPs", NIPS 2010) on
the chapter 4 problem: one UAV, randomly moving targets, the project's own belief model.

A simulation draws a state from the root belief -- every known target's true cell by its
random walk (eq. 3.2) from x_hat for its age, every unknown target's cell from P_u -- and
flies one history through the search tree of macro actions (a leg of ``leg`` steps on one
of eight headings, or towards the x_hat of a known target), then a rollout of random
headings to the horizon. A step moves the targets (the move table of eq. 3.2-3.3), senses
(the footprint; a target in it is detected with probability 1 - p_fn, eq. 3.9), and pays
the reward of the loop, R = sum of the known targets' beliefs, each B*(age) and 0 once
lost (below the loss threshold, or its x_hat sensed without it: the planning model's rule).
The observation of a leg is the set of targets detected in it. Values are per step, and
UCB1's exploration constant is relative to the largest return per step seen so far (the
rewards' scale varies from 0.01, a search far from any mass, to the number of targets).
"""

from __future__ import annotations

import math

import numpy as np

from ssm.planners.jit import kernel

N_HEADINGS = 8  # macro actions 0..7: legs on the headings 2 pi a / 8; 8 + lam: towards x_hat


@kernel
def _walk(cell, steps, dest, cum):
    """A target's cell after ``steps`` random moves from ``cell`` (eq. 3.2)."""
    for _ in range(steps):
        u = np.random.random()
        m = 0
        while m < cum.shape[1] - 1 and u >= cum[cell, m]:
            m += 1
        cell = dest[cell, m]
    return cell


@kernel
def _draw(cdf):
    """A cell drawn from the cumulative distribution ``cdf``."""
    u = np.random.random() * cdf[-1]
    lo, hi = 0, cdf.shape[0] - 1
    while lo < hi:
        mid = (lo + hi) // 2
        if cdf[mid] > u:
            hi = mid
        else:
            lo = mid + 1
    return lo


@kernel
def _fly(a, px, py, step, h, nx, width, height, xhat):
    """The UAV one step on macro action ``a`` from (px, py): along heading ``a``, or towards
    the centre of target ``a - N_HEADINGS``'s x_hat, stopping over it (the agile vehicle
    turns on the spot); held inside the arena."""
    if a < N_HEADINGS:
        th = 2.0 * math.pi * a / N_HEADINGS
        dx, dy = math.cos(th), math.sin(th)
    else:
        lam = a - N_HEADINGS
        gx = (xhat[lam] % nx + 0.5) * h
        gy = (xhat[lam] // nx + 0.5) * h
        d = math.hypot(gx - px, gy - py)
        if d > 1e-9:
            dx, dy = (gx - px) / d, (gy - py) / d
        else:
            dx, dy = 0.0, 0.0
        if d < step:  # reaches x_hat this step: stops over it
            dx, dy = dx * d / step, dy * d / step
    return min(max(px + step * dx, 0.0), width), min(max(py + step * dy, 0.0), height)


@kernel
def flown_route(path, x0, y0, depth, leg, last_leg, step, h, nx, width, height, xhat):
    """The UAV's positions at the ends of the legs of ``path`` (depth + 1 rows, the start
    first), as :func:`search` flies them; where the path ends (-1) or turns to a target
    the root does not know (an index >= len(xhat)), it flies on along its last heading."""
    out = np.empty((depth + 1, 2))
    out[0, 0], out[0, 1] = x0, y0
    px, py, heading = x0, y0, 0
    for d in range(depth):
        a = path[d]
        if a < 0 or (a >= N_HEADINGS and a - N_HEADINGS >= xhat.shape[0]):
            a = heading
        elif a < N_HEADINGS:
            heading = a
        for _ in range(leg if d < depth - 1 else last_leg):
            px, py = _fly(a, px, py, step, h, nx, width, height, xhat)
        out[d + 1, 0], out[d + 1, 1] = px, py
    return out


@kernel
def _leg(a, px, py, steps, step, h, nx, ny, k, width, height, true_cell, known, xhat, age,
         dest, cum, bstar, p_fn):
    """Fly macro action ``a`` for ``steps`` steps from (px, py), updating the targets' state
    in place: (reward summed over the steps, observation bitmask, new px, new py)."""
    n = true_cell.shape[0]
    reward = 0.0
    obs = 0
    for _ in range(steps):
        px, py = _fly(a, px, py, step, h, nx, width, height, xhat)
        ci = min(int(px / h), nx - 1)
        cj = min(int(py / h), ny - 1)
        for lam in range(n):
            c = true_cell[lam]
            u = np.random.random()
            m = 0
            while m < cum.shape[1] - 1 and u >= cum[c, m]:
                m += 1
            c = dest[c, m]
            true_cell[lam] = c
            inside = abs(c % nx - ci) <= k and abs(c // nx - cj) <= k
            if inside and (p_fn == 0.0 or np.random.random() >= p_fn):
                known[lam] = True
                xhat[lam] = c
                age[lam] = 0
                obs |= 1 << lam
            elif known[lam]:
                age[lam] += 1
                seen = abs(xhat[lam] % nx - ci) <= k and abs(xhat[lam] // nx - cj) <= k
                if seen or age[lam] >= bstar.shape[0] or bstar[age[lam]] == 0.0:
                    known[lam] = False
            if known[lam]:
                reward += bstar[age[lam]]
    return reward, obs, px, py


@kernel
def search(sims, depth, leg, last_leg, x0, y0, step, h, nx, ny, k, width, height, cells0,
           known0, age0, n_unknown, pu_cdf, dest, cum, bstar, p_fn, c_explore, seed):
    """Run ``sims`` simulations from the root belief; returns (visits, values) of the root's
    actions, the most visited history's actions (-1 past its end), the number of tree nodes
    and the mean value per step of the simulations."""
    np.random.seed(seed)
    n_known = cells0.shape[0]
    n = n_known + n_unknown
    n_act = N_HEADINGS + n
    steps_total = (depth - 1) * leg + last_leg
    cap = sims + 1
    visits = np.zeros((cap, n_act), dtype=np.int64)
    value = np.zeros((cap, n_act))
    node_n = np.zeros(cap, dtype=np.int64)
    first = np.full((cap, n_act), -1, dtype=np.int64)
    sibling = np.full(cap, -1, dtype=np.int64)
    node_obs = np.zeros(cap, dtype=np.int64)
    nodes = 1
    true_cell = np.zeros(n, dtype=np.int64)
    known = np.zeros(n, dtype=np.bool_)
    xhat = np.zeros(n, dtype=np.int64)
    age = np.zeros(n, dtype=np.int64)
    path_node = np.zeros(depth, dtype=np.int64)
    path_act = np.zeros(depth, dtype=np.int64)
    path_r = np.zeros(depth)
    total = 0.0
    r_hi = 1e-9  # the largest return per step seen: UCB1's exploration is relative to it
    for _ in range(sims):
        for lam in range(n_known):
            true_cell[lam] = _walk(cells0[lam], age0[lam], dest, cum)
            known[lam] = known0[lam]
            xhat[lam] = cells0[lam]
            age[lam] = age0[lam]
        for lam in range(n_known, n):
            true_cell[lam] = _draw(pu_cdf)
            known[lam] = False
            xhat[lam] = 0
            age[lam] = 0
        px, py = x0, y0
        node, d, rollout = 0, 0, 0.0
        while d < depth:
            # UCB1 over the actions this history allows: untried first, in a random order
            best, best_score = -1, -1e300
            log_n = math.log(node_n[node] + 1.0)
            for a in range(n_act):
                if a >= N_HEADINGS and not known[a - N_HEADINGS]:
                    continue
                if visits[node, a] == 0:
                    score = 1e200 + np.random.random()
                else:
                    score = value[node, a] + c_explore * r_hi * math.sqrt(
                        log_n / visits[node, a])
                if score > best_score:
                    best, best_score = a, score
            steps = leg if d < depth - 1 else last_leg
            r, obs, px, py = _leg(best, px, py, steps, step, h, nx, ny, k, width, height,
                                  true_cell, known, xhat, age, dest, cum, bstar, p_fn)
            path_node[d], path_act[d], path_r[d] = node, best, r
            d += 1
            child = first[node, best]
            while child != -1 and node_obs[child] != obs:
                child = sibling[child]
            if child == -1:
                if nodes < cap:  # one new node per simulation, then the rollout
                    child = nodes
                    nodes += 1
                    node_obs[child] = obs
                    sibling[child] = first[node, best]
                    first[node, best] = child
                for dd in range(d, depth):
                    steps = leg if dd < depth - 1 else last_leg
                    r, obs, px, py = _leg(np.random.randint(N_HEADINGS), px, py, steps, step,
                                          h, nx, ny, k, width, height, true_cell, known,
                                          xhat, age, dest, cum, bstar, p_fn)
                    rollout += r
                break
            node = child
        ret = rollout
        for dd in range(d - 1, -1, -1):
            ret += path_r[dd]
            nd, a = path_node[dd], path_act[dd]
            node_n[nd] += 1
            visits[nd, a] += 1
            # the mean return per step from this node's leg to the horizon
            left = (depth - 1 - dd) * leg + last_leg
            value[nd, a] += (ret / left - value[nd, a]) / visits[nd, a]
            r_hi = max(r_hi, ret / left)
        total += ret / steps_total
    # the most visited history: the most visited action, then its most visited outcome
    best_path = np.full(depth, -1, dtype=np.int64)
    node = 0
    for d in range(depth):
        if node_n[node] == 0:
            break
        a = int(np.argmax(visits[node]))
        best_path[d] = a
        child, top, top_n = first[node, a], -1, 0
        while child != -1:
            if node_n[child] > top_n:
                top, top_n = child, node_n[child]
            child = sibling[child]
        if top == -1:
            break
        node = top
    return visits[0].copy(), value[0].copy(), best_path, nodes, total / max(sims, 1)
