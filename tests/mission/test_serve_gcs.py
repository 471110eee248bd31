"""``ssm serve`` as a ground station sees it: the parameter protocol (what QGroundControl
downloads before it shows a vehicle) and the status telemetry, for both firmwares."""

from __future__ import annotations

import time

import pytest
from mission_testkit import LOCALHOST, start_serve, stop_process
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from mission.link import MavLink


@pytest.fixture
def gcs():
    links, procs = [], []

    def start(*extra):
        link = MavLink(f"udpin:{LOCALHOST}:0", 255, 190)
        links.append(link)
        procs.append(start_serve(f"udpout:{LOCALHOST}:{link.local_address[1]}", *extra))
        return link

    yield start
    for p in procs:
        stop_process(p)
    for link in links:
        link.close()


def collect(link, kinds, seconds):
    out: dict[str, list] = {k: [] for k in kinds}
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        msg = link.recv(0.05)
        if msg is not None and msg.get_type() in out:
            out[msg.get_type()].append(msg)
    return out


def clock_rate(link, seconds: float = 1.5) -> float:
    """Simulated seconds per wall second, from GLOBAL_POSITION_INT's time_boot_ms."""
    first = last = None
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        msg = link.recv(0.05)
        if msg is not None and msg.get_type() == "GLOBAL_POSITION_INT":
            last = (time.monotonic(), msg.time_boot_ms / 1000.0)
            first = first or last
    return (last[1] - first[1]) / (last[0] - first[0])


def test_parameters_can_be_listed_read_and_set_where_they_mean_something(gcs):
    link = gcs("--speed", "20", "--turn-radius", "40.8")
    collect(link, ["HEARTBEAT"], 1.2)  # it knows us now
    m = link.mav
    link.send(m.param_request_list_encode(1, 1))
    got = collect(link, ["PARAM_VALUE"], 1.0)["PARAM_VALUE"]
    names = {p.param_id: p for p in got}
    assert set(names) == {"SYSID_THISMAV", "TRIM_ARSPD_CM", "LIM_ROLL_CD", "WP_LOITER_RAD",
                          "SIM_SPEEDUP"}
    assert {p.param_count for p in got} == {5} and sorted(p.param_index for p in got) == [0, 1,
                                                                                          2, 3, 4]
    assert names["TRIM_ARSPD_CM"].param_value == pytest.approx(2000.0)
    assert names["LIM_ROLL_CD"].param_value == pytest.approx(4500.0, abs=5.0)  # 45 deg at r 40.8
    link.send(m.param_request_read_encode(1, 1, b"SIM_SPEEDUP", -1))
    assert collect(link, ["PARAM_VALUE"], 0.5)["PARAM_VALUE"][0].param_value == 1.0
    # a writable one changes the simulation: its clock runs 5 times as fast
    assert 0.7 < clock_rate(link) < 1.3
    link.send(m.param_set_encode(1, 1, b"SIM_SPEEDUP", 5.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    echo = collect(link, ["PARAM_VALUE"], 0.5)["PARAM_VALUE"]
    assert echo and echo[0].param_id == "SIM_SPEEDUP" and echo[0].param_value == 5.0
    assert 3.5 < clock_rate(link) < 6.5
    # ... and its clock goes on from where it was, it does not jump (nor run back when slowed)
    before = collect(link, ["GLOBAL_POSITION_INT"], 0.3)["GLOBAL_POSITION_INT"][-1].time_boot_ms
    link.send(m.param_set_encode(1, 1, b"SIM_SPEEDUP", 1.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    after = [g.time_boot_ms for g in collect(link, ["GLOBAL_POSITION_INT"], 0.5)[
        "GLOBAL_POSITION_INT"]]
    assert before <= after[0] <= before + 1000 and after == sorted(after)
    # a read-only one is refused as ArduPilot refuses it; an unknown one gets no answer
    link.send(m.param_set_encode(1, 1, b"TRIM_ARSPD_CM", 900.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    got = collect(link, ["PARAM_VALUE", "STATUSTEXT"], 0.5)
    assert got["PARAM_VALUE"][0].param_value == pytest.approx(2000.0)
    assert any("Param write denied" in s.text for s in got["STATUSTEXT"])
    link.send(m.param_set_encode(1, 1, b"NO_SUCH_PARAM", 1.0, mavlink2.MAV_PARAM_TYPE_REAL32))
    assert collect(link, ["PARAM_VALUE"], 0.5)["PARAM_VALUE"] == []


def test_status_telemetry_a_ground_station_expects(gcs):
    link = gcs("--origin", "47.397742,8.545594,488", "--start", "100,50,0")
    got = collect(link, ["SYS_STATUS", "GPS_RAW_INT", "HOME_POSITION", "HEARTBEAT"], 2.5)
    assert got["HEARTBEAT"][0].autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
    s = got["SYS_STATUS"][-1]
    assert s.onboard_control_sensors_health == s.onboard_control_sensors_present
    assert s.onboard_control_sensors_present & mavlink2.MAV_SYS_STATUS_SENSOR_GPS
    g = got["GPS_RAW_INT"][-1]
    assert g.fix_type == mavlink2.GPS_FIX_TYPE_3D_FIX and g.satellites_visible >= 6
    h = got["HOME_POSITION"][-1]
    from flight.geo import GeoReference

    lat, lon, alt = GeoReference(47.397742, 8.545594, 488.0).to_geodetic(100.0, 50.0, 0.0)
    assert (h.latitude, h.longitude, h.altitude) == (round(lat * 1e7), round(lon * 1e7),
                                                      round(alt * 1000))


def test_as_px4_the_parameters_have_px4_names(gcs):
    link = gcs("--firmware", "px4")
    collect(link, ["HEARTBEAT"], 1.2)
    link.send(link.mav.param_request_list_encode(1, 1))
    got = collect(link, ["PARAM_VALUE"], 1.0)["PARAM_VALUE"]
    assert {p.param_id for p in got} == {"MAV_SYS_ID", "FW_AIRSPD_TRIM", "FW_R_LIM",
                                         "NAV_LOITER_RAD", "SIM_SPEEDUP"}
