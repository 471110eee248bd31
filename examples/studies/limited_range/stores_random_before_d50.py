"""Finding 2: was the non-cooperative gain at L_c = 30 m there before D50, when every agent
replanned together on the pseudo agent's contingencies (fig6_14_before_d50, 585 missions)?
Paired against fig6_5 on the same (cell, case)."""
from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[3]
RUNS = ROOT / "docs" / "results" / "limited_range"  # the diagnostic missions' records
sys.path.insert(0, str(ROOT))
import ssm  # noqa: E402

ax = ["agents.count", "targets.p_stay", "targets.count", "case"]
a = ssm.load_results(ROOT / "docs" / "results" / "fig6_5.sqlite")
b = ssm.load_results(ROOT / "docs" / "results" / "fig6_14_before_d50.sqlite")
c = ssm.load_results(ROOT / "docs" / "results" / "fig6_14.sqlite")
for pl in ("noncooperative", "cooperative"):
    x = a[a.planner == pl].set_index(ax).average_reward
    y = b[b.planner == pl].set_index(ax).average_reward
    z = c[c.planner == pl].set_index(ax).average_reward
    j = pd.concat({"inf": x, "30_before_d50": y, "30_after": z}, axis=1).dropna()
    dd = j["30_before_d50"] - j["inf"]
    de = j["30_after"] - j["inf"]
    print(pl, "pairs", len(j), f"before-D50 30 m - inf: {dd.mean():+.4f} ({100*dd.mean()/j['inf'].mean():+.2f} %, sem {dd.sem():.4f});",
          f"after-D50 30 m - inf on the same pairs: {de.mean():+.4f} ({100*de.mean()/j['inf'].mean():+.2f} %)")
    print("  by m:", (100 * dd.groupby(level=0).mean() / j["inf"].groupby(level=0).mean()).round(2).to_dict(),
          "after:", (100 * de.groupby(level=0).mean() / j["inf"].groupby(level=0).mean()).round(2).to_dict())
