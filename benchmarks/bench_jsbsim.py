"""JSBSim in the loop (issue 8): raw JSBSim stepping vs one aircraft flown by the
autopilot and L1 guidance at 120 Hz, side by side in one run, in CPU time (a loaded machine
slows both alike). `make bench` runs it.

For each model: trim at cruise, then alternately (so that machine load hits both alike)
  raw:  ``fdm.run()`` for SIM_SECONDS at 120 Hz, controls fixed at the trim;
  loop: ``JSBSimVehicle.advance(SIM_SECONDS)`` on a square waypoint pattern (guidance,
        autopilot, property reads/writes, fault checks every step, no recording);
REPEATS times each; the table gives medians. Trim and design are outside the timing.
Targets: loop >= 250x real time and >= 35 % of raw stepping speed.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

RATE_HZ = 120.0
SIM_SECONDS = 60.0
REPEATS = 7
MODELS = (("aerosonde", 100.0), ("skywalker_x8", 100.0), ("c172p", 1000.0))
TARGET_RT, TARGET_SHARE = 250.0, 0.35


def _raw_seconds(fdm, steps: int) -> float:
    t0 = time.process_time()
    for _ in range(steps):
        fdm.run()
    return time.process_time() - t0


def main() -> int:
    from aircraft.jsbsim_vehicle import JSBSimVehicle
    from aircraft.models import get_spec
    from aircraft.trim import trim_fdm
    from ssm.vehicle import WaypointPath

    steps = int(SIM_SECONDS * RATE_HZ)
    ok = True
    print(f"{'model':<13} {'raw x RT':>9} {'loop x RT':>10} {'loop/raw':>9} {'us/step raw':>12} "
          f"{'us/step loop':>13}  (medians of {REPEATS}, {SIM_SECONDS:g} s at {RATE_HZ:g} Hz)")
    for name, alt in MODELS:
        spec = get_spec(name)
        v = JSBSimVehicle(name, spec.cruise_speed, alt)
        side = 10.0 * v.min_turn_radius
        square = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0]], dtype=float)
        raw_t, loop_t = [], []
        for _ in range(REPEATS):
            # raw: the vehicle's own executive, trimmed, controls left at the trim
            trim_fdm(v.fdm, spec, v.speed, v.altitude)
            raw_t.append(_raw_seconds(v.fdm, steps))
            v.reset(0.0, 0.0, 0.0)
            v.follow(WaypointPath(square, v.speed))
            t0 = time.process_time()
            v.advance(SIM_SECONDS)
            loop_t.append(time.process_time() - t0)
        raw, loop = statistics.median(raw_t), statistics.median(loop_t)
        rt_raw, rt_loop = SIM_SECONDS / raw, SIM_SECONDS / loop
        share = raw / loop
        good = rt_loop >= TARGET_RT and share >= TARGET_SHARE
        ok &= good
        print(f"{name:<13} {rt_raw:9.0f} {rt_loop:10.0f} {100 * share:8.0f}% {1e6 * raw / steps:12.1f} "
              f"{1e6 * loop / steps:13.1f}  {'ok' if good else 'BELOW TARGET'}")
    print(f"targets: loop >= {TARGET_RT:g}x real time and >= {100 * TARGET_SHARE:g} % of raw speed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
