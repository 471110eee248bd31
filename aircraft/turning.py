"""The steady turn a JSBSim aircraft really flies at its bank limit.

The level-turn formula r = V^2 / (g tan phi) assumes the airspeed is held, the turn is
coordinated and the bank is exactly the limit. The designed autopilot flies the JSBSim
model through its own dynamics, and the circle it flies is what a flyability check must
judge plans against. :func:`measured_turn_radius` trims the aircraft, holds the bank limit
with the autopilot for :data:`SETTLE_S`, then fits a circle (least squares, Kasa's
algebraic fit) to the ground track of the next full turn, in still air.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from aircraft.jsbsim_vehicle import JSBSimVehicle
from flight.guidance import GuidanceCommand

SETTLE_S = 20.0  # s of turning before the measured turn: the roll-in and speed transients


class _HoldBank:
    """A stand-in for the guidance that demands one bank angle (+ left) all the time."""

    def __init__(self, bank: float) -> None:
        self.bank = bank

    def command(self, position, velocity) -> GuidanceCommand:
        return GuidanceCommand(0.0, self.bank, 0.0, 0.0, 0, "hold", 0.0, 0.0, 0.0, False)


def fit_circle(xy: np.ndarray) -> tuple[float, float, float]:
    """Centre (x, y) and radius of the least-squares circle through the points (Kasa)."""
    x, y = xy[:, 0], xy[:, 1]
    a = np.column_stack([2 * x, 2 * y, np.ones_like(x)])
    (cx, cy, c), *_ = np.linalg.lstsq(a, x * x + y * y, rcond=None)
    return float(cx), float(cy), float(math.sqrt(c + cx * cx + cy * cy))


@lru_cache(maxsize=32)
def measured_turn_radius(model: str, speed: float, altitude: float = 100.0) -> float:
    """Radius (m) of the steady level turn ``model`` flies at its bank limit at ``speed``."""
    v = JSBSimVehicle(model, speed, altitude)
    v.hold(_HoldBank(v.spec.bank_limit))
    v.advance(SETTLE_S)
    r_guess = v.min_turn_radius
    period = 2.0 * math.pi * r_guess / speed
    pts = []
    for _ in range(int(1.2 * period / 0.05)):
        st = v.advance(0.05)
        pts.append((st.x, st.y))
    return fit_circle(np.array(pts))[2]
