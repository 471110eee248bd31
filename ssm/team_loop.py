"""The closed loops with several UAVs planning for themselves (thesis chapter 6).

Each agent keeps its own subjective state, fed with the current measurements of the agents
within ``agents.comm_range`` (section 6.5), has its own planner instance and flies only its
own part of what it planned (:mod:`ssm.team`). The mission is scored on the pseudo agent's
state, which receives every measurement: probability maps and known targets for randomly
moving targets (:class:`TeamMissionLoop`), occupancy maps for evasive ones
(:class:`TeamEvasiveMissionLoop`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from ssm.communication import SubjectiveStates, combine, measure_each, neighbours
from ssm.occupancy import planned_cells, predicted_seen
from ssm.planners import TEAM_PLANNERS, make_planner
from ssm.planners.base import Plan
from ssm.sensor import NOT_SEEN
from ssm.simulation import EvasiveMissionLoop, MissionLoop, unpredicted
from ssm.team import AgentPlan, DistributedPlanning


def is_team_mission(scenario) -> bool:
    """Chapter 6 missions: several agents with a distributed planner."""
    return scenario.agents.count > 1 and scenario.planner.name in TEAM_PLANNERS


class _TeamRounds:
    """One planner instance per agent and the distributed planning round (mixin)."""

    @property
    def cooperative(self) -> bool:
        return self.scenario.planner.name == "cooperative"

    def _make_team(self) -> None:
        s = self.scenario
        # The joint planner's instances share the mission's planner seed: equal states must
        # give equal joint plans. Non-cooperative agents each get a stream of their own.
        seed = int(self.rngs["planner"].integers(2**63 - 1))
        self.planners = [
            make_planner(s, self.grid,
                         np.random.default_rng(seed if self.cooperative else [seed, a]))
            for a in range(s.agents.count)
        ]
        for p in self.planners:
            if hasattr(p, "own_only"):
                p.own_only = True  # each agent plans only for itself
        self.team = DistributedPlanning(self.planners, s.agents.comm_range)
        self.agent_plans: list[AgentPlan | None] = [None] * s.agents.count
        self.agent_step_plan = np.zeros(s.agents.count, dtype=np.int64)  # each one's last plan
        self._due: list[int] | None = None  # the agents the last step's trigger is for

    def _agents_due(self, t: float, contingency_of, periodic: str) -> str | None:
        """Each agent on its own (D50, D52): the agents due to replan at time ``t`` are those
        whose own view met a contingency (``contingency_of(a)``, or None) or whose T_p has
        passed since their own last plan (``periodic``); remembered for :meth:`replan`.
        Returns the round's trigger, a contingency before a period, or None."""
        period = self.scenario.planner.replan_period - 1e-9
        due: dict[int, str] = {}
        for a in range(len(self.agent_plans)):
            kind = contingency_of(a)
            if kind is None and t - self.agent_step_plan[a] * self.dt >= period:
                kind = periodic
            if kind is not None:
                due[a] = kind
        self._due = sorted(due) or None
        return next((k for k in due.values() if k != periodic), periodic if due else None)

    def _plan_round(self, trigger: str, state_of, agents: list[int] | None = None) -> Plan:
        """``agents`` (default: all) plan from their own states; the others keep flying
        what they planned last."""
        fresh = self.team.plan(self.poses[:, :2], state_of, agents)
        for a, r in fresh.items():
            self.vehicles[a].follow(r.path)
            self.agent_plans[a] = r
            self.agent_step_plan[a] = self.step_index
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
        self.plan, self.t_plan = plan, self.time
        if hasattr(self, "tracks"):  # random targets: the pseudo agent's P_u
            self._log_belief(self.maps.unknown_map(self.tracks.known))
        self.log.emit({
            "t": round(self.time, 6), "event": "replan", "trigger": trigger,
            "planning_time_s": float(np.mean(times)),  # what each planning agent spends
            "planning_cpu_s": float(np.mean(cpu)),
            "agent_planning_time_s": times, "agent_planning_cpu_s": cpu, "value": plan.value,
            "paths": [np.round(p.points, 3) for p in plan.paths], **plan.info,
        })
        return plan


class TeamMissionLoop(_TeamRounds, MissionLoop):
    """Randomly moving targets (sections 6.2 and 6.5)."""

    def __init__(self, scenario, **kwargs: Any) -> None:
        super().__init__(scenario, **kwargs)
        s = scenario
        self.states = SubjectiveStates(self.table, s.targets.count, self.grid,
                                       s.belief.loss_threshold, s.agents.count,
                                       s.agents.comm_range)
        # the pseudo agent's state is the mission's (reward, trace, events)
        self.maps, self.tracks = self.states.pseudo_maps, self.states.pseudo_tracks
        if s.targets.prior == "known":
            self.states.start_known(self.true_cells)
        self._make_team()

    def _sense(self, t: float) -> list[dict[str, Any]]:
        if self.step_index > 0:
            self.states.predict_agents()  # the pseudo agent's maps: in MissionLoop.step
        agent_cells = self.grid.sensing_centres(self.poses[:, :2])
        ms = measure_each(self.grid, self.sensor, self.true_cells, agent_cells,
                          self.rngs["sensor"])
        events = self.states.update(t, ms, self.poses[:, :2], self.sensor)
        inside = self.grid.in_footprint(self.true_cells, agent_cells)
        return self._event_records(t, events, agent_cells, inside)

    def _trigger(self, t: float, events: list[dict[str, Any]]) -> str | None:
        """Under a limited range each agent replans on the contingencies of its *own* state
        (its and its neighbours' current measurements) or T_p after its own last plan; the
        pseudo agent only scores (section 6.5; docs/decisions.md D50). With an unlimited
        range every state is the pseudo agent's, so all agents replan together (section
        6.4.1.1), as one agent does."""
        self._due = None
        if self.states.shared:
            return super()._trigger(t, events)
        own = self.states.agent_events
        return self._agents_due(
            t, lambda a: next((e.kind for e in own[a] if e.kind != "redetection"), None),
            "period")

    def replan(self, trigger: str) -> Plan:
        agents, self._due = self._due, None
        return self._plan_round(
            trigger,
            lambda a: self.planning_state(trigger, self.states.maps[a], self.states.tracks[a],
                                          self_index=a),
            agents)


class TeamEvasiveMissionLoop(_TeamRounds, EvasiveMissionLoop):
    """Evasive targets (section 6.3 with section 6.5's communication range): each pursuer
    keeps its own occupancy maps; the evaders know every pursuer's plan."""

    def __init__(self, scenario, **kwargs: Any) -> None:
        super().__init__(scenario, **kwargs)
        m, n = scenario.agents.count, scenario.targets.count
        self.agent_maps = [self.maps.copy() for _ in range(m)]
        # Each pursuer checks what its plan predicts against what it sees (section 5.6.1):
        # a cooperative one, its group's sightings along the joint plan it made for them; a
        # non-cooperative one, its own sensor along its own path, the only plan it knows
        # (D52). Cooperative pursuers with an unlimited range hold one state and one joint
        # plan, so they replan together on the mission's view; the others on their own.
        self.own_triggers = not (self.cooperative and math.isinf(scenario.agents.comm_range))
        self.agent_seen = np.zeros((m, n), dtype=bool)  # this step, as each one checks it
        self.agent_predicted = [np.zeros((0, n), dtype=bool) for _ in range(m)]
        self._make_team()

    def _measure(self, k: int):
        grid = self.grid
        agent_cells = grid.sensing_centres(self.poses[:, :2])
        ms = measure_each(grid, self.sensor, self.true_cells, agent_cells, self.rngs["sensor"])
        for a, group in enumerate(neighbours(self.poses[:, :2], self.scenario.agents.comm_range)):
            if k > 0:
                self.agent_maps[a].predict(k)  # the pseudo agent's maps: in step()
            d, _, r = combine([ms[b] for b in group])
            self.agent_maps[a].correct(d, r)
            self.agent_seen[a] = (r if self.cooperative else ms[a].reports) != NOT_SEEN
        delta, _, reports = combine(ms)
        inside = grid.in_footprint(self.true_cells, agent_cells)
        return agent_cells, delta, inside, reports

    def _replan_trigger(self, k: int, t: float) -> str | None:
        """Each pursuer replans on an unpredicted detection or evasion in what it checks
        (its group's reports against its joint plan, D50; its own sensor against its own
        path, D52) or T_p after its own last plan. Cooperative pursuers with an unlimited
        range hold one state and fly one joint plan, so they replan together on the
        mission's view."""
        self._due = None
        if not self.own_triggers:
            return super()._replan_trigger(k, t)
        return self._agents_due(
            t, lambda a: unpredicted(self.agent_seen[a], self.agent_predicted[a],
                                     k - int(self.agent_step_plan[a])),
            "horizon")

    def replan(self, trigger: str) -> Plan:
        agents, self._due = self._due, None
        plan = self._plan_round(
            trigger,
            lambda a: replace(self.planning_state(trigger, self.agent_maps[a]), self_index=a),
            agents)
        self._after_plan(plan)
        if self.own_triggers:
            for a in range(len(self.agent_maps)) if agents is None else agents:
                self.agent_predicted[a] = self._own_prediction(a)
        return plan

    def _mission_prediction(self, cells: np.ndarray) -> np.ndarray:
        # pursuers that replan on their own check their own predictions; the mission's
        # would be computed each round for nothing
        return self.predicted if self.own_triggers else super()._mission_prediction(cells)

    def _own_prediction(self, a: int) -> np.ndarray:
        """What pursuer a's new plan predicts, on its own maps: its group's sightings along
        the joint plan it made for them (cooperative), or its own along its own path."""
        r = self.agent_plans[a]
        paths = r.plan.paths if self.cooperative else (r.path,)
        cells = planned_cells(self.grid, paths, self.dt, self.horizon_steps)
        return predicted_seen(self.agent_maps[a], cells, self.step_index)

    def _planned_cells(self, plan: Plan) -> np.ndarray:
        """The pursuers' cells at the next H steps, each along the path it flies: a pursuer
        that did not replan in this round is part-way along its earlier one."""
        k, h = self.step_index, self.horizon_steps
        cols = []
        for a, r in enumerate(self.agent_plans):
            flown = k - int(self.agent_step_plan[a])
            cols.append(planned_cells(self.grid, [r.path], self.dt, flown + h)[flown:, 0])
        return np.stack(cols, axis=1)
