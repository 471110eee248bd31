"""L1 nonlinear path-following guidance for waypoint sequences, with a waypoint manager and
a loiter (orbit) about the last waypoint.

The law is ArduPlane's ``AP_L1_Control`` (B. Jones and P. Riseborough, 2013), itself the
L1 logic of Park, Deyst & How, "A new nonlinear guidance logic for trajectory tracking"
(AIAA GNC 2004), written for a tuning in period and damping:

    L1 = damping * period * V / pi,   K = 4 damping^2,   a = K V^2 / L1 * sin(eta),

where eta is the angle from the velocity to the line of sight to the L1 reference point.
Linearised about the track this is a second-order cross-track loop of natural period
``period`` and damping ratio ``damping``. Bank follows from a coordinated turn,
bank = atan(a / g), and the demand is limited by ``lateral_accel_limit`` and ``bank_limit``.

Conventions (DESIGN.md): local frame x east, y north, metres; angles in rad counter-
clockwise. A positive lateral acceleration (and bank) turns the velocity to the left
(counter-clockwise); the aircraft roll angle of the usual right-wing-down-positive
convention is ``-bank``. Cross-track error is positive left of the track (or outside the
loiter circle).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from flight.angles import wrap_to_pi

STANDARD_GRAVITY = 9.80665
_SIN_CAPTURE = math.sqrt(0.5)  # ArduPlane's 45 deg track-capture limit on sin(eta1)
_INDECISION = 0.9 * math.pi  # |eta| beyond which the turn direction is kept (ArduPlane)
_MIN_SPEED = 0.1  # m/s: below this the velocity direction is meaningless (ArduPlane)
_SAME_POINT = 1e-9  # m: consecutive waypoints closer than this are one waypoint


@dataclass(frozen=True)
class L1Params:
    """Tuning of :class:`L1Guidance` (defaults: ArduPlane's NAVL1_PERIOD, NAVL1_DAMPING,
    ROLL_LIMIT_DEG and WP_LOITER_RAD).

    ``period`` (s) and ``damping`` set the L1 distance; ``bank_limit`` (rad, or None) and
    ``lateral_accel_limit`` (m/s^2, or None) bound the demand; ``acceptance_radius`` (m)
    is the waypoint radius of the switching rule; the vehicle orbits the last waypoint at
    ``loiter_radius`` (m), counter-clockwise if ``loiter_direction`` is +1, clockwise if -1.
    With a steady ``wind`` (m/s, east, north) and the vehicle's ``airspeed`` (m/s), the
    acceptance radius is a turn's radius over the ground: ``acceptance_radius`` (the one in
    still air) times (V_g / V)^2, V_g the largest ground speed over the courses the turn at
    that waypoint sweeps (:func:`turn_ground_speed`; D78).
    """

    period: float = 17.0
    damping: float = 0.75
    bank_limit: float | None = math.radians(45.0)
    lateral_accel_limit: float | None = None
    acceptance_radius: float = 0.0
    loiter_radius: float = 60.0
    loiter_direction: int = 1
    gravity: float = STANDARD_GRAVITY
    airspeed: float | None = None
    wind: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.wind != (0.0, 0.0):
            _positive("airspeed (with a wind)", self.airspeed, "m/s")
            w = math.hypot(*self.wind)
            if not (math.isfinite(w) and w < self.airspeed):
                raise ValueError(f"wind = {self.wind!r} ({w:.3g} m/s) is not allowed; allowed: "
                                 f"a wind slower than the airspeed {self.airspeed:g} m/s")
        _positive("period", self.period, "s")
        _positive("damping", self.damping, "(damping ratio)")
        _positive("loiter_radius", self.loiter_radius, "m")
        _positive("gravity", self.gravity, "m/s^2")
        if self.bank_limit is not None and not (
            math.isfinite(self.bank_limit) and 0.0 < self.bank_limit < 0.5 * math.pi
        ):
            raise ValueError(
                f"bank_limit = {self.bank_limit} is not allowed; allowed: None or an angle "
                "in (0, pi/2) rad"
            )
        if self.lateral_accel_limit is not None:
            _positive("lateral_accel_limit", self.lateral_accel_limit, "m/s^2")
        if not (math.isfinite(self.acceptance_radius) and self.acceptance_radius >= 0.0):
            raise ValueError(
                f"acceptance_radius = {self.acceptance_radius} is not allowed; allowed: a "
                "finite radius >= 0 m"
            )
        if self.loiter_direction not in (1, -1):
            raise ValueError(
                f"loiter_direction = {self.loiter_direction!r} is not allowed; allowed: "
                "1 (counter-clockwise) or -1 (clockwise)"
            )

    @property
    def gain(self) -> float:
        """K = 4 damping^2."""
        return 4.0 * self.damping * self.damping

    @property
    def accel_limit(self) -> float:
        """The tighter of ``lateral_accel_limit`` and g tan(``bank_limit``) (m/s^2)."""
        lim = math.inf if self.lateral_accel_limit is None else self.lateral_accel_limit
        if self.bank_limit is not None:
            lim = min(lim, self.gravity * math.tan(self.bank_limit))
        return lim

    def l1_distance(self, speed: float) -> float:
        """L1 = damping * period * speed / pi (m)."""
        return self.damping * self.period * speed / math.pi


def ground_speed(course: float, airspeed: float, wind: tuple[float, float]) -> float:
    """Ground speed (m/s) of a vehicle at ``airspeed`` whose ground track goes along
    ``course`` (rad) in the steady ``wind``: W.u + sqrt(V^2 - (W x u)^2)."""
    ux, uy = math.cos(course), math.sin(course)
    along, across = wind[0] * ux + wind[1] * uy, ux * wind[1] - uy * wind[0]
    return along + math.sqrt(max(airspeed * airspeed - across * across, 0.0))


def turn_ground_speed(course_in: float, course_out: float, airspeed: float,
                      wind: tuple[float, float]) -> float:
    """The largest ground speed over the courses a turn from ``course_in`` to
    ``course_out`` sweeps the shorter way round: V + W if the downwind course is among
    them, else that of the end nearer downwind (ground speed falls monotonically with the
    angle from downwind)."""
    w = math.hypot(*wind)
    if w == 0.0:
        return float(airspeed)
    downwind = math.atan2(wind[1], wind[0])
    turn = wrap_to_pi(course_out - course_in)
    off = wrap_to_pi(downwind - course_in)
    if (0.0 <= off <= turn) or (turn <= off <= 0.0):
        return airspeed + w
    return max(ground_speed(course_in, airspeed, wind), ground_speed(course_out, airspeed, wind))


def legs_from(here: np.ndarray, points: np.ndarray, params: L1Params, speed: float
              ) -> np.ndarray:
    """The legs a vehicle at ``here`` flies for a plan whose vertices are ``points``: the
    first leg starts where the vehicle is, replacing the plan's start when that is within
    the L1 distance (or the acceptance radius), else the plan's start is flown to first."""
    near = max(params.acceptance_radius, params.l1_distance(speed))
    if math.hypot(*(points[0] - here)) > near:
        return np.vstack([here, points])
    return np.vstack([here, points[1:]])


class GuidanceCommand(NamedTuple):
    """One guidance output.

    ``lateral_accel`` (m/s^2, + turns left) and ``bank`` = atan(lateral_accel / g) (rad)
    are limited; ``cross_track_error`` (m, + left of the track / outside the orbit);
    ``along_track`` (m from the active segment's start, 0 in loiter); ``active_segment`` i
    means the leg points[i] -> points[i+1], and equals the number of legs in loiter;
    ``mode`` is ``"track"``, ``"capture"`` (flying to the orbit) or ``"loiter"``;
    ``bearing_error`` is eta, the angle from the velocity to the line of sight to the L1
    point, in (-pi, pi] (the demand uses it clamped to +-pi/2; 0 in ``"loiter"``); ``distance_to_waypoint`` (m) to the
    active leg's end or to the orbit centre; ``saturated`` says whether a limit cut the
    demand.
    """

    lateral_accel: float
    bank: float
    cross_track_error: float
    along_track: float
    active_segment: int
    mode: str
    bearing_error: float
    l1_distance: float
    distance_to_waypoint: float
    saturated: bool


class L1Guidance:
    """L1 guidance along a waypoint path (ArduPlane ``AP_L1_Control`` + AUTO-mode waypoint
    logic) that, after the last waypoint, orbits it with ArduPlane's L1 loiter law.

    Waypoint switching: leg i (points[i] -> points[i+1]) is done when the vehicle is within
    ``acceptance_radius`` of points[i+1] or has crossed the line through points[i+1]
    perpendicular to the leg (ArduPlane's "passed the finish line"). Several short legs
    can be done in one call. ``command`` depends only on its arguments and on the path
    progress (and, for ArduPlane's turn-direction hysteresis, the previous eta); it has no
    clock, so any vehicle model can call it at its own rate.
    """

    def __init__(self, params: L1Params | None = None) -> None:
        self.params = params if params is not None else L1Params()
        prm = self.params
        # per-call constants, hoisted: command() runs at the vehicle's rate (50 Hz per UAV)
        self._gain = prm.gain
        self._l1_per_speed = prm.damping * prm.period / math.pi
        self._limit = prm.accel_limit
        self._gravity = prm.gravity
        # (ax, ay, bx, by, ux, uy, length, acceptance radius at its end)
        self._legs: list[tuple[float, float, float, float, float, float, float, float]] = []
        self._points = np.zeros((0, 2))
        self._leg = 0
        self._last_eta = 0.0

    @property
    def points(self) -> np.ndarray:
        """The waypoints being flown (consecutive duplicates removed)."""
        return self._points

    @property
    def active_segment(self) -> int:
        """Index of the active leg (== number of legs once loitering)."""
        return self._leg

    @property
    def loitering(self) -> bool:
        """True once the last waypoint has been reached."""
        return bool(self._points.shape[0]) and self._leg >= len(self._legs)

    def set_path(self, points: np.ndarray) -> None:
        """Fly ``points`` (k, 2), k >= 1, from the first leg; replaces any previous path."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 1:
            raise ValueError(f"guidance path must have shape (k, 2) with k >= 1; got {pts.shape}")
        if not np.all(np.isfinite(pts)):
            raise ValueError("guidance path points must be finite numbers (m)")
        keep = [0]
        for i in range(1, pts.shape[0]):
            if math.hypot(*(pts[i] - pts[keep[-1]])) > _SAME_POINT:
                keep.append(i)
        pts = pts[keep]
        pts.setflags(write=False)
        prm = self.params
        legs = []
        for (ax, ay), (bx, by) in zip(pts[:-1].tolist(), pts[1:].tolist(), strict=True):
            length = math.hypot(bx - ax, by - ay)
            legs.append((ax, ay, bx, by, (bx - ax) / length, (by - ay) / length, length,
                         prm.acceptance_radius))
        if prm.wind != (0.0, 0.0) and prm.acceptance_radius > 0.0:
            # the turn at the end of leg i is onto leg i + 1 (after the last: along it)
            courses = [math.atan2(leg[5], leg[4]) for leg in legs]
            for i, c in enumerate(courses):
                nxt = courses[i + 1] if i + 1 < len(courses) else c
                vg = turn_ground_speed(c, nxt, prm.airspeed, prm.wind)
                legs[i] = (*legs[i][:7], prm.acceptance_radius * (vg / prm.airspeed) ** 2)
        self._points = pts
        self._legs = legs
        self._leg = 0
        self._last_eta = 0.0

    def command(self, position: np.ndarray, velocity: np.ndarray) -> GuidanceCommand:
        """Guidance demand for a vehicle at ``position`` (m) with ground ``velocity`` (m/s)."""
        if self._points.shape[0] == 0:
            raise RuntimeError("L1Guidance has no path: call set_path() first")
        px, py = float(position[0]), float(position[1])
        vx, vy = float(velocity[0]), float(velocity[1])
        self._advance_waypoints(px, py)
        loitering = self._leg >= len(self._legs)
        speed = math.hypot(vx, vy)
        if not speed >= _MIN_SPEED:
            # no usable course: pretend to fly along the leg (or east while loitering)
            ux, uy = self._legs[self._leg][4:6] if not loitering else (1.0, 0.0)
            speed, vx, vy = _MIN_SPEED, _MIN_SPEED * ux, _MIN_SPEED * uy
        l1 = self._l1_per_speed * speed  # L1 = damping * period * V / pi
        if loitering:
            cx, cy = (float(v) for v in self._points[-1])
            accel, xtrack, eta, mode = _loiter_demand(
                px, py, vx, vy, cx, cy, speed, l1, self.params
            )
            along, to_wp, leg = 0.0, math.hypot(px - cx, py - cy), len(self._legs)
        else:
            ax, ay, bx, by, ux, uy, _length, _accept = self._legs[self._leg]
            eta, xtrack, along = _track_eta(px, py, vx, vy, ax, ay, ux, uy, l1)
            eta = self._decide(eta)
            accel = self._gain * speed * speed / l1 * math.sin(_clamp_quarter(eta))
            mode, to_wp, leg = "track", math.hypot(bx - px, by - py), self._leg
        limit = self._limit
        saturated = abs(accel) > limit
        if saturated:
            accel = math.copysign(limit, accel)
        # positional (NamedTuple order): keywords cost ~1 us per call at 50 Hz x agents
        return GuidanceCommand(
            accel, math.atan(accel / self._gravity), xtrack, along, leg, mode, eta, l1,
            to_wp, saturated,
        )

    def waypoint_reached(self, position: np.ndarray) -> bool:
        """Whether a vehicle at ``position`` has completed the active leg (the switching
        rule above); a query only: the next :meth:`command` does the switch."""
        if self._leg >= len(self._legs):
            return False
        return self._leg_done(float(position[0]), float(position[1]))

    def _leg_done(self, px: float, py: float) -> bool:
        ax, ay, bx, by, ux, uy, length, accept = self._legs[self._leg]
        if (px - ax) * ux + (py - ay) * uy >= length:  # past the finish line
            return True
        return math.hypot(bx - px, by - py) <= accept

    def _advance_waypoints(self, px: float, py: float) -> None:
        while self._leg < len(self._legs) and self._leg_done(px, py):
            self._leg += 1
            self._last_eta = 0.0

    def _decide(self, eta: float) -> float:
        # ArduPlane's _prevent_indecision: with the L1 point nearly behind, a small change
        # flips the turn direction every update; keep turning the way we already turn
        if abs(eta) > _INDECISION and abs(self._last_eta) > _INDECISION and eta * self._last_eta < 0:
            eta = self._last_eta
        self._last_eta = eta
        return eta


def _track_eta(
    px: float, py: float, vx: float, vy: float,
    ax: float, ay: float, ux: float, uy: float, l1: float,
) -> tuple[float, float, float]:
    """(eta, cross-track error, along-track distance) for the leg from (ax, ay) along the
    unit vector (ux, uy); eta in (-pi, pi], to be clamped to +-pi/2 for the demand."""
    rx, ry = px - ax, py - ay
    xtrack = ux * ry - uy * rx
    along = ux * rx + uy * ry
    dist_a = math.hypot(rx, ry)
    if dist_a > l1 and along < -_SIN_CAPTURE * dist_a:
        # more than L1 behind the leg's start (outside its +-135 deg front arc): fly to it
        eta = math.atan2(vx * -ry - vy * -rx, vx * -rx + vy * -ry)
    else:
        eta2 = math.atan2(vx * uy - vy * ux, vx * ux + vy * uy)  # velocity -> track
        eta1 = -math.asin(max(-_SIN_CAPTURE, min(_SIN_CAPTURE, xtrack / l1)))
        # wrapped, unlike ArduPlane, so that |eta2| near pi turns the shorter way
        eta = wrap_to_pi(eta1 + eta2)
    return eta, xtrack, along


def _loiter_demand(
    px: float, py: float, vx: float, vy: float, cx: float, cy: float,
    speed: float, l1: float, prm: L1Params,
) -> tuple[float, float, float, str]:
    """ArduPlane's L1 loiter: (lateral accel, radial error, eta, mode). Outside the circle
    it uses the milder of an L1 capture towards the centre and the circle law; the circle
    law is a PD on the radial error plus the centripetal feed-forward v_t^2 / r."""
    radius, direction = prm.loiter_radius, prm.loiter_direction
    rx, ry = px - cx, py - cy
    rho = math.hypot(rx, ry)
    if rho > _SAME_POINT:
        ux, uy = rx / rho, ry / rho
    else:  # on the centre: any radial direction works, take the velocity's
        ux, uy = vx / speed, vy / speed
    v_radial = vx * ux + vy * uy
    v_tangent = ux * vy - uy * vx  # + when circling counter-clockwise
    eta_cap = math.atan2(v_tangent, -v_radial)  # velocity -> line of sight to the centre
    a_capture = prm.gain * speed * speed / l1 * math.sin(_clamp_quarter(eta_cap))
    error = rho - radius
    omega = 2.0 * math.pi / prm.period
    a_pd = omega * omega * error + 2.0 * prm.damping * omega * v_radial
    along_dir = v_tangent * direction
    if v_radial > 0.0 and along_dir < 0.0:
        # leaving the circle the wrong way round: never steer away from the centre
        a_pd = max(a_pd, 0.0)
    a_centripetal = along_dir * along_dir / max(0.5 * radius, radius + error)
    a_circle = direction * (a_pd + a_centripetal)
    if error > 0.0 and direction * a_capture < direction * a_circle:
        return a_capture, error, eta_cap, "capture"
    return a_circle, error, 0.0, "loiter"


def _clamp_quarter(eta: float) -> float:
    # ArduPlane limits eta to +-90 deg: beyond it sin(eta) would weaken the turn
    return max(-0.5 * math.pi, min(0.5 * math.pi, eta))


def _positive(name: str, value: float, unit: str) -> None:
    try:
        ok = math.isfinite(float(value)) and float(value) > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} = {value!r} is not allowed; allowed: a finite number > 0 {unit}")
