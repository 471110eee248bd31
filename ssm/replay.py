"""A mission as something to watch: what the arena looked like at any time of a run.

:class:`Replay` gathers a mission's per-step poses and targets (trace.csv, or the loop's own
histories), its plans (the replan events) and its maps (``replay.npz``: P_u of eq. 3.7 for
randomly moving targets, the occupancy maps of eq. 3.10-3.12 for evasive ones, every
:data:`MAP_PERIOD_S` of mission time), and gives the :class:`Frame` at a time. The mission
figures draw the last frame (or a few, chapter 5), ``ssm animate`` every one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssm.grid import Grid, grid_for
from ssm.results import MissionArrays

MAP_PERIOD_S = 0.5  # mission time between two maps kept for a replay
REPLAY_FILE = "replay.npz"


def map_stride(dt: float) -> int:
    """Every how many steps of ``dt`` a map is kept."""
    return max(1, round(MAP_PERIOD_S / dt))


def map_arrays(log: list[tuple[float, np.ndarray]]) -> tuple[np.ndarray, np.ndarray]:
    """The loop's map log as arrays: times (s) and maps (frames, ...)."""
    return np.array([t for t, _ in log], dtype=float), np.stack([m for _, m in log])


def write_map_log(path: Path, kind: str, t: np.ndarray, maps: np.ndarray) -> None:
    """``replay.npz``: ``t`` (s) and ``p_unknown`` (frames, cells; float16) for random
    targets, or ``occupancy`` (frames, n, cells; bool, bit-packed along the cells) and
    ``cells`` for evasive ones."""
    if kind == "evasive":
        np.savez_compressed(path, kind=kind, t=t, occupancy=np.packbits(maps, axis=-1),
                            cells=maps.shape[-1])
    else:
        np.savez_compressed(path, kind=kind, t=t, p_unknown=maps.astype(np.float16))


def read_map_log(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """``replay.npz`` back: times and maps (frames, cells) float32 P_u, or (frames, n,
    cells) bool occupancy."""
    with np.load(path) as f:
        if str(f["kind"]) == "evasive":
            maps = np.unpackbits(f["occupancy"], axis=-1, count=int(f["cells"])).astype(bool)
        else:
            maps = f["p_unknown"]
        return f["t"].copy(), maps


@dataclass(frozen=True)
class Frame:
    """The arena at one time: what an arena figure draws."""

    time: float
    kind: str  # "random" or "evasive"
    map: np.ndarray | None  # random: P_u (cells,); evasive: occupancy (n, cells) bool
    poses: np.ndarray  # (m, 3) x, y (m), course (rad)
    tracks: list[np.ndarray]  # per agent, the positions flown so far (k, 2)
    plans: list[np.ndarray]  # per agent, the path being flown (waypoints, m)
    targets: np.ndarray  # (n, 2) true positions (cell centres, m)
    target_tracks: list[np.ndarray]  # per target, its positions so far (k, 2)
    known: np.ndarray  # (n,) known (random) or seen (evasive)
    estimates: np.ndarray  # (n, 2) believed positions, NaN where there is none


@dataclass(frozen=True)
class Replay:
    """Everything a replay of one mission draws (see the module's docstring)."""

    grid: Grid
    kind: str
    summary: dict[str, Any]
    times: np.ndarray  # (K + 1,)
    poses: np.ndarray  # (K + 1, m, 3)
    target_xy: np.ndarray  # (K + 1, n, 2)
    known: np.ndarray  # (K + 1, n)
    estimate_xy: np.ndarray  # (K + 1, n, 2), NaN where none
    series: np.ndarray  # (K + 1,) reward (random) or total uncertainty (evasive)
    per_target: np.ndarray  # (K + 1, n) belief (random) or uncertainty E (evasive)
    plan_times: np.ndarray  # (P,) times of the replans
    plans: list[list[np.ndarray]]  # per replan, every agent's current path
    map_times: np.ndarray  # (F,)
    maps: np.ndarray | None  # (F, cells) or (F, n, cells); None: no maps recorded

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    @property
    def n_agents(self) -> int:
        return self.poses.shape[1]

    @property
    def n_targets(self) -> int:
        return self.target_xy.shape[1]

    def step_at(self, t: float) -> int:
        """The last step at or before ``t``."""
        return int(np.clip(np.searchsorted(self.times, t + 1e-9, side="right") - 1,
                           0, len(self.times) - 1))

    def frame(self, t: float, track_window_s: float | None = None) -> Frame:
        """The arena at time ``t`` (the last step at or before it); tracks cover the last
        ``track_window_s`` seconds (None: the whole mission so far)."""
        k = self.step_at(t)
        k0 = 0 if track_window_s is None else self.step_at(self.times[k] - track_window_s)
        p = int(np.searchsorted(self.plan_times, self.times[k] + 1e-9, side="right")) - 1
        plans = self.plans[p] if p >= 0 else []
        f = int(np.searchsorted(self.map_times, self.times[k] + 1e-9, side="right")) - 1
        mp = None if self.maps is None or f < 0 else self.maps[f]
        return Frame(
            time=float(self.times[k]), kind=self.kind, map=mp, poses=self.poses[k],
            tracks=[self.poses[k0:k + 1, a, :2] for a in range(self.n_agents)],
            plans=plans, targets=self.target_xy[k],
            target_tracks=[self.target_xy[k0:k + 1, lam] for lam in range(self.n_targets)],
            known=self.known[k], estimates=self.estimate_xy[k],
        )

    def bounds(self, margin: float | None = None) -> tuple[float, float, float, float]:
        """x and y limits that hold the arena and everything flown (a vehicle may leave
        the arena: it turns outside, D64)."""
        g = self.grid
        pad = g.h if margin is None else margin
        size = np.array([g.length, g.width])
        xy = self.poses[:, :, :2].reshape(-1, 2)
        if not len(xy):
            return 0.0, float(size[0]), 0.0, float(size[1])
        low, high = xy.min(axis=0), xy.max(axis=0)
        # the arena's own edges, unless something flew beyond them
        lo = np.where(low < 0, low - pad, 0.0)
        hi = np.where(high > size, high + pad, size)
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def replay_of(arrays: MissionArrays, grid: Grid, kind: str, summary: dict[str, Any],
              events: list[dict[str, Any]], map_log: tuple[np.ndarray, np.ndarray] | None
              ) -> Replay:
    """A :class:`Replay` from a mission's arrays, its events and its map log."""
    xy = grid.centres[np.maximum(arrays.target_cells, 0)]
    est = np.where((arrays.estimate_cells >= 0)[..., None],
                   grid.centres[np.maximum(arrays.estimate_cells, 0)], np.nan)
    replans = [e for e in events if e.get("event") == "replan"]
    plans = [[np.asarray(p, dtype=float).reshape(-1, 2) for p in e["paths"]] for e in replans]
    series = (arrays.belief.sum(axis=1) if kind == "evasive" else arrays.reward)
    map_t, maps = map_log if map_log is not None else (np.zeros(0), None)
    return Replay(grid, kind, summary, arrays.times, arrays.poses, xy, arrays.known, est,
                  np.asarray(series, dtype=float), arrays.belief,
                  np.array([e["t"] for e in replans], dtype=float), plans, map_t, maps)


def load_replay(folder: str | Path) -> Replay:
    """The :class:`Replay` of a run folder written by ``ssm run``; raises a one-line
    ConfigError when the folder lacks what a replay needs."""
    from ssm.run_folder import scenario_of_run
    from ssm.tidy import arrays_from_trace, read_events
    from ssm.validation import ConfigError

    folder = Path(folder)
    if not (folder / "summary.json").is_file():
        raise ConfigError(f"{folder} is not a run folder: it has no summary.json")
    if not (folder / "trace.csv").is_file():
        raise ConfigError(f"{folder} has no trace.csv (the run had output.trace = false); "
                          "run it again with output.trace = true to replay it")
    scenario = scenario_of_run(folder)
    grid, kind = grid_for(scenario), scenario.targets.kind
    arrays = arrays_from_trace(folder / "trace.csv", grid, kind, scenario.time.dt)
    events = read_events(folder / "events.jsonl") if (folder / "events.jsonl").is_file() else []
    maps = folder / REPLAY_FILE
    summary = json.loads((folder / "summary.json").read_text())
    return replay_of(arrays, grid, kind, summary, events,
                     read_map_log(maps) if maps.is_file() else None)

