"""Inner-loop autopilot designed from the linearisation, by one rule for any fixed wing.

Structure (Beard & McLain 2012, ch. 6, successive loop closure):

* roll:      aileron  = s_a (k_p,phi (phi_c - phi) + k_i,phi int(phi_c - phi) - k_d,phi p)
* yaw damper rudder   = -s_r k_r wo(s) r,  wo a washout (steady turns are not damped)
* pitch:     elevator = s_e (k_p,theta (theta_c - theta) - k_d,theta (q - q_turn))
* altitude:  theta_c  = theta_0 + k_p,h (h_c - h) + k_i,h int(h_c - h)
* airspeed:  throttle = t_0 + s_t (k_p,V (V_c - V) + k_i,V int(V_c - V))

The s_* are the signs of the control derivatives found in the linear model, so no
convention of a particular aircraft file is assumed. The design rule:

1. Reduced models from the linearisation: phi/da = a2 / (s (s + a1)) with a1 = -L_p,
   a2 = L_da; theta/de = a3 / (s^2 + a1 s + a2) with a1 = -M_q, a2 = -M_w V, a3 = M_de;
   V/dt = a2 / (s + a1) with a1 = -X_u, a2 = X_dt.
2. Bandwidths from actuator saturation (Beard & McLain's rule): the proportional gain
   that just saturates :data:`SAT_FRACTION` of the surface travel at the largest error
   (the bank limit in roll, :data:`THETA_ERROR_MAX` in pitch) sets the natural frequency;
   the damping gains follow from the damping ratios; the outer loops (altitude, speed)
   are :data:`BANDWIDTH_SEPARATION` times slower than pitch. The yaw damper gain is the
   smallest that brings the Dutch roll damping to :data:`DUTCH_ROLL_ZETA`.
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
DUTCH_ROLL_ZETA = 0.5
THETA_LIMIT = math.radians(15.0)  # pitch command limit about the trim
ROLL_INTEGRATOR_BAND = math.radians(3.0)  # the roll integrator runs only this near the command
RATE_HZ = 120.0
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
    alt_kp: float  # rad of pitch per m
    alt_ki: float
    speed_kp: float  # throttle per m/s
    speed_ki: float
    speed_sign: float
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


@dataclass(frozen=True)
class DesignReport:
    gains: AutopilotGains
    modes: dict[str, object]
    closed_loop_modes: dict[str, object]
    margins: dict[str, LoopMargin]
    steps: dict[str, StepMetrics]
    iterations: int
    notes: list[str] = field(default_factory=list)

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
    k_dc = kp_th * abs(a3t) / (a2t + kp_th * abs(a3t))
    ki_h = w_out * w_out / (k_dc * V)
    kp_h = 2 * ZETA_ALT * w_out / (k_dc * V)
    a1v, a2v = -lm.a("u", "u"), lm.b("u", "throttle")
    ki_v = w_out * w_out / abs(a2v)
    kp_v = max(0.0, (2 * ZETA_SPEED * w_out - a1v) / abs(a2v))
    nr = lm.b("r", "rudder")
    return AutopilotGains(
        model=t.model, airspeed=V, altitude=t.altitude,
        roll_kp=kp_phi, roll_ki=0.1 * w_phi * kp_phi, roll_kd=kd_phi, roll_sign=math.copysign(1, a2p),
        yaw_kr=kr, yaw_washout=washout, yaw_sign=math.copysign(1, nr) if nr else 1.0,
        pitch_kp=kp_th, pitch_kd=kd_th, pitch_sign=math.copysign(1, a3t),
        alt_kp=kp_h, alt_ki=ki_h,
        speed_kp=kp_v, speed_ki=ki_v, speed_sign=math.copysign(1, a2v),
        theta_trim=t.theta, alpha_trim=t.alpha, throttle_trim=t.throttle,
        elevator_trim=t.elevator, aileron_trim=t.aileron, rudder_trim=t.rudder,
        bank_limit=spec.bank_limit,
    )


def closed_loop_matrices(lm: LinearModel, g: AutopilotGains, delay: float = 1.0 / RATE_HZ):
    """State space of the loops, returned as (A, Bv, Br, C, Dv, Dr): state X = plant (10),
    delays (4), controller (z_phi, washout, z_h, z_V); inputs v = the five channel inputs
    (elevator, throttle, aileron, rudder commands and theta_c) and r = references (phi_c,
    h_c, V_c); outputs y = what the controller commands on those five channels. Closing
    v = y gives the autopilot loop; breaking one channel gives its loop transfer."""
    n, nd, nc = len(STATES), 4, 4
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
    zphi, xw, zh, zv = n + nd, n + nd + 1, n + nd + 2, n + nd + 3
    ca, sa = math.cos(g.alpha_trim), math.sin(g.alpha_trim)
    A[zphi, ix["phi"]] = -1.0
    Br[zphi, 0] = 1.0
    A[xw, ix["r"]] = 1.0 / g.yaw_washout
    A[xw, xw] = -1.0 / g.yaw_washout
    A[zh, ix["h"]] = -1.0
    Br[zh, 1] = 1.0
    A[zv, ix["u"]], A[zv, ix["w"]] = -ca, -sa
    Br[zv, 2] = 1.0
    C = np.zeros((5, N))
    Dv = np.zeros((5, 5))
    Dr = np.zeros((5, 3))
    # elevator
    C[0, ix["theta"]] = -g.pitch_sign * g.pitch_kp
    C[0, ix["q"]] = -g.pitch_sign * g.pitch_kd
    Dv[0, 4] = g.pitch_sign * g.pitch_kp
    # throttle
    C[1, ix["u"]], C[1, ix["w"]] = -g.speed_sign * g.speed_kp * ca, -g.speed_sign * g.speed_kp * sa
    C[1, zv] = g.speed_sign * g.speed_ki
    Dr[1, 2] = g.speed_sign * g.speed_kp
    # aileron
    C[2, ix["phi"]] = -g.roll_sign * g.roll_kp
    C[2, ix["p"]] = -g.roll_sign * g.roll_kd
    C[2, zphi] = g.roll_sign * g.roll_ki
    Dr[2, 0] = g.roll_sign * g.roll_kp
    # rudder: -s kr (r - x_w)
    C[3, ix["r"]] = -g.yaw_sign * g.yaw_kr
    C[3, xw] = g.yaw_sign * g.yaw_kr
    # theta command
    C[4, ix["h"]] = -g.alt_kp
    C[4, zh] = g.alt_ki
    Dr[4, 1] = g.alt_kp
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
        sys = ct.ss(A, Br[:, [j]], Cout[[j]], 0)
        T = duration or (10.0 if name == "bank" else 60.0)
        t = np.linspace(0, T, 3000)
        resp = ct.step_response(sys, t)
        y = np.squeeze(resp.outputs)
        info = ct.step_info(y, t, SettlingTimeThreshold=0.02)
        out[name] = StepMetrics(float(info["RiseTime"]), float(info["SettlingTime"]), float(info["Overshoot"]))
    return out


def _dutch_roll_gain(lm: LinearModel, washout: float) -> float:
    """Smallest yaw damper gain giving DUTCH_ROLL_ZETA on the lateral axis (v, p, r, phi
    plus the washout state, the roll loop open, as in the classical design); the best
    one if none reaches it."""
    A, B = lm.sub(LATERAL[:4], ("rudder",))
    dr = lateral_modes(lm).get("dutch_roll")
    if dr is None:
        return 0.0
    sign = math.copysign(1.0, lm.b("r", "rudder"))
    best, best_z = 0.0, -math.inf
    for kr in np.geomspace(0.01, 10.0, 80):
        # x = (v, p, r, phi, x_w); rudder = -sign kr (r - x_w); x_w' = (r - x_w) / washout
        Acl = np.zeros((5, 5))
        Acl[:4, :4] = A
        Acl[:4, 2] -= sign * kr * B[:, 0]
        Acl[:4, 4] += sign * kr * B[:, 0]
        Acl[4, 2], Acl[4, 4] = 1.0 / washout, -1.0 / washout
        poles = np.linalg.eigvals(Acl)
        if np.any(poles.real > 1e-6):
            continue
        cand = [p for p in poles if p.imag > 1e-9]
        if not cand:
            return float(kr)  # Dutch roll split into two real (dead-beat) roots
        p = min(cand, key=lambda p: abs(abs(p) - dr.wn))
        z = -p.real / abs(p)
        if z >= DUTCH_ROLL_ZETA:
            return float(kr)
        if z > best_z:
            best, best_z = float(kr), z
    return best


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
    if has_rudder:
        kr = _dutch_roll_gain(lm, washout)
        g = _replace(g, yaw_kr=kr)
    else:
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
        if "rudder" in bad:
            kr *= 0.85
        g = _gains(lm, spec, w_phi, w_theta, w_out, kr, washout)
        margins = loop_margins(lm, g)
    cl = closed_loop_poles(lm, g)
    return DesignReport(
        gains=g, modes=modes,
        closed_loop_modes={"max_real_part": float(cl.real.max())},
        margins=margins, steps=step_metrics(lm, g), iterations=it, notes=notes,
    )


class Autopilot:
    """The designed loops, run at a fixed rate on the nonlinear aircraft, with the
    limits the linear design leaves out: bank and pitch commands, surface travel and
    throttle range, and integrators that stop while their output is saturated.

    :meth:`step` runs 120 times per simulated second next to a JSBSim step of ~5 us, so
    it takes plain floats and reads the gains from local variables (unpacked once per
    call from :attr:`g`); assigning a new :attr:`g` takes effect at the next step."""

    def __init__(self, gains: AutopilotGains, dt: float = 1.0 / RATE_HZ) -> None:
        self.g = gains
        self.dt = dt
        self.reset()

    def reset(self) -> None:
        self.z_phi = 0.0
        self.z_h = 0.0
        self.z_v = 0.0
        self.x_w = 0.0

    def step(
        self, phi: float, theta: float, p: float, q: float, r: float, h: float, vt: float,
        phi_c: float, h_c: float, v_c: float,
    ) -> tuple[float, float, float, float]:
        """Commands (elevator, throttle, aileron, rudder) from the attitude (rad), body
        rates (rad/s), height (m) and true airspeed (m/s), for the bank, height and
        airspeed commands; in JSBSim's normalised units for ``fcs/elevator-cmd-norm``
        (on top of the pitch trim the trim left in ``fcs/pitch-trim-cmd-norm``),
        ``fcs/throttle-cmd-norm``, ``fcs/aileron-cmd-norm`` and ``fcs/rudder-cmd-norm``
        (absolute)."""
        g, dt = self.g, self.dt
        lim = g.bank_limit
        phi_c = -lim if phi_c < -lim else (lim if phi_c > lim else phi_c)
        # roll (PI on bank, damping by roll rate); integrate only while unsaturated
        e_phi = phi_c - phi
        aileron = g.aileron_trim + g.roll_sign * (g.roll_kp * e_phi + g.roll_ki * self.z_phi - g.roll_kd * p)
        if -1.0 < aileron < 1.0:
            if -ROLL_INTEGRATOR_BAND < e_phi < ROLL_INTEGRATOR_BAND:
                self.z_phi += e_phi * dt
        else:
            aileron = 1.0 if aileron > 0.0 else -1.0
        # yaw damper (washout: x_w follows r with time constant yaw_washout)
        rudder = g.rudder_trim
        if g.yaw_kr:
            self.x_w += (r - self.x_w) * dt / g.yaw_washout
            rudder -= g.yaw_sign * g.yaw_kr * (r - self.x_w)
            rudder = -1.0 if rudder < -1.0 else (1.0 if rudder > 1.0 else rudder)
        # altitude -> pitch command, limited about the trim attitude; the integrator
        # stops while the limit holds unless the error would pull it back
        e_h = h_c - h
        th = g.alt_kp * e_h + g.alt_ki * self.z_h
        tl = g.theta_limit
        if -tl <= th <= tl:
            self.z_h += e_h * dt
        else:
            th = tl if th > 0.0 else -tl
            if (th > 0.0) != (e_h > 0.0):
                self.z_h += e_h * dt
        # pitch, with the pitch rate of a level turn fed forward (not damped away)
        sphi, cphi = math.sin(phi), math.cos(phi)
        q_turn = G0 / (vt if vt > 1.0 else 1.0) * sphi * sphi / (cphi if cphi > 0.3 else 0.3)
        elevator = g.pitch_sign * (g.pitch_kp * (g.theta_trim + th - theta) - g.pitch_kd * (q - q_turn))
        lo, hi = -1.0 - g.elevator_trim, 1.0 - g.elevator_trim
        elevator = lo if elevator < lo else (hi if elevator > hi else elevator)
        # airspeed by throttle
        e_v = v_c - vt
        throttle = g.throttle_trim + g.speed_sign * (g.speed_kp * e_v + g.speed_ki * self.z_v)
        if 0.0 <= throttle <= 1.0:
            self.z_v += e_v * dt
        else:
            throttle = 1.0 if throttle > 1.0 else 0.0
            if (throttle > 0.5) != (g.speed_sign * e_v > 0.0):
                self.z_v += e_v * dt
        return elevator, throttle, aileron, rudder
