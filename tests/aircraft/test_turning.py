"""The steady turn of a JSBSim aircraft at its bank limit (aircraft.turning), and ``ssm fly``
of a JSBSim run on its own aircraft and on a Dubins model of it."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from aircraft.models import get_spec
from aircraft.turning import fit_circle, measured_turn_radius
from flight.flyability import assess, load_input
from ssm.build import fly_vehicle, make_vehicles
from ssm.runner import run_mission
from ssm.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]


def test_circle_fit_recovers_a_known_circle():
    a = np.linspace(0.0, 5.0, 200)
    xy = np.column_stack([3.0 + 70.0 * np.cos(a), -2.0 + 70.0 * np.sin(a)])
    np.testing.assert_allclose(fit_circle(xy), (3.0, -2.0, 70.0), atol=1e-9)


@pytest.mark.parametrize(("model", "speed"), [("aerosonde", 25.0), ("skywalker_x8", 18.0)])
def test_the_measured_turn_is_wider_than_the_level_turn_formula(model, speed):
    spec = get_spec(model)
    formula = spec.turn_radius(speed)  # V^2 / (g tan 45 deg)
    r = measured_turn_radius(model, speed)
    # the autopilot holds the bank and the speed only approximately: the real circle is
    # wider, by a few per cent (Aerosonde 6 %, X8 2 %: docs/aircraft.md)
    assert formula < r < 1.10 * formula


@pytest.fixture(scope="module")
def aerosonde_run(tmp_path_factory) -> Path:
    s = load_scenario(ROOT / "examples" / "chapter4_aerosonde.toml",
                      {"time.duration": 240.0, "output.figures": False, "planner.name": "reactive"})
    out = tmp_path_factory.mktemp("aero") / "run"
    run_mission(s, vehicles=make_vehicles(s), out_dir=out)
    return out


def test_a_jsbsim_run_is_re_flown_on_its_aircraft_and_a_dubins_model_of_it(aerosonde_run):
    inp = load_input(aerosonde_run)
    own = fly_vehicle(inp.scenario, inp.speed)
    assert own.label == "jsbsim:aerosonde"
    assert own.turn_radius_m == pytest.approx(measured_turn_radius("aerosonde", 25.0))
    assert own.bank_limit_deg == pytest.approx(45.0)
    dub = fly_vehicle(inp.scenario, inp.speed, "dubins")
    assert (dub.label, dub.turn_radius_m, dub.bank_limit_deg) == (
        "dubins", own.turn_radius_m, own.bank_limit_deg)
    assert "measured steady turn of jsbsim:aerosonde" in dub.sources["turn_radius_m"]
    a = assess(inp, own)["agents"][0]
    b = assess(inp, dub)["agents"][0]
    # the stated tolerance (docs/flight.md): mission-wide coverage within 5 points
    assert abs(a["coverage"]["mission_fraction"] - b["coverage"]["mission_fraction"]) < 0.05
    assert math.isfinite(a["peak_bank_deg"]) and a["peak_load_factor"] >= 1.0


SQUARE = [[100, 100], [700, 100], [700, 700], [100, 700], [100, 100], [700, 100]]


@pytest.fixture(scope="module")
def square_plan(tmp_path_factory) -> Path:
    import json

    p = tmp_path_factory.mktemp("sq") / "square.json"
    p.write_text(json.dumps({"speed": 25.0, "paths": [SQUARE], "dt": 0.8, "arena": {
        "length": 800, "width": 800, "cell_size": 20, "footprint": 5}}))
    return p


def _ground_tracks(plan: Path, wind):
    from flight.flyability import sampling
    from flight.refly import fly_windows

    inp = load_input(plan)
    js = fly_vehicle(None, 25.0, "jsbsim:aerosonde", wind=wind)
    db = fly_vehicle(None, 25.0, "dubins", turn_radius=js.turn_radius_m, bank_limit_deg=45.0,
                     wind=wind)
    dt, _ = sampling(inp)
    jv, dv = js.make(0), db.make(0)
    return (fly_windows(inp.windows, jv, 25.0, dt), jv,
            fly_windows(inp.windows, dv, 25.0, dt), dv, js.turn_radius_m)


@pytest.mark.parametrize("wind", [(8.0, 0.0), (0.0, -8.0), (-5.657, 5.657)])
def test_dubins_and_jsbsim_drift_and_crab_alike_in_a_steady_wind(square_plan, wind):
    from scipy.spatial import cKDTree

    a, _jv, b, _dv, r = _ground_tracks(square_plan, wind)
    gap, _ = cKDTree(b.xy).query(a.xy)  # how far the JSBSim track is from the Dubins one
    # the stated tolerance (docs/flight.md): the tracks within 0.25 r_c of each other
    # everywhere on the square
    assert gap.max() < 0.25 * r, (gap.max(), r)
    still, _, _, _, _ = _ground_tracks(square_plan, (0.0, 0.0))
    drift, _ = cKDTree(still.xy).query(a.xy)
    assert drift.max() > 0.3 * r  # the wind really moved the turns


def test_on_a_crosswind_leg_both_crab_by_asin_w_over_v(square_plan):
    _a, jv, _b, dv, _ = _ground_tracks(square_plan, (8.0, 0.0))
    # then a long leg north, across a wind towards the east: the nose points asin(8/25) =
    # 18.7 deg left of the track, into the wind
    from ssm.vehicle import WaypointPath

    for v in (jv, dv):  # due north from where each one is (a slanted leg would add its angle)
        x, y = v.state.x, v.state.y
        v.follow(WaypointPath(np.array([[x, y], [x, y + 6000.0]]), 25.0))
        v.advance(120.0)
    crab = math.degrees(math.asin(8.0 / 25.0))
    course_j = math.degrees(jv.state.heading)
    nose_j = 90.0 - math.degrees(jv.fdm["attitude/psi-rad"])  # compass -> CCW from east
    assert course_j == pytest.approx(90.0, abs=1.0)
    assert math.remainder(nose_j - course_j, 360.0) == pytest.approx(crab, abs=2.0)
    assert math.degrees(dv.state.heading) == pytest.approx(90.0, abs=0.5)
    assert math.degrees(dv.air_heading) - 90.0 == pytest.approx(crab, abs=0.5)


def test_dubins_options_on_a_jsbsim_run_fly_a_dubins_model_and_are_refused_with_jsbsim(
        aerosonde_run):
    from ssm.validation import ConfigError

    inp = load_input(aerosonde_run)
    fv = fly_vehicle(inp.scenario, inp.speed, turn_radius=30.0)
    assert (fv.label, fv.turn_radius_m) == ("dubins", 30.0)
    assert fv.bank_limit_deg == pytest.approx(45.0)  # still the Aerosonde's limit
    with pytest.raises(ConfigError, match="--turn-radius = 30 is not allowed with --vehicle "
                                          "'jsbsim:aerosonde'"):
        fly_vehicle(inp.scenario, inp.speed, "jsbsim:aerosonde", turn_radius=30.0)
