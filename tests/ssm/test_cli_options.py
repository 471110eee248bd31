"""The CLI on top of the API (issue 46): --set and --vehicle, ssm check of experiment files,
ssm sweep --dry-run and the one-command study (--vary), ssm report --format."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pandas as pd
import pytest

from ssm.cli import main

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter4_case_study.toml"
STUDY = ["--set", "agents.vehicle=dubins", "--set", "time.duration=20", "--planners",
         "greedy,reactive", "--cases", "1", "--quiet"]


def _rows(store: Path) -> dict[str, dict]:
    con = sqlite3.connect(store)
    try:
        return {k: json.loads(m) for k, m in con.execute("select key, metrics from results")}
    finally:
        con.close()


def test_set_and_vehicle_override_the_scenario_and_are_validated(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(CASE), "--vehicle", "dubins", "--set", "agents.turn_radius=20",
                 "--set", "time.duration=10", "--no-figures", "--quiet", "--out",
                 str(out)]) == 0
    doc = json.loads((out / "scenario.json").read_text())
    assert doc["agents"]["vehicle"] == "dubins" and doc["agents"]["turn_radius"] == 20
    assert json.loads((out / "summary.json").read_text())["vehicle"] == "dubins"
    capsys.readouterr()
    assert main(["check", str(CASE), "--set", "agents.turn_radius=-5", "--set",
                 "agents.vehicle=dubins"]) == 2
    err = capsys.readouterr().err
    assert "agents.turn_radius" in err and err.count("\n") == 1
    assert main(["check", str(CASE), "--set", "agents.turn_radius"]) == 2
    assert "KEY=VALUE" in capsys.readouterr().err


def test_check_understands_experiment_files(capsys):
    assert main(["check", str(ROOT / "examples" / "experiments" / "turning_radius.toml")]) == 0
    out = capsys.readouterr().out
    assert "experiment 'turning_radius'" in out
    assert "6 cells x 3 planners (reactive, fsoa, greedy) x 100 cases = 1800 missions" in out


def test_a_one_command_study_writes_the_store_an_experiment_file_would(tmp_path):
    """``ssm sweep SCENARIO --vary ...`` is the experiment whose [axes] are those keys: the
    same cases, seeds and results, row for row."""
    from ssm.scenario import load_scenario

    exp = tmp_path / "exp" / "study.toml"
    exp.parent.mkdir()
    exp.write_text(f"""
name = "study"
scenario = "{CASE}"
seed = {load_scenario(CASE).seed}  # a study's seed is its scenario's
cases = 1
planners = ["greedy", "reactive"]
[set]
"agents.vehicle" = "dubins"
"time.duration" = 20
[axes]
"agents.turn_radius" = [10, 20]
""")
    assert main(["sweep", str(exp), "--out", str(tmp_path / "file"), "--quiet"]) == 0
    assert main(["sweep", str(CASE), "--vary", "agents.turn_radius=10,20", *STUDY,
                 "--out", str(tmp_path / "vary")]) == 0
    file_rows = _rows(tmp_path / "file" / "results.sqlite")
    vary_rows = _rows(tmp_path / "vary" / "results.sqlite")
    assert len(file_rows) == 4 and file_rows == vary_rows


TURNING_RADIUS_STUDY = [  # the one command of examples/experiments/turning_radius.toml
    "--name", "turning_radius", "--seed", "2016", "--vary", "turn_radius=0,5,10,20,40,80",
    "--planners", "reactive,fsoa,greedy", "--planner-set", "reactive.iterations=150",
    "--planner-set", "reactive.samples=16", "--planner-set", "fsoa.iterations=150",
    "--set", "planner.path_model=agile"]


def test_the_turning_radius_study_is_one_command(tmp_path):
    """docs/turning-radius.md's study (examples/experiments/turning_radius.toml) swept by one
    ``ssm sweep SCENARIO --vary turn_radius=...`` command: the same store rows (here its
    first case of each cell, on a 10 s mission, both ways)."""
    short = ["--set", "time.duration=10", "--cases", "1", "--quiet"]
    exp = ROOT / "examples" / "experiments" / "turning_radius.toml"
    assert main(["sweep", str(exp), *short, "--out", str(tmp_path / "file")]) == 0
    assert main(["sweep", str(CASE), *TURNING_RADIUS_STUDY, *short,
                 "--out", str(tmp_path / "one")]) == 0
    file_rows = _rows(tmp_path / "file" / "results.sqlite")
    assert len(file_rows) == 18 and file_rows == _rows(tmp_path / "one" / "results.sqlite")
    # and against the committed store: the same case keys
    committed = _rows(ROOT / "docs" / "results" / "turning_radius.sqlite")
    assert set(file_rows) <= set(committed)


def test_a_turning_radius_axis_flies_the_kinematic_vehicle_at_0(tmp_path):
    from ssm.experiment import load_experiment
    from ssm.scenario import scenario_from_dict

    exp = load_experiment(ROOT / "examples" / "experiments" / "turning_radius.toml")
    vehicles = {c.cell["turn_radius"]: scenario_from_dict(c.scenario).agents
                for c in exp.case_list(1)}
    assert vehicles[0].vehicle == "kinematic"
    assert vehicles[20].vehicle == "dubins" and vehicles[20].turn_radius == 20.0
    assert main(["sweep", str(CASE), "--vary", "turn_radius=-3,5", "--dry-run"]) == 2


def test_dry_run_counts_missions_and_estimates_from_the_stored_timings(tmp_path, capsys):
    out = tmp_path / "vary"
    args = ["sweep", str(CASE), "--vary", "agents.turn_radius=10,20", *STUDY, "--out", str(out)]
    assert main(args) == 0
    capsys.readouterr()
    assert main([*args, "--cases", "3", "--dry-run"]) == 0  # (the last --cases counts)
    text = capsys.readouterr().out
    assert "2 cells x 2 planners (greedy, reactive) x 3 cases = 12 missions" in text
    assert "stored: 4; to run: 8" in text and "stored timings of 4 missions" in text
    assert len(_rows(out / "results.sqlite")) == 4  # a dry run runs nothing


def test_vary_refuses_an_experiment_file_and_bad_values(capsys):
    assert main(["sweep", str(CASE), "--seed", "3", "--dry-run"]) == 2
    assert "--seed is for a one-command study" in capsys.readouterr().err
    exp = ROOT / "examples" / "experiments" / "turning_radius.toml"
    assert main(["sweep", str(exp), "--vary", "agents.turn_radius=1,2", "--dry-run"]) == 2
    assert "--vary takes a scenario file" in capsys.readouterr().err
    assert main(["sweep", str(CASE), "--vary", "agents.turn_radius", "--dry-run"]) == 2
    assert "KEY=V1,V2" in capsys.readouterr().err
    assert main(["sweep", str(CASE), "--vary", "agents.turn_radius=-1,2", "--dry-run"]) == 2
    assert "agents.turn_radius" in capsys.readouterr().err


@pytest.mark.parametrize("fmt", ["csv", "json", "parquet"])
def test_report_formats_are_one_row_per_mission_with_exact_metrics(tmp_path, fmt, capsys):
    store = ROOT / "docs" / "results" / "turning_radius.sqlite"
    out = tmp_path / f"r.{fmt}"
    assert main(["report", str(store), "--format", fmt, "--out", str(out)]) == 0
    frame = {"csv": pd.read_csv, "parquet": pd.read_parquet,
             "json": lambda p: pd.read_json(p, lines=True, precise_float=True)}[fmt](out)
    rows = _rows(store)
    assert len(frame) == len(rows)
    got = dict(zip(frame["key"], frame["average_reward"]))
    assert all(got[k] == m["average_reward"] for k, m in rows.items())
    assert {"planner", "case", "status", "turn_radius", "timing.wall_time_s"} <= set(frame.columns)


def test_report_csv_goes_to_standard_output_and_parquet_needs_a_file(capsys):
    store = ROOT / "docs" / "results" / "turning_radius.sqlite"
    assert main(["report", str(store), "--format", "csv"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("key,planner,case,status,error,code,turn_radius,") and len(lines) == 181
    assert main(["report", str(store), "--format", "parquet"]) == 2
    assert "--out FILE" in capsys.readouterr().err


def test_tables_writes_a_run_folders_tidy_tables(tmp_path, capsys):
    import io

    import ssm

    run = tmp_path / "run"
    assert main(["run", str(CASE), "--duration", "10", "--no-figures", "--quiet", "--out",
                 str(run)]) == 0
    capsys.readouterr()
    loaded = ssm.load_run(run)
    for table in ("agents", "targets", "series"):
        assert main(["tables", str(run), "--table", table]) == 0
        got = pd.read_csv(io.StringIO(capsys.readouterr().out))
        pd.testing.assert_frame_equal(got, getattr(loaded, table), check_dtype=False)
    assert main(["tables", str(run), "--table", "events", "--format", "parquet", "--out",
                 str(tmp_path / "e.parquet")]) == 0
    events = pd.read_parquet(tmp_path / "e.parquet")
    assert len(events) == len(loaded.events) and "paths" not in events.columns
    assert main(["tables", str(tmp_path), "--table", "agents"]) == 2  # not a run folder
    assert "no summary.json" in capsys.readouterr().err
