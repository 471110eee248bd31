"""A reference plan, timed beside every mission of a sweep, so that planning times from
different machines (or one machine whose speed changed during a sweep) compare through
ratios (issue 49, "timing tables in CPU time with a same-run reference planner").

The reference is one fixed plan of the thesis's chapter 4 case study (section 4.5.1: 25 x 25
cells of 4 m, a 5 x 5 footprint, T = 10 s at dT = 0.2 s, V_p = 20 m/s, p_s = 0.8): the
heuristic reactive planner at its defaults (150 iterations, 16 rollouts) from a fixed belief
state with three known targets and two unknown, its random numbers seeded. Its CPU time on
the planning thread (``time.thread_time``, as the planners' own ``planning_cpu_s``) is the
median of five plans.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

REPEATS = 5


def _state():
    from ssm.belief import degrade_function
    from ssm.grid import Grid
    from ssm.planners.base import KnownTarget, PlanningState

    grid = Grid(25, 25, 4.0, 2)
    known = (KnownTarget(0, 3 * 25 + 4, 2.0, 0.9), KnownTarget(1, 20 * 25 + 18, 6.0, 0.6),
             KnownTarget(2, 12 * 25 + 21, 0.4, 1.0))
    p_unknown = np.full(grid.n_cells, 2.0 / grid.n_cells)  # two targets not yet found
    return PlanningState(
        time=40.0, grid=grid, dt=0.2, horizon=10.0, speed=20.0,
        positions=np.array([[48.0, 52.0]]), headings=np.array([0.3]),
        p_unknown=p_unknown, known=known, degrade=degrade_function(grid, 0.8, 60))


def reference_plan_cpu_s() -> float:
    """CPU seconds of the reference plan on this machine now (the median of five)."""
    from ssm.planners.policies import ReactivePlanner, Schedule
    from ssm.planners.warm_up import warm_up_kernels

    warm_up_kernels("random", "reactive", False)
    state = _state()
    times = []
    for i in range(REPEATS):
        planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05,
                                  np.random.default_rng(i), 16)
        t0 = time.thread_time()
        planner.plan(state)
        times.append(time.thread_time() - t0)
    return statistics.median(times)
