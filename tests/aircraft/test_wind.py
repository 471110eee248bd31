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
