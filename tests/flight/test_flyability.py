"""The flyability report (flight.flyability, `ssm fly` via flight.fly_command and the
composition root's vehicle, ssm.build.fly_vehicle)."""

from __future__ import annotations

import argparse
import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from flight.fly_command import EXIT_NOT_FLYABLE, add_fly_parser, run_fly
from flight.flyability import assess, load_input, sampling
from flight.refly import fly_windows
from ssm.build import fly_vehicle, make_vehicles
from ssm.cli import main
from ssm.runner import run_mission
from ssm.scenario import load_scenario
from ssm.validation import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter4_case_study.toml"


def fly_args(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_fly_parser(p.add_subparsers()).set_defaults(resolve_vehicle=fly_vehicle)
    return p.parse_args(["fly", *argv])


def write_plan(tmp_path: Path, data: dict) -> Path:
    p = tmp_path / "plan.json"
    p.write_text(json.dumps(data))
    return p


def dubins(r_c: float, speed: float = 20.0):
    """The thesis's Dubins vehicle of radius r_c (it banks at once)."""
    return fly_vehicle(None, speed, "dubins", r_c, roll_tau_s=0.0)


def corner_run(tmp_path: Path) -> Path:
    """A hand-made run folder: target 0 detected in cell (14, 10), just outside the corner
    of the path (10, 50) -> (50, 50) -> (50, 90); the plan revisits it (monitors [[0]])."""
    run = tmp_path / "run"
    run.mkdir()
    (run / "events.jsonl").write_text(
        '{"t": 0.0, "event": "detection", "target": 0, "cell": [14, 10]}\n'
        '{"t": 0.0, "event": "replan", "paths": [[[10, 50], [50, 50], [50, 90]]], '
        '"monitors": [[0]]}\n')
    (run / "summary.json").write_text('{"sim_time_s": 6.0}')
    return run


def test_a_straight_plan_is_flown_exactly_and_is_flyable(tmp_path):
    plan = write_plan(tmp_path, {"speed": 20.0, "paths": [[[10.0, 42.0], [90.0, 42.0]]]})
    rep = assess(load_input(plan), dubins(5.0))
    ag = rep["agents"][0]
    # on the line until, one acceptance radius (r_c) before the end, it turns into its orbit
    assert ag["cross_track_m"]["rms"] < 0.5 and ag["cross_track_m"]["max"] < 5.0
    assert abs(ag["lag_s"]["max"]) <= 5.0 / 20.0 + sampling(load_input(plan))[0]
    assert ag["coverage"]["timed_fraction"] > 0.98  # all but the end it cut to orbit
    assert ag["peak_bank_deg"] == 0.0 and ag["verdict"] == rep["verdict"] == "FLYABLE"


def test_cross_track_error_grows_with_the_turning_radius_and_matches_the_corner_cut(tmp_path):
    plan = write_plan(tmp_path, {"speed": 20.0,
                                 "paths": [[[10.0, 10.0], [70.0, 10.0], [70.0, 90.0]]]})
    inp = load_input(plan)
    maxima = [assess(inp, dubins(r))["agents"][0]["cross_track_m"]["max"]
              for r in (0.5, 5.0, 15.0)]
    assert maxima[0] < maxima[1] < maxima[2]
    # a 90 degree corner flown as a fillet of radius rho cuts it by rho (sqrt 2 - 1); the
    # L1 loop turns at r_c, switching r_c early: the cut lies within [0.2, 1.5] r_c
    assert 0.2 * 15.0 <= maxima[2] <= 1.5 * 15.0


def test_probability_mass_coverage_when_the_plan_gives_a_map(tmp_path):
    prob = np.zeros((25, 25))
    prob[10, 5] = 0.7  # on the straight path (y = 42 m is row 10)
    prob[24, 24] = 0.3  # never under a footprint
    plan = write_plan(tmp_path, {"speed": 20.0, "paths": [[[10.0, 42.0], [90.0, 42.0]]],
                                 "prob_map": prob.tolist()})
    rep = assess(load_input(plan), dubins(5.0))
    assert rep["coverage_measure"] == "cells and probability mass"
    assert rep["agents"][0]["coverage"]["timed_mass_fraction"] == pytest.approx(1.0)


def test_a_monitoring_visit_outside_a_tight_corner_is_missed_only_with_a_large_radius(
        tmp_path):
    run = corner_run(tmp_path)
    inp = load_input(run, CASE)
    assert inp.windows[0].monitor_cells == [10 * 25 + 14]
    small = assess(inp, dubins(0.01))["agents"][0]["monitoring_visits"]
    large = assess(inp, dubins(20.0))["agents"][0]["monitoring_visits"]
    assert (small["planned"], small["missed"]) == (1, 0)
    assert (large["planned"], large["missed"]) == (1, 1)


@pytest.fixture(scope="module")
def kinematic_run(tmp_path_factory) -> Path:
    s = load_scenario(CASE, {"seed": 2, "time.duration": 40.0, "output.figures": False})
    out = tmp_path_factory.mktemp("kin") / "run"
    run_mission(s, vehicles=make_vehicles(s), out_dir=out)
    return out


def test_ssm_fly_on_a_real_run_writes_the_report_and_the_figure(kinematic_run, tmp_path,
                                                                 capsys, monkeypatch):
    out = tmp_path / "fly"
    monkeypatch.chdir(tmp_path)  # from another folder: the run's own scenario.json is used
    assert run_fly(fly_args(str(kinematic_run), "--turn-radius", "5", "--roll-tau", "0", "--out",
                            str(out))) == 0
    rep = json.loads((out / "flyability.json").read_text())
    assert (out / "flyability.png").stat().st_size > 10_000
    replans = sum(1 for line in (kinematic_run / "events.jsonl").open() if '"replan"' in line)
    ag = rep["agents"][0]
    assert ag["plans"] == replans
    assert rep["grid"]["source"].endswith("scenario.json")
    assert rep["vehicle"]["sources"]["turn_radius_m"] == "--turn-radius"
    assert 0.0 < ag["cross_track_m"]["rms"] <= ag["cross_track_m"]["max"]
    assert 0.0 < ag["coverage"]["timed_fraction"] <= ag["coverage"]["mission_fraction"] <= 1.0
    # a 5 m turn at 20 m/s needs 83 deg of bank: beyond the 45 deg default limit
    assert ag["peak_bank_deg"] == pytest.approx(math.degrees(math.atan(400 / (9.80665 * 5))),
                                                abs=0.5)
    assert rep["verdict"] == "NOT FLYABLE" and any("peak bank 83" in r for r in ag["reasons"])
    printed = capsys.readouterr().out
    assert "xtrack rms" in printed and "verdict   NOT FLYABLE" in printed
    # r_c -> 0 re-flies the kinematic plans almost exactly (where a plan runs out the
    # kinematic vehicle hovers and the Dubins one orbits, so not to the centimetre)
    tiny = assess(load_input(kinematic_run), dubins(0.01))["agents"][0]
    assert tiny["cross_track_m"]["rms"] < 1.0
    assert tiny["coverage"]["timed_fraction"] > 0.97
    assert rep["coverage_measure"] == "cells and probability mass"


def test_a_kinematic_run_is_re_flown_at_the_bank_limit_by_default(kinematic_run):
    fv = fly_vehicle(load_input(kinematic_run).scenario, 20.0)
    assert fv.label == "dubins" and fv.bank_limit_deg == 45.0
    assert fv.turn_radius_m == pytest.approx(400.0 / 9.80665)  # V^2 / (g tan 45 deg)
    assert "kinematic" in fv.sources["vehicle"] and "V^2" in fv.sources["turn_radius_m"]


def test_strict_exits_3_when_not_flyable_and_0_otherwise(tmp_path, capsys):
    plan = write_plan(tmp_path, {"speed": 20.0, "paths": [[[10, 10], [90, 10], [90, 20],
                                                            [10, 20]]]})
    assert main(["fly", str(plan), "--turn-radius", "40", "--strict", "--no-figure"]) == EXIT_NOT_FLYABLE
    assert main(["fly", str(plan), "--turn-radius", "40", "--no-figure"]) == 0
    straight = write_plan(tmp_path, {"speed": 20.0, "paths": [[[10, 42], [90, 42]]]})
    assert main(["fly", str(straight), "--turn-radius", "5", "--strict", "--no-figure"]) == 0
    assert "verdict   FLYABLE" in capsys.readouterr().out


def test_re_flying_a_dubins_run_on_its_own_vehicle_reproduces_its_track(tmp_path):
    s = load_scenario(CASE, {"seed": 3, "time.duration": 40.0, "output.figures": False,
                             "agents.vehicle": "dubins", "agents.turn_radius": 20.0})
    run_mission(s, vehicles=make_vehicles(s), out_dir=tmp_path / "run")
    inp = load_input(tmp_path / "run")
    fv = fly_vehicle(inp.scenario, inp.speed)
    assert (fv.label, fv.turn_radius_m) == ("dubins", 20.0)
    assert fv.sources["turn_radius_m"] == "the run's agents.turn_radius"
    dt, _ = sampling(inp)
    flown = fly_windows(inp.windows, fv.make(0), inp.speed, dt, inp.initial_headings[0])
    with (tmp_path / "run" / "trace.csv").open() as f:
        rows = list(csv.DictReader(f))
    t = np.array([float(r["t"]) for r in rows])
    xy = np.array([[float(r["agent0_x"]), float(r["agent0_y"])] for r in rows])
    idx = np.round(t / dt).astype(int)
    assert np.hypot(*(flown.xy[idx] - xy).T).max() < 0.01  # the trace's precision


def test_a_run_folder_without_its_scenario_says_what_to_do(tmp_path):
    run = corner_run(tmp_path)
    with pytest.raises(ConfigError, match=r"has no scenario.json and its scenario \(none "
                                          r"recorded\) is not found from here; pass --scenario"):
        load_input(run)
    (run / "summary.json").write_text('{"source": "elsewhere/case.toml"}')
    with pytest.raises(ConfigError, match=r"'elsewhere/case\.toml' is not found from here"):
        load_input(run)


def test_a_folder_that_is_not_a_run_says_what_was_expected(tmp_path):
    with pytest.raises(ConfigError, match=r"not a run folder \(no events.jsonl\); expected a "
                                          r"run folder written by 'ssm run'"):
        run_fly(fly_args(str(tmp_path)))
    (tmp_path / "events.jsonl").write_text('{"t": 0, "event": "detection"}\n')
    with pytest.raises(ConfigError, match="no replan events"):
        load_input(tmp_path)
    with pytest.raises(ConfigError, match="does not exist"):
        load_input(tmp_path / "nope")


@pytest.mark.parametrize(
    ("data", "message"),
    [({"speed": 20.0, "paths": [[[0.0, 0.0]]]}, "at least two vertices"),
     ({"speed": 0.0, "paths": [[[0, 0], [1, 1]]]}, "speed = 0.0 is not allowed"),
     ({"paths": [[[0, 0], [1, 1]]]}, "no 'speed' and 'paths'"),
     ({"speed": 20.0, "paths": [[0, 1, 2]]}, r"paths\[0\] is not allowed"),
     ({"speed": 20.0, "paths": [[[0, 0], [1, 1]]], "arena": {"length": 1}}, "arena needs"),
     ({"speed": 20.0, "paths": [[[0, 0], [1, 1]]], "headings": 5}, "headings = 5"),
     ({"speed": 20.0, "paths": [[[0, 0], [1, 1]]], "headings": ["a"]}, "headings"),
     ({"speed": 20.0, "paths": [[[0, 0], [1, 1]]], "dt": 1e308}, r"dt = 1e\+308"),
     ({"speed": 20.0, "paths": [[[0, 0], [1, 1]]], "prob_map": [1, 2]}, "prob_map has 2")],
)
def test_bad_plan_files_are_refused_with_one_line(tmp_path, data, message):
    with pytest.raises(ConfigError, match=message):
        load_input(write_plan(tmp_path, data))


def test_bad_vehicles_and_limits_are_refused_with_one_line(tmp_path):
    plan = write_plan(tmp_path, {"speed": 20.0, "paths": [[[0, 0], [50, 0]]]})
    with pytest.raises(SystemExit):
        fly_args(str(plan), "--turn-radius", "-5")
    for kw, why in [({"vehicle": "dubins:7"}, "allowed: 'dubins' or 'jsbsim:MODEL'"),
                    ({"vehicle": "jsbsim:nope"}, "unknown aircraft model 'nope'; available"),
                    ({"bank_limit_deg": 95.0}, r"allowed: \(0, 90\) deg")]:
        with pytest.raises(ConfigError, match=why):
            fly_vehicle(None, 20.0, **kw)
    with pytest.raises(ConfigError, match="--threshold"):
        run_fly(fly_args(str(plan), "--threshold", "coverage=2"))


def test_a_vehicle_path_model_run_is_judged_against_the_flight_it_planned(tmp_path):
    """D66: the plans of the vehicle path model are the flight the planner predicted (the
    Dubins vehicle of the planning radius flying the waypoints, from each plan's start pose).
    Re-flown on that vehicle they are flown as planned; judged as if they were agile plans
    (the kinematic vehicle along the waypoints) they are not."""
    from dataclasses import replace

    s = load_scenario(CASE, {"seed": 3, "time.duration": 40.0, "output.figures": False,
                             "planner.name": "reactive", "agents.vehicle": "dubins",
                             "agents.turn_radius": 20.0})
    assert s.planner.path_model == "vehicle"
    run_mission(s, vehicles=make_vehicles(s), out_dir=tmp_path / "run")
    inp = load_input(tmp_path / "run")
    assert inp.path_radius_m == 20.0
    fv = fly_vehicle(inp.scenario, inp.speed)
    own = assess(inp, fv)["agents"][0]
    assert own["coverage"]["timed_fraction"] >= 0.99
    assert own["cross_track_m"]["rms"] < 1.0
    as_agile = assess(replace(inp, path_radius_m=0.0), fv)["agents"][0]
    assert as_agile["coverage"]["timed_fraction"] < 0.9
    assert as_agile["cross_track_m"]["rms"] > 5.0


def test_the_old_r_c_option_still_works_with_a_deprecation_warning(tmp_path, capsys):
    """One name per quantity: --turn-radius on every command; the old --r-c is a warning."""
    plan = write_plan(tmp_path, {"speed": 20.0, "paths": [[[10, 42], [90, 42]]]})
    assert main(["fly", str(plan), "--r-c", "5", "--no-figure"]) == 0
    captured = capsys.readouterr()
    assert "--r-c is deprecated; use --turn-radius" in captured.err
    assert "turn_radius_m" not in captured.err and "verdict" in captured.out
    assert main(["fly", str(plan), "--turn-radius", "5", "--no-figure"]) == 0
    assert "deprecated" not in capsys.readouterr().err
