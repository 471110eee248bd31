"""JSBSim in the loop (issue 8): raw JSBSim stepping vs one aircraft flown by the
autopilot and L1 guidance at 120 Hz, side by side in one run, in CPU time (a loaded machine
slows both alike). `make bench` runs it.

For each model: trim at cruise, then alternately (so that machine load hits both alike)
  raw:  ``fdm.run()`` for SIM_SECONDS at 120 Hz, controls fixed at the trim;
  loop: ``JSBSimVehicle.advance(SIM_SECONDS)`` on a square waypoint pattern (guidance,
        autopilot, property reads/writes, fault checks every step, no recording);
  scheduled: the same loop commanded to the top of the cruise range, its gains scheduled
        (aircraft/schedule.py) while it accelerates;
REPEATS times each; the table gives medians. Trim and design are outside the timing.
Targets: loop and scheduled >= 250x real time and >= 35 % of raw stepping speed.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

# this checkout's code, not the installed (editable) tree's: a side-by-side run from another
# checkout would otherwise measure the installed one twice
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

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
    print(f"{'model':<13} {'raw x RT':>9} {'loop x RT':>10} {'loop/raw':>9} {'sched x RT':>11} "
          f"{'sched/raw':>10} {'us/step raw':>12} {'us/step loop':>13}  (medians of {REPEATS}, "
          f"{SIM_SECONDS:g} s at {RATE_HZ:g} Hz)")
    for name, alt in MODELS:
        spec = get_spec(name)
        v = JSBSimVehicle(name, spec.cruise_speed, alt)
        sv = JSBSimVehicle(name, spec.cruise_speed, alt)
        sv.speed_command = spec.cruise_speed_max  # designs the schedule, outside the timing
        side = 10.0 * v.min_turn_radius
        square = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0]], dtype=float)
        raw_t, loop_t, sched_t = [], [], []
        for _ in range(REPEATS):
            # raw: the vehicle's own executive, trimmed, controls left at the trim
            trim_fdm(v.fdm, spec, v.speed, v.altitude)
            raw_t.append(_raw_seconds(v.fdm, steps))
            for vehicle, times in ((v, loop_t), (sv, sched_t)):
                vehicle.reset(0.0, 0.0, 0.0)
                vehicle.follow(WaypointPath(square, vehicle.speed))
                t0 = time.process_time()
                vehicle.advance(SIM_SECONDS)
                times.append(time.process_time() - t0)
        raw, loop, sched = (statistics.median(t) for t in (raw_t, loop_t, sched_t))
        rt_raw, rt_loop, rt_sched = SIM_SECONDS / raw, SIM_SECONDS / loop, SIM_SECONDS / sched
        good = min(rt_loop, rt_sched) >= TARGET_RT and raw / max(loop, sched) >= TARGET_SHARE
        ok &= good
        print(f"{name:<13} {rt_raw:9.0f} {rt_loop:10.0f} {100 * raw / loop:8.0f}% "
              f"{rt_sched:11.0f} {100 * raw / sched:9.0f}% {1e6 * raw / steps:12.1f} "
              f"{1e6 * loop / steps:13.1f}  {'ok' if good else 'BELOW TARGET'}")
    print(f"targets: loop and scheduled >= {TARGET_RT:g}x real time and >= "
          f"{100 * TARGET_SHARE:g} % of raw speed")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
