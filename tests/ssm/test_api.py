"""The Python API (docs/api.md): one way to build a mission, shared with the CLI; tidy tables
that agree with the run folder; the results store as one data frame; the summary names the
vehicle that flew."""

from __future__ import annotations

import json
import re
import sqlite3
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import ssm
from ssm.cli import main
from ssm.scenario import load_scenario
from ssm.simulation import MissionLoop, fly_to_end
from ssm.validation import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter4_case_study.toml"
AERO = ROOT / "examples" / "chapter4_aerosonde.toml"
TIMINGS = {"wall_time_s", "planning_time_s", "planning_cpu_s", "outputs"}


def _without_timings(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in TIMINGS}


def _untimed_events(records: list[dict]) -> list[dict]:
    return [{k: v for k, v in json.loads(json.dumps(e, default=np.ndarray.tolist)).items()
             if "time" not in k and "cpu" not in k} for e in records]


@pytest.mark.parametrize(("path", "sets", "vehicle"), [
    (CASE, {"agents.vehicle": "dubins", "agents.turn_radius": 20}, "dubins"),
    (AERO, {}, "jsbsim:aerosonde"),
])
def test_the_api_and_the_cli_fly_the_same_mission(tmp_path, path, sets, vehicle):
    """``ssm.run`` and ``ssm run`` build the mission the same way (the scenario's vehicle,
    the same seeds): every recorded number and event is the same, bit for bit."""
    duration = 32.0  # whole steps of both scenarios (dT 0.2 s and 0.8 s)
    argv = ["run", str(path), "--seed", "4", "--duration", str(duration), "--no-figures",
            "--quiet", "--out", str(tmp_path / "cli")]
    for k, v in sets.items():
        argv += ["--set", f"{k}={v}"]
    assert main(argv) == 0
    cli = json.loads((tmp_path / "cli" / "summary.json").read_text())
    api = ssm.run(path, overrides={**sets, "time.duration": duration, "output.figures": False},
                  seed=4)
    assert api.summary["vehicle"] == cli["vehicle"] == vehicle
    assert _without_timings(json.loads(json.dumps(api.summary))) == _without_timings(cli)
    from ssm.tidy import read_events

    assert _untimed_events(api.mission.events) == _untimed_events(
        read_events(tmp_path / "cli" / "events.jsonl"))


def test_the_summary_names_the_vehicle_that_flew_not_the_one_the_file_names():
    """A loop given no vehicles flies the kinematic one and says so (and plans for it), even
    when the scenario names a Dubins vehicle; ``ssm.run`` flies the scenario's."""
    s = load_scenario(CASE, {"agents.vehicle": "dubins", "agents.turn_radius": 20,
                             "planner.name": "reactive", "time.duration": 10.0,
                             "output.figures": False})
    assert s.planner.path_model == "vehicle"  # the default for a turning vehicle
    bare = fly_to_end(MissionLoop(s, seed=1))
    assert bare.summary(0.0)["vehicle"] == "kinematic"
    assert bare.summary(0.0)["path_radius_m"] == 0.0
    built = ssm.run(s, seed=1)
    assert built.summary["vehicle"] == "dubins"
    assert built.summary["path_radius_m"] == 20.0


def test_tidy_tables_of_a_mission_agree_with_its_run_folder_read_back(tmp_path):
    over = {"time.duration": 20.0, "output.figures": False}
    for path in (CASE, ROOT / "examples" / "chapter5_case_study.toml"):
        live = ssm.run(path, overrides=over, seed=2, out=tmp_path / path.stem)
        back = ssm.load_run(tmp_path / path.stem)
        assert back.summary == json.loads((tmp_path / path.stem / "summary.json").read_text())
        for name in ("agents", "targets", "series"):
            a, b = getattr(live, name), getattr(back, name)
            assert list(a.columns) == list(b.columns)
            # trace.csv keeps 3 decimals of position, 4 of course, 6 of a belief
            pd.testing.assert_frame_equal(a, b, check_dtype=False, atol=1e-3, rtol=0)
        assert len(live.events) == len(back.events)
        # the run folder's own tidy tables are the live ones, to their 7 digits
        for name in ("agents", "targets"):
            on_disk = pd.read_csv(tmp_path / path.stem / f"{name}.csv")
            assert list(on_disk.columns) == list(getattr(live, name).columns)
            pd.testing.assert_frame_equal(on_disk, getattr(live, name), check_dtype=False,
                                          atol=0, rtol=1e-6)
            assert f"{name}.csv" in back.summary["outputs"]
        steps, m = int(live.summary["steps"]), int(live.summary["agents"])
        assert len(live.agents) == (steps + 1) * m
        assert len(live.targets) == (steps + 1) * int(live.summary["targets"])


def test_target_positions_are_metres_at_cell_centres_and_estimates_only_when_known():
    r = ssm.run(CASE, overrides={"time.duration": 40.0, "output.figures": False}, seed=3)
    h = load_scenario(CASE).arena.cell_size
    t = r.targets
    # a cell centre is (i + 1/2) h
    assert np.allclose(((t.x / h) - 0.5) % 1.0, 0.0) and np.allclose(((t.y / h) - 0.5) % 1.0, 0)
    assert t.est_x.isna().eq(~t.known).all()
    assert (t.belief[~t.known] == 0).all()
    # the series' count of known targets is the targets table's, step by step
    known = t.groupby("t").known.sum().to_numpy()
    np.testing.assert_array_equal(known, r.series.n_known.to_numpy())
    # the summary's mean is over steps 1..K of the series
    assert r.series.reward.iloc[1:].mean() == pytest.approx(r.summary["average_reward"])


def test_load_results_is_one_row_per_mission_with_axes_metrics_and_timings():
    store = ROOT / "docs" / "results" / "turning_radius.sqlite"
    df = ssm.load_results(store)
    con = sqlite3.connect(store)
    rows = con.execute("select key, metrics, timing from results").fetchall()
    con.close()
    assert len(df) == len(rows)
    assert {"key", "planner", "case", "status", "turn_radius", "average_reward",
            "timing.wall_time_s"} <= set(df.columns)
    key, metrics, timing = rows[0]
    row = df.set_index("key").loc[key]
    assert row["average_reward"] == json.loads(metrics)["average_reward"]
    assert row["timing.wall_time_s"] == json.loads(timing)["wall_time_s"]


def test_run_refuses_overrides_it_cannot_validate():
    with pytest.raises(ConfigError, match=r"agents\.turn_radius"):
        ssm.run(CASE, overrides={"agents.vehicle": "dubins", "agents.turn_radius": -1})
    with pytest.raises(ConfigError, match=r"no summary\.json"):
        ssm.load_run(ROOT / "docs")


def test_the_public_api_is_what_all_names():
    assert set(ssm.__all__) <= set(dir(ssm))
    for name in ssm.__all__:
        assert getattr(ssm, name) is not None
    with pytest.raises(AttributeError):
        _ = ssm.no_such_thing


def _python_blocks(markdown: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", markdown, flags=re.S)


def test_the_examples_of_docs_api_run(tmp_path, monkeypatch):
    """Every ``python`` block of docs/api.md, in order, in one namespace (as a notebook runs
    them), from a folder that has the project's examples and committed results."""
    blocks = _python_blocks((ROOT / "docs" / "api.md").read_text())
    assert len(blocks) >= 5
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    (tmp_path / "docs").symlink_to(ROOT / "docs")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/api.md", "exec"), namespace)


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    blocks = _python_blocks((ROOT / "README.md").read_text())
    assert blocks, "the README shows the API"
    (tmp_path / "examples").symlink_to(ROOT / "examples")
    monkeypatch.chdir(tmp_path)
    for block in blocks:
        exec(compile(block, "README.md", "exec"), {})


def test_the_run_folders_csv_writer_writes_what_pandas_writes(tmp_path, monkeypatch):
    """ssm.tidy.write_csv (no pandas import in a run) against pandas' own to_csv, across
    its block boundaries, with NaN, booleans, integers and floats."""
    import ssm.tidy

    monkeypatch.setattr(ssm.tidy, "_CSV_BLOCK", 7)
    k = np.arange(23)
    cols = {"t": k * 0.2, "known": k % 3 == 0, "agent": k % 4,
            "est_x": np.where(k % 2 == 0, np.nan, k / 3.0), "belief": 1.0 / (k + 1.0)}
    ssm.tidy.write_csv(tmp_path / "a.csv", cols)
    assert (tmp_path / "a.csv").read_text() == pd.DataFrame(cols).to_csv(
        index=False, float_format="%.7g")
