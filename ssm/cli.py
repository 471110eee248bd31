"""The ``ssm`` command line. ``ssm --help`` lists the commands; each has its own ``--help``.

Exit codes: 0 success, 1 the mission failed while running (e.g. a vehicle fault), 2 bad input
(a one-line message on stderr naming the key, the value and what is allowed).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ssm import __version__
from ssm.validation import (
    ConfigError,
    cases_arg,
    one_line,
    output_file,
    output_folder,
    workers_arg,
)

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2
REPORT_FORMATS = ("markdown", "csv", "json", "parquet")
REPLAY_FPS, REPLAY_DPI = 10.0, 150  # ssm animate's and ssm run --animate's defaults
RUN_TABLES = ("agents", "targets", "series", "events")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line and exit code 2, like config errors
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)}\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="ssm",
        description="Simultaneous search and monitoring by UAVs: run the thesis's planners "
        "in a closed-loop simulation.",
        epilog="Scenario file format: docs/scenarios.md. Example: "
        "ssm run examples/chapter4_case_study.toml --planner greedy --seed 3",
    )
    p.add_argument("--version", action="version", version=f"ssm {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    run = sub.add_parser(
        "run",
        help="run one mission and write its run folder",
        description="Run one closed-loop mission of SCENARIO and write trace.csv, "
        "events.jsonl, summary.json and figures into the run folder.",
    )
    run.add_argument("scenario", type=Path, help="scenario TOML file")
    run.add_argument("--planner", help="planner name (overrides [planner] name); "
                     "see 'ssm planners'")
    run.add_argument("--seed", type=int, help="random seed (overrides the scenario's seed)")
    run.add_argument("--duration", type=float, help="mission length in s (overrides time.duration)")
    run.add_argument("--vehicle", help="agents.vehicle: kinematic, dubins or jsbsim:MODEL "
                     "(overrides the scenario's; docs/scenarios.md)")
    _add_set(run)
    run.add_argument("--out", type=Path, help="run folder (default: runs/NAME-PLANNER-seedN)")
    run.add_argument("--no-figures", action="store_true", help="do not draw the PNG figures")
    run.add_argument("--animate", action="store_true",
                     help="also write a replay, replay.gif, into the run folder "
                     "(as 'ssm animate RUN' does)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=cmd_run)

    anim = sub.add_parser(
        "animate",
        help="a replay of a run as a GIF or MP4",
        description="Replay the run folder RUN (written by 'ssm run'): the arena with P_u or "
        "the occupancy maps, targets, footprints, plans and tracks, above the reward or "
        "uncertainty trace.",
    )
    anim.add_argument("run", type=Path, help="run folder")
    _add_animation_options(anim)
    anim.add_argument("--quiet", action="store_true", help="no progress bar")
    anim.set_defaults(func=cmd_animate)

    check = sub.add_parser(
        "check",
        help="validate a scenario file without running it",
        description="Validate SCENARIO and print what it describes; exit 2 on a bad value.",
    )
    check.add_argument("scenario", type=Path, help="scenario TOML file")
    _add_set(check)
    check.set_defaults(func=cmd_check)

    sweep = sub.add_parser(
        "sweep",
        help="run an experiment's cases into a resumable results store",
        description="Run every case of EXPERIMENT (scenario cells x planners x cases) and "
        "record each in OUT/results.sqlite as it finishes. Rerunning the same command resumes "
        "a killed sweep; a store of another experiment is refused.",
    )
    sweep.add_argument("experiment", type=Path, help="experiment TOML file (or, with --vary, "
                       "a scenario file)")
    sweep.add_argument("--vary", action="append", default=[], metavar="KEY=V1,V2,...",
                       help="a one-command study of a SCENARIO file: an axis of a dotted "
                       "scenario key and its values (repeatable), e.g. --vary "
                       "agents.turn_radius=10,20,40")
    sweep.add_argument("--planners", help="with --vary: the planners to compare, comma "
                       "separated (default the scenario's own)")
    sweep.add_argument("--name", help="with --vary: the study's name (default SCENARIO-vary)")
    sweep.add_argument("--planner-set", action="append", default=[],
                       metavar="PLANNER.KEY=VALUE", help="with --vary: one planner's setting "
                       "(repeatable), as [planner_settings.PLANNER] KEY = VALUE in a file, "
                       "e.g. --planner-set reactive.iterations=150")
    sweep.add_argument("--seed", type=int, help="with --vary: the study's seed (default the "
                       "scenario's)")
    sweep.add_argument("--cases", type=cases_arg, help="cases per cell and planner "
                       "(overrides the file's 'cases')")
    sweep.add_argument("--workers", type=workers_arg,
                       help="local worker processes (default: all cores)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing dask.distributed cluster, e.g. "
                       "tcp://127.0.0.1:8786")
    sweep.add_argument("--out", type=Path, help="results folder (default: results/NAME)")
    _add_set(sweep)
    sweep.add_argument("--dry-run", action="store_true",
                       help="print the cells, the missions, what the store holds and an "
                       "estimate of the compute for the rest (from the store's timings, "
                       "else a probe of one mission per planner); run nothing else")
    sweep.add_argument("--allow-mixed", action="store_true",
                       help="add to a store that holds rows of other code or settings "
                       "(refused without it; ssm report lists the versions a store pools)")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)

    report = sub.add_parser(
        "report",
        help="tables of a results store (means and 95 %% intervals)",
        description="Print Markdown tables of RESULTS (a results.sqlite or its folder): "
        "means and 95 % confidence intervals per scenario cell and planner, and the "
        "experiment's pivot tables (e.g. planning time per plan); also writes report.md.",
    )
    report.add_argument("results", type=Path, help="results.sqlite or the folder holding it")
    report.add_argument("--format", choices=REPORT_FORMATS, default=None,
                        help="markdown: the tables (the default); csv, json, parquet: the "
                        "missions in long form, one row each with its axes, planner, case, "
                        "status, metrics and timing.* (parquet needs --out)")
    report.add_argument("--out", type=Path, help="write to this file instead (markdown: "
                        "instead of report.md beside the store)")
    report.set_defaults(func=cmd_report)

    tables = sub.add_parser(
        "tables",
        help="a run folder's tidy tables (long form, metres)",
        description="Write one tidy table of RUN (a run folder): agents (t, agent, x, y, "
        "course), targets (t, target, x, y and known / est_x / est_y / belief, or seen / "
        "uncertainty), series (t, reward, ...) or events; positions in metres. The same "
        "tables as ssm.load_run (docs/api.md).",
    )
    tables.add_argument("run", type=Path, help="run folder (with summary.json and trace.csv)")
    tables.add_argument("--table", choices=RUN_TABLES, default="targets")
    tables.add_argument("--format", choices=REPORT_FORMATS[1:], default="csv",
                        help="csv (default), json (one object per line) or parquet (needs "
                        "--out)")
    tables.add_argument("--out", type=Path, help="write to this file instead of standard "
                        "output")
    tables.set_defaults(func=cmd_tables)

    plot = sub.add_parser(
        "plot",
        help="figures of a results store",
        description="Draw the experiment's figures from RESULTS as PNG files next to it.",
    )
    plot.add_argument("results", type=Path, help="results.sqlite or the folder holding it")
    plot.add_argument("--figure", metavar="NAME", help="draw only this figure")
    plot.add_argument("--out", type=Path, metavar="FOLDER",
                      help="write the files into this folder (default: beside RESULTS)")
    plot.add_argument("--format", default="png", help="png (300 dpi, the default), pdf or "
                      "svg (vector)")
    plot.set_defaults(func=cmd_plot)

    planners = sub.add_parser(
        "planners", help="list the planners", description="List the planners and what they do."
    )
    planners.set_defaults(func=cmd_planners)

    from flight.fly_command import add_fly_parser  # the flight side owns its command
    from ssm.build import fly_vehicle, serve_vehicle  # ... what the composition root builds

    add_fly_parser(sub).set_defaults(resolve_vehicle=fly_vehicle)

    from aircraft.design_command import add_aircraft_parser  # the aircraft side owns its command

    add_aircraft_parser(sub)

    from mission.commands import add_export_parser, add_serve_parser  # the MAVLink side's

    add_export_parser(sub).set_defaults(resolve_vehicle=fly_vehicle)
    add_serve_parser(sub).set_defaults(make_vehicle=serve_vehicle)
    from mission.vehicle_commands import add_vehicle_parsers

    add_vehicle_parsers(sub)
    return p


def _add_animation_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, help="replay file, .gif or .mp4 (default: "
                   "RUN/replay.gif)")
    p.add_argument("--fps", type=float, default=REPLAY_FPS,
                   help=f"frames per second (default {REPLAY_FPS:g})")
    p.add_argument("--speed", type=float, help="seconds of mission per second of replay "
                   "(default 10, or more so that the replay lasts at most 30 s)")
    p.add_argument("--dpi", type=int, default=REPLAY_DPI,
                   help=f"resolution (default {REPLAY_DPI}: 750 x 840 pixels)")


def _add_set(p: argparse.ArgumentParser) -> None:
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="set a dotted scenario key, validated like the file (repeatable), "
                   "e.g. --set agents.vehicle=dubins --set agents.turn_radius=20")


def set_option(text: str) -> tuple[str, object]:
    """One ``--set KEY=VALUE``: the value as a TOML value (20, 0.5, true, [1, 2], "x"),
    else as a string (dubins)."""
    import tomllib

    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ConfigError(f"--set {text!r} is not allowed; allowed: KEY=VALUE with a dotted "
                          "scenario key, e.g. agents.turn_radius=20")
    try:
        return key, tomllib.loads(f"v = {value}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value.strip()


def _overrides(args) -> dict:
    out = dict(set_option(t) for t in getattr(args, "set", None) or [])
    if getattr(args, "vehicle", None):
        out["agents.vehicle"] = args.vehicle
    if getattr(args, "planner", None):
        out["planner.name"] = args.planner
    if getattr(args, "seed", None) is not None and not getattr(args, "vary", None):
        out["seed"] = args.seed
    if getattr(args, "duration", None) is not None:
        out["time.duration"] = args.duration
    if getattr(args, "no_figures", False):
        out["output.figures"] = False
    return out


def run_folder_name(scenario) -> str:
    """The default run folder's name under runs/: scenario, planner and seed."""
    return f"{scenario.name}-{scenario.planner.name}-seed{scenario.seed}"


def cmd_run(args) -> int:
    from ssm.build import check_buildable, run_scenario
    from ssm.recording import write_json
    from ssm.resources import check_fits, estimate
    from ssm.scenario import load_scenario

    scenario = load_scenario(args.scenario, _overrides(args))
    check_buildable(scenario)
    target = args.out or Path("runs") / run_folder_name(scenario)
    need = estimate(scenario)
    check_fits(need, out_dir=target)  # before the run folder is made
    if need.large and not args.quiet:
        print(f"ssm: this run needs {need.line()}", file=sys.stderr)
    out = output_folder(target, "--out")
    progress = not args.quiet and sys.stderr.isatty()
    result = run_scenario(scenario, out_dir=out, progress=progress, warn=_warn)
    s = result.summary
    if args.animate:
        s.setdefault("outputs", []).append(
            _write_replay(out, out / "replay.gif", REPLAY_FPS, None, REPLAY_DPI, progress).name)
        write_json(out / "summary.json", s)  # the folder's summary lists it too
    pt = s["planning_time_s"]
    rows = [
        ("scenario", f"{s['scenario']} ({args.scenario})"),
        ("planner / vehicle", f"{s['planner']} / {s['vehicle']}"),
        ("seed", str(s["seed"])),
        ("status", s["status"] + (f": {s['error']}" if s["error"] else "")),
        ("simulated", f"{s['sim_time_s']:.1f} s in {s['steps']} steps"),
        *([("average total uncertainty", f"{s['average_uncertainty']:.2f} cells "
            "(the reward is minus this, section 5.3)"),
           ("mean targets seen", f"{s['mean_known']:.2f} of {s['targets']}")]
          if s.get("average_uncertainty") is not None else
          [("average reward", f"{s['average_reward']:.4f}"),
           ("mean known targets", f"{s['mean_known']:.2f} of {s['targets']}")]),
        ("targets detected", f"{s['targets_detected']} of {s['targets']}"),
        *([("outside the arena", ", ".join(
            f"agent {i} {100 * f:.1f} %" for i, f in enumerate(s["outside_arena_fraction"])
        ) + " of the time")] if any(s.get("outside_arena_fraction") or []) else []),
        ("detections / redetections / losses",
         f"{s['detections']} / {s['redetections']} / {s['losses']}"),
        ("replans", f"{s['replans']} (median {1e3 * (pt['median'] or 0):.2f} ms, "
                    f"max {1e3 * (pt['max'] or 0):.2f} ms)"),
        ("wall time", f"{s['wall_time_s']:.2f} s"),
        ("outputs", f"{out}/ ({', '.join(s.get('outputs', []))})"),
    ]
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"{k:<{width}}  {v}")
    return EXIT_OK if s["status"] == "completed" else EXIT_FAILED


def cmd_animate(args) -> int:
    from ssm.animation import check_options

    out = args.out if args.out is not None else args.run / "replay.gif"
    check_options(out, args.fps, 10.0 if args.speed is None else args.speed, args.dpi)
    output_file(out, "--out")
    path = _write_replay(args.run, out, args.fps, args.speed, args.dpi,
                         not args.quiet and sys.stderr.isatty())
    print(path)
    return EXIT_OK


def _write_replay(run: Path, out: Path, fps: float, speed: float | None, dpi: int,
                  progress: bool) -> Path:
    from ssm.animation import animate, default_speed
    from ssm.replay import load_replay

    replay = load_replay(run)
    speed = speed if speed is not None else default_speed(replay.duration)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(unit="frame", desc="replay", mininterval=0.5, leave=False)

    def on_frame(i: int, n: int) -> None:
        if bar is not None:
            bar.total = n
            bar.update(1)

    try:
        return animate(replay, out, fps=fps, speed=speed, dpi=dpi, on_frame=on_frame)
    finally:
        if bar is not None:
            bar.close()


def _warn(lines: list[str]) -> None:
    for line in lines:
        print(f"warning: {line}", file=sys.stderr)


def cmd_check(args) -> int:
    from ssm.build import check_vehicles, flyability_warnings, path_radius_of
    from ssm.scenario import load_scenario
    if _is_experiment_file(args.scenario):
        return _check_experiment(args)
    from ssm.resources import check_fits, estimate

    s = load_scenario(args.scenario, _overrides(args))
    check_vehicles(s)
    need = estimate(s)
    check_fits(need)  # what ssm run would refuse, ssm check refuses
    warnings = flyability_warnings(s)
    radius = path_radius_of(s)
    a = s.arena
    print(f"{args.scenario}: ok")
    print(f"  arena {a.length:g} m x {a.width:g} m, {a.nx} x {a.ny} cells of {a.cell_size:g} m, "
          f"footprint {s.sensor.footprint} x {s.sensor.footprint} cells ({s.sensor.model})")
    print(f"  {s.targets.count} {s.targets.kind} targets (p_s {s.targets.p_stay:g}), "
          f"{s.agents.count} agent(s) at {s.agents.speed:g} m/s ({s.agents.vehicle})")
    print(f"  planner {s.planner.name}: horizon {s.planner.horizon:g} s, replan every "
          f"{s.planner.replan_period:g} s; dt {s.time.dt:g} s for {s.time.duration:g} s")
    print("  routes: " + (
        f"waypoints valued on the vehicle's predicted flight at radius {radius:.1f} m "
        "(planner.path_model 'vehicle')" if radius > 0 else
        f"agile, turning on the spot (planner.path_model '{s.planner.path_model}')"))
    print(f"  a run needs {need.line()}", flush=True)
    _warn(warnings)
    return EXIT_OK


def _is_experiment_file(path: Path) -> bool:
    """An experiment file names its base scenario at the top (``scenario = "..."``); a
    scenario file does not."""
    from ssm.validation import load_toml

    return isinstance(load_toml(path).get("scenario"), str)


def _check_experiment(args) -> int:
    """``ssm check`` of an experiment file: every cell validated (as ``ssm sweep`` does
    before it runs), and what it would run."""
    from ssm.experiment import load_experiment
    from ssm.scenario import scenario_from_dict
    from ssm.sweep import check_sweep_fits

    exp = load_experiment(args.scenario, _overrides(args))
    base = scenario_from_dict(exp.base)
    missions = len(exp.cells) * len(exp.planners) * exp.cases
    need = check_sweep_fits(exp, None, exp.cases)  # what ssm sweep would refuse
    print(f"{args.scenario}: ok (experiment '{exp.name}')")
    print(f"  base scenario: {base.name}")
    for axis in exp.axes:
        print(f"  axis {axis.name}: {', '.join(str(v) for v in axis.labels)}")
    print(f"  {len(exp.cells)} cells x {len(exp.planners)} planners ({', '.join(exp.planners)})"
          f" x {exp.cases} cases = {missions} missions; 'ssm sweep {args.scenario} --dry-run'"
          " estimates their compute")
    if need is not None:
        print(f"  a mission needs up to {need.line()}")
    return EXIT_OK


def vary_option(text: str) -> tuple[str, list]:
    """One ``--vary KEY=V1,V2,...``: each value as a TOML value, else a string."""
    key, sep, values = text.partition("=")
    parts = [v for v in values.split(",") if v.strip()]
    if not sep or not key.strip() or not parts:
        raise ConfigError(f"--vary {text!r} is not allowed; allowed: KEY=V1,V2,... with a "
                          "dotted scenario key, e.g. agents.turn_radius=10,20,40")
    return key.strip(), [set_option(f"{key}={v}")[1] for v in parts]


def _study(args):
    from ssm.experiment import study_of_scenario

    if _is_experiment_file(args.experiment):
        raise ConfigError(f"--vary takes a scenario file; {args.experiment} is an experiment "
                          "file (give its axes in [axes])")
    vary = dict(vary_option(t) for t in args.vary)
    planners = tuple(p.strip() for p in (args.planners or "").split(",") if p.strip())
    settings: dict[str, dict] = {}
    for text in args.planner_set:
        key, value = set_option(text)
        planner, _, setting = key.partition(".")
        if not setting:
            raise ConfigError(f"--planner-set {text!r} is not allowed; allowed: "
                              "PLANNER.KEY=VALUE, e.g. reactive.iterations=150")
        settings.setdefault(planner, {})[setting] = value
    return study_of_scenario(args.experiment, vary, planners=planners,
                             cases=args.cases or 30, overrides=_overrides(args),
                             name=args.name, seed=args.seed, planner_settings=settings)


def cmd_sweep(args) -> int:
    from ssm.experiment import load_experiment
    from ssm.sweep import run_sweep

    if not args.vary:
        given = [o for o, v in (("--seed", args.seed), ("--planners", args.planners),
                                ("--planner-set", args.planner_set), ("--name", args.name))
                 if v not in (None, [])]
        if given:
            raise ConfigError(f"{given[0]} is for a one-command study (--vary); an "
                              "experiment file gives its seed, planners, planner_settings "
                              "and name itself")
    exp = _study(args) if args.vary else load_experiment(args.experiment, _overrides(args))
    out = output_folder(args.out or Path("results") / exp.name, "--out")
    if args.dry_run:
        from ssm.sweep import STORE_NAME, check_sweep_fits
        from ssm.sweep_plan import plan_sweep

        need = check_sweep_fits(exp, args.workers, args.cases or exp.cases,
                                cluster=bool(args.scheduler))
        plan = plan_sweep(exp, out / STORE_NAME, args.cases or exp.cases)
        lines = plan.lines(args.workers or os.cpu_count() or 1)
        if need is not None:
            lines.append(f"a mission needs up to {need.line()}")
        print(f"{exp.name}: " + "\n  ".join(lines))
        return EXIT_OK
    try:
        outcome = run_sweep(exp, out, cases=args.cases, workers=args.workers,
                            scheduler=args.scheduler, progress=not args.quiet,
                            allow_mixed=args.allow_mixed)
    except KeyboardInterrupt:
        print(f"ssm: interrupted; finished cases are in {out}; rerun the same command to "
              "resume", file=sys.stderr)
        return 130
    print(f"{exp.name}: {outcome.total} cases, {outcome.already_done} already stored, "
          f"{outcome.ran} run now ({outcome.failed} failed"
          + (f", {outcome.infeasible} infeasible for their planner: recorded, not flown"
             if outcome.infeasible else "") + f"); store {outcome.store}")
    print(f"next: ssm report {out}   and   ssm plot {out}")
    return EXIT_OK if outcome.failed == 0 else EXIT_FAILED


def _open_store(path: Path):
    from ssm.store import ResultsStore

    store = ResultsStore.open_existing(path)
    try:
        return store.path, store.experiment, store.rows()
    finally:
        store.close()


def cmd_report(args) -> int:
    from ssm.report import render_report

    fmt = args.format or "markdown"
    out_file = _table_file(args, fmt)
    path, exp, rows = _open_store(args.results)
    if fmt != "markdown":
        from ssm.tidy import results_frame

        _write_frame(results_frame(rows), fmt, out_file, "missions")
        return EXIT_OK
    text = render_report(exp, rows)
    if out_file is not None:
        out_file.write_text(text)
        print(f"written to {out_file}")
        return EXIT_OK
    # a sweep's folder holds one store; a named store file (docs/results/NAME.sqlite) gets a
    # report of its own name, so that stores sharing a folder do not overwrite each other's
    out = path.parent / ("report.md" if path.name == "results.sqlite" else f"{path.stem}.md")
    print(text, end="")
    try:
        out.write_text(text)
    except OSError as exc:  # a store in a read-only folder is still reported
        print(f"\n(not written to {out}: {exc.strerror or exc})")
    else:
        print(f"\n(written to {out})")
    return EXIT_OK


def _table_file(args, fmt: str) -> Path | None:
    """``--out`` checked before any work (parquet is binary: it needs one)."""
    if fmt == "parquet" and args.out is None:
        raise ConfigError("--format parquet is binary; allowed: with --out FILE")
    return output_file(args.out, "--out") if args.out is not None else None


def _write_frame(frame, fmt: str, out_file: Path | None, what: str) -> None:
    """A data frame as csv, JSON lines or parquet, to ``out_file`` or standard output."""
    if fmt == "parquet":
        frame.to_parquet(out_file, index=False)
    else:
        text = frame.to_csv(index=False) if fmt == "csv" else _json_lines(frame)
        if out_file is None:
            print(text, end="")
            return
        out_file.write_text(text)
    print(f"{len(frame)} {what} written to {out_file}")


def cmd_tables(args) -> int:
    from ssm.api import load_run

    out_file = _table_file(args, args.format)
    frame = getattr(load_run(args.run), args.table)
    if args.table == "events" and "paths" in frame.columns:
        frame = frame.drop(columns="paths")  # the plans' waypoints: events.jsonl keeps them
    _write_frame(frame, args.format, out_file, "rows")
    return EXIT_OK


def _json_lines(frame) -> str:
    """One JSON object per row, numbers as Python writes them (they read back exactly;
    pandas' own JSON keeps 10 digits), missing values as null."""
    import json

    rows = frame.astype(object).where(frame.notna(), None).to_dict(orient="records")
    return "".join(json.dumps(r) + "\n" for r in rows)


def cmd_plot(args) -> int:
    from ssm.plots import plot_store

    path, exp, rows = _open_store(args.results)
    folder = output_folder(args.out, "--out") if args.out is not None else path.parent
    for png in plot_store(exp, rows, folder, args.figure, args.format):
        print(png)
    return EXIT_OK


def cmd_planners(args) -> int:
    from ssm.planners import PLANNERS

    for name, spec in sorted(PLANNERS.items()):
        targets = " or ".join(spec.targets)
        later = "".join(f"; {k} targets not available yet" for k in spec.pending)
        print(f"{name:<15} {spec.summary} [{targets} targets{later}]")
    return EXIT_OK


# Options whose value is a comma-separated list that may start with a minus sign
# ("--origin -35.36,149.17,584"): argparse would take the value for an option.
_SIGNED_LISTS = ("--origin", "--start", "--wind")


def _glue_signed_values(argv: list[str]) -> list[str]:
    out: list[str] = []
    for a in argv:
        if out and out[-1] in _SIGNED_LISTS and a[:1] == "-" and a[1:2].isdigit():
            out[-1] = f"{out[-1]}={a}"
        else:
            out.append(a)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_glue_signed_values(list(sys.argv[1:] if argv is None else argv)))
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USAGE
    try:
        return args.func(args)
    except ConfigError as exc:
        print(f"ssm: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("ssm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `ssm report R | head`
        sys.stderr.close()
        return EXIT_OK
    except ConnectionError as exc:  # (after BrokenPipeError, a subclass) e.g. a mavlink: vehicle with no autopilot answering
        print(f"ssm: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
