"""Planning time per joint plan of the chapter 6 cooperative planner, for randomly moving
and evasive targets, against the thesis's Tables 6.1 and 6.2 (2.80 s per plan with 5 agents
and 7 random targets, 3.66 s with 7 evasive targets, one 2.6 GHz core; bars ten times
faster: 0.28 s and 0.37 s), and how it grows with the number of agents m and with L_c.

Belief states: the chapter 6 case studies with m agents and n = 7 targets, flown by the
cooperative planner itself for 10 + 5k s, state k = 1, 2, … (the planning state of one agent,
with the agents in its range); each state planned twice at the defaults. Median CPU time per
plan, and with L_c = 30 m also per neighbourhood size (the agents in range, all m pooled):
what a limited range bounds is the neighbourhood, so the time follows its size rather than m.

Usage: python benchmarks/bench_cooperative.py [--states 2] [--agents 2,5,10]
                                             [--targets random,evasive]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import time
from pathlib import Path

from ssm.communication import neighbours
from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
from ssm.simulation import MissionLoop

ROOT = Path(__file__).resolve().parents[1]
CASES = {"random": "chapter6_random_case_study.toml", "evasive": "chapter6_evasive_case_study.toml"}
BARS_S = {"random": 0.28, "evasive": 0.37}


def agent_states(kind: str, m: int, comm_range: float, count: int):
    doc = apply_overrides(load_toml(ROOT / "examples" / CASES[kind]),
                          {"agents.count": m, "targets.count": 7, "time.duration": 40.0,
                           "agents.comm_range": comm_range, "output.figures": False})
    scenario = scenario_from_dict(doc)
    out = []
    for seed in range(1, count + 1):
        loop = MissionLoop(scenario, seed=seed)
        loop.start()
        for _ in range(50 + 25 * seed):
            trigger = loop.step()
            if trigger and not loop.done:
                loop.replan(trigger)
        group = neighbours(loop.poses[:, :2], comm_range)[0]
        st = loop.planning_state("bench", agent=0)
        st = st.restricted_to(group) if len(group) < m else st
        out.append((loop.planning.planners[0], st))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=2)
    ap.add_argument("--agents", default="2,5,10")
    ap.add_argument("--targets", default="random,evasive", help="target kinds to time")
    args = ap.parse_args()
    ms = [int(v) for v in args.agents.split(",")]
    kinds = args.targets.split(",")
    unknown = sorted(set(kinds) - set(CASES))
    if unknown:
        ap.error(f"--targets: {', '.join(unknown)} is not a target kind; allowed: "
                 f"{', '.join(CASES)}")
    ok = True
    print(f"{'targets':<9}{'L_c':>6}{'m':>4}{'agents in range':>17}{'CPU median per plan':>22}")
    by_size: dict[tuple[str, int], list[float]] = {}  # L_c = 30 m: (kind, agents in range)
    for kind in kinds:
        for comm in (math.inf, 30.0):
            for m in ms:
                cpu, sizes = [], []
                for planner, state in agent_states(kind, m, comm, args.states):
                    planner.plan(state)  # warm: compiled kernels loaded
                    for _ in range(2):
                        c0 = time.thread_time()
                        planner.plan(state)
                        cpu.append(time.thread_time() - c0)
                        if not math.isinf(comm):
                            by_size.setdefault((kind, state.n_agents), []).append(cpu[-1])
                    sizes.append(state.n_agents)
                med = statistics.median(cpu)
                if m == 5 and math.isinf(comm):
                    ok &= med <= BARS_S[kind]
                lc = "inf" if math.isinf(comm) else f"{comm:g}"
                print(f"{kind:<9}{lc:>6}{m:>4}{statistics.mean(sizes):>17.1f}"
                      f"{1e3 * med:>19.1f} ms", flush=True)
    # what L_c bounds is the neighbourhood: the time per plan follows its size, not m
    print("L_c = 30 m, by agents in range (all m pooled):")
    for (kind, size), cpu in sorted(by_size.items()):
        print(f"{kind:<9}{size:>4} in range{len(cpu) // 2:>4} states"
              f"{1e3 * statistics.median(cpu):>12.1f} ms")
    print("bars at m = 5, n = 7, L_c unlimited: "
          + ", ".join(f"{kind} {BARS_S[kind]} s" for kind in kinds))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
