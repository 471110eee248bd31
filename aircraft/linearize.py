"""Linearise a trimmed JSBSim aircraft by central finite differences, split the result
into its longitudinal and lateral axes, and name the modes from the eigenvalues.

State (SI, body axes, deviations from trim): ``u, v, w`` (m/s), ``p, q, r`` (rad/s),
``phi, theta, psi`` (rad), ``h`` (m, up). Inputs: JSBSim's normalised commands
``elevator`` (``fcs/elevator-cmd-norm``, added to the trim), ``throttle``, ``aileron``,
``rudder``. Each derivative comes from ``run_ic`` at a perturbed initial condition, in
trim status (JSBSim's lags and actuators pass their input through, as in FGTrim), so
it is JSBSim's own force and moment model, not a re-derivation. The propeller rpm is
not a state: it is relaxed to its steady value at every point (``get_steady_state``),
i.e. thrust is quasi-steady. Its time constant (~0.1-1 s) is shorter than those of the
loops that use the throttle (airspeed, ~10 s), and without it a throttle change would
have no immediate effect at all, since thrust follows rpm.

Finite differences rather than ``FGLinearization``: they let the state be chosen (SI,
body axes, Euler angles, height up), the steps be set, and the propeller be treated as
quasi-steady as above; the 28 evaluations take a few milliseconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import jsbsim
import numpy as np

from aircraft.jsbsim_load import FT, run_ic
from aircraft.trim import TrimResult

STATES = ("u", "v", "w", "p", "q", "r", "phi", "theta", "psi", "h")
INPUTS = ("elevator", "throttle", "aileron", "rudder")
LONGITUDINAL = ("u", "w", "q", "theta", "h")
LATERAL = ("v", "p", "r", "phi", "psi")
LONG_INPUTS = ("elevator", "throttle")
LAT_INPUTS = ("aileron", "rudder")

_INPUT_PROPS = {
    "elevator": "fcs/elevator-cmd-norm",
    "throttle": "fcs/throttle-cmd-norm",
    "aileron": "fcs/aileron-cmd-norm",
    "rudder": "fcs/rudder-cmd-norm",
}
# central-difference steps: small against the trim, large against round-off
_STATE_STEP = np.array([0.05, 0.05, 0.05, 0.005, 0.005, 0.005, 0.005, 0.005, 0.005, 1.0])
_INPUT_STEP = 0.005


@dataclass(frozen=True)
class LinearModel:
    """x' = A x + B u about a trim (names in :data:`STATES`, :data:`INPUTS`)."""

    A: np.ndarray
    B: np.ndarray
    trim: TrimResult

    def sub(self, states: tuple[str, ...], inputs: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
        """The (A, B) of a subset of states and inputs (e.g. one axis)."""
        i = [STATES.index(s) for s in states]
        j = [INPUTS.index(u) for u in inputs]
        return self.A[np.ix_(i, i)], self.B[np.ix_(i, j)]

    def a(self, out: str, of: str) -> float:
        """One entry of A: d(out')/d(of)."""
        return float(self.A[STATES.index(out), STATES.index(of)])

    def b(self, out: str, of: str) -> float:
        """One entry of B: d(out')/d(input)."""
        return float(self.B[STATES.index(out), INPUTS.index(of)])

    def coupling(self) -> float:
        """Largest longitudinal<->lateral entry of A relative to the axes' own scale: the
        split is justified when this is small (symmetric aircraft in level flight)."""
        lo = [STATES.index(s) for s in LONGITUDINAL]
        la = [STATES.index(s) for s in LATERAL]
        cross = max(np.abs(self.A[np.ix_(lo, la)]).max(), np.abs(self.A[np.ix_(la, lo)]).max())
        own = max(np.abs(self.A[np.ix_(lo, lo)]).max(), np.abs(self.A[np.ix_(la, la)]).max())
        return float(cross / own)


def _set_state(fdm: jsbsim.FGFDMExec, x0: dict[str, float], x: np.ndarray) -> None:
    # angles first: JSBSim keeps the local (NED) velocity when the attitude is set, so
    # the body velocities must be written after it to mean what they say
    fdm["ic/phi-rad"] = x0["phi"] + x[6]
    fdm["ic/theta-rad"] = x0["theta"] + x[7]
    fdm["ic/psi-true-rad"] = x0["psi"] + x[8]
    fdm["ic/h-agl-ft"] = (x0["h"] + x[9]) / FT
    fdm["ic/u-fps"] = (x0["u"] + x[0]) / FT
    fdm["ic/v-fps"] = (x0["v"] + x[1]) / FT
    fdm["ic/w-fps"] = (x0["w"] + x[2]) / FT
    fdm["ic/p-rad_sec"] = x0["p"] + x[3]
    fdm["ic/q-rad_sec"] = x0["q"] + x[4]
    fdm["ic/r-rad_sec"] = x0["r"] + x[5]


def _run(fdm: jsbsim.FGFDMExec) -> None:
    fdm.set_trim_status(True)
    try:
        run_ic(fdm)
        fdm.get_propulsion().get_steady_state()
        run_ic(fdm)  # forces again, now with the relaxed propeller
    finally:
        fdm.set_trim_status(False)


def read_state(fdm: jsbsim.FGFDMExec) -> dict[str, float]:
    """The current state in the units of :data:`STATES` (absolute, not deviations)."""
    return {
        "u": fdm["velocities/u-fps"] * FT, "v": fdm["velocities/v-fps"] * FT,
        "w": fdm["velocities/w-fps"] * FT,
        "p": fdm["velocities/p-rad_sec"], "q": fdm["velocities/q-rad_sec"],
        "r": fdm["velocities/r-rad_sec"],
        "phi": fdm["attitude/phi-rad"], "theta": fdm["attitude/theta-rad"],
        "psi": fdm["attitude/psi-rad"], "h": fdm["position/h-agl-ft"] * FT,
    }


def _derivative(fdm: jsbsim.FGFDMExec) -> np.ndarray:
    s = read_state(fdm)
    phi, theta = s["phi"], s["theta"]
    p, q, r, u, v, w = s["p"], s["q"], s["r"], s["u"], s["v"], s["w"]
    sph, cph, sth, cth = math.sin(phi), math.cos(phi), math.sin(theta), math.cos(theta)
    return np.array([
        fdm["accelerations/udot-ft_sec2"] * FT,
        fdm["accelerations/vdot-ft_sec2"] * FT,
        fdm["accelerations/wdot-ft_sec2"] * FT,
        fdm["accelerations/pdot-rad_sec2"],
        fdm["accelerations/qdot-rad_sec2"],
        fdm["accelerations/rdot-rad_sec2"],
        # Euler-angle kinematics and the climb rate: exact, no need to ask JSBSim
        p + (q * sph + r * cph) * sth / cth,
        q * cph - r * sph,
        (q * sph + r * cph) / cth,
        u * sth - v * sph * cth - w * cph * cth,
    ])


def linearize(fdm: jsbsim.FGFDMExec, trim: TrimResult) -> LinearModel:
    """A, B of ``fdm`` about ``trim`` (the executive must be in that trimmed state; it is
    put back into it afterwards)."""
    x0 = read_state(fdm)
    u0 = {k: fdm[p] for k, p in _INPUT_PROPS.items()}
    n, m = len(STATES), len(INPUTS)
    A = np.empty((n, n))
    B = np.empty((n, m))
    zero = np.zeros(n)
    try:
        for j in range(n):
            dx = np.zeros(n)
            dx[j] = _STATE_STEP[j]
            f = []
            for sign in (1.0, -1.0):
                _set_state(fdm, x0, sign * dx)
                _run(fdm)
                f.append(_derivative(fdm))
            A[:, j] = (f[0] - f[1]) / (2.0 * _STATE_STEP[j])
        _set_state(fdm, x0, zero)
        for j, name in enumerate(INPUTS):
            f = []
            for sign in (1.0, -1.0):
                fdm[_INPUT_PROPS[name]] = u0[name] + sign * _INPUT_STEP
                _run(fdm)
                f.append(_derivative(fdm))
            fdm[_INPUT_PROPS[name]] = u0[name]
            B[:, j] = (f[0] - f[1]) / (2.0 * _INPUT_STEP)
    finally:
        _set_state(fdm, x0, zero)
        for name, prop in _INPUT_PROPS.items():
            fdm[prop] = u0[name]
        _run(fdm)
    return LinearModel(A=A, B=B, trim=trim)


@dataclass(frozen=True)
class Mode:
    """One dynamic mode: its eigenvalue (upper one of a complex pair), natural frequency
    (rad/s), damping ratio and time constant (s; for real modes, 1/|lambda|)."""

    name: str
    eigenvalue: complex
    wn: float
    zeta: float

    @property
    def stable(self) -> bool:
        return self.eigenvalue.real < 0.0


def _mode(name: str, lam: complex) -> Mode:
    wn = abs(lam)
    zeta = -lam.real / wn if wn > 0 else 1.0
    return Mode(name, complex(lam.real, abs(lam.imag)), wn, zeta)


def _pairs(eig: np.ndarray) -> tuple[list[complex], list[float]]:
    cplx = sorted((complex(v) for v in eig if v.imag > 1e-9), key=abs)
    real = sorted((float(v.real) for v in eig if abs(v.imag) <= 1e-9), key=abs)
    return cplx, real


def longitudinal_modes(model: LinearModel) -> dict[str, Mode]:
    """Short period and phugoid of the (u, w, q, theta) block (h only adds a zero root).

    Two complex pairs: the faster is the short period. A short period that is two real
    roots (over-damped) is reported with damping >= 1 from their product and sum."""
    A, _ = model.sub(LONGITUDINAL[:4], ())
    cplx, real = _pairs(np.linalg.eigvals(A))
    modes: dict[str, Mode] = {}
    if len(cplx) == 2:
        modes["phugoid"], modes["short_period"] = _mode("phugoid", cplx[0]), _mode("short_period", cplx[1])
    elif len(cplx) == 1 and len(real) == 2:
        a, b = real[1], real[0]  # the two real roots, fast one first
        if abs(cplx[0]) < min(abs(a), abs(b)):
            wn = math.sqrt(abs(a * b))
            modes["phugoid"] = _mode("phugoid", cplx[0])
            modes["short_period"] = Mode("short_period", complex(a, 0.0), wn, -(a + b) / (2 * wn))
        else:
            modes["short_period"] = _mode("short_period", cplx[0])
    return modes


def lateral_modes(model: LinearModel) -> dict[str, Mode]:
    """Roll (fast real), spiral (slow real) and Dutch roll (complex pair) of the
    (v, p, r, phi) block (psi only adds a zero root)."""
    A, _ = model.sub(LATERAL[:4], ())
    cplx, real = _pairs(np.linalg.eigvals(A))
    modes: dict[str, Mode] = {}
    if cplx:
        modes["dutch_roll"] = _mode("dutch_roll", cplx[-1])
    if len(real) >= 2:
        modes["spiral"] = _mode("spiral", complex(real[0], 0.0))
        modes["roll"] = _mode("roll", complex(real[-1], 0.0))
    return modes
