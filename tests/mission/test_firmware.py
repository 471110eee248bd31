"""The firmware rules of mission.firmware, against the values read from ArduPilot's and
PX4's sources, and ``ssm serve`` following them as the real autopilot would."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from mission_testkit import GEO, LOCALHOST, hundred_item_mission, start_serve, stop_process
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flight.geo import AltitudeFrame
from mission import firmware as fw
from mission.build import EndAction, MissionOptions, build_mission
from mission.items import Mission, MissionItem
from mission.protocol import MissionClient, MissionRejected, Timeouts
from ssm.vehicle import WaypointPath

NAN = float("nan")
REL = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT


def _item(command: int, p=(0.0, 0.0, 0.0, 0.0), frame: int = REL, z: float = 100.0):
    return MissionItem(1, frame, command, 0, 1, *p, 47.4, 8.5, z)


COMMANDS = ("NAV_WAYPOINT", "NAV_LOITER_UNLIM", "NAV_LAND", "NAV_TAKEOFF", "DO_LAND_START",
            "DO_CHANGE_SPEED", "NAV_VTOL_LAND", "NAV_RALLY_POINT", "DO_REPOSITION")  # fmt: skip
RESULTS = ("INVALID_PARAM1", "INVALID_PARAM4", "INVALID_PARAM5_X", "INVALID_PARAM7",
           "UNSUPPORTED", "UNSUPPORTED_FRAME")  # fmt: skip


def test_constants_are_mavlinks():
    assert (fw.MISSION, fw.FENCE, fw.RALLY) == (
        mavlink2.MAV_MISSION_TYPE_MISSION, mavlink2.MAV_MISSION_TYPE_FENCE,
        mavlink2.MAV_MISSION_TYPE_RALLY)
    assert (fw.MAV_AUTOPILOT_ARDUPILOTMEGA, fw.MAV_AUTOPILOT_PX4) == (
        mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, mavlink2.MAV_AUTOPILOT_PX4)
    for name in COMMANDS:
        assert getattr(fw, name) == getattr(mavlink2, f"MAV_CMD_{name}"), name
    for name in RESULTS:
        assert getattr(fw, name) == getattr(mavlink2, f"MAV_MISSION_{name}"), name


# AP_Mission::sanity_check_params, case by case: (command, param index that is NaN, result)
ARDUPILOT_NAN = [
    (fw.NAV_WAYPOINT, 3, fw.ACCEPTED),
    (fw.NAV_WAYPOINT, 0, fw.INVALID_PARAM1),
    (fw.NAV_WAYPOINT, 1, fw.INVALID_PARAM2),
    (fw.NAV_LAND, 3, fw.INVALID_PARAM4),  # accepted, then crashes ArduPlane 4.1 SITL
    (fw.NAV_TAKEOFF, 3, fw.ACCEPTED),
    (fw.NAV_TAKEOFF, 2, fw.INVALID_PARAM3),
    (fw.NAV_LOITER_UNLIM, 3, fw.INVALID_PARAM4),  # what ArduPlane SITL answered every plan with
    (fw.NAV_VTOL_LAND, 2, fw.ACCEPTED),
    (fw.DO_LAND_START, 3, fw.INVALID_PARAM4),
]


@pytest.mark.parametrize(("command", "index", "result"), ARDUPILOT_NAN)
def test_ardupilot_allows_nan_only_where_sanity_check_params_does(command, index, result):
    p = [0.0] * 4
    p[index] = NAN
    assert fw.item_result(_item(command, p), fw.Firmware.ARDUPILOT) == result
    # PX4 stores NaN params (a NaN yaw means "keep the heading"); its DO_ items go in
    # MAV_FRAME_MISSION
    frame = mavlink2.MAV_FRAME_MISSION if command == fw.DO_LAND_START else REL
    assert fw.item_result(_item(command, p, frame=frame), fw.Firmware.PX4) == fw.ACCEPTED


def test_ardupilot_location_and_frame_checks():
    ap = fw.Firmware.ARDUPILOT
    assert fw.item_result(_item(fw.NAV_WAYPOINT, z=83000.0), ap) == fw.INVALID_PARAM7
    assert fw.item_result(_item(fw.NAV_WAYPOINT, z=82999.0), ap) == fw.ACCEPTED
    local = MissionItem(1, 1, fw.NAV_WAYPOINT, 0, 1, x=10.0, y=5.0, z=-50.0)  # LOCAL_NED
    assert fw.item_result(local, ap) == fw.UNSUPPORTED_FRAME
    assert fw.item_result(_item(fw.NAV_SPLINE_WAYPOINT), ap) == fw.UNSUPPORTED  # ArduPlane
    assert fw.item_result(_item(fw.NAV_RALLY_POINT), ap) == fw.UNSUPPORTED  # not a mission item
    # RTL and DO_CHANGE_SPEED carry no location: any frame
    assert fw.item_result(MissionItem(1, 2, fw.NAV_RETURN_TO_LAUNCH), ap) == fw.ACCEPTED


def test_px4_frames_follow_parse_mavlink_mission_item():
    px4 = fw.Firmware.PX4
    assert fw.item_result(_item(fw.NAV_WAYPOINT), px4) == fw.ACCEPTED
    terrain = _item(fw.NAV_WAYPOINT, frame=mavlink2.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
    assert fw.item_result(terrain, px4) == fw.UNSUPPORTED_FRAME
    # RTL and DO_CHANGE_SPEED only in MAV_FRAME_MISSION; in a global frame: unsupported
    assert fw.item_result(MissionItem(1, 2, fw.NAV_RETURN_TO_LAUNCH), px4) == fw.ACCEPTED
    assert fw.item_result(_item(fw.NAV_RETURN_TO_LAUNCH), px4) == fw.UNSUPPORTED
    assert fw.item_result(MissionItem(1, 2, fw.DO_CHANGE_SPEED, param2=15.0), px4) == fw.ACCEPTED


def _variants():
    for end, takeoff, frame, speed, home in itertools.product(
        EndAction, (True, False), AltitudeFrame, (True, False), (True, False)
    ):
        yield MissionOptions(frame=frame, home_item=home, takeoff=takeoff, set_speed=speed, end=end)


def test_every_export_variant_passes_both_firmwares():
    path = WaypointPath(np.random.default_rng(3).uniform(0, 500, (20, 2)), 18.0)
    n = 0
    for opts in _variants():
        m = build_mission(path, GEO, 80.0, opts)
        for firmware in fw.Firmware:
            assert fw.first_refusal(m.items, firmware) is None, (opts, firmware)
        n += 1
    assert n == 3 * 2 * 2 * 2 * 2


def test_ardupilot_stores_items_as_its_download_gives_them_back():
    wp = _item(fw.NAV_WAYPOINT, (0.0, 10.7, 300.0, NAN), z=100.456)
    got = fw.stored_item(wp)
    # acceptance radius to whole metres, pass radius capped at 255, NaN yaw as 0
    assert (got.param1, got.param2, got.param3, got.param4) == (0.0, 10.0, 255.0, 0.0)
    assert got.frame == mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT  # the _INT frame's float twin
    assert got.z == pytest.approx(100.45, abs=1e-5)  # whole centimetres, truncated
    assert (got.x_int, got.y_int) == (wp.x_int, wp.y_int)
    loiter = fw.stored_item(_item(fw.NAV_LOITER_UNLIM, (0.0, 0.0, -60.6, 0.0)))
    assert loiter.param3 == -60.0  # radius stored as uint16, direction as a flag
    land = fw.stored_item(_item(fw.NAV_LAND, (0.0, 0.0, 0.0, NAN)))
    assert land.param4 == 1.0  # the deep-stall direction flag, clockwise
    speed = fw.stored_item(MissionItem(1, 2, fw.DO_CHANGE_SPEED, 0, 1, 0.0, 17.5, -1.0))
    assert (speed.frame, speed.param1, speed.param2, speed.param3) == (0, 0.0, 17.5, -1.0)


# --- ssm serve playing the firmware ---------------------------------------------------------


@pytest.fixture
def serve_and_client():
    c = MissionClient(f"udpin:{LOCALHOST}:0", timeouts=Timeouts(heartbeat_s=10.0))
    procs = []

    def start(*extra: str):
        procs.append(start_serve(f"udpout:{LOCALHOST}:{c.link.local_address[1]}", *extra))
        c.connect()
        return c

    yield start
    c.close()
    for p in procs:
        stop_process(p)


def _with_nan_loiter(m: Mission) -> Mission:
    items = list(m.items)
    last = items[-1]
    assert last.command == fw.NAV_LOITER_UNLIM
    items[-1] = MissionItem(last.seq, last.frame, last.command, 0, 1, 0.0, 0.0, 60.0, NAN,
                            last.x, last.y, last.z)  # fmt: skip
    return Mission(tuple(items), m.home, m.home_item)


def test_serve_refuses_what_arduplane_refuses_and_keeps_the_old_mission(serve_and_client):
    client = serve_and_client()
    assert client.vehicle.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
    good = hundred_item_mission(seed=4)
    client.upload(good)
    bad = _with_nan_loiter(hundred_item_mission(seed=5))
    # our client refuses before sending ...
    with pytest.raises(ValueError, match=r"item 99 .* refused by ardupilot with "
                       r"MAV_MISSION_INVALID_PARAM4; nothing was sent"):  # fmt: skip
        client.upload(bad)
    # ... and serve, sent it anyway, answers as ArduPlane did, after the 99 good items
    with pytest.raises(MissionRejected, match="MAV_MISSION_INVALID_PARAM4"):
        client.upload(bad, firmware_rules=False)
    back = client.download(home_item=True)
    assert [it.with_seq(it.seq, 0) for it in back.items[1:]] == [
        fw.stored_item(it.with_seq(it.seq, 0)) for it in good.items[1:]
    ]


def test_serve_as_px4_takes_nan_and_px4_modes(serve_and_client):
    client = serve_and_client("--firmware", "px4")
    assert client.vehicle.autopilot == mavlink2.MAV_AUTOPILOT_PX4
    m = _with_nan_loiter(build_mission(
        WaypointPath(np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 200.0]]), 15.0), GEO, 80.0,
        MissionOptions(home_item=False),
    ))  # fmt: skip
    client.upload(m)
    back = client.download(home_item=False)
    assert math.isnan(back.items[-1].param4)  # stored as sent
    link, v = client.link, client.vehicle
    auto_mission = (4 << 16) | (4 << 24)
    link.send(link.mav.command_long_encode(
        v.system, v.component, mavlink2.MAV_CMD_DO_SET_MODE, 0,
        mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, auto_mission, 0, 0, 0, 0, 0))  # fmt: skip
    end = time.monotonic() + 5.0
    seen = None
    while time.monotonic() < end:
        msg = link.recv(0.2)
        if msg is not None and msg.get_type() == "HEARTBEAT" and msg.custom_mode == auto_mission:
            seen = msg
            break
    assert seen is not None, "no HEARTBEAT in AUTO.MISSION after DO_SET_MODE"


def _reposition(client, param4: float) -> int:
    link, v = client.link, client.vehicle
    lat, lon, _ = GEO.to_geodetic(100.0, 50.0, 0.0)
    link.send(link.mav.command_int_encode(
        v.system, v.component, REL, mavlink2.MAV_CMD_DO_REPOSITION, 0, 0,
        -1.0, 1.0, 0.0, param4, round(lat * 1e7), round(lon * 1e7), 80.0))  # fmt: skip
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        msg = link.recv(0.2)
        if msg is not None and msg.get_type() == "COMMAND_ACK":
            return msg.result
    raise AssertionError("no COMMAND_ACK to DO_REPOSITION")


def test_serve_as_arduplane_fails_a_nan_reposition_that_would_crash_its_sitl(serve_and_client):
    client = serve_and_client("--origin", f"{GEO.lat},{GEO.lon},{GEO.alt_amsl},{GEO.heading_deg}")
    assert _reposition(client, NAN) == mavlink2.MAV_RESULT_FAILED
    assert _reposition(client, 0.0) == mavlink2.MAV_RESULT_ACCEPTED
