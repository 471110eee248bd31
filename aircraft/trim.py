"""Trim a JSBSim aircraft in straight, level flight at a given true airspeed and altitude.

Method (and why):

1. Electric motors start at 0 rpm, where JSBSim's propeller takes torque = P / 1 rad/s,
   and FGTrim relaxes the propeller with 0.5 s explicit-Euler steps: from rest that
   overshoots to NaN. So the propeller is first spun up at 120 Hz with the airframe held
   (``forces/hold-down``), after which FGTrim's steps start near the steady rpm.
2. ``FGTrim`` longitudinal mode (``do_trim(0)``): alpha, throttle and pitch trim for
   udot = wdot = qdot = 0 at flight-path angle 0.
3. The lateral axes by Newton on (roll angle, aileron, rudder) -- or (roll angle, aileron,
   sideslip) without a rudder -- for vdot = pdot = rdot = 0. FGTrim's own full mode solves
   each lateral axis with one control at a time, which diverges when the aileron yaws
   more than the rudder does (the Aerosonde of Beard & McLain 2012: C_n_da = 0.06 >
   |C_n_dr| = 0.032) and cannot trim rdot with no rudder (the X8). The residual here is
   the propeller's reaction torque, small but not zero.
4. FGTrim longitudinal again (the lateral change moves the longitudinal balance a
   little), then all six body accelerations are checked against :data:`LINEAR_TOL` and
   :data:`ANGULAR_TOL`, and the result against the model's limits (throttle, elevator
   travel, stall angle of attack). Anything else is a :class:`TrimError` saying which.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import jsbsim
import numpy as np

from aircraft.jsbsim_load import run_ic
from aircraft.jsbsim_log import captured_log
from aircraft.models import FT, LBF, get_spec, load_fdm
from aircraft.spec import AircraftSpec
from ssm.vehicle import VehicleFault

#: Largest |udot|, |vdot|, |wdot| (m/s^2) accepted as trimmed.
LINEAR_TOL = 0.02
#: Largest |pdot|, |qdot|, |rdot| (rad/s^2) accepted as trimmed.
ANGULAR_TOL = 0.02
#: Lowest trim altitude above the terrain (m): below it the skids or wheels may touch.
MIN_ALTITUDE = 10.0
#: Default reference point of the local frame (the arena's south-west corner).
DEFAULT_LATITUDE = 47.0
DEFAULT_LONGITUDE = 8.0

_ROUNDS = 4  # lateral/longitudinal alternations
_SPINUP_STEPS = 240  # 2 s at 120 Hz: propeller time constants are ~1 s
_ACCELS = (
    ("udot", "accelerations/udot-ft_sec2", FT),
    ("vdot", "accelerations/vdot-ft_sec2", FT),
    ("wdot", "accelerations/wdot-ft_sec2", FT),
    ("pdot", "accelerations/pdot-rad_sec2", 1.0),
    ("qdot", "accelerations/qdot-rad_sec2", 1.0),
    ("rdot", "accelerations/rdot-rad_sec2", 1.0),
)
_FAILED_LINE = re.compile(r"^\s*(?P<control>[A-Za-z ]+?)\s*:\s*(?P<value>\S+)\s+(?P<axis>\w+dot)\s*:\s*(?P<residual>\S+).*Failed")


class TrimError(VehicleFault, ValueError):
    """The model cannot be trimmed at the requested condition; the message says why.

    A :class:`ssm.vehicle.VehicleFault` (kind ``"trim_failed"``) so that a sweep records
    the case and goes on, and a ValueError so that configuration code reports it as a
    bad input value.
    """

    def __init__(self, message: str) -> None:
        super().__init__("trim_failed", message)


@dataclass(frozen=True)
class TrimResult:
    """A trimmed straight-and-level condition (SI units, angles in rad).

    Control positions are JSBSim's normalised commands: ``elevator`` is
    ``fcs/pitch-trim-cmd-norm``, ``aileron`` and ``rudder`` are
    ``fcs/aileron-cmd-norm`` and ``fcs/rudder-cmd-norm``. ``residuals`` are the body
    accelerations left (m/s^2 and rad/s^2) by name (``"udot"``...).
    """

    model: str
    airspeed: float
    altitude: float
    alpha: float
    beta: float
    theta: float
    phi: float
    throttle: float
    elevator: float
    aileron: float
    rudder: float
    elevator_rad: float
    thrust: float
    density: float
    residuals: dict[str, float]


def accelerations(fdm: jsbsim.FGFDMExec) -> dict[str, float]:
    """The six body-axis accelerations (m/s^2, rad/s^2) of the current state."""
    return {name: fdm[prop] * scale for name, prop, scale in _ACCELS}


def _check_condition(spec: AircraftSpec, airspeed: float, altitude: float) -> None:
    if not (math.isfinite(airspeed) and airspeed > 0.0):
        raise TrimError(f"{spec.name}: trim airspeed = {airspeed!r} m/s; allowed: a finite speed > 0")
    if not (math.isfinite(altitude) and altitude >= MIN_ALTITUDE):
        raise TrimError(
            f"{spec.name}: trim altitude = {altitude!r} m; allowed: >= {MIN_ALTITUDE} m above the "
            "terrain (lower, the landing gear or skids touch the ground)"
        )


def _set_ic(
    fdm: jsbsim.FGFDMExec, airspeed: float, altitude: float, psi_deg: float,
    latitude: float, longitude: float,
) -> None:
    fdm["ic/vw-mag-fps"] = 0.0  # the trim is in still air (start_in_wind moves it into wind)
    fdm["ic/terrain-elevation-ft"] = 0.0
    fdm["ic/lat-geod-deg"] = latitude
    fdm["ic/long-gc-deg"] = longitude
    fdm["ic/h-agl-ft"] = altitude / FT
    fdm["ic/phi-deg"] = 0.0
    fdm["ic/beta-deg"] = 0.0
    fdm["ic/vt-fps"] = airspeed / FT
    fdm["ic/gamma-deg"] = 0.0
    for prop in ("ic/p-rad_sec", "ic/q-rad_sec", "ic/r-rad_sec"):
        fdm[prop] = 0.0
    # last: setting the speed or the angles above resets a heading set before them
    fdm["ic/psi-true-deg"] = psi_deg


def _start_engines(fdm: jsbsim.FGFDMExec, throttle: float) -> None:
    """Engines running at ``throttle``, propellers near their steady rpm (see step 1)."""
    fdm["fcs/throttle-cmd-norm"] = throttle
    fdm["propulsion/set-running"] = -1
    run_ic(fdm)
    fdm["forces/hold-down"] = 1.0
    for _ in range(_SPINUP_STEPS):
        fdm.run()
    fdm["forces/hold-down"] = 0.0
    run_ic(fdm)


def _fgtrim_longitudinal(fdm: jsbsim.FGFDMExec) -> str | None:
    """Run FGTrim's longitudinal mode; None if it converged, else what failed."""
    fdm["ic/gamma-deg"] = 0.0
    # FGTrim prints its report only at debug level >= 1; the log keeps it off the console
    fdm.set_debug_level(1)
    try:
        with captured_log() as log:
            try:
                fdm.do_trim(0)
            except jsbsim.TrimFailureError:
                failed = []
                for line in log.lines():
                    for row in line.splitlines():
                        m = _FAILED_LINE.match(row)
                        if m:
                            failed.append(
                                f"{m['axis']} = {m['residual']} with "
                                f"{m['control'].strip().lower()} at {m['value']}"
                            )
                        elif row.startswith("Sorry, "):
                            failed.insert(0, row.removeprefix("Sorry, "))
                return "; ".join(failed) or "no convergence"
    finally:
        fdm.set_debug_level(0)
    # FGTrim trims a copy of the initial conditions: write its angle of attack back, so
    # that the next run_ic (the lateral solve, a reset) starts from the trimmed state
    fdm["ic/alpha-rad"] = fdm["aero/alpha-rad"]
    return None


def _lateral_newton(fdm: jsbsim.FGFDMExec, spec: AircraftSpec) -> str | None:
    """Solve vdot = pdot = rdot = 0 (step 3); None on success, else what failed."""
    third = "fcs/rudder-cmd-norm" if spec.has_rudder else "ic/beta-rad"
    props = ("ic/phi-rad", "fcs/aileron-cmd-norm", third)
    limits = (0.5, 1.0, 1.0 if spec.has_rudder else 0.3)
    scale = np.array([1.0 / FT, 1.0, 1.0])  # residual in m/s^2 and rad/s^2

    def residual(u: np.ndarray) -> np.ndarray:
        for p, v in zip(props, u, strict=True):
            fdm[p] = float(v)
        # in trim status JSBSim's lags and actuators pass their input straight through,
        # as in FGTrim: run_ic alone (dt = 0) would leave the surfaces where they were
        fdm.set_trim_status(True)
        try:
            run_ic(fdm)
        finally:
            fdm.set_trim_status(False)
        return np.array([
            fdm["accelerations/vdot-ft_sec2"], fdm["accelerations/pdot-rad_sec2"],
            fdm["accelerations/rdot-rad_sec2"],
        ]) / scale

    u = np.array([fdm[p] for p in props])
    r = residual(u)
    for _ in range(12):
        if np.all(np.abs(r) < 0.01 * ANGULAR_TOL):
            return None
        jac = np.empty((3, 3))
        for j in range(3):
            du = np.zeros(3)
            du[j] = 1e-4
            jac[:, j] = (residual(u + du) - r) / 1e-4
        try:
            step = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            return "lateral trim Jacobian is singular (no roll or yaw control authority)"
        u = np.clip(u + step, -np.array(limits), np.array(limits))
        r = residual(u)
    if np.all(np.abs(r) < ANGULAR_TOL):
        return None
    names = ("roll angle", "aileron", "rudder" if spec.has_rudder else "sideslip")
    return "lateral trim did not converge: " + ", ".join(
        f"{n} = {v:.3g}" for n, v in zip(names, u, strict=True)
    ) + f"; residual vdot, pdot, rdot = {r[0]:.3g}, {r[1]:.3g}, {r[2]:.3g}"


def trim_fdm(
    fdm: jsbsim.FGFDMExec,
    spec: AircraftSpec,
    airspeed: float,
    altitude: float,
    *,
    psi_deg: float = 90.0,
    latitude: float = DEFAULT_LATITUDE,
    longitude: float = DEFAULT_LONGITUDE,
) -> TrimResult:
    """Trim a loaded ``fdm`` at true ``airspeed`` (m/s), ``altitude`` (m above the
    terrain, which is set at sea level) and compass heading ``psi_deg``; the executive is
    left in the trimmed state at time 0. Raises :class:`TrimError` naming the failure."""
    airspeed, altitude = float(airspeed), float(altitude)
    _check_condition(spec, airspeed, altitude)
    where = f"{spec.name} cannot trim in level flight at {airspeed:g} m/s, {altitude:g} m"
    for prop in ("fcs/elevator-cmd-norm", "fcs/aileron-cmd-norm", "fcs/rudder-cmd-norm",
                 "fcs/pitch-trim-cmd-norm", "fcs/roll-trim-cmd-norm", "fcs/yaw-trim-cmd-norm"):
        fdm[prop] = 0.0
    _set_ic(fdm, airspeed, altitude, psi_deg, latitude, longitude)
    _start_engines(fdm, 0.5)
    hint = _hint(spec, airspeed, fdm)
    failure = _fgtrim_longitudinal(fdm)
    if failure is not None:
        raise TrimError(f"{where}: FGTrim failed: {failure}{hint}")
    # the axes couple through the propeller torque (throttle -> roll): alternate until
    # both hold at once; two or three rounds suffice since the coupling is weak
    bad: list[str] = []
    for _ in range(_ROUNDS):
        failure = _lateral_newton(fdm, spec)
        if failure is not None:
            raise TrimError(f"{where}: {failure}{hint}")
        failure = _fgtrim_longitudinal(fdm)
        if failure is not None:
            raise TrimError(f"{where}: FGTrim failed: {failure}{hint}")
        res = accelerations(fdm)
        bad = [
            f"{k} = {v:.3g}" for k, v in res.items()
            if abs(v) > (LINEAR_TOL if k in ("udot", "vdot", "wdot") else ANGULAR_TOL)
        ]
        if not bad:
            break
    if bad:
        raise TrimError(f"{where}: accelerations left after trim: {', '.join(bad)}{hint}")
    result = TrimResult(
        model=spec.name,
        airspeed=fdm["velocities/vt-fps"] * FT,
        altitude=fdm["position/h-agl-ft"] * FT,
        alpha=fdm["aero/alpha-rad"],
        beta=fdm["aero/beta-rad"],
        theta=fdm["attitude/theta-rad"],
        phi=fdm["attitude/phi-rad"],
        throttle=fdm["fcs/throttle-cmd-norm"],
        elevator=fdm["fcs/pitch-trim-cmd-norm"],
        aileron=fdm["fcs/aileron-cmd-norm"],
        rudder=fdm["fcs/rudder-cmd-norm"],
        elevator_rad=fdm["fcs/elevator-pos-rad"],
        thrust=sum(fdm[f"propulsion/engine[{i}]/thrust-lbs"]
                   for i in range(fdm.get_propulsion().get_num_engines())) * LBF,
        density=fdm["atmosphere/rho-slugs_ft3"] * 515.378818,
        residuals=res,
    )
    _check_limits(where, spec, result, hint)
    return result


def start_in_wind(fdm: jsbsim.FGFDMExec, wind: tuple[float, float]) -> None:
    """Move a trimmed ``fdm`` into a steady uniform ``wind`` (m/s towards east, north)
    without disturbing it: the state relative to the air -- airspeed, alpha, beta, rates,
    so every force -- stays the trim's (a steady uniform wind changes no force), and the
    velocity over the ground gains the wind. JSBSim's own initial-condition wind does this
    when the ground velocity is given with it; setting the airspeed with a wind present
    does not (it mixes up the two frames), so the ground velocity is set explicitly."""
    we, wn = float(wind[0]), float(wind[1])
    vn, ve, vd = (fdm[f"velocities/v-{k}-fps"] for k in ("north", "east", "down"))
    fdm["ic/vw-mag-fps"] = math.hypot(we, wn) / FT
    fdm["ic/vw-dir-deg"] = math.degrees(math.atan2(we, wn))  # the way it blows, from north
    fdm["ic/vn-fps"] = vn + wn / FT
    fdm["ic/ve-fps"] = ve + we / FT
    fdm["ic/vd-fps"] = vd
    run_ic(fdm)


def _hint(spec: AircraftSpec, airspeed: float, fdm: jsbsim.FGFDMExec) -> str:
    """Why it may have failed, in the spec's terms (stall speed, cruise range)."""
    rho = fdm["atmosphere/rho-slugs_ft3"] * 515.378818
    v_stall = spec.stall_speed_at(rho)
    if airspeed <= v_stall:
        return f" (below the 1 g stall speed {v_stall:.1f} m/s at this altitude)"
    return (
        f" (stall speed {v_stall:.1f} m/s here; cruise range "
        f"{spec.cruise_speed_min:g}-{spec.cruise_speed_max:g} m/s)"
    )


def _check_limits(where: str, spec: AircraftSpec, r: TrimResult, hint: str) -> None:
    # FGTrim keeps its controls in [0, 1] / [-1, 1] but a control pinned at its stop, or a
    # trim on the back of the lift curve, is no usable trim: there is nothing left to fly.
    if not 0.0 < r.throttle < 0.999:
        raise TrimError(f"{where}: throttle {r.throttle:.3f} is at its limit{hint}")
    if abs(r.elevator) > 0.999:
        raise TrimError(f"{where}: elevator trim {r.elevator:.3f} is at its stop{hint}")
    if r.airspeed < spec.stall_speed_at(r.density) * 1.02:
        raise TrimError(f"{where}: airspeed is at the stall{hint}")


def trim_model(
    name: str, airspeed: float | None = None, altitude: float = 100.0, dt: float = 1.0 / 120.0
) -> tuple[jsbsim.FGFDMExec, TrimResult]:
    """Load model ``name`` and trim it (default airspeed: the spec's cruise speed).
    An unknown name raises ValueError listing the available models."""
    fdm, spec = load_fdm(name, dt)
    speed = spec.cruise_speed if airspeed is None else airspeed
    return fdm, trim_fdm(fdm, spec, speed, altitude)


def min_trim_speed(name: str, altitude: float = 100.0, tol: float = 0.05) -> float:
    """Lowest true airspeed (m/s, to ``tol``) at which :func:`trim_model` succeeds: the
    model's level-flight stall speed as this trim sees it (the 1.02 V_s stall-margin check
    of :func:`trim_fdm` included), by bisection between 0.7 V_s and the cruise speed."""
    spec = get_spec(name)
    fdm, _ = load_fdm(name)
    lo, hi = 0.7 * spec.stall_speed, spec.cruise_speed
    trim_fdm(fdm, spec, hi, altitude)  # the cruise speed must trim, or nothing does
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        try:
            trim_fdm(fdm, spec, mid, altitude)
            hi = mid
        except TrimError:
            lo = mid
    return hi
