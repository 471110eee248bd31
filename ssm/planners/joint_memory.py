"""What a joint plan (chapter 6) is a function of, for the agent computing it: its subjective
state, the mission's planner salt and the joint plan it computed last.

An agent's planner starts each annealing run also from what is left of its previous joint
plan, the receding-horizon start the single-UAV planners already use (sections 4.4.2 and
5.5; docs/decisions.md D46). That previous plan is part of the agent's own memory, so two
agents compute the same joint plan when their states *and* their previous joint plans are
equal -- which holds at every round under full communication, because they start equal and
compute equal plans (section 6.2.2). :meth:`JointMemory.memo_key` therefore covers both.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from ssm.planners.base import PlanningState
from ssm.planners.model import PlanModel
from ssm.planners.policies import CAPACITY, _remaining


def state_seed(state: PlanningState, salt: int) -> int:
    """A seed that is a function of the subjective state only (and of the mission's
    planner ``salt``): equal states give equal seeds."""
    return int.from_bytes(state_digest(state, salt)[:4], "little") & 0x7FFFFFFF


def state_digest(state: PlanningState, salt: int) -> bytes:
    """SHA-256 of what a joint plan depends on in the state (not of which agent plans)."""
    h = hashlib.sha256()
    h.update(np.int64(salt).tobytes())
    h.update(np.float64(round(state.time, 9)).tobytes())
    h.update(np.ascontiguousarray(np.round(state.positions, 9)).tobytes())
    h.update(np.ascontiguousarray(state.p_unknown).tobytes())
    for kt in state.known:
        h.update(np.array([kt.target, kt.cell, round(kt.age, 9)]).tobytes())
    maps = getattr(state, "maps", None)  # evasive targets: every target's occupancy map
    if maps is not None:
        h.update(np.ascontiguousarray(maps.maps).tobytes())
        h.update(np.int64(getattr(state, "step", 0)).tobytes())
    return h.digest()


@dataclass(frozen=True, eq=False)
class PreviousJointPlan:
    """The joint plan an agent computed at ``time``: one candidate sequence of ``model``
    per planned agent, ``agents`` their mission ids."""

    time: float
    agents: tuple[int, ...]
    model: PlanModel
    seqs: tuple[np.ndarray, ...]

    def remainder(self, now: float, model: PlanModel, agents: tuple[int, ...]
                  ) -> list[np.ndarray] | None:
        """For each agent of ``model`` (mission ids ``agents``): the vertices of its previous
        route not reached by ``now``, as candidates of ``model``; an agent that was not in
        the previous plan, or has nothing left of it, gets its nearest tour. None when no
        agent has anything left."""
        out, any_left = [], False
        for j, g in enumerate(agents):
            rest = np.zeros(0, dtype=np.int64)
            if g in self.agents:
                i = self.agents.index(g)
                rest = _remaining((self.time, self.model.for_agent(i), self.seqs[i]), now,
                                  model.for_agent(j))
            any_left |= len(rest) > 0
            out.append(rest if len(rest) else model.for_agent(j).nearest_tour())
        return out if any_left else None

    def digest(self) -> bytes:
        """SHA-256 of everything :meth:`remainder` depends on."""
        h = hashlib.sha256()
        h.update(np.float64(round(self.time, 9)).tobytes())
        h.update(np.array(self.agents, dtype=np.int64).tobytes())
        m = self.model
        h.update(np.ascontiguousarray(np.round(np.column_stack([m.xs, m.ys]), 9)).tobytes())
        for seq in self.seqs:  # as cells and targets: what the next model maps them to
            h.update(np.int64(len(seq)).tobytes())
            h.update(np.ascontiguousarray(m.cand_cell[seq]).tobytes())
            h.update(np.ascontiguousarray(m.cand_kind[seq]).tobytes())
        h.update(np.array(m.targets, dtype=np.int64).tobytes())
        return h.digest()


class JointMemory:
    """The previous-plan memory of a joint planner (mixin): ``self.salt`` is the mission's
    planner salt, ``self.warm_start`` says whether the previous plan is a start."""

    salt: int
    warm_start: bool = True
    previous: PreviousJointPlan | None = None

    def memo_key(self, state: PlanningState) -> bytes:
        """Agents with equal keys compute equal joint plans (see :mod:`ssm.team`)."""
        key = state_digest(state, self.salt) + np.array(state.agent_ids, np.int64).tobytes()
        if self.warm_start and self.previous is not None:
            key += self.previous.digest()
        return key

    def adopt(self, other: JointMemory) -> None:
        """Take ``other``'s memory after taking its joint plan (equal memo keys): what this
        agent would have remembered had it computed that plan itself."""
        self.previous = other.previous

    def warm_starts(self, state: PlanningState, model: PlanModel) -> list[list[np.ndarray]]:
        """The previous joint plan's remainder as a start, each route cut to the kernels'
        capacity (an empty list if there is none)."""
        if not self.warm_start or self.previous is None:
            return []
        rest = self.previous.remainder(state.time, model, state.agent_ids)
        return [] if rest is None else [[r[:CAPACITY] for r in rest]]

    def remember(self, state: PlanningState, model: PlanModel,
                 seqs: list[np.ndarray]) -> None:
        self.previous = PreviousJointPlan(state.time, state.agent_ids, model,
                                          tuple(np.asarray(s, dtype=np.int64) for s in seqs))
