"""Issue 49, provenance: every stored row records the code version and the resolved
settings that made it; a store refuses to mix rows of other code or settings unless told
to; a report says which versions its tables pool; stores written before (schema 1) read as
unknown and are migrated, not rewritten, when a sweep adds to them."""

from __future__ import annotations

import json
import shutil
import sqlite3
from pathlib import Path

import pytest

import ssm.provenance
from ssm.cli import main
from ssm.provenance import CodeVersion, code_version, settings_difference, settings_text
from ssm.report import render_report
from ssm.scenario import load_scenario
from ssm.store import ResultRow, ResultsStore

ROOT = Path(__file__).resolve().parents[2]
CH4 = str(ROOT / "examples" / "chapter4_case_study.toml")
SWEEP = ["sweep", CH4, "--vary", "targets.count=2,3", "--planners", "greedy", "--workers", "1",
         "--quiet", "--set", "time.duration=4"]


def _sweep(out: Path, cases: int, *extra: str) -> int:
    return main([*SWEEP, "--cases", str(cases), "--out", str(out), *extra])


def test_the_code_version_names_the_checkout_and_its_sources():
    v = code_version()
    assert len(v.sources) == 16
    import subprocess

    head = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "HEAD"], capture_output=True,
                          text=True)
    if head.returncode == 0:  # a checkout (CI's clone is one)
        assert v.commit == head.stdout.strip()
        assert v.label.startswith(v.commit[:7])
    assert CodeVersion.from_json(v.to_json()) == v


def test_the_settings_are_resolved_with_every_default():
    s = load_scenario(CH4, {"planner.name": "reactive"})
    d = json.loads(settings_text(s))
    assert d["planner"]["params"]["iterations"] == 150  # a default the file does not name
    assert "seed" not in d
    other = settings_text(load_scenario(CH4, {"planner.name": "reactive",
                                               "planner.iterations": 200}))
    assert settings_difference(settings_text(s), other) == "planner.params.iterations 150 -> 200"


def test_every_row_records_its_code_and_settings_and_the_report_says_so(tmp_path):
    assert _sweep(tmp_path / "s", 1) == 0
    store = ResultsStore.open_existing(tmp_path / "s")
    rows = store.rows()
    assert len(rows) == 2
    here = code_version()
    for r in rows:
        assert CodeVersion.from_json(r.code) == here
        s = json.loads(r.settings)
        assert s["targets"]["count"] == r.cell["targets.count"]
        assert s["time"]["duration"] == 4.0
    report = render_report(store.experiment, rows)
    assert f"Code version: {here.label} (all 2 rows)." in report
    store.close()


def test_a_store_of_other_code_is_refused_unless_told(tmp_path, capsys, monkeypatch):
    out = tmp_path / "s"
    assert _sweep(out, 1) == 0
    with sqlite3.connect(out / "results.sqlite") as c:  # as if an older checkout made them
        c.execute("UPDATE results SET code = ?", (CodeVersion("0" * 40, False, "f" * 16)
                                                   .to_json(),))
    capsys.readouterr()
    assert _sweep(out, 2) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "holds rows made by other code (2 of 0000000)" in err and "--allow-mixed" in err
    assert len(ResultsStore.open_existing(out).rows()) == 2  # nothing added
    assert _sweep(out, 2, "--allow-mixed") == 0
    store = ResultsStore.open_existing(out)
    report = render_report(store.experiment, store.rows())
    assert "**The tables pool rows of 2 code versions:** 2 rows of 0000000, 2 rows of" in report
    store.close()


def test_a_cell_run_with_other_settings_is_refused(tmp_path, capsys):
    out = tmp_path / "s"
    assert _sweep(out, 1) == 0
    with sqlite3.connect(out / "results.sqlite") as c:  # as if a planner default had changed
        for h, v in c.execute("SELECT hash, value FROM settings").fetchall():
            d = json.loads(v)
            d["belief"]["loss_threshold"] = 0.1
            c.execute("UPDATE settings SET value = ? WHERE hash = ?", (json.dumps(d), h))
            c.execute("UPDATE settings SET hash = ? WHERE hash = ?", (h[::-1], h))
            c.execute("UPDATE results SET settings = ? WHERE settings = ?", (h[::-1], h))
    capsys.readouterr()
    assert _sweep(out, 2) == 2
    err = capsys.readouterr().err
    assert "run with other settings (belief.loss_threshold 0.1 -> 0.05)" in err, err


def test_a_store_from_before_reads_as_unknown_and_is_migrated_when_added_to(tmp_path):
    path = tmp_path / "old.sqlite"
    shutil.copy(ROOT / "docs" / "results" / "turning_radius.sqlite", path)
    old = ResultsStore.open_existing(path)
    rows, identity, exp = old.rows(), old.identity(), old.experiment
    old.close()
    assert rows and all(r.code is None and r.settings is None for r in rows)
    assert "Code version: not recorded for all" in render_report(exp, rows)
    store = ResultsStore.create_or_open(path, identity, exp)
    assert store.provenance() == {(None, None): len(rows)}  # opening wrote nothing
    here = code_version().to_json()
    store.add(ResultRow("new", {"turn_radius": 0}, "greedy", 99, "completed", None, {}, {},
                        here, settings_text(load_scenario(CH4, {}))))
    assert store.provenance()[(None, None)] == len(rows)
    assert sum(n for (c, _), n in store.provenance().items() if c == here) == 1
    store.close()
    with sqlite3.connect(path) as c:
        meta = dict(c.execute("SELECT key, value FROM meta"))
    assert meta["schema_version"] == "2"
    assert f"the {len(rows)} rows before hold no code version or settings" in meta["migrated"]


def test_the_long_table_names_each_rows_code(tmp_path):
    import ssm as api

    assert _sweep(tmp_path / "s", 1) == 0
    frame = api.load_results(tmp_path / "s")
    assert set(frame["code"]) == {code_version().label}


@pytest.fixture(autouse=True)
def _fresh_version_cache():
    yield
    ssm.provenance.code_version.cache_clear()


def test_each_row_times_the_reference_plan_and_the_report_divides_by_it(tmp_path):
    """Issue 49 item 7: planning times in CPU time, and in reference plans (the same plan
    timed beside each case), so that tables from different machines compare."""
    import statistics

    from ssm.report import metric_value

    assert _sweep(tmp_path / "s", 1, "--planners", "reactive") == 0
    store = ResultsStore.open_existing(tmp_path / "s")
    rows = store.rows()
    for r in rows:
        ref = r.timing["reference_plan_cpu_s"]
        assert 1e-4 < ref < 1.0
        assert metric_value(r, "planning_cpu_s.mean/reference_plan_cpu_s") == (
            r.timing["planning_cpu_s.mean"] / ref)
    report = render_report(store.experiment, rows)
    assert "## mean planning CPU time per plan, in reference plans" in report
    table = report.split("in reference plans")[1].split("##")[0]
    row = next(line for line in table.splitlines() if line.startswith("| reactive"))
    by_count = {r.cell["targets.count"]: r for r in rows}
    expect = [statistics.fmean([by_count[n].timing["planning_cpu_s.mean"]
                                / by_count[n].timing["reference_plan_cpu_s"]]) for n in (2, 3)]
    shown = [float(v) for v in row.strip("| ").split(" | ")[1:]]
    assert shown == pytest.approx(expect, rel=2e-3)  # printed to 3 significant digits
    store.close()


def test_a_ratio_of_a_missing_or_zero_figure_is_none():
    from ssm.report import metric_value

    r = ResultRow("k", {}, "p", 0, "completed", None, {"a": 2.0}, {"b": 0.0, "c": 4.0})
    assert metric_value(r, "a/c") == 0.5
    assert metric_value(r, "a/b") is None and metric_value(r, "a/nosuch") is None
