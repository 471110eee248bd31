"""Planning time of the vehicle path model against the agile one (issue 43, D63, D66).

Belief states come from missions of the Dubins vehicle (r_c = 20 and 40 m) on the chapter 4
case study (one UAV; the reactive, FSOA and hybrid planners at the fig4_18.toml effort) and
the chapter 6 random
case study (m = 5 cooperative UAVs) and the chapter 5 case study (the dynamic planner, its
default effort), flown 20-60 s with the vehicle path model so that the
states hold the headings a turning vehicle really has. From every state both path models
plan, interleaved (agile, vehicle, agile, ...) so that both see the same machine load; the
table gives the median CPU time of the planning thread per plan and the ratio of the
medians. Target: the vehicle path model within 2x of the agile one.

Usage: python benchmarks/bench_path_model.py [--states 10] [--repeats 3]
Exit status 1 if a ratio misses the target.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from ssm.build import make_vehicles
from ssm.planners import make_planner
from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
from ssm.simulation import MissionLoop

ROOT = Path(__file__).resolve().parents[1]
CASE4 = ROOT / "examples" / "chapter4_case_study.toml"
CASES = {
    "reactive": (CASE4, {"planner.name": "reactive", "planner.iterations": 150,
                         "planner.samples": 16}),
    "fsoa": (CASE4, {"planner.name": "fsoa", "planner.iterations": 150}),
    "hybrid": (CASE4, {"planner.name": "hybrid", "planner.iterations": 240,
                       "planner.branch_levels": 1, "planner.branch_samples": [8],
                       "planner.inner_iterations": 100, "planner.start_iterations": 3000}),
    "cooperative m=5": (ROOT / "examples" / "chapter6_random_case_study.toml",
                        {"planner.name": "cooperative", "agents.count": 5,
                         "targets.count": 7}),
    "dynamic": (ROOT / "examples" / "chapter5_case_study.toml", {"planner.name": "dynamic"}),
}
TARGET_RATIO = 2.0


def scenario(case: str, r_c: float, path_model: str, duration: float = 60.0):
    path, overrides = CASES[case]
    doc = apply_overrides(load_toml(path), {
        **overrides, "agents.vehicle": "dubins", "agents.turn_radius": r_c,
        "planner.path_model": path_model, "time.duration": duration,
        "output.trace": False, "output.figures": False})
    return scenario_from_dict(doc)


def belief_states(case: str, r_c: float, count: int) -> list:
    states = []
    for seed in range(1, count + 1):
        s = scenario(case, r_c, "vehicle")
        loop = MissionLoop(s, seed=seed, vehicles=make_vehicles(s))
        loop.start()
        for _ in range(100 + 17 * seed % 200):
            trigger = loop.step()
            if trigger is not None and not loop.done:
                loop.replan(trigger)
        states.append(loop.planning_state("bench"))
    return states


def cpu_per_plan(planner, state) -> float:
    c0 = time.thread_time()
    planner.plan(state)
    return time.thread_time() - c0


def measure(case: str, r_c: float, states: list, repeats: int) -> dict[str, list[float]]:
    planners = {m: scenario(case, r_c, m) for m in ("agile", "vehicle")}
    out: dict[str, list[float]] = {"agile": [], "vehicle": []}
    for i, state in enumerate(states):
        made = {m: make_planner(s, None, np.random.default_rng(i)) for m, s in planners.items()}
        for planner in made.values():
            planner.plan(state)  # compiled kernels loaded before timing
        for _ in range(repeats):
            for m, planner in made.items():
                out[m].append(cpu_per_plan(planner, state))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    print("| planner | r_c (m) | agile median CPU (ms) | vehicle median CPU (ms) | ratio |")
    print("|---|---|---|---|---|")
    missed = []
    for case in CASES:
        states_cache = {}
        for r_c in (20.0, 40.0):
            states_cache[r_c] = belief_states(case, r_c, args.states)
            t = measure(case, r_c, states_cache[r_c], args.repeats)
            a, v = statistics.median(t["agile"]), statistics.median(t["vehicle"])
            ratio = v / a
            print(f"| {case} | {r_c:g} | {1e3 * a:.2f} | {1e3 * v:.2f} | {ratio:.2f} |",
                  flush=True)
            if ratio > TARGET_RATIO:
                missed.append(f"{case} at r_c {r_c:g} m: {ratio:.2f}x")
    if missed:
        print("missed the 2x target: " + "; ".join(missed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
