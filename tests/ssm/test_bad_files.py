"""Issue 45, files and outputs: an input file that is not text or cannot be read, an
output that cannot be written, and a name that would climb out of its folder each end in
one line on stderr and exit code 2, with nothing run and nothing written (the README's
promise). Each case is one the issue found ending in a traceback."""

from __future__ import annotations

import json
from pathlib import Path
from unittest import mock

import pytest

from ssm.cli import main

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter4_case_study.toml"


def _one_line(capsys, *needles: str) -> str:
    captured = capsys.readouterr()
    err = captured.err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, err
    return err


@pytest.fixture
def binary(tmp_path) -> Path:
    p = tmp_path / "binary.toml"
    p.write_bytes(b"\xff\xfe\x00name = 1")
    return p


def test_a_binary_scenario_or_experiment_is_one_line(binary, capsys):
    for cmd in (["check", str(binary)], ["run", str(binary), "--quiet"],
                ["sweep", str(binary), "--quiet"]):
        assert main(cmd) == 2
        _one_line(capsys, f"{binary} is not a UTF-8 text file (byte 0 is 0xff); expected a "
                          "TOML file")


def test_a_binary_base_scenario_named_by_an_experiment_is_one_line(binary, tmp_path, capsys):
    exp = tmp_path / "exp.toml"
    exp.write_text(f'name = "x"\nscenario = "{binary.name}"\nplanners = ["greedy"]\n')
    assert main(["sweep", str(exp), "--out", str(tmp_path / "res"), "--quiet"]) == 2
    _one_line(capsys, "is not a UTF-8 text file")
    assert not (tmp_path / "res").exists()


def test_an_unreadable_file_is_one_line(capsys):
    # (the tests may run as root, who reads anything: the refusal is simulated)
    with mock.patch.object(Path, "read_text", side_effect=PermissionError(13, "denied")):
        assert main(["check", str(CASE)]) == 2
    _one_line(capsys, "cannot be read (permission denied); expected a TOML file")


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_an_output_folder_that_is_a_file_or_cannot_be_made_is_one_line(
        command, tmp_path, capsys):
    src = CASE if command == "run" else ROOT / "examples" / "experiments" / "fig4_18.toml"
    extra = ["--duration", "2"] if command == "run" else ["--cases", "1"]
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    assert main([command, str(src), *extra, "--out", str(a_file), "--quiet"]) == 2
    _one_line(capsys, f"--out '{a_file}' is a file; allowed: a folder")
    assert a_file.read_text() == "keep me"
    under_a_file = a_file / "run"
    assert main([command, str(src), *extra, "--out", str(under_a_file), "--quiet"]) == 2
    _one_line(capsys, f"--out '{under_a_file}' cannot be created")


def test_output_files_that_are_folders_or_unwritable_are_one_line(tmp_path, capsys):
    folder = tmp_path / "folder"
    folder.mkdir()
    assert main(["aircraft", "design", "aerosonde", "--json", str(folder)]) == 2
    _one_line(capsys, f"--json '{folder}' is a folder; allowed: a file path")
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    assert main(["aircraft", "design", "aerosonde", "--json", str(blocker / "x.json")]) == 2
    _one_line(capsys, f"'{blocker}' is a file, not a folder")
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps({"speed": 20, "paths": [[[0, 0], [100, 0], [100, 100]]],
                                "arena": {"length": 500, "width": 500}}))
    assert main(["export", str(plan), "--format", "plan", "--origin", "47,8,500",
                 "--out", str(folder)]) == 2
    _one_line(capsys, f"--out '{folder}' is a folder")
    assert list(folder.iterdir()) == []


def test_a_scenario_name_that_climbs_out_of_the_runs_folder_is_refused(tmp_path, capsys,
                                                                       monkeypatch):
    monkeypatch.chdir(tmp_path)
    bad = tmp_path / "esc.toml"
    bad.write_text(CASE.read_text().replace('name = "chapter4-case-study"', 'name = "../../esc"'))
    assert main(["run", str(bad), "--duration", "2", "--quiet"]) == 2
    _one_line(capsys, "name = '../../esc' is not allowed; allowed: a name of letters, digits")
    assert list(tmp_path.iterdir()) == [bad]


@pytest.mark.parametrize("doc, message", [
    ({"speed": 20, "paths": [[[0, 0], [100, 0]]], "arena": {"length": 500}},
     'arena = {"length": 500} is not allowed; allowed: {"length": L, "width": W} in m'),
    ({"speed": "a", "paths": [[[0, 0], [100, 0]]]}, 'speed = "a" is not allowed'),
    ({"speed": 1e-12, "paths": [[[0, 0], [100, 0]]]},  # hung ssm export
     "speed = 1e-12 is not allowed; allowed: a speed in [0.1, 1000] m/s"),
    ({"speed": 20, "paths": [[[0, 0], [100, 0]]], "arena": {"length": "a", "width": 5}},
     'arena.length = "a" is not allowed; allowed: a length > 0 m'),
])
def test_a_plan_file_with_bad_fields_is_one_line_in_export(tmp_path, capsys, doc, message):
    plan = tmp_path / "plan.json"
    plan.write_text(json.dumps(doc))
    assert main(["export", str(plan), "--format", "plan", "--origin", "47,8,500"]) == 2
    _one_line(capsys, message)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan.json"]


def test_a_binary_plan_file_is_one_line_in_export_and_fly(binary, capsys):
    assert main(["export", str(binary), "--format", "plan", "--origin", "47,8,500"]) == 2
    _one_line(capsys, "is not a UTF-8 text file", "expected a plan JSON file or a run folder")
    assert main(["fly", str(binary)]) == 2
    _one_line(capsys, "is not a UTF-8 text file", "expected a plan JSON file")


# --- sizes with no bound, degenerate arenas, accepted nonsense (issue 45) -----------------


def _variant(tmp_path: Path, old: str, new: str) -> Path:
    text = CASE.read_text()
    assert old in text
    p = tmp_path / "s.toml"
    p.write_text(text.replace(old, new, 1))
    return p


@pytest.mark.parametrize("old, new, message", [
    ("length = 100.0", "length = 1e308",
     "arena.length = 1e+308 is 2.5e+307 cells of arena.cell_size = 4.0; allowed: at most "
     "1,000,000 cells"),  # hung ssm check
    ("cell_size = 4.0", "cell_size = 0.01",
     "makes 10000 x 10000 = 100,000,000 cells; allowed: at most 1,000,000"),  # hung the grid
    ("cell_size = 4.0", "cell_size = 100.0", "makes the arena one cell"),  # 0 / 0, NaN
    ("duration = 200.0", "duration = 1e-12", "is shorter than one step"),  # 0-step 'completed'
    ("horizon = 10.0", "horizon = 1e9", "allowed: at most 10,000 steps"),  # asked for 64 GiB
    ("speed = 20.0", "speed = 1e308", "agents.speed = 1e+308 is out of range; allowed: a "
     "number in [0.1, 1000.0]"),
    ("speed = 20.0", "speed = 1e-12", "agents.speed = 1e-12 is out of range"),
    ('vehicle = "kinematic"', 'vehicle = "dubins"\nturn_radius = 1000.0',
     "agents.turn_radius = 1000.0 is more than twice the arena's 100 m"),
])
def test_sizes_and_nonsense_are_refused_before_anything_runs(tmp_path, capsys, old, new,
                                                             message):
    p = _variant(tmp_path, old, new)
    assert main(["check", str(p)]) == 2
    _one_line(capsys, message)
    assert main(["run", str(p), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    _one_line(capsys, message)
    assert not (tmp_path / "run").exists()


def test_cases_beyond_the_files_bound_are_refused_before_the_store(tmp_path, capsys):
    exp = ROOT / "examples" / "experiments" / "fig4_18.toml"
    with pytest.raises(SystemExit) as e:
        main(["sweep", str(exp), "--cases", "1000000000", "--out", str(tmp_path / "r")])
    assert e.value.code == 2
    _one_line(capsys, "--cases: '1000000000' is not allowed; allowed: an integer in [1, 1000000]")
    assert not (tmp_path / "r").exists()


def test_a_huge_fly_radius_is_refused(capsys):
    from ssm.build import fly_vehicle
    from ssm.validation import ConfigError

    with pytest.raises(ConfigError, match=r"--turn-radius = 1e\+09 is not allowed; allowed: a radius "
                                          r"in \(0, 100000\] m"):
        fly_vehicle(None, 20.0, "dubins", turn_radius=1e9)
