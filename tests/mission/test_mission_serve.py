"""``ssm serve`` as a MAVLink vehicle: driven by MAVProxy, by the mission client, by
:class:`MavlinkVehicle` in the SSM loop, through a lossy relay, and fed hostile frames."""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mission_testkit import (
    LOCALHOST,
    REPO,
    LossyRelay,
    fuzz_datagrams,
    hundred_item_mission,
    start_serve,
    stop_process,
)
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flight.geo import GeoReference
from mission.build import MissionOptions, build_mission
from mission.firmware import ardupilot_readback
from mission.link import MavLink
from mission.mavlink_vehicle import DEFAULT_ORIGIN, MavlinkVehicle, connection_for_agent
from mission.protocol import MissionClient, Timeouts, VehicleId
from mission.wpl import write_wpl
from ssm.vehicle import VehicleFault, WaypointPath

GEO = GeoReference(*DEFAULT_ORIGIN)


def _ignoring_current(m) -> list:
    """The items with ``current`` cleared: in a download it is the vehicle's current item."""
    return [it.with_seq(it.seq, current=0) for it in m.items]


def _as_ardupilot_returns(m) -> list:
    """What a download from serve (playing ArduPilot, home at the local origin) gives back
    after uploading ``m``: its home as item 0, the rest as ArduPilot stores them."""
    return list(ardupilot_readback(_ignoring_current(m), GEO.to_geodetic(0.0, 0.0, 0.0)))


def _serve_for(client_port: int, *extra: str, duration: float = 60.0):
    return start_serve(f"udpout:{LOCALHOST}:{client_port}", *extra, duration=duration)


def _wait_for_message(link: MavLink, kind: str, timeout: float, pred=lambda m: True):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        msg = link.recv(end - time.monotonic())
        if msg is not None and msg.get_type() == kind and pred(msg):
            return msg
    return None


# --- a ground station: MAVProxy, headless ----------------------------------------------------


def _mavproxy() -> list[str] | None:
    exe = Path(sys.executable).with_name("mavproxy.py")
    if exe.exists():
        return [sys.executable, str(exe)]
    found = shutil.which("mavproxy.py")
    return [sys.executable, found] if found else None


def test_mavproxy_wp_load_and_list_against_serve(tmp_path):
    cmd = _mavproxy()
    if cmd is None:
        pytest.skip("MAVProxy (test extra) is not installed")
    m = hundred_item_mission()
    src = write_wpl(m, tmp_path / "ours.waypoints")
    with MavLink(f"udpin:{LOCALHOST}:0") as probe:
        port = probe.local_address[1]  # a free port for MAVProxy to listen on
    serve = _serve_for(port)
    log = tmp_path / "mavproxy.log"
    # --default-modules=wp: the default set has a module that reaches the internet;
    # --no-state: no logs in the working folder. Commands go in through stdin (its
    # --non-interactive mode does not read them).
    with open(log, "w") as out:
        mp = subprocess.Popen(
            [*cmd, f"--master=udpin:{LOCALHOST}:{port}", "--default-modules=wp", "--no-state"],
            stdin=subprocess.PIPE,
            stdout=out,
            stderr=subprocess.STDOUT,
            text=True,
            cwd=tmp_path,
        )

    def wait_log(text: str, timeout: float = 15.0) -> str:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            got = log.read_text(errors="replace")
            if text in got:
                return got
            time.sleep(0.05)
        raise AssertionError(f"MAVProxy did not print {text!r}; log:\n{log.read_text()[-3000:]}")

    def send(line: str) -> None:
        assert mp.stdin is not None
        mp.stdin.write(line + "\n")
        mp.stdin.flush()

    try:
        wait_log("Detected vehicle 1:1")
        send(f"wp load {src}")
        wait_log("Got MISSION_ACK: TYPE_MISSION: ACCEPTED")
        send("wp list")
        text = wait_log(f"Requesting {len(m)} waypoints")
        end = time.monotonic() + 10.0
        while len(_wp_list_lines(text)) < len(m) and time.monotonic() < end:
            time.sleep(0.05)
            text = log.read_text(errors="replace")
    finally:
        if mp.poll() is None:
            mp.terminate()
            try:
                mp.wait(3)
            except subprocess.TimeoutExpired:
                mp.kill()
                mp.wait(3)
        summary = stop_process(serve)
    assert "uploads=1" in summary
    listed = _wp_list_lines(text)
    assert len(listed) == len(m), text[-3000:]
    # serve plays ArduPilot: its home comes back as item 0 and the items as ArduPilot
    # stores them (NaN yaw as 0, frames without _INT), which MAVProxy prints unchanged.
    home = GEO.to_geodetic(0.0, 0.0, 0.0)
    expected = ardupilot_readback(m.items, home)
    assert expected[5].param4 == 0.0 and math.isnan(m.items[5].param4)
    for ours, row in zip(expected, listed, strict=True):
        command, frame, lat, lon, alt, p1, p2, p3, p4, cur, auto = row
        assert (command, frame, auto) == (ours.command, ours.frame, ours.autocontinue)
        # MAVProxy prints lat/lon with 10 decimals, alt with 6, params as Python floats
        assert round(lat * 1e7) == ours.x_int and round(lon * 1e7) == ours.y_int, ours.seq
        assert alt == pytest.approx(ours.z, abs=1e-6)
        for got, want in zip(
            (p1, p2, p3, p4), (ours.param1, ours.param2, ours.param3, ours.param4), strict=True
        ):
            assert got == want or (math.isnan(got) and math.isnan(want)), (ours.seq, got, want)
        # ``current`` in a download is the vehicle's current item (1: home is not flown)
        assert cur == (1 if ours.seq == 1 else 0)


_WP_LINE = re.compile(
    r"(\d+) (\d+) (-?[\d.]+) (-?[\d.]+) (-?[\d.]+) p1=(\S+) p2=(\S+) p3=(\S+) p4=(\S+) "
    r"cur=(\d) auto=(\d)"
)


def _wp_list_lines(text: str) -> list[tuple]:
    """The items MAVProxy's ``wp list`` printed after its last 'Requesting' line."""
    after = text.rsplit("Requesting", 1)[-1]
    rows = []
    for line in after.splitlines()[1:]:
        mm = _WP_LINE.search(line)
        if mm:
            g = mm.groups()
            rows.append((int(g[0]), int(g[1]), *(float(v) for v in g[2:9]), int(g[9]), int(g[10])))
    return rows


# --- the mission client and raw commands against serve ----------------------------------------


def test_serve_flies_an_uploaded_mission_in_auto(client):
    serve = _serve_for(client.link.local_address[1], "--speedup", "20", "--start", "0,0,0")
    try:
        pts = np.array([[0.0, 0.0], [200.0, 0.0], [200.0, 200.0]])
        m = build_mission(WaypointPath(pts, 20.0), GEO, 80.0, MissionOptions())
        client.upload(m)
        back = client.download(home_item=True)
        assert _ignoring_current(back) == _as_ardupilot_returns(m)
        v = client.connect()
        mav = client.link.mav
        client.link.send(
            mav.command_long_encode(v.system, v.component, 176, 0, 1, 10, 0, 0, 0, 0, 0)
        )
        ack = _wait_for_message(client.link, "COMMAND_ACK", 2.0, lambda a: a.command == 176)
        assert ack is not None and ack.result == 0
        client.link.send(
            mav.command_long_encode(v.system, v.component, 400, 0, 1, 0, 0, 0, 0, 0, 0)
        )
        ack = _wait_for_message(client.link, "COMMAND_ACK", 2.0, lambda a: a.command == 400)
        assert ack is not None and ack.result == 0
        reached, hb, pos = [], None, None
        end = time.monotonic() + 5.0
        while time.monotonic() < end and (hb is None or not reached or reached[-1] < len(m) - 1):
            msg = client.link.recv(0.5)
            if msg is None:
                continue
            if msg.get_type() == "MISSION_ITEM_REACHED":
                reached.append(msg.seq)
            elif msg.get_type() == "GLOBAL_POSITION_INT":
                pos = msg
            elif msg.get_type() == "HEARTBEAT" and msg.custom_mode == 10:
                hb = msg
        assert hb.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        assert hb.type == mavlink2.MAV_TYPE_FIXED_WING
        # reached while the mode switched: takeoff (1) and the first waypoint (3, where it
        # stood); then 4, 5 and the final loiter 6 (over 5). DO_CHANGE_SPEED (2) is no NAV item.
        assert reached == [4, 5, 6], reached
        x, y, _ = GEO.to_local(pos.lat / 1e7, pos.lon / 1e7)
        assert math.hypot(x - 200.0, y - 200.0) < 150.0  # orbiting the last waypoint
        assert abs(pos.relative_alt / 1000.0 - 80.0) < 1e-3
    finally:
        stop_process(serve)


def _airspeed_after(client, seconds: float) -> float:
    """The last VFR_HUD airspeed ``ssm serve`` sends within ``seconds`` of wall time."""
    airspeed, end = None, time.monotonic() + seconds
    while time.monotonic() < end:
        msg = client.link.recv(0.2)
        if msg is not None and msg.get_type() == "VFR_HUD":
            airspeed = msg.airspeed
    assert airspeed is not None
    return airspeed


def test_serve_runs_do_change_speed_as_arduplane_on_a_jsbsim_aircraft(client):
    """Plane::do_change_speed (ArduPlane 4.1): a mission's DO_CHANGE_SPEED (type 0) sets the
    airspeed once the NAV item before it starts, and the JSBSim aircraft holds it on its
    scheduled gains; as a command it is FAILED outside AUTO and GUIDED, ACCEPTED in them."""
    serve = _serve_for(client.link.local_address[1], "--vehicle", "jsbsim:aerosonde",
                       "--speed", "25", "--speedup", "20", "--start", "0,0,0", duration=90.0)
    try:
        pts = np.array([[0.0, 0.0], [3000.0, 0.0], [3000.0, 3000.0]])
        m = build_mission(WaypointPath(pts, 30.0), GEO, 80.0, MissionOptions())
        assert m.items[2].command == 178 and m.items[2].param2 == 30.0
        client.upload(m)
        v = client.connect()
        mav = client.link.mav

        def command(cmd: int, *params: float) -> int:
            client.link.send(mav.command_long_encode(v.system, v.component, cmd, 0,
                                                     *params, *[0.0] * (7 - len(params))))
            ack = _wait_for_message(client.link, "COMMAND_ACK", 5.0, lambda a: a.command == cmd)
            assert ack is not None
            return ack.result

        assert command(178, 0, 22.0) == mavlink2.MAV_RESULT_FAILED  # MANUAL
        assert command(400, 1) == mavlink2.MAV_RESULT_ACCEPTED  # arm
        assert command(176, 1, 10) == mavlink2.MAV_RESULT_ACCEPTED  # AUTO
        assert _airspeed_after(client, 4.0) == pytest.approx(30.0, abs=0.5)  # 80 s flown
        assert command(178, 0, 23.0) == mavlink2.MAV_RESULT_ACCEPTED
        assert _airspeed_after(client, 4.0) == pytest.approx(23.0, abs=0.5)
        # the height reported is the one it flies (its start height, 100 m), not the
        # mission's 80 m, which the served JSBSim aircraft does not fly
        pos = _wait_for_message(client.link, "GLOBAL_POSITION_INT", 2.0)
        assert pos is not None and abs(pos.relative_alt / 1000.0 - 100.0) < 3.0
    finally:
        stop_process(serve)


def test_serve_rejects_bad_commands_by_name(client):
    serve = _serve_for(client.link.local_address[1])
    try:
        v = client.connect()
        mav = client.link.mav
        # DO_REPOSITION outside GUIDED without the change-mode flag: temporarily rejected
        client.link.send(
            mav.command_int_encode(v.system, v.component, 6, 192, 0, 0, -1, 0, 0, 0, 0, 0, 50)
        )
        ack = _wait_for_message(client.link, "COMMAND_ACK", 2.0, lambda a: a.command == 192)
        assert ack.result == mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
        # with the flag but outside WGS-84: denied
        client.link.send(
            mav.command_int_encode(
                v.system, v.component, 6, 192, 0, 0, -1, 1, 0, 0, 95 * 10**7, 0, 50
            )
        )
        ack = _wait_for_message(client.link, "COMMAND_ACK", 2.0, lambda a: a.command == 192)
        assert ack.result == mavlink2.MAV_RESULT_DENIED
        client.link.send(
            mav.command_long_encode(v.system, v.component, 176, 0, 1, 99, 0, 0, 0, 0, 0)
        )
        ack = _wait_for_message(client.link, "COMMAND_ACK", 2.0, lambda a: a.command == 176)
        assert ack.result == mavlink2.MAV_RESULT_DENIED  # no such mode
        client.link.send(
            mav.command_long_encode(v.system, v.component, 31000, 0, 0, 0, 0, 0, 0, 0, 0)
        )
        ack = _wait_for_message(client.link, "COMMAND_ACK", 2.0, lambda a: a.command == 31000)
        assert ack.result == mavlink2.MAV_RESULT_UNSUPPORTED
    finally:
        stop_process(serve)


def test_serve_bad_input_is_one_line():
    for extra, pattern in (
        (["--connect", "udpout:127.0.0.1"], "bad MAVLink connection string"),
        (["--origin", "95,0,0"], "arena origin lat must be in [-90, 90]"),
        (["--vehicle", "jsbsim:x8"], "'jsbsim:x8': unknown aircraft model 'x8'; available:"),
        (["--start", "1,2"], "--start = '1,2' is not allowed"),
    ):
        r = subprocess.run(
            [sys.executable, "-m", "ssm", "serve", "--duration", "1", *extra],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=20,
        )
        assert r.returncode == 2, (extra, r.stderr)
        err = r.stderr.strip()
        assert "\n" not in err and pattern in err, err


# --- MavlinkVehicle ---------------------------------------------------------------------------


def _mavlink_vehicle(**kw) -> MavlinkVehicle:
    kw.setdefault("timeouts", Timeouts(heartbeat_s=10.0))
    return MavlinkVehicle(f"mavlink:udpin:{LOCALHOST}:0", GEO, **kw)


@pytest.mark.parametrize("mode", ["mission", "guided"])
def test_mavlink_vehicle_flies_a_path_on_the_autopilots_clock(mode):
    mv = _mavlink_vehicle(mode=mode, acceptance_radius_m=15.0, lookahead_m=30.0)
    serve = _serve_for(mv.link.local_address[1], "--speedup", "20", "--start", "0,0,0")
    try:
        st = mv.reset(0.0, 0.0, 0.0)
        assert math.hypot(st.x, st.y) < 0.05 and st.time == 0.0
        square = np.array([[0.0, 0.0], [150.0, 0.0], [150.0, 150.0], [0.0, 150.0]])
        mv.follow(WaypointPath(square, 20.0))
        wall0 = time.monotonic()
        track = [mv.advance(0.2) for _ in range(150)]  # 30 s on the autopilot's clock
        wall = time.monotonic() - wall0
    finally:
        mv.close()
        stop_process(serve)
    assert track[-1].time == pytest.approx(30.0)
    assert 1.0 < wall < 4.0  # ~1.5 s: twenty times faster than real time
    # 20 m/s along the first leg: x = 20 t for the first few seconds
    assert track[9].x == pytest.approx(40.0, abs=1.0) and abs(track[9].y) < 1.0
    assert track[9].speed == pytest.approx(20.0, abs=0.1) and abs(track[9].heading) < 0.02
    corners = [min(math.hypot(s.x - cx, s.y - cy) for s in track) for cx, cy in square[1:]]
    assert max(corners) < 50.0, corners  # it went round the square (r_c 20 m)
    if mode == "mission":
        # item 1 is DO_CHANGE_SPEED (skipped by serve): the corners are items 2, 3, 4
        assert mv.uploads == 1 and mv.reached[:3] == [2, 3, 4]


def test_mavlink_vehicle_without_a_peer_fails_in_bounded_time():
    mv = _mavlink_vehicle(timeouts=Timeouts(heartbeat_s=1.0))
    t0 = time.monotonic()
    with pytest.raises(
        ConnectionError, match=r"no HEARTBEAT from a vehicle on udpin:127.0.0.1:0 within 1 s"
    ):
        mv.reset(0.0, 0.0, 0.0)
    assert time.monotonic() - t0 < 1.6
    mv.close()


def test_mavlink_vehicle_reports_a_lost_link_as_a_vehicle_fault():
    mv = _mavlink_vehicle(stall_timeout_s=0.5)
    serve = _serve_for(mv.link.local_address[1], "--speedup", "5")
    try:
        mv.reset(0.0, 0.0, 0.0)
        mv.follow(WaypointPath(np.array([[0.0, 0.0], [300.0, 0.0]]), 20.0))
        mv.advance(0.2)
    finally:
        stop_process(serve)
    t0 = time.monotonic()
    with pytest.raises(VehicleFault, match=r"clock did not reach t = .* within 0.5 s") as e:
        for _ in range(100):
            mv.advance(0.2)
    assert e.value.kind == "link_lost" and time.monotonic() - t0 < 1.5
    mv.close()


def test_a_rejected_plan_is_a_vehicle_fault_not_a_flown_plan(client):
    # A mission with altitudes far outside any UAV's never leaves: refused before sending.
    mv = _mavlink_vehicle(height_m=50_000.0)
    serve = _serve_for(mv.link.local_address[1], "--speedup", "5")
    try:
        mv.reset(0.0, 0.0, 0.0)
        mv.follow(WaypointPath(np.array([[0.0, 0.0], [100.0, 0.0]]), 20.0))
        with pytest.raises(VehicleFault, match=r"plan not sent to the autopilot: .*50000") as e:
            mv.advance(0.2)
        assert e.value.kind == "mission_upload" and mv.uploads == 0
    finally:
        mv.close()
        stop_process(serve)


def test_connection_for_agent():
    assert connection_for_agent("mavlink:udpin:127.0.0.1:14550", 0) == "udpin:127.0.0.1:14550"
    assert connection_for_agent("mavlink:udpin:127.0.0.1:14550", 2) == "udpin:127.0.0.1:14552"
    assert connection_for_agent("udpin:127.0.0.1:0", 3) == "udpin:127.0.0.1:0"
    with pytest.raises(ValueError, match="MAVLink connection string"):
        MavlinkVehicle("mavlink:serial:/dev/ttyS0", GEO)


# --- the SSM loop over MAVLink: chapter 4 --------------------------------------------------


def test_chapter4_mission_over_mavlink_matches_the_in_process_dubins_vehicle():
    from ssm.build import make_vehicles
    from ssm.runner import run_mission
    from ssm.scenario import load_scenario
    from ssm.simulation import initial_agents, mission_rngs

    ref, got = [], []
    for seed in (1, 2, 3, 4):
        sc = load_scenario(
            REPO / "examples" / "chapter4_case_study.toml",
            {
                "time.duration": 24.0,
                "agents.vehicle": "dubins",
                "agents.turn_radius": 10.0,
                "seed": seed,
                "output.figures": False,
                "output.trace": False,
            },
        )
        ref.append(run_mission(sc, vehicles=make_vehicles(sc)).summary)
        pos, head = initial_agents(sc, mission_rngs(sc.seed)["agents_init"])
        mv = _mavlink_vehicle()
        serve = _serve_for(
            mv.link.local_address[1],
            "--speedup", "10", "--speed", "20", "--turn-radius", "10",
            "--start", f"{pos[0, 0]},{pos[0, 1]},{math.degrees(head[0])}",
        )  # fmt: skip
        try:
            got.append(run_mission(sc, vehicles=[mv]).summary)
        finally:
            mv.close()
            stop_process(serve)
        assert got[-1]["status"] == "completed", got[-1]["error"]
        assert mv.uploads == got[-1]["replans"]  # every plan went to the autopilot
    a = np.array([s["average_reward"] for s in ref])
    b = np.array([s["average_reward"] for s in got])
    d = b - a
    # paired 95 % interval of the mean difference (t, 3 degrees of freedom)
    half = 3.182 * d.std(ddof=1) / math.sqrt(len(d)) if np.any(d) else 0.0
    assert abs(d.mean()) <= max(half, 0.05 * a.mean()), (a, b)


# --- a lossy link -----------------------------------------------------------------------------


def test_upload_to_serve_through_a_lossy_reordering_relay():
    m = hundred_item_mission(seed=3)
    t = Timeouts(default_s=0.1, item_s=0.03, retries=50, heartbeat_s=10.0)
    with (
        MissionClient(f"udpin:{LOCALHOST}:0", timeouts=t) as client,
        LossyRelay(client.link.local_address[1], drop=0.2, reorder=0.1, seed=11) as relay,
    ):
        serve = start_serve(
            f"udpout:{LOCALHOST}:{relay.vehicle_port}",
            *("--rate", "10", "--item-timeout", "0.03", "--retries", "50"),
        )
        try:
            client.upload(m)
            back = client.download(home_item=True)
        finally:
            summary = stop_process(serve)
    assert _ignoring_current(back) == _as_ardupilot_returns(m)
    assert "uploads=1" in summary
    assert relay.stats["dropped"] > 20 and relay.stats["reordered"] > 5, relay.stats


# --- hostile input ----------------------------------------------------------------------------


def test_100k_random_and_mutated_frames_into_serve(client):
    serve = _serve_for(client.link.local_address[1], "--speedup", "5")
    try:
        client.connect()
        datagrams = fuzz_datagrams(seed=5, n_frames=100_000)
        t0 = time.monotonic()
        for i, d in enumerate(datagrams):
            client.link.write(d)
            # at most one datagram (50 frames) per 3 ms, so that its socket buffer does not
            # overflow and it really parses them all; meanwhile drain its telemetry
            while time.monotonic() < t0 + 0.003 * (i + 1):
                client.link.recv(0.001)
        assert time.monotonic() - t0 < 15.0
        assert serve.poll() is None, "ssm serve died"
        # still a working vehicle: a clean upload and download
        client.timeouts = Timeouts(heartbeat_s=5.0)
        m = hundred_item_mission(seed=9)
        client.upload(m)
        back = client.download(home_item=True)
        assert _ignoring_current(back) == _as_ardupilot_returns(m)
    finally:
        summary = stop_process(serve)
    fields = dict(kv.split("=") for kv in summary.split()[1:])
    assert int(fields["bad"]) > 10_000 and int(fields["messages"]) > 10_000, (
        summary
    )  # the parser saw the garbage and threw it away


def test_100k_random_and_mutated_frames_into_the_client_parser():
    mv = _mavlink_vehicle()
    mv.client.vehicle = VehicleId(1, 1, 0, 1)  # so that its telemetry listener acts on them
    sender = MavLink(f"udpout:{LOCALHOST}:{mv.link.local_address[1]}")
    try:
        got = 0
        t0 = time.monotonic()
        for i, d in enumerate(fuzz_datagrams(seed=6, n_frames=100_000)):
            sender.write(d)
            if i % 10 == 9:
                while mv.link.recv(0.0) is not None:
                    got += 1
        end = time.monotonic() + 1.0
        while time.monotonic() < end and mv.link.recv(0.05) is not None:
            got += 1
        assert time.monotonic() - t0 < 15.0
    finally:
        sender.close()
        mv.close()
    assert got > 10_000 and mv.link.bad_messages > 10_000


def test_with_the_aircrafts_turning_radius_short_legs_are_dropped_before_upload():
    from flight.route_check import short_legs

    mv = _mavlink_vehicle(turn_radius_m=40.0, acceptance_radius_m=20.0)
    serve = _serve_for(mv.link.local_address[1], "--speedup", "5")
    try:
        mv.reset(0.0, 0.0, 0.0)
        zigzag = np.array([[0, 0], [200, 0], [200, 12], [400, 12], [400, 0], [600, 0]], float)
        mv.follow(WaypointPath(zigzag, 20.0))
        mv.advance(0.2)
        sent = mv.client.download(home_item=True)
    finally:
        mv.close()
        stop_process(serve)
    wps = [GEO.to_local(it.x, it.y)[:2] for it in sent.items if it.command == 16][1:]
    flown = np.array([[mv_x, mv_y] for mv_x, mv_y in wps])
    assert len(flown) < len(zigzag) - 1  # some of the 12 m legs went
    assert short_legs(np.vstack([zigzag[:1], flown]), 40.0, 10.0) == []
    assert flown[-1] == pytest.approx(zigzag[-1], abs=0.01)  # the plan's end stays
