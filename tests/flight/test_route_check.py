"""The geometric route checks of flight.route_check, against hand-computed fillets."""

import math

import numpy as np
import pytest

from flight.route_check import short_legs, turn_angles


def test_turn_angles():
    pts = np.array([[0, 0], [10, 0], [10, 10], [0, 10], [10, 10]], float)
    np.testing.assert_allclose(turn_angles(pts), [0, math.pi / 2, math.pi / 2, math.pi, 0])


def test_a_leg_between_two_right_angles_needs_two_radii():
    # square corners: each fillet takes r tan 45 = r of the leg at each end
    square = np.array([[0, 0], [100, 0], [100, 39.9], [0, 39.9]], float)
    assert short_legs(square, 20.0) == [(1, pytest.approx(39.9), pytest.approx(40.0))]
    assert short_legs(square, 19.9) == []


def test_a_reversal_needs_eleven_radii_of_leg_and_a_straight_line_any_length():
    back = np.array([[0, 0], [50, 0], [0, 0]], float)
    need = 4.0 * math.tan(math.radians(85.0))  # 45.7 m at r = 4 m
    assert short_legs(back, 4.0) == [] and need < 50
    assert [(i, n) for i, _, n in short_legs(back, 5.0)] == [
        (0, pytest.approx(5 / 4 * need)), (1, pytest.approx(5 / 4 * need))]
    assert short_legs(back, 5.0, slack=7.2) == []  # 57.2 m needed, 50 + 7.2 there
    line = np.array([[0, 0], [1, 0], [2, 0], [2, 0], [3, 0]], float)
    assert short_legs(line, 1000.0) == []


def test_a_route_is_made_flyable_by_dropping_the_vertices_of_its_short_legs():
    from flight.route_check import flyable_route

    zigzag = np.array([[0, 0], [100, 0], [100, 10], [200, 10], [200, 0], [400, 0]], float)
    out = flyable_route(zigzag, 20.0)
    assert short_legs(out, 20.0) == []
    assert (out[0] == zigzag[0]).all() and (out[-1] == zigzag[-1]).all()
    assert len(out) < len(zigzag)
    assert flyable_route(zigzag, 0.1).tolist() == zigzag.tolist()  # nothing to drop


def test_repeated_vertices_do_not_shift_which_vertex_is_dropped():
    from flight.route_check import flyable_route

    pts = np.array([[0, 0], [0, 0], [100, 0], [105, 5], [200, 0], [300, 0]], float)
    out = flyable_route(pts, 20.0)
    assert short_legs(out, 20.0) == []
    assert [100.0, 0.0] in out.tolist() and [105.0, 5.0] not in out.tolist()
    assert len(out) == len(np.unique(out, axis=0))
