"""Run one mission and write its run folder (``ssm run``, the sweeps' workers)."""

from __future__ import annotations

import time as wallclock
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ssm.grid import Grid
from ssm.recording import write_json
from ssm.replay import REPLAY_FILE, map_arrays, write_map_log
from ssm.results import MissionResult
from ssm.scenario import Scenario
from ssm.simulation import MissionLoop, fly_to_end
from ssm.vehicle import Vehicle


def run_mission(
    scenario: Scenario,
    *,
    seed: int | np.random.SeedSequence | None = None,
    vehicles: Sequence[Vehicle] | None = None,
    out_dir: str | Path | None = None,
    progress: bool = False,
) -> MissionResult:
    """Run one mission of ``scenario``; with ``out_dir`` write the run folder there.

    ``vehicles`` (one per agent) default to the thesis's kinematic vehicle; the composition
    root (:mod:`ssm.build`) makes Dubins, JSBSim or MAVLink ones. ``seed`` defaults to the
    scenario's.
    """
    wall0 = wallclock.perf_counter()
    loop = MissionLoop(scenario, seed=seed, vehicles=vehicles, out_dir=out_dir)
    bar = _progress(loop.n_steps, progress)
    try:
        fly_to_end(loop, on_step=None if bar is None else lambda: bar.update(1))
    finally:
        if bar is not None:
            bar.close()
        loop.close()
    result = loop.result(wallclock.perf_counter() - wall0)
    out = loop.out
    if out is not None:
        outputs = ["events.jsonl", "summary.json"] + (["trace.csv"] if loop.trace else [])
        if loop.trace:
            outputs += write_tidy_tables(result, loop.grid, out, scenario.targets.kind)
        if (out / "scenario.json").is_file():
            outputs.append("scenario.json")
        if loop.belief_log:
            np.savez_compressed(out / "beliefs.npz",
                                t=np.array([t for t, _ in loop.belief_log]),
                                p_unknown=np.stack([p for _, p in loop.belief_log]))
            outputs.append("beliefs.npz")
        maps = map_arrays(loop.map_log) if loop.map_log else None
        if maps is not None:
            write_map_log(out / REPLAY_FILE, scenario.targets.kind, *maps)
            outputs.append(REPLAY_FILE)
        if scenario.output.figures:
            from ssm.figures import write_mission_figures  # matplotlib only when drawing

            outputs += write_mission_figures(result, loop.grid, out, scenario.targets.kind,
                                             maps)
        result.summary["outputs"] = sorted(outputs)
        write_json(out / "summary.json", result.summary)
    return result


def write_tidy_tables(result: MissionResult, grid: Grid, out: Path, kind: str) -> list[str]:
    """``agents.csv`` and ``targets.csv`` of a run folder: :mod:`ssm.tidy`'s long-form
    tables (a row per step and agent or target, positions in metres at cell centres), the
    same as ``ssm tables`` and ``ssm.load_run`` give. trace.csv, streamed as the mission
    flies, stays beside them: ``ssm fly``, ``ssm export`` and the replay read it (D71)."""
    from ssm.results import mission_arrays
    from ssm.tidy import agents_columns, targets_columns, write_csv

    arrays = mission_arrays(result)
    write_csv(out / "agents.csv", agents_columns(arrays))
    write_csv(out / "targets.csv", targets_columns(arrays, grid, kind))
    return ["agents.csv", "targets.csv"]


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="step", desc="mission", mininterval=0.5, leave=False)
