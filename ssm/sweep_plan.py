"""What a sweep will run before it runs (``ssm sweep --dry-run``): its cells and missions,
what its store already holds, and an estimate of the compute the rest will take.

The estimate comes from the store's own timings where it holds missions of the same
experiment (the mean wall time of a mission, by planner and cell, then by planner), else
from a probe: one mission per planner of the first cell, timed in CPU seconds. Missions of
one cell differ by their random cases, so the figure is an estimate, not a promise.
"""

from __future__ import annotations

import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from ssm.experiment import Experiment
from ssm.store import ResultsStore


@dataclass(frozen=True)
class SweepPlan:
    cells: int
    planners: tuple[str, ...]
    cases: int
    missions: int
    stored: int  # missions of this experiment the store already holds
    remaining: int
    cpu_s: float | None  # estimated seconds of one core for the remaining missions
    source: str  # where the estimate comes from

    def lines(self, workers: int) -> list[str]:
        out = [f"{self.cells} cells x {len(self.planners)} planners "
               f"({', '.join(self.planners)}) x {self.cases} cases = {self.missions} missions",
               f"stored: {self.stored}; to run: {self.remaining}"]
        if self.cpu_s is not None:
            out.append(f"estimated compute for those: {_duration(self.cpu_s)} "
                       f"(about {_duration(self.cpu_s / max(workers, 1))} on {workers} "
                       f"worker{'s' if workers != 1 else ''}), from {self.source}")
        return out


def plan_sweep(exp: Experiment, store_path: Path, cases: int, *, probe: bool = True) -> SweepPlan:
    """The sweep of ``exp`` at ``cases`` per cell into the store at ``store_path``."""
    all_cases = exp.case_list(cases)
    rows = _stored_rows(exp, store_path)
    done = {r.key for r in rows}
    todo = [c for c in all_cases if c.key not in done]
    base = dict(cells=len(exp.cells), planners=exp.planners, cases=cases,
                missions=len(all_cases), stored=len(all_cases) - len(todo), remaining=len(todo))
    if not todo:
        return SweepPlan(**base, cpu_s=0.0, source="nothing left to run")
    timed = [r for r in rows if r.status == "completed" and r.timing.get("wall_time_s")]
    if timed:
        by_cell: dict[tuple[str, str], list[float]] = {}
        by_planner: dict[str, list[float]] = {}
        for r in timed:
            w = float(r.timing["wall_time_s"])
            by_cell.setdefault((r.planner, _cell_key(r.cell)), []).append(w)
            by_planner.setdefault(r.planner, []).append(w)
        overall = statistics.fmean(w for ws in by_planner.values() for w in ws)
        total = 0.0
        for c in todo:
            ws = by_cell.get((c.planner, _cell_key(c.cell))) or by_planner.get(c.planner)
            total += statistics.fmean(ws) if ws else overall
        return SweepPlan(**base, cpu_s=total,
                         source=f"the stored timings of {len(timed)} missions")
    if not probe:
        return SweepPlan(**base, cpu_s=None, source="")
    per_planner = _probe(exp)
    total = sum(per_planner[c.planner] for c in todo)
    return SweepPlan(**base, cpu_s=total,
                     source="a probe of one mission per planner in the first cell")


def _stored_rows(exp: Experiment, store_path: Path) -> list:
    if not store_path.exists():
        return []
    store = ResultsStore.open_existing(store_path)
    try:
        if store.identity() != exp.identity():
            return []  # another experiment's store: the sweep itself refuses it
        return store.rows()
    finally:
        store.close()


def _probe(exp: Experiment) -> dict[str, float]:
    """CPU seconds of one mission per planner: the first cell's case 0."""
    from ssm.planners.warm_up import warm_up_kernels
    from ssm.scenario import scenario_from_dict
    from ssm.sweep import run_case, tasks_for

    first = [c for c in exp.case_list(1) if c.cell == exp.cells[0]]
    # the kernels compile (or load from numba's cache) once per process, not per mission
    warm_up_kernels(scenario_from_dict(first[0].scenario).targets.kind)
    out = {}
    for task in tasks_for(exp, first):
        t0 = time.process_time()
        run_case(task)
        out[task.planner] = time.process_time() - t0
    return out


def _cell_key(cell: dict) -> str:
    return repr(sorted(cell.items()))


def _duration(s: float) -> str:
    if s < 120:
        return f"{s:.0f} s"
    if s < 7200:
        return f"{s / 60:.0f} min"
    return f"{s / 3600:.1f} h"
