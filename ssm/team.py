"""Distributed planning for several UAVs (thesis sections 6.2.2 and 6.5).

Every agent has its own planner instance and plans from its own subjective state, with the
agents it can sense (those within L_c, eq. 6.14); it flies only its own part of the plan and
never receives another agent's plan. Agents whose states and previous joint plans are equal
compute equal joint plans (the cooperative planner is seeded by its state and starts also
from its previous plan, :mod:`ssm.planners.joint_memory`), so the loop computes such a plan
once and hands every one of those agents its own part and the memory of it: the same result,
without paying m times for it (docs/decisions.md); ``tests/ssm/test_cooperative.py`` checks
that separate instances agree.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from ssm.communication import neighbours
from ssm.planners.base import Plan, Planner, PlanningState, timed_plan
from ssm.vehicle import WaypointPath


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

