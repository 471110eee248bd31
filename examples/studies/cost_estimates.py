"""What each chapter 6 limits study (Figs. 6.17-6.40) would cost at 30 cases, from what its
missions cost where they were measured: docs/experiments.md's table.

    python examples/studies/cost_estimates.py [--cases 30]

For every cell and planner of a full file, the mean wall time of a mission with the same
team and target count (m, n) and range L_c in the committed chapter 6 store of that range
(random targets: fig6_5 / fig6_13 / fig6_14 for L_c unlimited / 50 / 30 m; evasive:
fig6_12 / fig6_15 / fig6_16), times the factor the file's extreme condition costs against
the case study in the reduced stores (fig6_17-6_40_quick_random / _evasive: the same planner
and range, m = 2, n = 3; their 30 m factor is used for 50 m too). Wall times of sweeps on
two workers of this machine, on different days and loads: worker-hours, to within a factor
of about 1.5.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import ssm  # noqa: E402
from ssm.experiment import load_experiment  # noqa: E402

RESULTS = ROOT / "docs" / "results"
BASE = {"random": {"inf": "fig6_5", 50.0: "fig6_13", 30.0: "fig6_14"},
        "evasive": {"inf": "fig6_12", 50.0: "fig6_15", 30.0: "fig6_16"}}
# file: (target kind, the reduced stores' condition it is costed by)
FILES = {"fig6_17-6_19": ("random", "r_c = 5 m"), "fig6_20-6_22": ("evasive", "r_c = 5 m"),
         "fig6_23-6_25": ("random", "p_s = 0.3"), "fig6_26-6_28": ("random", "140 m"),
         "fig6_29-6_31": ("random", "180 m"), "fig6_32-6_34": ("evasive", "V_t = 6 m/s"),
         "fig6_35-6_37": ("evasive", "140 m"), "fig6_38-6_40": ("evasive", "180 m")}


def _wall(d, keys):
    return d.groupby(keys)["timing.wall_time_s"].mean()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=30)
    args = ap.parse_args()
    base = {kind: {rng: _wall(ssm.load_results(RESULTS / f"{name}.sqlite"),
                              ["agents.count", "targets.count", "planner"])
                   for rng, name in names.items()} for kind, names in BASE.items()}
    quick = {kind: _wall(ssm.load_results(RESULTS / f"fig6_17-6_40_quick_{kind}.sqlite"),
                         ["condition", "agents.comm_range", "planner"]) for kind in BASE}
    print(f"| file | cells | missions at {args.cases} cases | condition factor (coop, noncoop) "
          "| estimated worker-hours |")
    print("|---|---|---|---|---|")
    for name, (kind, condition) in FILES.items():
        exp = load_experiment(ROOT / "examples" / "experiments" / f"{name}.toml")
        total = 0.0
        factors = {}
        for cell in exp.cells:
            rng = cell["agents.comm_range"]
            q_rng = "inf" if rng == "inf" else 30.0
            for planner in exp.planners:
                f = quick[kind][(condition, q_rng, planner)] / quick[kind][("case study", q_rng, planner)]
                factors.setdefault(planner, []).append(f)
                total += f * base[kind][rng][(cell["agents.count"], cell["targets.count"], planner)]
        fac = ", ".join(f"{min(v):.2f}-{max(v):.2f}" for v in factors.values())
        missions = len(exp.cells) * len(exp.planners) * args.cases
        print(f"| `{name}.toml` | {len(exp.cells)} | {missions:,} | {fac} | "
              f"{total * args.cases / 3600:,.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
