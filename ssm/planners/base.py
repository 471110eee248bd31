"""What a planner sees and returns (DESIGN.md: one ``plan(state) -> plan`` entry point).

The closed loop builds a :class:`PlanningState` from the current belief state s_t
(section 4.1: probability maps, known targets and their x_hat, the agents, the time) and
hands it to the planner, which returns one waypoint path per agent.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from ssm.grid import Grid
from ssm.vehicle import WaypointPath


@dataclass(frozen=True)
class KnownTarget:
    """A known target as the planner sees it: x_hat, the time since it was last detected and
    its current belief probability (eq. 3.14)."""

    target: int
    cell: int
    age: float
    belief: float


@dataclass(frozen=True, eq=False)
class PlanningState:
    time: float
    grid: Grid
    dt: float
    horizon: float  # T
    speed: float  # V_p
    positions: np.ndarray  # (m, 2) agent positions, m
    headings: np.ndarray  # (m,) course angles, rad
    p_unknown: np.ndarray  # P_u (eq. 3.7), one value per cell
    known: tuple[KnownTarget, ...]
    degrade: np.ndarray  # B*(s dT) for s = 0, 1, ... (section 3.4.2.2)
    trigger: str = "initial"  # why the loop plans now: initial, period, detection, loss
    self_index: int = 0  # which of ``positions`` is the agent doing the planning (chapter 6)
    agents: tuple[int, ...] | None = None  # the mission's ids of ``positions`` (None: 0..m-1)

    @property
    def horizon_steps(self) -> int:
        return round(self.horizon / self.dt)

    @property
    def n_agents(self) -> int:
        return len(self.positions)

    @property
    def agent_ids(self) -> tuple[int, ...]:
        """The mission's agent id of each entry of ``positions``."""
        return tuple(range(self.n_agents)) if self.agents is None else self.agents

    def restricted_to(self, agents: tuple[int, ...]) -> PlanningState:
        """The same state with only ``agents`` (e.g. those in communication range, eq.
        6.14); ``self_index`` follows the planning agent, which must be among them."""
        from dataclasses import replace

        idx = list(agents)
        if self.self_index not in idx:
            raise ValueError(f"agent {self.self_index} plans but is not in {agents}")
        ids = self.agent_ids
        return replace(self, positions=self.positions[idx].copy(),
                       headings=self.headings[idx].copy(), self_index=idx.index(self.self_index),
                       agents=tuple(ids[i] for i in idx))


@dataclass(frozen=True)
class Plan:
    """One waypoint path per agent, the planner's estimate of its objective value (the
    section 4.2 objective V, or None when the planner makes no estimate) and JSON-able
    details for events.jsonl (e.g. which vertices monitor which target)."""

    paths: tuple[WaypointPath, ...]
    value: float | None = None
    info: dict[str, Any] = field(default_factory=dict)


class Planner(Protocol):
    def plan(self, state: PlanningState) -> Plan: ...


def known_ages(state: PlanningState) -> np.ndarray:
    """Steps since each known target's last detection, round(age / dT)."""
    return np.array([round(kt.age / state.dt) for kt in state.known], dtype=np.int64)


def degrade_over(state: PlanningState, ages: np.ndarray) -> np.ndarray:
    """B*(s dT) (``state.degrade``) long enough for the oldest known target to the horizon's
    end, max(ages) + H + 2 steps; past its end it keeps its last value."""
    length = int(ages.max(initial=0)) + state.horizon_steps + 2
    d = np.asarray(state.degrade, dtype=float)
    return d if len(d) >= length else np.concatenate([d, np.full(length - len(d), d[-1])])


def timed_plan(planner: Planner, state: PlanningState) -> tuple[Plan, float, float]:
    """``planner.plan(state)`` with the wall time and the calling thread's CPU time it took
    (s). The CPU window lies inside the wall one, so the CPU time never exceeds the wall time
    by more than the clocks' resolution."""
    c0, cpu0 = time.perf_counter(), time.thread_time()
    plan = planner.plan(state)
    cpu = time.thread_time() - cpu0
    return plan, time.perf_counter() - c0, cpu


def path_through(start: np.ndarray, cells: list[int], grid: Grid, speed: float) -> WaypointPath:
    """A path from ``start`` through the centres of ``cells`` (at least one vertex is added:
    with no cells the vehicle is told to hold at its own cell centre)."""
    if not cells:
        cells = [grid.cell_at(float(start[0]), float(start[1]))]
    pts = np.vstack([np.asarray(start, dtype=float)[None, :], grid.centres[cells]])
    return WaypointPath(pts, speed)
