"""Finding 1 from the committed stores: evasive targets, cooperative vs non-cooperative
across L_c (fig6_12 unlimited, fig6_15 50 m, fig6_16 30 m). Paired by (cell, case): the
seed is hashed from the cell dict (axes only; comm_range is a [set] key), so case i of a
cell meets the same targets in all three stores (checked below on the non-cooperative
initial conditions via first_detection_s / first replans is not possible; we check the
correlation of cases instead)."""
from __future__ import annotations

import pandas as pd
from _stores import by_range  # this folder is on sys.path when run as a script

S = {"inf": "fig6_12", "50": "fig6_15", "30": "fig6_16"}
ax = ["agents.count", "targets.count", "targets.speed"]
df = by_range(S)
piv = df.pivot_table(index=[*ax, "case"], columns=["planner", "Lc"], values="average_uncertainty")
print("missions per store/planner:", df.groupby(["Lc", "planner"]).size().to_dict())
# per-cell means
cm = df.groupby([*ax, "planner", "Lc"]).average_uncertainty.mean().unstack(["planner", "Lc"])
c, n = "cooperative", "noncooperative"
r = pd.DataFrame({
    "coop50/inf": cm[(c, "50")] / cm[(c, "inf")], "coop30/inf": cm[(c, "30")] / cm[(c, "inf")],
    "nc50/inf": cm[(n, "50")] / cm[(n, "inf")], "nc30/inf": cm[(n, "30")] / cm[(n, "inf")],
    # share of the cooperative advantage (nc_inf - c_inf) that the range takes away
    "lost50": (cm[(c, "50")] - cm[(c, "inf")]) / (cm[(n, "inf")] - cm[(c, "inf")]),
    "lost30": (cm[(c, "30")] - cm[(c, "inf")]) / (cm[(n, "inf")] - cm[(c, "inf")]),
})
print("\nmedian over 72 cells:\n", r.median().round(3).to_string())
print("\nby m (median over cells):\n", r.groupby("agents.count").median().round(3).to_string())
print("\ncell m=3 n=5 V=2.5:\n", cm.loc[(3, 5, 2.5)].round(2).to_string())
print(r.loc[(3, 5, 2.5)].round(3).to_string())
# pairing check: correlation of case uncertainty across stores (noncooperative)
for lc in ("50", "30"):
    x = piv[(n, "inf")]
    y = piv[(n, lc)]
    g = pd.DataFrame({"x": x, "y": y}).dropna()
    g["x"] -= g.groupby(level=[0, 1, 2]).x.transform("mean")
    g["y"] -= g.groupby(level=[0, 1, 2]).y.transform("mean")
    print(f"within-cell corr of case uncertainty, noncoop inf vs {lc}:", round(g.x.corr(g.y), 3))
# plans per replan event and per mission, cooperative, m = 3
print("\nplans, replan events, plans/event (mean over missions):")
print(df.groupby(["planner", "agents.count", "Lc"])[["plans", "replans", "plans_per_round", "timing.planning_cpu_s.mean", "mean_known", "detections"]].mean().round(3).to_string())
