"""Recompute the headline numbers of docs/claims.md (claims C1-C12) from the result stores.

    python examples/studies/claims_numbers.py [docs/results]

Read only (ssm.load_results opens each store to read). Paired differences are over the same
(cell, case) of two planners; 95 % Student-t intervals. tests/ssm/test_claims.py checks that
the page quotes what this computes for the headline numbers.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

import ssm

R = ["agents.count", "targets.p_stay", "targets.count"]  # chapter 6, random targets
E = ["agents.count", "targets.speed", "targets.count"]  # chapter 6, evasive targets
C4 = ["sensor.model", "targets.p_stay", "targets.count"]  # Fig. 4.18's cells


def ci(x):
    x = np.asarray(x, float)
    m = x.mean()
    h = stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x))
    return m, m - h, m + h, len(x)


def fmt(x, d=3):
    m, lo, hi, n = ci(x)
    return f"{m:+.{d}f} [{lo:+.{d}f}, {hi:+.{d}f}] (n = {n})"


class Stores:
    """The stores of a results folder by name, each read once."""

    def __init__(self, results: Path):
        self.results = results
        self.cache: dict[str, pd.DataFrame] = {}

    def __call__(self, name: str) -> pd.DataFrame:
        if name not in self.cache:
            self.cache[name] = ssm.load_results(self.results / f"{name}.sqlite")
        return self.cache[name]


def only(d, planner):
    return d[(d.status == "completed") & (d.planner == planner)]


def paired(d, a, b, metric, cells):
    d = d[d.status == "completed"]
    A = d[d.planner == a].set_index([*cells, "case"])[metric]
    B = d[d.planner == b].set_index([*cells, "case"])[metric]
    j = pd.concat([A, B], axis=1, keys=["a", "b"]).dropna()
    j["diff"] = j.a - j.b
    return j


def cells_summary(j, cells):
    r = j.groupby(level=cells)["diff"].apply(lambda x: ci(x))
    return (sum(v[1] > 0 for v in r), sum(v[2] < 0 for v in r), sum(v[0] >= 0 for v in r), len(r))


C12 = ["condition", "agents.comm_range"]


def c12_lines(d, metric):
    """Per condition and range: cooperative - non-cooperative (paired), its share of the
    non-cooperative mean, and each team's mean relative to its own at the case study."""
    j = paired(d, "cooperative", "noncooperative", metric, C12)
    base = j.xs("case study", level="condition").groupby(level="agents.comm_range")[["a", "b"]].mean()
    out = []
    for (cond, rng), g in j.groupby(level=C12, sort=False):
        rel = g["diff"].mean() / g.b.mean()
        ca, cb = g.a.mean() / base.a[rng] - 1.0, g.b.mean() / base.b[rng] - 1.0
        out.append(f"{cond}, L_c {rng}: coop - noncoop {fmt(g['diff'])} ({rel:+.1%}); "
                   f"against the case study: coop {ca:+.0%}, noncoop {cb:+.0%}")
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("results", nargs="?", default="docs/results")
    args = ap.parse_args()
    S = Stores(Path(args.results))

    print("C1 Fig. 4.18 (fig4_18), pooled paired average reward")
    d = S("fig4_18")
    for a, b in [("reactive", "fsoa"), ("hybrid", "fsoa"), ("reactive", "hybrid")]:
        j = paired(d, a, b, "average_reward", C4)
        up, down, ge, n = cells_summary(j, C4)
        print(f"  {a} - {b}: {fmt(j['diff'])}; cells: mean >= 0 {ge}/{n}, CI above 0 {up}, below 0 {down}")
        for s in ["perfect", "imperfect"]:
            print(f"     {s}: {fmt(j.xs(s, level='sensor.model')['diff'])}")
    print("  mean reward by sensor:", d.groupby(["planner", "sensor.model"]).average_reward.mean().round(3).to_dict())

    print("C2 Table 4.1 (fig4_18), mean wall time per plan (s) by n")
    print(d.groupby(["planner", "targets.count"])["timing.planning_time_s.mean"].mean().unstack().round(4).to_string())
    h = S("effort_ch4_hybrid")
    ax = next(c for c in h.columns if c.startswith("planner."))
    hh = h.set_index(["case", ax]).average_reward.unstack()
    print("  effort_ch4_hybrid 10x - 1x:", fmt(hh.iloc[:, 1] - hh.iloc[:, 0]) if "10x" in str(hh.columns[1]) else fmt(hh.iloc[:, 0] - hh.iloc[:, 1]))

    print("C4 Figs. 4.21-4.23")
    q = S("fig4_21_quick")
    for n in (3, 5):
        j = paired(q[q["targets.count"] == n], "reactive", "fsoa", "average_reward", ["targets.count"])
        print(f"  fig4_21_quick n = {n}: reactive - fsoa {fmt(j['diff'])}")
    p = S("turning_radius_path_models")
    j = paired(p[(p.turn_radius == 5) & (p.path == "agile")], "reactive", "fsoa", "average_reward", ["turn_radius"])
    print("  turning_radius_path_models r_c = 5 agile: reactive - fsoa", fmt(j["diff"]))
    g = S("fig4_22")
    for a, b in [("reactive", "fsoa"), ("reactive", "hybrid"), ("hybrid", "fsoa")]:
        print(f"  fig4_22 {a} - {b}:", fmt(paired(g, a, b, "average_reward", ["targets.p_stay", "targets.count"])["diff"]))
    print("  fig4_22 reward by p_s:", g.groupby(["planner", "targets.p_stay"]).average_reward.mean().round(3).to_dict())
    f = S("fig4_23")
    for w in (140, 180):
        j = paired(f[f["arena.width"] == w], "reactive", "fsoa", "average_reward", ["arena.width", "targets.count", "targets.p_stay"])
        print(f"  fig4_23 L = {w}: reactive - fsoa {fmt(j['diff'])}")
    print("  fig4_23 mean reward by L:", f.groupby(["arena.width", "planner"]).average_reward.mean().round(3).to_dict())
    print(S("limits_ch4").groupby(["arena.width", "targets.p_stay", "targets.count"]).average_reward.mean().unstack().round(2).to_string())

    print("C5 Figs. 5.9-5.11")
    q = S("fig5_9_quick")
    for v in (1.0, 2.0):
        j = paired(q[q["targets.speed"] == v], "dynamic", "fixed_pattern", "average_uncertainty", ["targets.speed", "targets.count"])
        print(f"  fig5_9_quick V_t = {v}: dynamic - fixed {fmt(j['diff'], 1)} ({j.a.mean():.1f} vs {j.b.mean():.1f})")
    print(S("limits_ch5").groupby(["arena.width", "targets.speed"]).average_uncertainty.mean().round(0).unstack().to_string())
    f = S("fig5_9")
    j = paired(f, "dynamic", "fixed_pattern", "average_uncertainty", ["targets.speed", "targets.count"])
    up, down, ge, n = cells_summary(j, ["targets.speed", "targets.count"])
    rel = j.groupby(level=["targets.speed", "targets.count"]).apply(lambda x: x["diff"].mean() / x.b.mean())
    print(f"  fig5_9 (r_c = 5 m, 30 cases): dynamic - fixed CI below 0 in {down}/{n} feasible cells, "
          f"{rel.min():+.0%}..{rel.max():+.0%}, dynamic higher in {int((j['diff'] > 0).sum())} of {len(j)} pairs; "
          f"fixed pattern infeasible at V_t {sorted(f[f.status == 'infeasible']['targets.speed'].unique())}")

    print("C6 Fig. 5.8 / Table 5.1 (fig5_8)")
    d = S("fig5_8")
    j = paired(d, "dynamic", "fixed_pattern", "average_uncertainty", ["targets.speed", "targets.count"])
    r = j.groupby(level=["targets.speed", "targets.count"]).apply(lambda x: pd.Series({"hi": ci(x["diff"])[2], "ratio": x.b.mean() / x.a.mean()}))
    print(f"  feasible cells with CI below 0: {(r.hi < 0).sum()}/{len(r)}; fixed/dynamic ratio by V_t:",
          r.groupby(level=0).ratio.agg(["min", "max"]).round(1).to_dict("index"))
    print("  infeasible fixed-pattern rows:", int((d.status == "infeasible").sum()), "at V_t", sorted(d[d.status == "infeasible"]["targets.speed"].unique()))
    print("  Table 5.1:", d[d.planner == "dynamic"].groupby("targets.count")["timing.planning_time_s.mean"].mean().round(4).to_dict())

    print("C7 Fig. 6.17 (fig6_17_quick)")
    q = S("fig6_17_quick")
    for n in (3, 5):
        print(f"  n = {n}: coop - noncoop", fmt(paired(q[q["targets.count"] == n], "cooperative", "noncooperative", "average_reward", ["targets.count"])["diff"]))

    print("C7/C12 Figs. 6.17-6.40 reduced (fig6_17-6_40_quick_random / _evasive)")
    for kind, metric in (("random", "average_reward"), ("evasive", "average_uncertainty")):
        for line in c12_lines(S(f"fig6_17-6_40_quick_{kind}"), metric):
            print(f"  {kind} {line}")

    print("C9/C10 chapter 6, cooperative - non-cooperative per cell")
    for name, metric, cells in [("fig6_5", "average_reward", R), ("fig6_6", "average_reward", R),
                                ("fig6_13", "average_reward", R), ("fig6_14", "average_reward", R),
                                ("fig6_12", "average_uncertainty", E), ("fig6_15", "average_uncertainty", E),
                                ("fig6_16", "average_uncertainty", E)]:
        j = paired(S(name), "cooperative", "noncooperative", metric, cells)
        rel = j.groupby(level=cells).apply(lambda x: x["diff"].mean() / x.b.mean())
        up, down, ge, n = cells_summary(j, cells)
        good = up if metric == "average_reward" else down
        print(f"  {name}: cells {n}, pairs/cell {j.groupby(level=cells).size().min()}-{j.groupby(level=cells).size().max()}, "
              f"CI clear of 0 in the right direction {good}/{n}, relative {rel.min():+.3f}..{rel.max():+.3f}, pooled {fmt(j['diff'])}")
    for planner in ["cooperative", "noncooperative"]:
        for names, metric, cells in [(["fig6_5", "fig6_13", "fig6_14"], "average_reward", R),
                                     (["fig6_12", "fig6_15", "fig6_16"], "average_uncertainty", E)]:
            J = pd.concat({n: only(S(n), planner).set_index([*cells, "case"])[metric] for n in names}, axis=1).dropna()
            full, l50, l30 = names
            cm = J.groupby(level=cells).mean()
            print(f"  {planner} {metric}: 50 m - full {fmt(J[l50] - J[full])}; 30 m - full {fmt(J[l30] - J[full])}; "
                  f"30 m - 50 m {fmt(J[l30] - J[l50])}; cell ratio 30 m / full median {(cm[l30] / cm[full]).median():.2f}")

    print("C11 Tables 6.1-6.6: cooperative time per plan by (m, n)")
    for name, col in [("fig6_5", "timing.planning_time_s.mean"), ("fig6_13", "timing.planning_cpu_s.mean"),
                      ("fig6_14", "timing.planning_cpu_s.mean"), ("fig6_12", "timing.planning_cpu_s.mean"),
                      ("fig6_15", "timing.planning_cpu_s.mean"), ("fig6_16", "timing.planning_cpu_s.mean")]:
        d = S(name)
        t = d.groupby(["agents.count", "targets.count", "planner"])[col].mean().unstack()
        print(f"  {name} ({col.split('.')[1]}): coop {t.cooperative.min():.4f}-{t.cooperative.max():.4f} s; "
              f"coop/noncoop {(t.cooperative / t.noncooperative).min():.2f}-{(t.cooperative / t.noncooperative).max():.2f}")


if __name__ == "__main__":
    sys.exit(main())
