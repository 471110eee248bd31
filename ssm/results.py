"""What a mission leaves behind: the per-step histories, the final snapshot and, for evasive
targets, the occupancy record. The loop (:mod:`ssm.simulation`) makes them; the figures
(:mod:`ssm.figures`) draw them. Plain records, no behaviour."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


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
class OccupancyRecord:
    """What the chapter 5 figures draw (like Fig. 5.1-5.6): the occupancy maps, players and
    plans at a few snapshot steps, and every player's track."""

    snap_steps: list[int]
    snap_maps: list[np.ndarray]  # (n, n_cells) bool each
    snap_paths: list[list[np.ndarray]]  # the pursuers' current plans then
    target_cells: np.ndarray  # (steps + 1, n) true evader cells
    seen: np.ndarray  # (steps + 1, n)
    uncertainty: np.ndarray  # (steps + 1, n) E_lambda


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
    poses: np.ndarray | None = field(default=None, repr=False)  # (steps + 1, m, 3) x, y, course
    target_cells: np.ndarray | None = field(default=None, repr=False)  # (steps + 1, n) true
    # (steps + 1, n) the cell each target is believed (random) or seen (evasive) in; -1: none
    estimate_cells: np.ndarray | None = field(default=None, repr=False)
    events: list[dict[str, Any]] = field(default_factory=list, repr=False)  # events.jsonl
