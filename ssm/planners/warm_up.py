"""Compiling the planning kernels before the first plan is timed (the registry calls
:func:`warm_up_kernels` when it makes a compiled planner)."""

from __future__ import annotations

import numpy as np

from ssm.planners import kernels
from ssm.planners.base import PlanningState
from ssm.planners.policies import FSOAPlanner, HybridPlanner, ReactivePlanner, Schedule

_WARM: set[str] = set()  # the target kinds whose kernels this process has ready


def warm_up_kernels(kind: str = "random") -> None:
    """Compile the planning kernels of the planners for targets of ``kind`` (random:
    chapter 4 and 6.2; evasive: chapter 5 and 6.3), or load them from numba's cache, once per
    process and before any plan is timed: the first plan's planning time is then the
    planner's, not the compiler's (a fresh installation compiles for 20-35 s; even loading
    the evasive kernel from the cache took 0.1 s of a first plan)."""
    if kind in _WARM:
        return
    if kind == "evasive":
        _warm_up_evasive()
    else:
        _warm_up_random()
    _WARM.add(kind)


def _warm_up_random() -> None:
    # the Python annealing loop (hybrid) calls the shared schedule and acceptance test
    kernels.temperature(1.0, 0.1, 0, 2)
    kernels.downhill_accepted(0.0, 1.0, 1.0, 0.5)
    from ssm.grid import Grid
    from ssm.planners.base import KnownTarget
    from ssm.planners.cooperative import CooperativePlanner

    grid = Grid(5, 5, 4.0, 2)
    rng = np.random.default_rng(0)
    tiny = Schedule(2, 0.05, 0.0005)
    state = PlanningState(
        time=0.0, grid=grid, dt=0.2, horizon=1.0, speed=20.0,
        positions=np.array([[2.0, 2.0], [18.0, 18.0]]), headings=np.zeros(2),
        p_unknown=np.full(grid.n_cells, 0.01), known=(KnownTarget(0, 12, 0.0, 1.0),),
        degrade=np.ones(8))
    solo = state.restricted_to((0,))
    for r in (0.0, 5.0):  # the agile and the vehicle path model (D63)
        FSOAPlanner(tiny, 0.05, rng, turn_radius=r).plan(solo)
        ReactivePlanner(tiny, 0.05, rng, 2, turn_radius=r).plan(solo)
        HybridPlanner(tiny, 0.05, rng, 1, (2,), tiny, start_iterations=2,
                      turn_radius=r).plan(solo)
        CooperativePlanner(tiny, 0.05, rng, 2, turn_radius=r).plan(state)


def _warm_up_evasive() -> None:
    # one joint plan compiles the one annealing kernel that every evasive planner shares
    from ssm.grid import Grid
    from ssm.occupancy import OccupancyMaps, OccupancyModel
    from ssm.planners.dynamic import DynamicPlanner, EvasivePlanningState, JointDynamicPlanner

    grid = Grid(5, 5, 4.0, 2)
    maps = OccupancyMaps.at_cells(OccupancyModel(grid, 2), [12, 3])
    state = EvasivePlanningState(
        time=0.0, grid=grid, dt=0.2, horizon=1.0, speed=20.0,
        positions=np.array([[2.0, 2.0], [18.0, 18.0]]), headings=np.zeros(2),
        p_unknown=maps.maps.any(axis=0).astype(float), known=(), degrade=np.ones(1),
        trigger="initial", maps=maps, step=0)
    tiny = Schedule(2, 0.3, 0.003)
    rng = np.random.default_rng(0)
    for r in (0.0, 5.0):  # the agile and the vehicle path model (D63, D65)
        JointDynamicPlanner(tiny, rng, independent=tiny, turn_radius=r).plan(state)
        DynamicPlanner(tiny, rng, turn_radius=r).plan(state.restricted_to((0,)))
