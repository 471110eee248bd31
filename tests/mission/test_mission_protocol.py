"""Mission protocol client against MAVSDK's vehicle side, our vehicle side and bad vehicles."""

from __future__ import annotations

import time

import numpy as np
import pytest
from mission_testkit import (
    GEO,
    LOCALHOST,
    ScriptedVehicle,
    hundred_item_mission,
    start_vehicle,
    stop_process,
)

from mission.build import MissionOptions, build_mission
from mission.items import MAV_FRAME_MISSION, Mission, MissionItem
from mission.link import parse_connection
from mission.protocol import (
    MissionClient,
    MissionError,
    MissionProtocolError,
    MissionRejected,
    MissionTimeout,
    Timeouts,
    result_name,
    validate_for_upload,
)
from ssm.vehicle import WaypointPath


def small_mission(n_points: int = 5, set_speed: bool = True) -> Mission:
    pts = np.column_stack([np.linspace(0, 800, n_points), np.linspace(0, 300, n_points)])
    return build_mission(WaypointPath(pts, 14.0), GEO, 90.0, MissionOptions(set_speed=set_speed))


def _same(a, b) -> bool:
    """Equal as the message carries them: ints exactly, floats at float32, NaN == NaN."""
    if isinstance(a, float) or isinstance(b, float):
        a32, b32 = np.float32(a), np.float32(b)
        return bool(a32 == b32 or (np.isnan(a32) and np.isnan(b32)))
    return a == b


# --- against MAVSDK (independent vehicle-side implementation) ---------------------------------


def test_upload_and_download_100_items_against_mavsdk(client, mavsdk_vehicle):
    m = hundred_item_mission()
    vid = client.connect()
    assert (vid.system, vid.component) == (1, 1)  # from MAVSDK's HEARTBEAT source
    client.upload(m)
    state = mavsdk_vehicle.wait_for(lambda s: s["uploads"])
    stored = state["uploads"][-1]
    assert len(stored) == 100
    for ours, theirs in zip(m.items, stored, strict=True):
        wire = ours.wire_fields()
        for name, value in wire.items():
            assert _same(value, theirs[name]), (ours.seq, name, value, theirs[name])
        assert theirs["mission_type"] == 0

    back = client.download(home_item=True)
    assert back == m


def test_set_current_and_clear_against_mavsdk(client, mavsdk_vehicle):
    client.upload(small_mission())
    client.set_current(3)
    st = mavsdk_vehicle.wait_for(lambda s: {"kind": "current", "seq": 3} in s["events"])
    assert {"kind": "current", "seq": 3} in st["events"]
    client.clear()
    st = mavsdk_vehicle.wait_for(lambda s: any(e["kind"] == "clear" for e in s["events"]))
    assert any(e["kind"] == "clear" for e in st["events"])
    assert len(client.download()) == 0


def test_set_current_beyond_the_mission_is_refused_by_mavsdk(client, mavsdk_vehicle):
    client.upload(small_mission())
    client.timeouts = Timeouts(default_s=0.3, retries=1)
    with pytest.raises(MissionError, match="refused MISSION_SET_CURRENT 500"):
        client.set_current(500)


# --- against our vehicle side -----------------------------------------------------------------


def test_legacy_requests_and_home_as_item_zero(client, vehicle_side):
    home = (47.3980000, 8.5460000, 490.5)
    vehicle_side("--legacy-requests", "--home", ",".join(map(str, home)))
    m = hundred_item_mission()
    client.upload(m)  # answers MISSION_REQUEST with MISSION_ITEM_INT
    back = client.download(home_item=True)
    assert back.home == pytest.approx(home, abs=1e-6)  # the vehicle's home, ArduPilot style
    assert back.items[0].frame == 0 and back.body == m.body


def test_set_current_clear_and_empty_upload(client, vehicle_side):
    vehicle_side()
    m = small_mission()
    client.upload(m)
    client.set_current(2)
    with pytest.raises(MissionError, match=r"refused MISSION_SET_CURRENT 99: .*invalid"):
        client.set_current(99)
    client.clear()
    assert len(client.download()) == 0
    client.upload(m)
    client.upload(Mission(()))  # an empty upload clears too (spec)
    assert len(client.download()) == 0


def test_tcp_link():
    proc = start_vehicle(f"tcpin:{LOCALHOST}:0")
    try:
        with MissionClient(
            f"tcp:{LOCALHOST}:{proc.ready_port}", timeouts=Timeouts(heartbeat_s=10)
        ) as c:
            m = small_mission()
            c.upload(m)
            assert c.download(home_item=True) == m
    finally:
        stop_process(proc)


def test_a_tcp_server_outlives_a_client_that_leaves_while_it_sends():
    """The race CI met: the client closes, the server sends before reading the EOF; the
    second send is a broken pipe. The server must wait for the next client, not die."""
    import socket

    from mission.link import MavLink

    with MavLink(f"tcpin:{LOCALHOST}:0", 1, 1) as server:
        port = server.local_address[1]
        first = socket.create_connection((LOCALHOST, port))
        server.recv(0.2)  # accepts it
        first.close()
        time.sleep(0.1)
        beat = server.mav.heartbeat_encode(1, 3, 0, 0, 0)
        for _ in range(5):
            server.send(beat)  # no BrokenPipeError
        with MavLink(f"tcp:{LOCALHOST}:{port}") as client:
            server.recv(0.2)  # accepts the second client
            server.send(beat)
            msg = client.recv(2.0)
            assert msg is not None and msg.get_type() == "HEARTBEAT"


def test_a_tcp_client_is_told_when_the_server_is_gone():
    import socket

    from mission.link import MavLink

    with socket.socket() as listener:
        listener.bind((LOCALHOST, 0))
        listener.listen(1)
        with MavLink(f"tcp:{LOCALHOST}:{listener.getsockname()[1]}") as client:
            conn, _ = listener.accept()
            conn.close()
            time.sleep(0.1)
            beat = client.mav.heartbeat_encode(6, 8, 0, 0, 0)
            with pytest.raises(ConnectionError, match="closed the connection"):
                for _ in range(5):
                    client.send(beat)


# --- vehicles that say no ---------------------------------------------------------------------


def test_too_many_items_is_a_named_rejection(client, vehicle_side):
    vehicle_side("--max-items", "10")
    with pytest.raises(MissionRejected, match="MAV_MISSION_NO_SPACE") as e:
        client.upload(hundred_item_mission())
    assert e.value.name == "MAV_MISSION_NO_SPACE" and e.value.result == 4
    assert "\n" not in str(e.value)


def test_rejected_item_keeps_the_old_mission(client, vehicle_side):
    vehicle_side("--reject-command", "178:MAV_MISSION_UNSUPPORTED")
    old = small_mission(set_speed=False)
    client.upload(old)
    with pytest.raises(MissionRejected, match=r"MAV_MISSION_UNSUPPORTED \(after 3 of \d+ items"):
        client.upload(small_mission(set_speed=True))  # item 2 is DO_CHANGE_SPEED
    assert client.download(home_item=True) == old


def test_acceptance_before_all_items_is_not_success(client):
    def ack_early(link, msg):
        if msg.get_type() == "MISSION_COUNT":
            link.send(link.mav.mission_request_int_encode(255, 190, 0, 0))
        elif msg.get_type() == "MISSION_ITEM_INT":
            if msg.seq < 2:
                link.send(link.mav.mission_request_int_encode(255, 190, msg.seq + 1, 0))
            else:
                link.send(link.mav.mission_ack_encode(255, 190, 0, 0))

    m = small_mission()
    with (
        ScriptedVehicle(client.link.local_address[1], ack_early),
        pytest.raises(MissionProtocolError, match=f"after 3 of {len(m)} items were sent"),
    ):
        client.upload(m)


# --- nobody there / nobody answering -----------------------------------------------------------


def test_no_vehicle_fails_within_the_heartbeat_timeout():
    with MissionClient(f"udpin:{LOCALHOST}:0", timeouts=Timeouts(heartbeat_s=1.0)) as c:
        t0 = time.monotonic()
        with pytest.raises(
            MissionTimeout, match=r"no HEARTBEAT from a vehicle on udpin:127.0.0.1:0 within 1 s"
        ):
            c.upload(small_mission())
        assert 0.9 < time.monotonic() - t0 < 1.6


def test_vehicle_ignoring_the_mission_fails_in_bounded_time(client):
    t = Timeouts(default_s=0.2, retries=2, heartbeat_s=5.0, attempts=1)
    client.timeouts = t
    with ScriptedVehicle(client.link.local_address[1]) as mute:
        client.connect()
        t0 = time.monotonic()
        m = small_mission()
        pattern = rf"vehicle 1/1 requested no item after MISSION_COUNT \({len(m)} items\) was sent 3 times"
        with pytest.raises(MissionTimeout, match=pattern):
            client.upload(m)
        assert time.monotonic() - t0 < (t.retries + 1) * t.default_s + 0.3
    assert mute.received.count("MISSION_COUNT") == 3  # sent once, retried twice


def test_a_failed_transfer_is_started_again_with_backoff_within_the_budget(client):
    t = Timeouts(default_s=0.2, retries=2, heartbeat_s=5.0, attempts=3, backoff_s=0.1)
    client.timeouts = t
    with ScriptedVehicle(client.link.local_address[1]) as mute:
        client.connect()
        t0 = time.monotonic()
        with pytest.raises(MissionTimeout, match=r"was sent 3 times \(upload attempt 3 of 3\)"):
            client.upload(small_mission())
        took = time.monotonic() - t0
    assert mute.received.count("MISSION_COUNT") == 9  # three transfers of three tries
    # three transfers of (retries + 1) timeouts, and backoffs of 0.1 and 0.2 s between them
    assert 3 * 0.6 + 0.3 - 0.05 < took < 3 * 0.6 + 0.3 + 0.5
    with ScriptedVehicle(client.link.local_address[1]):
        client.timeouts = Timeouts(default_s=0.2, retries=2, attempts=50, budget_s=1.0)
        t0 = time.monotonic()
        with pytest.raises(MissionTimeout):
            client.upload(small_mission())
        assert time.monotonic() - t0 < 1.0 + 0.6 + 0.3  # no new transfer after the budget


# --- local checks: connection strings and mission validation ---------------------------------


@pytest.mark.parametrize(
    "text",
    [
        "udpin:127.0.0.1",
        "serial:/dev/ttyUSB0:57600",
        "udpin:127.0.0.1:70000",
        "udpout:127.0.0.1:0",
        "udpin://127.0.0.1:14550",
        "",
        "tcp:local host:5760",
    ],
)
def test_malformed_connection_strings(text):
    with pytest.raises(ValueError, match="MAVLink connection string") as e:
        MissionClient(text)
    msg = str(e.value)
    assert "\n" not in msg and repr(text) in msg
    if "port" not in msg:
        assert "udpin:HOST:PORT" in msg and "tcp:HOST:PORT" in msg


def test_connection_string_forms():
    assert str(parse_connection("udp:127.0.0.1:14550")) == "udpin:127.0.0.1:14550"
    assert parse_connection("tcp:localhost:5760").kind == "tcp"
    assert parse_connection("udpin:127.0.0.1:0").port == 0


def test_missions_are_validated_before_anything_is_sent():
    with MissionClient(f"udpin:{LOCALHOST}:0", timeouts=Timeouts(heartbeat_s=5.0)) as c:
        t0 = time.monotonic()
        with pytest.raises(ValueError, match="mission has 100 items; at most 50 can be uploaded"):
            c.upload(hundred_item_mission(), max_items=50)
        bad_frame = Mission((MissionItem(0, MAV_FRAME_MISSION, 16, x=0, y=0, z=50),))
        with pytest.raises(ValueError, match=r"item 0 \(MAV_CMD 16\) needs a global frame"):
            c.upload(bad_frame)
        too_high = Mission((MissionItem(0, 6, 16, x=47.0, y=8.0, z=50000.0),))
        with pytest.raises(ValueError, match=r"altitude z=50000 m is outside \[-1000, 12000\]"):
            c.upload(too_high)
        with pytest.raises(ValueError, match=r"needs a mission\.items\.Mission"):
            validate_for_upload([1, 2])  # type: ignore[arg-type]
        assert time.monotonic() - t0 < 0.5  # no waiting for a vehicle


def test_result_names():
    assert result_name(4) == "MAV_MISSION_NO_SPACE"
    assert result_name(15) == "MAV_MISSION_OPERATION_CANCELLED"
    assert result_name(99) == "MAV_MISSION_RESULT_99"
