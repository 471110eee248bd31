"""What a mission leaves behind: the summary, the per-step histories and the events. The
loop (:mod:`ssm.simulation`) makes them; the tidy tables (:mod:`ssm.tidy`) and the replay
(:mod:`ssm.replay`) read them. Plain records."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class MissionResult:
    summary: dict[str, Any]
    out_dir: Path | None
    times: np.ndarray = field(repr=False)
    belief: np.ndarray = field(repr=False)  # (steps + 1, n) belief probability, 0 if unknown
    known: np.ndarray = field(repr=False)  # (steps + 1, n)
    reward: np.ndarray = field(repr=False)  # (steps + 1,)
    poses: np.ndarray | None = field(default=None, repr=False)  # (steps + 1, m, 3) x, y, course
    target_cells: np.ndarray | None = field(default=None, repr=False)  # (steps + 1, n) true
    # (steps + 1, n) the cell each target is believed (random) or seen (evasive) in; -1: none
    estimate_cells: np.ndarray | None = field(default=None, repr=False)
    events: list[dict[str, Any]] = field(default_factory=list, repr=False)  # events.jsonl


@dataclass(frozen=True)
class MissionArrays:
    """A mission's per-step arrays (steps 0..K): what the tidy tables are built from."""

    times: np.ndarray  # (K + 1,)
    poses: np.ndarray  # (K + 1, m, 3) x, y (m), course (rad)
    target_cells: np.ndarray  # (K + 1, n) true cell
    estimate_cells: np.ndarray  # (K + 1, n) believed (random) or seen (evasive) cell; -1 none
    known: np.ndarray  # (K + 1, n) known (random) or seen (evasive)
    belief: np.ndarray  # (K + 1, n) belief probability (random) or uncertainty E (evasive)
    reward: np.ndarray  # (K + 1,)


def mission_arrays(result: MissionResult) -> MissionArrays:
    """The per-step arrays of a mission just flown."""
    return MissionArrays(result.times, result.poses, result.target_cells,
                         result.estimate_cells, result.known, result.belief, result.reward)
