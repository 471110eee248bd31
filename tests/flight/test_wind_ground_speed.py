"""Turns in a steady wind measured over the ground (issue 44 item 3, D78): the ground speed
along a course, the largest one a turn sweeps, the widest ground radius of a turn, the
acceptance radius each waypoint gets, and what it buys a Dubins vehicle on a square."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from flight.dubins_vehicle import DubinsVehicle
from flight.guidance import L1Guidance, L1Params, ground_speed, turn_ground_speed
from ssm.vehicle import WaypointPath, ground_turn_radius
from tests.flight._polyline import distance_to_polyline

V = 20.0
WINDS = [(8.0, 0.0), (0.0, -8.0), (-5.0, 6.0), (3.0, 3.0)]


def _numeric_ground_velocity(course: float, wind) -> np.ndarray:
    """The ground velocity along ``course`` found by searching the air heading (no
    formula): among 200 001 headings, the one whose ground velocity points along it."""
    psi = np.linspace(-math.pi, math.pi, 200_001)
    gx, gy = V * np.cos(psi) + wind[0], V * np.sin(psi) + wind[1]
    across = -np.sin(course) * gx + np.cos(course) * gy
    along = np.cos(course) * gx + np.sin(course) * gy
    k = int(np.argmin(np.where(along > 0, np.abs(across), np.inf)))
    return np.array([gx[k], gy[k]])


@pytest.mark.parametrize("wind", WINDS)
def test_ground_speed_along_a_course_matches_a_search_over_headings(wind) -> None:
    for course in np.linspace(-math.pi, math.pi, 13):
        expected = float(np.hypot(*_numeric_ground_velocity(course, wind)))
        assert ground_speed(course, V, wind) == pytest.approx(expected, abs=2e-3)
    assert ground_speed(0.3, V, (0.0, 0.0)) == V


@pytest.mark.parametrize("wind", WINDS)
def test_a_turns_largest_ground_speed_is_the_largest_over_its_courses(wind) -> None:
    rng = np.random.default_rng(4)
    for _ in range(40):
        a, turn = rng.uniform(-math.pi, math.pi), rng.uniform(-0.95 * math.pi, 0.95 * math.pi)
        swept = a + np.linspace(0.0, turn, 2001)
        dense = max(ground_speed(float(c), V, wind) for c in swept)
        assert turn_ground_speed(a, a + turn, V, wind) == pytest.approx(dense, abs=1e-3)


@pytest.mark.parametrize("w", [0.0, 2.0, 6.0, 12.0])
def test_the_widest_ground_radius_of_a_turn_is_downwind(w) -> None:
    """A constant-rate turn of radius r through the air, carried by the wind: the ground
    track's radius of curvature, from finite differences, peaks at r (1 + W / V)^2."""
    r = 50.0
    t = np.linspace(0.0, 2 * math.pi * r / V, 400_001)
    psi = V / r * t
    vx, vy = V * np.cos(psi) + w, V * np.sin(psi)
    ax, ay = np.gradient(vx, t), np.gradient(vy, t)
    radius = np.hypot(vx, vy) ** 3 / np.abs(vx * ay - vy * ax)
    assert ground_turn_radius(r, V, (w, 0.0)) == pytest.approx(radius.max(), rel=1e-6)
    assert ground_turn_radius(r, V, (0.0, w)) == ground_turn_radius(r, V, (w, 0.0))


def test_each_waypoint_gets_the_acceptance_radius_of_its_turn_over_the_ground() -> None:
    sq = np.array([[0, 0], [600, 0], [600, 600], [0, 600], [0, 0]], float)
    still = L1Guidance(L1Params(acceptance_radius=40.0))
    still.set_path(sq)
    assert [leg[7] for leg in still._legs] == [40.0] * 4  # exactly, in still air
    windy = L1Guidance(L1Params(acceptance_radius=40.0, airspeed=V, wind=(8.0, 0.0)))
    windy.set_path(sq)
    # east -> north starts downwind (V + W: the corner's radius 40 (28 / 20)^2); north ->
    # west and west -> south sweep no downwind course: their faster end is the crosswind
    # leg's sqrt(V^2 - W^2); the last leg (south, crosswind) is flown along
    side = math.sqrt(V**2 - 8.0**2)
    expected = [40.0 * ((V + 8.0) / V) ** 2] + [40.0 * (side / V) ** 2] * 3
    assert [leg[7] for leg in windy._legs] == pytest.approx(expected)
    with pytest.raises(ValueError, match=r"wind = \(25.0, 0.0\) \(25 m/s\) is not allowed"):
        L1Params(acceptance_radius=40.0, airspeed=V, wind=(25.0, 0.0))
    with pytest.raises(ValueError, match="airspeed \\(with a wind\\) = None is not allowed"):
        L1Params(wind=(3.0, 0.0))


@pytest.mark.parametrize("wind", [(8.0, 0.0), (0.0, 8.0), (5.66, 5.66)])
def test_ground_speed_acceptance_keeps_a_square_closer_in_wind(wind) -> None:
    """A Dubins vehicle (20 m/s, r 40 m) on a 600 m square in a 0.4 V wind: turning at the
    turn's radius over the ground keeps the RMS distance to the square under 0.15 r and
    below the still-air acceptance's by a third (measured 4.4-4.9 m against 7.2-7.6 m)."""
    r, side = 40.0, 600.0
    sq = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0], [side, 0],
                   [side, side]], float)
    rms = {}
    for aware in (True, False):
        v = DubinsVehicle(V, r, wind=wind, bank_limit=math.radians(45))
        if not aware:
            v.params = replace(v.params, wind=(0.0, 0.0))
            v.guidance = L1Guidance(v.params)
        v.reset(0.0, 0.0, 0.0)
        v.follow(WaypointPath(sq, V))
        xy = np.array([(s.x, s.y) for s in (v.advance(0.1) for _ in range(int(1.3 * 4 * side / V / 0.1)))])
        d = distance_to_polyline(xy[:, 0], xy[:, 1], sq[:5])
        rms[aware] = float(np.sqrt(np.mean(d**2)))
    assert rms[True] < 0.15 * r
    assert rms[True] < 0.75 * rms[False]
