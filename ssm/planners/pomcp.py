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

from ssm.planners import pomcp_kernels
from ssm.planners.base import Plan, PlanningState, degrade_over, known_ages
from ssm.planners.pomcp_kernels import N_HEADINGS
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
        ages = known_ages(state)
        d = degrade_over(state, ages)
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
        ends = pomcp_kernels.flown_route(path, x0, y0, depth, leg, last_leg, step, grid.h,
                                         grid.nx, width, height, cells)
        points = _distinct(ends)
        monitors = [int(state.known[int(a) - N_HEADINGS].target) for a in path
                    if N_HEADINGS <= a < N_HEADINGS + len(cells)]
        first = int(path[0]) if path[0] >= 0 else int(np.argmax(visits))
        info = {"planner": self.name, "simulations": self.simulations, "nodes": int(nodes),
                "cells": [[grid.cell_at(float(x), float(y)) for x, y in points[1:]]],
                "monitors": [monitors], "mean_simulated": float(mean)}
        return Plan((WaypointPath(points, state.speed),), float(values[first]), info)


def _distinct(ends: np.ndarray) -> np.ndarray:
    """The route's points without consecutive repeats (a leg that ends where the last did:
    over x_hat, or against the arena's edge); two points at least (hold: start twice)."""
    keep = [0] + [i for i in range(1, len(ends))
                  if math.hypot(*(ends[i] - ends[i - 1])) > 1e-9]
    pts = ends[keep]
    return pts if len(pts) > 1 else np.vstack([pts, pts])
