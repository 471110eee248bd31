"""The closed-loop figures of docs/aircraft.md's tables, measured the way the tests check
them (tests/aircraft/test_jsbsim_vehicle.py, test_own_aircraft.py): for the shipped
aircraft and for untuned copies of JSBSim's J3Cub, c172x and DHC6, a 90 deg course step
(settling to +-5 deg, course overshoot, bank past the limit) and a square of side 10 r_min
(RMS cross-track over the whole pattern and over the middle of the legs, over r_min).

    python examples/studies/closed_loop_tables.py [--guidance-hz HZ]

``--guidance-hz`` sets aircraft.jsbsim_vehicle.GUIDANCE_HZ (default 50: every second 120 Hz
step, D80; 1e6: every step, as before D80).
"""

from __future__ import annotations

import argparse
import math
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

import aircraft.jsbsim_vehicle as jv  # noqa: E402
from aircraft.folders import SPEC_FILE  # noqa: E402
from aircraft.jsbsim_load import JSBSIM_ROOT  # noqa: E402
from aircraft.models import get_spec  # noqa: E402
from ssm.vehicle import WaypointPath  # noqa: E402
from tests.aircraft._patterns import fly_square, square_cross_track  # noqa: E402

SHIPPED = {"aerosonde": 100.0, "skywalker_x8": 100.0, "c172p": 1000.0}
# as tests/aircraft/test_own_aircraft.py: (cruise m/s, bank limit deg, design altitude m)
OWN = {"J3Cub": (30.0, 30.0, 100.0), "c172x": (50.0, 30.0, 1000.0), "DHC6": (60.0, 30.0, 1000.0)}


def _settle(t: np.ndarray, err: np.ndarray, tol: float) -> float:
    out = np.where(np.abs(err) > tol)[0]
    return 0.0 if out.size == 0 else float(t[min(out[-1] + 1, t.size - 1)])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--guidance-hz", type=float, default=jv.GUIDANCE_HZ)
    args = ap.parse_args()
    jv.GUIDANCE_HZ = args.guidance_hz
    folders = Path(tempfile.mkdtemp())
    models = {n: (n, get_spec(n).cruise_speed, alt) for n, alt in SHIPPED.items()}
    for n, (v, bank, alt) in OWN.items():
        f = folders / n
        shutil.copytree(JSBSIM_ROOT / "aircraft" / n, f)
        (f / SPEC_FILE).write_text(f"cruise_speed_mps = {v}\nbank_limit_deg = {bank}\n"
                                   f"design_altitude_m = {alt}\n")
        models[n] = (str(f), v, alt)
    print("model          every  settle (s)  overshoot (deg)  bank past limit (deg)  "
          "square RMS / r_min (whole, mid-legs)")
    for name, (model, speed, alt) in models.items():
        v = jv.JSBSimVehicle(model, speed, alt, record=True)
        r = v.min_turn_radius
        v.reset(0.0, 0.0, 0.0)
        v.follow(WaypointPath(np.array([[0.0, 0.0], [0.0, 100 * r]]), v.speed))
        v.advance(95.0 if name == "c172p" else 60.0)
        a = v.log_array()
        course = np.degrees(a[:, 8])
        settle, over = _settle(a[:, 0], course - 90.0, 5.0), course.max() - 90.0
        bank = math.degrees(np.abs(a[:, 5]).max() - v.spec.bank_limit)
        d, mid = square_cross_track(*fly_square(v))
        print(f"{name:<14} {v.guidance_every:>5}  {settle:>10.1f}  {over:>15.1f}  {bank:>21.2f}  "
              f"{np.sqrt(np.mean(d**2)) / r:.3f}, {np.sqrt(np.mean(d[mid]**2)) / r:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
