"""Flyability checks where users meet them: ``ssm check`` and ``ssm run`` warn about an
aircraft that will not fly the planners' plans, the run records its time outside the
arena, ``ssm export`` checks what it writes, and a run folder carries its own scenario."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import pytest

from ssm.cli import main

ROOT = Path(__file__).resolve().parents[2]
CASE = (ROOT / "examples" / "chapter4_case_study.toml").read_text()


def scenario(tmp_path: Path, agents: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(CASE.replace('vehicle = "kinematic"', agents))
    return p


def test_check_warns_when_the_turning_circle_does_not_fit_and_the_bank_is_too_steep(
        tmp_path, capsys):
    p = scenario(tmp_path, 'vehicle = "dubins"\nturn_radius = 80.0')
    assert main(["check", str(p)]) == 0
    err = capsys.readouterr().err.splitlines()
    assert any("the turning circle (160 m across, r_c 80.0 m from agents.turn_radius) does not "
               "fit the 100 m x 100 m arena" in line for line in err), err
    p = scenario(tmp_path, 'vehicle = "dubins"\nturn_radius = 5.0')
    assert main(["check", str(p)]) == 0
    err = capsys.readouterr().err
    assert "a 5 m turn at 20 m/s needs 83 deg of bank (8.2 g)" in err
    assert main(["check", str(ROOT / "examples" / "chapter4_case_study.toml")]) == 0
    assert capsys.readouterr().err == ""  # the thesis's vehicle turns on the spot


def test_check_says_which_routes_the_planner_plans(tmp_path, capsys):
    p = scenario(tmp_path, 'vehicle = "dubins"\nturn_radius = 30.0')
    p.write_text(p.read_text().replace('name = "greedy"', 'name = "reactive"'))
    assert main(["check", str(p)]) == 0
    out = capsys.readouterr()
    assert ("routes: waypoints valued on the vehicle's predicted flight at radius 30.0 m "
            "(planner.path_model 'vehicle')") in out.out
    assert "plans of short legs" not in out.err  # the plan is valued as the vehicle flies it
    assert main(["check", str(ROOT / "examples" / "chapter4_case_study.toml")]) == 0
    assert "routes: agile, turning on the spot" in capsys.readouterr().out


def test_a_run_records_its_time_outside_the_arena(tmp_path, capsys):
    p = scenario(tmp_path, 'vehicle = "dubins"\nturn_radius = 80.0')
    out = tmp_path / "run"
    assert main(["run", str(p), "--duration", "30", "--no-figures", "--quiet",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    frac = json.loads((out / "summary.json").read_text())["outside_arena_fraction"]
    assert len(frac) == 1 and 0.3 < frac[0] < 1.0
    assert f"outside the arena                   agent 0 {100 * frac[0]:.1f} %" in printed
    # the run folder holds its scenario, with the command line's overrides
    doc = json.loads((out / "scenario.json").read_text())
    assert doc["agents"]["turn_radius"] == 80.0 and doc["time"]["duration"] == 30


def test_check_never_opens_a_mavlink_connection(tmp_path, capsys):
    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    p = scenario(tmp_path, f'vehicle = "mavlink:tcp:127.0.0.1:{port}"')
    t0 = time.monotonic()
    assert main(["check", str(p)]) == 0
    assert time.monotonic() - t0 < 5.0
    p = scenario(tmp_path, 'vehicle = "mavlink:carrier-pigeon"')
    assert main(["check", str(p)]) == 2
    assert "agents.vehicle = 'mavlink:carrier-pigeon'" in capsys.readouterr().err


@pytest.fixture(scope="module")
def dubins40_run(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("d40")
    out = tmp / "run"
    p = scenario(tmp, 'vehicle = "dubins"\nturn_radius = 40.0')
    assert main(["run", str(p), "--duration", "40", "--no-figures", "--quiet",
                 "--out", str(out)]) == 0
    p.unlink()  # the run folder must stand alone
    return out


def test_export_checks_the_route_on_the_runs_aircraft_and_strict_refuses(
        dubins40_run, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "m.waypoints"
    assert main(["export", str(dubins40_run), "--format", "wpl", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "legs are shorter than the turns of dubins (r_c 40.0 m: the run's " \
           "agents.turn_radius) need" in err
    assert "--acceptance-radius 10 m is below half the turning radius" in err
    assert "outside the arena" in err
    assert "it is at ArduPilot SITL's default home" in err  # no silent default home
    out.unlink()
    assert main(["export", str(dubins40_run), "--format", "wpl", "--out", str(out),
                 "--strict"]) == 3
    err = capsys.readouterr().err
    assert not out.exists() and err.count("\n") == 1 and "not flyable, nothing written" in err
    # a radius that fits: no warning about legs or acceptance (the route still has the
    # points outside the arena where the r_c 40 m vehicle was when it replanned)
    assert main(["export", str(dubins40_run), "--format", "wpl", "--out", str(out),
                 "--turn-radius", "0.5", "--origin", "47.4,8.5,500"]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "outside the arena" in err
