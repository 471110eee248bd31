"""Subjective states under a limited communication range (thesis section 6.5).

Every agent holds its own probability maps and known-target bookkeeping. At each step an
agent senses with its own footprint, and it receives the *current* measurements of the agents
within L_c of it -- never their histories, and never their plans. The pseudo agent receives
every measurement; the mission's reward is scored on its state (section 6.5). With an
unlimited range all states are the pseudo agent's (one object, the same for everyone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ssm.belief import ProbabilityMaps, TargetTracks, TrackEvent
from ssm.grid import Grid
from ssm.sensor import NOT_SEEN, SensorModel
from ssm.targets import MoveTable


@dataclass
class Measurement:
    """One agent's measurement of one step: its footprint cells and per-target report."""

    agent: int
    cell: int  # its footprint centre (a centre code, Grid.sensing_centres)
    delta: np.ndarray
    reports: np.ndarray


def neighbours(positions: np.ndarray, comm_range: float) -> list[tuple[int, ...]]:
    """Gamma_rho of eq. 6.14 with rho itself: the agents within ``comm_range`` of each."""
    m = len(positions)
    if math.isinf(comm_range):
        return [tuple(range(m))] * m
    d = np.hypot(*(positions[:, None, :] - positions[None, :, :]).transpose(2, 0, 1))
    return [tuple(int(b) for b in np.flatnonzero(d[a] <= comm_range)) for a in range(m)]


def measure_each(grid: Grid, sensor: SensorModel, true_cells: np.ndarray,
                 agent_cells: np.ndarray, rng: np.random.Generator) -> list[Measurement]:
    """Every agent's own measurement of this step (section 3.2.2), in agent order."""
    out = []
    for a, c in enumerate(np.asarray(agent_cells)):  # footprint centres (Grid.sensing_centres)
        centre = np.array([c])
        delta = grid.footprint_union(centre)
        inside = grid.in_footprint(true_cells, centre)
        out.append(Measurement(a, int(c), delta, sensor.measure(true_cells, inside, delta, rng)))
    return out


def combine(measurements: list[Measurement]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The union footprint, the cells of the measuring agents, and per target the first
    report that saw it (NOT_SEEN if none did)."""
    delta = np.unique(np.concatenate([m.delta for m in measurements]))
    cells = np.array([m.cell for m in measurements], dtype=np.int64)  # centre codes
    reports = np.full(len(measurements[0].reports), NOT_SEEN, dtype=np.int64)
    for m in measurements:
        take = (reports == NOT_SEEN) & (m.reports != NOT_SEEN)
        reports[take] = m.reports[take]
    return delta, cells, reports


class SubjectiveStates:
    """The agents' own states and the pseudo agent's."""

    def __init__(self, table: MoveTable, n_targets: int, grid: Grid, loss_threshold: float,
                 n_agents: int, comm_range: float) -> None:
        self.grid = grid
        self.comm_range = comm_range
        self.pseudo_maps = ProbabilityMaps(table, n_targets)
        self.pseudo_tracks = TargetTracks(n_targets, grid, loss_threshold)
        # each agent's own detections and losses of the last step (its contingencies)
        self.agent_events: list[list[TrackEvent]] = [[] for _ in range(n_agents)]
        if math.isinf(comm_range):
            self.maps = [self.pseudo_maps] * n_agents
            self.tracks = [self.pseudo_tracks] * n_agents
        else:
            self.maps = [ProbabilityMaps(table, n_targets) for _ in range(n_agents)]
            self.tracks = [TargetTracks(n_targets, grid, loss_threshold)
                           for _ in range(n_agents)]

    @property
    def shared(self) -> bool:
        return math.isinf(self.comm_range)

    def start_known(self, cells: np.ndarray) -> None:
        for maps, tracks in self._distinct():
            maps.collapse(cells)
            tracks.start_known(cells)

    def predict(self) -> None:
        for maps, _ in self._distinct():
            maps.predict()

    def predict_agents(self) -> None:
        """Predict the agents' own maps (not the pseudo agent's)."""
        if not self.shared:
            for maps in self.maps:
                maps.predict()

    def update(self, t: float, measurements: list[Measurement], positions: np.ndarray,
               sensor: SensorModel) -> list[TrackEvent]:
        """Apply one step's measurements; return the pseudo agent's events (the mission's).
        Each agent's own events are in ``agent_events``."""
        delta, cells, reports = combine(measurements)
        self.pseudo_maps.correct(delta, reports, sensor)
        events = self.pseudo_tracks.update(t, reports, cells, self.pseudo_maps)
        if self.shared:
            self.agent_events = [events] * len(self.maps)
        else:
            for a, group in enumerate(neighbours(positions, self.comm_range)):
                d, c, r = combine([measurements[b] for b in group])
                self.maps[a].correct(d, r, sensor)
                self.agent_events[a] = self.tracks[a].update(t, r, c, self.maps[a])
        return events

    def _distinct(self):
        pairs = [(self.pseudo_maps, self.pseudo_tracks)]
        if not self.shared:
            pairs += list(zip(self.maps, self.tracks))
        return pairs
