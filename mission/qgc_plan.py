"""QGroundControl ``.plan`` files (JSON), writer, reader and schema check.

The format is QGroundControl's documented Plan file
(https://docs.qgroundcontrol.com/master/en/qgc-dev-guide/file_formats/plan.html)::

    {"fileType": "Plan", "version": 1, "groundStation": "...",
     "geoFence": {"circles": [...], "polygons": [...], "version": 2},
     "mission": {"cruiseSpeed": m/s, "firmwareType": MAV_AUTOPILOT, "hoverSpeed": m/s,
                 "items": [SimpleItem...], "plannedHomePosition": [lat, lon, alt_amsl],
                 "vehicleType": MAV_TYPE, "version": 2},
     "rallyPoints": {"points": [[lat, lon, alt]...], "version": 2}}

A SimpleItem is one MISSION_ITEM: ``autoContinue``, ``command``, ``doJumpId`` (1-based
index), ``frame``, ``params`` (7 numbers, NaN as ``null``: param1-4, x/lat, y/lon, z/alt),
``type: "SimpleItem"`` and, for items with a position, ``Altitude``, ``AltitudeMode``
(QGC's AltMode: 1 relative to home, 2 AMSL, 4 terrain frame) and ``AMSLAltAboveTerrain``
(``null`` unless QGC computed a terrain altitude).

Home is not a mission item in a .plan: it is ``plannedHomePosition``. A mission whose item 0
is home is written without it and read back with it (``home_item``), so ArduPilot-style
missions survive the round trip unchanged.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from mission.items import (
    AMSL_FRAMES,
    GLOBAL_FRAMES,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    Mission,
    MissionItem,
)

MAV_AUTOPILOT_GENERIC = 0
MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_TYPE_FIXED_WING = 1

# QGroundControlQmlGlobal::AltMode
ALT_MODE_RELATIVE = 1
ALT_MODE_AMSL = 2
ALT_MODE_TERRAIN_FRAME = 4
_ALT_MODES = range(0, 6)


def _alt_mode(frame: int) -> int:
    if frame in AMSL_FRAMES:
        return ALT_MODE_AMSL
    if frame in (MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
        return ALT_MODE_TERRAIN_FRAME
    return ALT_MODE_RELATIVE


def _num(v: float) -> float | None:
    return None if math.isnan(v) else v


def _simple_item(it: MissionItem, jump_id: int) -> dict[str, Any]:
    d: dict[str, Any] = {}
    if it.frame in GLOBAL_FRAMES:
        # QGC saves altitude data only for items that specify a coordinate.
        d["AMSLAltAboveTerrain"] = None
        d["Altitude"] = it.z
        d["AltitudeMode"] = _alt_mode(it.frame)
    d.update(
        {
            "autoContinue": bool(it.autocontinue),
            "command": it.command,
            "doJumpId": jump_id,
            "frame": it.frame,
            "params": [
                _num(v) for v in (it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z)
            ],
            "type": "SimpleItem",
        }
    )
    return d


def plan_document(
    mission: Mission,
    *,
    cruise_speed: float | None = None,
    hover_speed: float = 5.0,
    firmware_type: int = MAV_AUTOPILOT_ARDUPILOTMEGA,
    vehicle_type: int = MAV_TYPE_FIXED_WING,
    fence_polygon: Sequence[tuple[float, float]] | None = None,
    rally_points: Sequence[tuple[float, float, float]] = (),
    fence_polygons: Sequence[Sequence[tuple[float, float]]] = (),
    ground_station: str = "ssm-cosim",
) -> dict[str, Any]:
    """The .plan JSON document of ``mission`` (a dict; see :func:`write_plan`).

    ``cruise_speed`` defaults to the first DO_CHANGE_SPEED's speed (else 15 m/s);
    ``fence_polygon`` is an optional inclusion fence as (lat, lon) vertices
    (``fence_polygons`` several).
    """
    if mission.home is None:
        raise ValueError("a .plan needs plannedHomePosition; this mission has no home")
    if cruise_speed is None:
        speeds = [
            it.param2
            for it in mission.body
            if it.command == MAV_CMD_DO_CHANGE_SPEED and it.param2 > 0
        ]
        cruise_speed = speeds[0] if speeds else 15.0
    polygons = []
    for poly in ([fence_polygon] if fence_polygon is not None else []) + list(fence_polygons):
        polygons.append(
            {
                "inclusion": True,
                "polygon": [[float(la), float(lo)] for la, lo in poly],
                "version": 1,
            }
        )
    doc = {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": polygons, "version": 2},
        "groundStation": ground_station,
        "mission": {
            "cruiseSpeed": float(cruise_speed),
            "firmwareType": int(firmware_type),
            "hoverSpeed": float(hover_speed),
            "items": [_simple_item(it, i + 1) for i, it in enumerate(mission.body)],
            "plannedHomePosition": list(mission.home),
            "vehicleType": int(vehicle_type),
            "version": 2,
        },
        "rallyPoints": {"points": [[float(v) for v in p] for p in rally_points], "version": 2},
        "version": 1,
    }
    validate_plan(doc)
    return doc


def write_plan(mission: Mission, path: str | os.PathLike, **kwargs: Any) -> Path:
    """Write ``mission`` as a QGroundControl .plan file (keyword options as
    :func:`plan_document`); returns the path."""
    p = Path(path)
    # allow_nan=False: NaN must already be null, and JSON has no NaN.
    p.write_text(
        json.dumps(plan_document(mission, **kwargs), indent=4, allow_nan=False) + "\n",
        encoding="utf-8",
    )
    return p


def mission_from_plan(
    doc: dict[str, Any], home_item: bool = True, source: str = "<plan>"
) -> Mission:
    """A mission from a .plan document; ``home_item`` puts plannedHomePosition in as item 0."""
    try:
        validate_plan(doc)
    except ValueError as e:
        raise ValueError(f"{source}: {e}") from None
    m = doc["mission"]
    body = []
    for i, d in enumerate(m["items"]):
        p = [float("nan") if v is None else float(v) for v in d["params"]]
        try:
            body.append(MissionItem(i, d["frame"], d["command"], 0, int(d["autoContinue"]), *p))
        except ValueError as e:
            raise ValueError(f"{source}: mission.items[{i}]: {e}") from None
    home = tuple(float(v) for v in m["plannedHomePosition"])
    return Mission.from_body(body, home=home, home_item=home_item)


def read_plan_document(path: str | os.PathLike) -> dict[str, Any]:
    """A .plan file's JSON document, checked against the schema (one-line ValueErrors)."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except json.JSONDecodeError as e:
        raise ValueError(f"{p}: not JSON ({e.msg} at line {e.lineno})") from None
    except UnicodeDecodeError:
        raise ValueError(f"{p}: not a text file (a .plan is UTF-8 JSON)") from None
    try:
        validate_plan(doc)
    except ValueError as e:
        raise ValueError(f"{p}: {e}") from None
    return doc


def read_plan(path: str | os.PathLike, home_item: bool = True) -> Mission:
    """Read a .plan file (see :func:`mission_from_plan`)."""
    return mission_from_plan(read_plan_document(path), home_item=home_item, source=str(path))


def fence_polygons(doc: dict[str, Any]) -> list[list[tuple[float, float]]]:
    """The inclusion polygons of a .plan's geoFence, as (lat, lon) vertices (exclusion
    polygons and circles are not sent by this project and are refused)."""
    gf = doc["geoFence"]
    if gf["circles"] or any(not p["inclusion"] for p in gf["polygons"]):
        raise ValueError("geoFence: only inclusion polygons are supported (no circles or "
                         "exclusion polygons)")
    return [[(float(la), float(lo)) for la, lo in p["polygon"]] for p in gf["polygons"]]


def rally_points(doc: dict[str, Any]) -> list[tuple[float, float, float]]:
    """A .plan's rally points: (lat, lon, altitude above home)."""
    return [(float(la), float(lo), float(alt)) for la, lo, alt in doc["rallyPoints"]["points"]]


# --- schema check ----------------------------------------------------------------------------


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _need(cond: bool, where: str, what: str, got: Any) -> None:
    if not cond:
        raise ValueError(f"{where}: expected {what}; got {got!r}")


def _keys(obj: Any, where: str, required: Sequence[str]) -> None:
    _need(isinstance(obj, dict), where, "a JSON object", type(obj).__name__)
    missing = [k for k in required if k not in obj]
    _need(not missing, where, f"keys {list(required)}", f"missing {missing}")


def _lat_lon(v: Any, where: str, n: int) -> None:
    _need(
        isinstance(v, list) and len(v) == n and all(_is_num(x) for x in v), where, f"{n} numbers", v
    )
    _need(
        -90 <= v[0] <= 90 and -180 <= v[1] <= 180, where, "lat in [-90, 90], lon in [-180, 180]", v
    )


def validate_plan(doc: Any) -> None:
    """Check ``doc`` against the .plan schema described in the module docstring.

    Raises a one-line ValueError naming the first offending key path; returns None if the
    document is valid. Only SimpleItem mission items are accepted (no ComplexItem surveys).
    """
    _keys(
        doc, "plan", ["fileType", "version", "groundStation", "mission", "geoFence", "rallyPoints"]
    )
    _need(doc["fileType"] == "Plan", "plan.fileType", '"Plan"', doc["fileType"])
    _need(doc["version"] == 1, "plan.version", "1", doc["version"])
    _need(
        isinstance(doc["groundStation"], str),
        "plan.groundStation",
        "a string",
        doc["groundStation"],
    )

    gf = doc["geoFence"]
    _keys(gf, "plan.geoFence", ["circles", "polygons", "version"])
    _need(gf["version"] == 2, "plan.geoFence.version", "2", gf["version"])
    _need(isinstance(gf["circles"], list), "plan.geoFence.circles", "a list", gf["circles"])
    _need(isinstance(gf["polygons"], list), "plan.geoFence.polygons", "a list", gf["polygons"])
    for i, poly in enumerate(gf["polygons"]):
        w = f"plan.geoFence.polygons[{i}]"
        _keys(poly, w, ["inclusion", "polygon", "version"])
        _need(
            isinstance(poly["inclusion"], bool),
            f"{w}.inclusion",
            "true or false",
            poly["inclusion"],
        )
        _need(
            isinstance(poly["polygon"], list) and len(poly["polygon"]) >= 3,
            f"{w}.polygon",
            "at least 3 vertices",
            poly["polygon"],
        )
        for j, v in enumerate(poly["polygon"]):
            _lat_lon(v, f"{w}.polygon[{j}]", 2)
    for i, c in enumerate(gf["circles"]):
        w = f"plan.geoFence.circles[{i}]"
        _keys(c, w, ["circle", "inclusion", "version"])
        _keys(c["circle"], f"{w}.circle", ["center", "radius"])
        _lat_lon(c["circle"]["center"], f"{w}.circle.center", 2)
        _need(
            _is_num(c["circle"]["radius"]) and c["circle"]["radius"] > 0,
            f"{w}.circle.radius",
            "a positive number",
            c["circle"]["radius"],
        )

    rp = doc["rallyPoints"]
    _keys(rp, "plan.rallyPoints", ["points", "version"])
    _need(rp["version"] == 2, "plan.rallyPoints.version", "2", rp["version"])
    _need(isinstance(rp["points"], list), "plan.rallyPoints.points", "a list", rp["points"])
    for i, p in enumerate(rp["points"]):
        _lat_lon(p, f"plan.rallyPoints.points[{i}]", 3)

    m = doc["mission"]
    _keys(
        m,
        "plan.mission",
        [
            "cruiseSpeed",
            "firmwareType",
            "hoverSpeed",
            "items",
            "plannedHomePosition",
            "vehicleType",
            "version",
        ],
    )
    _need(m["version"] == 2, "plan.mission.version", "2", m["version"])
    for k in ("cruiseSpeed", "hoverSpeed"):
        _need(_is_num(m[k]) and m[k] >= 0, f"plan.mission.{k}", "a number >= 0 (m/s)", m[k])
    for k in ("firmwareType", "vehicleType"):
        _need(
            _is_int(m[k]) and 0 <= m[k] <= 255, f"plan.mission.{k}", "an integer enum value", m[k]
        )
    _lat_lon(m["plannedHomePosition"], "plan.mission.plannedHomePosition", 3)
    _need(isinstance(m["items"], list), "plan.mission.items", "a list", m["items"])
    for i, it in enumerate(m["items"]):
        w = f"plan.mission.items[{i}]"
        _keys(it, w, ["autoContinue", "command", "doJumpId", "frame", "params", "type"])
        _need(it["type"] == "SimpleItem", f"{w}.type", '"SimpleItem"', it["type"])
        _need(
            isinstance(it["autoContinue"], bool),
            f"{w}.autoContinue",
            "true or false",
            it["autoContinue"],
        )
        _need(
            _is_int(it["command"]) and 0 <= it["command"] <= 65535,
            f"{w}.command",
            "a MAV_CMD (uint16)",
            it["command"],
        )
        _need(
            _is_int(it["doJumpId"]) and it["doJumpId"] >= 1,
            f"{w}.doJumpId",
            "an integer >= 1",
            it["doJumpId"],
        )
        _need(
            _is_int(it["frame"]) and 0 <= it["frame"] <= 255,
            f"{w}.frame",
            "a MAV_FRAME (uint8)",
            it["frame"],
        )
        params = it["params"]
        _need(
            isinstance(params, list)
            and len(params) == 7
            and all(v is None or _is_num(v) for v in params),
            f"{w}.params",
            "7 numbers or nulls",
            params,
        )
        alt_keys = [k for k in ("AMSLAltAboveTerrain", "Altitude", "AltitudeMode") if k in it]
        if alt_keys:
            _need(
                len(alt_keys) == 3,
                w,
                "all of AMSLAltAboveTerrain, Altitude, AltitudeMode or none",
                alt_keys,
            )
            _need(_is_num(it["Altitude"]), f"{w}.Altitude", "a number", it["Altitude"])
            _need(
                _is_int(it["AltitudeMode"]) and it["AltitudeMode"] in _ALT_MODES,
                f"{w}.AltitudeMode",
                "an integer in 0..5",
                it["AltitudeMode"],
            )
            _need(
                it["AMSLAltAboveTerrain"] is None or _is_num(it["AMSLAltAboveTerrain"]),
                f"{w}.AMSLAltAboveTerrain",
                "a number or null",
                it["AMSLAltAboveTerrain"],
            )
        if it["frame"] in GLOBAL_FRAMES:
            _need(
                params[4] is not None and params[5] is not None,
                f"{w}.params",
                "a latitude and longitude",
                params[4:6],
            )
            _need(
                -90 <= params[4] <= 90 and -180 <= params[5] <= 180,
                f"{w}.params",
                "lat in [-90, 90], lon in [-180, 180]",
                params[4:6],
            )
