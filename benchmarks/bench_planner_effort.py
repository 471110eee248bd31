"""Open-loop planning effort of the chapter 4 reactive and hybrid planners (issue 4's 2 % bar).

For 16 belief states of the chapter 4 case study (benchmarks/bench_planners.py), plan at the
default effort and at ten times the annealing iterations, then value both plans with the
same fresh random numbers: the reactive plans with 1 500 rollouts (eq. 4.16), the hybrid
plans with 400 sampled branchings, each re-planned with 1 000 annealing iterations, as many as
the tenfold planner's own re-plans (eq. 4.14). Prints the mean value of each and the
default's shortfall. (The closed-loop comparisons are examples/experiments/effort_ch4.toml
and effort_ch4_hybrid.toml.)

Usage: python benchmarks/bench_planner_effort.py [--planners reactive,hybrid] [--states 16].
Exit status 1 if a shortfall is >= 2 %.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from bench_planners import belief_states  # this folder is on sys.path when run as a script

from ssm.planners import kernels
from ssm.planners.model import PlanModel
from ssm.planners.policies import (
    BranchState,
    HybridPlanner,
    ReactivePlanner,
    Schedule,
    hybrid_value,
)
from ssm.planners.warm_up import warm_up_kernels

T_START, T_END = 0.05, 0.0005
JUDGE_INNER = Schedule(1000, T_START, T_END)  # re-plans as strong as the 10x planner's
# planner -> effort -> annealing iterations (the hybrid's: its own, its FSOA start's and its
# branch re-plans'); the other settings are fig4_18.toml's
EFFORTS = {"reactive": {"1x": (150,), "10x": (1500,)},
           "hybrid": {"1x": (240, 3000, 100), "10x": (2400, 30000, 1000)}}


def make(planner: str, iterations: tuple[int, ...], seed: int):
    rng = np.random.default_rng(seed)
    schedule = Schedule(iterations[0], T_START, T_END)
    if planner == "reactive":
        return ReactivePlanner(schedule, 0.05, rng, 16)
    inner = Schedule(iterations[2], T_START, T_END)
    return HybridPlanner(schedule, 0.05, rng, 1, (8,), inner, start_iterations=iterations[1])


def fresh_value(planner: str, model: PlanModel, seq: np.ndarray, seed: int) -> float:
    """The plan's value under fresh random numbers, the same for both efforts."""
    rng = np.random.default_rng(seed)
    if planner == "reactive":
        return model.value(seq, 1, model.rollout_uniforms(rng, 1500))
    root = BranchState(model.x0, model.y0, 0, model.covered0, model.anchor0, model.alive0,
                       np.zeros(model.H + 1, dtype=np.int64), 0)
    kernels.seed(seed)  # the re-plans' annealing draws
    uniforms = rng.random((400, model.H * (model.n_known + 1) + 1))
    return hybrid_value(model, seq, root, 0, 1, (400,), JUDGE_INNER, rng, uniforms, True, {})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--planners", default="reactive,hybrid",
                    help="comma-separated, from: " + ", ".join(EFFORTS))
    ap.add_argument("--states", type=int, default=16)
    args = ap.parse_args(argv)
    unknown = [p for p in args.planners.split(",") if p not in EFFORTS]
    if unknown:
        ap.error(f"--planners {','.join(unknown)} is not known; allowed: {', '.join(EFFORTS)}")
    warm_up_kernels()
    states = belief_states(args.states)
    status = 0
    for planner in args.planners.split(","):
        values = {k: [] for k in EFFORTS[planner]}
        cpu = {k: [] for k in EFFORTS[planner]}
        for i, state in enumerate(states):
            model = PlanModel.from_state(state, 0.05)
            for name, iterations in EFFORTS[planner].items():
                p = make(planner, iterations, i)
                c0 = time.thread_time()
                p.plan(state)
                cpu[name].append(time.thread_time() - c0)
                values[name].append(fresh_value(planner, model, p._previous[2], 777 + i))
        v1, v10 = np.mean(values["1x"]), np.mean(values["10x"])
        gap = (v10 - v1) / v10
        for name in EFFORTS[planner]:
            print(f"{planner:<8} {name:<4} value {np.mean(values[name]):.4f}  "
                  f"median CPU per plan {1e3 * np.median(cpu[name]):.1f} ms", flush=True)
        print(f"{planner}: default's shortfall against 10x: {100 * gap:+.2f} % (bar: < 2 %)",
              flush=True)
        status |= int(gap >= 0.02)
    return int(status)


if __name__ == "__main__":
    sys.exit(main())
