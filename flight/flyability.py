"""Flyability of planned paths: re-fly a run's plans (or a plan file) on the aircraft that
is to fly them and judge the result (thesis section 4.5.3 and Fig. 4.20; docs/flight.md).

Two inputs:

* a **run folder** of ``ssm run``: every ``replan`` event of ``events.jsonl`` gives each
  agent's path at time ``t``, flown until that agent's next replan (the last one until the
  mission's end); the run's own ``scenario.json`` gives the grid, dT, speed and vehicle;
* a **plan file** (JSON) ``{"speed": V, "paths": [[[x, y], ...], ...]}``: each path is flown
  from its first vertex to its end.

"Planned" is the kinematic vehicle on the same windows (what the planner assumed); "flown"
is the vehicle of a :class:`flight.refly.FlyVehicle` (the run's own by default, chosen by the
composition root). The metrics are :mod:`flight.flyability_metrics`', the verdict
:mod:`flight.verdict`'s.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from flight.flyability_metrics import Tolerances, agent_metrics, default_reach
from flight.refly import FlyVehicle, Samples, Window, fly_planned, fly_predicted, fly_windows
from flight.verdict import Thresholds, Verdict, judge_agent
from ssm.grid import Grid
from ssm.validation import ConfigError, read_text_file, speed_problem
from ssm.vehicle import VehicleFault, WaypointPath

# Thesis chapter 4 defaults (section 4.5.1), used for plan files that give no arena:
# 100 m x 100 m, 4 m cells, 5 x 5 footprint, dT = 0.2 s.
DEFAULT_ARENA = {"length": 100.0, "width": 100.0, "cell_size": 4.0, "footprint": 5}
DEFAULT_DT = 0.2
MAX_SAMPLE_DT = 0.05  # s: the flown track is sampled at least this finely


@dataclass
class FlyInput:
    """What to fly: windows per agent, the vehicle speed, the grid and dT, and where they
    came from (``grid_source``); ``scenario`` is the run's (None for a plan file)."""

    kind: str  # "run" or "plan"
    path: Path
    speed: float
    dt: float
    grid: Grid
    grid_source: str
    windows: list[Window]
    n_agents: int
    initial_headings: list[float | None]
    scenario: Any = None
    path_radius_m: float = 0.0  # the vehicle path model's radius the run planned with (D66)


# ----------------------------------------------------------------------------- loading


def load_input(path: str | Path, scenario: str | Path | None = None) -> FlyInput:
    """Read a run folder or a plan file; a ConfigError (one line) if it is neither."""
    p = Path(path)
    expected = ("expected a run folder written by 'ssm run' (with events.jsonl holding "
                "replan events) or a plan JSON file {\"speed\": V, \"paths\": [...]}")
    if p.is_dir():
        if not (p / "events.jsonl").is_file():
            raise ConfigError(f"'{p}' is not a run folder (no events.jsonl); {expected}")
        return _load_run(p, scenario, expected)
    if p.is_file():
        return _load_plan(p, expected)
    raise ConfigError(f"'{p}' does not exist; {expected}")


def _grid_from_arena(arena: dict[str, Any], where: str) -> Grid:
    try:
        length, width = float(arena["length"]), float(arena["width"])
        h, side = float(arena["cell_size"]), int(arena["footprint"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{where}: arena needs numbers length, width, cell_size and an odd "
                          f"integer footprint; got {arena!r} ({exc})") from None
    if not (length > 0 and width > 0 and h > 0 and side >= 1 and side % 2 == 1):
        raise ConfigError(f"{where}: arena = {arena!r} is not allowed; allowed: length, "
                          "width, cell_size > 0 m and an odd footprint >= 1 cells")
    return Grid(max(1, round(length / h)), max(1, round(width / h)), h, side // 2)


def _load_run(folder: Path, scenario: str | Path | None, expected: str) -> FlyInput:
    events = []
    with (folder / "events.jsonl").open() as f:
        for n, line in enumerate(f, 1):
            if line.strip():
                try:
                    events.append(json.loads(line))
                except json.JSONDecodeError:
                    raise ConfigError(f"'{folder}/events.jsonl' line {n} is not JSON; "
                                      f"{expected}") from None
    replans = [e for e in events if e.get("event") == "replan" and "paths" in e]
    if not replans:
        raise ConfigError(f"'{folder}' has no replan events with paths in events.jsonl; "
                          f"{expected}")
    summary = _read_json(folder / "summary.json")
    # the grid, speed, dT and vehicle: the scenario given, else the run's own copy, else
    # the file its summary names; never silently the thesis defaults
    from ssm.run_folder import scenario_of_run

    sc = scenario_of_run(folder, scenario)
    a = sc.arena
    grid = Grid(a.nx, a.ny, a.cell_size, sc.sensor.k)
    speed, dt, grid_source = sc.agents.speed, sc.time.dt, f"scenario {sc.source}"
    end = float(summary.get("sim_time_s") or replans[-1]["t"] + 10.0)
    n_agents = len(replans[0]["paths"])
    x_hat: dict[int, int] = {}  # target -> cell of its last (re)detection, as the loop does
    windows: list[Window] = []
    times = [float(e["t"]) for e in replans] + [end]
    # which agents planned at each replan: a team under a limited range replans agent by
    # agent, the others flying on (no "planned": every agent planned)
    planned = [set(rp.get("planned", range(n_agents))) for rp in replans]
    until = {}  # (replan, agent) -> when that agent's plan is replaced
    for a in range(n_agents):
        nxt = end
        for i in range(len(replans) - 1, -1, -1):
            if a in planned[i]:
                until[i, a], nxt = nxt, times[i]
    it = iter(events)
    for i, rp in enumerate(replans):
        for ev in it:  # detections at or before this replan set x_hat
            if ev is rp:
                break
            if ev.get("event") in ("detection", "redetection") and "cell" in ev:
                ci, cj = ev["cell"]
                x_hat[int(ev["target"])] = int(cj) * grid.nx + int(ci)
            elif ev.get("event") == "loss":
                x_hat.pop(int(ev["target"]), None)
        monitors = rp.get("monitors") or [[] for _ in rp["paths"]]
        for a, pts in enumerate(rp["paths"]):
            if a not in planned[i]:
                continue
            cells = [x_hat[t] for t in monitors[a] if t in x_hat] if a < len(monitors) else []
            arr = path_vertices(pts, f"'{folder}/events.jsonl' replan at t = {times[i]:g} s, "
                                     f"agent {a}")
            windows.append(Window(a, times[i], until[i, a], arr, cells))
    beliefs = folder / "beliefs.npz"
    if beliefs.is_file():  # P_u at each replan: coverage in probability mass too
        with np.load(beliefs) as b:
            t_b, p_b = b["t"], b["p_unknown"]
        if p_b.ndim == 2 and p_b.shape[1] == grid.n_cells and len(t_b):
            for w in windows:
                w.prob_map = p_b[int(np.argmin(np.abs(t_b - w.t0)))].astype(float)
    headings = _initial_headings(folder, n_agents)
    return FlyInput("run", folder, speed, dt, grid, grid_source, windows, n_agents, headings,
                    scenario=sc, path_radius_m=_path_radius(folder))


def _load_plan(path: Path, expected: str) -> FlyInput:
    try:
        data = json.loads(read_text_file(path, "a plan JSON file"))
    except json.JSONDecodeError:
        raise ConfigError(f"'{path}' is not JSON; {expected}") from None
    if not isinstance(data, dict) or "paths" not in data or "speed" not in data:
        raise ConfigError(f"'{path}' has no 'speed' and 'paths'; {expected}")
    speed = data["speed"]
    problem = speed_problem(speed)
    if problem:
        raise ConfigError(f"{path}: speed = {json.dumps(speed)} {problem}")
    dt = data.get("dt", DEFAULT_DT)
    if not (isinstance(dt, int | float) and not isinstance(dt, bool) and 0 < dt <= 60):
        raise ConfigError(f"{path}: dt = {dt!r} is not allowed; allowed: a number in (0, 60] s")
    arena = data.get("arena", DEFAULT_ARENA)
    grid = _grid_from_arena(arena, str(path))
    paths = data["paths"]
    if not isinstance(paths, list) or not paths:
        raise ConfigError(f"{path}: paths must be a non-empty list of paths [[x, y], ...]")
    prob = data.get("prob_map")
    prob_map = None
    if prob is not None:
        try:
            prob_map = np.asarray(prob, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            prob_map = np.zeros(0)
        if prob_map.shape[0] != grid.n_cells or not np.all(np.isfinite(prob_map)):
            raise ConfigError(f"{path}: prob_map has {prob_map.shape[0]} values; allowed: "
                              f"{grid.ny} rows of {grid.nx} probabilities (row j = y index)")
    windows = []
    for a, pts in enumerate(paths):
        arr = path_vertices(pts, f"{path}: paths[{a}]")
        length = WaypointPath(arr, float(speed)).length
        windows.append(Window(a, 0.0, length / speed, arr, prob_map=prob_map))
    headings = data.get("headings") or [None] * len(paths)
    if not (isinstance(headings, list) and len(headings) == len(paths) and all(
            h is None or (isinstance(h, int | float) and math.isfinite(h)) for h in headings)):
        raise ConfigError(f"{path}: headings = {headings!r} is not allowed; allowed: one "
                          "course per path, rad CCW from east, or null")
    return FlyInput("plan", path, float(speed), float(dt), grid,
                    "plan file" if "arena" in data else "thesis chapter-4 defaults",
                    windows, len(paths), list(headings))


def path_vertices(pts: Any, where: str) -> np.ndarray:
    """A path's (k, 2) vertices, k >= 2, finite; a one-line ConfigError otherwise."""
    try:
        arr = np.asarray(pts, dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros((0,))
    if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{where} is not allowed; allowed: a list of [x, y] vertices (m)")
    if arr.shape[0] < 2:
        raise ConfigError(f"{where} has {arr.shape[0]} vertex; a path needs at least two "
                          "vertices (start and one waypoint)")
    return arr


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def _path_radius(folder: Path) -> float:
    """The turning radius a run's planners planned with (its summary's ``path_radius_m``;
    0: the agile path model, or no summary)."""
    try:
        summary = json.loads((folder / "summary.json").read_text())
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return 0.0
    r = summary.get("path_radius_m", 0.0) if summary.get("path_model") == "vehicle" else 0.0
    return float(r) if isinstance(r, int | float) and math.isfinite(r) and r > 0 else 0.0


def _initial_headings(folder: Path, n_agents: int) -> list[float | None]:
    """Headings at step 0 from trace.csv (None where it is missing)."""
    trace = folder / "trace.csv"
    if not trace.is_file():
        return [None] * n_agents
    with trace.open() as f:
        head = f.readline().strip().split(",")
        row = f.readline().strip().split(",")
    out: list[float | None] = []
    for a in range(n_agents):
        col = f"agent{a}_heading"
        out.append(float(row[head.index(col)]) if col in head and len(row) == len(head)
                   else None)
    return out


# ----------------------------------------------------------------------------- assessing


def sampling(inp: FlyInput) -> tuple[float, int]:
    """The flown track's sample period and how many samples make one dT (coverage is
    sensed every dT, as the closed loop senses)."""
    n = max(1, math.ceil(inp.dt / MAX_SAMPLE_DT - 1e-9))
    return inp.dt / n, n


def assess(
    inp: FlyInput,
    vehicle: FlyVehicle,
    tolerances: Tolerances | None = None,
    thresholds: Thresholds | None = None,
    progress: Callable[[float], None] | None = None,
) -> dict[str, Any]:
    """The flyability report (a JSON-able dict; the tracks under ``"_tracks"``).

    Each agent's plans are flown on a fresh ``vehicle.make()``; a vehicle fault ends that
    agent's flight, is reported, and makes it NOT FLYABLE.
    """
    tol = tolerances or Tolerances(reach_m=default_reach(inp.grid))
    th = thresholds or Thresholds()
    dt, every = sampling(inp)
    agents, tracks = [], []
    for a in range(inp.n_agents):
        wins = [w for w in inp.windows if w.agent == a]
        h0 = inp.initial_headings[a] if a < len(inp.initial_headings) else None
        fault = None
        try:
            flown = fly_windows(wins, vehicle.make(a), inp.speed, dt, h0, progress)
        except VehicleFault as exc:
            fault = f"{exc.kind}: {exc}"  # the flight is the plan's first point only
            flown = Samples(np.array([wins[0].t0]), wins[0].points[:1].astype(float),
                            np.zeros(1), np.ones(1))
        if inp.path_radius_m > 0.0:  # the plan is the flight the planner predicted (D66)
            planned = fly_predicted(wins, flown, inp.speed, dt, inp.path_radius_m)
        else:
            planned = fly_planned(wins, inp.speed, dt)
        m = agent_metrics(wins, planned, flown, inp.grid, inp.speed, tol, every,
                          run=inp.kind == "run", planned_flight=inp.path_radius_m > 0.0)
        verdict, reasons = judge_agent(m, inp.grid.h, vehicle.bank_limit_deg, th)
        if fault is not None:
            verdict, reasons = Verdict.NOT_FLYABLE, [f"vehicle fault {fault}", *reasons]
        agents.append({"agent": a, **m, "fault": fault, "verdict": verdict.label,
                       "reasons": reasons})
        tracks.append((planned, flown))
    worst = max((Verdict[ag["verdict"].replace(" ", "_")] for ag in agents),
                default=Verdict.FLYABLE)
    mass = any(w.prob_map is not None for w in inp.windows)
    return {
        "input": str(inp.path),
        "kind": inp.kind,
        "verdict": worst.label,
        "vehicle": vehicle.describe(),
        "grid": {"nx": inp.grid.nx, "ny": inp.grid.ny, "cell_size_m": inp.grid.h,
                 "footprint": inp.grid.footprint_side, "dt_s": inp.dt,
                 "source": inp.grid_source},
        "tolerances": {"reach_m": tol.reach_m, "visit_tolerance_s": tol.visit_tolerance_s,
                       "sample_dt_s": dt},
        "thresholds": {"coverage": list(th.coverage),
                       "monitoring_missed": list(th.monitoring_missed),
                       "cross_track_cells": list(th.cross_track_cells),
                       "outside_arena": list(th.outside_arena),
                       "bank_margin_deg": th.bank_margin_deg},
        "coverage_measure": "cells and probability mass" if mass
        else ("cells (the run folder has no beliefs.npz)" if inp.kind == "run"
              else "cells (the plan file has no prob_map)"),
        "agents": agents,
        "_tracks": tracks,
    }  # fmt: skip


def plot_report(report: dict[str, Any], inp: FlyInput, png: Path) -> Path:
    """Planned (thin, solid) vs flown (thick, coloured by time) per agent, with the arena
    boundary and every excursion outside it in view (like Fig. 4.20)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(6.8, 6.4))
    g = inp.grid
    ax.add_patch(plt.Rectangle((0, 0), g.length, g.width, fill=False, lw=1.2, ec="0.2",
                               ls="-", label="arena"))  # fmt: skip
    t_max = max(float(fl.t[-1]) for _, fl in report["_tracks"]) or 1.0
    xs, ys = [0.0, g.length], [0.0, g.width]
    markers = "osD^v<>"
    lc = None
    for (pl, fl), ag in zip(report["_tracks"], report["agents"], strict=True):
        a = ag["agent"]
        ax.plot(*pl.xy.T, "-", color="0.45", lw=0.8,
                label="planned (kinematic)" if a == 0 else None)  # fmt: skip
        seg = np.stack([fl.xy[:-1], fl.xy[1:]], axis=1)
        lc = LineCollection(seg, cmap="viridis", norm=plt.Normalize(0.0, t_max), lw=1.8)
        lc.set_array(fl.t[:-1])
        ax.add_collection(lc)
        ax.plot(*fl.xy[0], markers[a % len(markers)], color="k", ms=5,
                label=f"agent {a} start ({ag['verdict']})")  # fmt: skip
        xs += [float(fl.xy[:, 0].min()), float(fl.xy[:, 0].max())]
        ys += [float(fl.xy[:, 1].min()), float(fl.xy[:, 1].max())]
    if lc is not None:
        fig.colorbar(lc, ax=ax, shrink=0.8, label="flown track: time (s)")
    pad = 0.03 * max(g.length, g.width)
    ax.set_xlim(min(xs) - pad, max(xs) + pad)
    ax.set_ylim(min(ys) - pad, max(ys) + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    v = report["vehicle"]
    ax.set_title(f"{v['vehicle']}, r_c {v['turn_radius_m']:.1f} m, {v['speed_mps']:g} m/s: "
                 f"{report['verdict']}", fontsize="medium")  # fmt: skip
    ax.legend(loc="upper left", fontsize="small", framealpha=0.85)
    fig.tight_layout()
    fig.savefig(png, dpi=120)
    plt.close(fig)
    return png


def public(report: dict[str, Any]) -> dict[str, Any]:
    """The report without the in-memory tracks (what flyability.json holds)."""
    return {k: v for k, v in report.items() if not k.startswith("_")}
