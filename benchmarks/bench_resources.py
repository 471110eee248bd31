"""How close ssm.resources' estimate comes to what missions take (issue 45): for a set of
scenarios of every planner family, vehicle and size, each run in a fresh process without
and with a run folder, the peak resident memory (the kernel's VmHWM) and the CPU time
of the mission against the estimate, and the plans made against the estimated count.

Usage: python benchmarks/bench_resources.py [--quick | --held-out]   (docs/performance.md
"Resource estimates"; the constants of ssm/resources.py were fitted on CASES, and
--held-out measures six shapes they were not fitted on)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CH4, CH5 = "examples/chapter4_case_study.toml", "examples/chapter5_case_study.toml"
CH6, CH6E = "examples/chapter6_random_case_study.toml", "examples/chapter6_evasive_case_study.toml"
BIG = {"arena.length": 1000, "arena.width": 1000, "time.duration": 10}
CASES = [
    (CH4, {"planner.name": "reactive"}),
    (CH4, {"planner.name": "reactive", "planner.iterations": 600}),
    (CH4, {"planner.name": "reactive", "planner.samples": 64}),
    (CH4, {"planner.name": "reactive", "planner.horizon": 40}),
    (CH4, {"planner.name": "fsoa"}),
    (CH4, {"planner.name": "hybrid"}),
    (CH4, {"planner.name": "greedy"}),
    (CH4, {"planner.name": "reactive", "targets.count": 50}),
    (CH4, {"planner.name": "greedy", "targets.count": 200, **BIG}),
    (CH4, {"planner.name": "greedy", "targets.count": 50, **BIG, "arena.length": 2000}),
    (CH4, {"planner.name": "greedy", "time.duration": 20000}),
    (CH4, {"planner.name": "reactive", "agents.vehicle": "dubins", "agents.turn_radius": 20}),
    (CH4, {"planner.name": "reactive", "agents.vehicle": "jsbsim:aerosonde",
           "time.duration": 60}),
    (CH5, {}),
    (CH5, {"planner.iterations": 120000}),
    (CH6, {}),
    (CH6, {"agents.comm_range": 50, "planner.name": "noncooperative"}),
    (CH6E, {}),
    (CH6, {"agents.comm_range": 50, "planner.name": "cooperative", "targets.count": 100,
           **BIG}),
]
QUICK = [0, 6, 8, 13, 16]
# shapes the constants were not fitted on (--held-out)
HELD_OUT = [
    (CH4, {"planner.name": "fsoa", "targets.count": 20, "planner.horizon": 20}),
    (CH4, {"planner.name": "reactive", "targets.count": 10, "agents.vehicle": "dubins",
           "agents.turn_radius": 40, "arena.length": 200, "arena.width": 200}),
    (CH5, {"arena.length": 160, "arena.width": 160, "targets.count": 8}),
    (CH6E, {"agents.count": 5, "time.duration": 100}),
    (CH6, {"planner.name": "noncooperative", "targets.count": 15, "time.duration": 100}),
    (CH4, {"planner.name": "greedy", "targets.count": 400, "arena.length": 800,
           "arena.width": 800, "time.duration": 20}),
]

PROBE = """
import json, resource, sys, time
from ssm.build import run_scenario
from ssm.scenario import load_scenario
s = load_scenario(sys.argv[1], json.loads(sys.argv[2]))
t0 = time.process_time()
r = run_scenario(s, out_dir=sys.argv[3] if len(sys.argv) > 3 else None)
# VmHWM, this address space's peak (ru_maxrss keeps a forking parent's across the exec)
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")]
peak = (int(hwm[0].split()[1]) * 1024 if hwm
        else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
print(json.dumps({"peak": peak,
                  "cpu": time.process_time() - t0, "plans": r.summary["replans"]}))
"""


def measure(file: str, over: dict, folder: str | None) -> dict:
    args = [sys.executable, "-c", PROBE, file, json.dumps(over)] + ([folder] if folder else [])
    out = subprocess.run(args, capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"only cases {QUICK}")
    ap.add_argument("--held-out", action="store_true",
                    help="the shapes the estimate's constants were not fitted on instead")
    args = ap.parse_args()
    sys.path.insert(0, str(ROOT))
    from ssm.resources import MiB, estimate
    from ssm.scenario import load_scenario

    print(f"{'case':<62} {'run folder':>10} {'MiB':>6} {'est':>6} {'x':>5} {'CPU s':>6} "
          f"{'est':>6} {'x':>5} {'plans':>6} {'est':>6}")
    mem, cpu = [], []
    for i, (file, over) in enumerate(HELD_OUT if args.held_out else CASES):
        if args.quick and i not in QUICK:
            continue
        over = {**over, "output.figures": False}
        for recorded in (False, True):
            with tempfile.TemporaryDirectory() as tmp:
                got = measure(file, over, tmp + "/run" if recorded else None)
            est = estimate(load_scenario(ROOT / file, over), recorded=recorded)
            mem.append(est.memory / got["peak"])
            cpu.append(est.cpu_s / got["cpu"])
            label = f"{Path(file).stem[:18]} " + ",".join(
                f"{k.split('.')[-1]}={v}" for k, v in over.items() if k != "output.figures")
            print(f"{label[:62]:<62} {'yes' if recorded else 'no':>10} "
                  f"{got['peak'] / MiB:6.0f} {est.memory / MiB:6.0f} {mem[-1]:5.2f} "
                  f"{got['cpu']:6.1f} {est.cpu_s:6.1f} {cpu[-1]:5.2f} {got['plans']:6d} "
                  f"{est.plans:6d}", flush=True)
    print(f"estimate / measured: memory median {statistics.median(mem):.2f} "
          f"(range {min(mem):.2f}-{max(mem):.2f}); CPU median {statistics.median(cpu):.2f} "
          f"(range {min(cpu):.2f}-{max(cpu):.2f}) over {len(mem)} missions")
    return 0


if __name__ == "__main__":
    sys.exit(main())
