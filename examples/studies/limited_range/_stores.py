"""The chapter 6 stores of one target kind at the three ranges, as one table."""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))
import ssm  # noqa: E402


def by_range(stores: dict[str, str]) -> pd.DataFrame:
    """The completed missions of ``stores`` (L_c label -> store name in docs/results), with
    an ``Lc`` column, the number of plans and plans per replan round."""
    frames = []
    for lc, name in stores.items():
        d = ssm.load_results(ROOT / "docs" / "results" / f"{name}.sqlite")
        d = d[d.status == "completed"].copy()
        d["Lc"] = lc
        frames.append(d)
    df = pd.concat(frames)
    df["plans"] = df["timing.planning_time_s.count"]
    df["plans_per_round"] = df.plans / df.replans
    return df
