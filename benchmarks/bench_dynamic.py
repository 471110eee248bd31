"""Planning time of the dynamic guaranteed-search planner (issue 5, thesis Table 5.1: 0.20 /
0.30 / 0.47 / 0.65 s per plan for n = 2 / 3 / 5 / 7; the bar is <= 47 ms median at n = 5 on
one core; CPU time of the planning thread, so a busy machine inflates it little).

Planning states are recorded from closed-loop missions of the chapter 5 case study (80 m,
V_t = 2.5 m/s, one pursuer, the evaders' initial cells known) at every re-plan; each state is
then planned again, timed, by a fresh planner at the default effort and at ten times the
annealing iterations, which also gives the open-loop value gap (the objective of section
5.3.1, in cells of uncertainty averaged over the horizon).

Run: .venv/bin/python benchmarks/bench_dynamic.py [--states 40] [--counts 2,3,5,7]

To compare two versions of the planner on the same states, record them once and plan them
under each version (``PYTHONPATH`` pointing at a worktree of the other commit):

    python benchmarks/bench_dynamic.py --counts 5 --states-file /tmp/s.pkl --iterations 3000,30000
    PYTHONPATH=/tmp/old python benchmarks/bench_dynamic.py --counts 5 --states-file /tmp/s.pkl \
        --iterations 3000,30000
"""

from __future__ import annotations

import argparse
import pickle
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CASE = ROOT / "examples" / "chapter5_case_study.toml"


def record_states(n: int, missions: int, duration: float) -> tuple[list, object]:
    from ssm.scenario import load_scenario
    from ssm.simulation import MissionLoop

    states = []
    scenario = None
    for seed in range(missions):
        scenario = load_scenario(CASE, {"seed": seed, "targets.count": n,
                                        "time.duration": duration, "output.figures": False})
        loop = MissionLoop(scenario)
        planner = loop.planning.planners[0]
        original = planner.plan

        def spy(state, original=original):
            states.append(state)
            return original(state)

        planner.plan = spy
        loop.start()
        while not loop.done:
            trigger = loop.step()
            if trigger is not None:
                loop.replan(trigger)
        loop.close()
    return states, scenario


def time_plans(states: list, iterations: int, t_start: float, t_end: float
               ) -> tuple[np.ndarray, np.ndarray]:
    from ssm.planners.dynamic import DynamicPlanner
    from ssm.planners.policies import Schedule

    times, values = [], []
    for i, st in enumerate(states):
        planner = DynamicPlanner(Schedule(iterations, t_start, t_end), np.random.default_rng(i))
        t0 = time.thread_time()
        plan = planner.plan(st)
        times.append(time.thread_time() - t0)
        values.append(plan.value)
    return np.array(times), np.array(values)


def pick_states(n: int, count: int, path: Path | None) -> list:
    """``count`` recorded states at n targets (loaded from, or saved to, ``path``)."""
    if path is not None and path.exists():
        with path.open("rb") as f:
            return pickle.load(f)
    states, _ = record_states(n, missions=3, duration=120.0)
    rng = np.random.default_rng(0)
    pick = rng.choice(len(states), size=min(count, len(states)), replace=False)
    states = [states[i] for i in sorted(pick)]
    if path is not None:
        with path.open("wb") as f:
            pickle.dump(states, f)
    return states


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=40, help="planning states per n")
    ap.add_argument("--counts", default="2,3,5,7", help="numbers of targets n")
    ap.add_argument("--factor", type=int, default=10, help="the higher effort, x default")
    ap.add_argument("--states-file", type=Path, default=None,
                    help="load the planning states from this pickle, or record and save them "
                         "there (one n only)")
    ap.add_argument("--iterations", default=None,
                    help="comma-separated efforts: time each on the states instead of 1x/10x")
    args = ap.parse_args()

    from ssm.planners import PLANNERS

    schema = PLANNERS["dynamic"].schema
    it0, ts, te = (schema[k].default for k in ("iterations", "t_start", "t_end"))
    counts = [int(c) for c in args.counts.split(",")]
    if args.states_file is not None and len(counts) != 1:
        raise SystemExit("--states-file takes one n (--counts N)")
    if args.iterations is not None:
        states = pick_states(counts[0], args.states, args.states_file)
        import ssm

        print(f"planner code: {Path(ssm.__file__).parent}; {len(states)} states, n = {counts[0]}")
        time_plans(states[:2], it0, ts, te)
        for it in (int(v) for v in args.iterations.split(",")):
            t, v = time_plans(states, it, ts, te)
            print(f"{it} iterations: median {1e3 * np.median(t):.1f} ms CPU per plan, "
                  f"mean value {v.mean():.3f} cells", flush=True)
        return
    print(f"dynamic planner, default {it0} iterations (T_e {ts} -> {te}), vs {args.factor}x")
    print("| n | states | median ms (1x) | mean ms (1x) | median ms "
          f"({args.factor}x) | value gap 1x vs {args.factor}x (cells) | gap % |")
    print("|---|---|---|---|---|---|---|")
    for n in counts:
        states = pick_states(n, args.states, args.states_file)
        time_plans(states[:2], it0, ts, te)  # warm the compiled kernels
        t1, v1 = time_plans(states, it0, ts, te)
        t10, v10 = time_plans(states, it0 * args.factor, ts, te)
        gap = float(np.mean(v10 - v1))
        pct = 100 * gap / float(np.mean(np.abs(v10)))
        print(f"| {n} | {len(states)} | {1e3 * np.median(t1):.1f} | {1e3 * t1.mean():.1f} | "
              f"{1e3 * np.median(t10):.1f} | {gap:.3f} | {pct:.2f} |", flush=True)


if __name__ == "__main__":
    main()
