"""The gain schedule at the ends of the cruise range (docs/aircraft.md, "Gain schedule").

Each aircraft is trimmed at its cruise speed, commanded to an end of its cruise range and
flown 60 s to settle, then a 90 deg course step (40 s) and a 20 m altitude step (40 s), once
with the scheduled gains and once with the trim design alone. Prints one Markdown row per
case: the speed reached, the bank past the limit in the course step and the largest airspeed
change in the climb.

    python examples/studies/gain_schedule.py
"""

from __future__ import annotations

import math

import numpy as np

from aircraft.jsbsim_vehicle import JSBSimVehicle
from aircraft.models import get_spec
from ssm.vehicle import WaypointPath

ALTITUDE = 100.0
CASES = (("aerosonde", 22.0), ("aerosonde", 32.0), ("skywalker_x8", 14.0),
         ("skywalker_x8", 22.0), ("c172p", 40.0), ("c172p", 55.0))


def fly_to(model: str, command: float, scheduled: bool, trim_speed: float | None = None):
    """(vehicle, airspeed after 60 s, course-step log, climb log) of ``model`` trimmed at
    ``trim_speed`` (default its cruise speed) and commanded to ``command`` m/s."""
    speed = get_spec(model).cruise_speed if trim_speed is None else trim_speed
    v = JSBSimVehicle(model, speed, ALTITUDE, record=True)
    v.reset(0.0, 0.0, 0.0)
    v.speed_command = command
    if not scheduled:
        v.autopilot.use_schedule(None)
    v.advance(60.0)
    settled = v.airspeed
    n = len(v.log)
    st = v.state
    r = v.spec.turn_radius(command)
    v.follow(WaypointPath(np.array([[st.x, st.y], [st.x, st.y + 200 * r]]), command))
    v.advance(40.0)
    turn = v.log_array()[n:]
    n = len(v.log)
    v.altitude_command = ALTITUDE + 20.0
    v.advance(40.0)
    return v, settled, turn, v.log_array()[n:]


def main() -> None:
    print("| trimmed at, commanded | scheduled: speed, bank past limit, climb dV | "
          "trim design alone |")
    print("|---|---|---|")
    for model, command in CASES:
        cells = []
        for scheduled in (True, False):
            v, settled, turn, climb = fly_to(model, command, scheduled)
            over = math.degrees(np.abs(turn[:, 5]).max() - v.spec.bank_limit)
            dv = 100 * np.abs(climb[:, 4] / command - 1.0).max()
            cells.append(f"{settled:.2f} m/s, {over:+.1f} deg, {dv:.1f} %")
        print(f"| {model} {v.speed:g} -> {command:g} m/s | {cells[0]} | {cells[1]} |")


if __name__ == "__main__":
    main()
