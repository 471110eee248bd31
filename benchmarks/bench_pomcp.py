"""POMCP's simulation rate (issue 49 item 2, D79): the project's compiled POMCP on a chapter
4 case-study state (5 targets, two of them known, 25 x 25 cells, 10 legs of 5 steps), in CPU
time, medians of 5; with ``--pomdp-py PYTHON`` also pomdp-py's POMCP on its own Tiger
problem (a 2-state model: an upper bound of its rate on ours) run by that interpreter.

    python benchmarks/bench_pomcp.py [--pomdp-py /path/to/venv/bin/python]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

import numpy as np

TIGER = """
import random, time, pomdp_py
from pomdp_py.problems.tiger.tiger_problem import TigerProblem, TigerState
random.seed(1)
belief = pomdp_py.Particles([TigerState(random.choice(["tiger-left", "tiger-right"]))
                             for _ in range(1000)])
problem = TigerProblem(0.15, TigerState("tiger-left"), belief)
rates = []
for _ in range(5):
    planner = pomdp_py.POMCP(max_depth=10, discount_factor=0.95, num_sims=2000,
                             exploration_const=50, rollout_policy=problem.agent.policy_model)
    t = time.process_time()
    planner.plan(problem.agent)
    rates.append(2000 / (time.process_time() - t))
rates.sort()
print(rates[2])
"""


def ours(simulations: int) -> float:
    from ssm.grid import Grid
    from ssm.planners.base import KnownTarget, PlanningState
    from ssm.planners.pomcp import POMCPPlanner

    grid = Grid(25, 25, 4.0, 2)
    pu = np.full(grid.n_cells, 3.0 / grid.n_cells)
    state = PlanningState(time=0.0, grid=grid, dt=0.2, horizon=10.0, speed=20.0,
                          positions=np.array([[30.0, 40.0]]), headings=np.zeros(1),
                          p_unknown=pu, known=(KnownTarget(0, 300, 1.0, 0.8),
                                               KnownTarget(1, 420, 0.4, 0.9)),
                          degrade=np.linspace(1.0, 0.0, 80))
    planner = POMCPPlanner(simulations, 0.05, None, 0.8, 5, 0.0, 0.05,
                           np.random.default_rng(0))
    planner.plan(state)  # compiled (or loaded) outside the timing
    times = []
    for _ in range(5):
        t = time.process_time()
        planner.plan(state)
        times.append(time.process_time() - t)
    return simulations / statistics.median(times)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pomdp-py", metavar="PYTHON", help="an interpreter with pomdp-py")
    args = p.parse_args()
    for sims in (1000, 10000):
        print(f"ours, SSM case study, {sims} simulations a plan: {ours(sims):,.0f} simulations/s")
    if args.pomdp_py:
        out = subprocess.run([args.pomdp_py, "-c", TIGER], capture_output=True, text=True,
                             check=True)
        print(f"pomdp-py, Tiger (2 states), 2000 simulations: "
              f"{float(out.stdout.strip()):,.0f} simulations/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
