"""Issue 45, the sweep machinery: a store is created atomically, a second sweep on a store
is refused in one line while the first runs, a scheduler that cannot be reached leaves
nothing behind, and reading a store (report, plot) writes nothing into it or beside it
but the report."""

from __future__ import annotations

import shutil
import threading
from pathlib import Path

import pytest

from ssm.cli import main
from ssm.store import ResultsStore, sweep_lock
from ssm.validation import ConfigError

ROOT = Path(__file__).resolve().parents[2]
EXP = ROOT / "examples" / "experiments" / "fig4_18.toml"


def test_two_sweeps_creating_one_store_at_once_both_open_it(tmp_path):
    """The check for the tables and their CREATE were not atomic: 'table meta already
    exists'. Eight openers released together, on a new file, each time."""
    for trial in range(5):
        path = tmp_path / f"s{trial}" / "results.sqlite"
        errors, barrier = [], threading.Barrier(8)

        def open_it(path=path, errors=errors, barrier=barrier):
            barrier.wait()
            try:
                ResultsStore.create_or_open(path, "id-1", {"name": "x"}).close()
            except Exception as exc:
                errors.append(exc)

        threads = [threading.Thread(target=open_it) for _ in range(8)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        assert errors == []
        store = ResultsStore.open_existing(path)
        assert store.done_keys() == set()
        store.close()


def test_a_second_sweep_on_a_running_store_is_refused_in_one_line(tmp_path, capsys):
    out = tmp_path / "res"
    with sweep_lock(out / "results.sqlite"):  # a sweep holding the store
        assert main(["sweep", str(EXP), "--cases", "1", "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "another sweep (pid " in err and "is running on" in err and "or another --out" in err
    assert not (out / "results.sqlite").exists()  # refused before the store was made
    # released (as by the holder's exit), the same command runs (on 10 s missions: the
    # lock is what is tested, not the 72 missions)
    assert main(["sweep", str(EXP), "--cases", "1", "--out", str(out), "--quiet",
                 "--set", "time.duration=10", "--workers", "1"]) == 0
    assert len(ResultsStore.open_existing(out / "results.sqlite").done_keys()) == 72


def test_the_lock_is_held_for_the_sweep_and_released_after(tmp_path):
    path = tmp_path / "results.sqlite"
    with sweep_lock(path), pytest.raises(ConfigError, match="another sweep"), sweep_lock(path):
        pass
    with sweep_lock(path):  # free again
        pass


@pytest.mark.parametrize("address", ["notanaddress", "http://127.0.0.1:9"])
def test_a_bad_scheduler_is_one_line_and_leaves_nothing(tmp_path, capsys, address):
    pytest.importorskip("distributed")
    out = tmp_path / "res"
    assert main(["sweep", str(EXP), "--cases", "1", "--scheduler", address,
                 "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--scheduler {address}: cannot reach" in err
    assert not out.exists()


def test_reading_a_store_writes_nothing_beside_it_but_the_report(tmp_path, capsys):
    store = tmp_path / "turning_radius_aircraft.sqlite"
    shutil.copy(ROOT / "docs" / "results" / "turning_radius_aircraft.sqlite", store)
    before = store.read_bytes()
    assert main(["report", str(store)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "turning_radius_aircraft.md", "turning_radius_aircraft.sqlite"]
    assert store.read_bytes() == before
    assert "(written to" in capsys.readouterr().out
