"""Compiling the planning kernels before the first plan is timed (the registry calls
:func:`warm_up_kernels` when it makes a compiled planner), and ahead of time:
``python -m ssm.planners.warm_up`` compiles every kernel into numba's cache (``make`` runs
it when it installs), so that no run compiles (docs/performance.md "First run")."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

import numpy as np

from ssm.planners import jit, kernels
from ssm.planners.base import PlanningState
from ssm.planners.policies import FSOAPlanner, HybridPlanner, ReactivePlanner, Schedule

# the warm-up plans (below) this process has made, with the curved path model or not
_WARM: set[tuple[Callable[[float], None], bool]] = set()
KINDS = ("random", "evasive")
PATH_MODELS = (False, True)  # the agile and the vehicle path model (D63, D65)


def warm_up_kernels(kind: str = "random", planner: str | None = None,
                    curved: bool | None = None) -> None:
    """Compile the planning kernels of ``planner`` (default: every compiled planner) for
    targets of ``kind`` (random: chapter 4 and 6.2; evasive: chapter 5 and 6.3) and for the
    ``curved`` (vehicle) or straight (agile) path model (default: both), or load them from
    numba's cache, once per process and before any plan is timed: the first plan's planning
    time is then the planner's, not the compiler's (with an empty cache: about 50 s of one
    core for every random kind's planner, 25-45 s for the evasive ones; loading one
    planner's from the cache 0.1-0.3 s, all of them 0.5-0.7 s)."""
    plans = _PLANS[kind]
    names = tuple(plans) if planner is None else (planner,)
    models = PATH_MODELS if curved is None else (curved,)
    todo = {(plans[n], c) for n in names if n in plans for c in models} - _WARM
    if not todo:
        return
    with jit.compile_turn(kind):  # processes that start cold at once compile it once
        for plan, c in sorted(todo, key=lambda t: (t[0].__name__, t[1])):
            plan(5.0 if c else 0.0)
            _WARM.add((plan, c))


def _random_state() -> PlanningState:
    from ssm.grid import Grid
    from ssm.planners.base import KnownTarget

    grid = Grid(5, 5, 4.0, 2)
    return PlanningState(
        time=0.0, grid=grid, dt=0.2, horizon=1.0, speed=20.0,
        positions=np.array([[2.0, 2.0], [18.0, 18.0]]), headings=np.zeros(2),
        p_unknown=np.full(grid.n_cells, 0.01), known=(KnownTarget(0, 12, 0.0, 1.0),),
        degrade=np.ones(8))


_TINY = Schedule(2, 0.05, 0.0005)


def _fsoa(r: float) -> None:
    FSOAPlanner(_TINY, 0.05, np.random.default_rng(0), turn_radius=r).plan(
        _random_state().restricted_to((0,)))


def _reactive(r: float) -> None:  # also each agent of the non-cooperative team (chapter 6)
    ReactivePlanner(_TINY, 0.05, np.random.default_rng(0), 2, turn_radius=r).plan(
        _random_state().restricted_to((0,)))


def _hybrid(r: float) -> None:
    # the Python annealing loop calls the shared schedule and acceptance test
    kernels.temperature(1.0, 0.1, 0, 2)
    kernels.downhill_accepted(0.0, 1.0, 1.0, 0.5)
    HybridPlanner(_TINY, 0.05, np.random.default_rng(0), 1, (2,), _TINY, start_iterations=2,
                  turn_radius=r).plan(_random_state().restricted_to((0,)))


def _cooperative(r: float) -> None:
    from ssm.planners.cooperative import CooperativePlanner

    CooperativePlanner(_TINY, 0.05, np.random.default_rng(0), 2, turn_radius=r).plan(
        _random_state())


def _evasive(r: float) -> None:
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
    JointDynamicPlanner(tiny, rng, independent=tiny, turn_radius=r).plan(state)
    DynamicPlanner(tiny, rng, turn_radius=r).plan(state.restricted_to((0,)))


# what each compiled planner (ssm.planners.COMPILED) plans with, by target kind; the evasive
# planners share one annealing kernel, so each warms it up whole
def _pomcp(r: float) -> None:  # plans agile whatever the path model
    from ssm.planners.pomcp import POMCPPlanner

    POMCPPlanner(4, 0.5, None, 0.8, 2, 0.05, 0.05, np.random.default_rng(0)).plan(
        _random_state().restricted_to((0,)))


_PLANS = {
    "random": {"fsoa": _fsoa, "reactive": _reactive, "hybrid": _hybrid,
               "cooperative": _cooperative, "noncooperative": _reactive, "pomcp": _pomcp},
    "evasive": {"dynamic": _evasive, "cooperative": _evasive, "noncooperative": _evasive},
}


def cache_counts() -> tuple[int, int]:
    """(signatures loaded from numba's cache, signatures compiled) in this process so far,
    over every kernel."""
    from numba.core.registry import CPUDispatcher

    from ssm.planners import curve_kernels, evasive_kernels, pomcp_kernels

    hits = misses = 0
    for module in (kernels, evasive_kernels, curve_kernels, pomcp_kernels):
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
