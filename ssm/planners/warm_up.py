"""Compiling the planning kernels before the first plan is timed (the registry calls
:func:`warm_up_kernels` when it makes a compiled planner), and ahead of time:
``python -m ssm.planners.warm_up`` compiles every kernel into numba's cache (``make`` runs
it when it installs), so that no run compiles (docs/performance.md "First run")."""

from __future__ import annotations

import sys
import time

import numpy as np

from ssm.planners import jit, kernels
from ssm.planners.base import PlanningState
from ssm.planners.policies import FSOAPlanner, HybridPlanner, ReactivePlanner, Schedule

_WARM: set[str] = set()  # the target kinds whose kernels this process has ready
KINDS = ("random", "evasive")


def warm_up_kernels(kind: str = "random") -> None:
    """Compile the planning kernels of the planners for targets of ``kind`` (random:
    chapter 4 and 6.2; evasive: chapter 5 and 6.3), or load them from numba's cache, once per
    process and before any plan is timed: the first plan's planning time is then the
    planner's, not the compiler's (with an empty cache: about 50 s of one core for the
    random kind, 25-45 s for the evasive one; loading them from the cache 0.1-0.6 s)."""
    if kind in _WARM:
        return
    with jit.compile_turn(kind):  # processes that start cold at once compile it once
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


def cache_counts() -> tuple[int, int]:
    """(signatures loaded from numba's cache, signatures compiled) in this process so far,
    over every kernel."""
    from numba.core.registry import CPUDispatcher

    from ssm.planners import curve_kernels, evasive_kernels

    hits = misses = 0
    for module in (kernels, evasive_kernels, curve_kernels):
        for fn in vars(module).values():
            if isinstance(fn, CPUDispatcher):
                hits += sum(fn.stats.cache_hits.values())
                misses += sum(fn.stats.cache_misses.values())
    return hits, misses


def main(argv: list[str] | None = None) -> int:
    """``python -m ssm.planners.warm_up [KIND ...]``: compile the kernels of every planner
    for targets of each KIND (default: all) into numba's cache, or check that they are there;
    one line says what it did. Harmless where the cache cannot be written: nothing is
    compiled (each run then compiles what it uses)."""
    kinds = list(sys.argv[1:] if argv is None else argv) or list(KINDS)
    bad = [k for k in kinds if k not in KINDS]
    if bad:
        print(f"unknown target kind {', '.join(bad)}; allowed: {', '.join(KINDS)}",
              file=sys.stderr)
        return 2
    folder = jit.cache_dir(jit.KERNEL_SOURCES)
    if not jit.writable(folder):
        print(f"planning kernels not compiled ahead: their cache {folder} cannot be written "
              "(each run compiles the kernels it uses)")
        return 0
    t0 = time.perf_counter()
    took = []
    for kind in kinds:
        t = time.perf_counter()
        warm_up_kernels(kind)
        took.append(f"{kind} {time.perf_counter() - t:.1f} s")
    loaded, compiled = cache_counts()
    print(f"planning kernels ready in {time.perf_counter() - t0:.1f} s ({', '.join(took)}; "
          f"{compiled} signatures compiled, {loaded} loaded from the cache) in {folder}")
    return 0


if __name__ == "__main__":
    from ssm.planners import warm_up  # one module state, not a second copy named __main__

    sys.exit(warm_up.main())
