"""Open-loop effort curve of the joint evasive planner (issue 6's 2 % effort bar): the mean
eq. 5.2 value of its plans at several multiples of the default effort (30 000 joint
iterations and 1000 per pursuer's own start, both scaled), on the states of
:func:`bench_cooperative.agent_states` (m agents, n = 7, full range), each planned with a few
planner salts from the planner the mission left behind, and with each number of restarts
(the annealing runs that share the joint iterations, D55). Prints each effort's mean value,
median CPU per plan and its shortfall against the largest effort, for each number of
restarts.

Usage: python benchmarks/bench_cooperative_effort.py [--agents 5] [--states 4] [--salts 2]
                                                     [--efforts 1,2,3,5,10,30] [--restarts 3]
"""

from __future__ import annotations

import argparse
import copy
import math
import statistics
import sys
import time

from bench_cooperative import agent_states  # this folder is on sys.path when run as a script

from ssm.planners.policies import Schedule

ITERATIONS, OWN, T_START, T_END = 30000, 1000, 0.3, 0.003  # the defaults (D47)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=5)
    ap.add_argument("--states", type=int, default=4)
    ap.add_argument("--salts", type=int, default=2)
    ap.add_argument("--efforts", default="1,2,3,5,10,30", help="multiples of the default")
    ap.add_argument("--restarts", default="3", help="numbers of restarts (default: D55's 3)")
    args = ap.parse_args()
    efforts = [float(e) for e in args.efforts.split(",")]
    if any(e <= 0 for e in efforts):
        ap.error(f"--efforts: {args.efforts} has a multiple <= 0; allowed: positive numbers")
    restarts = [int(r) for r in args.restarts.split(",")]
    if any(r < 1 for r in restarts):
        ap.error(f"--restarts: {args.restarts} has a number < 1; allowed: integers >= 1")
    runs = [(r, e) for r in restarts for e in efforts]
    values: dict[tuple[int, float], list[float]] = {run: [] for run in runs}
    cpu: dict[tuple[int, float], list[float]] = {run: [] for run in runs}
    for i, (planner, state) in enumerate(agent_states("evasive", args.agents, math.inf,
                                                      args.states)):
        for salt in range(1, args.salts + 1):
            for r, e in runs:
                p = copy.deepcopy(planner)  # the same memory of its previous plan each time
                p.salt = 11 * salt
                p.schedule = Schedule(int(ITERATIONS * e), T_START, T_END)
                p.independent = Schedule(int(OWN * e), T_START, T_END)
                p.restarts = r
                c0 = time.thread_time()
                values[r, e].append(p.plan(state).value)
                cpu[r, e].append(time.thread_time() - c0)
            print(f"state {i} salt {salt}: "
                  + " ".join(f"{r}r{e:g}x {values[r, e][-1]:.3f}" for r, e in runs), flush=True)
    for r in restarts:
        top = statistics.mean(values[r, max(efforts)])
        for e in efforts:
            v = statistics.mean(values[r, e])
            ms = 1e3 * statistics.median(cpu[r, e])
            print(f"restarts {r:>2}  {e:>6g}x  mean value {v:8.3f}  CPU median {ms:7.0f} ms"
                  f"  short of {max(efforts):g}x by {100 * (top - v) / abs(v):5.1f} %")
    return 0


if __name__ == "__main__":
    sys.exit(main())
