"""The Python API, re-exported by ``import ssm`` (docs/api.md).

A mission is built and run the one way the CLI and the sweeps build it
(:func:`ssm.build.run_scenario`: the vehicles the scenario names); its result holds tidy
pandas tables. Everything outside ``ssm.__all__`` is internal and may change.
"""

from __future__ import annotations

import json
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ssm.experiment import Experiment, load_experiment
from ssm.grid import Grid, grid_for
from ssm.results import MissionResult, mission_arrays
from ssm.run_folder import scenario_of_run
from ssm.scenario import Scenario, load_scenario, with_overrides
from ssm.tidy import (
    MissionArrays,
    agents_frame,
    arrays_from_trace,
    events_frame,
    read_events,
    results_frame,
    series_frame,
    targets_frame,
)
from ssm.validation import ConfigError, output_folder


@dataclass(frozen=True)
class RunResult:
    """One mission's outcome: its ``summary`` (summary.json) and tidy tables.

    ``agents``: t, agent, x, y (m), course (rad) per step; ``targets``: t, target, x, y (true
    position, m) and known / est_x / est_y / belief (random targets) or seen / uncertainty
    (evasive); ``series``: t, reward and the number known (or seen, with the total
    uncertainty); ``events``: one row per event. ``mission``: the arrays the loop kept (None
    for a run folder read back); ``folder``: the run folder, if one was written.
    """

    summary: dict[str, Any]
    agents: pd.DataFrame = field(repr=False)
    targets: pd.DataFrame = field(repr=False)
    series: pd.DataFrame = field(repr=False)
    events: pd.DataFrame = field(repr=False)
    folder: Path | None = None
    mission: MissionResult | None = field(default=None, repr=False)


def _frames(arrays: MissionArrays, grid: Grid, kind: str) -> dict[str, pd.DataFrame]:
    return {"agents": agents_frame(arrays), "targets": targets_frame(arrays, grid, kind),
            "series": series_frame(arrays, kind)}


def run(scenario: Scenario | str | Path, *, overrides: Mapping[str, Any] | None = None,
        seed: int | None = None, out: str | Path | None = None, figures: bool = False,
        progress: bool = False) -> RunResult:
    """Run one mission of ``scenario`` (a :class:`Scenario` or a scenario file) with the
    vehicles it names, as ``ssm run`` does; ``overrides`` (dotted keys) and ``seed`` are set
    on it first (``ssm run --set KEY=VALUE --seed N``); with ``out`` also write the run
    folder there, with its PNG figures only if ``figures`` (a script draws when it asks;
    ``ssm animate`` replays the folder either way)."""
    from ssm.build import check_buildable, run_scenario

    changes = {"output.figures": figures, **(overrides or {})}
    if seed is not None:
        changes["seed"] = seed
    if isinstance(scenario, Scenario):
        scenario = with_overrides(scenario, changes)
    else:
        scenario = load_scenario(scenario, changes)
    check_buildable(scenario)
    folder = output_folder(out, "out") if out is not None else None

    def warn(lines: list[str]) -> None:  # what ssm run prints, as Python warnings
        for line in lines:
            warnings.warn(line, UserWarning, stacklevel=4)

    result = run_scenario(scenario, out_dir=folder, progress=progress, warn=warn)
    arrays = mission_arrays(result)
    return RunResult(result.summary, **_frames(arrays, grid_for(scenario),
                                               scenario.targets.kind),
                     events=events_frame(result.events), folder=result.out_dir,
                     mission=result)


def load_run(folder: str | Path) -> RunResult:
    """A run folder written by ``ssm run`` (or :func:`run` with ``out``) as a
    :class:`RunResult`; its tables come from trace.csv (``output.trace = true``, the
    default) and events.jsonl."""
    folder = Path(folder)
    summary_path = folder / "summary.json"
    if not summary_path.is_file():
        raise ConfigError(f"{folder} is not a run folder: it has no summary.json")
    summary = json.loads(summary_path.read_text())
    scenario = scenario_of_run(folder)
    trace = folder / "trace.csv"
    if not trace.is_file():
        raise ConfigError(f"{folder} has no trace.csv (the run had output.trace = false); "
                          "its summary is in summary.json")
    kind, grid = scenario.targets.kind, grid_for(scenario)
    arrays = arrays_from_trace(trace, grid, kind, scenario.time.dt)
    events = folder / "events.jsonl"
    return RunResult(summary, **_frames(arrays, grid, kind),
                     events=events_frame(read_events(events) if events.is_file() else []),
                     folder=folder)


def load_results(store: str | Path) -> pd.DataFrame:
    """A results store (a sweep's folder or its .sqlite file) as one data frame: a row per
    mission with its axes, planner, case, status, metrics and ``timing.*`` columns."""
    from ssm.store import ResultsStore

    s = ResultsStore.open_existing(Path(store))
    try:
        return results_frame(s.rows())
    finally:
        s.close()


def run_sweep(experiment: Experiment | str | Path, out: str | Path | None = None, *,
              cases: int | None = None, workers: int | None = None,
              scheduler: str | None = None, progress: bool = False,
              allow_mixed: bool = False) -> pd.DataFrame:
    """Run (or resume) an experiment's sweep into the store at ``out`` (default
    results/NAME), as ``ssm sweep`` does (a store of other code or settings is refused
    unless ``allow_mixed``), and return the store as :func:`load_results` does."""
    from ssm.sweep import run_sweep as sweep

    exp = experiment if isinstance(experiment, Experiment) else load_experiment(experiment)
    folder = Path(out) if out is not None else Path("results") / exp.name
    outcome = sweep(exp, folder, cases=cases, workers=workers, scheduler=scheduler,
                    progress=progress, allow_mixed=allow_mixed)
    return load_results(outcome.store)


__all__ = ["RunResult", "load_experiment", "load_results", "load_run", "load_scenario", "run",
           "run_sweep"]

