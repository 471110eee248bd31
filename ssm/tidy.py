"""Tidy (long-form) tables of one mission and of a results store, as pandas data frames.

One row per observation, one column per variable, positions in metres (cell centres of the
local frame, x east and y north): what a notebook analyses in a few lines. The same builders
serve a mission just flown (:class:`ssm.results.MissionResult`) and a run folder read back
(:func:`arrays_from_trace`), so both give the same tables.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ssm.grid import Grid
from ssm.results import MissionArrays

if TYPE_CHECKING:
    import pandas as pd

Columns = dict[str, np.ndarray]


def agents_columns(a: MissionArrays) -> Columns:
    """One row per step and agent: ``t`` (s), ``agent``, ``x``, ``y`` (m), ``course`` (rad)."""
    steps, m, _ = a.poses.shape
    return {
        "t": np.repeat(a.times, m),
        "agent": np.tile(np.arange(m), steps),
        "x": a.poses[:, :, 0].ravel(),
        "y": a.poses[:, :, 1].ravel(),
        "course": a.poses[:, :, 2].ravel(),
    }


def targets_columns(a: MissionArrays, grid: Grid, kind: str) -> Columns:
    """One row per step and target: ``t``, ``target``, its true position ``x``, ``y`` (the
    cell centre, m); for randomly moving targets ``known``, the estimate ``est_x``,
    ``est_y`` (NaN while unknown) and the ``belief`` probability B (section 4.2); for evasive
    ones ``seen`` and the ``uncertainty`` E (cells, definition 3.2)."""
    steps, n = a.target_cells.shape
    true_xy = grid.centres[a.target_cells.ravel()]
    cols: Columns = {
        "t": np.repeat(a.times, n),
        "target": np.tile(np.arange(n), steps),
        "x": true_xy[:, 0],
        "y": true_xy[:, 1],
    }
    if kind == "evasive":
        cols["seen"] = a.known.ravel()
        cols["uncertainty"] = a.belief.ravel().astype(np.int64)
        return cols
    est = a.estimate_cells.ravel()
    est_xy = np.where((est >= 0)[:, None], grid.centres[np.maximum(est, 0)], np.nan)
    cols["known"] = a.known.ravel()
    cols["est_x"], cols["est_y"] = est_xy[:, 0], est_xy[:, 1]
    cols["belief"] = a.belief.ravel()
    return cols


def agents_frame(a: MissionArrays) -> pd.DataFrame:
    """:func:`agents_columns` as a data frame."""
    import pandas as pd

    return pd.DataFrame(agents_columns(a))


def targets_frame(a: MissionArrays, grid: Grid, kind: str) -> pd.DataFrame:
    """:func:`targets_columns` as a data frame."""
    import pandas as pd

    return pd.DataFrame(targets_columns(a, grid, kind))


_CSV_BLOCK = 50_000  # rows formatted at a time


def write_csv(path: Path, cols: Columns) -> None:
    """``cols`` as CSV the way pandas writes it with ``float_format="%.7g"`` (empty for NaN,
    True/False for booleans), without importing pandas: a run folder's tables cost a run
    no more than its arrays."""
    rows = len(next(iter(cols.values())))
    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for start in range(0, rows, _CSV_BLOCK):  # in blocks: a string per value is ~60 B
            text = []
            for v in cols.values():
                v = v[start:start + _CSV_BLOCK]
                if v.dtype == bool:
                    text.append(np.where(v, "True", "False").tolist())
                elif v.dtype.kind in "iu":
                    text.append([str(x) for x in v.tolist()])
                else:
                    text.append(["" if x != x else format(x, ".7g") for x in v.tolist()])
            w.writerows(zip(*text, strict=True))


def series_frame(a: MissionArrays, kind: str) -> pd.DataFrame:
    """One row per step: ``t``, the ``reward`` R and the number of targets known (random,
    ``n_known``) or seen and the total uncertainty sum E (evasive: ``n_seen``,
    ``uncertainty``)."""
    import pandas as pd

    if kind == "evasive":
        return pd.DataFrame({"t": a.times, "reward": a.reward,
                             "n_seen": a.known.sum(axis=1),
                             "uncertainty": a.belief.sum(axis=1).astype(np.int64)})
    return pd.DataFrame({"t": a.times, "reward": a.reward, "n_known": a.known.sum(axis=1)})


def events_frame(records: list[dict[str, Any]]) -> pd.DataFrame:
    """One row per event of events.jsonl (detections, losses, escapes, replans, faults);
    a column per field, missing where an event has no such field."""
    import pandas as pd

    if not records:
        return pd.DataFrame({"t": pd.Series(dtype=float), "event": pd.Series(dtype=str)})
    return pd.DataFrame.from_records(records)


def read_events(path: Path) -> list[dict[str, Any]]:
    with path.open() as f:
        return [json.loads(line) for line in f if line.strip()]


def arrays_from_trace(path: Path, grid: Grid, kind: str, dt: float) -> MissionArrays:
    """The :class:`MissionArrays` of a run folder's trace.csv (ssm.recording's columns)."""
    import pandas as pd

    wide = pd.read_csv(path)
    agents = sorted({int(c[5:].split("_")[0]) for c in wide.columns if c.startswith("agent")})
    targets = sorted({int(c[6:].split("_")[0]) for c in wide.columns
                      if c.startswith("target")})
    poses = np.stack([wide[[f"agent{a}_x", f"agent{a}_y", f"agent{a}_heading"]].to_numpy()
                      for a in agents], axis=1).astype(float)

    def cells(i: str, j: str) -> np.ndarray:
        cols = [(wide[f"target{t}_{i}"], wide[f"target{t}_{j}"]) for t in targets]
        out = np.full((len(wide), len(targets)), -1, dtype=np.int64)
        for k, (ci, cj) in enumerate(cols):
            ok = ci.notna().to_numpy()
            out[ok, k] = (cj[ok].astype(np.int64) * grid.nx + ci[ok].astype(np.int64))
        return out

    true_cells = cells("i", "j")
    if kind == "evasive":
        known = np.stack([wide[f"target{t}_seen"].to_numpy() for t in targets], 1) == 1
        belief = np.stack([wide[f"target{t}_uncertainty"].to_numpy() for t in targets],
                          1).astype(float)
        estimate = np.where(known, true_cells, -1)
    else:
        known = np.stack([wide[f"target{t}_known"].to_numpy() for t in targets], 1) == 1
        belief = np.stack([wide[f"target{t}_belief"].to_numpy() for t in targets],
                          1).astype(float)
        estimate = cells("est_i", "est_j")
    return MissionArrays(wide["step"].to_numpy() * dt, poses, true_cells, estimate, known,
                         belief, wide["reward"].to_numpy(dtype=float))


def results_frame(rows) -> pd.DataFrame:
    """One row per mission of a results store (:class:`ssm.store.ResultRow`): ``key``,
    ``planner``, ``case``, ``status``, ``error``, ``code`` (the label of the code version
    that made it, "unknown" where not recorded), one column per axis of its cell, every
    metric under its own name and every timing figure as ``timing.NAME``."""
    import pandas as pd

    from ssm.provenance import code_label

    records = []
    for r in rows:
        rec: dict[str, Any] = {"key": r.key, "planner": r.planner, "case": r.case,
                               "status": r.status, "error": r.error,
                               "code": code_label(r.code)}
        rec.update(r.cell)
        rec.update(r.metrics)
        rec.update({f"timing.{k}": v for k, v in r.timing.items()})
        records.append(rec)
    return pd.DataFrame.from_records(records)
