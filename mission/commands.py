"""The ``ssm export`` and ``ssm serve`` commands (wired into ``ssm.cli`` by the CLI).

``ssm export RUN_OR_PLAN --format wpl|plan|geojson [--agent N] [--out FILE]``

RUN_OR_PLAN is a run folder (its ``events.jsonl`` holds the ``replan`` events with each
agent's ``paths``; its ``summary.json`` names the scenario file, which gives the arena and
the speed) or a plan file: a JSON object with ``paths`` (one ``[[x, y], ...]`` per agent,
local metres) and optionally ``speed`` (m/s), ``t`` and ``arena`` (``{"length", "width"}``)
-- one line of ``events.jsonl`` saved alone is such a file.

What is exported for agent N (default 0):

* ``--replan K`` the K-th plan (0 = the initial one, -1 = the last);
* by default, **the route as flown**: each plan's vertices up to where the next plan took
  over (the vertices the vehicle reaches at the plan's speed before the next replan), then
  the next plan's start, and the last plan whole -- one mission that flies the whole run.

GeoJSON holds the arena, every plan of the selected agent(s) as a LineString and, for the
flown route, a LineString ``"kind": "route"``. The georeference comes from the scenario
(``arena.origin_lat/origin_lon/origin_alt/heading_deg`` once scenarios carry them) and is
overridden by ``--origin`` / ``--heading``; without either, ArduPilot SITL's default home.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from flight.geo import AltitudeFrame, GeoReference
from mission.build import EndAction, MissionOptions, SpeedType, build_mission
from mission.geojson import _positions, arena_geojson, write_geojson
from mission.mavlink_vehicle import DEFAULT_ORIGIN
from mission.qgc_plan import MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4, write_plan
from mission.wpl import write_wpl
from ssm.validation import (
    ConfigError,
    add_turn_radius_option,
    one_line,
    output_file,
    read_text_file,
    speed_arg,
    speed_problem,
)
from ssm.vehicle import WaypointPath

EXIT_OK, EXIT_USAGE, EXIT_NOT_FLYABLE = 0, 2, 3
SUFFIX = {"wpl": ".waypoints", "plan": ".plan", "geojson": ".geojson"}


class ExportError(ValueError):
    """Bad input to ``ssm export``; the message is one line."""


class NotFlyable(RuntimeError):
    """``ssm export --strict`` found the route not flyable; nothing was written."""


# ------------------------------------------------------------------------------ export


def add_export_parser(sub) -> argparse.ArgumentParser:
    """Add ``export`` to the ``ssm`` subparsers ``sub``; returns the new parser."""
    p = sub.add_parser(
        "export",
        help="write a run's or a plan's paths as a mission file (WPL, .plan, GeoJSON)",
        description="Write the paths of RUN_OR_PLAN (a run folder or a plan JSON file) as a "
        "QGC WPL 110 mission (MAVProxy 'wp load', Mission Planner), a QGroundControl .plan "
        "or GeoJSON for GIS tools. By default the route as flown: every plan up to where the "
        "next one took over.",
    )
    p.add_argument("source", type=Path, metavar="RUN_OR_PLAN", help="run folder or plan JSON")
    p.add_argument("--format", required=True, choices=("wpl", "plan", "geojson"))
    p.add_argument("--agent", type=int, default=0, help="which agent's paths (default 0)")
    p.add_argument(
        "--replan",
        type=int,
        default=None,
        metavar="K",
        help="export only the K-th plan (0 initial, -1 last); default: the route as flown",
    )
    p.add_argument("--out", type=Path, help="output file (default: next to the source)")
    p.add_argument(
        "--origin",
        metavar="LAT,LON,ALT_AMSL",
        help="arena origin (south-west corner) in WGS-84; default: the scenario's, else "
        "ArduPilot SITL's home",
    )
    p.add_argument(
        "--heading", type=float, help="arena heading, deg CCW from east (default: scenario's or 0)"
    )
    p.add_argument("--height", type=float, default=100.0, help="flying height above home, m")
    p.add_argument("--speed", type=speed_arg,
                   help="speed, m/s (default: the scenario's agents.speed)")
    p.add_argument(
        "--frame",
        choices=("relative", "amsl"),
        default="relative",
        help="altitudes relative to home (default) or above mean sea level",
    )
    p.add_argument("--end", choices=("loiter", "rtl", "land"), default="loiter",
                   help="after the route: loiter over its end, RTL, or land at home "
                   "(DO_LAND_START, an approach and NAV_LAND)")
    p.add_argument("--land-heading", type=float, default=0.0, metavar="DEG",
                   help="--end land: direction of the final approach, deg CCW from the "
                   "arena's x axis (default 0: landing towards +x)")
    p.add_argument("--approach-distance", type=float, default=400.0, metavar="M",
                   help="--end land: the approach starts this far before home (default 400)")
    p.add_argument("--approach-height", type=float, default=30.0, metavar="M",
                   help="--end land: height halfway down the approach (default 30)")
    p.add_argument("--fence", type=float, default=None, metavar="MARGIN",
                   help="add the arena, grown by MARGIN m on every side, as an inclusion "
                   "geofence (.plan and GeoJSON)")
    p.add_argument("--rally", action="store_true",
                   help="add a rally point over the arena's centre at --height (.plan)")
    p.add_argument("--acceptance-radius", type=float, default=10.0, help="waypoint radius, m")
    p.add_argument("--loiter-radius", type=float, default=60.0, help="final loiter radius, m")
    p.add_argument("--no-takeoff", action="store_true", help="no NAV_TAKEOFF item")
    p.add_argument(
        "--firmware",
        choices=("ardupilot", "px4"),
        default="ardupilot",
        help="the .plan's firmwareType (default ardupilot)",
    )
    p.add_argument("--vehicle", metavar="dubins|jsbsim:MODEL",
                   help="aircraft the route is checked on (default: the run's, as ssm fly)")
    add_turn_radius_option(p, "its turning radius, m (default: as ssm fly chooses it)")
    p.add_argument("--strict", action="store_true",
                   help=f"write nothing and exit {EXIT_NOT_FLYABLE} if a flyability check fails")
    p.set_defaults(func=run_export, resolve_vehicle=None)
    return p


def run_export(args: argparse.Namespace) -> int:
    """``ssm export``: 0 on success, 2 with a one-line message on bad input."""
    notes: list[str] = []
    try:
        out = export(args, notes)
    except NotFlyable as e:
        print(f"ssm export: not flyable, nothing written: {e}", file=sys.stderr)
        return EXIT_NOT_FLYABLE
    except (ExportError, ValueError, OSError) as e:
        print(f"ssm export: error: {one_line(e)}", file=sys.stderr)
        return EXIT_USAGE
    for line in notes:  # only once the mission is written: bad input stays one line
        print(f"ssm export: {line}", file=sys.stderr)
    print(out)
    return EXIT_OK


def export(args: argparse.Namespace, notes: list[str] | None = None) -> Path:
    """Write the mission file; warnings and notes for the user are appended to ``notes``."""
    notes = [] if notes is None else notes
    src: Path = args.source
    plans, meta = load_plans(src)
    if not plans:
        raise ExportError(f"{src}: no plans (no 'replan' events with 'paths')")
    n_agents = len(plans[0]["paths"])
    if not 0 <= args.agent < n_agents:
        raise ExportError(f"--agent {args.agent} is not allowed; allowed: 0..{n_agents - 1}")
    scenario = meta.get("scenario")
    speed = args.speed if args.speed is not None else meta.get("speed")
    if speed is None:
        raise ExportError(f"{src}: no speed known (no scenario found); give --speed M/S")
    geo = georeference(args, scenario)
    placed = scenario is not None and "origin_lat" in json.loads(scenario.document or "{}").get(
        "arena", {})
    if not args.origin and not placed:
        notes.append(f"note: neither --origin nor the scenario's arena.origin_lat/origin_lon "
                     f"place the arena; it is at ArduPilot SITL's default home "
                     f"{DEFAULT_ORIGIN[0]}, {DEFAULT_ORIGIN[1]}")
    if args.replan is not None:
        k = args.replan
        if not -len(plans) <= k < len(plans):
            raise ExportError(
                f"--replan {k} is not allowed; allowed: {-len(plans)}..{len(plans) - 1}"
            )
        chosen = [plans[k]]
    else:
        chosen = plans_of(plans, args.agent)
    agent_plans = [np.asarray(p["paths"][args.agent], dtype=float) for p in chosen]
    route = agent_plans[0] if len(chosen) == 1 else flown_route(chosen, args.agent, speed)
    out = output_file(args.out or _default_out(src, args), "--out")
    problems = route_problems(args, scenario, route, speed, meta.get("arena"))
    notes.extend(f"warning: {why}" for why in problems)
    if problems and args.strict:
        raise NotFlyable(problems[0] + (f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""))
    if args.format == "geojson":
        size = meta.get("arena")
        if size is None:
            raise ExportError(f"{src}: arena size unknown (no scenario found)")
        paths = {str(args.agent): [WaypointPath(p, speed) for p in agent_plans if len(p) >= 2]}
        prints = None
        if scenario is not None:  # the sensor footprint at every vertex of the route
            prints = {str(args.agent): [footprint_square(scenario, x, y) for x, y in route]}
        doc = arena_geojson(geo, size, paths, prints)
        if args.fence is not None:
            from mission.build import arena_fence_corners

            ring = arena_fence_corners(size[0], size[1], args.fence)
            doc["features"].append({
                "type": "Feature",
                "geometry": {"type": "Polygon",
                             "coordinates": [_positions(geo, np.vstack([ring, ring[:1]]))]},
                "properties": {"kind": "fence", "inclusion": True, "margin_m": args.fence},
            })  # fmt: skip
        if len(chosen) > 1 and len(route) >= 2:
            doc["features"].append(
                {
                    "type": "Feature",
                    "geometry": {"type": "LineString", "coordinates": _positions(geo, route)},
                    "properties": {"kind": "route", "agent": str(args.agent)},
                }
            )
        return write_geojson(doc, out)
    if len(route) < 2:
        route = np.vstack([route, route])  # a single point: fly to it and loiter
    opts = MissionOptions(
        frame=AltitudeFrame(args.frame),
        home_item=True,
        takeoff=not args.no_takeoff,
        speed_type=SpeedType.AIRSPEED,
        acceptance_radius_m=args.acceptance_radius,
        end=EndAction(args.end),
        loiter_radius_m=args.loiter_radius,
        include_start=True,
        land_heading_deg=args.land_heading,
        approach_distance_m=args.approach_distance,
        approach_height_m=args.approach_height,
    )
    mission = build_mission(WaypointPath(route, speed), geo, args.height, opts)
    if args.format == "wpl":
        if args.fence is not None or args.rally:
            raise ExportError("--fence and --rally need --format plan (a WPL file holds "
                              "only the mission)")
        return write_wpl(mission, out)
    firmware = MAV_AUTOPILOT_PX4 if args.firmware == "px4" else MAV_AUTOPILOT_ARDUPILOTMEGA
    fence, rally = _fence_and_rally(args, geo, meta.get("arena"), src)
    return write_plan(mission, out, firmware_type=firmware, fence_polygon=fence,
                      rally_points=rally)


def _fence_and_rally(args, geo: GeoReference, arena, src: Path):
    """The inclusion fence (the arena grown by ``--fence`` m) and the rally point."""
    from mission.build import arena_fence_corners, fence_polygon

    if (args.fence is not None or args.rally) and arena is None:
        raise ExportError(f"{src}: arena size unknown (no scenario found) for --fence/--rally")
    fence = None
    if args.fence is not None:
        fence = fence_polygon(geo, arena_fence_corners(arena[0], arena[1], args.fence))
    rally = ()
    if args.rally:
        lat, lon, _ = geo.to_geodetic(arena[0] / 2, arena[1] / 2, 0.0)
        rally = [(float(lat), float(lon), float(args.height))]
    return fence, rally


def route_problems(args, scenario, route: np.ndarray, speed: float,
                   arena: tuple[float, float] | None) -> list[str]:
    """What keeps ``route`` from being flown by the run's aircraft (or ``--vehicle``): legs
    shorter than its turns need, an acceptance radius below its turning radius, and time
    outside the arena when it flies the route (one line each)."""
    from flight.refly import Window, fly_windows
    from flight.route_check import short_legs
    from ssm.grid import distance_outside

    resolve = args.resolve_vehicle  # ssm.build.fly_vehicle, set by the CLI
    if resolve is None or len(route) < 2:
        return []
    try:
        fv = resolve(scenario, speed, args.vehicle, args.turn_radius, None, None, None)
    except ValueError as e:  # ConfigError is a ValueError: bad --vehicle / --turn-radius
        raise ExportError(str(e)) from None
    r = fv.turn_radius_m
    who = f"{fv.label} (r_c {r:.1f} m: {fv.sources['turn_radius_m']})"
    out = []
    slack = 0.5 * scenario.arena.cell_size if scenario is not None else 0.0
    # the vehicle path model valued its waypoints on how this guidance flies them (D66):
    # legs too short for the turns are part of that plan, but its acceptance radius is r_c
    planned_flight = scenario is not None and scenario.planner.path_model == "vehicle"
    short = [] if planned_flight else short_legs(route, r, slack)
    if short:
        out.append(f"{len(short)} of {len(route) - 1} legs are shorter than the turns of {who} "
                   "need; they will be flown late, wide or not at all")
    if planned_flight and not 0.5 * r <= args.acceptance_radius <= 1.5 * r:
        out.append(f"--acceptance-radius {args.acceptance_radius:g} m is not about the "
                   f"turning radius of {who}, the acceptance radius the vehicle path model "
                   "planned the turns with: the aircraft will not fly the planned flight")
    elif args.acceptance_radius < 0.5 * r:
        out.append(f"--acceptance-radius {args.acceptance_radius:g} m is below half the "
                   f"turning radius of {who}: the aircraft overshoots each waypoint and "
                   "circles back; about r_c is usual")
    if arena is not None:
        length = float(np.hypot(*np.diff(route, axis=0).T).sum())
        flown = fly_windows([Window(0, 0.0, length / speed, route)], fv.make(0), speed, 0.1)
        away = distance_outside(flown.xy, arena[0], arena[1])
        if (away > 0).mean() > 0.05:
            out.append(f"flown by {who} the route is outside the arena "
                       f"{100 * (away > 0).mean():.0f} % of the time (up to {away.max():.0f} m)")
    return out


def _default_out(src: Path, args) -> Path:
    base = src / "mission" if src.is_dir() else src.with_suffix("")
    tag = f"-agent{args.agent}" + ("" if args.replan is None else f"-replan{args.replan}")
    return base.with_name(base.name + tag + SUFFIX[args.format])


def load_plans(src: Path) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The plans (dicts with ``t`` and ``paths``) of a run folder or plan file, and what is
    known about the mission: ``scenario`` (if found), ``speed``, ``arena`` (length, width)."""
    meta: dict[str, Any] = {}
    if src.is_dir():
        events = src / "events.jsonl"
        if not events.is_file():
            raise ExportError(f"{src}: not a run folder (no events.jsonl)")
        plans = []
        try:
            text = read_text_file(events, "the events.jsonl a run writes")
        except ConfigError as e:
            raise ExportError(str(e)) from None
        for n, line in enumerate(text.splitlines(), 1):
            if not line.strip():
                continue
            try:
                ev = json.loads(line)
            except json.JSONDecodeError as e:
                raise ExportError(f"{events}:{n}: not JSON ({e.msg})") from None
            if ev.get("event") == "replan" and "paths" in ev:
                plans.append(_check_plan(ev, f"{events}:{n}"))
        from ssm.run_folder import scenario_of_run
        try:
            sc = scenario_of_run(src)
        except ConfigError:
            sc = None  # --speed and --origin can stand in; the export says what it lacks
        if sc is not None:
            meta.update(scenario=sc, speed=sc.agents.speed, arena=(sc.arena.length, sc.arena.width))
    elif src.is_file():
        try:
            doc = json.loads(read_text_file(src, "a plan JSON file or a run folder"))
        except ConfigError as e:
            raise ExportError(str(e)) from None
        except json.JSONDecodeError as e:
            raise ExportError(f"{src}: not a plan JSON file ({e.msg})") from None
        if not isinstance(doc, dict) or "paths" not in doc:
            raise ExportError(f"{src}: a plan file is a JSON object with 'paths'")
        plans = [_check_plan({"t": doc.get("t", 0.0), "paths": doc["paths"]}, str(src))]
        if "speed" in doc:
            problem = speed_problem(doc["speed"])
            if problem:
                raise ExportError(f"{src}: speed = {json.dumps(doc['speed'])} {problem}")
            meta["speed"] = float(doc["speed"])
        if "arena" in doc:
            a = doc["arena"]
            if not isinstance(a, dict) or not {"length", "width"} <= set(a):
                raise ExportError(f"{src}: arena = {json.dumps(a)} is not allowed; allowed: "
                                  '{"length": L, "width": W} in m')
            meta["arena"] = tuple(_plan_number(src, f"arena.{k}", a[k], "a length > 0 m")
                                  for k in ("length", "width"))
        if "scenario" in doc:
            meta.update(
                {k: v for k, v in _scenario_meta(doc["scenario"]).items() if k not in meta}
            )
    else:
        raise ExportError(f"{src}: no such run folder or plan file")
    return plans, meta


def _plan_number(src: Path, key: str, value: Any, allowed: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and value > 0):
        raise ExportError(f"{src}: {key} = {json.dumps(value)} is not allowed; allowed: {allowed}")
    return float(value)


def _check_plan(ev: dict[str, Any], where: str) -> dict[str, Any]:
    paths = ev["paths"]
    if not isinstance(paths, list) or not paths:
        raise ExportError(f"{where}: 'paths' must be a non-empty list of [[x, y], ...] per agent")
    out = []
    for a, p in enumerate(paths):
        arr = np.asarray(p, dtype=float) if isinstance(p, list) else np.zeros((0,))
        if arr.ndim != 2 or arr.shape[1:] != (2,) or len(arr) < 1 or not np.all(np.isfinite(arr)):
            raise ExportError(f"{where}: path of agent {a} must be a list of [x, y] numbers")
        out.append(arr)
    # a team under a limited range replans agent by agent: "planned" names who planned
    return {"t": float(ev.get("t", 0.0)), "paths": out, "planned": ev.get("planned")}


def _scenario_meta(source: Any) -> dict[str, Any]:
    """What the scenario file a plan file names says of the mission (its speed and arena)."""
    meta: dict[str, Any] = {}
    if isinstance(source, str) and source and Path(source).is_file():
        from ssm.scenario import load_scenario

        try:
            sc = load_scenario(source)
        except Exception:  # the scenario may have changed since the run; options can stand in
            return meta
        meta["scenario"] = sc
        meta.setdefault("speed", sc.agents.speed)
        meta.setdefault("arena", (sc.arena.length, sc.arena.width))
    return meta


def footprint_square(scenario, x: float, y: float) -> list[tuple[float, float]]:
    """The corners (local x, y, m) of the (2k+1)-cell footprint of a vehicle at (x, y):
    the block of cells centred on its cell, clipped to the arena (section 3.2.2)."""
    a, k = scenario.arena, scenario.sensor.footprint // 2
    h = a.cell_size
    i = min(max(int(x // h), 0), a.nx - 1)
    j = min(max(int(y // h), 0), a.ny - 1)
    x0, x1 = max(i - k, 0) * h, min(i + k + 1, a.nx) * h
    y0, y1 = max(j - k, 0) * h, min(j + k + 1, a.ny) * h
    return [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]


def georeference(args: argparse.Namespace, scenario) -> GeoReference:
    """The arena's georeference: options over the scenario over the default (``export``
    notes when it fell back to the default: a mission silently placed there is misplaced)."""
    d = list(DEFAULT_ORIGIN)
    if scenario is not None:
        a = scenario.arena
        for i, key in enumerate(("origin_lat", "origin_lon", "origin_alt", "heading_deg")):
            d[i] = float(getattr(a, key, d[i]))
    if args.origin:
        try:
            vals = [float(v) for v in args.origin.split(",")]
        except ValueError:
            vals = []
        if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
            raise ExportError(
                f"--origin {args.origin!r} is not allowed; allowed: LAT,LON,ALT_AMSL (three numbers)"
            )
        d[:3] = vals
    if args.heading is not None:
        d[3] = args.heading
    return GeoReference(*d)


def plans_of(plans: list[dict[str, Any]], agent: int) -> list[dict[str, Any]]:
    """The replans at which ``agent`` planned: a team under a limited range replans agent by
    agent (``planned``), and an agent that did not plan flew on along its previous path."""
    return [p for p in plans if p.get("planned") is None or agent in p["planned"]]


JOIN_BLEND = 5.0  # see flown_route


def flown_route(plans: list[dict[str, Any]], agent: int, speed: float) -> np.ndarray:
    """The vertices flown by ``agent``: each plan's up to where the next plan began, then
    the next plan's start point. Where the next plan began is the next start's nearest
    point on the legs the vehicle could have reached by then (at ``speed``): a vehicle
    behind its schedule (a turning aircraft lags a curve) is cut where it was, not where
    the schedule said, so the route does not double back at each replan."""
    from flight.route_check import segment_distance

    pts: list[np.ndarray] = []
    for i, plan in enumerate(plans):
        path = np.asarray(plan["paths"][agent], dtype=float)
        if i + 1 < len(plans):
            horizon = (plans[i + 1]["t"] - plan["t"]) * speed
            seg = np.hypot(*np.diff(path, axis=0).T) if len(path) > 1 else np.zeros(0)
            cum = np.concatenate(([0.0], np.cumsum(seg)))
            keep = path[cum < horizon - 1e-9]
            start = np.asarray(plans[i + 1]["paths"][agent][0], dtype=float)
            legs = [(segment_distance(start, path[j], path[j + 1])[0], j)
                    for j in range(min(len(keep), len(path) - 1))]
            if legs:  # keep the vertices up to the leg the next plan began on ...
                off, j = min(legs)
                keep = path[:j + 1]
                # ... less those within JOIN_BLEND x its distance from that leg: the route
                # then blends into the next plan over a leg long enough for the turns
                near = np.hypot(*(keep - start).T) < JOIN_BLEND * off
                n = len(keep)
                while n > 1 and near[n - 1]:
                    n -= 1
                keep = keep[:n]
        else:
            keep = path
        for p in keep:
            if not pts or np.hypot(*(p - pts[-1])) > 1e-6:
                pts.append(p)
    return np.array(pts)


# ------------------------------------------------------------------------------- serve


def add_serve_parser(sub) -> argparse.ArgumentParser:
    """Add ``serve`` to the ``ssm`` subparsers ``sub``; returns the new parser."""
    from mission.serve import add_arguments

    p = sub.add_parser(
        "serve",
        help="run a simulated aircraft as a MAVLink vehicle (for a GCS or the loop)",
        description="Run one of our simulated aircraft as a MAVLink system: HEARTBEAT, "
        "GLOBAL_POSITION_INT, ATTITUDE, VFR_HUD, MISSION_CURRENT, MISSION_ITEM_REACHED; the "
        "vehicle side of the mission protocol; arm, AUTO, GUIDED, DO_REPOSITION. Prints "
        "'ready HOST PORT' once its socket is open. Stop it with Ctrl-C.",
    )
    add_arguments(p)
    p.set_defaults(func=run_serve)
    return p


def run_serve(args: argparse.Namespace) -> int:
    """``ssm serve``: runs until stopped (or ``--duration``); 2 on bad input. The vehicle
    comes from the composition root (``args.make_vehicle``, set by the CLI)."""
    from mission.serve import serve

    return serve(args, args.make_vehicle)
