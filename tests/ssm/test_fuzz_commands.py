"""Issue 45's options fuzzer, for the commands that do work: ``ssm run``, ``ssm sweep`` and
``ssm aircraft`` given option values a user might type. The promise of the README: exit 0
or 1, or 2 with exactly one line on stderr and nothing written; never a traceback. A run's
or a sweep's size is bounded by the resource estimate (SSM_MAX_RUN_CPU_S, set low here: a
valid but large value is refused in one line instead of running for long). Half the
budget of test_fuzz_inputs.py (each example may run a mission)."""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from .test_fuzz_inputs import FUZZ
from .test_fuzz_options import NUMBER, _exit_code

ROOT = Path(__file__).resolve().parents[2]
CH4 = str(ROOT / "examples" / "chapter4_case_study.toml")
SLOW = settings(FUZZ, max_examples=max(10, FUZZ.max_examples // 2))

NAMES = st.sampled_from(["reactive", "fsoa", "greedy", "hybrid", "dynamic", "cooperative",
                         "lawnmower", "kinematic", "dubins", "jsbsim:aerosonde",
                         "jsbsim:nosuch", "jsbsim:", "mavlink:nonsense", "jsbsim:../x"])
VALUE = st.one_of(NUMBER, NAMES)
SET_KEYS = st.sampled_from([
    "agents.speed", "agents.turn_radius", "agents.vehicle", "agents.count", "agents.wind",
    "arena.length", "arena.cell_size", "time.dt", "time.duration", "targets.count",
    "targets.kind", "planner.horizon", "planner.name", "planner.iterations",
    "planner.samples", "planner.path_model", "sensor.footprint", "output.trace", "nosuch"])
SETTING = st.tuples(SET_KEYS, VALUE).map(lambda kv: f"{kv[0]}={kv[1]}")


def _promise(capsys, code: int, out: Path) -> None:
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert code in (0, 1, 2), (code, err)
    if code == 2:
        assert err.count("\n") == 1, err
        assert not out.exists() or not any(out.iterdir()), f"written on bad input: {err}"


@pytest.fixture(autouse=True)
def _short_missions(monkeypatch):
    monkeypatch.setenv("SSM_MAX_RUN_CPU_S", "3")


def test_run_keeps_the_promise_for_any_option_value(tmp_path, capsys):
    options = st.lists(st.one_of(
        st.tuples(st.sampled_from(["--planner", "--seed", "--duration", "--vehicle"]), VALUE),
        st.tuples(st.just("--set"), SETTING)), min_size=1, max_size=3)
    runs = iter(range(10**6))

    @SLOW
    @given(options)
    def check(opts):
        out = tmp_path / f"run{next(runs)}"
        argv = ["run", CH4, "--duration", "4", "--quiet", "--no-figures"]
        for name, value in opts:
            argv += [name, value]
        _promise(capsys, _exit_code([*argv, "--out", str(out)]), out)

    check()


def test_sweep_keeps_the_promise_for_any_option_value(tmp_path, capsys):
    """The options of a sweep that is run, and (--dry-run) of one that is only counted,
    where --cases and --vary may be any size."""
    vary = st.one_of(NUMBER, st.tuples(SET_KEYS, st.lists(VALUE, min_size=1, max_size=3))
                     .map(lambda kv: f"{kv[0]}={','.join(kv[1])}"))
    run_opts = st.lists(st.one_of(
        st.tuples(st.sampled_from(["--workers", "--scheduler", "--name", "--seed",
                                   "--planners"]), VALUE),
        st.tuples(st.just("--set"), SETTING),
        st.tuples(st.just("--planner-set"), st.tuples(NAMES, SET_KEYS, VALUE).map(
            lambda t: f"{t[0]}.{t[1].split('.')[-1]}={t[2]}"))), min_size=1, max_size=3)
    dry_opts = st.lists(st.tuples(st.sampled_from(["--cases", "--vary", "--workers"]), vary),
                        min_size=1, max_size=3)
    sweeps = iter(range(10**6))

    @SLOW
    @given(st.booleans(), run_opts, dry_opts)
    def check(dry, opts, counted):
        out = tmp_path / f"sweep{next(sweeps)}"
        argv = ["sweep", CH4, "--vary", "targets.count=2,3", "--planners", "greedy",
                "--cases", "1", "--workers", "1", "--quiet", "--set", "time.duration=2"]
        for name, value in opts + (counted if dry else []):
            if name == "--scheduler" and not value.startswith(("tcp://127.0.0.1", "x", "")):
                value = f"tcp://127.0.0.1:{value}"  # never anything but this machine
            argv += [name, value]
        _promise(capsys, _exit_code([*argv, *(["--dry-run"] if dry else []),
                                     "--out", str(out)]), out)

    check()


def test_aircraft_keeps_the_promise_for_any_option_value(tmp_path, capsys):
    model = st.sampled_from(["aerosonde", "c172p", "nosuch", "", "../x", str(tmp_path),
                             str(tmp_path / "none")])
    opts = st.lists(st.tuples(st.sampled_from(["--speed", "--altitude", "--json"]), NUMBER),
                    min_size=0, max_size=2)

    @SLOW
    @given(st.sampled_from(["design", "info", "list"]), model, opts)
    def check(command, name, options):
        argv = ["aircraft", command] + ([name] if command != "list" else [])
        for option, value in options:
            if command == "list":
                continue
            argv += [option, str(tmp_path / "j" / value) if option == "--json" else value]
        _promise(capsys, _exit_code(argv), tmp_path / "nothing")

    check()


@pytest.mark.parametrize(("vehicle", "says"), [
    ("mavlink:nonsense", "bad MAVLink connection string 'nonsense'"),
    ("mavlink:udpin:127.0.0.1:65535", "bad port 65536"),  # agent 1's is the port + 1
])
def test_a_mavlink_vehicle_whose_connection_cannot_be_is_one_line(vehicle, says, tmp_path,
                                                                    capsys):
    # found by the fuzzer: a ValueError traceback from the link, after the run had started
    out = tmp_path / "run"
    scenario = str(ROOT / "examples" / "chapter6_random_case_study.toml")
    assert _exit_code(["run", scenario, "--vehicle", vehicle, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"agents.vehicle = '{vehicle}': {says}" in err, err
    assert not out.exists()
