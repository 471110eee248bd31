"""Baseline: a greedy planner that heads for the search or monitoring cell with the largest
expected gain per unit of travel time, then repeats from there until the horizon is filled.

Gains use the planning model of section 4.3.2 (P_u frozen and no area counted twice, x_hat
frozen, perfect sensor) and the belief model of section 3.4.2.2:
- a search cell s reached at step tau finds the unknown mass m_s = sum_{F(s)} P_u, each found
  target then contributing B*(u - tau) for the rest of the horizon;
- a known target last detected at step a (negative: in the past) and still known with
  probability q contributes q B*(u - a); re-detecting it at step tau (eq. 3.15) changes that
  to q B*(tau - a) B*(u - tau) for u >= tau.
"""

from __future__ import annotations

import numpy as np

from ssm.planners.base import Plan, PlanningState, degrade_over, known_ages, path_through


class GreedyPlanner:
    def plan(self, state: PlanningState) -> Plan:
        grid, nh = state.grid, state.horizon_steps
        ages = known_ages(state)
        bstar = degrade_over(state, ages)
        cum = np.concatenate(([0.0], np.cumsum(bstar)))  # cum[n] = sum_{u<n} B*(u)

        search = grid.search_cells
        mass = np.array([state.p_unknown[grid.footprint(int(c))].sum() for c in search])
        search_free = np.ones(len(search), dtype=bool)
        anchor = -ages  # step of the last (planned) detection of each known target
        q = np.ones(len(ages))  # probability that it is still known then
        claimed = np.zeros(len(ages), dtype=bool)
        mon_cells = np.array([k.cell for k in state.known], dtype=np.int64)
        step_len = state.speed * state.dt

        baseline = float(np.sum(cum[nh + ages] - cum[ages])) if len(ages) else 0.0
        total_gain = 0.0
        paths, info_cells, info_targets = [], [], []
        for start in state.positions:
            here, tau, cells, monitored = np.asarray(start, float), 0, [], []
            mine = np.zeros(len(ages), dtype=bool)
            while tau < nh:
                d_s = np.hypot(*(grid.centres[search] - here).T)
                t_s = np.maximum(tau + np.ceil(d_s / step_len - 1e-9).astype(np.int64), tau + 1)
                g_s = np.where(search_free, mass * cum[np.maximum(nh - t_s, 0)], -np.inf)
                score_s = g_s / (t_s - tau)
                best_s = int(np.argmax(score_s)) if len(score_s) else -1
                best = (score_s[best_s] if best_s >= 0 else -np.inf, "search", best_s)
                if len(ages):
                    d_m = np.hypot(*(grid.centres[mon_cells] - here).T)
                    t_m = np.maximum(
                        tau + np.ceil(d_m / step_len - 1e-9).astype(np.int64), tau + 1
                    )
                    t_m = np.minimum(t_m, nh)
                    keep = cum[nh - anchor] - cum[t_m - anchor]
                    revisit = bstar[t_m - anchor] * cum[nh - t_m]
                    g_m = np.where(claimed & ~mine, -np.inf, q * (revisit - keep))
                    score_m = g_m / (t_m - tau)
                    bm = int(np.argmax(score_m))
                    if score_m[bm] > best[0]:
                        best = (score_m[bm], "monitor", bm)
                _, kind, idx = best
                if kind == "search":
                    cell, arrive = int(search[idx]), int(t_s[idx])
                    total_gain += float(g_s[idx])
                    search_free[idx] = False
                else:
                    cell, arrive = int(mon_cells[idx]), int(t_m[idx])
                    total_gain += float(g_m[idx])
                    q[idx] *= bstar[arrive - anchor[idx]]
                    anchor[idx] = arrive
                    mine[idx] = claimed[idx] = True
                    monitored.append(int(state.known[idx].target))
                cells.append(cell)
                here, tau = grid.centres[cell], arrive
                if kind == "search" and not search_free.any():
                    search_free[:] = True  # every block planned once: allow a second lap
                    mass = np.zeros_like(mass)
            paths.append(path_through(start, cells, grid, state.speed))
            info_cells.append(cells)
            info_targets.append(monitored)
        value = (baseline + total_gain) / nh
        return Plan(tuple(paths), value, {"cells": info_cells, "monitors": info_targets})
