"""DubinsVehicle (flight.dubins_vehicle): the vehicle protocol, its limits, bad input, and
the r_c -> 0 limit against the thesis's kinematic vehicle (issue 7)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from flight.dubins_vehicle import DubinsVehicle
from ssm.vehicle import KinematicVehicle, Vehicle, WaypointPath

# off the 4 m cell lines, so that a millimetre does not flip a cell
ZIGZAG = np.array([[0, 0], [60, 0], [60, 40], [20, 80], [90, 90], [10, 10]], float)
ZIGZAG += np.array([1.3, 2.1])


def fly_both(points: np.ndarray, r_c: float, speed: float = 20.0, dt: float = 0.2):
    """Positions every dt of a Dubins and a kinematic vehicle flying the same path from its
    first vertex, on the course of its first leg, until the kinematic one arrives."""
    path = WaypointPath(points, speed)
    h0 = math.atan2(*(points[1] - points[0])[::-1])
    dub, kin = DubinsVehicle(speed, r_c), KinematicVehicle(speed)
    for v in (dub, kin):
        v.reset(points[0, 0], points[0, 1], h0)
        v.follow(path)
    # up to where the Dubins vehicle starts its final turn (its acceptance radius, r_c
    # here) into the orbit, while the kinematic one stops at the end
    n = int((path.length - r_c - speed * dt) / speed / dt)
    a = np.array([[(s := dub.advance(dt)).x, s.y] for _ in range(n)])
    b = np.array([[(s := kin.advance(dt)).x, s.y] for _ in range(n)])
    return a, b


def test_it_implements_the_vehicle_protocol_and_keeps_its_speed():
    v = DubinsVehicle(18.0, 5.0)
    assert isinstance(v, Vehicle)
    st = v.reset(10.0, 20.0, 4.0)  # heading wrapped to (-pi, pi]
    assert (st.x, st.y, st.time) == (10.0, 20.0, 0.0)
    assert st.heading == pytest.approx(4.0 - 2 * math.pi)
    v.follow(WaypointPath(np.array([[10.0, 20.0], [80.0, 20.0], [80.0, 90.0]]), 18.0))
    prev = v.state
    for _ in range(50):
        st = v.advance(0.2)
        assert st.speed == 18.0
        # constant speed: a chord of 0.2 s of flight is at most 0.2 V long
        assert math.hypot(st.x - prev.x, st.y - prev.y) <= 18.0 * 0.2 + 1e-9
        prev = st
    assert st.time == pytest.approx(10.0)


def test_on_a_straight_path_it_flies_exactly_like_the_kinematic_vehicle():
    pts = np.array([[5.0, 5.0], [95.0, 50.0]])
    a, b = fly_both(pts, 5.0)
    np.testing.assert_allclose(a, b, atol=1e-9)


@pytest.mark.parametrize("r_c", [0.01, 0.1])
def test_with_a_small_turning_radius_its_track_matches_the_kinematic_vehicle(r_c):
    # r_c -> 0: the only difference left is the 50 Hz guidance loop, whose L1 distance is
    # floored at one step of flight (V / 50 Hz = 0.4 m), so it turns at L1 / K = 0.18 m.
    # Stated bound: within 0.2 m over five corners (measured 0.08 m), and the same 4 m
    # cell (the sensed cell) at every 0.2 s step.
    a, b = fly_both(ZIGZAG, r_c)
    dist = np.hypot(*(a - b).T)
    assert dist.max() < 0.2
    assert np.all(np.floor(a / 4.0) == np.floor(b / 4.0))


def test_with_a_large_turning_radius_it_cuts_corners_but_never_turns_tighter_than_r_c():
    r_c, speed = 10.0, 20.0
    v = DubinsVehicle(speed, r_c, record_track=True)
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(ZIGZAG, speed))
    v.advance(30.0)
    tr = v.track
    assert np.abs(tr.turn_rate).max() <= speed / r_c * (1 + 1e-12)
    # curvature from the track itself: heading change over distance flown, per 50 Hz step
    dh = np.abs(np.angle(np.exp(1j * np.diff(tr.heading))))
    ds = speed * np.diff(tr.time)  # arc length flown (the chord is shorter)
    ok = ds > 1e-6
    assert np.all(dh[ok] / ds[ok] <= 1.0 / r_c * (1 + 1e-6))
    # and the flown track differs from the planned corners by about r_c
    assert np.abs(tr.cross_track_error).max() > 0.5 * r_c


def test_the_track_does_not_depend_on_how_time_is_cut_into_advance_calls():
    path = WaypointPath(ZIGZAG, 20.0)
    ends = []
    for dts in ([0.2] * 100, [2.0] * 10, [0.013] * 1538 + [0.006], [20.0]):
        v = DubinsVehicle(20.0, 5.0)
        v.reset(0.0, 0.0, 0.5)
        v.follow(path)
        for dt in dts:
            st = v.advance(dt)
        ends.append((st.x, st.y, st.heading, st.time))
    for e in ends[1:]:
        assert e == pytest.approx(ends[0], abs=1e-6)


def test_a_bank_limit_tighter_than_r_c_sets_the_effective_radius():
    v = DubinsVehicle(20.0, 5.0, bank_limit=math.radians(30.0))
    expected = 20.0**2 / (9.80665 * math.tan(math.radians(30.0)))
    assert v.effective_turn_radius == pytest.approx(expected)
    assert v.turn_rate_limit == pytest.approx(20.0 / expected)


def test_a_distant_plan_start_is_flown_to_first():
    v = DubinsVehicle(20.0, 2.0, record_track=True)
    v.reset(0.0, 0.0, math.pi / 2)
    v.follow(WaypointPath(np.array([[0.0, 100.0], [100.0, 100.0]]), 20.0))
    assert v.guidance.points[0] == pytest.approx([0.0, 0.0])
    v.advance(4.9)
    assert v.state.y == pytest.approx(98.0, abs=1e-6)  # still on the way to (0, 100)


def test_a_new_plan_replaces_the_old_one_at_once():
    v = DubinsVehicle(20.0, 5.0)
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(np.array([[0.0, 0.0], [200.0, 0.0]]), 20.0))
    v.advance(1.0)
    v.follow(WaypointPath(np.array([[20.0, 0.0], [20.0, -200.0]]), 20.0))
    v.advance(5.0)
    assert v.state.y < -50.0 and abs(v.state.x - 20.0) < 15.0


@pytest.mark.parametrize("speed", [0.0, -3.0, math.nan, math.inf, "fast"])
def test_non_positive_speed_is_refused(speed):
    with pytest.raises(ValueError, match=r"vehicle speed = .* allowed: a finite number > 0 m/s"):
        DubinsVehicle(speed, 5.0)


@pytest.mark.parametrize("r_c", [0.0, -5.0, math.nan])
def test_non_positive_turning_radius_is_refused(r_c):
    with pytest.raises(ValueError, match=r"turn_radius = .* minimum turning radius r_c"):
        DubinsVehicle(20.0, r_c)


def test_non_positive_rate_and_bad_reset_are_refused():
    with pytest.raises(ValueError, match="rate_hz"):
        DubinsVehicle(20.0, 5.0, rate_hz=0.0)
    with pytest.raises(ValueError, match="reset x"):
        DubinsVehicle(20.0, 5.0).reset(math.nan, 0.0, 0.0)
    with pytest.raises(ValueError, match="advance dt"):
        DubinsVehicle(20.0, 5.0).advance(-0.2)


@pytest.mark.parametrize("points", [np.zeros((1, 2)), np.zeros((0, 2)), np.zeros(2)])
def test_a_path_with_fewer_than_two_vertices_is_refused(points):
    v = DubinsVehicle(20.0, 5.0)
    with pytest.raises(ValueError, match="at least two vertices"):
        v.follow(SimpleNamespace(points=points, speed=20.0))
    with pytest.raises(ValueError, match=r"at least two vertices|shape"):
        WaypointPath(points, 20.0)


def test_the_track_recorder_keeps_the_latest_samples_in_fixed_memory():
    v = DubinsVehicle(20.0, 5.0, record_track=True, track_capacity=100)
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(ZIGZAG, 20.0))
    v.advance(4.0)  # 200 guidance updates at 50 Hz (plus any waypoint switches)
    tr = v.track
    assert len(tr) == 100 and tr.dropped >= 100
    assert np.all(np.diff(tr.time) > 0) and tr.time[-1] <= 4.0
    assert tr.positions.shape == (100, 2)


def test_with_roll_dynamics_the_bank_lags_first_order_and_within_its_rate_limit():
    import math

    from flight.guidance import STANDARD_GRAVITY

    V, r, tau = 25.0, 50.0, 0.4
    full = math.atan(V * V / (STANDARD_GRAVITY * r))  # the bank of the tightest turn
    v = DubinsVehicle(V, r, 50.0, roll_time_constant=tau, roll_rate_limit=math.radians(500))
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, -2000.0]]), V))  # hard right
    banks = []
    for _ in range(100):  # 2 s at the guidance rate
        v.advance(0.02)
        banks.append(v.roll)  # + right wing down
    # the demand saturates at the full bank: first order towards it, step by step
    n = round(tau / 0.02)
    assert banks[n - 1] == pytest.approx(full * (1 - math.exp(-1.0)), rel=0.05)
    assert max(banks) <= full + 1e-9
    slow = DubinsVehicle(V, r, 50.0, roll_time_constant=tau, roll_rate_limit=math.radians(30))
    slow.reset(0.0, 0.0, 0.0)
    slow.follow(WaypointPath(np.array([[0.0, 0.0], [1.0, 0.0], [1.0, -2000.0]]), V))
    prev = 0.0
    for _ in range(50):
        slow.advance(0.02)
        assert abs(slow.roll - prev) <= math.radians(30) * 0.02 + 1e-12
        prev = slow.roll


def test_without_roll_dynamics_the_track_is_the_instant_bank_one():
    path = WaypointPath(np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 100.0], [0.0, 100.0]]), 20.0)
    a, b = DubinsVehicle(20.0, 10.0), DubinsVehicle(20.0, 10.0, roll_time_constant=None)
    for v in (a, b):
        v.reset(0.0, 0.0, 0.0)
        v.follow(path)
    for _ in range(100):
        sa, sb = a.advance(0.1), b.advance(0.1)
        assert (sa.x, sa.y, sa.heading) == (sb.x, sb.y, sb.heading)
