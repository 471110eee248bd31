"""Issue 45's fuzzer: property-based mutations of the shipped scenario, experiment and plan
files (types, ranges, huge and tiny numbers, NaN, missing and extra keys, other
encodings), fed to the CLI as a user would. The promise: exit code 0 or 2; on 2 exactly
one line on stderr and no traceback, and no file written. A fixed, derandomised budget
(seeded: the same examples every run) keeps `make test` within its time; raise
SSM_FUZZ_EXAMPLES to fuzz longer, with SSM_FUZZ_RANDOM=1 for new examples each run
(docs/reliability.md)."""

from __future__ import annotations

import copy
import json
import math
import os
import tomllib
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ssm.cli import main

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "examples").glob("*.toml"))
BUDGET = int(os.environ.get("SSM_FUZZ_EXAMPLES", "60"))
# SSM_FUZZ_RANDOM=1: new examples each run (exploring; a failure prints its reproducer)
FUZZ = settings(max_examples=BUDGET, deadline=None, database=None,
                derandomize=os.environ.get("SSM_FUZZ_RANDOM") != "1",
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

# values a user might put anywhere: wrong types, edges, huge and tiny, non-finite
VALUES = st.one_of(
    st.sampled_from([0, -1, 1, 2, 3, 1e-12, 1e308, -1e308, math.inf, -math.inf, math.nan,
                     0.5, 1e9, True, False, "", "x", "../../x", [], [1], [[1, 2]], {},
                     {"a": 1}, 2**63, -(2**63)]),
    st.integers(-10**6, 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
)


def toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v) if -(2**63) <= v < 2**63 else json.dumps(str(v))
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def to_toml(doc: dict) -> str:
    lines = [f"{json.dumps(k)} = {toml_value(v)}" for k, v in doc.items()
             if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines.append(f"[{json.dumps(k)}]")
            lines += [f"{json.dumps(kk)} = {toml_value(vv)}" for kk, vv in v.items()]
    return "\n".join(lines) + "\n"


@st.composite
def mutated(draw, doc: dict) -> dict:
    """``doc`` with one to three keys changed, dropped or added."""
    doc = json.loads(json.dumps(doc))  # a deep copy (the shipped files hold no NaN)
    for _ in range(draw(st.integers(1, 3))):
        places = [doc] + [v for v in doc.values() if isinstance(v, dict)]
        where = places[draw(st.integers(0, len(places) - 1))]
        keys = list(where)
        action = draw(st.sampled_from(["set", "set", "set", "drop", "add"]))
        if action == "drop" and keys:
            where.pop(draw(st.sampled_from(keys)))
        elif action == "add":
            where[draw(st.sampled_from(["speed", "extra", "count", "horizon", "wind"]))] = \
                copy.deepcopy(draw(VALUES))  # sampled_from shares its objects
        elif keys:
            where[draw(st.sampled_from(keys))] = copy.deepcopy(draw(VALUES))
    return doc


def _check_promise(capsys, code: int, out_dir: Path | None = None) -> None:
    err = capsys.readouterr().err
    assert code in (0, 2), (code, err)
    assert "Traceback" not in err, err
    if code == 2:
        assert err.count("\n") == 1, err
        if out_dir is not None:
            assert not out_dir.exists()


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_mutated_scenarios_keep_the_promise_of_ssm_check(path, tmp_path, capsys):
    base = tomllib.loads(path.read_text())

    @FUZZ
    @given(mutated(base))
    def check(doc):
        f = tmp_path / "s.toml"
        f.write_text(to_toml(doc))
        _check_promise(capsys, main(["check", str(f)]))

    check()


def test_bytes_that_are_not_toml_keep_the_promise(tmp_path, capsys):
    text = (ROOT / "examples" / "chapter4_case_study.toml").read_bytes()

    @FUZZ
    @given(st.binary(min_size=1, max_size=64), st.integers(0, len(text)))
    def check(junk, at):
        f = tmp_path / "s.toml"
        f.write_bytes(text[:at] + junk + text[at:])  # bytes spliced into a real file
        _check_promise(capsys, main(["check", str(f)]))

    check()


def test_mutated_experiments_are_one_line_config_errors(tmp_path):
    from ssm.experiment import load_experiment
    from ssm.validation import ConfigError

    exp = ROOT / "examples" / "experiments" / "fig4_18.toml"
    base = tomllib.loads(exp.read_text())
    base["scenario"] = str((exp.parent / base["scenario"]).resolve())

    @FUZZ
    @given(mutated(base))
    def check(doc):
        f = tmp_path / "e.toml"
        f.write_text(to_toml(doc))
        try:
            load_experiment(f)
        except ConfigError as e:
            assert "\n" not in str(e)

    check()


def test_mutated_plan_files_keep_the_promise_of_ssm_export(tmp_path, capsys):
    base = {"speed": 20.0, "dt": 0.2, "paths": [[[10.0, 10.0], [90.0, 10.0], [90.0, 90.0]]],
            "arena": {"length": 100.0, "width": 100.0, "cell_size": 4.0, "footprint": 5}}

    @FUZZ
    @given(mutated(base))
    def check(doc):
        f = tmp_path / "plan.json"
        f.write_text(json.dumps(doc))
        out = tmp_path / "out.plan"
        code = main(["export", str(f), "--format", "plan", "--origin", "47,8,500",
                     "--out", str(out)])
        _check_promise(capsys, code, out)
        out.unlink(missing_ok=True)

    check()
