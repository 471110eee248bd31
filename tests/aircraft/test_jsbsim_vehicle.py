"""Closed loop in full nonlinear JSBSim: course step, altitude step, square waypoint
pattern for each model, the frames, and faults reported as VehicleFault."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from aircraft.jsbsim_vehicle import JSBSimVehicle
from aircraft.models import get_spec
from aircraft.trim import TrimError
from flight.guidance import L1Guidance
from ssm.vehicle import Vehicle, VehicleFault, WaypointPath
from tests.aircraft._patterns import fly_square, square_cross_track

ALT = {"aerosonde": 100.0, "skywalker_x8": 100.0, "c172p": 1000.0}
# Stated closed-loop requirements (docs/aircraft.md), per aircraft: 90-degree course step
# settles to +-5 deg within COURSE_SETTLE s with at most COURSE_OVERSHOOT deg past 90
# (L1 captures the new track through the turn's start, so some overshoot is inherent);
# 20 m altitude step settles to +-1 m within 25 s, overshoot < 6 m (30 %).
COURSE_SETTLE = {"aerosonde": 25.0, "skywalker_x8": 20.0, "c172p": 75.0}
COURSE_OVERSHOOT = {"aerosonde": 30.0, "skywalker_x8": 45.0, "c172p": 30.0}


@pytest.fixture(scope="module", params=list(ALT))
def vehicle(request: pytest.FixtureRequest) -> JSBSimVehicle:
    name = request.param
    return JSBSimVehicle(name, get_spec(name).cruise_speed, ALT[name], record=True)


def _settle_time(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    out = np.where(np.abs(err) > tol)[0]
    return 0.0 if out.size == 0 else float(t[min(out[-1] + 1, t.size - 1)])


def test_is_a_vehicle_and_reset_places_it(vehicle: JSBSimVehicle) -> None:
    assert isinstance(vehicle, Vehicle)
    st = vehicle.reset(150.0, -40.0, math.radians(120.0))
    assert (st.x, st.y) == pytest.approx((150.0, -40.0), abs=1e-3)
    assert st.heading == pytest.approx(math.radians(120.0), abs=1e-3)
    assert st.speed == pytest.approx(vehicle.speed, rel=1e-3)
    # JSBSim's compass heading is clockwise from north: course 120 deg CCW from east
    assert vehicle.fdm["attitude/psi-deg"] == pytest.approx(330.0, abs=0.05)
    # straight, level, unpowered-by-guidance flight for 10 s: along the course at speed
    st = vehicle.advance(10.0)
    d = vehicle.speed * 10.0
    assert st.time == 10.0
    assert st.x == pytest.approx(150.0 + d * math.cos(math.radians(120)), abs=0.01 * d)
    assert st.y == pytest.approx(-40.0 + d * math.sin(math.radians(120)), abs=0.01 * d)
    assert vehicle.height == pytest.approx(vehicle.altitude, abs=1.0)


def test_local_frame_matches_exact_geodetic_transform(vehicle: JSBSimVehicle) -> None:
    vehicle.reset(0.0, 0.0, math.radians(30.0))
    vehicle.advance(20.0)
    arr = vehicle.log_array()
    st = vehicle.state
    # the loop's tangent-plane position vs the exact transform (flight.geo, pymap3d)
    assert arr[-1, 1] == pytest.approx(st.x, abs=0.5)
    assert arr[-1, 2] == pytest.approx(st.y, abs=0.5)


def test_course_step_90_degrees(vehicle: JSBSimVehicle) -> None:
    name = vehicle.model
    vehicle.reset(0.0, 0.0, 0.0)  # flying east
    vehicle.follow(WaypointPath(np.array([[0.0, 0.0], [0.0, 100 * vehicle.min_turn_radius]]), vehicle.speed))
    vehicle.advance(COURSE_SETTLE[name] + 20.0)
    a = vehicle.log_array()
    course = np.degrees(a[:, 8])
    err = course - 90.0
    assert _settle_time(a[:, 0], err, 5.0) < COURSE_SETTLE[name]
    assert course.max() - 90.0 < COURSE_OVERSHOOT[name]
    assert abs(a[-1, 9]) < 0.05 * vehicle.min_turn_radius  # on the new track
    # the bank limit holds: at most 2 deg past it (issue 44; it was 3-11 deg)
    assert np.degrees(np.abs(a[:, 5]).max() - vehicle.spec.bank_limit) <= 2.0
    # height held within 5 m through the turn, airspeed within 10 %
    assert np.abs(a[:, 3] - vehicle.altitude).max() < 5.0
    assert np.abs(a[:, 4] / vehicle.speed - 1).max() < 0.1


def test_altitude_step_20_m(vehicle: JSBSimVehicle) -> None:
    vehicle.reset(0.0, 0.0, 0.0)
    vehicle.altitude_command = vehicle.altitude + 20.0
    try:
        vehicle.advance(40.0)
    finally:
        vehicle.altitude_command = vehicle.altitude
    a = vehicle.log_array()
    dh = a[:, 3] - vehicle.altitude
    assert _settle_time(a[:, 0], dh - 20.0, 1.0) < 25.0
    assert dh.max() - 20.0 < 6.0
    spec = get_spec(vehicle.model)
    assert a[:, 4].min() > 1.2 * spec.stall_speed  # the climb never nears the stall
    # the energy controller pays for the climb with thrust: the airspeed stays within 5 %
    # (issue 44; by throttle alone it lost 13-15 %)
    assert np.abs(a[:, 4] / vehicle.speed - 1.0).max() <= 0.05


def test_square_pattern_cross_track(vehicle: JSBSimVehicle) -> None:
    r = vehicle.min_turn_radius
    side = 10.0 * r
    a, square = fly_square(vehicle)
    t = a[:, 0]
    d, mid = square_cross_track(a, square)
    # stated bound: RMS cross-track over the whole pattern, corners included (no turn
    # tighter than r_min can stay on a square), below 0.25 r_min; the same over the
    # middle half of each side (where the corner's overshoot is being taken out) 0.2 r_min
    assert np.sqrt(np.mean(d**2)) < 0.25 * r
    assert mid.sum() > 100
    assert np.sqrt(np.mean(d[mid] ** 2)) < 0.2 * r
    assert np.abs(a[:, 3] - vehicle.altitude).max() < 8.0
    # the log holds the state at the start of each 120 Hz step
    assert t[-1] == pytest.approx(4.2 * side / vehicle.speed, abs=2.0 / vehicle.rate_hz)


def test_advance_slicing_does_not_change_the_flight() -> None:
    a = JSBSimVehicle("skywalker_x8", 18.0, 100.0)
    b = JSBSimVehicle("skywalker_x8", 18.0, 100.0)
    path = WaypointPath(np.array([[0.0, 0.0], [300.0, 200.0], [0.0, 400.0]]), 18.0)
    for v in (a, b):
        v.reset(0.0, 0.0, 0.0)
        v.follow(path)
    a.advance(30.0)
    # slices of odd numbers of 120 Hz steps: the 60 Hz guidance keeps its own phase
    t = 0.0
    for k in range(1, 1000):
        t = min(30.0, t + (7 if k % 2 else 3) / 120.0)
        b.advance(t - b.state.time)
        if t >= 30.0:
            break
    assert (b.state.x, b.state.y) == pytest.approx((a.state.x, a.state.y), abs=1e-6)
    assert b.state.time == pytest.approx(30.0)


def test_the_guidance_runs_at_60_hz_and_its_bank_is_held_between() -> None:
    """ArduPlane runs L1 in its 50 Hz loop; here every second 120 Hz step (GUIDANCE_HZ)."""
    v = JSBSimVehicle("skywalker_x8", 18.0, 100.0)
    calls = []

    class Counting:
        def __init__(self, inner):
            self.inner = inner

        def command(self, position, velocity):
            calls.append(position)
            return self.inner.command(position, velocity)

    v.follow(WaypointPath(np.array([[0.0, 0.0], [300.0, 200.0]]), 18.0))
    v.hold(Counting(v.guidance))
    v.record = True
    v.advance(2.0)
    assert v.guidance_every == 2 and len(calls) == 120
    bank_c = v.log_array()[:, 7]
    assert np.all(bank_c[1::2] == bank_c[0::2])  # held over each pair of steps


def test_impossible_speed_is_a_clear_trim_error() -> None:
    with pytest.raises(TrimError, match=r"aerosonde cannot trim in level flight at 8 m/s.*stall") as e:
        JSBSimVehicle("aerosonde", 8.0, 100.0)
    assert isinstance(e.value, VehicleFault) and e.value.kind == "trim_failed"
    with pytest.raises(ValueError, match="unknown aircraft model 'zeppelin'; available: aerosonde"):
        JSBSimVehicle("zeppelin", 20.0)


def test_faults_stall_ground_bank_nan() -> None:
    v = JSBSimVehicle("aerosonde", 25.0, 100.0)
    # stall protection: a third of the stall speed and a 200 m climb demanded, pitch
    # allowed up to 40 deg: the speed command is held at the protected minimum and the
    # elevator flies the speed, so the climb waits for the thrust and nothing stalls
    v.reset(0.0, 0.0, 0.0)
    gains = v.autopilot.g
    v.speed_command = 5.0
    v.autopilot.use_schedule(None)  # fly the changed gains below, not the schedule's
    v.autopilot.g = replace(gains, theta_limit=math.radians(40))
    v.altitude_command = v.altitude + 200.0
    v.record = True
    v.advance(120.0)
    a = v.log_array()
    assert a[:, 4].min() > 0.97 * gains.speed_min > 1.1 * v.spec.stall_speed
    assert a[-1, 3] > v.altitude + 100.0  # it climbs, on the thrust it has
    v.record = False
    # stall: the same with the protection off (speed band down to 1 m/s)
    v.reset(0.0, 0.0, 0.0)
    v.autopilot.g = replace(gains, theta_limit=math.radians(40), speed_min=1.0)
    with pytest.raises(VehicleFault, match="stall: angle of attack") as e:
        v.advance(120.0)
    assert e.value.kind == "stall"
    v.autopilot.g = gains
    v.speed_command = v.speed
    # ground contact: an altitude command below the ground
    v.reset(0.0, 0.0, 0.0)
    v.altitude_command = -100.0
    with pytest.raises(VehicleFault, match="ground contact") as e:
        v.advance(120.0)
    assert e.value.kind == "ground_contact"
    v.altitude_command = v.altitude
    # bank limit: guidance and autopilot allowed to bank 85 deg on a tight turn
    v.reset(0.0, 0.0, 0.0)
    v.autopilot.g = replace(v.autopilot.g, bank_limit=math.radians(85))
    v.guidance = L1Guidance(replace(v.params, bank_limit=math.radians(85), period=3.0))
    v.follow(WaypointPath(np.array([[0.0, 0.0], [0.0, -10.0], [-5000.0, -10.0]]), 25.0))
    with pytest.raises(VehicleFault) as e:
        v.advance(60.0)
    assert e.value.kind in ("bank_limit", "load_factor")
    # NaN: a non-finite wind poisons the state
    v2 = JSBSimVehicle("skywalker_x8", 18.0, 100.0)
    v2.fdm["atmosphere/wind-north-fps"] = float("nan")
    with pytest.raises(VehicleFault, match="NaN") as e:
        v2.advance(1.0)
    assert e.value.kind == "nan_state"


def test_several_aircraft_in_one_process_are_independent() -> None:
    a = JSBSimVehicle("aerosonde", 25.0, 100.0)
    b = JSBSimVehicle("aerosonde", 25.0, 100.0)
    a.reset(0.0, 0.0, 0.0)
    b.reset(1000.0, 0.0, math.pi)
    a.advance(5.0)
    b.advance(5.0)
    assert a.state.x == pytest.approx(125.0, abs=2.0)
    assert b.state.x == pytest.approx(875.0, abs=2.0)
    assert a.design is b.design  # designed once, shared
