"""Steady wind and turbulence for the JSBSim aircraft (issue 8, item 3): the wind moves the
aircraft over the ground as it should while the guidance keeps it on track; turbulence is
seeded and disturbs the flight within bounds; scenario errors are one line."""

import math
from pathlib import Path

import numpy as np
import pytest

from aircraft.jsbsim_vehicle import JSBSimVehicle
from ssm.cli import main
from ssm.vehicle import WaypointPath
from tests.flight._polyline import distance_to_polyline

ROOT = Path(__file__).resolve().parents[2]


def fly(wind=(0.0, 0.0), turbulence="none", seed=1, seconds=50.0):
    v = JSBSimVehicle("aerosonde", 25.0, 100.0, wind=wind, turbulence=turbulence, seed=seed)
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(np.array([[0.0, 0.0], [3000.0, 0.0]]), 25.0))
    states = [v.advance(0.2) for _ in range(round(seconds / 0.2))]
    return np.array([[s.x, s.y] for s in states])


def test_tailwind_adds_to_the_ground_speed_and_crosswind_is_flown_out():
    still = fly()
    tail = fly(wind=(5.0, 0.0))
    cross = fly(wind=(0.0, 6.0))
    late = slice(100, None)  # after the aircraft has taken up the wind (20 s)
    v_still = np.diff(still[late, 0]).mean() / 0.2
    v_tail = np.diff(tail[late, 0]).mean() / 0.2
    assert v_still == pytest.approx(25.0, abs=0.3)
    assert v_tail == pytest.approx(30.0, abs=0.5)  # airspeed held, ground speed + wind
    # the L1 guidance crabs into a 6 m/s crosswind: steady cross-track error small
    assert np.sqrt(np.mean(cross[late, 1] ** 2)) < 3.0


def test_turbulence_is_seeded_and_disturbs_within_bounds():
    calm = fly()
    a = fly(turbulence="moderate", seed=3)
    b = fly(turbulence="moderate", seed=3)
    c = fly(turbulence="moderate", seed=4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    # seeds 0 and 1 (agents 0 and 1 of a seed-0 scenario) were one stream in JSBSim's LCG
    assert not np.array_equal(fly(turbulence="moderate", seed=0, seconds=10.0),
                              fly(turbulence="moderate", seed=1, seconds=10.0))
    late = slice(50, None)
    rms = [math.sqrt(np.mean(t[late, 1] ** 2)) for t in (calm, a)]
    assert rms[1] > rms[0]
    assert rms[1] < 10.0  # still on track in moderate turbulence


def test_wind_on_a_vehicle_that_cannot_fly_it_is_a_one_line_error(tmp_path, capsys):
    text = (ROOT / "examples" / "chapter4_case_study.toml").read_text()
    p = tmp_path / "w.toml"
    p.write_text(text.replace('vehicle = "kinematic"', 'vehicle = "kinematic"\nwind = [3.0, 0.0]'))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "wind only for a 'dubins' or 'jsbsim:MODEL' vehicle" in err
    p.write_text(text.replace('vehicle = "kinematic"',
                              'vehicle = "dubins"\nturn_radius = 20.0\nwind = [20.0, 0.0]'))
    assert main(["check", str(p)]) == 2
    assert "is not slower than agents.speed = 20" in capsys.readouterr().err
    p.write_text(text.replace('vehicle = "kinematic"', 'vehicle = "kinematic"\nwind = [3.0]'))
    assert main(["check", str(p)]) == 2
    assert "agents.wind = [3.0] is not allowed" in capsys.readouterr().err
    with pytest.raises(ValueError, match="turbulence = 'stormy' is not allowed"):
        JSBSimVehicle("aerosonde", 25.0, turbulence="stormy")


# --- issue 44, item 3: trimmed and started in the wind; 0.6 V from any direction ----------


@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 225.0])
def test_the_aircraft_starts_trimmed_in_the_wind_with_no_gust(direction_deg):
    """Trimmed in still air and switched into the wind, the aircraft met a step gust of the
    whole wind at t = 0 (a 16 m/s headwind faulted the Aerosonde at 0.02 s). Now its
    air-relative state is the trim's: airspeed and angle of attack unchanged, no
    accelerations, and the velocity over the ground is the air velocity plus the wind,
    along the course asked for (the nose crabbed by asin(w_perp / V))."""
    from aircraft.trim import accelerations

    d = math.radians(direction_deg)
    wind = (15.0 * math.cos(d), 15.0 * math.sin(d))  # 0.6 V
    v = JSBSimVehicle("aerosonde", 25.0, 100.0, wind=wind)
    course = math.radians(30.0)
    st = v.reset(0.0, 0.0, course)
    fdm = v.fdm
    assert v.airspeed == pytest.approx(25.0, abs=1e-6)
    assert fdm["aero/alpha-rad"] == pytest.approx(v.trim.alpha, abs=1e-9)
    assert max(abs(a) for a in accelerations(fdm).values()) < 0.02
    # independent: the ground velocity from the nose direction, the airspeed and the wind
    nose = math.radians(90.0 - fdm["attitude/psi-deg"])
    w_perp = -wind[0] * math.sin(course) + wind[1] * math.cos(course)
    assert nose == pytest.approx(course - math.asin(w_perp / 25.0), abs=1e-6)
    ground = (25.0 * math.cos(nose) + wind[0], 25.0 * math.sin(nose) + wind[1])
    assert st.heading == pytest.approx(course, abs=1e-3)
    assert st.speed == pytest.approx(math.hypot(*ground), abs=0.01)  # beta, gamma ~ 0
    st = v.advance(3.0)
    assert v.airspeed == pytest.approx(25.0, abs=0.1)  # nothing to take up
    assert st.heading == pytest.approx(course, abs=0.01)


@pytest.mark.parametrize("model, speed", [("aerosonde", 25.0), ("skywalker_x8", 18.0)])
def test_a_chapter4_mission_completes_in_0_6_v_wind_from_any_direction_in_turbulence(
        tmp_path, model, speed):
    """The target of issue 44: steady wind of 0.6 V from eight directions, moderate
    turbulence, the scaled case study of examples/chapter4_aerosonde.toml for 300 s."""
    from ssm.build import make_vehicles
    from ssm.runner import run_mission
    from ssm.scenario import load_scenario

    for k in range(8):
        d = k * math.pi / 4
        wind = [0.6 * speed * math.cos(d), 0.6 * speed * math.sin(d)]
        s = load_scenario(ROOT / "examples" / "chapter4_aerosonde.toml", {
            "agents.vehicle": f"jsbsim:{model}", "agents.speed": speed, "agents.wind": wind,
            "agents.turbulence": "moderate", "time.duration": 300.0, "seed": k,
            "arena.cell_size": 20.0 * speed / 25.0, "arena.length": 500.0 * speed / 25.0,
            "arena.width": 500.0 * speed / 25.0})
        result = run_mission(s, vehicles=make_vehicles(s))
        assert result.summary["status"] == "completed", (k, result.summary["error"])


def test_a_wind_stronger_than_0_6_v_is_refused_before_anything_runs(tmp_path, capsys):
    text = (ROOT / "examples" / "chapter4_aerosonde.toml").read_text()
    p = tmp_path / "w.toml"
    p.write_text(text.replace('vehicle = "jsbsim:aerosonde"',
                              'vehicle = "jsbsim:aerosonde"\nwind = [0.0, -15.5]'))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "agents.wind = [0.0, -15.5] (15.5 m/s) is too strong for " \
        "an airspeed of 25 m/s; allowed: at most 0.6 of the airspeed, 15 m/s" in err
    assert main(["run", str(p), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    assert not (tmp_path / "run").exists()
    with pytest.raises(ValueError, match=r"wind = \[16.0, 0.0\] \(16 m/s\) is too strong"):
        JSBSimVehicle("aerosonde", 25.0, wind=(16.0, 0.0))


def _square_rms(model: str, speed: float, wind, ground_acceptance: bool) -> float:
    """RMS distance (in r_min) to a square of side 10 r_min flown 1.3 times round."""
    from dataclasses import replace

    from flight.guidance import L1Guidance

    v = JSBSimVehicle(model, speed, 100.0, wind=wind, record=True)
    if not ground_acceptance:  # the still-air acceptance radius r_min at every corner
        v.params = replace(v.params, wind=(0.0, 0.0))
        v.guidance = L1Guidance(v.params)
    r = v.min_turn_radius
    side = 10.0 * r
    sq = np.array([[0, 0], [side, 0], [side, side], [0, side], [0, 0], [side, 0],
                   [side, side]], dtype=float)
    v.reset(0.0, 0.0, 0.0)
    v.follow(WaypointPath(sq, speed))
    v.advance(1.3 * 4 * side / speed)
    a = v.log_array()
    d = distance_to_polyline(a[:, 1], a[:, 2], sq[:5])
    return float(np.sqrt(np.mean(d**2))) / r


@pytest.mark.parametrize("model, speed", [("aerosonde", 25.0), ("skywalker_x8", 18.0)])
@pytest.mark.parametrize("direction_deg", [0.0, 90.0, 135.0])
def test_in_0_4_v_wind_the_square_is_flown_within_0_2_r_min(model, speed, direction_deg):
    """Each corner's acceptance radius is its turn's over the ground (D78): in a 0.4 V wind
    the square's RMS cross-track stays within the still-air target 0.2 r_min (measured
    0.15-0.17; with the still-air acceptance r_min at every corner 0.27-0.32)."""
    w = 0.4 * speed
    d = math.radians(direction_deg)
    assert _square_rms(model, speed, (w * math.cos(d), w * math.sin(d)), True) <= 0.2


def test_the_still_air_acceptance_flies_the_windy_square_wide():
    assert _square_rms("aerosonde", 25.0, (10.0, 0.0), False) > 0.25
