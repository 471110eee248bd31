"""Gains designed across the speed envelope and scheduled between them (issue 44 item 4,
aircraft/schedule.py): the interpolation, the margins it keeps where no design was made,
and the nonlinear flight at the envelope's ends."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from aircraft.autopilot import closed_loop_poles, loop_margins
from aircraft.jsbsim_vehicle import JSBSimVehicle, designed_autopilot, scheduled_autopilot
from aircraft.linearize import linearize
from aircraft.schedule import GainSchedule, schedule_speeds
from aircraft.trim import trim_model
from ssm.vehicle import WaypointPath

ALT = 100.0


def test_schedule_speeds_cover_the_range_and_hold_the_trim() -> None:
    # the grid point next to the trim speed moves onto it; a trim far from any is added
    assert schedule_speeds(22.0, 32.0, 25.0) == pytest.approx((22.0, 25.0, 28.6667, 32.0),
                                                               abs=1e-4)
    assert schedule_speeds(14.0, 22.0, 18.0) == pytest.approx(
        (14.0, 16.6667, 18.0, 19.3333, 22.0), abs=1e-4)
    assert schedule_speeds(22.0, 32.0, 35.0)[-1] == 35.0
    with pytest.raises(ValueError, match="speed range 30-20 is not allowed"):
        schedule_speeds(30, 20, 25)


def test_interpolation_is_exact_at_the_designs_and_linear_between() -> None:
    s = scheduled_autopilot("aerosonde", 25.0, ALT)
    for v, g in zip(s.speeds, s.points, strict=True):
        assert s.at(v) is g  # the point design itself, not a rounded copy
        assert g == designed_autopilot("aerosonde", v, ALT).gains
    a, b = s.points[1], s.points[2]
    mid = s.at(0.5 * (s.speeds[1] + s.speeds[2]))
    for name in ("yaw_kr", "pitch_kd", "energy_kt", "theta_trim", "throttle_trim"):
        assert getattr(mid, name) == pytest.approx(0.5 * (getattr(a, name) + getattr(b, name)))
    assert (mid.roll_sign, mid.bank_limit, mid.model) == (a.roll_sign, a.bank_limit, a.model)
    assert s.at(5.0) is s.points[0] and s.at(99.0) is s.points[-1]  # held outside
    with pytest.raises(ValueError, match="differs from the one at 22 m/s in pitch_sign"):
        GainSchedule(s.speeds[:2], (a, replace(b, pitch_sign=-a.pitch_sign)))
    with pytest.raises(ValueError, match="strictly ascending"):
        GainSchedule((25.0, 22.0), (a, b))


def _margins_at(model: str, speed: float, gains) -> tuple[list[str], float]:
    fdm, trim = trim_model(model, speed, ALT)
    lm = linearize(fdm, trim)
    # the real loop flies at this trim: its integrators take up the trims' difference
    g = replace(gains, airspeed=trim.airspeed, alpha_trim=trim.alpha, theta_trim=trim.theta)
    short = sorted(k for k, m in loop_margins(lm, g).items() if not m.ok())
    return short, float(closed_loop_poles(lm, g).real.max())


@pytest.mark.parametrize("model, trim_speed", [("aerosonde", 25.0), ("c172p", 50.0)])
def test_scheduled_gains_keep_every_margin_between_the_designs(model, trim_speed) -> None:
    """At speeds where no design was made (half-way between design points, checked on the
    aircraft linearised there) every loop keeps its gain and phase margins."""
    s = scheduled_autopilot(model, trim_speed, ALT)
    sp = np.array(s.speeds)
    for v in (sp[1:] + sp[:-1]) / 2:
        short, max_re = _margins_at(model, float(v), s.at(float(v)))
        assert short == [] and max_re <= 1e-6, (model, v, short, max_re)


def test_one_design_is_not_enough_across_the_aerosondes_range() -> None:
    """Why the schedule exists: the 25 m/s design's yaw damper leaves the rudder loop
    short of its margins at 30 m/s, where the scheduled gains keep them."""
    s = scheduled_autopilot("aerosonde", 25.0, ALT)
    fixed = designed_autopilot("aerosonde", 25.0, ALT).gains
    assert _margins_at("aerosonde", 30.3, fixed)[0] == ["rudder"]
    assert _margins_at("aerosonde", 30.3, s.at(30.3))[0] == []


def _study():
    """examples/studies/gain_schedule.py, the flights docs/aircraft.md's table comes from."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "examples" / "studies" / "gain_schedule.py"
    spec = importlib.util.spec_from_file_location("gain_schedule_study", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fly_at(model: str, trim_speed: float, command: float, scheduled: bool):
    return _study().fly_to(model, command, scheduled, trim_speed)


@pytest.mark.parametrize("model, trim_speed, command", [
    ("aerosonde", 25.0, 22.0), ("aerosonde", 25.0, 32.0),
    ("skywalker_x8", 18.0, 14.0), ("skywalker_x8", 18.0, 22.0),
])
def test_the_envelope_ends_meet_the_flight_targets(model, trim_speed, command) -> None:
    """Trimmed at cruise, commanded to an end of the cruise range: the speed is reached,
    a 90 deg course step stays within 2 deg of the bank limit, a 20 m climb costs <= 5 %
    airspeed (the issue's targets at the design point, now across the envelope)."""
    v, settled, turn, climb = _fly_at(model, trim_speed, command, scheduled=True)
    assert v.autopilot.schedule is not None
    assert settled == pytest.approx(command, rel=0.01)
    assert math.degrees(np.abs(turn[:, 5]).max() - v.spec.bank_limit) <= 2.0
    assert np.abs(climb[:, 4] / command - 1.0).max() <= 0.05
    assert climb[-1, 3] == pytest.approx(ALT + 20.0, abs=1.5)


def test_without_the_schedule_the_x8_misses_the_climb_target_at_14_m_s() -> None:
    """The trim design alone, flown at the bottom of the X8's range, loses more than 5 %
    of its airspeed in the same climb (measured 7.9 % against 2.2 % scheduled)."""
    _, _, _, climb = _fly_at("skywalker_x8", 18.0, 14.0, scheduled=False)
    assert np.abs(climb[:, 4] / 14.0 - 1.0).max() > 0.05


def test_a_constant_speed_command_flies_the_trim_design_unchanged() -> None:
    path = WaypointPath(np.array([[0.0, 0.0], [400.0, 0.0], [400.0, 400.0]]), 25.0)
    logs = []
    for command in (None, 25.0):
        v = JSBSimVehicle("aerosonde", 25.0, ALT, record=True)
        v.reset(0.0, 0.0, 0.0)
        if command is not None:
            v.speed_command = command
        v.follow(path)
        v.advance(30.0)
        assert v.autopilot.schedule is None and v.autopilot.g is v.design.gains
        logs.append(v.log_array())
    np.testing.assert_array_equal(logs[0], logs[1])
    with pytest.raises(ValueError, match="speed_command = nan is not allowed"):
        v.speed_command = float("nan")
