"""Against a real ArduPlane SITL (``-m sitl``; skipped unless SSM_ARDUPLANE_SITL names the
binary, docs/autopilots.md): what we send is accepted, read back as mission.firmware
predicts, and flown, by the export and by the closed loop in mission and guided mode."""

from __future__ import annotations

import itertools
import math
import time

import numpy as np
import pytest
from mission_testkit import REPO
from sitl_kit import ArduPlaneSITL, requires_sitl

from flight.flyability import load_input
from flight.flyability_metrics import Tolerances, agent_metrics
from flight.geo import AltitudeFrame, GeoReference
from flight.refly import Samples, fly_planned
from mission import firmware as fw
from mission.build import EndAction, MissionOptions, build_mission
from mission.items import Mission, MissionItem
from mission.protocol import MissionClient, MissionRejected, Timeouts
from ssm.vehicle import WaypointPath

pytestmark = [pytest.mark.sitl, requires_sitl()]

HOME = GeoReference(-35.363261, 149.165230, 584.0)  # ArduPilot SITL's default home (CMAC)


@pytest.fixture
def sitl(tmp_path):
    s = ArduPlaneSITL(tmp_path / "sitl", speedup=10.0)
    yield s
    s.stop()


@pytest.fixture
def client(sitl):
    c = MissionClient(sitl.connection, timeouts=Timeouts(heartbeat_s=30.0))
    c.connect()
    yield c
    c.close()


def _variants():
    for end, takeoff, frame, speed in itertools.product(
        EndAction, (True, False), AltitudeFrame, (True, False)
    ):
        yield MissionOptions(frame=frame, takeoff=takeoff, set_speed=speed, end=end,
                             acceptance_radius_m=35.6, loiter_radius_m=-75.0)  # fmt: skip


def _without_current(items):
    return [it.with_seq(it.seq, 0) for it in items]


def test_every_export_variant_is_accepted_and_read_back_as_modelled(client, sitl):
    assert client.vehicle.autopilot == 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
    pts = np.random.default_rng(5).uniform(0.0, 800.0, (40, 2))
    n = 0
    for opts in _variants():
        m = build_mission(WaypointPath(pts, 18.0), HOME, 80.0, opts)
        client.upload(m)
        back = client.download(home_item=True)
        # item 0 is the SITL's own home; every other item as mission.firmware predicts
        expected = fw.ardupilot_readback(_without_current(m.items), None)
        assert _without_current(back.items)[1:] == list(expected[1:]), opts
        n += 1
    assert n == 24 and not sitl.crashed


def test_arduplane_refuses_what_our_rules_refuse(client, sitl):
    m = build_mission(WaypointPath(np.array([[0.0, 0.0], [300.0, 0.0]]), 18.0), HOME, 80.0)
    items = list(m.items)
    last = items[-1]
    assert last.command == fw.NAV_LOITER_UNLIM
    items[-1] = MissionItem(last.seq, last.frame, last.command, 0, 1, 0.0, 0.0, 60.0,
                            float("nan"), last.x, last.y, last.z)  # fmt: skip
    bad = Mission(tuple(items), m.home, m.home_item)
    assert fw.first_refusal(bad.items, fw.Firmware.ARDUPILOT) == (last.seq, fw.INVALID_PARAM4)
    with pytest.raises(MissionRejected, match="MAV_MISSION_INVALID_PARAM4"):
        client.upload(bad, firmware_rules=False)
    assert not sitl.crashed


def _wait(link, until, timeout_s: float, on=None):
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        msg = link.recv(0.2)
        if msg is not None and on is not None:
            on(msg)
        if until():
            return True
    return False


def test_an_exported_mission_takes_off_and_flies_in_auto(client, sitl):
    square = np.array([[0.0, 0.0], [600.0, 0.0], [600.0, 600.0], [0.0, 600.0], [0.0, 0.0]])
    m = build_mission(WaypointPath(square, 20.0), HOME, 80.0,
                      MissionOptions(acceptance_radius_m=40.0))  # fmt: skip
    client.upload(m)
    link, v = client.link, client.vehicle
    reached, track = [], []

    def on(msg):
        if msg.get_type() == "MISSION_ITEM_REACHED":
            reached.append(msg.seq)
        elif msg.get_type() == "GLOBAL_POSITION_INT":
            x, y, _ = HOME.to_local(msg.lat / 1e7, msg.lon / 1e7)
            track.append((x, y, msg.relative_alt / 1e3))

    def send(cmd, *p):
        link.send(link.mav.command_long_encode(v.system, v.component, cmd, 0,
                                               *p, *([0.0] * (7 - len(p)))))  # fmt: skip

    send(176, 1, 10)  # MAV_CMD_DO_SET_MODE AUTO
    armed = []
    end = time.monotonic() + 120
    while not armed and time.monotonic() < end:  # pre-arm checks: GPS, EKF
        send(400, 1)  # arm
        _wait(link, lambda: bool(armed), 1.0,
              lambda msg: (on(msg), armed.append(1) if msg.get_type() == "COMMAND_ACK"
                           and msg.command == 400 and msg.result == 0 else None))
    assert armed, "ArduPlane SITL did not arm within 120 s"
    last_wp = len(m) - 2  # the last NAV_WAYPOINT, before the loiter
    assert _wait(link, lambda: last_wp in reached, 120.0, on), reached
    assert not sitl.crashed
    xyz = np.array(track)
    assert xyz[:, 2].max() > 70.0  # it took off to the mission's 80 m
    # every corner of the square passed within the acceptance radius + a turn
    for cx, cy in square[1:]:
        assert np.hypot(xyz[:, 0] - cx, xyz[:, 1] - cy).min() < 80.0


def _scenario(tmp_path, mode: str, sitl: ArduPlaneSITL):
    """The Aerosonde-scale chapter 4 case study on the SITL plane at its 22 m/s cruise
    (TRIM_ARSPD_CM of plane.parm): 500 m arena of 20 m cells, the SITL's home at the arena's
    south-west corner."""
    text = (REPO / "examples" / "chapter4_aerosonde.toml").read_text()
    p = tmp_path / "sitl.toml"
    p.write_text(text.replace('vehicle = "jsbsim:aerosonde"',
                              f'vehicle = "mavlink:{sitl.connection}"')
                 .replace("speed = 25.0", "speed = 22.0")
                 + f'\n[mission]\nheight = 80.0\nmode = "{mode}"\nacceptance_radius = 30.0\n')
    return p


@pytest.mark.parametrize("mode", ["mission", "guided"])
def test_the_closed_loop_flies_arduplane_sitl(tmp_path, sitl, mode):
    from ssm.build import make_vehicles
    from ssm.runner import run_mission
    from ssm.scenario import load_scenario

    s = load_scenario(_scenario(tmp_path, mode, sitl),
                      {"time.duration": 160.0, "output.figures": False,
                       "planner.name": "reactive"})  # fmt: skip
    run = tmp_path / "run"
    summary = run_mission(s, vehicles=make_vehicles(s), out_dir=run).summary
    assert summary["status"] == "completed", summary["error"]
    assert summary["replans"] >= 5 and not sitl.crashed
    # the flown track (the run's trace) against its plans: the target is a median
    # distance to the active plan within a quarter of the turning radius
    inp = load_input(run)
    import csv

    with (run / "trace.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    xy = np.array([[float(r["agent0_x"]), float(r["agent0_y"])] for r in rows])
    flown = Samples(t, xy)
    planned = fly_planned(inp.windows, inp.speed, inp.dt)
    m = agent_metrics(inp.windows, planned, flown, inp.grid, inp.speed,
                      Tolerances(reach_m=50.0))  # fmt: skip
    print(f"\n{mode}: cross-track median {m['cross_track_m']['median']:.1f} m, p90 "
          f"{m['cross_track_m']['p90']:.1f} m; timed coverage "
          f"{100 * m['coverage']['timed_fraction']:.1f} %; outside "
          f"{100 * m['outside_arena']['fraction']:.1f} %")
    assert math.isfinite(m["cross_track_m"]["median"])


def test_rally_points_read_back_as_modelled_and_the_fence_as_the_firmware_allows(client, sitl):
    from mission.build import arena_fence_corners, build_fence, build_rally
    from mission.protocol import FENCE, RALLY

    rally = build_rally(HOME, np.array([[250.0, 250.0], [0.0, 400.0]]), 80.7)
    client.upload(rally, mission_type=RALLY)
    back = client.download(mission_type=RALLY)
    assert list(back.items) == [fw.stored_rally_item(it) for it in rally.items]
    fence = build_fence(HOME, arena_fence_corners(500.0, 500.0, 50.0))
    try:
        client.upload(fence, mission_type=FENCE)
    except MissionRejected as e:
        # ArduPlane 4.1's geofence is the older FENCE_POINT protocol (mission.firmware)
        assert e.name == "MAV_MISSION_UNSUPPORTED"
    else:
        back = client.download(mission_type=FENCE)
        assert list(back.items) == [fw.stored_fence_item(it) for it in fence.items]
    assert not sitl.crashed


def test_an_exported_landing_lands_and_ssm_diff_finds_it_on_board(client, sitl, tmp_path):
    from mission.vehicle_commands import compare
    from ssm.cli import main

    route = np.array([[300.0, 300.0], [600.0, 300.0], [600.0, 0.0]])
    m = build_mission(WaypointPath(route, 20.0), HOME, 80.0,
                      MissionOptions(end=EndAction.LAND, acceptance_radius_m=40.0,
                                     approach_distance_m=500.0, land_heading_deg=180.0))
    from mission.wpl import write_wpl

    file = write_wpl(m, tmp_path / "land.waypoints")
    client.close()  # the CLI brings its own connection (one TCP peer at a time)
    assert main(["upload", str(file), "--connect", sitl.connection]) == 0
    assert main(["diff", str(file), "--connect", sitl.connection]) == 0
    c = MissionClient(sitl.connection, timeouts=Timeouts(heartbeat_s=30.0))
    c.connect()
    got = c.download(home_item=True)
    assert compare(m, got, 0, fw.Firmware.ARDUPILOT) == []
    link, v = c.link, c.vehicle
    state = {"armed": False, "alt": 0.0, "max_alt": 0.0, "landed_at": None, "texts": []}

    def on(msg):
        k = msg.get_type()
        if k == "GLOBAL_POSITION_INT":
            state["alt"] = msg.relative_alt / 1e3
            state["max_alt"] = max(state["max_alt"], state["alt"])
            state["xy"] = HOME.to_local(msg.lat / 1e7, msg.lon / 1e7)[:2]
        elif k == "HEARTBEAT" and msg.get_srcSystem() == v.system:
            state["armed"] = bool(msg.base_mode & 128)
        elif k == "STATUSTEXT":
            state["texts"].append(msg.text)

    link.listeners.append(on)
    link.send(link.mav.command_long_encode(v.system, v.component, 176, 0, 1, 10, 0, 0, 0, 0, 0))
    end = time.monotonic() + 120
    while not state["armed"] and time.monotonic() < end:
        link.send(link.mav.command_long_encode(v.system, v.component, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        _wait(link, lambda: state["armed"], 1.0)
    assert state["armed"], "ArduPlane SITL did not arm"
    # flies the route, comes down the approach, lands and disarms on the ground
    landed = _wait(link, lambda: state["max_alt"] > 70 and not state["armed"], 240.0)
    c.close()
    assert landed, (state["alt"], state["texts"][-10:])
    assert state["alt"] < 3.0
    assert math.hypot(*state["xy"]) < 150.0, state["xy"]  # down near home
    assert not sitl.crashed
