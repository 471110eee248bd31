"""Chapter 6 planners for several UAVs and randomly moving targets.

- :class:`CooperativePlanner`: the joint heuristic reactive policy (sections 6.2.2-6.2.4):
  one base trajectory per agent, searched jointly by simulated annealing with the joint
  mutation (segment swap included), valued by rollouts in which each agent reacts only to
  its own observations, with no reward counted twice (assumption 6).
- :class:`NonCooperativePlanner`: the baseline of section 6.2.3 -- each agent plans its own
  single-UAV reactive policy and ignores the others' intentions.

Both are *distributed*: an agent's planner instance sees only that agent's subjective state
(``PlanningState.self_index`` says which agent it is) and the loop flies only that agent's
part of the plan. The joint planner derives its random seed from the state itself and starts
also from what is left of its previous joint plan, so agents holding the same state and the
same previous plan compute the same joint plan without exchanging it (section 6.2.2;
:mod:`ssm.planners.joint_memory`).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ssm.planners import kernels
from ssm.planners.base import Plan, PlanningState
from ssm.planners.joint_memory import JointMemory, state_seed
from ssm.planners.model import PlanModel, pack
from ssm.planners.policies import (
    CAPACITY,
    FSOA,
    REACTIVE,
    Schedule,
    anneal_root,
    best_of_runs,
    checked_restarts,
)
from ssm.vehicle import WaypointPath


class CooperativePlanner(JointMemory):
    """Joint heuristic reactive planning for every agent in the state (eq. 6.2/6.13); the
    joint search may share its iterations among ``restarts`` annealing runs from the same
    start, the best of them winning (D55)."""

    name = "cooperative"

    def __init__(self, schedule: Schedule, loss_threshold: float, rng: np.random.Generator,
                 samples: int = 16, independent_start: bool = True,
                 warm_start: bool = True, independent: Schedule | None = None,
                 restarts: int = 1, turn_radius: float = 0.0) -> None:
        self.schedule = schedule
        self.independent = schedule if independent is None else independent
        self.loss_threshold = loss_threshold
        self.salt = int(rng.integers(2**31 - 1))  # the same in every agent of one mission
        self.samples = samples
        self.independent_start = independent_start
        self.warm_start = warm_start
        self.restarts = checked_restarts(restarts)
        self.turn_radius = turn_radius  # > 0: the vehicle path model (D63)

    def plan(self, state: PlanningState) -> Plan:
        agents = tuple(range(state.n_agents))
        model = PlanModel.from_state(state, self.loss_threshold, agents=agents,
                                     turn_radius=self.turn_radius)
        rng = np.random.default_rng(state_seed(state, self.salt))
        kernels.seed(int(rng.integers(2**31 - 1)))
        mode = REACTIVE if model.n_known else FSOA
        uniforms = (model.rollout_uniforms(rng, self.samples) if mode == REACTIVE
                    else model.no_uniforms())
        starts = [[model.for_agent(a).nearest_tour()[:CAPACITY] for a in agents]]
        starts += self.warm_starts(state, model)
        alone = None
        # Theorem 6.2: never worse than planning alone. An agent alone in range (a limited
        # L_c) has no one to plan with: the joint search is then its own search already.
        if self.independent_start and len(agents) > 1:
            alone = independent_sequences(model, self.independent, mode, uniforms)
            starts.append(alone)
        start = max(starts, key=lambda seqs: model.joint_value(seqs, mode, uniforms))
        seqs0, n0 = pack(start, CAPACITY)
        best, n, value = best_of_runs(self.restarts, self.schedule.iterations, lambda its:
            kernels.anneal_joint(
                mode, seqs0, n0, CAPACITY, its, self.schedule.t_start, self.schedule.t_end,
                1.0, model.cand_x, model.cand_y, model.cand_kind, model.xs, model.ys, 0,
                model.H, model.step, model.h, model.nx, model.ny, model.k, model.pu,
                model.covered0, model.bstar, model.cumb, model.ti, model.tj, model.anchor0,
                model.alive0, np.zeros(1, dtype=np.int64), 0, uniforms, model.ths, model.rc))
        seqs = [best[a, : n[a]].copy() for a in agents]
        self.remember(state, model, seqs)
        plan = joint_plan(model, seqs, float(value), state.speed, self.name)
        if alone is not None:
            plan.info["independent_candidates"] = [[int(c) for c in s] for s in alone]
            plan.info["independent_value"] = model.joint_value(alone, mode, uniforms)
        return plan


def independent_sequences(model: PlanModel, schedule: Schedule, mode: int,
                          uniforms: np.ndarray) -> list[np.ndarray]:
    """Each agent's own best single-UAV sequence, planned as if it were alone."""
    out = []
    for a in range(model.n_agents):
        solo = model.for_agent(a)
        seq, _ = anneal_root(solo, solo.nearest_tour()[:CAPACITY], mode, schedule, uniforms)
        out.append(seq)
    return out


def joint_plan(model: PlanModel, seqs: list[np.ndarray], value: float, speed: float,
               name: str) -> Plan:
    paths, cells, monitors = [], [], []
    for a, seq in enumerate(seqs):
        pts, kinds, _ = model.vertices_from(seq, model.xs[a], model.ys[a], model.ths[a])
        start = [[model.xs[a], model.ys[a]]]
        points = np.vstack([start, pts]) if len(pts) else np.array(start * 2)
        paths.append(WaypointPath(points, speed))
        cells.append([int(model.cand_cell[c]) for c in seq])
        monitors.append([model.targets[kd] for kd in kinds if kd >= 0])
    info = {"cells": cells, "monitors": monitors, "planner": name,
            "candidates": [[int(c) for c in seq] for seq in seqs]}
    return Plan(tuple(paths), value, info)


class NonCooperativePlanner:
    """Section 6.2.3's baseline: each agent plans its own single-UAV policy as if it were
    alone (``make_single()`` builds one such planner per agent: the chapter 4 reactive
    policy for random targets, the dynamic guaranteed search for evasive ones). With
    ``own_only`` (the distributed team loop) only the planning agent (``state.self_index``)
    plans and the other entries hold the agents where they are; otherwise (one shared
    state, e.g. evasive targets) every agent's own plan is made in turn. The single-UAV
    planners are kept by mission id, not by place in the state: under a limited range the
    state holds only the agents in range, so an agent's place in it changes with its
    neighbours, and its planner must keep its own previous plan (the warm start)."""

    name = "noncooperative"

    def __init__(self, make_single, own_only: bool = True) -> None:
        self.make_single = make_single
        self.own_only = own_only
        self._single: dict[int, object] = {}

    def plan(self, state: PlanningState) -> Plan:
        me = state.self_index
        agents = [me] if self.own_only else list(range(state.n_agents))
        paths = [_hold(state.positions[a], state.speed) for a in range(state.n_agents)]
        info: dict = {"cells": [[] for _ in paths], "monitors": [[] for _ in paths]}
        value = 0.0
        ids = state.agent_ids
        for a in agents:
            if ids[a] not in self._single:
                self._single[ids[a]] = self.make_single()
            own = self._single[ids[a]].plan(replace(state, self_index=a).restricted_to((a,)))
            paths[a] = own.paths[0]
            value += own.value or 0.0
            for key in ("cells", "monitors"):
                if isinstance(own.info.get(key), list) and own.info[key]:
                    info[key][a] = own.info[key][0]
        info["planner"] = self.name
        return Plan(tuple(paths), value if not self.own_only else own.value, info)


def _hold(position: np.ndarray, speed: float) -> WaypointPath:
    p = np.asarray(position, dtype=float)
    return WaypointPath(np.vstack([p, p]), speed)
