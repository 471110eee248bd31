"""Inner-loop autopilot designed from the linearisation, by one rule for any fixed wing.

Structure (Beard & McLain 2012, ch. 6, successive loop closure):

* roll:      aileron  = s_a (k_p,phi (phi_c - phi) + k_i,phi int(phi_c - phi) - k_d,phi p)
* yaw damper rudder   = -s_r k_r wo(s) (r - g sin(phi) cos(theta) / V), wo a washout:
  the yaw rate beyond a coordinated turn's is damped, not the turn
* pitch:     elevator = s_e (k_p,theta (theta_c - theta) - k_d,theta (q - q_turn))
* energy (TECS, Lambregts 1983): the flight-path and acceleration commands
  gamma_c = k_h (h_c - h) and dV_c/g = k_V (V_c - V) / g set a total specific energy
  rate E_c = gamma_c + dV_c/g and its distribution L_c = gamma_c - dV_c/g;
  throttle = t_0 + s_t K_T (k_E (E_c - E) + k_Ei int(E_c - E)), K_T the throttle per
  unit of E (g / X_dt), and theta_c = theta_0 + k_L (L_c - L) + k_Li int(L_c - L), with
  gamma = dh/dt / V and dV/dt the body-axis inertial acceleration along the trim's air
  velocity (an accelerometer's, as ArduPlane's TECS uses: a gust that changes the airspeed
  does not change it, so turbulence does not move the elevator), low-pass filtered with
  :data:`ACCEL_FILTER_TAU` (fed back unfiltered through the one-step delay, the thrust it
  measures would close a loop of gain k_E at the loop's own rate).
  Thrust makes the energy a climb costs before the speed falls (a climb by elevator alone
  trades speed for height), the elevator only shares it out. Speed is protected: the
  commanded speed is kept between :data:`SPEED_MIN_STALL_FACTOR` times the stall speed at
  the bank limit and the top of the cruise range, and outside that band the elevator
  flies the speed alone (height given up first), as ArduPlane's TECS does.

The s_* are the signs of the control derivatives found in the linear model, so no
convention of a particular aircraft file is assumed. The design rule:

1. Reduced models from the linearisation: phi/da = a2 / (s (s + a1)) with a1 = -L_p,
   a2 = L_da; theta/de = a3 / (s^2 + a1 s + a2) with a1 = -M_q, a2 = -M_w V, a3 = M_de;
   V/dt = a2 / (s + a1) with a1 = -X_u, a2 = X_dt (along the air velocity).
2. Bandwidths from actuator saturation (Beard & McLain's rule): the proportional gain
   that just saturates :data:`SAT_FRACTION` of the surface travel at the largest error
   (the bank limit in roll, :data:`THETA_ERROR_MAX` in pitch) sets the natural frequency;
   the damping gains follow from the damping ratios; the outer loops (altitude, speed)
   are :data:`BANDWIDTH_SEPARATION` times slower than pitch, the energy loops between
   them (:data:`ENERGY_BANDWIDTH_RATIO` times the outer ones). The yaw damper gain is the
   smallest that brings the closed-loop Dutch roll damping (every loop closed) to
   :data:`DUTCH_ROLL_ZETA`.
3. Check with python-control on the full linear model (both axes, all loops closed,
   one-step delay of the 120 Hz loop as a Pade approximant): gain and phase margin of
   every loop broken at its input, one at a time. A loop short of :data:`GM_DB_MIN` /
   :data:`PM_DEG_MIN` has its bandwidth cut by 15 % and the check is repeated.

Nothing in this depends on which aircraft it is; the tests run it on all three models.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import control as ct
import numpy as np

from aircraft.linearize import LATERAL, STATES, LinearModel, lateral_modes, longitudinal_modes
from aircraft.spec import G0, AircraftSpec

GM_DB_MIN = 6.0  # required gain margin of every loop (dB)
PM_DEG_MIN = 45.0  # required phase margin of every loop (deg)
_GM_TARGET, _PM_TARGET = GM_DB_MIN + 1.0, PM_DEG_MIN + 5.0  # design with some room
SAT_FRACTION = 0.5  # share of the surface travel used by the proportional term
ROLL_SAT_FRACTION = 1.0  # ... in roll: the whole travel at an error of the bank limit (gusts)
THETA_ERROR_MAX = math.radians(10.0)  # pitch error that uses SAT_FRACTION of the elevator
ZETA_ROLL, ZETA_PITCH, ZETA_ALT, ZETA_SPEED = 0.8, 0.8, 0.9, 0.9
BANDWIDTH_SEPARATION = 8.0  # pitch / altitude and pitch / airspeed bandwidth ratio
DUTCH_ROLL_ZETA = 0.5  # what the yaw damper is designed for
DUTCH_ROLL_ZETA_MIN = 0.4  # what the design must reach, or say why not
THETA_LIMIT = math.radians(15.0)  # pitch command limit about the trim
ROLL_INTEGRATOR_BAND = math.radians(3.0)  # the roll integrator runs only this near the command
ROLL_INTEGRATOR_LEAK_S = 0.5  # s: ... and outside that band it decays with this time constant
BANK_RATE_LIMIT = math.radians(120.0)  # rad/s: how fast the bank command may change
RATE_HZ = 120.0
SCHEDULE_EVERY = 12  # steps between updates of scheduled gains (10 Hz at 120 Hz)
ENERGY_BANDWIDTH_RATIO = 3.0  # energy loops / outer (height, speed) loops
ACCEL_FILTER_TAU = 0.25  # s, of the first-order low-pass on the measured dV/dt
ACCEL_MAX_G = 0.1  # largest commanded dV/dt (g)
CLIMB_THRUST_SHARE = 0.7  # of the spare thrust at trim a commanded climb may use
SPEED_MIN_STALL_FACTOR = 1.2  # protected minimum speed / stall speed at the bank limit
_CHANNELS = ("elevator", "throttle", "aileron", "rudder", "theta_cmd")


@dataclass(frozen=True)
class AutopilotGains:
    """Gains and trim of the autopilot (normalised JSBSim commands, SI, rad)."""

    model: str
    airspeed: float
    altitude: float
    roll_kp: float
    roll_ki: float
    roll_kd: float
    roll_sign: float
    yaw_kr: float  # 0: no yaw damper (no rudder)
    yaw_washout: float  # s
    yaw_sign: float
    pitch_kp: float
    pitch_kd: float
    pitch_sign: float
    tecs_kh: float  # gamma_c per m of height error (rad/m)
    tecs_kv: float  # dV_c/dt per m/s of speed error (1/s)
    energy_kt: float  # throttle per unit of specific energy rate E (signed: s_t g / X_dt)
    energy_kp: float
    energy_ki: float  # 1/s
    dist_kp: float  # rad of pitch per unit of the distribution rate L
    dist_ki: float  # rad/s per unit of L
    gamma_max: float  # rad: largest commanded flight-path angle (spare thrust)
    speed_min: float  # m/s: protected speed band
    speed_max: float
    theta_trim: float
    alpha_trim: float
    throttle_trim: float
    elevator_trim: float
    aileron_trim: float
    rudder_trim: float
    bank_limit: float
    theta_limit: float = THETA_LIMIT


@dataclass(frozen=True)
class LoopMargin:
    """Margins of one loop broken at its input, over all its crossovers: gain margin
    (dB the gain may rise; inf if the phase never crosses -180 deg above |L| = 1),
    lower gain margin (dB it may fall, -inf if unlimited: loops with an integrator behind
    a lag are conditionally stable), smallest phase margin (deg) and the crossover
    frequency (rad/s) where it occurs."""

    gm_db: float
    gm_low_db: float
    pm_deg: float
    crossover: float

    def ok(self) -> bool:
        return (
            self.gm_db >= GM_DB_MIN and self.gm_low_db <= -GM_DB_MIN and self.pm_deg >= PM_DEG_MIN
        )


@dataclass(frozen=True)
class StepMetrics:
    """Linear closed-loop step response: 10-90 % rise, 2 % settling (s), overshoot (%)."""

    rise_time: float
    settling_time: float
    overshoot: float
    speed_change_per_m: float = 0.0  # altitude step: largest |airspeed change| per m of step


@dataclass(frozen=True)
class DesignReport:
    gains: AutopilotGains
    modes: dict[str, object]
    closed_loop_modes: dict[str, object]
    margins: dict[str, LoopMargin]
    steps: dict[str, StepMetrics]
    iterations: int
    notes: list[str] = field(default_factory=list)
    targets: list = field(default_factory=list)  # list[Target]: every requirement, met or not

    def ok(self) -> bool:
        return all(m.ok() for m in self.margins.values())


def _gains(lm: LinearModel, spec: AircraftSpec, w_phi: float, w_theta: float, w_out: float,
           kr: float, washout: float) -> AutopilotGains:
    t = lm.trim
    V = t.airspeed
    a1p, a2p = -lm.a("p", "p"), lm.b("p", "aileron")
    kp_phi = w_phi * w_phi / abs(a2p)
    kd_phi = max(0.0, (2 * ZETA_ROLL * w_phi - a1p) / abs(a2p))
    a1t, a2t, a3t = -lm.a("q", "q"), -lm.a("q", "w") * V, lm.b("q", "elevator")
    # w_theta is the proportional gain's share of the closed-loop frequency: the pitch
    # loop's natural frequency is sqrt(a2 + w_theta^2), never below the airframe's own
    kp_th = w_theta * w_theta / abs(a3t)
    w_theta = math.sqrt(max(a2t, 0.0) + kp_th * abs(a3t))
    kd_th = max(0.0, (2 * ZETA_PITCH * w_theta - a1t) / abs(a3t))
    ca, sa = math.cos(t.alpha), math.sin(t.alpha)
    b_v = ca * lm.b("u", "throttle") + sa * lm.b("w", "throttle")  # dV/dt per throttle
    w_e = ENERGY_BANDWIDTH_RATIO * w_out
    gamma_max = CLIMB_THRUST_SHARE * (1.0 - t.throttle) * abs(b_v) / G0
    stall_turn = spec.stall_speed_at(t.density, 1.0 / math.cos(spec.bank_limit))
    nr = lm.b("r", "rudder")
    return AutopilotGains(
        model=t.model, airspeed=V, altitude=t.altitude,
        roll_kp=kp_phi, roll_ki=0.1 * w_phi * kp_phi, roll_kd=kd_phi, roll_sign=math.copysign(1, a2p),
        yaw_kr=kr, yaw_washout=washout, yaw_sign=math.copysign(1, nr) if nr else 1.0,
        pitch_kp=kp_th, pitch_kd=kd_th, pitch_sign=math.copysign(1, a3t),
        tecs_kh=w_out / V, tecs_kv=w_out, energy_kt=G0 / b_v, energy_kp=1.0, energy_ki=w_e,
        dist_kp=0.5, dist_ki=0.5 * w_e,
        gamma_max=min(max(gamma_max, math.radians(1.0)), THETA_LIMIT),
        speed_min=min(SPEED_MIN_STALL_FACTOR * stall_turn, 0.95 * V),
        speed_max=max(spec.cruise_speed_max, 1.05 * V),
        theta_trim=t.theta, alpha_trim=t.alpha, throttle_trim=t.throttle,
        elevator_trim=t.elevator, aileron_trim=t.aileron, rudder_trim=t.rudder,
        bank_limit=spec.bank_limit,
    )


def closed_loop_matrices(lm: LinearModel, g: AutopilotGains, delay: float = 1.0 / RATE_HZ):
    """State space of the loops, returned as (A, Bv, Br, C, Dv, Dr): state X = plant (10),
    delays (4), controller (z_phi, washout, z_E, z_L, filtered dV/dt); inputs v = the five channel
    inputs (elevator, throttle, aileron, rudder commands and theta_c) and r = references
    (phi_c, h_c, V_c); outputs y = what the controller commands on those five channels.
    Closing v = y gives the autopilot loop; breaking one channel gives its loop transfer.
    Inside the protected speed band and the command limits, where the loops are linear."""
    n, nd, nc = len(STATES), 4, 5
    N = n + nd + nc
    ix = {s: i for i, s in enumerate(STATES)}
    A = np.zeros((N, N))
    Bv = np.zeros((N, 5))
    Br = np.zeros((N, 3))
    A[:n, :n] = lm.A
    # first-order Pade of the loop delay on each actuator: out = 2 d - v
    A[:n, n:n + nd] = 2 * lm.B
    Bv[:n, :4] = -lm.B
    A[n:n + nd, n:n + nd] = -2.0 / delay * np.eye(nd)
    Bv[n:n + nd, :4] = 2.0 / delay * np.eye(nd)
    zphi, xw, ze, zl, af = range(n + nd, N)
    ca, sa = math.cos(g.alpha_trim), math.sin(g.alpha_trim)
    A[zphi, ix["phi"]] = -1.0
    Br[zphi, 0] = 1.0
    # the yaw damper acts on r - r_turn, r_turn = g sin(phi) cos(theta) / V the yaw rate of
    # a coordinated turn (linearised: g cos(theta_0) / V phi), through the washout
    yaw_err = np.zeros(N)
    yaw_err[ix["r"]] = 1.0
    yaw_err[ix["phi"]] = -G0 * math.cos(g.theta_trim) / g.airspeed
    A[xw] = yaw_err / g.yaw_washout
    A[xw, xw] -= 1.0 / g.yaw_washout
    # the measured energy rates, rows over X (the plant's x' = A x + B (2 d - v)):
    # gamma = h' / V, dV/dt = ca u' + sa w'; their direct terms in v come with the delay
    speed = np.zeros(N)
    speed[ix["u"]], speed[ix["w"]] = ca, sa

    def rate(row_a: np.ndarray, row_b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        over_x = np.zeros(N)
        over_x[:n], over_x[n:n + nd] = row_a, 2 * row_b
        return over_x, -row_b

    gamma, gamma_v = rate(lm.A[ix["h"]] / g.airspeed, lm.B[ix["h"]] / g.airspeed)
    raw, raw_v = rate(ca * lm.A[ix["u"]] + sa * lm.A[ix["w"]],
                      ca * lm.B[ix["u"]] + sa * lm.B[ix["w"]])
    A[af] = (raw - np.eye(N)[af]) / ACCEL_FILTER_TAU
    Bv[af, :4] = raw_v / ACCEL_FILTER_TAU
    accel, accel_v = np.eye(N)[af], np.zeros(4)  # what the loops see: the filtered one
    # e_E, e_L = (E_c - E, L_c - L) as rows over X and over r = (phi_c, h_c, V_c)
    kh, kv = g.tecs_kh, g.tecs_kv / G0
    height = -kh * np.eye(N)[ix["h"]]
    e_E = height - kv * speed - gamma - accel / G0
    e_L = height + kv * speed - gamma + accel / G0
    r_E, r_L = np.array([0.0, kh, kv]), np.array([0.0, kh, -kv])
    A[ze], Br[ze] = e_E, r_E
    A[zl], Br[zl] = e_L, r_L
    e_E_v = -gamma_v - accel_v / G0  # e_E's and e_L's direct terms in v
    e_L_v = -gamma_v + accel_v / G0
    C = np.zeros((5, N))
    Dv = np.zeros((5, 5))
    Dr = np.zeros((5, 3))
    # elevator
    C[0, ix["theta"]] = -g.pitch_sign * g.pitch_kp
    C[0, ix["q"]] = -g.pitch_sign * g.pitch_kd
    Dv[0, 4] = g.pitch_sign * g.pitch_kp
    # throttle: K_T (k_E e_E + k_Ei z_E)
    C[1] = g.energy_kt * (g.energy_kp * e_E + g.energy_ki * np.eye(N)[ze])
    Dr[1] = g.energy_kt * g.energy_kp * r_E
    Dv[1, :4] = g.energy_kt * g.energy_kp * e_E_v
    Bv[ze, :4] = e_E_v
    Bv[zl, :4] = e_L_v
    # aileron
    C[2, ix["phi"]] = -g.roll_sign * g.roll_kp
    C[2, ix["p"]] = -g.roll_sign * g.roll_kd
    C[2, zphi] = g.roll_sign * g.roll_ki
    Dr[2, 0] = g.roll_sign * g.roll_kp
    # rudder: -s kr (r - r_turn - x_w)
    C[3] = -g.yaw_sign * g.yaw_kr * yaw_err
    C[3, xw] += g.yaw_sign * g.yaw_kr
    # theta command: k_L e_L + k_Li z_L
    C[4] = g.dist_kp * e_L + g.dist_ki * np.eye(N)[zl]
    Dr[4] = g.dist_kp * r_L
    Dv[4, :4] = g.dist_kp * e_L_v
    return A, Bv, Br, C, Dv, Dr


def _close(A, Bv, Br, C, Dv, Dr, keep_open: int | None):
    """Close every channel except ``keep_open``: (A, B_open, Br, C_open, D_open, Dr_open)
    of the system from v_open (and r) to y_open; with keep_open None, close all."""
    chans = [c for c in range(5) if c != keep_open]
    S = np.array(chans)
    M = np.linalg.inv(np.eye(len(S)) - Dv[np.ix_(S, S)])
    # v_S = M (C_S X + Dv_S,i v_i + Dr_S r)
    Acl = A + Bv[:, S] @ M @ C[S]
    Brc = Br + Bv[:, S] @ M @ Dr[S]
    if keep_open is None:
        return Acl, None, Brc, None, None, None
    i = keep_open
    Bi = Bv[:, [i]] + Bv[:, S] @ M @ Dv[np.ix_(S, [i])]
    Ci = C[[i]] + Dv[np.ix_([i], S)] @ M @ C[S]
    Di = Dv[np.ix_([i], [i])] + Dv[np.ix_([i], S)] @ M @ Dv[np.ix_(S, [i])]
    Dri = Dr[[i]] + Dv[np.ix_([i], S)] @ M @ Dr[S]
    return Acl, Bi, Brc, Ci, Di, Dri


def loop_margins(lm: LinearModel, g: AutopilotGains) -> dict[str, LoopMargin]:
    """Gain and phase margins of each loop broken at its input, the others closed."""
    mats = closed_loop_matrices(lm, g)
    out: dict[str, LoopMargin] = {}
    for i, name in enumerate(_CHANNELS):
        if name == "rudder" and g.yaw_kr == 0.0:
            continue
        Acl, Bi, _, Ci, Di, _ = _close(*mats, keep_open=i)
        # the loop closes with v = y (positive feedback); margins are for L = -y/v
        L = ct.ss(Acl, Bi, -Ci, -Di)
        gms, pms, _sms, _wpc, wgcs, _wms = ct.stability_margins(L, returnall=True)
        gms = [float(x) for x in np.atleast_1d(gms) if np.isfinite(x) and x > 0]
        up = [x for x in gms if x >= 1.0]
        down = [x for x in gms if x < 1.0]
        gm_db = 20 * math.log10(min(up)) if up else math.inf
        gm_low = 20 * math.log10(max(down)) if down else -math.inf
        pms, wgcs = np.atleast_1d(pms), np.atleast_1d(wgcs)
        if pms.size:
            k = int(np.argmin(pms))
            pm, wc = float(pms[k]), float(wgcs[k])
        else:  # |L| never crosses 1
            pm, wc = math.inf, math.nan
        out[name] = LoopMargin(gm_db, gm_low, pm, wc)
    return out


def closed_loop_poles(lm: LinearModel, g: AutopilotGains) -> np.ndarray:
    A, *_ = _close(*closed_loop_matrices(lm, g), keep_open=None)
    return np.linalg.eigvals(A)


def step_metrics(lm: LinearModel, g: AutopilotGains, duration: float | None = None) -> dict[str, StepMetrics]:
    """Linear closed-loop responses: bank to a bank step, altitude to an altitude step,
    airspeed to an airspeed step."""
    A, _, Br, *_ = _close(*closed_loop_matrices(lm, g), keep_open=None)
    ix = {s: i for i, s in enumerate(STATES)}
    ca, sa = math.cos(g.alpha_trim), math.sin(g.alpha_trim)
    Cout = np.zeros((3, A.shape[0]))
    Cout[0, ix["phi"]] = 1.0
    Cout[1, ix["h"]] = 1.0
    Cout[2, ix["u"]], Cout[2, ix["w"]] = ca, sa
    out = {}
    for j, name in enumerate(("bank", "altitude", "airspeed")):
        sys = ct.ss(A, Br[:, [j]], Cout, 0)
        T = duration or (10.0 if name == "bank" else 60.0)
        t = np.linspace(0, T, 3000)
        resp = ct.step_response(sys, t)
        ys = np.squeeze(resp.outputs)
        y = ys[j]
        info = ct.step_info(y, t, SettlingTimeThreshold=0.02)
        dv = float(np.abs(ys[2]).max()) if name == "altitude" else 0.0
        out[name] = StepMetrics(float(info["RiseTime"]), float(info["SettlingTime"]),
                                float(info["Overshoot"]), dv)
    return out


def dutch_roll_damping(lm: LinearModel, g: AutopilotGains) -> float | None:
    """Damping ratio of the closed-loop Dutch roll (every loop closed): the oscillatory
    pole whose mode is mostly lateral (v, p, r, phi, psi) nearest in frequency to the
    open-loop Dutch roll; None if the airframe has none."""
    dr = lateral_modes(lm).get("dutch_roll")
    if dr is None:
        return None
    A, *_ = _close(*closed_loop_matrices(lm, g), keep_open=None)
    lam, vec = np.linalg.eig(A)
    lat = [STATES.index(x) for x in LATERAL]
    n = len(STATES)
    best = None
    for k in np.where(lam.imag > 1e-6)[0]:
        plant = np.abs(vec[:n, k])
        if plant[lat].sum() < 0.5 * plant.sum():
            continue
        if best is None or abs(abs(lam[k]) - dr.wn) < abs(abs(lam[best]) - dr.wn):
            best = k
    if best is None:
        return 1.0  # split into real roots: dead-beat
    return float(-lam[best].real / abs(lam[best]))


def _dutch_roll_gain(lm: LinearModel, g: AutopilotGains) -> tuple[float, float, str]:
    """(k_r, zeta, why): the smallest yaw damper gain giving :data:`DUTCH_ROLL_ZETA` on the
    whole closed loop (roll loop closed, which also holds a spiral mode that is unstable
    with the roll loop open) with every loop within its margins; if no gain reaches it,
    the best one and exactly what stops it (``why``; empty when the target is met)."""
    gains = np.geomspace(0.01, 10.0, 60)
    zetas = []
    for kr in gains:
        gk = _replace(g, yaw_kr=float(kr))
        stable = not np.any(closed_loop_poles(lm, gk).real > 1e-6)
        zetas.append((dutch_roll_damping(lm, gk) or 0.0) if stable else -1.0)
    zetas = np.array(zetas)
    reach = np.where(zetas >= DUTCH_ROLL_ZETA)[0]
    if reach.size:
        kr, why = float(gains[reach[0]]), ""
    else:
        k = int(np.argmax(zetas))
        kr = float(gains[k])
        why = (f"no yaw damper gain from 0.01 to 10 reaches {DUTCH_ROLL_ZETA:g}: the best is "
               f"{zetas[k]:.2f} at k_r {kr:.3g}, more gain lowers it again")
    # the gain must leave every loop its margins: back off until it does
    for _ in range(20):
        gk = _replace(g, yaw_kr=kr)
        short = {k: m for k, m in loop_margins(lm, gk).items() if not m.ok()}
        if not short:
            return kr, dutch_roll_damping(lm, gk) or 0.0, why
        k, m = next(iter(short.items()))
        why = (f"the loops' margins hold the yaw damper gain at k_r {0.85 * kr:.3g}: at "
               f"{kr:.3g} the {k} loop has GM {m.gm_db:.1f} dB, PM {m.pm_deg:.0f} deg "
               f"(needed {GM_DB_MIN:g} dB, {PM_DEG_MIN:g} deg)")
        kr *= 0.85
    return 0.0, dutch_roll_damping(lm, _replace(g, yaw_kr=0.0)) or 0.0, (
        "no yaw damper gain leaves every loop its margins: no yaw damper")


def _replace(g: AutopilotGains, **kw: float) -> AutopilotGains:
    return replace(g, **kw)


def design_autopilot(lm: LinearModel, spec: AircraftSpec, max_iter: int = 40) -> DesignReport:
    """Design the autopilot for the trim of ``lm`` by the rule of this module."""
    notes: list[str] = []
    a2p = abs(lm.b("p", "aileron"))
    w_phi = math.sqrt(a2p * ROLL_SAT_FRACTION / spec.bank_limit)
    a2t, a3t = -lm.a("q", "w") * lm.trim.airspeed, abs(lm.b("q", "elevator"))
    w_theta = math.sqrt(a3t * SAT_FRACTION / THETA_ERROR_MAX)
    w_out = math.sqrt(max(a2t, 0.0) + w_theta**2) / BANDWIDTH_SEPARATION
    modes = {**longitudinal_modes(lm), **lateral_modes(lm)}
    dr = modes.get("dutch_roll")
    washout = 5.0 / dr.wn if dr is not None else 1.0
    has_rudder = spec.has_rudder and abs(lm.b("r", "rudder")) > 1e-6
    kr = 0.0
    g = _gains(lm, spec, w_phi, w_theta, w_out, kr, washout)
    why_dr = ""
    if not has_rudder:
        notes.append("no rudder: no yaw damper")
    it = 0
    margins = loop_margins(lm, g)
    while it < max_iter:
        poles = closed_loop_poles(lm, g)
        bad = {
            k: m for k, m in margins.items()
            if m.gm_db < _GM_TARGET or m.gm_low_db > -_GM_TARGET or m.pm_deg < _PM_TARGET
        }
        # heading is not held: psi (and the integrators at rest) give roots at 0, which
        # round-off moves by ~1e-8 either way
        unstable = bool(np.any(poles.real > 1e-6))
        if not bad and not unstable:
            break
        it += 1
        w_pitch = math.sqrt(max(a2t, 0.0) + w_theta**2)
        if "aileron" in bad:
            w_phi *= 0.85
        for k in ("elevator", "theta_cmd"):
            if k in bad:
                # a short margin near the pitch loop's own frequency is the pitch loop's;
                # lower down it is the outer loops crowding it: separate them further
                if bad[k].crossover > 0.5 * w_pitch:
                    w_theta *= 0.85
                else:
                    w_out *= 0.85
        if "throttle" in bad or unstable:
            w_out *= 0.85
        g = _gains(lm, spec, w_phi, w_theta, w_out, kr, washout)
        margins = loop_margins(lm, g)
    # the yaw damper last, on the loops as designed (it must not cost them their margins)
    if has_rudder and "dutch_roll" in modes:
        kr, _, why_dr = _dutch_roll_gain(lm, g)
        g = _replace(g, yaw_kr=kr)
        margins = loop_margins(lm, g)
    zeta_dr = dutch_roll_damping(lm, g)
    cl = closed_loop_poles(lm, g)
    steps = step_metrics(lm, g)
    targets = _targets(margins, cl, zeta_dr, has_rudder, why_dr)
    return DesignReport(
        gains=g, modes=modes,
        closed_loop_modes={"max_real_part": float(cl.real.max()), "dutch_roll_zeta": zeta_dr},
        margins=margins, steps=steps, iterations=it, notes=notes, targets=targets,
    )


@dataclass(frozen=True)
class Target:
    """One requirement of the design, the value reached and whether it is met (and if not,
    why)."""

    name: str
    value: float
    required: str
    met: bool
    why: str = ""


def _targets(margins, poles, zeta_dr, has_rudder, why_dr) -> list[Target]:
    out = [Target("closed loop stable (largest real part, 1/s)", float(poles.real.max()),
                  "<= 1e-6", bool(poles.real.max() <= 1e-6))]
    for k, m in margins.items():
        out.append(Target(f"{k} loop gain margin (dB)", m.gm_db, f">= {GM_DB_MIN:g}",
                          m.gm_db >= GM_DB_MIN and m.gm_low_db <= -GM_DB_MIN))
        out.append(Target(f"{k} loop phase margin (deg)", m.pm_deg, f">= {PM_DEG_MIN:g}",
                          m.pm_deg >= PM_DEG_MIN))
    if zeta_dr is not None:
        met = zeta_dr >= DUTCH_ROLL_ZETA_MIN
        why = "" if met else (
            "no rudder: the Dutch roll is the airframe's, damped only through the roll loop"
            if not has_rudder else why_dr)
        out.append(Target("closed-loop Dutch roll damping ratio", zeta_dr,
                          f">= {DUTCH_ROLL_ZETA_MIN:g} (designed for {DUTCH_ROLL_ZETA:g})",
                          met, why))
    return out


class Autopilot:
    """The designed loops, run at a fixed rate on the nonlinear aircraft, with the
    limits the linear design leaves out: bank and pitch commands, surface travel and
    throttle range, and integrators that stop while their output is saturated.

    :meth:`step` runs 120 times per simulated second next to a JSBSim step of ~5 us, so
    it takes plain floats and reads the gains from local variables (unpacked once per
    call from :attr:`g`); assigning a new :attr:`g` takes effect at the next step and holds
    until :meth:`reset` (which restores the trim design, :attr:`trim_gains`) or, with a
    schedule (:meth:`use_schedule`), its next update."""

    def __init__(self, gains: AutopilotGains, dt: float = 1.0 / RATE_HZ) -> None:
        self.trim_gains = gains  # the design at the trim the aircraft is reset to
        self.g = gains
        self.dt = dt
        self.schedule = None
        self.reset()

    def use_schedule(self, schedule) -> None:
        """Schedule the gains on ``schedule`` (:class:`aircraft.schedule.GainSchedule`)
        from now on: every :data:`SCHEDULE_EVERY` steps :attr:`g` becomes the schedule's
        gains at the reference speed, the speed command followed at the speed loop's own
        rate k_V (a constant command at the trim speed leaves the trim design in place);
        ``None`` flies :attr:`g` as it is."""
        self.schedule = schedule
        self.v_ref = self.v_applied = self.g.airspeed
        self.elevator_ff = self.g.elevator_trim - self.trim_gains.elevator_trim

    def reset(self) -> None:
        self.g = self.trim_gains
        self.v_ref = self.v_applied = self.g.airspeed  # the schedule's reference speed
        self.elevator_ff = 0.0  # the scheduled elevator trim beyond the one set at reset
        self._since_schedule = 0
        self.z_phi = 0.0
        self.phi_c = 0.0  # the rate-limited bank command (the trim is wings level)
        self.z_e = 0.0
        self.z_l = 0.0
        self.a_f = 0.0  # filtered dV/dt (m/s^2); the trim is steady
        self.x_w = 0.0

    def step(
        self, phi: float, theta: float, p: float, q: float, r: float, h: float, hdot: float,
        vt: float, vdot: float, phi_c: float, h_c: float, v_c: float,
    ) -> tuple[float, float, float, float]:
        """Commands (elevator, throttle, aileron, rudder) from the attitude (rad), body
        rates (rad/s), height (m), climb rate (m/s), true airspeed (m/s) and acceleration
        along the flight path (m/s^2, inertial: the module docstring), for the bank,
        height and airspeed commands; in JSBSim's normalised units for
        ``fcs/elevator-cmd-norm`` (on top of the pitch trim the trim left in
        ``fcs/pitch-trim-cmd-norm``), ``fcs/throttle-cmd-norm``, ``fcs/aileron-cmd-norm``
        and ``fcs/rudder-cmd-norm`` (absolute)."""
        if self.schedule is not None:
            self._since_schedule += 1
            if self._since_schedule >= SCHEDULE_EVERY:
                self._follow_schedule(v_c)
        g, dt = self.g, self.dt
        lim = g.bank_limit
        phi_c = -lim if phi_c < -lim else (lim if phi_c > lim else phi_c)
        # bank-rate limit on the command: a reversal at full aileron yaws the aircraft
        # adversely and the sideslip rolls it past the limit (Aerosonde: 5 deg)
        step = BANK_RATE_LIMIT * dt
        prev = self.phi_c
        phi_c = prev - step if phi_c < prev - step else (prev + step if phi_c > prev + step else phi_c)
        self.phi_c = phi_c
        # roll (PI on bank, damping by roll rate); the integrator runs only near the
        # command and unsaturated, so a roll-in at the limit does not wind it up, and a
        # reversal does not start with the last turn's aileron
        e_phi = phi_c - phi
        aileron = g.aileron_trim + g.roll_sign * (g.roll_kp * e_phi + g.roll_ki * self.z_phi - g.roll_kd * p)
        if -ROLL_INTEGRATOR_BAND < e_phi < ROLL_INTEGRATOR_BAND:
            if -1.0 < aileron < 1.0:
                self.z_phi += e_phi * dt
        else:  # far from the command (a new turn): what held the last one bleeds away
            self.z_phi -= self.z_phi * dt / ROLL_INTEGRATOR_LEAK_S
        if not -1.0 < aileron < 1.0:
            aileron = 1.0 if aileron > 0.0 else -1.0
        # yaw damper on the yaw rate beyond a coordinated turn's (so it neither fights a
        # turn entry nor a steady turn), washed out: x_w follows it with yaw_washout
        rudder = g.rudder_trim
        if g.yaw_kr:
            e_r = r - G0 * math.sin(phi) * math.cos(theta) / (vt if vt > 1.0 else 1.0)
            self.x_w += (e_r - self.x_w) * dt / g.yaw_washout
            rudder -= g.yaw_sign * g.yaw_kr * (e_r - self.x_w)
            rudder = -1.0 if rudder < -1.0 else (1.0 if rudder > 1.0 else rudder)
        # energy: flight-path and acceleration commands, limited; the speed protected
        self.a_f += (vdot - self.a_f) * dt / ACCEL_FILTER_TAU
        accel = self.a_f / G0
        v_lo, v_hi = g.speed_min, g.speed_max
        v_c = v_lo if v_c < v_lo else (v_hi if v_c > v_hi else v_c)
        gm = g.gamma_max
        gamma_c = g.tecs_kh * (h_c - h)
        gamma_c = -gm if gamma_c < -gm else (gm if gamma_c > gm else gamma_c)
        accel_c = g.tecs_kv * (v_c - vt) / G0
        accel_c = -ACCEL_MAX_G if accel_c < -ACCEL_MAX_G else (
            ACCEL_MAX_G if accel_c > ACCEL_MAX_G else accel_c)
        gamma = hdot / (vt if vt > 1.0 else 1.0)
        e_e = gamma_c + accel_c - gamma - accel
        # outside the speed band the elevator flies the speed alone (ArduPlane's SPDWEIGHT 2)
        inside = v_lo <= vt <= v_hi
        e_l = gamma_c - accel_c - gamma + accel if inside else 2.0 * (accel - accel_c)
        # total energy rate by throttle; integrator stops while saturated the same way
        throttle = g.throttle_trim + g.energy_kt * (g.energy_kp * e_e + g.energy_ki * self.z_e)
        if 0.0 <= throttle <= 1.0:
            self.z_e += e_e * dt
        else:
            throttle = 1.0 if throttle > 1.0 else 0.0
            if (throttle > 0.5) != (g.energy_kt * e_e > 0.0):
                self.z_e += e_e * dt
        # its distribution by pitch, limited about the trim attitude
        th = g.dist_kp * e_l + g.dist_ki * self.z_l
        tl = g.theta_limit
        if -tl <= th <= tl:
            self.z_l += e_l * dt
        else:
            th = tl if th > 0.0 else -tl
            if (th > 0.0) != (e_l > 0.0):
                self.z_l += e_l * dt
        # pitch, with the pitch rate of a level turn fed forward (not damped away)
        sphi, cphi = math.sin(phi), math.cos(phi)
        q_turn = G0 / (vt if vt > 1.0 else 1.0) * sphi * sphi / (cphi if cphi > 0.3 else 0.3)
        elevator = (g.pitch_sign * (g.pitch_kp * (g.theta_trim + th - theta) - g.pitch_kd * (q - q_turn))
                    + self.elevator_ff)
        # the pitch trim set at reset stays in fcs/pitch-trim-cmd-norm
        base = self.trim_gains.elevator_trim
        lo, hi = -1.0 - base, 1.0 - base
        elevator = lo if elevator < lo else (hi if elevator > hi else elevator)
        return elevator, throttle, aileron, rudder

    def _follow_schedule(self, v_c: float) -> None:
        """Every :data:`SCHEDULE_EVERY` steps: the reference speed one update on (first
        order at k_V, exact for a held command) and, if it moved, the gains there."""
        self._since_schedule = 0
        s = self.schedule
        v_c = s.low if v_c < s.low else (s.high if v_c > s.high else v_c)
        self.v_ref += (v_c - self.v_ref) * (1.0 - math.exp(-SCHEDULE_EVERY * self.dt
                                                           * self.g.tecs_kv))
        if abs(self.v_ref - self.v_applied) > 1e-3:
            self.v_applied = self.v_ref
            self.g = s.at(self.v_ref)
            self.elevator_ff = self.g.elevator_trim - self.trim_gains.elevator_trim
