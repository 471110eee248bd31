"""The numbers quoted in docs/cooperation.md ("Limited communication: the mechanisms") from docs/results/limited_range/*.json (instrumented missions)."""
from __future__ import annotations

import glob
import json
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[3]
RUNS = ROOT / "docs" / "results" / "limited_range"  # the diagnostic missions' records
sys.path.insert(0, str(ROOT))


rows = []
for f in sorted(glob.glob(str(RUNS / "*.json"))):
    d = json.loads(Path(f).read_text())
    a = d.pop("args")
    d.update(kind=a["kind"], planner=a["planner"][:4], Lc=a["lc"], seed=a["seed"], iv=a["intervention"], m=a["m"], n=a["n"])
    rows.append(d)
df = pd.DataFrame(rows)
print("missions:", len(df), df.groupby(["kind", "m", "n"]).size().to_dict())
ev = df[df.kind == "evasive"]
base = ev[(ev.planner == "coop") & (ev.iv == "none") & (ev.Lc == "30")].set_index("seed").average_uncertainty
b50 = ev[(ev.planner == "coop") & (ev.iv == "none") & (ev.Lc == "50")].set_index("seed").average_uncertainty
inf = ev[(ev.planner == "coop") & (ev.iv == "none") & (ev.Lc == "inf")].set_index("seed").average_uncertainty
print("\nEvasive m=3 n=5 V=2.5, cooperative; paired by seed against the same-range baseline:")
for (lc, iv), g in ev[ev.planner == "coop"].groupby(["Lc", "iv"]):
    u = g.set_index("seed").average_uncertainty
    ref = {"30": base, "50": b50, "inf": inf}[lc]
    dd = (u - ref.reindex(u.index))
    gap = (ref - inf).reindex(u.index)
    print(f"  L={lc:>3} {iv:24s} seeds {list(u.index)} U={u.mean():6.2f}  vs baseline same seeds {ref.reindex(u.index).mean():6.2f}"
          f"  diff {dd.mean():+6.2f}  recovered share of the range gap {(-dd.sum()/gap.sum() if lc!='inf' else float('nan')):.2f}")
cols = ["pair_within_Lc_frac", "pair_within_30_frac", "pair_within_50_frac", "group_size_per_step_mean", "agent_steps_alone_frac",
        "group_size_per_plan_mean", "agent_plans", "agent_plans_computed", "teammate_footprint_overlap_mean", "teammate_steps_not_flown_frac",
        "own_map_extra_rel", "mean_known", "pair_dist_mean", "footprint_pair_overlap_mean", "window10s_multi_swept_frac", "window10s_cells_swept_mean"]
pd.set_option("display.width", 250)
print(ev.groupby(["planner", "Lc", "iv"])[cols].mean().round(3).T.to_string())
print("\nCPU per computed plan by group size (mean s, count), pooled over runs:")
for (kind, _pl, lc, m), g in df[df.planner == "coop"].groupby(["kind", "planner", "Lc", "m"]):
    if lc == "inf":
        continue
    acc = {}
    for d in g[g.iv == "none"].cpu_per_plan_by_group_size:
        for s, (t, c) in d.items():
            acc.setdefault(int(s), []).append((t, c))
    tab = {s: (round(sum(t * c for t, c in v) / sum(c for _, c in v), 4), sum(c for _, c in v)) for s, v in sorted(acc.items())}
    sub = g[g.iv == "none"]
    print(f"  {kind} m={m} L={lc}: runs {len(sub)}, mean group per plan {sub.group_size_per_plan_mean.mean():.2f}, "
          f"mean CPU/plan {sub.planning_cpu_mean.mean():.4f}; by size {tab}")
inf_ev = ev[(ev.planner == "coop") & (ev.Lc == "inf")]
print(f"  evasive m=3 unlimited: CPU per joint plan {inf_ev.planning_cpu_mean.mean():.4f} (group 3), plans computed {inf_ev.agent_plans_computed.mean():.1f}")
print("\nRandom m=5 n=7 p_s=0.7:")
rc = ["average_reward", "mean_known", "redetections", "losses", "agent_plans", "group_size_per_step_mean", "pair_dist_mean", "pair_within_10_frac",
      "footprint_pair_overlap_mean", "dup_seen_frac", "window10s_multi_swept_frac", "window10s_cells_swept_mean", "agent_known_mean"]
r = df[df.kind == "random"]
print(r.groupby(["planner", "Lc", "iv"])[rc].mean().round(3).T.to_string())
print(r.pivot_table(index="seed", columns=["planner", "Lc", "iv"], values="average_reward").round(3).to_string())
