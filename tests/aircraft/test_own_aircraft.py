"""Aircraft of one's own (issue 44, item 1): JSBSim aircraft folders we did not write or
tune -- copies of JSBSim's J3Cub, c172x and DHC6 with a three-line ssm-aircraft.toml --
named by path or on SSM_AIRCRAFT_PATH, their specs derived from the models and checked
against independent numbers, flown by the designed autopilot, and bad folders refused in
one line."""

from __future__ import annotations

import json
import math
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from aircraft.folders import SEARCH_PATH_ENV, SPEC_FILE, folder_spec
from aircraft.jsbsim_load import FT, JSBSIM_ROOT, LB
from aircraft.models import available_models, get_spec
from ssm.cli import main
from tests.aircraft._patterns import fly_square, square_cross_track

# name: (cruise m/s, bank limit deg, design altitude m): pilots' round numbers, no tuning
OWN = {"J3Cub": (30.0, 30.0, 100.0), "c172x": (50.0, 30.0, 1000.0), "DHC6": (60.0, 30.0, 1000.0)}


def write_folder(root: Path, name: str, text: str | None = None) -> Path:
    folder = root / name
    shutil.copytree(JSBSIM_ROOT / "aircraft" / name, folder)
    if text is None:
        v, bank, alt = OWN[name]
        text = f"cruise_speed_mps = {v}\nbank_limit_deg = {bank}\ndesign_altitude_m = {alt}\n"
    (folder / SPEC_FILE).write_text(text)
    return folder


@pytest.fixture(scope="module")
def own(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("own_aircraft")
    return {name: str(write_folder(root, name)) for name in OWN}


def _xml_mass_lbs(model_xml: Path) -> tuple[float, float]:
    """(mass in lb, wing area in ft^2) from the model file itself: empty weight + point
    masses + tank contents, as JSBSim's mass balance adds them."""
    doc = ET.parse(model_xml).getroot()

    def lbs(el) -> float:
        assert el.get("unit", "LBS").upper() == "LBS"
        return float(el.text)

    mass = lbs(doc.find("mass_balance/emptywt"))
    mass += sum(lbs(p.find("weight")) for p in doc.iter("pointmass"))
    mass += sum(lbs(t.find("contents")) for t in doc.iter("tank"))
    area = doc.find("metrics/wingarea")
    assert area.get("unit").upper() == "FT2"
    return mass, float(area.text)


def test_the_spec_is_the_file_plus_what_the_model_gives(own):
    for name, (v, bank, alt) in OWN.items():
        s = get_spec(own[name])
        assert (s.name, s.root, s.folder) == (name, "folder", own[name])
        assert (s.cruise_speed, math.degrees(s.bank_limit), s.design_altitude) == \
            pytest.approx((v, bank, alt))
        mass_lb, area_ft2 = _xml_mass_lbs(Path(own[name]) / f"{name}.xml")
        assert s.mass == pytest.approx(mass_lb * LB, rel=1e-6), name
        assert s.wing_area == pytest.approx(area_ft2 * FT**2, rel=1e-6), name
        assert s.min_turn_radius == pytest.approx(v**2 / (9.80665 * math.tan(math.radians(bank))))
        assert s.has_rudder  # all three have fcs/rudder-pos-rad
        assert s.cruise_speed_min < v < s.cruise_speed_max


def test_the_stall_speed_agrees_with_the_lowest_speed_that_trims(own):
    """C_L max comes from the lift curve; the stall speed it gives is checked against the
    trim itself: the lowest trimmable speed sits just above it (the trim refuses 1.02 V_s)."""
    from aircraft.trim import min_trim_speed

    for name in ("J3Cub", "c172x"):
        s = get_spec(own[name])
        lowest = min_trim_speed(own[name], s.design_altitude)
        from aircraft.models import load_fdm

        fdm, _ = load_fdm(own[name])
        fdm["ic/h-agl-ft"] = s.design_altitude / FT
        fdm.run_ic()
        rho = fdm["atmosphere/rho-slugs_ft3"] * 515.378818
        assert 1.02 <= lowest / s.stall_speed_at(rho) < 1.15, name


@pytest.mark.parametrize("name", list(OWN))
def test_a_square_pattern_is_tracked_within_a_fifth_of_the_turning_radius(own, name):
    from aircraft.jsbsim_vehicle import JSBSimVehicle

    s = get_spec(own[name])
    v = JSBSimVehicle(own[name], s.cruise_speed, s.design_altitude, record=True)
    r = v.min_turn_radius
    a, square = fly_square(v)
    d, _mid = square_cross_track(a, square)
    assert np.sqrt(np.mean(d**2)) <= 0.2 * r  # issue 44's target, corners included
    assert np.abs(a[:, 3] - v.altitude).max() < 15.0
    assert np.abs(a[:, 4] / v.speed - 1.0).max() < 0.15


def _scaled_case_study(path: Path, model: str, speed: float, r: float) -> Path:
    """The chapter 4 case study at the aircraft's scale (as examples/chapter4_aerosonde.toml):
    25 x 25 cells, one cell per step, r_min / W = 0.13, 600 s."""
    n = round(600.0 / (r / (0.13 * 25) / speed))
    dt = 600.0 / n
    h = speed * dt
    path.write_text(f"""name = "ch4-own"
seed = 1
[arena]
length = {25 * h}
width = {25 * h}
cell_size = {h}
[time]
dt = {dt}
duration = 600.0
[sensor]
footprint = 5
[targets]
kind = "random"
count = 5
p_stay = 0.8
[agents]
speed = {speed}
vehicle = "jsbsim:{model}"
[planner]
name = "greedy"
horizon = {50 * dt}
replan_period = {25 * dt}
""")
    return path


@pytest.mark.parametrize("name", list(OWN))
def test_a_600_s_chapter4_mission_completes_without_a_fault(own, name, tmp_path, capsys):
    s = get_spec(own[name])
    scenario = _scaled_case_study(tmp_path / "s.toml", own[name], s.cruise_speed,
                                  s.min_turn_radius)
    assert main(["run", str(scenario), "--out", str(tmp_path / "run"), "--quiet",
                 "--no-figures"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["error"] is None
    assert summary["sim_time_s"] == pytest.approx(600.0)
    assert summary["vehicle"] == f"jsbsim:{own[name]}"


def test_a_folder_on_the_search_path_is_named_by_its_name(own, monkeypatch, capsys):
    parent = str(Path(own["J3Cub"]).parent)
    assert "J3Cub" not in available_models()
    with pytest.raises(ValueError, match="unknown aircraft model 'J3Cub'; available: "
                       "aerosonde, c172p, skywalker_x8, or the path of an aircraft folder"):
        get_spec("J3Cub")
    monkeypatch.setenv(SEARCH_PATH_ENV, parent)
    assert available_models()[-3:] == ("DHC6", "J3Cub", "c172x")
    assert get_spec("J3Cub") == get_spec(own["J3Cub"])
    assert main(["aircraft", "list"]) == 0
    out = capsys.readouterr().out
    assert "J3Cub                30.0" in out and own["J3Cub"] in out
    assert f"search path {SEARCH_PATH_ENV}: {parent}" in out
    # an entry may also be an aircraft folder itself
    monkeypatch.setenv(SEARCH_PATH_ENV, own["c172x"])
    assert available_models()[-1] == "c172x"


def test_aircraft_info_reports_the_flyability_numbers(own, tmp_path, capsys):
    out_json = tmp_path / "info.json"
    assert main(["aircraft", "info", own["J3Cub"], "--json", str(out_json)]) == 0
    out = capsys.readouterr().out
    assert f"loaded from aircraft folder {own['J3Cub']}" in out
    assert "minimum turning radius at 30 m/s and 30 deg bank: 159.0 m (level-turn formula)" in out
    doc = json.loads(out_json.read_text())
    fly = doc["flyability"]
    # the autopilot's steady turn at the bank limit is the formula's within 5 %
    assert fly["turn_radius_measured_m"] == pytest.approx(fly["turn_radius_formula_m"], rel=0.05)
    assert doc["spec"]["folder"] == own["J3Cub"] and doc["margins_met"] is True
    assert doc["lowest_trim_speed_mps"] > fly["stall_speed_mps"]


@pytest.mark.parametrize("text, message", [
    (None, f"has no {SPEC_FILE}; allowed: a folder NAME holding NAME.xml"),
    ("cruise_speed_mps = 30.0\n", f"{SPEC_FILE}: bank_limit_deg is missing; allowed: a number"),
    ("cruise_speed_mps = 30.0\nbank_limit_deg = 30.0\nwingspan = 3\n",
     "unknown key(s) wingspan; allowed: bank_limit_deg, cruise_speed_mps"),
    ("cruise_speed_mps = 30.0\nbank_limit_deg = 80.0\n", "bank_limit_deg = 80.0 is outside [5.0, 75.0]"),
    ("cruise_speed_mps = 14.0\nbank_limit_deg = 30.0\n",
     "cruise_speed_range_mps = [17.4"),  # default range starts above the stall: 14 is below it
    ("cruise_speed_mps = 30.0\nbank_limit_deg = 30.0\nmax_load_factor = 1.1\n",
     "max_load_factor = 1.1 is below the 1.155 of a level turn"),
    ("cruise_speed_mps = [30\n", "cannot be read as TOML"),
])
def test_a_bad_folder_is_one_line_naming_what_is_wrong(tmp_path, capsys, text, message):
    folder = write_folder(tmp_path, "J3Cub", text or "")
    if text is None:
        (folder / SPEC_FILE).unlink()
    assert main(["aircraft", "info", str(folder)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_a_model_that_needs_a_host_property_is_one_line(tmp_path, capsys):
    """JSBSim's dr1 reads /sim/model/pushback/position-norm, which FlightGear defines."""
    folder = write_folder(tmp_path, "dr1", "cruise_speed_mps = 35.0\nbank_limit_deg = 30.0\n")
    with pytest.raises(ValueError, match=r"JSBSim cannot initialise aircraft model 'dr1': .*"
                       r"pushback/position-norm does not exist"):
        folder_spec(folder)
    scenario = _scaled_case_study(tmp_path / "s.toml", str(folder), 35.0, 200.0)
    assert main(["run", str(scenario), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    assert not (tmp_path / "run").exists()  # refused before anything runs
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"agents.vehicle = 'jsbsim:{folder}': JSBSim cannot" in err


def test_no_such_folder_and_no_model_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist; allowed: a folder NAME holding"):
        get_spec(str(tmp_path / "nothing"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"has no empty\.xml"):
        get_spec(str(tmp_path / "empty"))


@pytest.mark.parametrize("name", list(OWN))
def test_bank_limit_speed_in_a_climb_and_dutch_roll_on_untuned_aircraft(own, name):
    """Issue 44's autopilot targets on aircraft nobody tuned: a 90 deg course step stays
    within 2 deg of the bank limit, a 20 m altitude step costs at most 5 % airspeed, the
    Dutch roll is damped to 0.4 or the report says why (DHC6: the margins)."""
    from aircraft.jsbsim_vehicle import JSBSimVehicle
    from ssm.vehicle import WaypointPath

    s = get_spec(own[name])
    v = JSBSimVehicle(own[name], s.cruise_speed, s.design_altitude, record=True)
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(np.array([[0.0, 0.0], [0.0, 100 * v.min_turn_radius]]), v.speed))
    v.advance(60.0)
    a = v.log_array()
    assert math.degrees(np.abs(a[:, 5]).max() - s.bank_limit) <= 2.0
    v.reset(0.0, 0.0, 0.0)
    v.altitude_command = v.altitude + 20.0
    v.advance(60.0)
    a = v.log_array()
    assert np.abs(a[:, 4] / v.speed - 1.0).max() <= 0.05
    assert a[-1, 3] == pytest.approx(v.altitude + 20.0, abs=1.0)
    dr = {t.name: t for t in v.design.targets}["closed-loop Dutch roll damping ratio"]
    assert dr.met or "the rudder loop has GM" in dr.why, dr
