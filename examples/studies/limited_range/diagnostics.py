"""One chapter-6 team mission, flown in-process with the project's own loop (ssm.simulation),
with per-step and per-plan instrumentation, and optional diagnostic interventions
(monkeypatches living only in this process; the project's code is not changed).

Usage:
  python instrumented.py --kind evasive --planner cooperative --lc 30 --seed 1 [--m 3 --n 5]
         [--speed 2.5 | --ps 0.8] [--duration 200] [--intervention none|shared_maps|share_plans]

Writes docs/results/limited_range/<tag>.json with the mission's summary metrics and the diagnostics.

Interventions (diagnostics, not proposals):
  shared_maps  (evasive) after every step each pursuer's own occupancy maps are replaced by the
               pseudo agent's (all measurements), so the range limits only planning groups,
               triggers (its group's reports) and who is planned with.
  full_groups  (limited range, cooperative) every pursuer plans jointly with all pursuers (it
               knows where they are), its maps and triggers still those of the range.
  a+b          interventions combined, e.g. full_groups+shared_maps.
  replan_all   (limited range) agents keep their own states, but whenever any agent is due
               every agent replans (the unlimited range's timing, with own beliefs).
  share_plans  (evasive or random, cooperative) when a pursuer plans with its group, every group
               member that has not planned in this round adopts its part of that joint plan
               (and the memory of it): plans are exchanged within L_c, maps are still own.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[3]
RUNS = ROOT / "docs" / "results" / "limited_range"  # the missions' records
sys.path.insert(0, str(ROOT))
from ssm.communication import neighbours  # noqa: E402
from ssm.occupancy import planned_cells  # noqa: E402
from ssm.planners.base import Plan  # noqa: E402
from ssm.scenario import load_scenario  # noqa: E402
from ssm.simulation import MissionLoop  # noqa: E402
from ssm.team import AgentPlan, PlanRound  # noqa: E402

EX = {"evasive": str(ROOT / "examples" / "chapter6_evasive_case_study.toml"),
      "random": str(ROOT / "examples" / "chapter6_random_case_study.toml")}


def overrides_for(a) -> dict:
    o = {"planner.name": a.planner, "agents.count": a.m, "targets.count": a.n,
         "time.duration": a.duration}
    if a.lc != "inf":
        o["agents.comm_range"] = float(a.lc)
    if a.kind == "evasive":
        o["targets.speed"] = a.speed
        if a.planner == "cooperative":  # examples/experiments/fig6_15.toml [planner_settings]
            o.update({"planner.iterations": 30000, "planner.independent_iterations": 1000,
                      "planner.t_start": 0.3, "planner.t_end": 0.003, "planner.restarts": 1,
                      "planner.warm_start": True})
        else:
            o["planner.iterations"] = 10000
    else:
        o["targets.p_stay"] = a.ps
        if a.planner == "cooperative":  # examples/experiments/fig6_13.toml
            o.update({"planner.iterations": 600, "planner.independent_iterations": 100,
                      "planner.warm_start": True})
        else:
            o["planner.iterations"] = 300
    return o


def install_share_plans(loop: MissionLoop) -> None:
    """share_plans: within a round, a planning agent's group members adopt their parts."""
    planning = loop.planning
    dist = planning.team

    def plan(trigger, k, poses, targets):
        agents, planning._due = planning._due, None
        order = range(len(planning.planners)) if agents is None else agents
        fresh: dict[int, AgentPlan] = {}
        for a in order:
            if a in fresh:
                continue
            one = dist.plan(poses[:, :2],
                            lambda b: targets.planning_state(trigger, k, poses, agent=b), [a])
            r = one[a]
            fresh[a] = r
            for i, b in enumerate(r.group):
                if b != a and b not in fresh:
                    planning.planners[b].adopt(planning.planners[a])
                    fresh[b] = AgentPlan(r.plan.paths[i], r.plan, r.group, 0.0, 0.0, True, i)
        for a, r in fresh.items():
            planning.agent_plans[a] = r
            planning.agent_step_plan[a] = k
        rounds = planning.agent_plans
        times = [r.planning_time_s for r in fresh.values() if not r.shared]
        cpu = [r.planning_cpu_s for r in fresh.values() if not r.shared]
        p = Plan(tuple(r.path for r in rounds),
                 float(np.mean([r.plan.value or 0.0 for r in rounds])),
                 {"groups": [list(r.group) for r in rounds], "shared": [r.shared for r in rounds],
                  "monitors": [r.own("monitors") for r in rounds],
                  "cells": [r.own("cells") for r in rounds], "planned": sorted(fresh)})
        timing = {"planning_time_s": float(np.mean(times)), "planning_cpu_s": float(np.mean(cpu)),
                  "agent_planning_time_s": times, "agent_planning_cpu_s": cpu}
        return PlanRound(p, tuple(sorted(fresh)), tuple(int(b) for b in planning.agent_step_plan),
                         timing, tuple(rounds))

    planning.plan = plan


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--kind", default="evasive")
    ap.add_argument("--planner", default="cooperative")
    ap.add_argument("--lc", default="inf")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--m", type=int, default=3)
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--speed", type=float, default=2.5)
    ap.add_argument("--ps", type=float, default=0.8)
    ap.add_argument("--duration", type=float, default=200.0)
    ap.add_argument("--intervention", default="none")
    ap.add_argument("--tag", default=None)
    a = ap.parse_args()
    tag = a.tag or f"{a.kind}_{a.planner}_m{a.m}n{a.n}_L{a.lc}_s{a.seed}_{a.intervention}"
    sc = load_scenario(EX[a.kind], overrides_for(a))
    loop = MissionLoop(sc, seed=a.seed)
    tg, planning, grid = loop.targets, loop.planning, loop.grid
    lc = math.inf if a.lc == "inf" else float(a.lc)
    ivs = set(a.intervention.split("+"))
    if "share_plans" in ivs:
        install_share_plans(loop)
    if "full_groups" in ivs:  # plan with every pursuer, wherever it is (maps still as the range)
        planning.team.comm_range = math.inf
    if "replan_all" in ivs:  # own states, but every agent replans whenever any is due
        orig_due = planning.due

        def due(k, targets):
            trig = orig_due(k, targets)
            if trig is not None and planning._due is not None:
                planning._due = list(range(len(planning.planners)))
            return trig

        planning.due = due

    rounds: list[dict] = []  # every agent plan: step, agent, group, its joint plan's paths
    orig_plan = planning.plan

    def plan_hook(trigger, k, poses, targets):
        pr = orig_plan(trigger, k, poses, targets)
        for ag in pr.planned:
            r = pr.agent_plans[ag] if pr.agent_plans is not None else None
            if r is None:
                continue
            rounds.append({"k": k, "agent": ag, "group": list(r.group), "shared": bool(r.shared),
                           "trigger": trigger, "cpu": float(r.planning_cpu_s),
                           "wall": float(r.planning_time_s),
                           "paths": list(r.plan.paths),
                           "monitors": r.own("monitors") if a.kind == "random" else []})
        return pr

    planning.plan = plan_hook

    steps = loop.n_steps
    m = sc.agents.count
    group_sizes = np.zeros((steps + 1, m), dtype=np.int64)
    map_extra = []  # evasive: sum over agents of own-map cells minus pseudo's, per step
    pseudo_u = []
    agent_known = []  # random: per step, per agent number of targets known in its own state
    seen_by = []  # per step (m, n): target inside agent's footprint

    def share_maps():
        if "shared_maps" in ivs and tg.agent_maps:
            for b in range(m):
                tg.agent_maps[b] = tg.maps.copy()

    def on_step():
        k = loop.step_index
        pos = loop.poses[:, :2]
        g = neighbours(pos, lc)
        group_sizes[k] = [len(x) for x in g]
        centres = grid.sensing_centres(pos)
        inside = np.stack([grid.in_footprint(tg.true_cells, centres[[b]]) for b in range(m)])
        seen_by.append(inside)
        if a.kind == "evasive":
            pu = int(tg.maps.maps.sum())
            pseudo_u.append(pu)
            if tg.agent_maps:
                map_extra.append([int(mp.maps.sum()) - pu for mp in tg.agent_maps])
        else:
            st = tg.states
            if st is not None and not st.shared:
                agent_known.append([int(t.known.sum()) for t in st.tracks])

    t0 = time.perf_counter()
    loop.start()
    on_step()
    while not loop.done:
        trig = loop.step()
        share_maps()  # before this step's replan (its triggers were computed in step())
        if trig is not None and not loop.done:
            loop.replan(trig)
        on_step()
    wall = time.perf_counter() - t0
    loop.close()
    summ = loop.summary(wall)
    poses = loop.pose_hist[: loop.step_index + 1]
    K = loop.step_index
    H = round(sc.planner.horizon / sc.time.dt)
    out: dict = {"tag": tag, "args": vars(a), "wall_s": wall}
    for key in ("average_reward", "average_uncertainty", "mean_known", "detections", "losses",
                "redetections", "replans", "replans_by_trigger", "escapes", "evader_replans"):
        if key in summ:
            out[key] = summ[key]
    out["planning_cpu_mean"] = summ["planning_cpu_s"].get("mean")
    out["agent_plans"] = len(rounds)
    out["agent_plans_computed"] = sum(not r["shared"] for r in rounds)
    gs = [len(r["group"]) for r in rounds]
    out["group_size_per_plan_mean"] = float(np.mean(gs)) if gs else None
    out["group_size_per_plan_hist"] = {int(s): int(c) for s, c in zip(*np.unique(gs, return_counts=True))}
    comp = [r for r in rounds if not r["shared"]]
    by = {}
    for r in comp:
        by.setdefault(len(r["group"]), []).append(r["cpu"])
    out["cpu_per_plan_by_group_size"] = {int(s): [float(np.mean(v)), len(v)] for s, v in sorted(by.items())}
    out["group_size_per_step_mean"] = float(group_sizes[1:K + 1].mean())
    out["agent_steps_alone_frac"] = float((group_sizes[1:K + 1] == 1).mean())
    # pairwise distances
    d = np.hypot(*(poses[1:, :, None, :2] - poses[1:, None, :, :2]).transpose(3, 0, 1, 2))
    iu = np.triu_indices(m, 1)
    pd_ = d[:, iu[0], iu[1]]
    out["pair_dist_mean"] = float(pd_.mean())
    out["pair_within_Lc_frac"] = float((pd_ <= lc).mean()) if not math.isinf(lc) else 1.0
    out["pair_within_30_frac"] = float((pd_ <= 30).mean())
    out["pair_within_50_frac"] = float((pd_ <= 50).mean())
    out["pair_within_10_frac"] = float((pd_ <= 10).mean())
    # footprint redundancy: per step, share of the agents' footprint cells that another also covers
    cij = np.stack([grid.centres_ij(grid.sensing_centres(poses[s, :, :2])) for s in range(1, K + 1)])
    dx = np.abs(cij[:, :, None, 0] - cij[:, None, :, 0])
    dy = np.abs(cij[:, :, None, 1] - cij[:, None, :, 1])
    w = 2 * grid.k + 1
    ov = np.clip(w - dx, 0, None) * np.clip(w - dy, 0, None) / (w * w)
    out["footprint_pair_overlap_mean"] = float(ov[:, iu[0], iu[1]].mean())
    # cells swept per 10 s window (50 steps) by >= 2 agents, share of cells swept
    win = 50
    red, uni = [], []
    for s0 in range(1, K + 1 - win + 1, win):
        sw = []
        for b in range(m):
            cells = grid.footprint_union(grid.sensing_centres(poses[s0:s0 + win, b, :2]))
            sw.append(set(int(c) for c in cells))
        allc = set().union(*sw)
        multi = sum(1 for c in allc if sum(c in s for s in sw) >= 2)
        red.append(multi / max(1, len(allc)))
        uni.append(len(allc))
    out["window10s_cells_swept_mean"] = float(np.mean(uni))
    out["window10s_multi_swept_frac"] = float(np.mean(red))
    # sensing duplication: a target inside >= 2 agents' footprints at once
    sb = np.stack(seen_by[1:K + 1])  # (K, m, n)
    cnt = sb.sum(axis=1)
    out["target_steps_seen"] = int((cnt >= 1).sum())
    out["target_steps_seen_by_2plus"] = int((cnt >= 2).sum())
    out["dup_seen_frac"] = float((cnt >= 2).sum() / max(1, (cnt >= 1).sum()))
    # plan fidelity: for each agent plan with teammates, did the teammates fly what it assumed?
    if rounds:
        next_plan = {}
        fid, _fid_w, notflown = [], [], 0
        tot = 0
        for idx in range(len(rounds) - 1, -1, -1):
            r = rounds[idx]
            nxt = next_plan.get(r["agent"], K + 1)
            next_plan[r["agent"]] = r["k"]
            r["valid_until"] = nxt
        for r in rounds:
            if len(r["group"]) < 2:
                continue
            span = min(H, r["valid_until"] - r["k"], K - r["k"])
            if span <= 0:
                continue
            assumed = planned_cells(grid, r["paths"], sc.time.dt, span)  # (span, |G|)
            aij = np.stack([grid.centres_ij(assumed[:, i]) for i in range(len(r["group"]))], axis=1)
            for i, b in enumerate(r["group"]):
                if b == r["agent"]:
                    continue
                act = grid.centres_ij(grid.sensing_centres(poses[r["k"] + 1:r["k"] + 1 + span, b, :2]))
                o = (np.clip(w - np.abs(aij[:, i, 0] - act[:, 0]), 0, None)
                     * np.clip(w - np.abs(aij[:, i, 1] - act[:, 1]), 0, None)) / (w * w)
                fid.append(float(o.mean()))
                tot += span
                notflown += int((o < 0.5).sum())
        out["teammate_assumption_pairs"] = len(fid)
        out["teammate_footprint_overlap_mean"] = float(np.mean(fid)) if fid else None
        out["teammate_steps_not_flown_frac"] = notflown / tot if tot else None
    if a.kind == "evasive":
        pu = np.array(pseudo_u[1:K + 1], dtype=float)
        if map_extra:
            me = np.array(map_extra[1:K + 1], dtype=float)
            out["own_map_extra_cells_mean"] = float(me.mean())
            out["own_map_extra_rel"] = float(me.mean() / max(1e-9, pu.mean()))
        out["pseudo_cells_mean"] = float(pu.mean())
    else:
        if agent_known:
            ak = np.array(agent_known[1:K + 1], dtype=float)
            out["agent_known_mean"] = float(ak.mean())
        # intention duplication: two agents' current plans monitor the same target
        cur = [None] * m
        ri = 0
        dup_first, dup_any, steps_with2 = 0, 0, 0
        rounds_sorted = sorted(rounds, key=lambda r: r["k"])
        for s in range(0, K + 1):
            while ri < len(rounds_sorted) and rounds_sorted[ri]["k"] <= s:
                cur[rounds_sorted[ri]["agent"]] = rounds_sorted[ri]["monitors"]
                ri += 1
            if s == 0:
                continue
            firsts = [c[0] for c in cur if c]
            sets = [set(c) for c in cur if c]
            if len(firsts) >= 2:
                steps_with2 += 1
            if len(firsts) != len(set(firsts)):
                dup_first += 1
            if any(sets[i] & sets[j] for i in range(len(sets)) for j in range(i + 1, len(sets))):
                dup_any += 1
        out["plan_first_monitor_dup_frac"] = dup_first / K
        out["plan_any_monitor_dup_frac"] = dup_any / K
        out["plans_monitoring_2plus_frac"] = steps_with2 / K
        mons = [len(r["monitors"]) for r in rounds]
        out["monitors_per_plan_mean"] = float(np.mean(mons)) if mons else None
    trig = {}
    for r in rounds:
        trig[r["trigger"]] = trig.get(r["trigger"], 0) + 1
    out["agent_plans_by_trigger"] = trig
    RUNS.mkdir(parents=True, exist_ok=True)
    (RUNS / f"{tag}.json").write_text(json.dumps(out, indent=1, default=float))
    print(json.dumps({k: v for k, v in out.items() if k != "args"}, default=float))


if __name__ == "__main__":
    main()
