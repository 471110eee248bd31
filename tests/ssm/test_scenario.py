import dataclasses
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from ssm.cli import main
from ssm.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"


def test_case_study_matches_section_4_5_1():
    s = load_scenario(CASE_STUDY)
    assert (s.arena.length, s.arena.width) == (100.0, 100.0)
    assert (s.arena.nx, s.arena.ny) == (25, 25)
    assert s.sensor.footprint == 5 and s.sensor.k == 2
    assert s.time.dt == 0.2 and s.time.steps == 1000
    assert s.agents.speed == 20.0 and s.agents.count == 1
    assert s.targets.count == 5 and s.targets.p_stay == 0.8 and s.targets.initial is None
    assert s.planner.horizon == 10.0 and s.planner.replan_period == 5.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.arena.length = 1.0


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


BASE = CASE_STUDY.read_text()


def _with(section: str, key: str, value: str) -> str:
    """The case study with one key of one table replaced (or added)."""
    lines, out, in_section, done = BASE.splitlines(), [], False, False
    for line in lines:
        if line.startswith("["):
            if in_section and not done:
                out.append(f"{key} = {value}")
                done = True
            in_section = line.strip() == f"[{section}]"
        if in_section and line.split("=")[0].strip() == key:
            out.append(f"{key} = {value}")
            done = True
            continue
        out.append(line)
    if in_section and not done:
        out.append(f"{key} = {value}")
    text = "\n".join(out) + "\n"
    tomllib.loads(text)
    return text


CASES = [
    ("unknown key", _with("targets", "speeed", "3.0"), "unknown key 'targets.speeed'"),
    ("wrong type", _with("targets", "count", '"five"'), "targets.count = 'five' has the wrong type"),
    ("float count", _with("targets", "count", "5.0"), "targets.count = 5.0 is a float"),
    ("p_s above 1", _with("targets", "p_stay", "1.5"), "targets.p_stay = 1.5 is out of range"),
    ("p_s below 0", _with("targets", "p_stay", "-0.1"), "allowed: a number in [0.0, 1.0]"),
    ("footprint too big", _with("sensor", "footprint", "27"), "larger than the arena"),
    ("footprint not dividing", _with("sensor", "footprint", "7"), "does not divide the grid"),
    ("even footprint", _with("sensor", "footprint", "4"), "sensor.footprint = 4 is even"),
    ("cell size", _with("arena", "cell_size", "3.0"), "arena.cell_size = 3.0 does not divide"),
    ("zero speed", _with("agents", "speed", "0.0"), "agents.speed = 0.0 is out of range"),
    ("negative speed", _with("agents", "speed", "-20"), "allowed: a number in [0.1, 1000.0]"),
    ("zero dt", _with("time", "dt", "0"), "time.dt = 0 is out of range"),
    ("negative duration", _with("time", "duration", "-5.0"), "time.duration = -5.0"),
    ("too many agents", _with("agents", "count", "700"), "agents.count = 700 is more agents"),
    ("unknown planner", _with("planner", "name", '"astar"'), "planner.name = 'astar' is not a known"),
    ("planner for other targets", _with("planner", "name", '"dynamic"'), "plans for evasive targets, not for targets.kind = 'random'"),
    ("replan > horizon", _with("planner", "replan_period", "12.0"), "planner.replan_period = 12.0"),
    ("point outside", _with("targets", "initial", "[[1.0, 2.0], [3.0, 4.0], [5.0, 6.0], [7.0, 8.0], [150.0, 1.0]]"), "outside the arena"),
    ("wrong point count", _with("agents", "start", "[[1.0, 2.0], [3.0, 4.0]]"), "agents.start has 2 points"),
    ("agent outside", _with("agents", "start", "[[150.0, 1.0]]"), "agents.start point [150.0, 1.0] is outside the arena"),
    ("zero comm range", _with("agents", "comm_range", "0.0"), "agents.comm_range = 0.0 is out of range; allowed: a number > 0.0"),
    ("negative comm range", _with("agents", "comm_range", "-10.0"), "agents.comm_range = -10.0 is out of range"),
    ("comm range for a central planner",
     _with("agents", "comm_range", "30.0").replace("count = 1\n", "count = 3\n", 1),
     "agents.comm_range = 30 limits what the agents of a team planner share, but planner.name "
     "= 'greedy' plans for all agents at once; allowed: planner.name in cooperative, "
     "noncooperative, or no agents.comm_range"),
    ("unknown vehicle", _with("agents", "vehicle", '"zeppelin"'), "agents.vehicle = 'zeppelin' is not a known vehicle"),
    ("dubins without radius", _with("agents", "vehicle", '"dubins"'), "agents.turn_radius = 0.0 is not positive"),
    ("bad table", "arena = 3\n", "arena = 3 has the wrong type"),
    ("missing arena key", "[arena]\nlength = 100.0\nwidth = 100.0\n", "missing key 'arena.cell_size'"),
    ("not toml", "[arena\n", "is not valid TOML"),
]


@pytest.mark.parametrize(("label", "text", "message"), CASES, ids=[c[0] for c in CASES])
def test_config_errors_are_one_line_with_exit_code_2(tmp_path, capsys, label, text, message):
    path = _write(tmp_path, text)
    code = main(["run", str(path), "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err
    assert err.count("\n") == 1 and err.startswith("ssm: error: ")
    assert str(path) in err
    assert not (tmp_path / "run").exists()  # nothing ran


def test_missing_file(capsys, tmp_path):
    assert main(["check", str(tmp_path / "nope.toml")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_cli_flag_overrides_are_validated_too(capsys, tmp_path):
    code = main(["run", str(CASE_STUDY), "--planner", "nope", "--out", str(tmp_path / "r")])
    assert code == 2
    assert "planner.name = 'nope'" in capsys.readouterr().err


def test_console_script_reports_one_line_and_exit_2(tmp_path):
    path = _write(tmp_path, _with("targets", "p_stay", "2.0"))
    exe = Path(sys.executable).with_name("ssm")
    proc = subprocess.run([str(exe), "run", str(path)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        f"ssm: error: {path}: targets.p_stay = 2.0 is out of range; allowed: a number in [0.0, 1.0]"
    ]
    assert not (tmp_path / "runs").exists()


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("run", "check", "planners"):
        assert cmd in out
