"""Issue 45: a resource estimate before a run or sweep starts, and a refusal, in one line and
before anything is written, of a mission that cannot fit (ssm.resources)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ssm.cli import main
from ssm.resources import GiB, MiB, check_fits, duration, estimate, size
from ssm.scenario import load_scenario
from ssm.validation import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CH4 = ROOT / "examples" / "chapter4_case_study.toml"
HUGE = ["--set", "arena.length=4000", "--set", "arena.width=4000", "--set",
        "targets.count=10000"]  # 10,000 belief maps of 1,000,000 cells: 80 GB a copy

PEAK = """
import json, resource, sys
from ssm.build import run_scenario
from ssm.scenario import load_scenario
s = load_scenario(sys.argv[1], json.loads(sys.argv[2]))
run_scenario(s)
# VmHWM, the peak of this address space: ru_maxrss would keep the (larger) peak of the
# process the test runner forked this one from, across the exec
hwm = [line for line in open("/proc/self/status") if line.startswith("VmHWM:")]
print(int(hwm[0].split()[1]) * 1024 if hwm else resource.getrusage(
    resource.RUSAGE_SELF).ru_maxrss * 1024)
"""


def _peak(over: dict) -> int:
    out = subprocess.run([sys.executable, "-c", PEAK, str(CH4), json.dumps(over)],
                         capture_output=True, text=True, check=True, cwd=ROOT, timeout=300)
    return int(out.stdout.split()[-1])


def test_the_memory_estimate_follows_what_a_run_takes():
    """The estimate's growth from a small mission to one of 200 belief maps of 62,500 cells
    against the peak resident memory measured (an independent figure: the kernel's)."""
    small = {"planner.name": "greedy", "time.duration": 4.0}
    big = small | {"arena.length": 1000.0, "arena.width": 1000.0, "targets.count": 200}
    measured = _peak(big) - _peak(small)
    est = (estimate(load_scenario(CH4, big), recorded=False).memory
           - estimate(load_scenario(CH4, small), recorded=False).memory)
    assert measured > 150 * MiB  # the maps dominate: the check below can fail
    assert 0.67 < est / measured < 1.5, (est / MiB, measured / MiB)


def test_the_estimate_grows_with_every_size():
    base = estimate(load_scenario(CH4, {"planner.name": "reactive"}))
    for key, value in [("targets.count", 50), ("time.duration", 800.0),
                       ("planner.iterations", 1500)]:
        grown = estimate(load_scenario(CH4, {"planner.name": "reactive", key: value}))
        assert grown.cpu_s > base.cpu_s, key
        assert grown.memory >= base.memory, key
    # a larger arena takes more memory; fewer detections there, so fewer plans
    wide = estimate(load_scenario(CH4, {"planner.name": "reactive", "arena.length": 400.0}))
    assert wide.memory > base.memory and wide.plans < base.plans
    assert estimate(load_scenario(CH4, {}), recorded=False).disk == 0
    assert base.disk > 0
    untraced = estimate(load_scenario(CH4, {"planner.name": "reactive", "output.trace": False}))
    assert untraced.disk < base.disk  # what the disk refusal suggests must help


def test_a_run_that_cannot_fit_in_memory_is_refused_before_anything_is_written(tmp_path,
                                                                                capsys):
    out = tmp_path / "run"
    for argv in (["run", str(CH4), *HUGE, "--out", str(out)], ["check", str(CH4), *HUGE]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err
        assert "would need" in err and "belief maps of 1,000,000 cells" in err, err
        assert "GiB available; allowed: fewer targets" in err, err
    assert not out.exists()


def test_the_api_refuses_it_too(tmp_path):
    import ssm

    with pytest.raises(ConfigError, match="of memory"):
        ssm.run(CH4, overrides={"arena.length": 4000, "arena.width": 4000,
                                "targets.count": 10000}, out=tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_a_sweep_counts_its_workers_and_is_refused_before_its_store(tmp_path, capsys,
                                                                    monkeypatch):
    import ssm.resources

    need = estimate(load_scenario(CH4, {"planner.name": "greedy"}), recorded=False).memory
    # room for one mission, not two
    monkeypatch.setattr(ssm.resources, "available_memory", lambda: int(1.5 * need))
    base = ["sweep", str(CH4), "--vary", "targets.count=4,5", "--planners", "greedy",
            "--cases", "1", "--quiet", "--set", "time.duration=2"]
    assert main([*base, "--workers", "2", "--out", str(tmp_path / "two")]) == 2
    err = capsys.readouterr().err
    assert "each, 2 at once" in err and "fewer workers" in err, err
    assert not (tmp_path / "two").exists()
    assert main([*base, "--workers", "1", "--out", str(tmp_path / "one")]) == 0
    assert (tmp_path / "one" / "results.sqlite").exists()


def test_a_run_longer_than_allowed_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("SSM_MAX_RUN_CPU_S", "5")
    argv = ["run", str(CH4), "--planner", "reactive", "--set", "planner.iterations=1000000",
            "--out", str(tmp_path / "r")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "of CPU" in err and "allowed: at most 5 s a mission" in err
    assert not (tmp_path / "r").exists()
    monkeypatch.setenv("SSM_MAX_RUN_CPU_S", "soon")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err == ("ssm: error: SSM_MAX_RUN_CPU_S = 'soon' is not allowed; allowed: a "
                   "positive number of seconds (or unset: 30 days)\n")


def test_a_run_folder_larger_than_the_free_disk_is_refused(tmp_path, monkeypatch):
    import shutil

    need = estimate(load_scenario(CH4, {}))
    monkeypatch.setattr(shutil, "disk_usage", lambda p: shutil._ntuple_diskusage(
        10 * GiB, 10 * GiB, need.disk // 2))
    with pytest.raises(ConfigError, match=r"would write about .* free; allowed: a shorter"):
        check_fits(need, out_dir=tmp_path / "new" / "run")  # a folder not made yet
    check_fits(need)  # without a run folder nothing is written


def test_a_large_run_says_what_it_needs_before_it_starts(tmp_path, capsys, monkeypatch):
    import ssm.resources

    monkeypatch.setattr(ssm.resources, "LARGE_CPU_S", 0.0)
    assert main(["run", str(CH4), "--duration", "2", "--no-figures", "--out",
                 str(tmp_path / "r")]) == 0
    err = capsys.readouterr().err
    assert err.startswith("ssm: this run needs about ") and "of CPU (10 steps" in err, err


def test_sizes_and_durations_read_as_a_person_reads_them():
    assert [size(v) for v in (512, 3.5 * MiB, 2.25 * GiB)] == ["512 B", "3.5 MiB", "2.2 GiB"]
    assert [duration(v) for v in (40, 720, 3 * 3600, 40 * 86400, 3 * 365 * 86400)] == [
        "40 s", "12 min", "3.0 h", "40 days", "3 years"]


def test_workers_are_bounded(capsys):
    # found by the fuzzer: --workers 9999999999999999999999 was taken (a process a mission)
    with pytest.raises(SystemExit) as exit_:
        main(["sweep", str(ROOT / "examples" / "experiments" / "fig4_18.toml"),
              "--workers", "9999999999999999999999", "--dry-run"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err == ("ssm sweep: error: argument --workers: '9999999999999999999999' is not "
                   "allowed; allowed: an integer in [1, 1024] (local worker processes)\n")
