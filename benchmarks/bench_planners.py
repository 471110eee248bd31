"""Planning time per plan of the chapter 4 planners (issue: chapter 4 planners).

Belief states are taken from the chapter 4 case study (1 UAV, n = 5, 25 x 25 cells,
T = 10 s) flown by the greedy baseline for 20-60 s, several seeds; each planner, at the
default settings of examples/experiments/fig4_18.toml, plans from every state a few times.
Reported: median wall time and median CPU time of the planning thread (the CPU time is what
one core spends, whatever else the machine is doing).

Targets (ten times faster than the thesis's Table 4.1): reactive <= 22 ms, hybrid (K = 1)
<= 0.57 s, FSOA <= 1 ms. Exit status 1 if a median CPU time misses its target.

Usage: python benchmarks/bench_planners.py [--states 12] [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ssm.planners import make_planner
from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
from ssm.simulation import MissionLoop

ROOT = Path(__file__).resolve().parents[1]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"
SETTINGS = {
    "fsoa": {"iterations": 150},
    "reactive": {"iterations": 150, "samples": 16},
    "hybrid": {"iterations": 240, "branch_levels": 1, "branch_samples": [8],
               "inner_iterations": 100, "start_iterations": 3000, "estimator": "difference"},
}
TARGETS_S = {"fsoa": 0.001, "reactive": 0.022, "hybrid": 0.57}


def belief_states(count: int) -> list:
    states = []
    doc = apply_overrides(load_toml(CASE_STUDY), {"time.duration": 60.0})
    for seed in range(1, count + 1):
        loop = MissionLoop(scenario_from_dict(doc), seed=seed)
        loop.start()
        for _ in range(100 + 17 * seed % 200):
            if loop.step():
                loop.replan("bench")
        states.append(loop.planning_state("bench"))
    return states


def time_planner(name: str, states: list, repeats: int) -> tuple[float, float, float]:
    doc = apply_overrides(load_toml(CASE_STUDY), {
        "planner.name": name, **{f"planner.{k}": v for k, v in SETTINGS[name].items()}})
    scenario = scenario_from_dict(doc)
    wall, cpu, known = [], [], []
    for i, state in enumerate(states):
        planner = make_planner(scenario, None, np.random.default_rng(i))
        planner.plan(state)  # load the compiled kernels before timing
        for _ in range(repeats):
            w0, c0 = time.perf_counter(), time.thread_time()
            planner.plan(state)
            cpu.append(time.thread_time() - c0)
            wall.append(time.perf_counter() - w0)
        known.append(len(state.known))
    return statistics.median(wall), statistics.median(cpu), statistics.mean(known)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    states = belief_states(args.states)
    print(f"{args.states} belief states x {args.repeats} plans, n = 5, 25 x 25, T = 10 s")
    print(f"{'planner':<10}{'known':>7}{'wall median':>14}{'CPU median':>13}{'target':>10}")
    ok = True
    for name in ("reactive", "hybrid", "fsoa"):
        wall, cpu, known = time_planner(name, states, args.repeats)
        target = TARGETS_S[name]
        ok &= cpu <= target
        print(f"{name:<10}{known:>7.1f}{wall * 1e3:>11.2f} ms{cpu * 1e3:>10.2f} ms"
              f"{target * 1e3:>7.0f} ms")
    if not ok:
        print("a target was missed", file=sys.stderr)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
