"""Randomly moving targets as the closed loop sees them (thesis section 3.3.1, chapters 4, 6).

The model owns the truth (targets moving on the Markov chain of eq. 3.2-3.3), the belief
(probability maps, eq. 3.4-3.6, and the known/unknown bookkeeping of section 4.2), the sensing
of each step, the metric (the reward R = sum of B over the known targets) and the state each
planner sees. When a team plans for itself (chapter 6) every agent keeps its own subjective
state, fed with the measurements of the agents within L_c (section 6.5); the mission is scored
on the pseudo agent's state, which receives every measurement. One planner for all agents is
the team of one: the mission's state is the only one.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ssm.belief import ProbabilityMaps, TargetTracks, degrade_function
from ssm.communication import SubjectiveStates, measure_each
from ssm.grid import Grid
from ssm.planners.base import KnownTarget, PlanningState
from ssm.recording import EventLog, TraceWriter
from ssm.scenario import Scenario
from ssm.sensor import sensor_for
from ssm.targets import initial_cells, move_table


class RandomTargets:
    """Truth, belief, sensing and reward of randomly moving targets."""

    periodic = "period"  # the trigger name of a replan after T_p (section 4.5.1)
    trace_writer = TraceWriter

    def __init__(self, scenario: Scenario, grid: Grid, rngs: dict[str, np.random.Generator],
                 *, subjective: bool) -> None:
        s = self.scenario = scenario
        self.grid, self.rngs, self.dt = grid, rngs, s.time.dt
        n, steps = s.targets.count, s.time.steps
        self.table = move_table(grid, s.targets.p_stay)
        self.true_cells = initial_cells(s.targets, grid, rngs["targets_init"])
        known = s.targets.prior == "known"
        # each agent's own state (chapter 6), or the mission's only (one planner for all)
        self.states = SubjectiveStates(self.table, n, grid, s.belief.loss_threshold,
                                       s.agents.count, s.agents.comm_range) if subjective else None
        if self.states is not None:
            self.maps, self.tracks = self.states.pseudo_maps, self.states.pseudo_tracks
            if known:
                self.states.start_known(self.true_cells)
        else:
            self.maps = ProbabilityMaps(self.table, n)
            self.tracks = TargetTracks(n, grid, s.belief.loss_threshold)
            if known:
                self.maps.collapse(self.true_cells)
                self.tracks.start_known(self.true_cells)
        self.sensor = sensor_for(s)
        self.degrade = degrade_function(grid, s.targets.p_stay,
                                        steps + round(s.planner.horizon / self.dt))
        self.events: list[dict[str, Any]] = []  # the last step's records
        self.first_detection: float | None = None
        self.belief_hist = np.zeros((steps + 1, n))
        self.known_hist = np.zeros((steps + 1, n), dtype=bool)
        self.reward_hist = np.zeros(steps + 1)
        self.cells_hist = np.zeros((steps + 1, n), dtype=np.int64)
        self.estimate_hist = np.full((steps + 1, n), -1, dtype=np.int64)  # -1: unknown

    @property
    def replans_together(self) -> bool:
        """All agents replan on the mission's view: one planner, or agents that share one
        state (unlimited range, section 6.4.1.1)."""
        return self.states is None or self.states.shared

    def move(self, k: int) -> None:
        """The targets' Markov step (eq. 3.2-3.3)."""
        self.true_cells = self.table.step(self.true_cells, self.rngs["targets_motion"].random(
            len(self.true_cells)))

    def predict(self, k: int) -> None:
        """The belief's prediction (eq. 3.4); agents' own maps are predicted as they sense."""
        self.maps.predict()

    def sense(self, k: int, positions: np.ndarray) -> list[dict[str, Any]]:
        """The footprints' measurements (eq. 3.1), the belief's correction (eq. 3.5-3.6) and
        the known/unknown bookkeeping; returns the step's event records."""
        grid, true_cells, t = self.grid, self.true_cells, k * self.dt
        centres = grid.sensing_centres(positions)
        inside = grid.in_footprint(true_cells, centres)
        if self.states is None:
            delta = grid.footprint_union(centres)
            reports = self.sensor.measure(true_cells, inside, delta, self.rngs["sensor"])
            self.maps.correct(delta, reports, self.sensor)
            track_events = self.tracks.update(t, reports, centres, self.maps)
        else:
            if k > 0:
                self.states.predict_agents()
            ms = measure_each(grid, self.sensor, true_cells, centres, self.rngs["sensor"])
            track_events = self.states.update(t, ms, positions, self.sensor)
        self.events = self._event_records(t, track_events, centres, inside)
        return self.events

    def _event_records(self, t: float, track_events, centres: np.ndarray,
                       inside: np.ndarray) -> list[dict[str, Any]]:
        """The events.jsonl records of one step's detections, re-detections and losses."""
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
                record["agent"] = grid.detecting_agent(ev.cell, centres)
                record["false"] = bool(not inside[ev.target])
                if ev.kind == "detection" and self.first_detection is None:
                    self.first_detection = t
            events.append(record)
        return events

    def contingency(self, agent: int | None, steps_since_plan: int) -> str | None:
        """Section 4.5.1's contingency in the view of ``agent`` (None: the mission's): a
        detection or a loss (a re-detection is not one)."""
        if agent is None:
            return next((e["event"] for e in self.events if e["event"] != "redetection"), None)
        return next((e.kind for e in self.states.agent_events[agent]
                     if e.kind != "redetection"), None)

    def planning_state(self, trigger: str, k: int, poses: np.ndarray,
                       agent: int | None = None) -> PlanningState:
        """The subjective state s_t a planner sees: the mission's belief, or agent a's own."""
        maps, tracks, self_index = self.maps, self.tracks, 0
        if agent is not None:
            maps, tracks, self_index = self.states.maps[agent], self.states.tracks[agent], agent
        t, s = k * self.dt, self.scenario
        return PlanningState(
            time=t,
            grid=self.grid,
            dt=self.dt,
            horizon=s.planner.horizon,
            speed=s.agents.speed,
            positions=poses[:, :2].copy(),
            headings=poses[:, 2].copy(),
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

    def planned(self, k: int, plan_round, vehicles) -> None:
        """Nothing of a new plan changes randomly moving targets or their belief."""

    def belief_map(self) -> np.ndarray | None:
        """P_u (eq. 3.7) as a plan sees it, for the flyability report's probability mass."""
        return self.maps.unknown_map(self.tracks.known)

    def replay_map(self) -> np.ndarray:
        """P_u (eq. 3.7) now, for a replay of the run."""
        return self.maps.unknown_map(self.tracks.known).astype(np.float32)

    def record(self, k: int, t: float, poses: np.ndarray, trace: TraceWriter | None) -> None:
        tracks = self.tracks
        self.reward_hist[k] = tracks.reward()
        self.belief_hist[k] = tracks.belief
        self.known_hist[k] = tracks.known
        self.cells_hist[k] = self.true_cells
        self.estimate_hist[k] = np.where(tracks.known, tracks.x_hat, -1)
        if trace is not None:
            trace.write(k, t, self.reward_hist[k], poses, self.true_cells, tracks.known,
                        tracks.x_hat, tracks.belief)

    def metrics(self, last: int, log: EventLog) -> dict[str, Any]:
        """The summary's metrics over steps 1..last."""
        done = slice(1, last + 1)
        return {
            "average_reward": float(self.reward_hist[done].mean()) if last else 0.0,
            "mean_known": float(self.known_hist[done].sum(axis=1).mean()) if last else 0.0,
            "detections": log.counts.get("detection", 0),
            "redetections": log.counts.get("redetection", 0),
            "losses": log.counts.get("loss", 0),
            "losses_by_reason": dict(sorted(log.loss_reasons.items())),
            "targets_detected": int(np.any(self.known_hist[: last + 1], axis=0).sum()),
        }

    def histories(self, last: int) -> dict[str, np.ndarray]:
        """Steps 0..last of what :class:`MissionResult` holds: the belief probability of each
        target (0 if unknown), whether it is known, the reward, its true and estimated
        cells."""
        n = last + 1
        return {"belief": self.belief_hist[:n], "known": self.known_hist[:n],
                "reward": self.reward_hist[:n], "target_cells": self.cells_hist[:n],
                "estimate_cells": self.estimate_hist[:n]}

