"""Closed-loop cost (issue: foundation). Prints a table; `make bench` runs it.

- one closed-loop step without planning (1 UAV, 5 targets, 25 x 25): median over steps of
  several missions, planning excluded (replans are made outside the timed region);
- a whole 200 s mission with the greedy baseline (planning included, trace + events written);
- peak memory (max RSS) of that mission in a fresh process.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "chapter4_case_study.toml"


def step_times(seeds=range(5)) -> np.ndarray:
    from ssm.scenario import load_scenario
    from ssm.simulation import MissionLoop

    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in seeds:
            s = load_scenario(CASE, {"seed": seed, "output.figures": False})
            loop = MissionLoop(s, out_dir=Path(tmp) / str(seed))
            loop.start()
            while not loop.done:
                t0 = time.perf_counter()
                trigger = loop.step()
                out.append(time.perf_counter() - t0)
                if trigger is not None:
                    loop.replan(trigger)
            loop.close()
    return np.array(out)


def mission_times(runs: int = 5) -> tuple[list[float], list[float]]:
    from ssm.runner import run_mission
    from ssm.scenario import load_scenario

    walls, plans = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(runs):
            s = load_scenario(CASE, {"seed": seed, "output.figures": False})
            t0 = time.perf_counter()
            res = run_mission(s, out_dir=Path(tmp) / str(seed))
            walls.append(time.perf_counter() - t0)
            plans.append(res.summary["planning_time_s"]["total"])
    return walls, plans


def peak_rss_mb() -> float:
    code = (
        "import resource, sys, tempfile\n"
        "from ssm.scenario import load_scenario\n"
        "from ssm.runner import run_mission\n"
        f"s = load_scenario({str(CASE)!r}, {{'output.figures': False}})\n"
        "with tempfile.TemporaryDirectory() as d:\n"
        "    run_mission(s, out_dir=d)\n"
        # VmHWM: ru_maxrss would keep this benchmark's own peak, inherited across the exec
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM:')]\n"
        "print(int(hwm[0].split()[1]) / 1024 if hwm else\n"
        "      resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip())


def main() -> dict:
    steps = step_times()
    walls, plans = mission_times()
    rss = peak_rss_mb()
    res = {
        "step_median_ms": float(np.median(steps) * 1e3),
        "step_p90_ms": float(np.percentile(steps, 90) * 1e3),
        "mission_200s_greedy_median_s": float(np.median(walls)),
        "mission_planning_median_s": float(np.median(plans)),
        "mission_peak_rss_mb": rss,
    }
    print("closed loop (1 UAV, 5 targets, 25 x 25, dt 0.2 s)")
    print(f"  step without planning, median   {res['step_median_ms']:.3f} ms "
          f"(p90 {res['step_p90_ms']:.3f} ms, {len(steps)} steps)   target <= 0.25 ms")
    print(f"  200 s mission, greedy, median   {res['mission_200s_greedy_median_s']:.3f} s "
          f"(of which planning {res['mission_planning_median_s']:.3f} s)   target < 1 s")
    print(f"  peak memory of that mission     {rss:.0f} MB   target <= 200 MB")
    return res


if __name__ == "__main__":
    print(json.dumps(main()))
