"""Evasive targets as the closed loop sees them (thesis chapters 3.3.2, 5 and 6.3).

The truth is the foresight evaders of :mod:`ssm.evader` (they know the pursuers' current plan,
definition 5.1); the belief is the worst-case occupancy maps of :mod:`ssm.occupancy`
(eq. 3.10-3.12); the metric is the uncertainty E, the reward R = -sum_lambda E_lambda. A
pursuer re-plans when what it sees differs from what its plan predicted (an *unpredicted
detection or evasion*, section 5.6.1) or when T_p has passed ("horizon").

When a team plans for itself (section 6.3 with section 6.5's range) each pursuer keeps its own
occupancy maps, fed with its group's measurements, and checks its own plan's prediction: a
cooperative one its group's sightings along the joint plan it made for them (D50), a
non-cooperative one its own sensor along its own path (D52). Cooperative pursuers with an
unlimited range hold one state and fly one joint plan, so they replan together on the
mission's view, as one pursuer does.

Events: ``detection`` (a target becomes seen), ``escape`` (it leaves the footprints).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ssm.communication import combine, measure_each, neighbours
from ssm.evader import ForesightEvaders
from ssm.grid import Grid
from ssm.occupancy import OccupancyMaps, occupancy_model, planned_cells, predicted_seen
from ssm.planners.base import PlanningState
from ssm.planners.dynamic import EvasivePlanningState
from ssm.recording import EvasiveTraceWriter, EventLog
from ssm.scenario import Scenario
from ssm.sensor import NOT_SEEN, sensor_for
from ssm.targets import initial_cells
from ssm.vehicle import Forecasting


class EvasiveTargets:
    """Truth, occupancy maps, sensing and uncertainty of evasive targets."""

    periodic = "horizon"  # the trigger name of a replan after T_p (section 5.6.1)
    trace_writer = EvasiveTraceWriter

    def __init__(self, scenario: Scenario, grid: Grid, rngs: dict[str, np.random.Generator],
                 *, subjective: bool) -> None:
        s = self.scenario = scenario
        self.grid, self.rngs, self.dt = grid, rngs, s.time.dt
        m, n, steps = s.agents.count, s.targets.count, s.time.steps
        self.occupancy_model = model = occupancy_model(grid, s.targets.speed, self.dt)
        self.true_cells = initial_cells(s.targets, grid, rngs["targets_init"])
        if s.targets.prior == "known":  # section 5.6.1: "initial locations are known"
            self.maps = OccupancyMaps.at_cells(model, self.true_cells)
        else:
            self.maps = OccupancyMaps.everywhere(model, n)
        self.evaders = ForesightEvaders(model, self.true_cells, rng=rngs["targets_motion"])
        self.sensor = sensor_for(s)
        self.horizon_steps = round(s.planner.horizon / self.dt)
        self.seen = np.zeros(n, dtype=bool)  # reported seen at the current step
        self.predicted = np.zeros((0, n), dtype=bool)  # the plan's predicted seen, per step

        self.subjective = subjective
        self.cooperative = s.planner.name == "cooperative"
        self.agent_maps = [self.maps.copy() for _ in range(m)] if subjective else []
        self.own_triggers = subjective and not (
            self.cooperative and math.isinf(s.agents.comm_range))
        self.agent_seen = np.zeros((m, n), dtype=bool)  # this step, as each one checks it
        self.agent_predicted = [np.zeros((0, n), dtype=bool) for _ in range(m)]

        self.first_detection: float | None = None
        self.seen_hist = np.zeros((steps + 1, n), dtype=bool)
        self.e_hist = np.zeros((steps + 1, n), dtype=np.int64)
        self.cells_hist = np.zeros((steps + 1, n), dtype=np.int64)
        self.reward_hist = np.zeros(steps + 1)

    @property
    def replans_together(self) -> bool:
        return not self.own_triggers

    def move(self, k: int) -> None:
        """The foresight evaders' step (definition 5.1)."""
        self.true_cells = self.evaders.move(k)

    def predict(self, k: int) -> None:
        """The occupancy maps' prediction (eq. 3.10); pursuers' own maps as they sense."""
        self.maps.predict(k)

    def sense(self, k: int, positions: np.ndarray) -> list[dict[str, Any]]:
        """The footprints' measurement and the maps' correction (eq. 3.11-3.12); the evaders
        learn who was seen; returns the step's detection and escape records."""
        grid, cells, t = self.grid, self.true_cells, k * self.dt
        centres = grid.sensing_centres(positions)
        inside = grid.in_footprint(cells, centres)
        if not self.subjective:
            delta = grid.footprint_union(centres)
            reports = self.sensor.measure(cells, inside, delta, self.rngs["sensor"])
        else:
            ms = measure_each(grid, self.sensor, cells, centres, self.rngs["sensor"])
            for a, group in enumerate(neighbours(positions, self.scenario.agents.comm_range)):
                if k > 0:
                    self.agent_maps[a].predict(k)
                d, _, r = combine([ms[b] for b in group])
                self.agent_maps[a].correct(d, r)
                self.agent_seen[a] = (r if self.cooperative else ms[a].reports) != NOT_SEEN
            delta, _, reports = combine(ms)
        self.maps.correct(delta, reports)
        self.evaders.observe(k, inside, centres)
        seen = reports != NOT_SEEN
        events = []
        for lam in np.flatnonzero(seen != self.seen):
            record: dict[str, Any] = {"t": round(t, 6), "target": int(lam),
                                      "cell": [int(cells[lam] % grid.nx),
                                               int(cells[lam] // grid.nx)]}
            if seen[lam]:
                record["event"] = "detection"
                record["agent"] = grid.detecting_agent(int(reports[lam]), centres)
                record["false"] = bool(not inside[lam])
                if self.first_detection is None:
                    self.first_detection = t
            else:
                record["event"] = "escape"
            events.append(record)
        self.seen = seen
        return events

    def contingency(self, agent: int | None, steps_since_plan: int) -> str | None:
        """``"detection"`` if a target is seen that the plan did not predict to be seen
        ``steps_since_plan`` steps after it began, ``"evasion"`` if one predicted to be seen
        is not (section 5.6.1); in the view of ``agent`` (None: the mission's)."""
        if agent is None:
            return unpredicted(self.seen, self.predicted, steps_since_plan)
        return unpredicted(self.agent_seen[agent], self.agent_predicted[agent],
                           steps_since_plan)

    def planning_state(self, trigger: str, k: int, poses: np.ndarray,
                       agent: int | None = None) -> PlanningState:
        maps = self.maps if agent is None else self.agent_maps[agent]
        s = self.scenario
        state = EvasivePlanningState(
            time=k * self.dt, grid=self.grid, dt=self.dt, horizon=s.planner.horizon,
            speed=s.agents.speed, positions=poses[:, :2].copy(), headings=poses[:, 2].copy(),
            p_unknown=maps.maps.any(axis=0).astype(float), known=(), degrade=np.ones(1),
            trigger=trigger, maps=maps.copy(), step=k,
        )
        return state if agent is None else replace(state, self_index=agent)

    def planned(self, k: int, plan_round, vehicles) -> None:
        """What a new plan changes: the predicted detections and the evaders' foresight."""
        cells = self._pursuer_cells(k, plan_round, vehicles)
        if not self.own_triggers:  # pursuers that check their own plans check only those
            self.predicted = predicted_seen(self.maps, cells, k)
        self.evaders.set_pursuer_plan(k, cells)
        if self.own_triggers:
            for a in plan_round.planned:
                r = plan_round.agent_plans[a]
                paths = r.plan.paths if self.cooperative else (r.path,)
                own = planned_cells(self.grid, paths, self.dt, self.horizon_steps)
                self.agent_predicted[a] = predicted_seen(self.agent_maps[a], own, k)

    def _pursuer_cells(self, k: int, plan_round, vehicles) -> np.ndarray:
        """The pursuers' footprint centres at the next H steps (what the foresight evaders
        know, definition 5.1): where the vehicles will fly if they all can say
        (:class:`ssm.vehicle.Forecasting`; sensing physically, D64), else each one's path
        flown as the kinematic vehicle flies it from where it began (D65); a pursuer that
        did not replan in this round is part-way along its earlier one."""
        h = self.horizon_steps
        if all(isinstance(v, Forecasting) for v in vehicles):
            xy = np.stack([v.forecast(self.dt, h) for v in vehicles], axis=1)
            return self.grid.sensing_centres(xy.reshape(-1, 2)).reshape(h, len(vehicles))
        cols = []
        for path, began in zip(plan_round.plan.paths, plan_round.began):
            flown = k - int(began)
            cols.append(planned_cells(self.grid, [path], self.dt, flown + h)[flown:, 0])
        return np.stack(cols, axis=1)

    def belief_map(self) -> np.ndarray | None:
        return None  # the flyability report's probability mass is of random targets

    def replay_map(self) -> np.ndarray:
        """The occupancy maps now (n, cells), for a replay of the run."""
        return self.maps.maps.copy()

    def record(self, k: int, t: float, poses: np.ndarray, trace) -> None:
        e = self.maps.uncertainty()
        self.e_hist[k] = e
        self.reward_hist[k] = -float(e.sum())
        self.seen_hist[k] = self.seen
        self.cells_hist[k] = self.true_cells
        if trace is not None:
            trace.write(k, t, poses, self.true_cells, self.seen, e)

    def metrics(self, last: int, log: EventLog) -> dict[str, Any]:
        s = self.scenario
        done = slice(1, last + 1)
        total = self.e_hist[done].sum(axis=1)
        return {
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
        }

    def histories(self, last: int) -> dict[str, np.ndarray]:
        """Steps 0..last: E per target (as the belief), seen (as known), the reward, the true
        cells and, where seen, the cell seen."""
        n = last + 1
        cells = self.cells_hist[:n]
        return {"belief": self.e_hist[:n].astype(float), "known": self.seen_hist[:n],
                "reward": self.reward_hist[:n], "target_cells": cells,
                "estimate_cells": np.where(self.seen_hist[:n], cells, -1)}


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
