"""A JSBSim aircraft as a :class:`ssm.vehicle.Vehicle`: trimmed at the scenario's speed and
altitude, flown at 120 Hz by the designed autopilot (:mod:`aircraft.autopilot`) and at
60 Hz by the L1 guidance of :mod:`flight.guidance` (:data:`GUIDANCE_HZ`).

Frames: JSBSim integrates on the WGS-84 ellipsoid; the arena's local frame (x east,
y north, origin at the south-west corner) is placed on it by a
:class:`flight.geo.GeoReference` (the project's one geodetic conversion). The reported
state uses its exact transform; the guidance inside the 120 Hz loop uses the tangent
plane of that transform at the origin (its Jacobian, computed once), which differs from
the exact one by < 0.2 m within 1 km and costs two multiplications instead of a
pymap3d call per step. Course is counter-clockwise from east (ssm.vehicle); JSBSim's
compass heading psi is clockwise from north: course = 90 deg - psi for the nose, and the
reported course is that of the ground velocity.

Faults raise :class:`ssm.vehicle.VehicleFault` from ``advance``: ``"nan_state"``,
``"ground_contact"`` (below :data:`MIN_AGL`), ``"stall"`` (angle of attack above the
model's stall angle, JSBSim's ``aero/alpha-max-rad``), ``"bank_limit"`` (bank more than
:data:`BANK_MARGIN` beyond the spec's limit), ``"load_factor"`` (beyond the spec's
structural ``limit_load_factor``, gusts included), ``"loss_of_control"`` (pitch beyond +-60 deg). A condition that cannot be
trimmed raises :class:`aircraft.trim.TrimError` (also a VehicleFault, kind
``"trim_failed"``) from the constructor or ``reset``.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import numpy as np

from aircraft.autopilot import Autopilot, DesignReport, design_autopilot
from aircraft.linearize import linearize
from aircraft.models import FT, get_spec, load_fdm
from aircraft.schedule import GainSchedule, schedule_speeds
from aircraft.trim import (
    DEFAULT_LATITUDE,
    DEFAULT_LONGITUDE,
    start_in_wind,
    trim_fdm,
    trim_model,
)
from flight.geo import GeoReference
from flight.guidance import L1Guidance, L1Params, legs_from
from ssm.vehicle import VehicleFault, VehicleState, WaypointPath

MIN_AGL = 2.0  # m: lower than this the aircraft has hit the ground (flat arena)
#: The L1 guidance's update rate (Hz) at least: ArduPlane runs its navigation controller in
#: the 50 Hz main loop, the autopilot's inner loops run at the JSBSim rate. At 120 Hz the
#: guidance runs every second step (60 Hz), its bank command held in between; every step
#: it was 38 % of the loop's cost (docs/performance.md).
GUIDANCE_HZ = 50.0
#: The strongest steady wind, as a fraction of the airspeed, the aircraft is flown in: the
#: upwind ground speed is then 0.4 V and the downwind turn (1 + 0.6)^2 = 2.6 times as wide
#: over the ground as in still air. Tested from every direction with moderate turbulence
#: (tests/aircraft/test_wind.py); a stronger wind is refused before anything runs.
MAX_WIND_FRACTION = 0.6


def wind_problem(speed: float, wind: tuple[float, float]) -> str | None:
    """Why ``wind`` (m/s, east, north) is too strong for an aircraft flying ``speed``
    (m/s), as the tail of a one-line error; None if it is not."""
    w = math.hypot(*wind)
    if w <= MAX_WIND_FRACTION * speed:
        return None
    return (f"({w:.3g} m/s) is too strong for an airspeed of {speed:g} m/s; allowed: at most "
            f"{MAX_WIND_FRACTION:g} of the airspeed, {MAX_WIND_FRACTION * speed:.3g} m/s (the "
            "upwind ground speed 0.4 V, the downwind turn 2.6 times as wide)")


def guidance_params(spec, speed: float, l1_damping: float = 0.75,
                    wind: tuple[float, float] = (0.0, 0.0)) -> L1Params:
    """The aircraft's default L1 guidance at ``speed``: L1 distance 2 r_min (period
    pi 2 r_min / (zeta V)), acceptance radius r_min, loiter radius 2 r_min, bank limit the
    spec's, r_min the level turn at the bank limit. In a steady ``wind`` the acceptance
    radius is each turn's radius over the ground (:class:`flight.guidance.L1Params`). A
    Dubins model of the aircraft (``ssm fly --vehicle dubins``) flies the same guidance."""
    r_min = spec.turn_radius(speed)
    return L1Params(period=math.pi * 2.0 * r_min / (l1_damping * speed), damping=l1_damping,
                    bank_limit=spec.bank_limit, acceptance_radius=r_min,
                    loiter_radius=2.0 * r_min, airspeed=speed, wind=tuple(wind))


BANK_MARGIN = math.radians(20.0)  # transient bank overshoot tolerated beyond the limit
PITCH_LIMIT = math.radians(60.0)


@lru_cache(maxsize=32)
def designed_autopilot(model: str, speed: float, altitude: float) -> DesignReport:
    """The autopilot design for ``model`` trimmed at ``speed`` (m/s) and ``altitude`` (m),
    computed once per process and condition: several aircraft of one scenario share it."""
    fdm, trim = trim_model(model, speed, altitude)
    return design_autopilot(linearize(fdm, trim), get_spec(model))


def schedule_range(spec, speed: float) -> tuple[float, float]:
    """The airspeeds (m/s) an aircraft trimmed at ``speed`` has gains for: its cruise
    range, widened to take in the trim speed."""
    return min(spec.cruise_speed_min, speed), max(spec.cruise_speed_max, speed)


@lru_cache(maxsize=16)
def scheduled_autopilot(model: str, speed: float, altitude: float) -> GainSchedule:
    """The autopilot designed at :func:`aircraft.schedule.schedule_speeds` of the cruise
    range and at ``speed`` (m/s), at ``altitude`` (m), as one :class:`GainSchedule`; once per
    process and condition (about 0.5 s of CPU per design point)."""
    low, high = schedule_range(get_spec(model), speed)
    speeds = schedule_speeds(low, high, speed)
    return GainSchedule(speeds, tuple(designed_autopilot(model, v, altitude).gains
                                      for v in speeds))


# MIL-F-8785C categories: probability-of-exceedance index of JSBSim's Milspec model and the
# wind speed at 20 ft (kt) that sets the low-altitude intensity.
TURBULENCE = {"none": (0, 0.0), "light": (2, 15.0), "moderate": (3, 30.0), "severe": (5, 45.0)}


class JSBSimVehicle:
    """One JSBSim aircraft (its own ``FGFDMExec``) flying waypoint paths.

    ``model``: a name of :func:`aircraft.models.available_models`; ``speed``: true
    airspeed (m/s) it is trimmed at and holds; ``altitude``: height above the (flat,
    sea-level) arena (m). ``geo``: where the local frame sits (default 47 N, 8 E).
    ``wind``: steady wind (m/s, towards east, north); ``turbulence``: none, light, moderate
    or severe -- JSBSim's MIL-F-8785C Dryden model (``atmosphere/turb-type`` 3) switched on
    after the trim, with the probability of exceedance and the wind at 20 ft of those
    categories, its random generator seeded by ``seed``. Guidance defaults: L1 distance
    twice the minimum turning radius V^2 / (g tan bank_limit) at the spec's bank limit,
    loiter radius the same, acceptance radius r_min (as the Dubins vehicle: the turn onto
    the next leg starts about one radius before the corner instead of past it).
    ``record`` keeps one row per 120 Hz step in :attr:`log` for tests and plots.
    ``turn_radius``: the turn its planners plan at (default the level-turn formula's).
    """

    @property
    def label(self) -> str:
        """What a mission summary calls it: ``jsbsim:MODEL``."""
        return f"jsbsim:{self.model}"

    def __init__(
        self,
        model: str,
        speed: float,
        altitude: float = 100.0,
        *,
        rate_hz: float = 120.0,
        geo: GeoReference | None = None,
        wind: tuple[float, float] = (0.0, 0.0),
        turbulence: str = "none",
        seed: int = 0,
        l1_period: float | None = None,
        l1_damping: float = 0.75,
        loiter_radius: float | None = None,
        acceptance_radius: float | None = None,
        record: bool = False,
        turn_radius: float | None = None,
    ) -> None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz = {rate_hz!r} is not allowed; allowed: a rate > 0 Hz")
        self.model = model
        self.speed = float(speed)
        self.altitude = float(altitude)
        self.rate_hz = float(rate_hz)
        self.fdm, self.spec = load_fdm(model, 1.0 / self.rate_hz)
        self.geo = geo or GeoReference(DEFAULT_LATITUDE, DEFAULT_LONGITUDE, 0.0)
        self.wind = (float(wind[0]), float(wind[1]))
        problem = wind_problem(self.speed, self.wind)
        if problem:
            raise ValueError(f"wind = {list(self.wind)} {problem}")
        if turbulence not in TURBULENCE:
            raise ValueError(f"turbulence = {turbulence!r} is not allowed; allowed: "
                             + ", ".join(repr(t) for t in TURBULENCE))
        self.turbulence = turbulence
        self.seed = int(seed)
        # fail fast on an untrimmable condition, before the (slower) design
        self._trim(0.0, 0.0, 0.0)
        self.design = designed_autopilot(model, self.speed, self.altitude)
        self.autopilot = Autopilot(self.design.gains, 1.0 / self.rate_hz)
        self.guidance_every = max(1, int(self.rate_hz / GUIDANCE_HZ + 1e-9))
        self.min_turn_radius = self.spec.turn_radius(self.speed)  # level turn at the limit
        # what its planners plan at (D63): the measured steady turn where the composition
        # root gives it (aircraft.turning), else the level-turn formula
        self.turn_radius = self.min_turn_radius if turn_radius is None else float(turn_radius)
        default = guidance_params(self.spec, self.speed, l1_damping, self.wind)
        self.params = replace(
            default,
            period=default.period if l1_period is None else l1_period,
            acceptance_radius=(default.acceptance_radius if acceptance_radius is None
                               else acceptance_radius),
            loiter_radius=default.loiter_radius if loiter_radius is None else loiter_radius,
        )
        self.guidance = L1Guidance(self.params)
        self._path_guidance = None  # the path guidance while hold() flies another
        self.altitude_command = self.altitude
        self._speed_command = self.speed
        self.record = record
        self.log: list[tuple[float, ...]] = []
        self._bind_nodes()
        self.reset(0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ setup

    def _trim(self, x: float, y: float, heading: float) -> None:
        """Trim at (x, y) flying the course ``heading`` over the ground, in the steady wind:
        trimmed in still air, nose crabbed into the crosswind by asin(w_perp / V), then
        moved into the wind with the air-relative state kept (no gust at t = 0)."""
        lat, lon, _ = self.geo.to_geodetic(x, y, 0.0)
        we, wn = self.wind
        w_perp = -we * math.sin(heading) + wn * math.cos(heading)
        nose = heading - math.asin(max(-1.0, min(1.0, w_perp / self.speed)))
        psi = (90.0 - math.degrees(nose)) % 360.0
        self.trim = trim_fdm(self.fdm, self.spec, self.speed, self.altitude,
                             psi_deg=psi, latitude=lat, longitude=lon)
        if we or wn:
            start_in_wind(self.fdm, self.wind)

    def _set_atmosphere(self) -> None:
        """Turbulence about the steady wind the trim started in (:meth:`_trim`)."""
        severity, w20_kt = TURBULENCE[self.turbulence]
        # JSBSim's generator is a linear congruential one, whose seeds 0 and 1 give the
        # same stream (agents 0 and 1 of a seed-0 scenario met the same turbulence)
        self.fdm["simulation/randomseed"] = self.seed + 1
        self.fdm["atmosphere/turb-type"] = 3 if severity else 0
        self.fdm["atmosphere/turbulence/milspec/severity"] = severity
        self.fdm["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = (
            w20_kt * 0.514444 / FT)

    def _bind_nodes(self) -> None:
        pm = self.fdm.get_property_manager()
        names = {
            "lat": "position/lat-geod-rad", "lon": "position/long-gc-rad",
            "h": "position/h-agl-ft", "hdot": "velocities/h-dot-fps",
            "udot": "accelerations/udot-ft_sec2", "wdot": "accelerations/wdot-ft_sec2",
            "vdot": "accelerations/vdot-ft_sec2",
            "u": "velocities/u-fps", "v": "velocities/v-fps", "w": "velocities/w-fps",
            "ua": "velocities/u-aero-fps", "va": "velocities/v-aero-fps",
            "wa": "velocities/w-aero-fps",
            "ve": "velocities/v-east-fps", "vn": "velocities/v-north-fps",
            "vt": "velocities/vt-fps", "phi": "attitude/phi-rad", "theta": "attitude/theta-rad",
            "p": "velocities/p-rad_sec", "q": "velocities/q-rad_sec", "r": "velocities/r-rad_sec",
            "alpha": "aero/alpha-rad", "alpha_max": "aero/alpha-max-rad", "nz": "accelerations/Nz",
            "el": "fcs/elevator-cmd-norm", "thr": "fcs/throttle-cmd-norm",
            "ail": "fcs/aileron-cmd-norm", "rud": "fcs/rudder-cmd-norm",
        }
        self._n = {k: pm.get_node(v) for k, v in names.items()}

    def _tangent_plane(self) -> None:
        # local (x, y) of (lat, lon) near the origin: the Jacobian of the exact transform
        d = 1e-6
        lat0, lon0 = math.radians(self.geo.lat), math.radians(self.geo.lon)
        x0, y0, _ = self.geo.to_local(self.geo.lat, self.geo.lon)
        x1, y1, _ = self.geo.to_local(math.degrees(lat0 + d), self.geo.lon)
        x2, y2, _ = self.geo.to_local(self.geo.lat, math.degrees(lon0 + d))
        self._lat0, self._lon0 = lat0, lon0
        self._jac = ((x1 - x0) / d, (x2 - x0) / d, (y1 - y0) / d, (y2 - y0) / d)

    @property
    def speed_command(self) -> float:
        """The airspeed (m/s) the autopilot holds; the trim speed until set. Setting another
        one schedules the autopilot's gains (:mod:`aircraft.schedule`, designed at the
        first such command) between designs over the cruise range; the autopilot keeps any
        command within its protected speed band."""
        return self._speed_command

    @speed_command.setter
    def speed_command(self, value: float) -> None:
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"speed_command = {value!r} is not allowed; allowed: a finite "
                             "airspeed in m/s")
        if v != self.speed and self.autopilot.schedule is None:
            self.autopilot.use_schedule(scheduled_autopilot(self.model, self.speed,
                                                            self.altitude))
        self._speed_command = v

    # ------------------------------------------------------------------ Vehicle protocol

    @property
    def state(self) -> VehicleState:
        return self._state

    def reset(self, x: float, y: float, heading: float) -> VehicleState:
        """Trim at (x, y) on course ``heading`` at the vehicle's speed and altitude, time
        0, no path (it holds wings level and altitude until :meth:`follow`)."""
        for name, v in (("x", x), ("y", y), ("heading", heading)):
            if not math.isfinite(float(v)):
                raise ValueError(f"reset {name} = {v!r} is not allowed; allowed: a finite number")
        self._tangent_plane()
        self._trim(float(x), float(y), float(heading))
        self._set_atmosphere()
        self.autopilot.reset()
        self._has_path = False
        self._steps = 0
        self._time = 0.0
        self.log.clear()
        self.last_command = None
        self._phi_c = 0.0  # wings level until the guidance first runs on a path
        self._state = self._read_state(0.0)
        return self._state

    def follow(self, path: WaypointPath) -> None:
        """Fly ``path`` from now on, as :class:`flight.dubins_vehicle.DubinsVehicle` does:
        the first leg starts where the aircraft is; a plan start farther than the L1
        distance is flown to first. The airspeed stays the trimmed one."""
        st = self._state
        here = np.array([st.x, st.y])
        pts = path.points
        if self._path_guidance is not None:  # back from hold()
            self.guidance, self._path_guidance = self._path_guidance, None
        self.guidance.set_path(legs_from(here, pts, self.params, self.speed))
        self._has_path = True

    def hold(self, guidance) -> None:
        """Fly by ``guidance`` (an object with L1Guidance's ``command(position, velocity)``)
        instead of a path, e.g. a constant bank for :mod:`aircraft.turning`; the next
        :meth:`follow` goes back to the path guidance."""
        if self._path_guidance is None:
            self._path_guidance = self.guidance
        self.guidance = guidance
        self._has_path = True

    def advance(self, dt: float) -> VehicleState:
        """Fly for ``dt`` s (>= 0) in whole 120 Hz steps (the state is that of the last
        step at or before the new time, at most one step old) and return the state."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"advance dt = {dt!r} is not allowed; allowed: a finite time >= 0 s")
        t_end = self._time + dt
        target = math.floor(t_end * self.rate_hz + 1e-6)
        n = self._n
        run = self.fdm.run
        # bound getters and setters: the loop below runs 120 times per simulated second
        # and costs about as much as the JSBSim step itself, so every lookup counts
        get_lat, get_lon = n["lat"].get_double_value, n["lon"].get_double_value
        get_h, get_vt = n["h"].get_double_value, n["vt"].get_double_value
        get_hdot = n["hdot"].get_double_value
        get_udot, get_wdot = n["udot"].get_double_value, n["wdot"].get_double_value
        get_u, get_v, get_w = (n[k].get_double_value for k in ("u", "v", "w"))
        get_ua, get_va, get_wa = (n[k].get_double_value for k in ("ua", "va", "wa"))
        get_vd = n["vdot"].get_double_value
        get_ve, get_vn = n["ve"].get_double_value, n["vn"].get_double_value
        get_phi, get_theta = n["phi"].get_double_value, n["theta"].get_double_value
        get_p, get_q, get_r = (n[k].get_double_value for k in ("p", "q", "r"))
        get_alpha, get_nz = n["alpha"].get_double_value, n["nz"].get_double_value
        set_el, set_thr = n["el"].set_double_value, n["thr"].set_double_value
        set_ail, set_rud = n["ail"].set_double_value, n["rud"].set_double_value
        lat0, lon0 = self._lat0, self._lon0
        jxx, jxy, jyx, jyy = self._jac
        ap_step = self.autopilot.step
        command = self.guidance.command
        has_path, record = self._has_path, self.record
        h_c, v_c = self.altitude_command, self._speed_command
        alpha_max = n["alpha_max"].get_double_value()
        bank_fault = self.spec.bank_limit + BANK_MARGIN
        n_max = self.spec.limit_load_factor
        phi_c = self._phi_c if has_path else 0.0  # no path: wings level
        every = self.guidance_every
        steps = self._steps
        try:
            while steps < target:
                vt, h, phi = get_vt() * FT, get_h() * FT, get_phi()
                # on the absolute step count, so a mission flies the same whatever the
                # lengths of the advance() calls it is cut into
                if has_path and steps % every == 0:
                    dlat, dlon = get_lat() - lat0, get_lon() - lon0
                    px, py = jxx * dlat + jxy * dlon, jyx * dlat + jyy * dlon
                    cmd = command((px, py), (get_ve() * FT, get_vn() * FT))
                    # guidance bank + turns left; JSBSim's roll + is right wing down
                    phi_c = -cmd.bank
                    self.last_command = cmd
                theta = get_theta()
                p, q, r = get_p(), get_q(), get_r()
                u, v, w = get_u(), get_v(), get_w()
                # the inertial acceleration along the air velocity: JSBSim's udot, vdot,
                # wdot are body-frame derivatives, so the frame's rotation is added (without
                # it a turn in wind reads as +-0.6 g of false speed changes), and projected
                # on the air velocity itself (on a fixed axis, a turn's centripetal
                # acceleration leaks in with the angle of attack)
                ua, va, wa = get_ua(), get_va(), get_wa()
                vdot = ((get_udot() + q * w - r * v) * ua + (get_vd() + r * u - p * w) * va
                        + (get_wdot() + p * v - q * u) * wa) * FT / (vt / FT if vt > 1.0 else 1.0)
                el, thr, ail, rud = ap_step(phi, theta, p, q, r, h, get_hdot() * FT, vt, vdot,
                                            phi_c, h_c, v_c)
                set_el(el)
                set_thr(thr)
                set_ail(ail)
                set_rud(rud)
                if record:
                    self._record(steps, h, vt, phi, theta, phi_c, el, thr, ail, rud)
                run()
                steps += 1
                # faults, on the state before the step (cheapest first). NaN fails every
                # comparison, so it is tested positively
                if not (vt == vt and h == h and phi == phi):
                    self._steps = steps
                    self._fault("nan_state", "the JSBSim state became NaN")
                if h < MIN_AGL:
                    self._steps = steps
                    self._fault("ground_contact", f"height above ground {h:.1f} m < {MIN_AGL} m")
                alpha = get_alpha()
                if alpha > alpha_max:
                    self._steps = steps
                    self._fault(
                        "stall",
                        f"angle of attack {math.degrees(alpha):.1f} deg above the stall angle "
                        f"{math.degrees(alpha_max):.1f} deg at {vt:.1f} m/s",
                    )
                if abs(phi) > bank_fault:
                    self._steps = steps
                    self._fault(
                        "bank_limit",
                        f"bank {math.degrees(phi):.0f} deg beyond the "
                        f"{math.degrees(self.spec.bank_limit):.0f} deg limit "
                        f"(+{math.degrees(BANK_MARGIN):.0f} deg tolerated)",
                    )
                if abs(theta) > PITCH_LIMIT:
                    self._steps = steps
                    self._fault("loss_of_control", f"pitch {math.degrees(theta):.0f} deg")
                nz = get_nz()
                if abs(nz) > n_max:
                    self._steps = steps
                    self._fault("load_factor", f"load factor {nz:.2f} g beyond the structure's "
                                f"{n_max:g} g (limit_load_factor)")
        finally:
            self._steps = steps
            self._phi_c = phi_c
        self._time = t_end
        self._state = self._read_state(t_end)
        return self._state

    # ------------------------------------------------------------------ helpers

    def _record(self, steps: int, h: float, vt: float, phi: float, theta: float, phi_c: float,
                el: float, thr: float, ail: float, rud: float) -> None:
        n = self._n
        dlat = n["lat"].get_double_value() - self._lat0
        dlon = n["lon"].get_double_value() - self._lon0
        jxx, jxy, jyx, jyy = self._jac
        vx, vy = n["ve"].get_double_value() * FT, n["vn"].get_double_value() * FT
        cmd = self.last_command if self._has_path else None  # (None before its first run)
        xt = cmd.cross_track_error if cmd is not None else 0.0
        self.log.append((steps / self.rate_hz, jxx * dlat + jxy * dlon, jyx * dlat + jyy * dlon,
                         h, vt, phi, theta, phi_c, math.atan2(vy, vx), xt, el, thr, ail, rud))

    def _fault(self, kind: str, what: str) -> None:
        t = self._steps / self.rate_hz
        raise VehicleFault(kind, f"{self.model} at t = {t:.2f} s: {kind.replace('_', ' ')}: {what}",
                           t)

    def _read_state(self, t: float) -> VehicleState:
        n = self._n
        lat = math.degrees(n["lat"].get_double_value())
        lon = math.degrees(n["lon"].get_double_value())
        x, y, _ = self.geo.to_local(lat, lon)
        vx, vy = n["ve"].get_double_value() * FT, n["vn"].get_double_value() * FT
        return VehicleState(float(x), float(y), math.atan2(vy, vx), math.hypot(vx, vy), t)

    @property
    def height(self) -> float:
        """Height above the arena (m)."""
        return self._n["h"].get_double_value() * FT

    @property
    def height_m(self) -> float:
        """Height above the arena (m), under the name ``ssm serve`` reports (it flies at
        :attr:`altitude_command`, not at a served mission's altitudes)."""
        return self.height

    @property
    def airspeed(self) -> float:
        """True airspeed (m/s)."""
        return self._n["vt"].get_double_value() * FT

    @property
    def roll(self) -> float:
        """Bank angle (rad, + right wing down)."""
        return self._n["phi"].get_double_value()

    @property
    def load_factor(self) -> float:
        """Normal load factor (g; 1 in level flight)."""
        return abs(self._n["nz"].get_double_value())

    def log_array(self) -> np.ndarray:
        """:attr:`log` as an array, columns (t, x, y, h, vt, phi, theta, phi_c, course,
        cross_track, elevator, throttle, aileron, rudder)."""
        return np.array(self.log, dtype=float).reshape(-1, 14)
