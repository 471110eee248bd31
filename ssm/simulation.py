"""The closed loop of one mission (DESIGN.md "Data flow"), for every chapter.

Every dT (thesis sections 4.5.1 and 5.6.1): the true targets move, the vehicles fly their
paths, the belief is predicted, the vehicles' footprints measure and the belief is corrected,
the mission is scored, and whoever is due replans. What "targets", "belief" and "score" are
is the target model's (:mod:`ssm.random_targets`: probability maps and the reward, chapter 4;
:mod:`ssm.evasive_targets`: occupancy maps and the uncertainty, chapter 5); who plans and
when is the planning rule's (:mod:`ssm.team`: one planner for every agent, or each agent for
itself with its own state, chapter 6). One agent is a team of one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ssm.evasive_targets import EvasiveTargets
from ssm.grid import Grid, distance_outside, grid_for
from ssm.planners import planning_turn_radius
from ssm.planners.base import Plan, PlanningState
from ssm.random_targets import RandomTargets
from ssm.recording import EventLog, timing_stats
from ssm.replay import map_stride
from ssm.results import MissionResult
from ssm.run_folder import write_run_scenario
from ssm.scenario import Scenario
from ssm.team import CentralPlanning, TeamPlanning, planning_for
from ssm.validation import ConfigError
from ssm.vehicle import KinematicVehicle, Vehicle, VehicleFault, turn_radius_of, vehicle_label

# Independent random streams, spawned in this order from the mission's SeedSequence, so
# that e.g. the targets' motion does not depend on the planner or on the vehicles' paths.
STREAMS = ("targets_init", "targets_motion", "sensor", "agents_init", "planner")


def mission_rngs(seed: int | np.random.SeedSequence) -> dict[str, np.random.Generator]:
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return {name: np.random.default_rng(s) for name, s in zip(STREAMS, ss.spawn(len(STREAMS)))}


def initial_agents(scenario: Scenario, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Start positions (scattered at random unless given) and headings (random)."""
    a, m = scenario.arena, scenario.agents.count
    if scenario.agents.start is not None:
        pos = np.array(scenario.agents.start, dtype=float)
    else:
        pos = rng.random((m, 2)) * [a.length, a.width]
    heading = rng.uniform(-math.pi, math.pi, size=m)
    return pos, heading


def target_model(scenario: Scenario, grid: Grid, rngs: dict[str, np.random.Generator], *,
                 subjective: bool) -> RandomTargets | EvasiveTargets:
    """The scenario's target model: randomly moving (chapter 4) or evasive (chapter 5)."""
    kind = scenario.targets.kind  # the scenario checked that its planner plans for these
    if kind == "random":
        return RandomTargets(scenario, grid, rngs, subjective=subjective)
    if kind == "evasive":
        return EvasiveTargets(scenario, grid, rngs, subjective=subjective)
    raise ConfigError(f"targets.kind = '{kind}' is not a target model of this loop; "
                      "allowed: 'random', 'evasive'")


class MissionLoop:
    """One mission, stepped explicitly: :meth:`step` advances dT, :meth:`replan` plans.

    :func:`ssm.runner.run_mission` drives it (:func:`fly_to_end`); tests and benchmarks
    step it themselves. ``targets`` is the target model, ``planning`` the planning rule.
    """

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int | np.random.SeedSequence | None = None,
        vehicles: Sequence[Vehicle] | None = None,
        out_dir: str | Path | None = None,
    ) -> None:
        s = self.scenario = scenario
        self.seed = s.seed if seed is None else seed
        self.grid = grid = grid_for(s)
        self.rngs = mission_rngs(self.seed)
        self.dt, self.n_steps = s.time.dt, s.time.steps
        m = s.agents.count
        self.vehicles = list(vehicles) if vehicles is not None else [
            KinematicVehicle(s.agents.speed) for _ in range(m)]
        if len(self.vehicles) != m:
            raise ValueError(f"{len(self.vehicles)} vehicles for agents.count = {m}")
        # the vehicle path model plans at the turn of the vehicles that fly it (D63)
        self.path_radius = planning_turn_radius(
            s, lambda: max(turn_radius_of(v) for v in self.vehicles))
        # the planners are made (and their kernels compiled) before the vehicles start: an
        # autopilot's clock starts at its reset
        self.planning: CentralPlanning | TeamPlanning = planning_for(
            s, grid, self.rngs["planner"], self.path_radius)
        self.targets = target_model(s, grid, self.rngs, subjective=self.planning.subjective)
        self._start_vehicles()
        self._open_outputs(out_dir)
        self.pose_hist = np.zeros((self.n_steps + 1, s.agents.count, 3))  # x, y, course
        self.track_hist = self.pose_hist[:, :, :2]

    def _start_vehicles(self) -> None:
        """Reset the agents' vehicles at their start poses."""
        pos0, head0 = initial_agents(self.scenario, self.rngs["agents_init"])
        states = [
            v.reset(float(p[0]), float(p[1]), float(h))
            for v, p, h in zip(self.vehicles, pos0, head0)
        ]
        self.poses = np.array([[st.x, st.y, st.heading] for st in states])

    def _open_outputs(self, out_dir: str | Path | None) -> None:
        """The run folder's trace and event log, and the counters of a fresh mission."""
        s = self.scenario
        self.out = Path(out_dir) if out_dir is not None else None
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            if s.document:
                write_run_scenario(self.out, s)
        self.trace = (
            self.targets.trace_writer(self.out / "trace.csv", s.agents.count, s.targets.count,
                                      self.grid.nx)
            if self.out is not None and s.output.trace
            else None
        )
        self.log = EventLog(self.out / "events.jsonl" if self.out is not None else None)
        self.step_index = 0
        self.plan: Plan | None = None
        self.status, self.error = "completed", None
        # P_u (eq. 3.7) as each plan saw it, for the flyability report's probability mass
        self.belief_log: list[tuple[float, np.ndarray]] = []
        # the maps every MAP_PERIOD_S, for a replay of the run (ssm animate)
        self.map_log: list[tuple[float, np.ndarray]] = []
        self._map_stride = map_stride(self.dt)

    @property
    def time(self) -> float:
        return self.step_index * self.dt

    @property
    def done(self) -> bool:
        return self.step_index >= self.n_steps or self.status != "completed"

    def start(self) -> None:
        """Sense at t = 0 and make the first plan."""
        self._emit_all(self.targets.sense(0, self.poses[:, :2]))
        self._record()
        self.replan("initial")

    def step(self) -> str | None:
        """Advance one dT: move, fly, predict, sense, score; return the replanning trigger
        it raised, if any (a contingency, or the periodic one once T_p has passed)."""
        self.step_index += 1
        k, t = self.step_index, self.time
        self.targets.move(k)
        if not self._fly(t):
            return None
        self.targets.predict(k)
        self._emit_all(self.targets.sense(k, self.poses[:, :2]))
        self._record()
        return self.planning.due(k, self.targets)

    def _fly(self, t: float) -> bool:
        """Advance every vehicle by dT; a vehicle fault ends the mission at the last
        completed step (status ``vehicle_fault``, an event) and returns False."""
        try:
            states = [v.advance(self.dt) for v in self.vehicles]
        except VehicleFault as fault:
            self.step_index -= 1
            self.status, self.error = "vehicle_fault", f"{fault.kind}: {fault}"
            # when it happened, inside the step that did not complete (the vehicle's own
            # time where it knows it, else the step's end); the mission's state, and its
            # sim_time_s, stay those of the last completed step
            when = round(fault.time if fault.time is not None else t, 6)
            self.log.emit({"t": when, "event": "vehicle_fault", "kind": fault.kind,
                           "message": str(fault)})
            return False
        for a, st in enumerate(states):
            self.poses[a] = (st.x, st.y, st.heading)
        return True

    def _emit_all(self, events: list[dict[str, Any]]) -> None:
        for ev in events:
            self.log.emit(ev)

    def planning_state(self, trigger: str, agent: int | None = None) -> PlanningState:
        """The subjective state s_t a planner sees now: the mission's, or agent a's own
        (chapter 6: agents that plan for themselves)."""
        if agent is not None and not self.planning.subjective:
            raise ValueError(f"agent = {agent}: one planner plans for every agent of this "
                             "mission, from the mission's state; allowed: agent = None")
        return self.targets.planning_state(trigger, self.step_index, self.poses, agent)

    def replan(self, trigger: str) -> Plan:
        """Plan from the current state and hand each agent that planned its path."""
        k = self.step_index
        plan_round = self.planning.plan(trigger, k, self.poses, self.targets)
        for a in plan_round.planned:
            self.vehicles[a].follow(plan_round.plan.paths[a])
        plan = plan_round.plan
        self.plan = plan
        self.targets.planned(k, plan_round, self.vehicles)
        if self.out is not None:
            p_unknown = self.targets.belief_map()
            if p_unknown is not None:
                self.belief_log.append((self.time, np.asarray(p_unknown, dtype=np.float32)))
        self.log.emit({
            "t": round(self.time, 6),
            "event": "replan",
            "trigger": trigger,
            **plan_round.timing,
            "value": plan.value,
            "paths": [np.round(p.points, 3) for p in plan.paths],
            **plan.info,
        })
        return plan

    def _record(self) -> None:
        k = self.step_index
        self.pose_hist[k] = self.poses
        self.targets.record(k, self.time, self.poses, self.trace)
        if self.out is not None and (k % self._map_stride == 0 or k == self.n_steps):
            self.map_log.append((self.time, self.targets.replay_map()))

    def close(self) -> None:
        if self.trace is not None:
            self.trace.close()
        self.log.close()

    def summary(self, wall_time: float) -> dict[str, Any]:
        """summary.json: what ran and how it ended, the target model's metrics, then the
        flight and planning figures."""
        s, log, last = self.scenario, self.log, self.step_index
        xy = self.track_hist[1 : last + 1]
        outside = distance_outside(xy, self.grid.length, self.grid.width) > 0
        return {
            "scenario": s.name,
            "source": s.source,
            "planner": s.planner.name,
            "vehicle": vehicle_label(self.vehicles),  # what flew (the scenario's if built by it)
            "turn_radius_m": max(turn_radius_of(v) for v in self.vehicles),
            "path_model": s.planner.path_model,
            "path_radius_m": self.path_radius,
            "seed": _seed_repr(self.seed),
            "status": self.status,
            "error": self.error,
            "agents": s.agents.count,
            "targets": s.targets.count,
            "sim_time_s": last * self.dt,
            "steps": last,
            **self.targets.metrics(last, log),
            # the share of steps each agent flew outside the arena (it senses there only the
            # cells its footprint overlaps, D64)
            "outside_arena_fraction": (outside.mean(axis=0).round(6).tolist()
                                       if len(xy) else [0.0] * s.agents.count),
            "first_detection_s": self.targets.first_detection,
            "replans": log.counts.get("replan", 0),
            "replans_by_trigger": dict(sorted(log.replan_triggers.items())),
            "planning_time_s": timing_stats(log.planning_times),
            "planning_cpu_s": timing_stats(log.planning_cpu_times),
            "wall_time_s": wall_time,
        }

    def result(self, wall_time: float) -> MissionResult:
        k, last = self.step_index, self.step_index + 1
        h = self.targets.histories(k)
        return MissionResult(
            self.summary(wall_time), self.out, np.arange(last) * self.dt, h["belief"],
            h["known"], h["reward"], poses=self.pose_hist[:last],
            target_cells=h["target_cells"],
            estimate_cells=h["estimate_cells"], events=self.log.records)


def fly_to_end(loop: MissionLoop, on_step: Callable[[], None] | None = None) -> MissionLoop:
    """Start ``loop`` and step it to the end, replanning on every trigger but the last
    step's: nothing would fly that plan (D53). ``on_step`` is called after each step."""
    loop.start()
    while not loop.done:
        trigger = loop.step()
        if trigger is not None and not loop.done:
            loop.replan(trigger)
        if on_step is not None:
            on_step()
    return loop


def _seed_repr(seed: int | np.random.SeedSequence) -> Any:
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": seed.entropy, "spawn_key": list(seed.spawn_key)}
    return seed
