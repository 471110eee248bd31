"""Linearisation modes against textbook approximations, and the designed loops' margins."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from aircraft.autopilot import GM_DB_MIN, PM_DEG_MIN, design_autopilot, loop_margins
from aircraft.linearize import LinearModel, lateral_modes, linearize, longitudinal_modes
from aircraft.models import get_spec
from aircraft.spec import G0
from aircraft.trim import trim_model

MODELS = {"aerosonde": 100.0, "skywalker_x8": 100.0, "c172p": 1000.0}


@cache
def _linear(name: str) -> LinearModel:
    fdm, trim = trim_model(name, None, MODELS[name])
    return linearize(fdm, trim)


@pytest.mark.parametrize("name", list(MODELS))
def test_linear_model_matches_exact_kinematics_and_axes_decouple(name: str) -> None:
    lm = _linear(name)
    v, th = lm.trim.airspeed, lm.trim.theta
    # gravity terms, known exactly: du'/dtheta = -g cos(theta), dv'/dphi = g cos(theta)
    assert lm.a("u", "theta") == pytest.approx(-G0 * math.cos(th), rel=2e-3)
    assert lm.a("v", "phi") == pytest.approx(G0 * math.cos(th), rel=2e-3)
    # climb rate: dh'/dtheta = V (level flight), dh'/dw = -cos(theta)
    assert lm.a("h", "theta") == pytest.approx(v, rel=1e-3)
    assert lm.a("h", "w") == pytest.approx(-math.cos(th), rel=1e-3)
    # symmetric aircraft in level flight: the axes barely couple (the propeller's
    # gyroscopic moment is the largest cross term of our small UAVs)
    assert lm.coupling() < 0.25


@pytest.mark.parametrize("name", list(MODELS))
def test_eigenvalues_give_the_five_classical_modes(name: str) -> None:
    lm = _linear(name)
    lon, lat = longitudinal_modes(lm), lateral_modes(lm)
    assert set(lon) == {"short_period", "phugoid"}
    assert set(lat) == {"roll", "spiral", "dutch_roll"}
    v = lm.trim.airspeed
    ph, sp = lon["phugoid"], lon["short_period"]
    # Lanchester's phugoid: wn = sqrt(2) g / V, lightly damped
    assert ph.wn == pytest.approx(math.sqrt(2) * G0 / v, rel=0.15)
    assert 0.0 < ph.zeta < 0.3
    # short period: well separated from the phugoid, damped
    assert sp.wn > 5 * ph.wn and sp.zeta > 0.2
    # roll subsidence: lambda ~ L_p, the roll damping derivative of the same model
    assert lat["roll"].eigenvalue.real == pytest.approx(lm.a("p", "p"), rel=0.15)
    # spiral: slow (|lambda| < 0.2 /s), Dutch roll: oscillatory and damped
    assert abs(lat["spiral"].eigenvalue.real) < 0.2
    assert lat["dutch_roll"].eigenvalue.imag > 0 and lat["dutch_roll"].zeta > 0.0
    # all open-loop modes of these three aircraft are stable at cruise
    assert all(m.stable for m in (*lon.values(), *lat.values()))


@pytest.mark.parametrize("name", list(MODELS))
def test_designed_loops_meet_margins_and_step_specs(name: str) -> None:
    lm = _linear(name)
    rep = design_autopilot(lm, get_spec(name))
    assert rep.ok()
    expected = {"elevator", "throttle", "aileron", "theta_cmd"}
    if get_spec(name).has_rudder:
        expected.add("rudder")
    assert set(rep.margins) == expected
    for loop, m in rep.margins.items():
        assert m.gm_db >= GM_DB_MIN, (loop, m)
        assert m.pm_deg >= PM_DEG_MIN, (loop, m)
    assert rep.closed_loop_modes["max_real_part"] < 1e-6
    # linear step responses: bounded overshoot, settling well inside a minute
    assert rep.steps["bank"].overshoot < 25 and rep.steps["bank"].settling_time < 10
    assert rep.steps["altitude"].overshoot < 30 and rep.steps["altitude"].settling_time < 40
    assert rep.steps["airspeed"].overshoot < 25 and rep.steps["airspeed"].settling_time < 40


def test_margins_are_independent_of_design_search() -> None:
    """Recompute the margins of the designed gains by brute-force frequency sweep."""
    import control as ct

    from aircraft.autopilot import _close, closed_loop_matrices

    lm = _linear("aerosonde")
    rep = design_autopilot(lm, get_spec("aerosonde"))
    mats = closed_loop_matrices(lm, rep.gains)
    Acl, Bi, _, Ci, Di, _ = _close(*mats, keep_open=2)  # aileron loop
    w = np.geomspace(1e-2, 1e3, 20000)
    L = np.squeeze(ct.ss(Acl, Bi, -Ci, -Di)(1j * w))
    mag, ph = np.abs(L), np.degrees(np.angle(L))  # phase in (-180, 180]
    crossings = np.where(np.diff(np.sign(mag - 1.0)))[0]
    # phase margin: distance of the phase from -180 deg at |L| = 1 (a phase of +150 deg
    # is -210 deg of lag, i.e. -30 deg of margin)
    pm = min(180.0 + ph[k] if ph[k] <= 0 else ph[k] - 180.0 for k in crossings)
    assert pm == pytest.approx(rep.margins["aileron"].pm_deg, abs=1.0)
    assert loop_margins(lm, rep.gains)["aileron"] == rep.margins["aileron"]


@pytest.mark.parametrize("name", list(MODELS))
def test_the_report_states_every_target_and_the_dutch_roll_is_damped_or_explained(name):
    """Issue 44: the yaw damper is designed on the whole closed loop (roll loop closed), so
    it is no longer set to 0 silently; the Dutch roll damping is at least 0.4 or the report
    says exactly why not; every margin is a stated target."""
    from aircraft.autopilot import DUTCH_ROLL_ZETA_MIN, closed_loop_poles, dutch_roll_damping

    lm = _linear(name)
    rep = design_autopilot(lm, get_spec(name))
    by_name = {t.name: t for t in rep.targets}
    for loop in rep.margins:
        assert by_name[f"{loop} loop gain margin (dB)"].met
        assert by_name[f"{loop} loop phase margin (deg)"].met
    dr = by_name["closed-loop Dutch roll damping ratio"]
    assert dr.value == pytest.approx(dutch_roll_damping(lm, rep.gains))
    assert dr.met == (dr.value >= DUTCH_ROLL_ZETA_MIN) and (dr.met or dr.why)
    if get_spec(name).has_rudder:
        assert rep.gains.yaw_kr > 0.0 and dr.met
    # independent: the damping ratio of the closed-loop pole itself
    poles = closed_loop_poles(lm, rep.gains)
    assert min(abs(-p.real / abs(p) - dr.value) for p in poles if p.imag > 1e-6) < 1e-9
