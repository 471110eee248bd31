"""Can a fixed wing fly this waypoint route? The geometric checks ``ssm export`` runs on
what it writes (the flown checks are :mod:`flight.flyability`'s).

A vehicle that turns with radius r cuts each corner with a circular fillet tangent to both
legs; the fillet at a corner that turns by a starts r tan(a / 2) before the vertex and
ends as far after it. A leg can be flown as planned only if it is at least as long as the
fillets at its two ends take: r (tan(a1 / 2) + tan(a2 / 2)). A shorter leg is flown late,
wide or not at all. A reversal (a = 180 deg) would need an infinitely long leg: the vehicle
flies a loop about 2 r wide instead; it is counted as a turn of :data:`MAX_TURN_DEG`, so a
reversal needs r tan(85 deg) = 11.4 r of leg, negligible for a vehicle that turns almost on
the spot and prohibitive for a fixed wing. ``slack`` (m) is the shortfall tolerated (the
footprint's slack: half a cell).
"""

from __future__ import annotations

import math

import numpy as np

MAX_TURN_DEG = 170.0  # a sharper turn (a reversal) is counted as this one


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Distance from ``p`` to the segment a-b, and the projection parameter u along it
    (0 at a, 1 at b; outside [0, 1] beyond the ends)."""
    ab = b - a
    L2 = float(ab @ ab)
    u = float((p - a) @ ab / L2) if L2 > 0 else 1.0
    c = a + min(max(u, 0.0), 1.0) * ab
    return float(np.hypot(*(p - c))), u


def without_repeats(points: np.ndarray) -> np.ndarray:
    """``points`` without consecutive repeats (a vertex where the last one was)."""
    pts = np.asarray(points, float)
    keep = np.ones(len(pts), bool)
    keep[1:] = np.hypot(*np.diff(pts, axis=0).T) > 1e-9
    return pts[keep]


def turn_angles(points: np.ndarray) -> np.ndarray:
    """The heading change (rad, in [0, pi]) at each vertex; 0 at the first and last."""
    pts = np.asarray(points, float)
    d = np.diff(pts, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    turn = np.abs(np.remainder(np.diff(h) + math.pi, 2 * math.pi) - math.pi)
    return np.concatenate(([0.0], turn, [0.0]))


def short_legs(points: np.ndarray, radius: float, slack: float = 0.0
               ) -> list[tuple[int, float, float]]:
    """(leg index, length, length needed) of each leg more than ``slack`` shorter than its
    fillets need."""
    pts = without_repeats(points)
    if len(pts) < 2:
        return []
    a = turn_angles(pts)
    need_at = radius * np.tan(np.minimum(a, math.radians(MAX_TURN_DEG)) / 2.0)
    length = np.hypot(*np.diff(pts, axis=0).T)
    need = need_at[:-1] + need_at[1:]
    return [(i, float(length[i]), float(need[i]))
            for i in np.flatnonzero(length + slack < need)]


def flyable_route(points: np.ndarray, radius: float, slack: float = 0.0) -> np.ndarray:
    """``points`` with vertices dropped until no leg is shorter than the turns at its ends
    need (:func:`short_legs`): each time the vertex that ends the first short leg goes (the
    last one stays, it is where the plan ends). Keeps at least the first and last vertex,
    and drops repeated vertices first (leg numbers count distinct vertices)."""
    pts = without_repeats(points)
    while len(pts) > 2:
        short = short_legs(pts, radius, slack)
        if not short:
            break
        i = short[0][0] + 1  # the end of the first short leg
        if i >= len(pts) - 1:
            i = len(pts) - 2  # keep the plan's end: drop the vertex before it
        if i <= 0:
            break
        pts = np.delete(pts, i, axis=0)
    return pts
