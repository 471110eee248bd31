"""Mission files: QGC WPL 110 (through pymavlink.mavwp), QGroundControl .plan, GeoJSON."""

from __future__ import annotations

import copy
import json
import math

import numpy as np
import pytest
from mission_testkit import GEO, hundred_item_mission
from pymavlink import mavwp

from flight.geo import AltitudeFrame
from mission.build import EndAction, MissionOptions, build_mission
from mission.geojson import arena_geojson, write_geojson
from mission.items import Mission
from mission.qgc_plan import mission_from_plan, plan_document, read_plan, validate_plan, write_plan
from mission.wpl import parse_wpl, read_wpl, write_wpl
from ssm.vehicle import WaypointPath


def _f32_eq(a: float, b: float) -> bool:
    a32, b32 = np.float32(a), np.float32(b)
    return bool(a32 == b32 or (np.isnan(a32) and np.isnan(b32)))


# --- QGC WPL 110 ------------------------------------------------------------------------------


def test_wpl_loads_in_pymavlink_mavwp_field_by_field(tmp_path):
    m = hundred_item_mission()
    path = write_wpl(m, tmp_path / "m.waypoints")
    text = path.read_text()
    assert text.startswith("QGC WPL 110\n")
    assert all(len(line.split("\t")) == 12 for line in text.splitlines()[1:])

    loader = mavwp.MAVWPLoader()
    assert loader.load(str(path)) == len(m)
    for it in m.items:
        w = loader.wp(it.seq)
        assert (w.seq, w.current, w.frame, w.command, w.autocontinue) == (
            it.seq,
            it.current,
            it.frame,
            it.command,
            it.autocontinue,
        )
        for name in ("param1", "param2", "param3", "param4", "z"):
            assert _f32_eq(getattr(w, name), getattr(it, name)), (it.seq, name)
        # the 1e-7 degree grid reads back exactly, whether a reader rounds (QGC, ours) or
        # truncates (MAVProxy and Mission Planner: int(lat * 1e7))
        for got, want in ((w.x, it.x_int), (w.y, it.y_int)):
            assert round(got * 1e7) == want and int(got * 1e7) == want, (it.seq, got, want)


def test_wpl_round_trip_is_exact(tmp_path):
    m = hundred_item_mission()
    back = read_wpl(write_wpl(m, tmp_path / "m.waypoints"))
    assert back == m and back.home == m.home


def test_wpl_written_by_mavwp_reads_back(tmp_path):
    m = hundred_item_mission()
    loader = mavwp.MAVWPLoader()
    loader.load(str(write_wpl(m, tmp_path / "a.waypoints")))
    loader.save(str(tmp_path / "b.waypoints"))  # pymavlink's writer: 6 decimals
    back = read_wpl(tmp_path / "b.waypoints")
    assert len(back) == len(m)
    for a, b in zip(back.items, m.items, strict=True):
        assert (a.command, a.frame, a.seq) == (b.command, b.frame, b.seq)
        assert math.dist((a.x, a.y), (b.x, b.y)) < 1e-6


def test_wpl_without_home_item_gets_home_first(tmp_path):
    m = build_mission(
        WaypointPath(np.array([[0.0, 0.0], [500.0, 0.0]]), 12.0),
        GEO,
        80.0,
        MissionOptions(home_item=False, end=EndAction.RTL),
    )
    back = read_wpl(write_wpl(m, tmp_path / "px4.waypoints"))
    assert back.home_item and len(back) == len(m) + 1
    assert back.body == Mission.from_body(m.items, m.home, home_item=True).body


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("QGC WPL 100\n", r"not a QGC WPL 110 file \(first line 'QGC WPL 100'"),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\n",
            r"<text>:2: a QGC WPL 110 item has 12 fields; got 11",
        ),
        (
            "QGC WPL 110\n1\t1\t0\t16\t0\t0\t0\t0\t1\t2\t3\t1\n",
            r"<text>:2: item index 1 out of order; expected 0",
        ),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\t0\t95\t2\t3\t1\n",
            r"<text>:2: mission item 0 lat must be in",
        ),
        (
            "QGC WPL 110\n0\t1\t0\t16\t0\t0\t0\tx\t1\t2\t3\t1\n",
            r"<text>:2: bad number in QGC WPL line",
        ),
        ("QGC WPL 110\n", r"needs at least the home line"),
    ],
)
def test_wpl_errors_are_one_line(text, pattern):
    with pytest.raises(ValueError, match=pattern) as e:
        parse_wpl(text)
    assert "\n" not in str(e.value)


# --- QGroundControl .plan ---------------------------------------------------------------------


def test_plan_validates_and_matches_the_documented_schema(tmp_path):
    m = hundred_item_mission()
    corners = [GEO.to_geodetic(x, y)[:2] for x, y in ((0, 0), (1000, 0), (1000, 1000), (0, 1000))]
    path = write_plan(
        m, tmp_path / "m.plan", fence_polygon=corners, rally_points=[(47.4, 8.55, 550.0)]
    )
    doc = json.loads(path.read_text())
    validate_plan(doc)
    assert doc["fileType"] == "Plan" and doc["version"] == 1
    assert doc["geoFence"]["version"] == 2 and len(doc["geoFence"]["polygons"]) == 1
    assert doc["rallyPoints"] == {"points": [[47.4, 8.55, 550.0]], "version": 2}
    mission = doc["mission"]
    assert mission["version"] == 2 and mission["firmwareType"] == 3 and mission["vehicleType"] == 1
    assert mission["cruiseSpeed"] == 15.0
    assert mission["plannedHomePosition"] == list(m.home)
    items = mission["items"]
    assert len(items) == len(m) - 1  # home is plannedHomePosition, not an item
    assert [it["doJumpId"] for it in items] == list(range(1, len(items) + 1))
    takeoff, speed, wp = items[0], items[1], items[2]
    assert (
        takeoff["command"] == 22 and takeoff["AltitudeMode"] == 1 and takeoff["Altitude"] == 100.0
    )
    assert (
        takeoff["AMSLAltAboveTerrain"] is None and takeoff["params"][3] is None
    )  # NaN yaw -> null
    assert "Altitude" not in speed and speed["frame"] == 2  # no coordinate, no altitude data
    assert wp["type"] == "SimpleItem" and wp["autoContinue"] is True and len(wp["params"]) == 7
    assert wp["params"][4:6] == [m.items[3].x, m.items[3].y]


def test_plan_round_trip_is_exact(tmp_path):
    m = hundred_item_mission()
    back = read_plan(write_plan(m, tmp_path / "m.plan"))
    assert back == m
    amsl = build_mission(
        WaypointPath(np.array([[0.0, 0.0], [300.0, 400.0]]), 20.0),
        GEO,
        60.0,
        MissionOptions(frame=AltitudeFrame.AMSL, home_item=False),
    )
    doc = plan_document(amsl, firmware_type=12)
    assert {it["AltitudeMode"] for it in doc["mission"]["items"] if "AltitudeMode" in it} == {2}
    assert mission_from_plan(doc, home_item=False) == amsl


def _broken(mutate):
    doc = plan_document(hundred_item_mission())
    doc = copy.deepcopy(doc)
    mutate(doc)
    return doc


@pytest.mark.parametrize(
    ("mutate", "pattern"),
    [
        (lambda d: d.pop("geoFence"), r"plan: expected keys .*missing \['geoFence'\]"),
        (
            lambda d: d.update(fileType="Mission"),
            r"plan.fileType: expected \"Plan\"; got 'Mission'",
        ),
        (lambda d: d["mission"].update(version=1), r"plan.mission.version: expected 2; got 1"),
        (
            lambda d: d["mission"]["items"][3]["params"].pop(),
            r"plan.mission.items\[3\].params: expected 7 numbers",
        ),
        (
            lambda d: d["mission"]["items"][0].update(type="ComplexItem"),
            r"items\[0\].type: expected \"SimpleItem\"",
        ),
        (
            lambda d: d["mission"]["items"][2].pop("AltitudeMode"),
            r"items\[2\]: expected all of AMSLAltAboveTerrain",
        ),
        (
            lambda d: d["mission"]["plannedHomePosition"].__setitem__(0, 120.0),
            r"plannedHomePosition: expected lat",
        ),
        (lambda d: d["rallyPoints"].update(version=1), r"plan.rallyPoints.version: expected 2"),
        (
            lambda d: d["mission"]["items"][5].update(autoContinue=1),
            r"items\[5\].autoContinue: expected true or false",
        ),
    ],
)
def test_plan_validator_rejects_broken_documents(mutate, pattern):
    with pytest.raises(ValueError, match=pattern) as e:
        validate_plan(_broken(mutate))
    assert "\n" not in str(e.value)


def test_plan_needs_a_home():
    m = Mission(())
    with pytest.raises(ValueError, match="no home"):
        plan_document(m)


# --- GeoJSON ----------------------------------------------------------------------------------


def _signed_area(ring):
    x = np.array([p[0] for p in ring])
    y = np.array([p[1] for p in ring])
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_geojson_structure_and_rfc7946_order(tmp_path):
    p1 = WaypointPath(np.array([[10.0, 10.0], [990.0, 10.0], [990.0, 490.0]]), 15.0)
    p2 = WaypointPath(np.array([[500.0, 500.0], [100.0, 900.0]]), 12.0)
    fp = [np.array([[0.0, 0.0], [0.0, 50.0], [50.0, 50.0], [50.0, 0.0]])]  # clockwise on purpose
    fc = arena_geojson(
        GEO, (1000.0, 800.0), paths={"uav0": [p1, p2], "uav1": p2}, footprints={"uav0": fp}
    )
    path = write_geojson(fc, tmp_path / "arena.geojson")
    doc = json.loads(path.read_text())
    assert doc["type"] == "FeatureCollection" and "crs" not in doc
    kinds = [f["properties"]["kind"] for f in doc["features"]]
    assert kinds == ["arena", "path", "path", "path", "footprint"]
    for f in doc["features"]:
        assert f["type"] == "Feature" and set(f) == {"type", "geometry", "properties"}
    arena = doc["features"][0]["geometry"]
    assert arena["type"] == "Polygon"
    ring = arena["coordinates"][0]
    assert len(ring) == 5 and ring[0] == ring[-1]
    assert ring[0] == pytest.approx([GEO.lon, GEO.lat], abs=1e-7)  # [lon, lat], not [lat, lon]
    assert _signed_area(ring) > 0  # exterior ring counter-clockwise
    lines = [f for f in doc["features"] if f["properties"]["kind"] == "path"]
    assert [(f["properties"]["agent"], f["properties"]["index"]) for f in lines] == [
        ("uav0", 0),
        ("uav0", 1),
        ("uav1", 0),
    ]
    assert (
        lines[0]["geometry"]["type"] == "LineString"
        and len(lines[0]["geometry"]["coordinates"]) == 3
    )
    lat, lon, _ = GEO.to_geodetic(990.0, 490.0)
    assert lines[0]["geometry"]["coordinates"][2] == pytest.approx([lon, lat], abs=1e-7)
    assert lines[0]["properties"]["speed_m_s"] == 15.0
    foot = doc["features"][-1]["geometry"]["coordinates"][0]
    assert foot[0] == foot[-1] and _signed_area(foot) > 0  # re-oriented


def test_geojson_rejects_bad_arena():
    with pytest.raises(ValueError, match="arena_size must be two positive numbers"):
        arena_geojson(GEO, (0.0, 10.0))
