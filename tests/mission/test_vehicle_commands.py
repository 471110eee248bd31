"""``ssm upload``, ``ssm download`` and ``ssm diff`` against ``ssm serve`` playing ArduPilot,
fences and rally points over the mission protocol, and the fixed-wing landing sequence."""

from __future__ import annotations

import json
import math
import socket
import time

import numpy as np
import pytest
from mission_testkit import GEO, LOCALHOST, hundred_item_mission, start_serve, stop_process

from mission import firmware as fw
from mission.build import (
    EndAction,
    MissionOptions,
    arena_fence_corners,
    build_fence,
    build_mission,
    build_rally,
)
from mission.protocol import FENCE, RALLY, MissionClient, Timeouts
from mission.qgc_plan import write_plan
from mission.wpl import write_wpl
from ssm.cli import main
from ssm.vehicle import WaypointPath


@pytest.fixture
def served(tmp_path):
    """ssm serve (ArduPilot) listening on TCP; its connection string."""
    with socket.socket() as s:
        s.bind((LOCALHOST, 0))
        port = s.getsockname()[1]
    proc = start_serve(f"tcpin:{LOCALHOST}:{port}",
                       "--origin", f"{GEO.lat},{GEO.lon},{GEO.alt_amsl},{GEO.heading_deg}")
    yield f"tcp:{LOCALHOST}:{port}"
    stop_process(proc)


def test_upload_download_and_diff_a_plan_with_its_fence_and_rally_points(served, tmp_path,
                                                                          capsys):
    m = hundred_item_mission(seed=2)
    fence = [(la, lo) for la, lo, _ in (GEO.to_geodetic(x, y, 0.0) for x, y in
                                        arena_fence_corners(1000.0, 1000.0, 50.0))]
    plan = write_plan(m, tmp_path / "m.plan", fence_polygon=fence,
                      rally_points=[(*GEO.to_geodetic(500.0, 500.0, 0.0)[:2], 80.0)])
    assert main(["upload", str(plan), "--connect", served]) == 0
    out = capsys.readouterr().out
    assert "uploaded 100 mission item(s)" in out and "uploaded 4 fence item(s)" in out
    assert "uploaded 1 rally points item(s)" in out and "holds what the file says" in out
    assert main(["diff", str(plan), "--connect", served]) == 0
    back = tmp_path / "back.plan"
    assert main(["download", "--connect", served, "--out", str(back)]) == 0
    doc = json.loads(back.read_text())
    assert len(doc["mission"]["items"]) == 99  # home is plannedHomePosition
    np.testing.assert_allclose(doc["geoFence"]["polygons"][0]["polygon"], fence, atol=1e-7)
    assert doc["rallyPoints"]["points"][0][2] == 80.0
    # a file that differs: one item moved
    other = hundred_item_mission(seed=3)
    wpl = write_wpl(other, tmp_path / "other.waypoints")
    assert main(["diff", str(wpl), "--connect", served]) == 1
    out = capsys.readouterr().out
    assert "mission item 3: vehicle MAV_CMD 16" in out and "difference(s)" in out


def test_transfer_errors_are_one_line(tmp_path, capsys):
    assert main(["upload", str(tmp_path / "none.plan"), "--connect", "tcp:127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a file" in err
    bad = tmp_path / "bad.plan"
    bad.write_bytes(b"\xff\xfe")
    assert main(["diff", str(bad), "--connect", "tcp:127.0.0.1:9"]) == 2
    assert "not a text file" in capsys.readouterr().err
    assert main(["download", "--connect", "tcp:127.0.0.1:9", "--out", str(tmp_path / "x.txt")]) == 2
    assert "allowed: a .plan or .waypoints file" in capsys.readouterr().err


def test_fence_and_rally_items_follow_each_firmwares_rules():
    fence = build_fence(GEO, arena_fence_corners(500.0, 300.0, 20.0))
    assert [it.param1 for it in fence.items] == [4.0] * 4
    x, y, _ = GEO.to_local(fence.items[2].x, fence.items[2].y)
    assert (x, y) == pytest.approx((520.0, 320.0), abs=0.01)
    for firmware in fw.Firmware:
        assert fw.first_refusal(fence.items, firmware, FENCE) is None
    rally = build_rally(GEO, np.array([[10.0, 20.0]]), 80.5)
    assert fw.first_refusal(rally.items, fw.Firmware.ARDUPILOT, RALLY) is None
    assert fw.stored_rally_item(rally.items[0]).z == 80.0  # int16 metres
    amsl = rally.items[0].__class__(0, 5, 5100, x=rally.items[0].x, y=rally.items[0].y, z=600)
    assert fw.item_result(amsl, fw.Firmware.ARDUPILOT, RALLY) == fw.UNSUPPORTED_FRAME
    with pytest.raises(ValueError, match="leaves no area"):
        arena_fence_corners(100.0, 100.0, -60.0)


def test_the_landing_sequence_approaches_on_the_landing_heading():
    m = build_mission(WaypointPath(np.array([[0.0, 0.0], [500.0, 500.0]]), 20.0), GEO, 80.0,
                      MissionOptions(end=EndAction.LAND, land_heading_deg=90.0,
                                     approach_distance_m=400.0, approach_height_m=30.0,
                                     home_xy=(100.0, 100.0)))  # fmt: skip
    *_, start, far, half, land = m.items
    assert start.command == fw.DO_LAND_START and start.frame == 2  # MAV_FRAME_MISSION
    local = [GEO.to_local(it.x, it.y)[:2] for it in (far, half, land)]
    # landing northwards at home (100, 100): the approach comes up from the south
    assert local[0] == pytest.approx((100.0, -300.0), abs=0.01)
    assert local[1] == pytest.approx((100.0, -100.0), abs=0.01)
    assert local[2] == pytest.approx((100.0, 100.0), abs=0.01)
    assert (far.z, half.z, land.z) == (80.0, 30.0, 0.0)
    assert (start.x_int, start.y_int) == (far.x_int, far.y_int)  # it names where it begins
    for firmware in fw.Firmware:
        assert fw.first_refusal(m.items, firmware) is None
    assert math.isnan(far.param4) and land.param4 == 0.0


def test_the_client_uploads_a_fence_to_serve_and_reads_it_back(served):
    with MissionClient(served, timeouts=Timeouts(heartbeat_s=10.0)) as c:
        fence = build_fence(GEO, arena_fence_corners(400.0, 400.0, 10.0))
        c.upload(fence, mission_type=FENCE)
        assert list(c.download(mission_type=FENCE).items) == [
            fw.stored_fence_item(it) for it in fence.items]
        assert len(c.download(home_item=True)) == 0  # the mission is untouched
        c.clear(mission_type=FENCE)
        assert len(c.download(mission_type=FENCE)) == 0


def test_to_px4_the_files_home_is_not_sent_as_a_waypoint(tmp_path, capsys):
    with socket.socket() as s:
        s.bind((LOCALHOST, 0))
        port = s.getsockname()[1]
    proc = start_serve(f"tcpin:{LOCALHOST}:{port}", "--firmware", "px4")
    try:
        m = hundred_item_mission(seed=6)
        wpl = write_wpl(m, tmp_path / "m.waypoints")  # a WPL always carries a home line
        conn = f"tcp:{LOCALHOST}:{port}"
        assert main(["upload", str(wpl), "--connect", conn]) == 0
        assert "uploaded 99 mission item(s)" in capsys.readouterr().out
        assert main(["diff", str(wpl), "--connect", conn]) == 0
        with MissionClient(conn, timeouts=Timeouts(heartbeat_s=10.0)) as c:
            on_board = c.download(home_item=False)
        assert on_board.items[0].command == m.items[1].command  # the take-off, not home
    finally:
        stop_process(proc)


def test_a_fence_upload_does_not_disturb_a_mission_upload_in_progress(served):
    """ArduPilot keeps one protocol per mission type: a fence's MISSION_COUNT in the middle
    of a mission upload starts a fence upload and leaves the mission's going on."""
    m = build_mission(WaypointPath(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0]]), 15.0),
                      GEO, 80.0)  # fmt: skip
    fence = build_fence(GEO, arena_fence_corners(400.0, 400.0, 10.0))
    with MissionClient(served, timeouts=Timeouts(heartbeat_s=10.0)) as c:
        v = c.connect()
        link, mav = c.link, c.link.mav
        requests = []

        def wait_request(mt):
            end = time.monotonic() + 5
            while time.monotonic() < end:
                msg = link.recv(0.1)
                if (msg is not None and msg.get_type() in ("MISSION_REQUEST", "MISSION_REQUEST_INT")
                        and msg.mission_type == mt):
                    requests.append((mt, msg.seq))
                    return msg.seq
            raise AssertionError(f"no request of type {mt}")

        link.send(mav.mission_count_encode(v.system, v.component, len(m), 0))
        seq = wait_request(0)
        link.send(m.items[seq].encode_int(mav, v.system, v.component, seq, 0, 0))
        link.send(mav.mission_count_encode(v.system, v.component, len(fence), FENCE))
        for k in range(len(fence)):  # the fence goes up whole ...
            seq = wait_request(FENCE)
            assert seq == k
            link.send(fence.items[seq].encode_int(mav, v.system, v.component, seq, 0, FENCE))
        seq = wait_request(0)  # ... and the mission carries on where it was
        assert seq == 1
        while True:
            link.send(m.items[seq].encode_int(mav, v.system, v.component, seq, 0, 0))
            if seq == len(m) - 1:
                break
            seq = wait_request(0)
        time.sleep(0.3)
        assert len(c.download(home_item=True)) == len(m)
        assert len(c.download(mission_type=FENCE)) == len(fence)


def test_a_downloaded_fence_splits_into_its_polygons_by_their_vertex_counts():
    from mission.build import fence_mission
    from mission.vehicle_commands import TransferError, inclusion_polygons

    a = [(47.0, 8.0), (47.0, 8.1), (47.1, 8.1)]
    b = [(46.0, 7.0), (46.0, 7.1), (46.1, 7.1), (46.1, 7.0)]
    fence = fence_mission([a, b])
    got = inclusion_polygons(fence)
    assert [len(p) for p in got] == [3, 4]
    assert got[1][2] == pytest.approx(b[2])
    broken = fence_mission([b])
    broken = broken.__class__(broken.items[:3], home=None, home_item=False)  # 3 of 4 vertices
    with pytest.raises(TransferError, match=r"fence item 0 .* param1 4"):
        inclusion_polygons(broken)
