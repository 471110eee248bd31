"""Run outputs (DESIGN.md "Conventions"): ``trace.csv`` streamed one row per step,
``events.jsonl`` one JSON object per event, ``summary.json`` at the end.

Nothing per step is held in memory beyond the small arrays the figures need, so a long run's
memory stays flat.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO

import numpy as np


class TraceWriter:
    """Streams ``trace.csv``: time, agent poses, true and estimated target cells, the known
    set, each known target's belief probability and the reward."""

    def __init__(self, path: Path, n_agents: int, n_targets: int, grid_nx: int) -> None:
        self._nx = grid_nx
        self._f: TextIO = path.open("w", buffering=1 << 16)
        cols = ["step", "t", "reward", "n_known", "known"]
        for a in range(n_agents):
            cols += [f"agent{a}_x", f"agent{a}_y", f"agent{a}_heading"]
        for lam in range(n_targets):
            cols += [
                f"target{lam}_i",
                f"target{lam}_j",
                f"target{lam}_known",
                f"target{lam}_est_i",
                f"target{lam}_est_j",
                f"target{lam}_belief",
            ]
        self._f.write(",".join(cols) + "\n")

    def write(
        self,
        step: int,
        t: float,
        reward: float,
        poses: np.ndarray,
        true_cells: np.ndarray,
        known: np.ndarray,
        x_hat: np.ndarray,
        belief: np.ndarray,
    ) -> None:
        nx = self._nx
        ids = np.flatnonzero(known)
        parts = [f"{step},{t:.3f},{reward:.6f},{len(ids)},{' '.join(map(str, ids))}"]
        parts += [f"{x:.3f},{y:.3f},{h:.4f}" for x, y, h in poses.tolist()]
        for c, kn, e, b in zip(true_cells.tolist(), known.tolist(), x_hat.tolist(), belief.tolist()):
            if kn:
                parts.append(f"{c % nx},{c // nx},1,{e % nx},{e // nx},{b:.6f}")
            else:
                parts.append(f"{c % nx},{c // nx},0,,,0")
        self._f.write(",".join(parts) + "\n")

    def close(self) -> None:
        self._f.close()


class EvasiveTraceWriter:
    """``trace.csv`` of a mission with evasive targets (chapter 5): time, agent poses, each
    evader's true cell, whether it is seen and its uncertainty E (definition 3.2), the total
    uncertainty sum E and the reward R = -sum E."""

    def __init__(self, path: Path, n_agents: int, n_targets: int, grid_nx: int) -> None:
        self._nx = grid_nx
        self._f: TextIO = path.open("w", buffering=1 << 16)
        cols = ["step", "t", "reward", "uncertainty", "n_seen", "seen"]
        for a in range(n_agents):
            cols += [f"agent{a}_x", f"agent{a}_y", f"agent{a}_heading"]
        for lam in range(n_targets):
            cols += [f"target{lam}_i", f"target{lam}_j", f"target{lam}_seen",
                     f"target{lam}_uncertainty"]
        self._f.write(",".join(cols) + "\n")

    def write(self, step: int, t: float, poses: np.ndarray, true_cells: np.ndarray,
              seen: np.ndarray, uncertainty: np.ndarray) -> None:
        nx = self._nx
        ids = np.flatnonzero(seen)
        total = int(uncertainty.sum())
        parts = [f"{step},{t:.3f},{-total},{total},{len(ids)},{' '.join(map(str, ids))}"]
        parts += [f"{x:.3f},{y:.3f},{h:.4f}" for x, y, h in poses.tolist()]
        for c, sn, e in zip(true_cells.tolist(), seen.tolist(), uncertainty.tolist()):
            parts.append(f"{c % nx},{c // nx},{int(sn)},{int(e)}")
        self._f.write(",".join(parts) + "\n")

    def close(self) -> None:
        self._f.close()


class EventLog:
    """Streams ``events.jsonl``, keeps the records and counts events by kind for the
    summary."""

    def __init__(self, path: Path | None) -> None:
        self._f: TextIO | None = path.open("w", buffering=1 << 14) if path else None
        self.records: list[dict[str, Any]] = []
        self.counts: dict[str, int] = {}
        self.loss_reasons: dict[str, int] = {}
        self.replan_triggers: dict[str, int] = {}
        self.planning_times: list[float] = []
        self.planning_cpu_times: list[float] = []

    def emit(self, event: dict[str, Any]) -> None:
        self.records.append(event)
        kind = event["event"]
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind == "loss":
            r = event["reason"]
            self.loss_reasons[r] = self.loss_reasons.get(r, 0) + 1
        elif kind == "replan":
            r = event["trigger"]
            self.replan_triggers[r] = self.replan_triggers.get(r, 0) + 1
            # a team round: one entry per agent that planned (the thesis's time per plan)
            self.planning_times += event.get("agent_planning_time_s",
                                             [event["planning_time_s"]])
            self.planning_cpu_times += event.get("agent_planning_cpu_s",
                                                 [event["planning_cpu_s"]])
        if self._f is not None:
            self._f.write(json.dumps(event, default=_jsonable) + "\n")

    def close(self) -> None:
        if self._f is not None:
            self._f.close()


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def timing_stats(times: list[float]) -> dict[str, float | None]:
    if not times:
        return {"count": 0, "mean": None, "median": None, "max": None, "total": 0.0}
    arr = np.asarray(times)
    return {
        "count": len(times),
        "mean": float(arr.mean()),
        "median": float(np.median(arr)),
        "max": float(arr.max()),
        "total": float(arr.sum()),
    }


def write_json(path: Path, data: dict[str, Any]) -> None:
    path.write_text(json.dumps(data, indent=2, default=_jsonable, allow_nan=False) + "\n")

