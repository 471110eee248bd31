"""``ssm fly PLAN_OR_RUN``: the flyability report of :mod:`flight.flyability` on the command
line. The CLI (ssm/cli.py) wires :func:`add_fly_parser` and :func:`run_fly` and hands in the
composition root's vehicle resolver (``ssm.build.fly_vehicle``), so that this module flies
JSBSim aircraft without importing them. A bad input is a :class:`ssm.validation.ConfigError`,
which the CLI prints as one line with exit code 2; ``--strict`` exits 3 when the verdict is
NOT FLYABLE.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ssm.validation import (
    ConfigError,
    add_turn_radius_option,
    output_folder,
    positive_float_arg,
)

EXIT_NOT_FLYABLE = 3


def add_fly_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``fly`` command to an ``add_subparsers()`` object; returns its parser."""
    fly = subparsers.add_parser(
        "fly",
        help="re-fly a run's plans (or a plan file) on its aircraft and judge flyability",
        description="Fly every plan of PLAN_OR_RUN (a run folder of 'ssm run', or a plan "
        "JSON file {\"speed\": V, \"paths\": [[[x, y], ...], ...]}) on the aircraft the run "
        "names (dubins with its turning radius, jsbsim:MODEL with its autopilot; a "
        "kinematic run on a Dubins vehicle at the bank limit), and report cross-track error "
        "to the active leg, lag against each plan's schedule, timed and mission-wide "
        "coverage, missed monitoring visits, time outside the arena, peak bank, and a "
        "verdict: FLYABLE, DEGRADED or NOT FLYABLE. Format: docs/flight.md.",
        epilog="Examples: ssm fly runs/demo; ssm fly runs/aerosonde --vehicle dubins; "
        "ssm fly runs/demo --turn-radius 20 --strict",
    )
    fly.add_argument("plan_or_run", type=Path, metavar="PLAN_OR_RUN",
                     help="run folder (with events.jsonl) or plan JSON file")
    fly.add_argument("--vehicle", metavar="dubins|jsbsim:MODEL",
                     help="vehicle to fly (default: the run's own)")
    add_turn_radius_option(fly, "minimum turning radius of the Dubins vehicle, m (default: "
                           "the run's, the aircraft's measured one, or V^2/(g tan bank "
                           "limit))", positive_float_arg)
    fly.add_argument("--bank-limit", type=positive_float_arg, metavar="DEG",
                     help="bank limit the flight is judged against (default: the "
                     "aircraft's, else 45 deg)")
    fly.add_argument("--roll-tau", type=float, metavar="S",
                     help="Dubins vehicle: first-order roll lag, s (default: the aircraft's "
                     "designed bank loop, else 0.3; 0: banks at once)")
    fly.add_argument("--wind", metavar="E,N",
                     help="steady wind, m/s towards east and north (default: the run's)")
    fly.add_argument("--reach", type=positive_float_arg, metavar="M",
                     help="a waypoint is reached within this distance (default: the "
                     "footprint's half-width)")
    fly.add_argument("--visit-tolerance", type=float, default=1.0, metavar="S",
                     help="a planned cell visit counts if flown within +-S s (default 1)")
    fly.add_argument("--threshold", action="append", default=[], metavar="NAME=F,D",
                     help="verdict bounds (flyable, degraded) of coverage, "
                     "monitoring_missed, cross_track_cells or outside_arena; repeatable")
    fly.add_argument("--strict", action="store_true",
                     help=f"exit {EXIT_NOT_FLYABLE} when the verdict is NOT FLYABLE")
    fly.add_argument("--scenario", type=Path,
                     help="scenario file of the run (default: the run's own scenario.json)")
    fly.add_argument("--out", type=Path, help="folder for flyability.json and flyability.png "
                     "(default: RUN/flyability, or next to the plan file)")
    fly.add_argument("--no-figure", action="store_true", help="do not draw the PNG")
    fly.add_argument("--quiet", action="store_true", help="no progress line")
    fly.set_defaults(func=run_fly, resolve_vehicle=None)
    return fly


def _thresholds(texts: list[str]):
    from flight.verdict import Thresholds

    th = Thresholds()
    try:
        for t in texts:
            th = th.with_text(t)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    return th


def _wind(text: str | None) -> tuple[float, float] | None:
    if text is None:
        return None
    try:
        e, n = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--wind {text!r} is not allowed; allowed: two numbers E,N in m/s, "
                          "e.g. 8,0") from None
    return e, n


def run_fly(args) -> int:
    """Run the report, print a table, write flyability.json (+ .png)."""
    from flight.flyability import assess, load_input, plot_report, public
    from flight.flyability_metrics import Tolerances, default_reach

    resolve = args.resolve_vehicle  # ssm.build.fly_vehicle, set by the CLI
    th = _thresholds(args.threshold)
    inp = load_input(args.plan_or_run, args.scenario)
    try:
        tol = Tolerances(args.reach if args.reach is not None else default_reach(inp.grid),
                         args.visit_tolerance)
    except ValueError as exc:
        raise ConfigError(f"--visit-tolerance: {exc}") from None
    vehicle = resolve(inp.scenario, inp.speed, args.vehicle, args.turn_radius, args.bank_limit,
                      _wind(args.wind), args.roll_tau)
    show = not args.quiet and sys.stderr.isatty()
    end = max(w.t1 for w in inp.windows)

    def progress(t: float) -> None:
        if show:
            print(f"\rflying {vehicle.label}: {t:7.1f} of {end:.1f} s", end="", file=sys.stderr)

    if args.out is not None:
        out = args.out
    elif inp.kind == "run":
        out = inp.path / "flyability"
    else:
        out = inp.path.with_name(inp.path.stem + "_flyability")
    output_folder(out, "--out")  # before the flight, so nothing computed is lost to it
    report = assess(inp, vehicle, tol, th, progress)
    if show:
        print(file=sys.stderr)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "flyability.json").write_text(json.dumps(public(report), indent=2) + "\n")
    except OSError as exc:
        raise ConfigError(f"--out '{out}' cannot be written ({exc.strerror}); allowed: a "
                          "folder you can write to") from None
    files = ["flyability.json"]
    if not args.no_figure:
        plot_report(report, inp, out / "flyability.png")
        files.append("flyability.png")
    print_report(report, inp)
    print(f"outputs: {out}/ ({', '.join(files)})")
    if args.strict and report["verdict"] == "NOT FLYABLE":
        return EXIT_NOT_FLYABLE
    return 0


def print_report(report: dict, inp) -> None:
    """The report as a few lines and a table per agent (what the CLI prints)."""
    v = report["vehicle"]
    src = v["sources"]
    print(f"{inp.kind} {inp.path}: {len(inp.windows)} plan(s) of {inp.n_agents} agent(s)")
    print(f"vehicle   {v['vehicle']} ({src['vehicle']}) at {v['speed_mps']:g} m/s")
    print(f"r_c       {v['turn_radius_m']:.1f} m ({src['turn_radius_m']})")
    print(f"bank      limit {v['bank_limit_deg']:g} deg ({src['bank_limit_deg']})")
    if "roll_time_constant_s" in src:
        print(f"roll      {src['roll_time_constant_s']}")
    if any(v["wind_mps"]):
        print(f"wind      {v['wind_mps'][0]:g} m/s east, {v['wind_mps'][1]:g} m/s north "
              f"({src['wind_mps']})")
    g, tol = report["grid"], report["tolerances"]
    print(f"grid      {g['nx']} x {g['ny']} cells of {g['cell_size_m']:g} m, footprint "
          f"{g['footprint']}, dT {g['dt_s']:g} s ({g['source']})")
    print(f"judged    reach {tol['reach_m']:g} m, visits within +-{tol['visit_tolerance_s']:g} s")
    print(f"{'agent':>5} {'xtrack rms':>10} {'max':>7} {'lag med':>8} {'lag last':>8} "
          f"{'missed wp':>9} {'timed':>6} {'mission':>7} {'monitor':>9} {'outside':>7} "
          f"{'bank':>5}  verdict")

    def f(x, fmt="{:.1f}"):
        return "-" if x is None else fmt.format(x)

    for ag in report["agents"]:
        xt, lag, cov = ag["cross_track_m"], ag["lag_s"], ag["coverage"]
        wp, mon = ag["waypoints"], ag["monitoring_visits"]
        bank = ag.get("peak_bank_deg")
        print(f"{ag['agent']:>5} {f(xt['rms']) + ' m':>10} {f(xt['max']) + ' m':>7} "
              f"{f(lag['median'], '{:+.2f}') + ' s':>8} {f(lag['last'], '{:+.2f}') + ' s':>8} "
              f"{wp['missed']:>4} of {wp['due']:<3} {100 * cov['timed_fraction']:>5.1f}% "
              f"{100 * cov['mission_fraction']:>6.1f}% {mon['missed']:>3} of {mon['planned']:<3} "
              f"{100 * ag['outside_arena']['fraction']:>6.1f}% {f(bank, '{:.0f}'):>5}  "
              f"{ag['verdict']}")
    print(f"verdict   {report['verdict']}")
    for ag in report["agents"]:
        for why in ag["reasons"]:
            print(f"  agent {ag['agent']}: {why}")
