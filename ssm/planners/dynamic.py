"""Dynamic guaranteed search (thesis section 5.5): the chapter 4 simulated-annealing path
planner with the objective of section 5.3.1 evaluated deterministically along the path.

Under the *knowledge and foresight* assumption (definition 5.1) Theorem 5.4 makes the pursuer's
reward a deterministic function of its path: the occupancy maps evolve by spread-and-clear
along it (eq. 5.2) and a target is found exactly when its map is pushed to clear. So the
value of a base trajectory chi is

    V(chi) = -(dT / T) * sum_{s=1..H} sum_lam E_lam(t_i + s)

computed, with the annealing around it, by the compiled kernels of
:mod:`ssm.planners.evasive_kernels` (occupancy maps as rows of 64-bit words).

Shared with chapter 4 (nothing copied): the candidates -- the search cells C_s of
:class:`~ssm.planners.model.PlanModel` (there are no monitoring cells: an evader is never
"known" in the chapter 4 sense) --, the first trajectory (:meth:`PlanModel.nearest_tour`, and
what is left of the previous plan), the add/prune/swap/null mutations of section 4.4.2 and the
joint mutation of section 6.2.4, the vehicle kinematics and the temperature schedule and
acceptance test of Algorithm 5 (:mod:`ssm.planners.kernels`).

With the vehicle path model (``turn_radius`` > 0, docs/decisions.md D63-D66) a base
trajectory's waypoints are valued on the vehicle's predicted flight of them (its guidance at
that turning radius), footprints sensing physically (outside the arena only what they
overlap); the plan handed to the vehicle is the waypoints. r -> 0 is the agile model's plan.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ssm.occupancy import OccupancyMaps
from ssm.planners import evasive_kernels, kernels
from ssm.planners.base import Plan, PlanningState
from ssm.planners.joint_memory import JointMemory, state_seed
from ssm.planners.model import PlanModel, pack
from ssm.planners.policies import CAPACITY, Schedule, _remaining, best_of_runs, checked_restarts
from ssm.vehicle import WaypointPath


@dataclass(frozen=True, eq=False)
class EvasivePlanningState(PlanningState):
    """The planning state for evasive targets: the chapter 4 fields (``p_unknown`` is the
    union of the occupancy maps, ``known`` is empty) plus the occupancy maps themselves at
    mission step ``step``."""

    maps: OccupancyMaps | None = None
    step: int = 0


class DynamicPlanner:
    """Section 5.5 on the shared annealing (one pursuer)."""

    name = "dynamic"

    def __init__(self, schedule: Schedule, rng: np.random.Generator,
                 turn_radius: float = 0.0) -> None:
        self.schedule = schedule
        self.rng = rng
        self.turn_radius = turn_radius  # > 0: the vehicle path model (D63, D65)
        self._previous: tuple[float, PlanModel, np.ndarray] | None = None

    def plan(self, state: PlanningState) -> Plan:
        if state.n_agents != 1:
            raise ValueError(f"the dynamic planner plans for one agent; got {state.n_agents}")
        maps = getattr(state, "maps", None)
        if maps is None:
            raise ValueError("the dynamic planner needs occupancy maps (targets.kind = 'evasive')")
        model = PlanModel.from_state(state, 0.0, turn_radius=self.turn_radius)
        objective = self.objective(model, maps, getattr(state, "step", 0))
        kernels.seed(int(self.rng.integers(2**31 - 1)))
        starts = [model.nearest_tour()]
        if model.rc > 0.0:
            starts.append(model.nearest_tour(along_curve=True))
        if self._previous is not None:
            rest = _remaining(self._previous, state.time, model)
            if len(rest):
                starts.append(rest)
        starts = [np.ascontiguousarray(s[:CAPACITY], dtype=np.int64) for s in starts]
        seq0 = max(starts, key=objective)
        (seq,), value = objective.anneal([seq0], self.schedule)
        seq = within_horizon(model, seq)  # vertices past the horizon do not count
        self._previous = (state.time, model, seq)
        pts, _, _ = model.vertices(seq)
        points = np.vstack([[model.x0, model.y0], pts])
        info: dict[str, Any] = {
            "cells": [[int(model.cand_cell[c]) for c in seq]],
            "planner": self.name,
        }
        return Plan((WaypointPath(points, state.speed),), float(value), info)

    @staticmethod
    def objective(model: PlanModel, maps: OccupancyMaps, t0: int) -> DynamicObjective:
        return DynamicObjective(model, maps, t0)


def within_horizon(model: PlanModel, seq: np.ndarray) -> np.ndarray:
    """``seq`` up to the vertex the vehicle is heading for when the horizon ends (the rest
    cannot change the value, and the loop re-plans at the horizon at the latest); for the
    vehicle path model up to the last vertex its guidance can look at by then
    (:func:`ssm.planners.evasive_kernels.key_length`)."""
    pts = np.column_stack([model.cand_x[seq], model.cand_y[seq]])
    legs = np.hypot(*np.diff(np.vstack([[model.x0, model.y0], pts]), axis=0).T)
    reached = np.cumsum(legs) < evasive_kernels.key_length(model.H, model.step, model.rc) - 1e-9
    return seq[: int(reached.sum()) + 1]


class DynamicObjective:
    """V(chi) of section 5.3.1 (eq. 5.2) of the plans of ``model``'s agents from the
    occupancy maps ``maps`` at step ``t0``, on the compiled kernels of
    :mod:`ssm.planners.evasive_kernels`: a plan is one candidate sequence (one pursuer) or a
    list of them, one per pursuer (the union footprint clears the maps)."""

    def __init__(self, model: PlanModel, maps: OccupancyMaps, t0: int) -> None:
        grid = maps.model.grid
        self.model, self.t0, self.tx = model, int(t0), int(maps.model.tx)
        self.rows = evasive_kernels.pack_rows(maps.maps, grid.nx, grid.ny)
        self.evaluations = 0  # of eq. 5.2 by the last annealing run (the rest: memo hits)

    def _args(self) -> tuple:
        m = self.model
        return (m.cand_x, m.cand_y, m.xs, m.ys, m.ths, m.rc, m.H, m.step, m.h, m.nx, m.ny, m.k,
                self.rows, self.t0, self.tx)

    def __call__(self, plan: np.ndarray | Sequence[np.ndarray]) -> float:
        seqs = [plan] if isinstance(plan, np.ndarray) else list(plan)
        if len(seqs) != self.model.n_agents:
            raise ValueError(f"{len(seqs)} sequences for {self.model.n_agents} pursuers")
        packed, n = pack(seqs)
        return float(evasive_kernels.dynamic_value(packed, n, *self._args()))

    def anneal(self, seqs0: Sequence[np.ndarray], schedule: Schedule, restarts: int = 1
               ) -> tuple[list[np.ndarray], float]:
        """Algorithm 5 from ``seqs0`` (one sequence per pursuer), compiled; the draws come
        from numba's generator (:func:`ssm.planners.kernels.seed`). With ``restarts`` > 1 the
        iterations are shared among that many runs, one after another from ``seqs0`` with
        the whole temperature schedule each, and the best of them wins (the first on a tie;
        docs/decisions.md D55). Returns the best plan seen and its value."""
        packed, n = pack([s[:CAPACITY] for s in seqs0], CAPACITY)
        self.evaluations = 0

        def run(iterations: int) -> tuple:
            # stopping a rejected candidate early pays in a joint search, where evaluations
            # are most of the run; a lone pursuer's run is mostly memo look-ups, which it
            # slows (docs/performance.md)
            result = evasive_kernels.anneal_dynamic(
                packed, n, CAPACITY, iterations, schedule.t_start, schedule.t_end,
                *self._args(), True, len(n) > 1)
            self.evaluations += result[3]
            return result

        best, n_best, value, _ = best_of_runs(restarts, schedule.iterations, run)
        return [best[a, : n_best[a]].copy() for a in range(len(n_best))], float(value)


class JointDynamicPlanner(JointMemory):
    """Section 6.3: joint fixed paths of several pursuers against evasive targets -- the
    dynamic guaranteed search of section 5.5 over joint plans (one route per pursuer, the
    union footprint clearing the occupancy maps, eq. 5.2), on the shared joint annealing with
    the segment swap of section 6.2.4. Seeded by its state, like the random-target joint
    planner, and started from the best of the pursuers' nearest tours, their own
    single-pursuer plans (never worse than planning alone, Theorem 6.2) and what is left of
    its previous joint plan (:mod:`ssm.planners.joint_memory`). The joint search shares its
    iterations among ``restarts`` annealing runs from that start and keeps the best (D55)."""

    name = "cooperative"

    def __init__(self, schedule: Schedule, rng: np.random.Generator, warm_start: bool = True,
                 independent: Schedule | None = None, independent_start: bool = True,
                 restarts: int = 1, turn_radius: float = 0.0) -> None:
        self.schedule = schedule
        self.turn_radius = turn_radius  # > 0: the vehicle path model (D63, D65)
        self.independent = schedule if independent is None else independent
        self.salt = int(rng.integers(2**31 - 1))
        self.warm_start = warm_start
        self.independent_start = independent_start
        self.restarts = checked_restarts(restarts)

    def plan(self, state: PlanningState) -> Plan:
        maps = getattr(state, "maps", None)
        if maps is None:
            raise ValueError("the joint dynamic planner needs occupancy maps (evasive targets)")
        agents = tuple(range(state.n_agents))
        model = PlanModel.from_state(state, 0.0, agents=agents, turn_radius=self.turn_radius)
        rng = np.random.default_rng(state_seed(state, self.salt))
        kernels.seed(int(rng.integers(2**31 - 1)))
        step = getattr(state, "step", 0)
        objective = DynamicObjective(model, maps, step)
        alone = []
        # each pursuer's own best route, as if it were alone; a pursuer alone in range (a
        # limited L_c) has no one to plan with, and the joint search is its own search
        for a in agents if self.independent_start and len(agents) > 1 else ():
            solo = model.for_agent(a)
            (seq,), _ = DynamicObjective(solo, maps, step).anneal([solo.nearest_tour()],
                                                                  self.independent)
            alone.append(seq)
        tours = [model.for_agent(a).nearest_tour()[:CAPACITY] for a in agents]
        starts = [tours, *self.warm_starts(state, model)] + ([alone] if alone else [])
        start = max(starts, key=objective)
        seqs, value = objective.anneal(start, self.schedule, self.restarts)
        paths, cells, flown = [], [], []
        for a, seq in enumerate(seqs):
            solo = model.for_agent(a)
            seq = within_horizon(solo, seq)
            flown.append(seq)
            pts, _, _ = solo.vertices(seq)
            paths.append(WaypointPath(np.vstack([[solo.x0, solo.y0], pts]), state.speed))
            cells.append([int(model.cand_cell[c]) for c in seq])
        self.remember(state, model, flown)
        info: dict[str, Any] = {"cells": cells, "planner": self.name}
        if alone:
            info["independent_value"] = objective(alone)
            info["independent_candidates"] = [[int(c) for c in s] for s in alone]
        return Plan(tuple(paths), float(value), info)
