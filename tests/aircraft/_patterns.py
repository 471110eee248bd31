"""The closed-loop patterns the aircraft tests (and examples/studies/closed_loop_tables.py)
fly: a square of side 10 r_min, its RMS cross-track over the whole pattern and over the
middle of the legs."""

from __future__ import annotations

import numpy as np

from ssm.vehicle import WaypointPath
from tests.flight._polyline import distance_to_polyline


def fly_square(vehicle, sides: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Fly ``vehicle`` (recording) once round a square of side ``sides`` r_min from the
    origin, heading east, and on along its first side; (log array, the closed square)."""
    side = sides * vehicle.min_turn_radius
    sq = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0], [side, 0]], float)
    vehicle.reset(0.0, 0.0, 0.0)
    vehicle.follow(WaypointPath(sq, vehicle.speed))
    vehicle.advance(4.2 * side / vehicle.speed)
    return vehicle.log_array(), sq[:5]


def square_cross_track(a: np.ndarray, square: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(each logged point's distance to the square, the mask of the middle of the legs:
    where the corner's overshoot has been taken out)."""
    x, y = a[:, 1], a[:, 2]
    side = square[1, 0]
    d = distance_to_polyline(x, y, square)
    along = np.maximum(np.abs(x - side / 2), np.abs(y - side / 2))
    mid = (along > 0.45 * side) & (np.minimum(np.abs(x - side / 2), np.abs(y - side / 2))
                                   < 0.25 * side)
    return d, mid
