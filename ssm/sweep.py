"""Running an experiment's cases on an executor and recording them in the results store.

Executors: local processes (default, all cores) or an existing dask.distributed cluster
(``scheduler="tcp://HOST:PORT"``). A case is a pure function of its scenario document and seed,
so both give identical result rows. Only the main process writes the store.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import itertools
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

from ssm.experiment import Case, Experiment, flatten_summary
from ssm.store import ResultRow, ResultsStore, sweep_lock
from ssm.validation import ConfigError

STORE_NAME = "results.sqlite"


@dataclass(frozen=True)
class CaseTask:
    """What a worker needs: picklable, small."""

    key: str
    cell: dict[str, Any]
    planner: str
    index: int
    scenario: dict[str, Any]
    entropy: int
    seed_words: tuple[int, ...]


def run_case(task: CaseTask) -> ResultRow:
    """Run one case (in a worker). Failures become a row with the error, not an exception,
    so a sweep records the failed case and goes on."""
    import numpy as np

    from ssm.build import run_scenario
    from ssm.planners.fixed_pattern import InfeasiblePattern
    from ssm.provenance import code_version, settings_text

    settings = None
    try:
        scenario = case_scenario(task)
        settings = settings_text(scenario)
        seed = np.random.SeedSequence(task.entropy, spawn_key=task.seed_words)
        result = run_scenario(scenario, seed=seed)
        metrics, timing = flatten_summary(result.summary)
        status, error = result.summary["status"], result.summary["error"]
    except InfeasiblePattern as exc:  # not run: no fixed pattern works in this cell
        metrics, timing = {}, {}
        status, error = "infeasible", exc.reason
    except Exception as exc:  # a sweep must outlive one bad case
        metrics, timing = {}, {}
        status, error = "error", f"{type(exc).__name__}: {exc}"
    timing["worker_max_rss_mb"] = _max_rss_mb()
    with contextlib.suppress(Exception):  # a timing, not a result: never fails a case
        from ssm.reference_plan import reference_plan_cpu_s

        timing["reference_plan_cpu_s"] = reference_plan_cpu_s()  # this machine, now
    return ResultRow(task.key, task.cell, task.planner, task.index, status, error, metrics,
                     timing, code_version().to_json(), settings)


def case_scenario(task: CaseTask):
    """The :class:`ssm.scenario.Scenario` a case runs: its cell's, without figures or a
    trace (a sweep writes no run folder)."""
    from ssm.scenario import apply_overrides, scenario_from_dict

    doc = apply_overrides(task.scenario, {"output.figures": False, "output.trace": False})
    return scenario_from_dict(doc)


def _lost_case(task: CaseTask, why: str) -> ResultRow:
    """The row of a case whose worker died under it (recorded as failed, with why, and the
    sweep's own code version)."""
    from ssm.provenance import code_version

    return ResultRow(task.key, task.cell, task.planner, task.index, "error",
                     f"WorkerLost: {why}", {}, {}, code_version().to_json())


def _max_rss_mb() -> float | None:
    """Peak resident memory of this worker process so far (MB), or None where unknown:
    Linux's VmHWM, the peak of this address space (ru_maxrss keeps the peak of the process
    that forked the worker, across its exec), else ru_maxrss."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    try:
        import resource
    except ImportError:  # Windows
        return None
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024 if sys.platform != "darwin" else kb / 2**20


def tasks_for(exp: Experiment, cases: list[Case]) -> list[CaseTask]:
    return [
        CaseTask(c.key, c.cell, c.planner, c.index, c.scenario, exp.seed, c.seed_words)
        for c in cases
    ]


# --------------------------------------------------------------------------- executors


_END = object()


class LocalProcesses:
    """A pool of local worker processes (spawned, so each worker starts clean). ``warm``:
    the target kinds whose planning kernels each worker loads as it starts, so that its
    first case costs what the others do (:func:`_start_worker`)."""

    def __init__(self, workers: int | None = None, warm: Iterable[str] = ()) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.warm = tuple(warm)
        self._pool = self._new_pool()

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_worker, initargs=(os.getpid(), self.warm),
        )

    def run(self, fn: Callable, items: Iterable,
            lost: Callable[[Any, str], Any] | None = None) -> Iterator[Any]:
        """``fn(item)`` for every item, results as they complete. A worker that dies
        (killed, out of memory) breaks the whole pool: the pool is replaced and the items
        it had in flight run again, one at a time, so the one that kills its worker is
        found; that one yields ``lost(item, why)`` (without ``lost``: the error is raised),
        the others their results."""
        it = iter(items)
        window = 2 * self.workers
        pending: dict[cf.Future, Any] = {}
        suspects: list[Any] = []
        while True:
            while not suspects and len(pending) < window:
                item = next(it, _END)
                if item is _END:
                    break
                try:
                    pending[self._pool.submit(fn, item)] = item
                except cf.process.BrokenProcessPool:  # it broke since the last wait
                    suspects.extend([*pending.values(), item])
                    pending.clear()
                    self._renew()
            if not pending and not suspects:
                return
            if suspects and not pending:  # each alone: a death now is its own
                item = suspects.pop(0)
                try:
                    result = self._pool.submit(fn, item).result()
                except cf.process.BrokenProcessPool:
                    self._renew()
                    if lost is None:
                        raise
                    yield lost(item, "its worker process died twice (killed, or out of "
                                     "memory); the case was tried again alone")
                    continue
                yield result
                continue
            done, _ = cf.wait(pending, return_when=cf.FIRST_COMPLETED)
            broken = False
            for fut in done:
                item = pending.pop(fut)
                try:
                    result = fut.result()
                except cf.process.BrokenProcessPool:
                    broken = True
                    suspects.append(item)
                    continue
                yield result
            if broken:  # every other case in flight went down with the pool
                suspects.extend(pending.values())
                pending.clear()
                self._renew()

    def _renew(self) -> None:
        self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = self._new_pool()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class DaskCluster:
    """An existing dask.distributed cluster, reached through its scheduler's address."""

    def __init__(self, address: str) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise ConfigError(
                "--scheduler needs dask.distributed; install it with "
                "`pip install 'ssm-cosim[dask]'`"
            ) from None
        try:
            self._client = Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:  # ValueError: not an address
            raise ConfigError(
                f"--scheduler {address}: cannot reach a dask scheduler ({exc}); allowed: the "
                "address of a running scheduler, e.g. tcp://127.0.0.1:8786"
            ) from None
        self.workers = max(1, sum(self._client.nthreads().values()))

    def run(self, fn: Callable, items: Iterable,
            lost: Callable[[Any, str], Any] | None = None) -> Iterator[Any]:
        """As :meth:`LocalProcesses.run`; dask reschedules the cases of a lost worker
        itself and gives up on one that killed its workers (KilledWorker): ``lost``."""
        from distributed import KilledWorker, as_completed

        it = iter(items)
        items_of = {}
        first = []
        for item in itertools.islice(it, 2 * self.workers):
            fut = self._client.submit(fn, item, pure=False)
            items_of[fut.key] = item
            first.append(fut)
        queue = as_completed(first)
        for fut in queue:
            item = items_of.pop(fut.key)
            try:
                result = fut.result()
            except KilledWorker as exc:
                if lost is None:
                    raise
                result = lost(item, f"dask gave up on it: it killed its workers ({exc})")
            yield result
            nxt = next(it, None)
            if nxt is not None:
                nf = self._client.submit(fn, nxt, pure=False)
                items_of[nf.key] = nxt
                queue.add(nf)

    def close(self) -> None:
        self._client.close()


def _start_worker(parent: int, kinds: tuple[str, ...]) -> None:
    """A local worker's initializer: :func:`_exit_with_parent`, then the modules a case
    imports and the planning kernels of ``kinds`` (loaded from numba's cache; compiled by one
    worker at a time where they are not there), so that none of it is in the worker's first
    case (docs/performance.md "First run"). A failure here is left to the cases to report."""
    _exit_with_parent(parent)
    with contextlib.suppress(Exception):
        import ssm.build
        import ssm.runner  # noqa: F401
        from ssm.planners.warm_up import warm_up_kernels

        for kind in kinds:
            warm_up_kernels(kind)


def cell_scenarios(tasks: Iterable[CaseTask]) -> list:
    """One parsed :class:`ssm.scenario.Scenario` per cell and planner of ``tasks`` (a case
    whose scenario does not parse is left to report itself)."""
    from ssm.scenario import scenario_from_dict

    out = []
    seen: set[tuple[str, str]] = set()
    for task in tasks:
        cell = (repr(sorted(task.cell.items())), task.planner)
        if cell in seen:
            continue
        seen.add(cell)
        try:
            out.append(scenario_from_dict(task.scenario))
        except Exception:  # the case itself reports it
            continue
    return out


def compiled_kinds(tasks: Iterable[CaseTask]) -> list[str]:
    """The target kinds of the tasks whose planners run compiled kernels."""
    from ssm.planners import COMPILED

    return sorted({s.targets.kind for s in cell_scenarios(tasks)
                   if s.planner.name in COMPILED})


def check_sweep_fits(exp: Experiment, workers: int | None, cases: int,
                     cluster: bool = False):
    """The worst :class:`ssm.resources.Estimate` of a mission of ``exp`` (the most memory
    and the most CPU of one scenario per cell and planner); refused (ConfigError) where
    ``workers`` of them at once cannot fit in this machine's memory (not checked for a
    cluster's workers) or one would take longer than a mission may
    (:func:`ssm.resources.check_fits`)."""
    from ssm.resources import check_fits, estimate

    firsts = tasks_for(exp, exp.case_list(1))
    needs = [estimate(s, recorded=False) for s in cell_scenarios(firsts)]
    if not needs:
        return None
    biggest = max(needs, key=lambda e: e.memory)
    longest = max(needs, key=lambda e: e.cpu_s)
    # no more missions at once than workers, nor than the sweep has missions
    n = 1 if cluster else min(workers or os.cpu_count() or 1,
                                     len(exp.cells) * len(exp.planners) * cases)
    if not cluster:
        check_fits(biggest, workers=n, what="a mission of this sweep")
    check_fits(replace(longest, memory=0, disk=0), what="a mission of this sweep")
    return replace(longest, memory=biggest.memory, parts=biggest.parts)  # the worst of each


def _exit_with_parent(parent: int) -> None:
    """In a worker: exit when the sweep's process is gone (e.g. killed with SIGKILL), which
    would otherwise leave the worker waiting for work forever."""
    import threading

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


# ------------------------------------------------------------------------------ sweep


@dataclass
class SweepOutcome:
    store: Path
    total: int
    already_done: int
    ran: int
    failed: int  # cases that ended in an error or a vehicle fault
    wall_s: float = 0.0  # time of the whole call
    bookkeeping_s: float = 0.0  # of which: writing the store and drawing the bar (main process)
    infeasible: int = 0  # cases whose planner cannot run the cell (recorded, not run, not failed)


def experiment_record(exp: Experiment, cases: int) -> dict[str, Any]:
    """What the store keeps about the experiment, enough for reports and plots."""
    return {
        "name": exp.name,
        "title": exp.title,
        "source": exp.source,
        "seed": exp.seed,
        "cases": cases,
        "planners": list(exp.planners),
        "metrics": list(exp.metrics),
        "axes": [{"name": a.name, "labels": list(a.labels)} for a in exp.axes],
        "paired_axes": list(exp.paired_axes),
        "figures": [asdict(f) for f in exp.figures],
        "tables": [asdict(t) for t in exp.tables],
    }


def check_provenance(store: ResultsStore, tasks: list[CaseTask], allow_mixed: bool) -> None:
    """Refuse (ConfigError, one line) to add the rows of ``tasks`` to a store holding rows
    of other code (other sources: a commit that changed only the docs is the same code) or
    whose cell ran with other settings, unless ``allow_mixed``."""
    from ssm.provenance import (
        CodeVersion,
        code_version,
        settings_difference,
        settings_hash,
        settings_text,
    )

    if allow_mixed or not tasks:
        return
    here = code_version()
    others: dict[str, int] = {}
    for (code, _), n in store.provenance().items():
        v = CodeVersion.from_json(code)
        if v is None or v.sources != here.sources:
            label = "unknown (not recorded)" if v is None else v.label
            others[label] = others.get(label, 0) + n
    allowed = ("allowed: --allow-mixed to add to them (ssm report lists the versions it "
               "pools), or another --out")
    if others:
        held = ", ".join(f"{n} of {label}" for label, n in sorted(others.items()))
        raise ConfigError(f"{store.path} holds rows made by other code ({held}); this is "
                          f"{here.label}; {allowed}")
    recorded = store.settings_of()
    for task in tasks:
        cell = json.dumps(task.cell, sort_keys=True)
        stored = {h for h in recorded.get((cell, task.planner), set()) if h is not None}
        if not stored:
            continue
        try:
            text = settings_text(case_scenario(task))
        except Exception:  # the case itself reports it
            continue
        if settings_hash(text) not in stored:
            old = store.settings_value(next(iter(sorted(stored))))
            raise ConfigError(
                f"{store.path} holds rows of {task.planner} at {cell} run with other "
                f"settings ({settings_difference(old, text)}); {allowed}")
        recorded[(cell, task.planner)] = set()  # checked


def run_sweep(
    exp: Experiment,
    out_dir: str | Path,
    *,
    cases: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    allow_mixed: bool = False,
) -> SweepOutcome:
    """Run every case of ``exp`` not yet in the store at ``out_dir``; resumable. A store
    that holds rows of other code or settings is refused unless ``allow_mixed``
    (:func:`check_provenance`)."""
    n_cases = exp.cases if cases is None else cases
    store_path = Path(out_dir) / STORE_NAME
    need = check_sweep_fits(exp, workers, n_cases, cluster=bool(scheduler))  # before the store
    if progress and need is not None and need.large:
        print(f"{exp.name}: a mission needs up to {need.line()}", file=sys.stderr)
    # a cluster is reached before the store is made: a bad address leaves nothing behind
    cluster = DaskCluster(scheduler) if scheduler else None
    try:
        with sweep_lock(store_path):
            return _sweep(exp, store_path, n_cases, workers, cluster, progress, allow_mixed)
    finally:
        if cluster is not None:
            cluster.close()


def _sweep(exp: Experiment, store_path: Path, n_cases: int, workers: int | None,
           cluster: DaskCluster | None, progress: bool, allow_mixed: bool) -> SweepOutcome:
    store = ResultsStore.create_or_open(store_path, exp.identity(), experiment_record(exp, n_cases))
    try:
        all_cases = exp.case_list(n_cases)
        done = store.done_keys()
        todo = [c for c in all_cases if c.key not in done]
        already = len(all_cases) - len(todo)
        ran = failed = infeasible = 0
        t0 = time.perf_counter()
        bookkeeping = 0.0
        if todo:
            tasks = tasks_for(exp, todo)
            check_provenance(store, tasks, allow_mixed)
            executor = cluster or LocalProcesses(workers, warm=compiled_kinds(tasks))
            bar = _bar(len(all_cases), already, exp.name, progress)
            try:
                for row in executor.run(run_case, tasks, lost=_lost_case):
                    b0 = time.perf_counter()
                    store.add(row)
                    ran += 1
                    infeasible += row.status == "infeasible"
                    failed += row.status not in ("completed", "infeasible")
                    if bar is not None:
                        bar.update(1)
                        if failed:
                            bar.set_postfix(failed=failed, refresh=False)
                    bookkeeping += time.perf_counter() - b0
            finally:
                if bar is not None:
                    bar.close()
                if executor is not cluster:
                    executor.close()
        return SweepOutcome(store_path, len(all_cases), already, ran, failed,
                            time.perf_counter() - t0, bookkeeping, infeasible)
    finally:
        store.close()


def _bar(total: int, initial: int, name: str, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, initial=initial, unit="case", desc=name, file=sys.stderr,
                mininterval=1.0, smoothing=0.1, dynamic_ncols=True)
