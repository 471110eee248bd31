"""Issue 45's fuzzer, for the command line's options: each command of a finished run or
store (check, plot, report, tables, animate, export, fly) given option values a user might
type (wrong types, edges, huge, tiny, non-finite, paths that cannot be written). The promise
of the README: exit 0, 1 or 3 (not flyable under --strict), or 2 with exactly one line on
stderr; never a traceback. The same derandomised budget as test_fuzz_inputs.py
(SSM_FUZZ_EXAMPLES, SSM_FUZZ_RANDOM)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ssm.cli import main

from .test_fuzz_inputs import FUZZ

ROOT = Path(__file__).resolve().parents[2]
TEXT = st.sampled_from(["0", "-1", "1", "2", "1e-12", "1e308", "-1e308", "inf", "-inf", "nan",
                        "0.5", "1e9", "true", "", "x", "../../x", "[1]", "1,2", "-5,3",
                        "1,2,3", "9999999999999999999999", "--quiet", "NAME=1,2", "é"])
NUMBER = st.one_of(TEXT, st.floats(allow_nan=True, allow_infinity=True).map(repr),
                   st.integers(-10**6, 10**6).map(str))


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("fuzz") / "run"
    assert main(["run", str(ROOT / "examples" / "chapter4_case_study.toml"), "--duration", "6",
                 "--planner", "reactive", "--out", str(out), "--quiet", "--no-figures"]) == 0
    return out


def _exit_code(argv: list[str]) -> int:
    """What the shell sees: main's return value, or the code of an argparse exit."""
    try:
        return main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


def _promise(capsys, code: int) -> None:
    err = capsys.readouterr().err
    assert "Traceback" not in err, err
    assert code in (0, 1, 2, 3), (code, err)
    if code == 2:
        assert err.count("\n") == 1, err


def _options(names: list[str]):
    """One to three of ``names``, each with a drawn value."""
    return st.lists(st.tuples(st.sampled_from(names), NUMBER), min_size=1, max_size=3)


COMMANDS = {
    "export": (["--format", "plan"], ["--agent", "--replan", "--origin", "--heading", "--height",
                                      "--speed", "--land-heading", "--approach-distance",
                                      "--approach-height", "--fence", "--acceptance-radius",
                                      "--loiter-radius", "--turn-radius", "--format", "--end",
                                      "--frame", "--firmware", "--vehicle"]),
    "fly": ([], ["--turn-radius", "--bank-limit", "--roll-tau", "--wind", "--reach",
                 "--visit-tolerance", "--threshold", "--vehicle"]),
    "tables": ([], ["--table", "--format"]),
    "animate": (["--speed", "100"], ["--fps", "--speed", "--dpi"]),
}


@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_run_commands_keep_the_promise_for_any_option_value(command, run_folder, tmp_path,
                                                            capsys):
    fixed, names = COMMANDS[command]

    @FUZZ
    @given(_options(names))
    def check(options):
        out = tmp_path / ("out.gif" if command == "animate" else "out.file")
        argv = [command, str(run_folder), *fixed]
        for name, value in options:
            argv += [name, value]
        if command in ("export", "tables", "animate"):
            argv += ["--out", str(out)]
        _promise(capsys, _exit_code(argv))
        out.unlink(missing_ok=True)

    check()


def test_store_commands_keep_the_promise_for_any_option_value(tmp_path, capsys):
    store = tmp_path / "store.sqlite"
    shutil.copy(ROOT / "docs" / "results" / "turning_radius.sqlite", store)

    @FUZZ
    @given(st.sampled_from(["report", "plot"]), _options(["--format", "--figure", "--out"]))
    def check(command, options):
        argv = [command, str(store)]
        for name, value in options:
            # an --out into the test's folder (an existing file, a folder, a new name)
            argv += [name, str(tmp_path / value) if name == "--out" else value]
        _promise(capsys, _exit_code(argv))

    check()


def test_check_keeps_the_promise_for_any_set_option(tmp_path, capsys):
    keys = ["agents.speed", "agents.turn_radius", "agents.vehicle", "agents.count",
            "arena.length", "arena.cell_size", "time.dt", "time.duration", "targets.count",
            "planner.horizon", "planner.name", "sensor.footprint", "nosuch.key", "agents",
            ".", "a..b"]

    @FUZZ
    @given(st.lists(st.tuples(st.sampled_from(keys), NUMBER), min_size=1, max_size=3))
    def check(settings):
        argv = ["check", str(ROOT / "examples" / "chapter4_case_study.toml")]
        for key, value in settings:
            argv += ["--set", f"{key}={value}"]
        _promise(capsys, _exit_code(argv))

    check()


def test_a_set_through_a_value_that_is_not_a_table_is_one_line(capsys):
    # found by the fuzzer: --set agents=1 --set agents.speed=2 raised a TypeError
    argv = ["check", str(ROOT / "examples" / "chapter4_case_study.toml"),
            "--set", "agents=1", "--set", "agents.speed=2"]
    assert _exit_code(argv) == 2
    err = capsys.readouterr().err
    assert err == ("ssm: error: agents.speed cannot be set: agents = 1 is not a table; "
                   "allowed: a dotted key into a table, e.g. agents.speed\n")
