"""Flyability of the turning-radius study's plans (docs/turning-radius.md, "Flyability").

For each r_c of examples/experiments/turning_radius.toml and each of ``--cases`` seeds, run
the chapter 4 case study with the reactive planner on its vehicle (kinematic at r_c = 0,
else the Dubins vehicle), then judge the run with ``ssm fly``'s report on the run's own
vehicle (for r_c = 0: a Dubins vehicle at the 45 deg bank limit, r_c = V^2 / g = 40.8 m).
Prints one Markdown row per r_c: medians over the cases, and how many were FLYABLE,
DEGRADED and NOT FLYABLE.

    python examples/studies/turning_radius_flyability.py --cases 10 [--path-model vehicle]

With ``--path-model vehicle`` the planners value their waypoints on the vehicle's
predicted flight (docs/decisions.md D66), and ``ssm fly`` takes that flight as the planned
track; at r_c = 0 (the kinematic vehicle) that is the agile model.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from flight.flyability import assess, load_input
from ssm.build import fly_vehicle, make_vehicles
from ssm.runner import run_mission
from ssm.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
RADII = (0.0, 5.0, 10.0, 20.0, 40.0, 80.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10)
    ap.add_argument("--planner", default="reactive")
    ap.add_argument("--path-model", choices=("agile", "vehicle"), default="agile",
                    help="the planners' path model (docs/decisions.md D66); the thesis's: agile")
    args = ap.parse_args()
    print("| r_c (m) | reward | timed coverage | missed monitoring | xtrack RMS (m) | "
          "outside arena | peak bank (deg) | FLYABLE / DEGRADED / NOT |")
    print("|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for r in RADII:
            over = {"output.figures": False, "planner.name": args.planner,
                    "planner.iterations": 150, "planner.samples": 16,
                    "planner.path_model": args.path_model}
            if r > 0:
                over |= {"agents.vehicle": "dubins", "agents.turn_radius": r}
            rows, counts = [], {"FLYABLE": 0, "DEGRADED": 0, "NOT FLYABLE": 0}
            for seed in range(args.cases):
                s = load_scenario(ROOT / "examples" / "chapter4_case_study.toml",
                                  over | {"seed": seed})
                out = Path(tmp) / f"r{r:g}-s{seed}"
                summary = run_mission(s, vehicles=make_vehicles(s), out_dir=out).summary
                inp = load_input(out)
                rep = assess(inp, fly_vehicle(inp.scenario, inp.speed))
                ag = rep["agents"][0]
                counts[rep["verdict"]] += 1
                rows.append((summary["average_reward"], ag["coverage"]["timed_fraction"],
                             ag["monitoring_visits"]["missed_fraction"],
                             ag["cross_track_m"]["rms"], ag["outside_arena"]["fraction"],
                             ag["peak_bank_deg"]))
            m = np.median(np.array(rows), axis=0)
            print(f"| {r:g} | {m[0]:.3f} | {100 * m[1]:.1f} % | {100 * m[2]:.0f} % | "
                  f"{m[3]:.1f} | {100 * m[4]:.1f} % | {m[5]:.0f} | "
                  f"{counts['FLYABLE']} / {counts['DEGRADED']} / {counts['NOT FLYABLE']} |",
                  flush=True)


if __name__ == "__main__":
    main()
