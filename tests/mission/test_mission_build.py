"""Mission items, missions and the path -> mission builder."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink2

import mission.items as mi
from flight.geo import AltitudeFrame, GeoReference
from mission.build import EndAction, MissionOptions, SpeedType, build_mission
from mission.items import Mission, MissionItem, decode_xy, encode_xy, make_home_item
from ssm.vehicle import WaypointPath

GEO = GeoReference(47.397742, 8.545594, 488.0, 30.0)
PATH = WaypointPath(
    np.array([[100.0, 100.0], [900.0, 100.0], [900.0, 500.0], [100.0, 500.0]]), 18.0
)


def test_constants_match_pymavlink():
    for name in (
        "MAV_FRAME_GLOBAL",
        "MAV_FRAME_MISSION",
        "MAV_FRAME_GLOBAL_RELATIVE_ALT",
        "MAV_FRAME_GLOBAL_INT",
        "MAV_FRAME_GLOBAL_RELATIVE_ALT_INT",
        "MAV_FRAME_GLOBAL_TERRAIN_ALT",
        "MAV_FRAME_GLOBAL_TERRAIN_ALT_INT",
        "MAV_CMD_NAV_WAYPOINT",
        "MAV_CMD_NAV_LOITER_UNLIM",
        "MAV_CMD_NAV_RETURN_TO_LAUNCH",
        "MAV_CMD_NAV_LAND",
        "MAV_CMD_NAV_TAKEOFF",
        "MAV_CMD_DO_CHANGE_SPEED",
    ):
        assert getattr(mi, name) == getattr(mavlink2, name), name
    local = {
        "MAV_FRAME_LOCAL_NED",
        "MAV_FRAME_LOCAL_ENU",
        "MAV_FRAME_LOCAL_OFFSET_NED",
        "MAV_FRAME_BODY_NED",
        "MAV_FRAME_BODY_OFFSET_NED",
        "MAV_FRAME_BODY_FRD",
        "MAV_FRAME_LOCAL_FRD",
        "MAV_FRAME_LOCAL_FLU",
    }
    assert {getattr(mavlink2, n) for n in local} == mi.LOCAL_FRAMES


def test_items_are_stored_at_wire_precision():
    it = MissionItem(
        0, mi.MAV_FRAME_GLOBAL_INT, 16, x=47.123456789, y=8.98765432123, z=123.4, param1=0.1
    )
    assert it.x == 471234568 / 1e7 and it.y == 89876543 / 1e7
    assert it.z == float(np.float32(123.4)) and it.param1 == float(np.float32(0.1))
    assert (it.x_int, it.y_int) == (471234568, 89876543)
    again = MissionItem.from_wire(**it.wire_fields())
    assert again == it and hash(again) == hash(it)


def test_xy_encoding_by_frame():
    assert encode_xy(mi.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 47.5, -8.25) == (475000000, -82500000)
    assert encode_xy(mavlink2.MAV_FRAME_LOCAL_NED, 1.5, -2.0) == (15000, -20000)
    assert encode_xy(mi.MAV_FRAME_MISSION, 3.0, 4.0) == (3, 4)
    assert decode_xy(mavlink2.MAV_FRAME_LOCAL_ENU, 15000, 5) == (1.5, 0.0005)


def test_nan_params_compare_equal():
    a = MissionItem(1, 6, 16, param4=float("nan"), x=1.0, y=2.0, z=3.0)
    b = MissionItem(1, 6, 16, param4=float("nan"), x=1.0, y=2.0, z=3.0)
    assert a == b and hash(a) == hash(b)
    assert a != MissionItem(1, 6, 16, param4=0.0, x=1.0, y=2.0, z=3.0)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"seq": -1}, r"seq must be an integer in \[0, 65534\]"),
        ({"frame": 300}, r"frame must be an integer in \[0, 255\]"),
        ({"current": 2}, r"current must be an integer in \[0, 1\]"),
        ({"x": 91.0}, r"lat must be in \[-90, 90\] degrees; got 91.0"),
        ({"y": -181.0}, r"lon must be in \[-180, 180\]"),
        ({"param2": float("inf")}, r"param2 must be a finite number or NaN"),
        ({"z": float("nan")}, r"z \(altitude\) must be a finite number"),
        ({"frame": 1, "x": 1e6}, r"x does not fit MISSION_ITEM_INT's int32"),
    ],
)
def test_item_validation_one_line(kwargs, pattern):
    args = {"seq": 0, "frame": 6, "command": 16, "x": 47.0, "y": 8.0, "z": 50.0} | kwargs
    with pytest.raises(ValueError, match=pattern) as e:
        MissionItem(**args)
    assert "\n" not in str(e.value)


def test_mission_checks_sequence_and_home():
    a = MissionItem(0, 6, 16, x=1.0, y=1.0, z=1.0)
    with pytest.raises(ValueError, match=r"has seq 0; seq must run 0\.\.1 in order"):
        Mission((a, a))
    with pytest.raises(ValueError, match="home item 0 must be in an AMSL frame"):
        Mission((a,), home_item=True)
    m = Mission((make_home_item(47.0, 8.0, 400.0), a.with_seq(1)), home_item=True)
    assert m.home == (47.0, 8.0, 400.0) and m.body == (a.with_seq(1),)


def test_default_mission_layout():
    m = build_mission(PATH, GEO, 120.0)
    cmds = [it.command for it in m.items]
    assert cmds == [16, 22, 178, 16, 16, 16, 16, 17]
    assert m.home_item and m.items[0].frame == mi.MAV_FRAME_GLOBAL_INT and m.items[0].current == 1
    assert m.home == pytest.approx((GEO.lat, GEO.lon, GEO.alt_amsl), abs=1e-7)
    takeoff, speed, *wps, loiter = m.items[1:]
    assert takeoff.z == 120.0 and takeoff.frame == 6 and takeoff.param1 == 15.0
    assert (
        speed.frame == mi.MAV_FRAME_MISSION
        and speed.param1 == SpeedType.AIRSPEED
        and speed.param2 == 18.0
    )
    assert speed.param3 == -1.0
    for it, (x, y) in zip(wps, PATH.points, strict=True):
        lat, lon, _ = GEO.to_geodetic(x, y)
        assert (it.x, it.y) == pytest.approx((lat, lon), abs=1e-7)
        assert it.param2 == 10.0 and it.z == 120.0 and it.frame == 6 and math.isnan(it.param4)
    assert (loiter.x, loiter.y) == (wps[-1].x, wps[-1].y) and loiter.param3 == 60.0
    assert [it.seq for it in m.items] == list(range(len(m)))
    assert sum(it.current for it in m.items) == 1


def test_options_change_the_mission():
    opts = MissionOptions(
        frame=AltitudeFrame.AMSL,
        home_item=False,
        takeoff=False,
        set_speed=False,
        acceptance_radius_m=25.0,
        include_start=False,
        end=EndAction.RTL,
    )
    m = build_mission(PATH, GEO, 100.0, opts)
    assert [it.command for it in m.items] == [16, 16, 16, 20]
    assert not m.home_item and m.home is not None
    assert all(
        it.frame == mi.MAV_FRAME_GLOBAL_INT and it.z == pytest.approx(588.0) for it in m.items[:-1]
    )
    assert all(it.param2 == 25.0 for it in m.items[:-1])
    land = build_mission(PATH, GEO, 100.0, MissionOptions(end=EndAction.LAND, home_xy=(50.0, 20.0)))
    last = land.items[-1]
    hlat, hlon, _ = GEO.to_geodetic(50.0, 20.0)
    assert (
        last.command == 21
        and last.z == 0.0
        and (last.x, last.y) == pytest.approx((hlat, hlon), abs=1e-7)
    )
    assert land.home[:2] == pytest.approx((hlat, hlon), abs=1e-7)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"acceptance_radius_m": -1.0}, "acceptance_radius_m must be a number >= 0; got -1.0"),
        ({"takeoff_height_m": 0.0}, "takeoff_height_m must be a number > 0; got 0.0"),
        ({"end": "loiter"}, "end must be an EndAction"),
        ({"speed_type": 7}, r"speed_type must be 0 \(AIRSPEED\) or 1 \(GROUNDSPEED\); got 7"),
    ],
)
def test_option_validation(kwargs, pattern):
    with pytest.raises(ValueError, match=pattern):
        MissionOptions(**kwargs)


def test_height_must_be_positive():
    with pytest.raises(ValueError, match=r"height_m .* must be a number > 0; got -5"):
        build_mission(PATH, GEO, -5)
