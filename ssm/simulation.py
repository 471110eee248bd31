"""The closed loop of one mission (DESIGN.md "Data flow").

Every dT: the true targets move (eq. 3.2-3.3), the vehicles fly their paths, the maps are
predicted (eq. 3.4), the vehicles' footprints measure (eq. 3.1), the maps are corrected
(eq. 3.5-3.6), known/unknown bookkeeping runs, the reward R = sum of B over known targets is
scored (section 4.2), and the planner re-plans on a contingency (a new detection or a loss)
or when T_p has passed since the last plan (section 4.5.1).

Evasive targets (chapter 5, ``targets.kind = 'evasive'``) run in :class:`EvasiveMissionLoop`
(``MissionLoop(...)`` returns one for such a scenario): the truth is the foresight evaders of
:mod:`ssm.evader`, the belief the worst-case occupancy maps of :mod:`ssm.occupancy`, the
reward R = -sum E, and the pursuer re-plans on an unpredicted detection or evasion or when
T_p has passed (section 5.6.1).
"""

from __future__ import annotations

import math
import time as wallclock
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ssm.belief import ProbabilityMaps, TargetTracks, degrade_function
from ssm.grid import Grid, distance_outside, grid_for
from ssm.planners import KnownTarget, Plan, PlanningState, make_planner
from ssm.planners.base import timed_plan
from ssm.recording import EventLog, TraceWriter, timing_stats, write_json
from ssm.run_folder import write_run_scenario
from ssm.scenario import Scenario
from ssm.sensor import sensor_for
from ssm.targets import move_table, scatter_targets
from ssm.validation import ConfigError
from ssm.vehicle import KinematicVehicle, Vehicle, VehicleFault

# Independent random streams, spawned in this order from the mission's SeedSequence, so
# that e.g. the targets' motion does not depend on the planner or on the vehicles' paths.
STREAMS = ("targets_init", "targets_motion", "sensor", "agents_init", "planner")


@dataclass
class Snapshot:
    """The state drawn in an arena figure (like Fig. 3.2)."""

    time: float
    p_unknown: np.ndarray
    positions: np.ndarray
    true_cells: np.ndarray
    known: np.ndarray
    x_hat: np.ndarray
    paths: list[np.ndarray]
    tracks: np.ndarray  # (steps, m, 2) flown positions up to ``time``


@dataclass
class MissionResult:
    summary: dict[str, Any]
    out_dir: Path | None
    times: np.ndarray = field(repr=False)
    belief: np.ndarray = field(repr=False)  # (steps + 1, n) belief probability, 0 if unknown
    known: np.ndarray = field(repr=False)  # (steps + 1, n)
    reward: np.ndarray = field(repr=False)  # (steps + 1,)
    snapshot: Snapshot | None = field(default=None, repr=False)
    occupancy: OccupancyRecord | None = field(default=None, repr=False)  # evasive targets


@dataclass
class OccupancyRecord:
    """What the chapter 5 figures draw (like Fig. 5.1-5.6): the occupancy maps, players and
    plans at a few snapshot steps, and every player's track."""

    snap_steps: list[int]
    snap_maps: list[np.ndarray]  # (n, n_cells) bool each
    snap_paths: list[list[np.ndarray]]  # the pursuers' current plans then
    target_cells: np.ndarray  # (steps + 1, n) true evader cells
    seen: np.ndarray  # (steps + 1, n)
    uncertainty: np.ndarray  # (steps + 1, n) E_lambda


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


class MissionLoop:
    """One mission, stepped explicitly: :meth:`step` advances dT, :meth:`replan` plans.

    :func:`run_mission` drives it; benchmarks and the MAVLink loop (which runs on the
    autopilot's clock) can drive it themselves.
    """

    def __new__(cls, scenario: Scenario, **kwargs: Any):
        if cls is MissionLoop:
            from ssm.team_loop import TeamEvasiveMissionLoop, TeamMissionLoop, is_team_mission

            team = is_team_mission(scenario)  # chapter 6: agents planning for themselves
            if scenario.targets.kind == "evasive":  # chapter 5: its own loop
                cls = TeamEvasiveMissionLoop if team else EvasiveMissionLoop
            elif team:
                cls = TeamMissionLoop
        return super().__new__(cls)

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int | np.random.SeedSequence | None = None,
        vehicles: Sequence[Vehicle] | None = None,
        out_dir: str | Path | None = None,
    ) -> None:
        if scenario.targets.kind != "random":
            raise ConfigError(
                f"targets.kind = '{scenario.targets.kind}' is not a target model of this loop; "
                "allowed: 'random', 'evasive'"
            )
        s = self.scenario = scenario
        self.seed = s.seed if seed is None else seed
        self.grid = grid = grid_for(s)
        self.rngs = mission_rngs(self.seed)
        self.dt, self.n_steps = s.time.dt, s.time.steps
        m, n = s.agents.count, s.targets.count

        self.table = move_table(grid, s.targets.p_stay)
        if s.targets.initial is not None:
            self.true_cells = grid.cells_at(np.array(s.targets.initial))
        else:
            self.true_cells = scatter_targets(grid, n, self.rngs["targets_init"])
        self.maps = ProbabilityMaps(self.table, n)
        self.tracks = TargetTracks(n, grid, s.belief.loss_threshold)
        if s.targets.prior == "known":
            self.maps.collapse(self.true_cells)
            self.tracks.start_known(self.true_cells)
        self.sensor = sensor_for(s)
        self.planner = make_planner(s, grid, self.rngs["planner"])
        horizon_steps = round(s.planner.horizon / self.dt)
        self.degrade = degrade_function(grid, s.targets.p_stay, self.n_steps + horizon_steps)

        self._start_vehicles(vehicles)
        self._open_outputs(out_dir, TraceWriter)
        self.belief_hist = np.zeros((self.n_steps + 1, n))
        self.known_hist = np.zeros((self.n_steps + 1, n), dtype=bool)
        self.reward_hist = np.zeros(self.n_steps + 1)
        self.track_hist = np.zeros((self.n_steps + 1, m, 2))

    def _start_vehicles(self, vehicles: Sequence[Vehicle] | None) -> None:
        """The agents' vehicles (kinematic unless given), reset at their start poses."""
        s, m = self.scenario, self.scenario.agents.count
        if vehicles is None:
            vehicles = [KinematicVehicle(s.agents.speed) for _ in range(m)]
        if len(vehicles) != m:
            raise ValueError(f"{len(vehicles)} vehicles for agents.count = {m}")
        self.vehicles = list(vehicles)
        pos0, head0 = initial_agents(s, self.rngs["agents_init"])
        states = [
            v.reset(float(p[0]), float(p[1]), float(h))
            for v, p, h in zip(self.vehicles, pos0, head0)
        ]
        self.poses = np.array([[st.x, st.y, st.heading] for st in states])

    def _open_outputs(self, out_dir: str | Path | None, trace_writer) -> None:
        """The run folder's trace and event log, and the counters of a fresh mission."""
        s = self.scenario
        self.out = Path(out_dir) if out_dir is not None else None
        if self.out is not None:
            self.out.mkdir(parents=True, exist_ok=True)
            if s.document:
                write_run_scenario(self.out, s)
        self.trace = (
            trace_writer(self.out / "trace.csv", s.agents.count, s.targets.count, self.grid.nx)
            if self.out is not None and s.output.trace
            else None
        )
        self.log = EventLog(self.out / "events.jsonl" if self.out is not None else None)
        self.step_index = 0
        self.t_plan = 0.0
        self.plan: Plan | None = None
        self.status, self.error = "completed", None
        self.first_detection: float | None = None
        # P_u (eq. 3.7) as each plan saw it, for the flyability report's probability mass
        self.belief_log: list[tuple[float, np.ndarray]] = []

    @property
    def time(self) -> float:
        return self.step_index * self.dt

    @property
    def done(self) -> bool:
        return self.step_index >= self.n_steps or self.status != "completed"

    def start(self) -> None:
        """Sense at t = 0 and make the first plan."""
        self._emit_all(self._sense(0.0))
        self._record()
        self.replan("initial")

    def step(self) -> str | None:
        """Advance one dT; return the replanning trigger it raised, if any (a new detection
        or a loss, or ``"period"`` once T_p has passed since the last plan)."""
        self.step_index += 1
        t = self.time
        self.true_cells = self.table.step(self.true_cells, self.rngs["targets_motion"].random(
            len(self.true_cells)))
        if not self._fly(t):
            return None
        self.maps.predict()
        events = self._sense(t)
        self._emit_all(events)
        self._record()
        return self._trigger(t, events)

    def _trigger(self, t: float, events: list[dict[str, Any]]) -> str | None:
        """Section 4.5.1's replanning rule: a contingency (a detection or a loss; a
        re-detection is not one), or T_p since the last plan."""
        contingency = next((e["event"] for e in events if e["event"] != "redetection"), None)
        if contingency is not None:
            return contingency
        if t - self.t_plan >= self.scenario.planner.replan_period - 1e-9:
            return "period"
        return None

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

    def _sense(self, t: float) -> list[dict[str, Any]]:
        grid, true_cells = self.grid, self.true_cells
        centres = grid.sensing_centres(self.poses[:, :2])
        delta = grid.footprint_union(centres)
        inside = grid.in_footprint(true_cells, centres)
        reports = self.sensor.measure(true_cells, inside, delta, self.rngs["sensor"])
        self.maps.correct(delta, reports, self.sensor)
        return self._event_records(t, self.tracks.update(t, reports, centres, self.maps),
                                   centres, inside)

    def _event_records(self, t: float, track_events, agent_cells: np.ndarray,
                       inside: np.ndarray) -> list[dict[str, Any]]:
        """The events.jsonl records of one step's detections, re-detections and losses
        (``agent_cells``: the footprint centres, :meth:`Grid.sensing_centres`)."""
        grid = self.grid
        events = []
        for ev in track_events:
            record: dict[str, Any] = {
                "t": round(t, 6),
                "event": ev.kind,
                "target": ev.target,
                "cell": [int(ev.cell % grid.nx), int(ev.cell // grid.nx)],
            }
            if ev.kind == "loss":
                record["reason"] = ev.reason
            else:
                record["agent"] = _detecting_agent(grid, ev.cell, agent_cells)
                record["false"] = bool(not inside[ev.target])
                if ev.kind == "detection" and self.first_detection is None:
                    self.first_detection = t
            events.append(record)
        return events

    def planning_state(self, trigger: str, maps: ProbabilityMaps | None = None,
                       tracks: TargetTracks | None = None, self_index: int = 0
                       ) -> PlanningState:
        """The subjective state s_t a planner sees: the loop's own belief, or the given maps
        and tracks (one agent's own state, chapter 6)."""
        maps = self.maps if maps is None else maps
        tracks = self.tracks if tracks is None else tracks
        t, s = self.time, self.scenario
        return PlanningState(
            time=t,
            grid=self.grid,
            dt=self.dt,
            horizon=s.planner.horizon,
            speed=s.agents.speed,
            positions=self.poses[:, :2].copy(),
            headings=self.poses[:, 2].copy(),
            p_unknown=maps.unknown_map(tracks.known),
            known=tuple(
                KnownTarget(int(lam), int(tracks.x_hat[lam]), t - tracks.detected_at[lam],
                            float(tracks.belief[lam]))
                for lam in np.flatnonzero(tracks.known)
            ),
            degrade=self.degrade,
            trigger=trigger,
            self_index=self_index,
        )

    def replan(self, trigger: str) -> Plan:
        """Plan from the current state and hand each vehicle its path."""
        state = self.planning_state(trigger)
        plan, elapsed, cpu = timed_plan(self.planner, state)
        if len(plan.paths) != len(self.vehicles):
            raise RuntimeError(
                f"planner returned {len(plan.paths)} paths for {len(self.vehicles)} agents"
            )
        for v, path in zip(self.vehicles, plan.paths):
            v.follow(path)
        self.plan, self.t_plan = plan, self.time
        self._log_belief(state.p_unknown)
        self.log.emit({
            "t": round(self.time, 6),
            "event": "replan",
            "trigger": trigger,
            "planning_time_s": elapsed,
            "planning_cpu_s": cpu,
            "value": plan.value,
            "paths": [np.round(p.points, 3) for p in plan.paths],
            **plan.info,
        })
        return plan

    def _log_belief(self, p_unknown: np.ndarray) -> None:
        if self.out is not None and self.scenario.targets.kind == "random":
            self.belief_log.append((self.time, np.asarray(p_unknown, dtype=np.float32)))

    def _record(self) -> None:
        k, tracks = self.step_index, self.tracks
        self.reward_hist[k] = tracks.reward()
        self.belief_hist[k] = tracks.belief
        self.known_hist[k] = tracks.known
        self.track_hist[k] = self.poses[:, :2]
        if self.trace is not None:
            self.trace.write(k, self.time, self.reward_hist[k], self.poses, self.true_cells,
                             tracks.known, tracks.x_hat, tracks.belief)

    def close(self) -> None:
        if self.trace is not None:
            self.trace.close()
        self.log.close()

    def summary(self, wall_time: float) -> dict[str, Any]:
        log, last = self.log, self.step_index
        done = slice(1, last + 1)
        return {
            **self._summary_head(),
            "average_reward": float(self.reward_hist[done].mean()) if last else 0.0,
            "mean_known": float(self.known_hist[done].sum(axis=1).mean()) if last else 0.0,
            "detections": log.counts.get("detection", 0),
            "redetections": log.counts.get("redetection", 0),
            "losses": log.counts.get("loss", 0),
            "losses_by_reason": dict(sorted(log.loss_reasons.items())),
            "targets_detected": int(np.any(self.known_hist[: last + 1], axis=0).sum()),
            **self._summary_tail(wall_time),
        }

    def _summary_head(self) -> dict[str, Any]:
        """The summary's keys that every loop shares: what ran, and how it ended."""
        s = self.scenario
        return {
            "scenario": s.name,
            "source": s.source,
            "planner": s.planner.name,
            "vehicle": s.agents.vehicle,
            "path_model": s.planner.path_model,
            "path_radius_m": _path_radius(s),
            "seed": _seed_repr(self.seed),
            "status": self.status,
            "error": self.error,
            "agents": s.agents.count,
            "targets": s.targets.count,
            "sim_time_s": self.step_index * self.dt,
            "steps": self.step_index,
        }

    def _summary_tail(self, wall_time: float) -> dict[str, Any]:
        log = self.log
        xy = self.track_hist[1 : self.step_index + 1]
        outside = distance_outside(xy, self.grid.length, self.grid.width) > 0
        return {
            # the share of steps each agent flew outside the arena (sensing there is clamped
            # to the edge cells, ssm/grid.py; the flyability check does not clamp)
            "outside_arena_fraction": (outside.mean(axis=0).round(6).tolist()
                                       if len(xy) else [0.0] * self.scenario.agents.count),
            "first_detection_s": self.first_detection,
            "replans": log.counts.get("replan", 0),
            "replans_by_trigger": dict(sorted(log.replan_triggers.items())),
            "planning_time_s": timing_stats(log.planning_times),
            "planning_cpu_s": timing_stats(log.planning_cpu_times),
            "wall_time_s": wall_time,
        }

    def result(self, wall_time: float) -> MissionResult:
        last = self.step_index + 1
        snapshot = Snapshot(
            time=self.time,
            p_unknown=self.maps.unknown_map(self.tracks.known),
            positions=self.poses[:, :2].copy(),
            true_cells=self.true_cells.copy(),
            known=self.tracks.known.copy(),
            x_hat=self.tracks.x_hat.copy(),
            paths=[p.points for p in self.plan.paths] if self.plan else [],
            tracks=self.track_hist[:last],
        )
        return MissionResult(
            self.summary(wall_time), self.out, np.arange(last) * self.dt,
            self.belief_hist[:last], self.known_hist[:last], self.reward_hist[:last], snapshot,
        )


class EvasiveMissionLoop(MissionLoop):
    """The closed loop for evasive targets (chapter 5, section 5.6.1).

    Every dT: the foresight evaders move (they know the pursuers' current plan, definition
    5.1), the vehicles fly, the occupancy maps are predicted (eq. 3.10) and corrected by the
    footprints' measurements (eq. 3.11-3.12), the evaders learn who was seen, and the reward
    R = -sum_lambda E_lambda is scored. The pursuer re-plans when what it sees differs from
    what its plan predicted (an *unpredicted detection or evasion*: a target seen where the
    plan did not push its map to clear, or not seen where it did), or when T_p has passed since
    the last plan ("horizon"; T_p <= T).

    Events: ``detection`` (a target becomes seen), ``escape`` (it leaves the footprints),
    ``replan``. The per-step history keeps E per target; ``summary()`` adds
    ``average_uncertainty`` (the mean over the steps of sum E) and ``escapes``.
    """

    SNAPSHOTS = 6  # occupancy-map panels in the case-study figure

    def __init__(
        self,
        scenario: Scenario,
        *,
        seed: int | np.random.SeedSequence | None = None,
        vehicles: Sequence[Vehicle] | None = None,
        out_dir: str | Path | None = None,
    ) -> None:
        from ssm.evader import ForesightEvaders
        from ssm.occupancy import OccupancyMaps, occupancy_model
        from ssm.planners import check_planner_targets
        from ssm.recording import EvasiveTraceWriter

        s = self.scenario = scenario
        self.seed = s.seed if seed is None else seed
        self.grid = grid = grid_for(s)
        self.rngs = mission_rngs(self.seed)
        self.dt, self.n_steps = s.time.dt, s.time.steps
        m, n = s.agents.count, s.targets.count
        check_planner_targets(s.planner.name, "evasive")
        self.occupancy_model = model = occupancy_model(grid, s.targets.speed, self.dt)

        if s.targets.initial is not None:
            self.true_cells = grid.cells_at(np.array(s.targets.initial))
        else:
            self.true_cells = scatter_targets(grid, n, self.rngs["targets_init"])
        if s.targets.prior == "known":  # section 5.6.1: "initial locations are known"
            self.maps = OccupancyMaps.at_cells(model, self.true_cells)
        else:
            self.maps = OccupancyMaps.everywhere(model, n)
        self.evaders = ForesightEvaders(model, self.true_cells, rng=self.rngs["targets_motion"])
        self.sensor = sensor_for(s)
        self.planner = make_planner(s, grid, self.rngs["planner"])
        self.horizon_steps = round(s.planner.horizon / self.dt)

        self._start_vehicles(vehicles)
        self._open_outputs(out_dir, EvasiveTraceWriter)
        self.seen = np.zeros(n, dtype=bool)  # reported seen at the current step
        self.predicted = np.zeros((0, n), dtype=bool)  # the plan's predicted seen, per step
        self.step_plan = 0
        self.seen_hist = np.zeros((self.n_steps + 1, n), dtype=bool)
        self.e_hist = np.zeros((self.n_steps + 1, n), dtype=np.int64)
        self.cells_hist = np.zeros((self.n_steps + 1, n), dtype=np.int64)
        self.reward_hist = np.zeros(self.n_steps + 1)
        self.track_hist = np.zeros((self.n_steps + 1, m, 2))
        self.snap_steps = sorted({round(i * self.n_steps / (self.SNAPSHOTS - 1))
                                  for i in range(self.SNAPSHOTS)})
        self.snapshots: list[tuple[int, np.ndarray, list[np.ndarray]]] = []

    def start(self) -> None:
        self._emit_all(self._sense(0))
        self._record()
        self.replan("initial")
        self._snapshot()

    def step(self) -> str | None:
        self.step_index += 1
        k, t = self.step_index, self.time
        self.true_cells = self.evaders.move(k)
        if not self._fly(t):
            return None
        self.maps.predict(k)
        self._emit_all(self._sense(k))
        self._record()
        trigger = self._replan_trigger(k, t)
        if k in self.snap_steps and trigger is None:
            self._snapshot()
        return trigger

    def _replan_trigger(self, k: int, t: float) -> str | None:
        """Section 5.6.1's replanning rule at step ``k``: an unpredicted detection or evasion
        (against what the plan predicted, :func:`ssm.occupancy.predicted_seen`), or T_p
        since the last plan."""
        return unpredicted(self.seen, self.predicted, k - self.step_plan) or (
            "horizon" if t - self.t_plan >= self.scenario.planner.replan_period - 1e-9
            else None)

    def _sense(self, k: int) -> list[dict[str, Any]]:
        from ssm.sensor import NOT_SEEN

        grid, cells = self.grid, self.true_cells
        t = k * self.dt
        agent_cells, delta, inside, reports = self._measure(k)
        self.maps.correct(delta, reports)
        self.evaders.observe(k, inside, agent_cells)
        seen = reports != NOT_SEEN
        events = []
        for lam in np.flatnonzero(seen != self.seen):
            record: dict[str, Any] = {"t": round(t, 6), "target": int(lam),
                                      "cell": [int(cells[lam] % grid.nx),
                                               int(cells[lam] // grid.nx)]}
            if seen[lam]:
                record["event"] = "detection"
                record["agent"] = _detecting_agent(grid, int(reports[lam]), agent_cells)
                record["false"] = bool(not inside[lam])
                if self.first_detection is None:
                    self.first_detection = t
            else:
                record["event"] = "escape"
            events.append(record)
        self.seen = seen
        return events

    def _measure(self, k: int):
        """This step's measurement of the union footprint: (agent cells, Delta, which
        targets are inside it, the reports)."""
        grid, cells = self.grid, self.true_cells
        agent_cells = grid.sensing_centres(self.poses[:, :2])
        delta = grid.footprint_union(agent_cells)
        inside = grid.in_footprint(cells, agent_cells)
        return agent_cells, delta, inside, self.sensor.measure(cells, inside, delta,
                                                               self.rngs["sensor"])

    def planning_state(self, trigger: str, maps=None) -> PlanningState:
        from ssm.planners.dynamic import EvasivePlanningState

        s = self.scenario
        return EvasivePlanningState(
            time=self.time, grid=self.grid, dt=self.dt, horizon=s.planner.horizon,
            speed=s.agents.speed, positions=self.poses[:, :2].copy(),
            headings=self.poses[:, 2].copy(),
            p_unknown=(self.maps if maps is None else maps).maps.any(axis=0).astype(float),
            known=(),
            degrade=np.ones(1), trigger=trigger,
            maps=(self.maps if maps is None else maps).copy(), step=self.step_index,
        )

    def replan(self, trigger: str) -> Plan:
        plan = super().replan(trigger)
        self._after_plan(plan)
        return plan

    def _after_plan(self, plan: Plan) -> None:
        """What a new plan changes: the predicted detections and the evaders' foresight."""
        cells = self._pursuer_cells(plan)
        self.step_plan = self.step_index
        self.predicted = self._mission_prediction(cells)
        self.evaders.set_pursuer_plan(self.step_index, cells)
        if self.step_index in self.snap_steps and self.step_index > 0:
            self._snapshot()

    def _mission_prediction(self, cells: np.ndarray) -> np.ndarray:
        """What the pursuers along ``cells`` are predicted to see at each step (5.6.1)."""
        from ssm.occupancy import predicted_seen

        return predicted_seen(self.maps, cells, self.step_index)

    def _pursuer_cells(self, plan: Plan) -> np.ndarray:
        """The pursuers' footprint centres at the next H steps (what the foresight evaders
        know, definition 5.1): where the vehicles will fly if they all can say
        (:class:`ssm.vehicle.Forecasting`; sensing physically, D64), else their plans' paths
        flown as the kinematic vehicle flies them (:meth:`_planned_cells`; D65)."""
        from ssm.vehicle import Forecasting

        if not all(isinstance(v, Forecasting) for v in self.vehicles):
            return self._planned_cells(plan)
        xy = np.stack([v.forecast(self.dt, self.horizon_steps) for v in self.vehicles], axis=1)
        codes = self.grid.sensing_centres(xy.reshape(-1, 2))
        return codes.reshape(self.horizon_steps, len(self.vehicles))

    def _planned_cells(self, plan: Plan) -> np.ndarray:
        """The cells of the kinematic vehicle flying the plan's paths at the next H steps."""
        from ssm.occupancy import planned_cells

        return planned_cells(self.grid, plan.paths, self.dt, self.horizon_steps)

    def _snapshot(self) -> None:
        k = self.step_index
        if k in self.snap_steps and all(k != s for s, _, _ in self.snapshots):
            paths = [p.points.copy() for p in self.plan.paths] if self.plan else []
            self.snapshots.append((k, self.maps.maps.copy(), paths))

    def _record(self) -> None:
        k = self.step_index
        e = self.maps.uncertainty()
        self.e_hist[k] = e
        self.reward_hist[k] = -float(e.sum())
        self.seen_hist[k] = self.seen
        self.cells_hist[k] = self.true_cells
        self.track_hist[k] = self.poses[:, :2]
        if self.trace is not None:
            self.trace.write(k, self.time, self.poses, self.true_cells, self.seen, e)

    def summary(self, wall_time: float) -> dict[str, Any]:
        s, log, last = self.scenario, self.log, self.step_index
        done = slice(1, last + 1)
        total = self.e_hist[done].sum(axis=1)
        return {
            **self._summary_head(),
            "target_kind": "evasive",
            "evader_speed": s.targets.speed,
            "crossing_steps": self.occupancy_model.tx,
            "average_reward": -float(total.mean()) if last else 0.0,
            "average_uncertainty": float(total.mean()) if last else 0.0,
            "final_uncertainty": int(self.e_hist[last].sum()),
            "mean_known": float(self.seen_hist[done].sum(axis=1).mean()) if last else 0.0,
            "detections": log.counts.get("detection", 0),
            "redetections": 0,
            "escapes": log.counts.get("escape", 0),
            "losses": 0,
            "losses_by_reason": {},
            "targets_detected": int(np.any(self.seen_hist[: last + 1], axis=0).sum()),
            "evader_replans": self.evaders.replans,
            **self._summary_tail(wall_time),
        }

    def result(self, wall_time: float) -> MissionResult:
        last = self.step_index + 1
        if all(k != self.step_index for k, _, _ in self.snapshots):
            paths = [p.points.copy() for p in self.plan.paths] if self.plan else []
            self.snapshots.append((self.step_index, self.maps.maps.copy(), paths))
        snaps = sorted(self.snapshots, key=lambda x: x[0])
        snapshot = Snapshot(
            time=self.time,
            p_unknown=self.maps.maps.sum(axis=0).astype(float),
            positions=self.poses[:, :2].copy(),
            true_cells=self.true_cells.copy(),
            known=self.seen.copy(),
            x_hat=self.true_cells.copy(),
            paths=[p.points for p in self.plan.paths] if self.plan else [],
            tracks=self.track_hist[:last],
        )
        record = OccupancyRecord(
            [k for k, _, _ in snaps], [mp for _, mp, _ in snaps], [p for _, _, p in snaps],
            self.cells_hist[:last], self.seen_hist[:last], self.e_hist[:last],
        )
        return MissionResult(
            self.summary(wall_time), self.out, np.arange(last) * self.dt,
            self.e_hist[:last].astype(float), self.seen_hist[:last], self.reward_hist[:last],
            snapshot, record,
        )


def unpredicted(seen: np.ndarray, predicted: np.ndarray, s: int) -> str | None:
    """``"detection"`` if a target is seen that the plan did not predict to be seen at its
    step ``s`` (its map not pushed to clear), ``"evasion"`` if one predicted to be seen is
    not, else None (section 5.6.1)."""
    expected = predicted[s - 1] if 1 <= s <= len(predicted) else np.zeros_like(seen)
    if (seen & ~expected).any():
        return "detection"
    if (~seen & expected).any():
        return "evasion"
    return None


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


def run_mission(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    vehicles: Sequence[Vehicle] | None = None,
    out_dir: str | Path | None = None,
    progress: bool = False,
) -> MissionResult:
    """Run one mission of ``scenario``; with ``out_dir`` write the run folder there.

    ``vehicles`` (one per agent) default to the thesis's kinematic vehicle; the composition
    root (:mod:`ssm.build`) makes Dubins, JSBSim or MAVLink ones. ``seed`` defaults to the
    scenario's.
    """
    wall0 = wallclock.perf_counter()
    loop = MissionLoop(scenario, seed=seed, vehicles=vehicles, out_dir=out_dir)
    bar = _progress(loop.n_steps, progress)
    try:
        fly_to_end(loop, on_step=None if bar is None else lambda: bar.update(1))
    finally:
        if bar is not None:
            bar.close()
        loop.close()
    result = loop.result(wallclock.perf_counter() - wall0)
    out = loop.out
    if out is not None:
        outputs = ["events.jsonl", "summary.json"] + (["trace.csv"] if loop.trace else [])
        if (out / "scenario.json").is_file():
            outputs.append("scenario.json")
        if loop.belief_log:
            np.savez_compressed(out / "beliefs.npz",
                                t=np.array([t for t, _ in loop.belief_log]),
                                p_unknown=np.stack([p for _, p in loop.belief_log]))
            outputs.append("beliefs.npz")
        if scenario.output.figures:
            from ssm.figures import write_mission_figures  # matplotlib only when drawing

            outputs += write_mission_figures(result, loop.grid, out)
        result.summary["outputs"] = sorted(outputs)
        write_json(out / "summary.json", result.summary)
    return result


def _detecting_agent(grid: Grid, cell: int, agent_cells: np.ndarray) -> int:
    """The first agent whose footprint contains ``cell`` (-1 if none); ``agent_cells`` are
    the footprint centres (centre codes, :meth:`Grid.sensing_centres`)."""
    hits = np.flatnonzero(np.all(np.abs(grid.centres_ij(agent_cells) - grid.ij(cell)) <= grid.k,
                                 axis=1))
    return int(hits[0]) if len(hits) else -1


def _path_radius(scenario: Scenario) -> float:
    """The turning radius the planners planned at (0: agile; D63)."""
    from ssm.build import planning_turn_radius

    return planning_turn_radius(scenario)


def _seed_repr(seed: int | np.random.SeedSequence) -> Any:
    if isinstance(seed, np.random.SeedSequence):
        return {"entropy": seed.entropy, "spawn_key": list(seed.spawn_key)}
    return seed


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="mission", mininterval=0.5, leave=False)
