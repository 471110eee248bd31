"""benchmarks/timing_by_run.py: the per-run CPU figures docs/performance.md quotes."""

from __future__ import annotations

import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from ssm.store import ResultRow, ResultsStore

SCRIPT = Path(__file__).resolve().parents[2] / "benchmarks" / "timing_by_run.py"

# (agents, targets) cells; CPU per plan of run 1, run 2 is the same work on a machine 1.5x
# slower, except one cell whose cooperative plan is 3x slower (the median must ignore it).
CPU = {(2, 2): (0.40, 0.10), (2, 3): (0.60, 0.20), (3, 3): (1.00, 0.20)}


def make_store(path: Path) -> None:
    store = ResultsStore.create_or_open(path, "timing-test", {"name": "timing-test"})
    finished = []
    for run, t0 in enumerate((1_000_000.0, 1_000_000.0 + 3600)):  # an hour apart
        for (m, n), (coop, noncoop) in CPU.items():
            slow = 1.5 if run else 1.0
            for planner, cpu in (("cooperative", coop * slow * (2 if run and m == 3 else 1)),
                                 ("noncooperative", noncoop * slow)):
                key = f"{run}-{m}-{n}-{planner}"
                store.add(ResultRow(key, {"agents.count": m, "targets.count": n}, planner,
                                    run, "completed", None, {},
                                    {"planning_cpu_s.mean": cpu}))
                finished.append((t0 + 60 * (len(finished) % 6), key))  # a minute apart
    store.add(ResultRow("broken", {"agents.count": 2, "targets.count": 2}, "cooperative", 9,
                        "error", "boom", {}, {}))
    store.close()
    con = sqlite3.connect(path)
    with con:
        con.executemany("update results set finished_at = ? where key = ?", finished)
        con.execute("update results set finished_at = 1000010 where key = 'broken'")
    con.close()


def run_script(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True,
                          text=True, timeout=60)


def test_runs_are_split_at_gaps_and_compared_cell_by_cell(tmp_path: Path) -> None:
    store = tmp_path / "s.sqlite"
    make_store(store)
    out = run_script(str(store), "--gap", "12")
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert [ln.split(",")[0] for ln in lines if ln.startswith("run ")] == [
        "run 1: 6 missions", "run 2: 6 missions"]
    # median over the three cells of 1.5, 1.5, 3.0 (cooperative) and 1.5 x3 (non-cooperative)
    after_run_2 = lines[[ln.startswith("run 2") for ln in lines].index(True) + 1]
    assert after_run_2.strip() == (
        "cooperative: CPU per plan x1.50 of run 1 (median over 3 cells, x1.50-3.00)")
    assert any("noncooperative: CPU per plan x1.50 of run 1" in ln for ln in lines)
    # run 1: m = 2 cells 4.0 and 3.0 -> 3.5; m = 3: 5.0.  Run 2: m = 3 doubles to 10.0.
    ratios = [ln.strip() for ln in lines if "cooperative / non-cooperative" in ln]
    assert ratios == ["cooperative / non-cooperative CPU: m = 2: 3.50, m = 3: 5.00",
                      "cooperative / non-cooperative CPU: m = 2: 3.50, m = 3: 10.00"]


def test_one_run_when_the_gap_is_longer_than_the_pause(tmp_path: Path) -> None:
    store = tmp_path / "s.sqlite"
    make_store(store)
    out = run_script(str(store), "--gap", "120")
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("run 1: 12 missions")
    assert "run 2" not in out.stdout


@pytest.mark.parametrize(("args", "message"), [
    (["missing.sqlite"], "error: no store at missing.sqlite"),
    (["STORE", "--gap", "0"], "error: --gap must be a positive number of minutes, got 0.0"),
])
def test_bad_input_is_one_line(tmp_path: Path, args: list[str], message: str) -> None:
    store = tmp_path / "s.sqlite"
    make_store(store)
    out = run_script(*[str(store) if a == "STORE" else a for a in args])
    assert out.returncode == 1
    assert out.stderr.strip().splitlines() == [out.stderr.strip()]
    assert out.stderr.startswith(message)
