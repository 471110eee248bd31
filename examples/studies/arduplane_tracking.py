"""How closely a real ArduPlane flies the closed loop's plans (docs/autopilots.md, "Tracking
on ArduPlane").

Starts an ArduPlane SITL (``SSM_ARDUPLANE_SITL`` names its binary, as for ``pytest -m sitl``)
for each run, flies the chapter 4 case study at the Aerosonde's scale at the SITL plane's
22 m/s cruise for 160 s with the reactive planner, and measures the run's trace against
each plan's active leg with ``ssm fly``'s metrics (reach 50 m). One line per run.

    SSM_ARDUPLANE_SITL=.../build/sitl/bin/arduplane \\
        python examples/studies/arduplane_tracking.py --mode mission --runs 5 [--turn-radius 25]
            [--path-radius 40]   # the vehicle path model at 40 m (D66)
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "mission"))

from sitl_kit import ArduPlaneSITL  # noqa: E402 (the SITL tests' starter)

from flight.flyability import load_input  # noqa: E402
from flight.flyability_metrics import Tolerances, agent_metrics  # noqa: E402
from flight.refly import Samples, fly_planned, fly_predicted  # noqa: E402
from ssm.build import make_vehicles  # noqa: E402
from ssm.runner import run_mission  # noqa: E402
from ssm.scenario import load_scenario  # noqa: E402


def one_run(folder: Path, mode: str, lookahead: float, turn_radius: float,
            path_radius: float = 0.0) -> str:
    sitl = ArduPlaneSITL(folder / "sitl", 10.0)
    try:
        text = (ROOT / "examples" / "chapter4_aerosonde.toml").read_text()
        p = folder / "scenario.toml"
        p.write_text(text.replace('vehicle = "jsbsim:aerosonde"',
                                  f'vehicle = "mavlink:{sitl.connection}"')
                     .replace("speed = 25.0", "speed = 22.0")
                     + f'\n[mission]\nheight = 80.0\nmode = "{mode}"\nacceptance_radius = 30.0\n'
                     f"lookahead = {lookahead}\nturn_radius = {turn_radius}\n")  # fmt: skip
        over = {"time.duration": 160.0, "output.figures": False, "planner.name": "reactive"}
        if path_radius > 0:  # plan for the autopilot's flight (docs/decisions.md D66)
            over |= {"planner.path_model": "vehicle", "planner.path_radius": path_radius}
        s = load_scenario(p, over)
        run = folder / "run"
        summary = run_mission(s, vehicles=make_vehicles(s), out_dir=run).summary
    finally:
        sitl.stop()
    inp = load_input(run)
    with (run / "trace.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    xy = np.array([[float(r["agent0_x"]), float(r["agent0_y"])] for r in rows])
    heading = np.array([float(r["agent0_heading"]) for r in rows])
    m = agent_metrics(inp.windows, fly_planned(inp.windows, inp.speed, inp.dt), Samples(t, xy),
                      inp.grid, inp.speed, Tolerances(50.0))  # fmt: skip
    xt = m["cross_track_m"]
    line = (f"{mode} {summary['status']}: distance to the active leg median {xt['median']:.1f} m, "
            f"p90 {xt['p90']:.1f} m; timed coverage {100 * m['coverage']['timed_fraction']:.1f} %;"
            f" outside {100 * m['outside_arena']['fraction']:.1f} %; reward "
            f"{summary['average_reward']:.3f}")
    if path_radius > 0:  # against the flight the planner predicted (D66)
        flown = Samples(t, xy, heading=heading)
        planned = fly_predicted(inp.windows, flown, inp.speed, inp.dt, path_radius)
        p = agent_metrics(inp.windows, planned, flown, inp.grid, inp.speed, Tolerances(50.0),
                          planned_flight=True)
        line += (f"; against the predicted flight: distance median "
                 f"{p['cross_track_m']['median']:.1f} m, timed coverage "
                 f"{100 * p['coverage']['timed_fraction']:.1f} %")
    return line


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("mission", "guided"), default="mission")
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--lookahead", type=float, default=240.0)
    ap.add_argument("--turn-radius", type=float, default=0.0)
    ap.add_argument("--path-radius", type=float, default=0.0,
                    help="plan with the vehicle path model at this radius (m)")
    args = ap.parse_args()
    for k in range(args.runs):
        with tempfile.TemporaryDirectory() as tmp:
            print(f"run {k + 1}: " + one_run(Path(tmp), args.mode, args.lookahead,
                                             args.turn_radius, args.path_radius), flush=True)


if __name__ == "__main__":
    main()
