"""Who plans, and when: one planner for every agent (chapters 4 and 5, and a team planned
centrally), or each agent for itself (thesis sections 6.2.2 and 6.5).

:class:`CentralPlanning` plans every agent's path from the mission's state. With
:class:`TeamPlanning` every agent has its own planner instance and plans from its own
subjective state, with the agents it can sense (those within L_c, eq. 6.14); it flies only
its own part of the plan and never receives another agent's plan. Agents whose states and
previous joint plans are equal compute equal joint plans (the cooperative planner is seeded
by its state and starts also from its previous plan, :mod:`ssm.planners.joint_memory`), so
the loop computes such a plan once and hands every one of those agents its own part and the
memory of it: the same result, without paying m times for it (docs/decisions.md);
``tests/ssm/test_cooperative.py`` checks that separate instances agree.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from ssm.communication import neighbours
from ssm.grid import Grid
from ssm.planners import TEAM_PLANNERS, make_planner
from ssm.planners.base import Plan, Planner, PlanningState, timed_plan
from ssm.scenario import Scenario
from ssm.vehicle import WaypointPath


class TargetView(Protocol):
    """What a planning rule asks of the target model (:mod:`ssm.random_targets`,
    :mod:`ssm.evasive_targets`; the loop asks more of it)."""

    periodic: str
    replans_together: bool

    def contingency(self, agent: int | None, steps_since_plan: int) -> str | None: ...

    def planning_state(self, trigger: str, k: int, poses: np.ndarray,
                       agent: int | None = None) -> PlanningState: ...


@dataclass(frozen=True)
class PlanRound:
    """One planning round: the mission's plan (every agent's current path), which agents
    planned, the step each agent's path began, and what planning cost."""

    plan: Plan  # its paths: every agent's current one
    planned: tuple[int, ...]
    began: tuple[int, ...]
    timing: dict[str, Any]  # the replan event's timing fields
    agent_plans: tuple[AgentPlan, ...] | None = None  # each agent's own round (a team)


@dataclass(frozen=True)
class AgentPlan:
    """What one agent got from planning: its path, the plan it came from (with the joint
    parts it does not fly), the agents it planned with and the time planning took."""

    path: WaypointPath
    plan: Plan
    group: tuple[int, ...]
    planning_time_s: float
    planning_cpu_s: float  # CPU time of the planning thread (not inflated by other load)
    shared: bool  # the same joint plan as an agent planned before it in this round
    index: int  # this agent's place in ``group`` and in ``plan.paths``

    def own(self, key: str) -> list:
        """This agent's part of a per-agent entry of the plan's info (e.g. monitors)."""
        parts = self.plan.info.get(key)
        if isinstance(parts, list) and self.index < len(parts):
            return parts[self.index]
        return []


class DistributedPlanning:
    def __init__(self, planners: Sequence[Planner], comm_range: float) -> None:
        self.planners = list(planners)
        self.comm_range = comm_range

    def plan(self, positions: np.ndarray, state_of: Callable[[int], PlanningState],
             agents: Sequence[int] | None = None) -> dict[int, AgentPlan]:
        """One planning round of ``agents`` (default: every agent), by agent:
        ``state_of(a)`` is agent a's own subjective state (all agents' positions in it; only
        those in range are kept)."""
        groups = neighbours(positions, self.comm_range)
        done: dict[object, tuple[Plan, float, float, Planner]] = {}
        out = {}
        for a in range(len(groups)) if agents is None else agents:
            group = groups[a]
            state = state_of(a)
            state = state.restricted_to(group) if len(group) < state.n_agents else state
            planner = self.planners[a]
            key = getattr(planner, "memo_key", lambda s: None)(state)
            shared = key is not None and key in done
            if shared:
                plan, elapsed, cpu, source = done[key]
                planner.adopt(source)  # remember the plan as if it had computed it
            else:
                plan, elapsed, cpu = timed_plan(planner, state)
                if key is not None:
                    done[key] = (plan, elapsed, cpu, planner)
            i = state.self_index
            out[a] = AgentPlan(plan.paths[i], plan, group, elapsed, cpu, shared, i)
        return out


def is_team_mission(scenario: Scenario) -> bool:
    """Chapter 6 missions: several agents with a distributed planner."""
    return scenario.agents.count > 1 and scenario.planner.name in TEAM_PLANNERS


def _period_passed(t: float, began: int, dt: float, replan_period: float) -> bool:
    return t - began * dt >= replan_period - 1e-9


class CentralPlanning:
    """One planner plans every agent's path from the mission's state; it replans on the
    mission's contingency or once T_p has passed since its last plan (sections 4.5.1,
    5.6.1)."""

    subjective = False  # every agent flies what one planner planned from the mission's state

    def __init__(self, planner: Planner, n_agents: int, replan_period: float,
                 dt: float) -> None:
        self.planner = planner
        self.planners = [planner]
        self.n_agents, self.replan_period, self.dt = n_agents, replan_period, dt
        self.last_step = 0

    def due(self, k: int, targets: TargetView) -> str | None:
        """The trigger at step k: the mission's contingency, or the periodic one T_p after
        the last plan; None if no replan is due."""
        contingency = targets.contingency(None, k - self.last_step)
        if contingency is not None:
            return contingency
        if _period_passed(k * self.dt, self.last_step, self.dt, self.replan_period):
            return targets.periodic
        return None

    def plan(self, trigger: str, k: int, poses: np.ndarray, targets: TargetView) -> PlanRound:
        """Every agent's path, planned from the mission's state at step k."""
        state = targets.planning_state(trigger, k, poses)
        plan, elapsed, cpu = timed_plan(self.planner, state)
        if len(plan.paths) != self.n_agents:
            raise RuntimeError(
                f"planner returned {len(plan.paths)} paths for {self.n_agents} agents")
        self.last_step = k
        return PlanRound(plan, tuple(range(self.n_agents)), (k,) * self.n_agents,
                         {"planning_time_s": elapsed, "planning_cpu_s": cpu})


class TeamPlanning:
    """Each agent plans for itself with its own planner instance (chapter 6): from its own
    subjective state, with the agents within L_c, and flies only its own part. Agents that
    share one state replan together (as one planner does); otherwise each one replans on
    its own contingency or T_p after its own last plan (D50, D52)."""

    subjective = True  # every agent plans from its own state (section 6.5)

    def __init__(self, planners: Sequence[Planner], comm_range: float, replan_period: float,
                 dt: float) -> None:
        self.planners = list(planners)
        self.team = DistributedPlanning(self.planners, comm_range)
        self.replan_period, self.dt = replan_period, dt
        m = len(self.planners)
        self.agent_plans: list[AgentPlan | None] = [None] * m
        self.agent_step_plan = np.zeros(m, dtype=np.int64)  # each one's last plan
        self._due: list[int] | None = None  # the agents the last step's trigger is for

    def due(self, k: int, targets: TargetView) -> str | None:
        """The round's trigger at step k (a contingency before the periodic one), or None;
        remembers which agents are due. Agents that share one state replan together on the
        mission's view; the others each on their own contingency or T_p after their own
        last plan (D50, D52)."""
        t, periodic = k * self.dt, targets.periodic
        self._due = None
        if targets.replans_together:
            last = int(self.agent_step_plan.max())
            return targets.contingency(None, k - last) or (
                periodic if _period_passed(t, last, self.dt, self.replan_period) else None)
        due: dict[int, str] = {}
        for a in range(len(self.agent_plans)):
            began = int(self.agent_step_plan[a])
            kind = targets.contingency(a, k - began)
            if kind is None and _period_passed(t, began, self.dt, self.replan_period):
                kind = periodic
            if kind is not None:
                due[a] = kind
        self._due = sorted(due) or None
        return next((x for x in due.values() if x != periodic), periodic if due else None)

    def plan(self, trigger: str, k: int, poses: np.ndarray, targets: TargetView) -> PlanRound:
        """The agents due (all after a joint trigger) plan from their own states; the
        others keep flying what they planned last."""
        agents, self._due = self._due, None
        fresh = self.team.plan(poses[:, :2],
                               lambda a: targets.planning_state(trigger, k, poses, agent=a),
                               agents)
        for a, r in fresh.items():
            self.agent_plans[a] = r
            self.agent_step_plan[a] = k
        rounds = self.agent_plans
        times = [r.planning_time_s for r in fresh.values()]
        cpu = [r.planning_cpu_s for r in fresh.values()]
        plan = Plan(
            tuple(r.path for r in rounds),
            float(np.mean([r.plan.value or 0.0 for r in rounds])),
            {"groups": [list(r.group) for r in rounds], "shared": [r.shared for r in rounds],
             "monitors": [r.own("monitors") for r in rounds],
             "cells": [r.own("cells") for r in rounds],
             "planned": sorted(fresh)},  # the agents that planned (the others keep their paths)
        )
        timing = {"planning_time_s": float(np.mean(times)),  # what each planning agent spends
                  "planning_cpu_s": float(np.mean(cpu)),
                  "agent_planning_time_s": times, "agent_planning_cpu_s": cpu}
        return PlanRound(plan, tuple(fresh), tuple(int(b) for b in self.agent_step_plan),
                         timing, tuple(rounds))


def planning_for(scenario: Scenario, grid: Grid, rng: np.random.Generator,
                 turn_radius: float) -> CentralPlanning | TeamPlanning:
    """The scenario's planning rule, with its planner instances (``rng``: the mission's
    planner stream; ``turn_radius``: the vehicle path model's, 0 for agile)."""
    s = scenario
    m, period, dt = s.agents.count, s.planner.replan_period, s.time.dt
    if not is_team_mission(s):
        return CentralPlanning(make_planner(s, grid, rng, turn_radius), m, period, dt)
    # The team's seed is drawn after what one planner for the whole team takes from the
    # stream at construction (the cooperative planner's salt): the committed chapter 6
    # stores were made so, and replay bit for bit (tests/ssm/test_store_replay.py).
    make_planner(s, grid, rng, turn_radius)
    # The joint planner's instances share the mission's planner seed: equal states must give
    # equal joint plans. Non-cooperative agents each get a stream of their own.
    seed = int(rng.integers(2**63 - 1))
    cooperative = s.planner.name == "cooperative"
    planners = [make_planner(s, grid, np.random.default_rng(seed if cooperative else [seed, a]),
                             turn_radius) for a in range(m)]
    for p in planners:
        if hasattr(p, "own_only"):
            p.own_only = True  # each agent plans only for itself
    return TeamPlanning(planners, s.agents.comm_range, period, dt)
