"""Findings 2 and 3 from the committed random-target stores: fig6_5 (L_c unlimited),
fig6_13 (50 m), fig6_14 (30 m). Paired by (cell, case) (same seed: the cell dict holds the
axes only)."""
from __future__ import annotations

import pandas as pd
from _stores import by_range  # this folder is on sys.path when run as a script

S = {"inf": "fig6_5", "50": "fig6_13", "30": "fig6_14"}
ax = ["agents.count", "targets.p_stay", "targets.count"]
df = by_range(S)
c, n = "cooperative", "noncooperative"
val = ["average_reward", "mean_known", "detections", "losses", "redetections", "targets_detected", "first_detection_s"]
g = df.groupby(["planner", "Lc"])[val].mean()
print(g.round(3).to_string())
# per-cell paired differences of the non-cooperative reward
p = df[df.planner == n].pivot_table(index=[*ax, "case"], columns="Lc", values="average_reward")
for lc in ("50", "30"):
    dd = (p[lc] - p["inf"]).dropna()
    print(f"\nnoncoop {lc} - inf: mean {dd.mean():+.4f}, rel {dd.mean()/p['inf'].mean()*100:+.2f} %, positive in {(dd>0).mean()*100:.0f} % of {len(dd)} pairs")
    cell = dd.groupby(level=[0, 1, 2]).agg(["mean", "sem", "count"])
    cell["rel%"] = 100 * cell["mean"] / p["inf"].groupby(level=[0, 1, 2]).mean()
    print("by m:", (100 * dd.groupby(level=0).mean() / p["inf"].groupby(level=0).mean()).round(2).to_dict())
    print("by p_s:", (100 * dd.groupby(level=1).mean() / p["inf"].groupby(level=1).mean()).round(2).to_dict())
    print("by n:", (100 * dd.groupby(level=2).mean() / p["inf"].groupby(level=2).mean()).round(2).to_dict())
    print("cells with mean gain > 0:", int((cell["mean"] > 0).sum()), "of", len(cell),
          "; > 2 sem:", int((cell["mean"] > 2 * cell["sem"]).sum()))
    if lc == "30":
        print(cell.round(3).sort_values("rel%").to_string())
pc = df[df.planner == c].pivot_table(index=[*ax, "case"], columns="Lc", values="average_reward")
for lc in ("50", "30"):
    dd = (pc[lc] - pc["inf"]).dropna()
    print(f"coop {lc} - inf: {dd.mean():+.4f} ({dd.mean()/pc['inf'].mean()*100:+.2f} %)")
# lead decomposition
for lc in ("50", "30"):
    lead_inf = (pc["inf"] - p["inf"]).mean()
    lead = (pc[lc] - p[lc]).mean()
    dn = (p[lc] - p["inf"]).mean()
    dc = (pc[lc] - pc["inf"]).mean()
    print(f"lead inf {lead_inf:.3f} -> {lc}: {lead:.3f}; shrink {lead_inf-lead:.3f}, of which noncoop gain {dn:.3f} ({dn/(lead_inf-lead)*100:.0f} %), coop loss {-dc:.3f}")
# pairing check
for lc in ("50", "30"):
    x = p["inf"] - p["inf"].groupby(level=[0,1,2]).transform("mean")
    y = p[lc] - p[lc].groupby(level=[0,1,2]).transform("mean")
    print(f"within-cell corr noncoop inf vs {lc}:", round(pd.concat([x, y], axis=1).dropna().corr().iloc[0, 1], 3))
# Finding 3: plans per replan event, per-plan time
print("\nplans per mission, replan events, plans per event, time per plan (wall; CPU where stored):")
t = df.groupby(["planner", "agents.count", "Lc"])[["plans", "replans", "plans_per_round", "timing.planning_time_s.mean", "timing.planning_cpu_s.mean"]].mean()
print(t.round(4).to_string())
tc = df[df.planner == c].groupby(["agents.count", "targets.count", "Lc"])[["timing.planning_time_s.mean", "timing.planning_cpu_s.mean"]].mean().unstack("Lc")
print(tc.round(4).to_string())
