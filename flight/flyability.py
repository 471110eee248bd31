"""Flyability of planned paths (issue 7, item 4; thesis section 4.5.3 and Fig. 4.20).

The planners plan with perfect agility (the kinematic vehicle of section 3.2.1). This
module re-flies their plans on a vehicle with a minimum turning radius and reports what
that costs: cross-track error, arrival lag per waypoint, planned vs achieved footprint
coverage, missed monitoring visits, and a figure of planned vs flown track.

Two inputs (see docs/flight.md):

* a **run folder** of ``ssm run``: every ``replan`` event of ``events.jsonl`` gives each
  agent's path at time ``t``; each path is flown from the re-flown vehicle's own state
  until the next replan (the last one until the mission's end);
* a **plan file** (JSON) ``{"speed": V, "paths": [[[x, y], ...], ...]}``: each path is flown
  from its first vertex to its end.

"Planned" is the kinematic vehicle on the same windows (what the planner assumed); "flown"
is the Dubins vehicle. Footprint coverage uses the cell under the position every dT, as
the closed loop senses (DESIGN.md "Planning-side decisions").
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from flight.dubins_vehicle import DubinsVehicle
from ssm.grid import Grid
from ssm.validation import ConfigError
from ssm.vehicle import KinematicVehicle, WaypointPath

# Thesis chapter 4 defaults (section 4.5.1), used when neither the run's scenario nor the
# plan file says otherwise: 100 m x 100 m, 4 m cells, 5 x 5 footprint, dT = 0.2 s.
DEFAULT_ARENA = {"length": 100.0, "width": 100.0, "cell_size": 4.0, "footprint": 5}
DEFAULT_DT = 0.2


@dataclass
class Window:
    """One agent's plan flown over [t0, t1): ``points`` (k, 2) as planned; ``monitor_cells``
    the cells x_hat of the targets the plan revisits (run folders only)."""

    agent: int
    t0: float
    t1: float
    points: np.ndarray
    monitor_cells: list[int] = field(default_factory=list)
    prob_map: np.ndarray | None = None  # P_u the plan was made with (run's beliefs.npz)


@dataclass
class FlyInput:
    """What to fly: windows per agent, the vehicle speed, the grid and dT, and where they
    came from (``source`` describes the grid's origin for the report)."""

    kind: str  # "run" or "plan"
    path: Path
    speed: float
    dt: float
    grid: Grid
    grid_source: str
    windows: list[Window]
    n_agents: int
    initial_headings: list[float | None]
    prob_map: np.ndarray | None = None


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
    # the grid, speed and dT: the scenario given, else the one the run recorded, else the
    # thesis defaults (and the report says which)
    sc = None
    src = scenario or summary.get("source")
    if src and Path(src).is_file():
        from ssm.scenario import load_scenario

        sc = load_scenario(src)
    if sc is not None:
        a = sc.arena
        grid = Grid(a.nx, a.ny, a.cell_size, sc.sensor.k)
        speed, dt, grid_source = sc.agents.speed, sc.time.dt, f"scenario {src}"
    else:
        grid = _grid_from_arena(DEFAULT_ARENA, str(folder))
        speed, dt = _speed_from_trace(folder), DEFAULT_DT
        grid_source = "thesis chapter-4 defaults (scenario file not found)"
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
            windows.append(Window(a, times[i], until[i, a], np.asarray(pts, float), cells))
    beliefs = folder / "beliefs.npz"
    if beliefs.is_file():  # P_u at each replan: coverage in probability mass too
        with np.load(beliefs) as b:
            t_b, p_b = b["t"], b["p_unknown"]
        if p_b.ndim == 2 and p_b.shape[1] == grid.n_cells and len(t_b):
            for w in windows:
                w.prob_map = p_b[int(np.argmin(np.abs(t_b - w.t0)))].astype(float)
    headings = _initial_headings(folder, n_agents)
    return FlyInput("run", folder, speed, dt, grid, grid_source, windows, n_agents, headings)


def _load_plan(path: Path, expected: str) -> FlyInput:
    try:
        data = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise ConfigError(f"'{path}' is not JSON; {expected}") from None
    if not isinstance(data, dict) or "paths" not in data or "speed" not in data:
        raise ConfigError(f"'{path}' has no 'speed' and 'paths'; {expected}")
    speed = data["speed"]
    if not (isinstance(speed, int | float) and math.isfinite(speed) and speed > 0):
        raise ConfigError(f"{path}: speed = {speed!r} is not allowed; allowed: a number > 0 m/s")
    dt = data.get("dt", DEFAULT_DT)
    if not (isinstance(dt, int | float) and dt > 0):
        raise ConfigError(f"{path}: dt = {dt!r} is not allowed; allowed: a number > 0 s")
    arena = data.get("arena", DEFAULT_ARENA)
    grid = _grid_from_arena(arena, str(path))
    paths = data["paths"]
    if not isinstance(paths, list) or not paths:
        raise ConfigError(f"{path}: paths must be a non-empty list of paths [[x, y], ...]")
    windows = []
    for a, pts in enumerate(paths):
        try:
            arr = np.asarray(pts, dtype=float)
        except (TypeError, ValueError):
            arr = np.zeros((0,))
        if arr.ndim != 2 or arr.shape[1] != 2 or not np.all(np.isfinite(arr)):
            raise ConfigError(f"{path}: paths[{a}] is not allowed; allowed: a list of "
                              "[x, y] vertices (m)")
        if arr.shape[0] < 2:
            raise ConfigError(f"{path}: paths[{a}] has {arr.shape[0]} vertex; a path needs "
                              "at least two vertices (start and one waypoint)")
        length = float(np.hypot(*np.diff(arr, axis=0).T).sum())
        windows.append(Window(a, 0.0, length / speed, arr))
    prob = data.get("prob_map")
    prob_map = None
    if prob is not None:
        prob_map = np.asarray(prob, dtype=float).reshape(-1)
        if prob_map.shape[0] != grid.n_cells:
            raise ConfigError(f"{path}: prob_map has {prob_map.shape[0]} values; allowed: "
                              f"{grid.ny} rows of {grid.nx} cells (row j = y index)")
    headings = data.get("headings") or [None] * len(paths)
    return FlyInput("plan", path, float(speed), float(dt), grid,
                    "plan file" if "arena" in data else "thesis chapter-4 defaults",
                    windows, len(paths), list(headings), prob_map)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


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


def _speed_from_trace(folder: Path) -> float:
    """The planned speed when no scenario is at hand: the largest step in trace.csv / dT."""
    trace = folder / "trace.csv"
    if trace.is_file():
        data = np.genfromtxt(trace, delimiter=",", names=True, max_rows=500)
        if "agent0_x" in (data.dtype.names or ()) and len(data) > 2:
            step = np.hypot(np.diff(data["agent0_x"]), np.diff(data["agent0_y"]))
            dt = float(np.median(np.diff(data["t"])))
            if dt > 0 and step.max() > 0:
                return float(np.round(step.max() / dt, 6))
    raise ConfigError(f"'{folder}': no scenario file to read the speed from and no usable "
                      "trace.csv; pass --scenario FILE")


# ----------------------------------------------------------------------------- flying


@dataclass
class AgentFlight:
    """Planned (kinematic) and flown (Dubins) positions every dT, the flown track at the
    guidance rate, and per-window bookkeeping."""

    planned: np.ndarray  # (n, 2) every dT
    flown: np.ndarray  # (n, 2) every dT
    times: np.ndarray  # (n,)
    track_t: np.ndarray
    track_xy: np.ndarray  # (N, 2) at the guidance rate
    track_window: np.ndarray  # (N,) window index of each sample
    track_loiter: np.ndarray  # (N,) True where the vehicle orbits the plan's end
    windows: list[Window]


def fly_agent(inp: FlyInput, agent: int, r_c: float, rate_hz: float) -> AgentFlight:
    """Fly one agent's windows on a DubinsVehicle and on the kinematic vehicle."""
    wins = [w for w in inp.windows if w.agent == agent]
    first = wins[0].points
    h0 = inp.initial_headings[agent] if agent < len(inp.initial_headings) else None
    if h0 is None:
        d = first[1] - first[0]
        h0 = math.atan2(d[1], d[0])
    dub = DubinsVehicle(inp.speed, r_c, rate_hz, record_track=True,
                        track_capacity=max(1000, int((wins[-1].t1 + 1) * rate_hz * 2)))
    kin = KinematicVehicle(inp.speed)
    for v in (dub, kin):
        v.reset(float(first[0, 0]), float(first[0, 1]), float(h0))
    planned, flown, times = [first[0].copy()], [first[0].copy()], [wins[0].t0]
    t, bounds, legs = wins[0].t0, [], []
    for w in wins:
        path = WaypointPath(w.points, inp.speed)
        dub.follow(path)
        kin.follow(path)
        legs.append(len(dub.guidance.points) - 1)  # legs as flown (plan start prepended)
        n = max(0, round((w.t1 - t) / inp.dt))
        for _ in range(n):
            a, b = kin.advance(inp.dt), dub.advance(inp.dt)
            t += inp.dt
            planned.append((a.x, a.y))
            flown.append((b.x, b.y))
            times.append(t)
        bounds.append(dub.state.time)
    tr = dub.track
    tt = tr.time + wins[0].t0
    # which window each guidance sample belongs to (samples at a boundary start the next)
    win_idx = np.searchsorted(np.array(bounds) + wins[0].t0, tt, side="right")
    win_idx = np.minimum(win_idx, len(wins) - 1)
    # samples orbiting the plan's last waypoint (the plan ran out before the next replan)
    loiter = tr.active_segment >= np.array(legs)[win_idx]
    return AgentFlight(np.array(planned), np.array(flown), np.array(times), tt,
                       tr.positions, win_idx, loiter, wins)


def _dist_to_polyline(p: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Distance from each point of p (n, 2) to the polyline pts (k, 2)."""
    a, b = pts[:-1], pts[1:]
    ab = b - a
    L2 = np.einsum("ij,ij->i", ab, ab)
    rel = p[:, None, :] - a[None, :, :]
    u = np.where(L2 > 0, np.einsum("nij,ij->ni", rel, ab) / np.where(L2 > 0, L2, 1), 0.0)
    u = np.clip(u, 0.0, 1.0)
    closest = a[None] + u[..., None] * ab[None]
    return np.hypot(*(p[:, None, :] - closest).transpose(2, 0, 1)).min(axis=1)


def _covered(grid: Grid, xy: np.ndarray) -> set[int]:
    cells = np.unique(grid.cells_at(xy))
    return {int(c) for c in grid.footprint_union(cells)} if len(cells) else set()


def assess(inp: FlyInput, r_c: float = 5.0, rate_hz: float = 50.0) -> dict[str, Any]:
    """The flyability report (a JSON-able dict) and, under ``"_flights"``, the flights."""
    try:
        probe = DubinsVehicle(inp.speed, r_c, rate_hz)
    except ValueError as exc:
        raise ConfigError(str(exc)) from None
    reach = probe.params.acceptance_radius + inp.speed / rate_hz
    agents, flights = [], []
    for a in range(inp.n_agents):
        fl = fly_agent(inp, a, r_c, rate_hz)
        flights.append(fl)
        # cross-track: distance of each guidance sample to the polyline of its own plan,
        # with the vehicle's position at the plan's start prepended (the leg it flew first)
        xt = []
        lags, unreached = [], 0
        for k, w in enumerate(fl.windows):
            sel = fl.track_window == k
            if not sel.any():
                continue
            xy, ts = fl.track_xy[sel], fl.track_t[sel]
            poly = np.vstack([xy[:1], w.points]) if math.hypot(*(xy[0] - w.points[0])) > 1e-9 \
                else w.points
            # cross-track while following the path; the orbit after its end is reported
            # as loiter time instead (the kinematic vehicle would hover there)
            follow = ~fl.track_loiter[sel]
            if follow.any():
                xt.append(_dist_to_polyline(xy[follow], poly))
            # arrival lag: planned arrival at each vertex inside the window vs the first time
            # the flown track comes within `reach` of it (after the previous arrival)
            cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))))
            t_from = ts[0]
            for j in range(1, len(poly)):
                planned_t = ts[0] + cum[j] / inp.speed
                if planned_t > w.t1 + 1e-9 and inp.kind == "run":
                    break  # replanned before the planner expected to get there
                d = np.hypot(*(xy - poly[j]).T)
                ok = np.flatnonzero((d <= reach) & (ts >= t_from - 1e-9))
                if len(ok) == 0:
                    unreached += 1
                    break
                # the closest approach within that first pass through the reach circle
                i = int(ok[0])
                while i + 1 < len(d) and d[i + 1] <= d[i]:
                    i += 1
                lags.append(float(ts[i] - planned_t))
                t_from = ts[i]
        xt_all = np.concatenate(xt) if xt else np.zeros(1)
        # coverage per plan: the cells its window's planned footprints cover, and how many
        # of them the flown footprints cover in the same window (a cell covered later, under
        # another plan, is not what this plan promised); plus the mission-wide union
        planned_visits = missed = n_plan = n_both = 0
        m_plan = m_both = 0.0
        has_mass = inp.prob_map is not None or any(w.prob_map is not None for w in fl.windows)
        for w in fl.windows:
            pm = w.prob_map if w.prob_map is not None else inp.prob_map
            sel = (fl.times > w.t0 - 1e-9) & (fl.times <= w.t1 + 1e-9)
            p_cov, f_cov = _covered(inp.grid, fl.planned[sel]), _covered(inp.grid, fl.flown[sel])
            both = p_cov & f_cov
            n_plan, n_both = n_plan + len(p_cov), n_both + len(both)
            if pm is not None:
                m_plan += float(pm[list(p_cov)].sum()) if p_cov else 0.0
                m_both += float(pm[list(both)].sum()) if both else 0.0
            # monitoring visits: planned = a monitored target's cell x_hat is under the
            # planned footprint within the window; missed = not under the flown one in it
            for c in set(w.monitor_cells):
                if c in p_cov:
                    planned_visits += 1
                    missed += c not in f_cov
        union_p, union_f = _covered(inp.grid, fl.planned), _covered(inp.grid, fl.flown)
        cov = {
            "planned_cells": n_plan,
            "planned_cells_covered": n_both,
            "fraction": n_both / n_plan if n_plan else 1.0,
            "mission_planned_cells": len(union_p),
            "mission_flown_cells": len(union_f),
            "mission_fraction": len(union_p & union_f) / len(union_p) if union_p else 1.0,
        }
        if has_mass:
            cov.update(planned_mass=m_plan, planned_mass_covered=m_both,
                       mass_fraction=m_both / m_plan if m_plan > 0 else 1.0)
        lag = np.array(lags) if lags else np.zeros(0)
        loiter_s = float(fl.track_loiter.sum()) / rate_hz
        agents.append({
            "agent": a,
            "plans": len(fl.windows),
            "cross_track_error_m": {"rms": float(np.sqrt(np.mean(xt_all**2))),
                                    "max": float(xt_all.max())},
            "arrival_lag_s": {
                "waypoints": len(lag),
                "mean": float(lag.mean()) if len(lag) else None,
                "median": float(np.median(lag)) if len(lag) else None,
                "max": float(lag.max()) if len(lag) else None,
                "per_waypoint": [round(v, 4) for v in lag.tolist()],
                "not_reached": unreached,
            },
            "coverage": cov,
            "monitoring_visits": {"planned": planned_visits, "missed": missed},
            "loiter_time_s": loiter_s,
        })
    mass_recorded = inp.prob_map is not None or any(
        w.prob_map is not None for w in inp.windows)
    report = {
        "input": str(inp.path),
        "kind": inp.kind,
        "vehicle": {"kind": "dubins", "r_c_m": r_c, "speed_mps": inp.speed,
                    "rate_hz": rate_hz, "effective_turn_radius_m": probe.effective_turn_radius,
                    "acceptance_radius_m": probe.params.acceptance_radius},
        "grid": {"nx": inp.grid.nx, "ny": inp.grid.ny, "cell_size_m": inp.grid.h,
                 "footprint": inp.grid.footprint_side, "dt_s": inp.dt,
                 "source": inp.grid_source},
        "coverage_measure": "cells and probability mass" if mass_recorded
        else ("cells (the run folder has no beliefs.npz)" if inp.kind == "run"
              else "cells (the plan file has no prob_map)"),
        "reach_radius_m": reach,
        "agents": agents,
        "_flights": flights,
    }
    return report


def plot_report(report: dict[str, Any], inp: FlyInput, png: Path) -> Path:
    """Planned (kinematic, solid) vs flown (Dubins, dashed) track, like Fig. 4.20."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 6.4))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for fl, ag in zip(report["_flights"], report["agents"], strict=True):
        c = colours[ag["agent"] % len(colours)]
        ax.plot(*fl.planned.T, "-", color=c, lw=1.4, label=f"agent {ag['agent']} planned")
        ax.plot(*fl.track_xy.T, "--", color=c, lw=1.0, alpha=0.8,
                label=f"agent {ag['agent']} flown (r_c = {report['vehicle']['r_c_m']:g} m)")
    g = inp.grid
    ax.set_xlim(0, g.length)
    ax.set_ylim(0, g.width)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title("planned (solid) vs flown (dashed) track")
    ax.legend(loc="upper right", fontsize="small")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
    return png


def public(report: dict[str, Any]) -> dict[str, Any]:
    """The report without the in-memory flights (what flyability.json holds)."""
    return {k: v for k, v in report.items() if not k.startswith("_")}
