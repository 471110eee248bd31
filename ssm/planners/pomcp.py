"""A general-purpose POMDP solver as a reference planner for chapter 4: POMCP (Silver and
Veness 2010) on the loop's own belief, model and reward (:mod:`ssm.planners.pomcp_kernels`).

The thesis compares its planners only with each other; POMCP is the standard online
Monte-Carlo POMDP planner, so it says how far they are from a planner that assumes nothing
about the problem's structure. Each plan searches from scratch (no particle set is carried
between plans): the root belief is the loop's, known targets at x_hat with their ages and
unknown targets drawn from P_u, so the reference sees exactly what the other planners see
(D79). The plan is the most visited history: its legs' end points as waypoints.
"""

from __future__ import annotations

import math

import numpy as np

from ssm.planners.base import Plan, PlanningState
from ssm.vehicle import WaypointPath

MAX_TARGETS = 62  # observations are bitmasks of the targets detected in a leg (int64)


class POMCPPlanner:
    """POMCP with ``simulations`` simulations per plan, UCB1 exploration constant
    ``exploration`` (reward per step), macro actions of ``leg_steps`` steps (None: the
    footprint's width, (2k + 1) h / (V dT) steps); the targets' motion (p_stay), count and
    the sensor's false-negative rate are the scenario's."""

    name = "pomcp"

    def __init__(self, simulations: int, exploration: float, leg_steps: int | None,
                 p_stay: float, n_targets: int, false_negative: float, loss_threshold: float,
                 rng: np.random.Generator) -> None:
        if n_targets > MAX_TARGETS:
            raise ValueError(f"the pomcp planner plans for at most {MAX_TARGETS} targets; "
                             f"got targets.count = {n_targets}")
        self.simulations = int(simulations)
        self.exploration = float(exploration)
        self.leg_steps = leg_steps
        self.p_stay = float(p_stay)
        self.n_targets = int(n_targets)
        self.false_negative = float(false_negative)
        self.loss_threshold = float(loss_threshold)
        self.rng = rng

    def plan(self, state: PlanningState) -> Plan:
        from ssm.planners import pomcp_kernels
        from ssm.targets import move_table

        if state.n_agents != 1:
            raise ValueError(f"the pomcp planner plans for one agent; got {state.n_agents}")
        grid = state.grid
        H = max(state.horizon_steps, 1)
        step = state.speed * state.dt
        leg = self.leg_steps or max(1, round((2 * grid.k + 1) * grid.h / step))
        leg = min(leg, H)
        depth = math.ceil(H / leg)
        last_leg = H - (depth - 1) * leg
        ages = np.array([round(kt.age / state.dt) for kt in state.known], dtype=np.int64)
        d = np.asarray(state.degrade, dtype=float)
        length = int(ages.max(initial=0)) + H + 2
        if len(d) < length:
            d = np.concatenate([d, np.full(length - len(d), d[-1])])
        bstar = np.where(d >= self.loss_threshold, d, 0.0)
        cells = np.array([kt.cell for kt in state.known], dtype=np.int64)
        pu_cdf = np.cumsum(np.asarray(state.p_unknown, dtype=float))
        n_unknown = max(self.n_targets - len(cells), 0) if pu_cdf[-1] > 0.0 else 0
        table = move_table(grid, self.p_stay)
        x0, y0 = (float(v) for v in state.positions[0])
        width, height = grid.nx * grid.h, grid.ny * grid.h
        visits, values, path, nodes, mean = pomcp_kernels.search(
            self.simulations, depth, leg, last_leg, x0, y0, step, grid.h, grid.nx, grid.ny,
            grid.k, width, height, cells, np.ones(len(cells), dtype=np.bool_), ages,
            n_unknown, pu_cdf, table.dest, table.cumulative, bstar, self.false_negative,
            self.exploration, int(self.rng.integers(2**31 - 1)))
        points, monitors = _waypoints(path, x0, y0, leg, last_leg, depth, step, grid, cells,
                                      [kt.target for kt in state.known], width, height)
        first = int(path[0]) if path[0] >= 0 else int(np.argmax(visits))
        info = {"planner": self.name, "simulations": self.simulations, "nodes": int(nodes),
                "cells": [[grid.cell_at(float(x), float(y)) for x, y in points[1:]]],
                "monitors": [monitors], "mean_simulated": float(mean)}
        return Plan((WaypointPath(points, state.speed),), float(values[first]), info)


def _waypoints(path: np.ndarray, x0: float, y0: float, leg: int, last_leg: int, depth: int,
               step: float, grid, cells: np.ndarray, targets: list[int], width: float,
               height: float) -> tuple[np.ndarray, list[int]]:
    """The UAV's positions at the ends of the legs of the most visited history (as the
    kernel flies them), continued on its last heading to the horizon where the history ends
    or turns to a target found inside it (whose x_hat the root does not know)."""
    from ssm.planners.pomcp_kernels import N_HEADINGS

    px, py = x0, y0
    pts, monitors = [(x0, y0)], []
    heading = 0
    for d in range(depth):
        a = int(path[d]) if d < len(path) else -1
        if a < 0 or (a >= N_HEADINGS and a - N_HEADINGS >= len(cells)):
            a = heading  # the history ends: straight on
        steps = leg if d < depth - 1 else last_leg
        if a < N_HEADINGS:
            heading = a
            th = 2.0 * math.pi * a / N_HEADINGS
            dx, dy = math.cos(th), math.sin(th)
            for _ in range(steps):
                px = min(max(px + step * dx, 0.0), width)
                py = min(max(py + step * dy, 0.0), height)
        else:
            lam = a - N_HEADINGS
            gx, gy = (float(v) for v in grid.centres[int(cells[lam])])
            dist = math.hypot(gx - px, gy - py)
            reach = min(dist, steps * step)
            if dist > 1e-9:
                px, py = px + (gx - px) * reach / dist, py + (gy - py) * reach / dist
            monitors.append(int(targets[lam]))
        if math.hypot(px - pts[-1][0], py - pts[-1][1]) > 1e-9:
            pts.append((px, py))
    if len(pts) == 1:  # over x_hat already: hold there
        pts.append((x0, y0))
    return np.array(pts, dtype=float), monitors
