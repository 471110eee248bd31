"""The Dubins vehicle of thesis section 4.5.3: constant speed, turn rate bounded by
speed / r_c (so no turn tighter than the minimum radius r_c), flown along the planned
waypoints by L1 guidance (:mod:`flight.guidance`). Implements :class:`ssm.vehicle.Vehicle`.

Wind: with a steady ``wind`` (m/s, towards east, north) the vehicle flies at ``speed``
through the air mass and the turn-rate bound holds in the air; the ground track is the
air-relative one carried by the wind, so it crabs on a crosswind leg and its turns stretch
downwind. Guidance sees the ground velocity (as an autopilot's GPS does) and the state
reports the ground course and ground speed.

Roll: by default the vehicle banks at once (the thesis's Dubins vehicle). With
``roll_time_constant`` (s) it banks like an aircraft: the bank follows the guidance's demand
as a first-order lag of that time constant, at most ``roll_rate_limit`` (rad/s), updated
at the guidance rate and held in between (the turn rate is g tan(bank) / V, bounded by
V / r_c as before), so turns start and end late as a real aircraft's do.

Time: guidance runs at a fixed rate (default 50 Hz) on the vehicle's own clock, and its
turn-rate demand is held until the next update (zero-order hold). Between updates the
motion is an exact circular arc, so ``advance(dt)`` ends exactly at ``t + dt`` for any dt,
and the time left until the next guidance update carries over to the next call: the track
does not depend on how a mission's time is cut into ``advance`` calls.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from flight.angles import wrap_to_pi
from flight.guidance import STANDARD_GRAVITY, GuidanceCommand, L1Guidance, L1Params, legs_from
from flight.track import FlownTrack, TrackRecorder
from ssm.vehicle import VehicleFault, VehicleState, WaypointPath

# Floors on the defaults, in guidance steps of flight (V / rate_hz): with L1 >= one step
# the sampled L1 loop stays monotone even when it turns to the line of sight within a step
# (r_c -> 0); an orbit needs a few steps per radius to be a circle rather than a polygon.
_L1_STEPS = 1.0
_LOITER_STEPS = 2.5


class DubinsVehicle:
    """Constant-``speed`` (m/s) vehicle with minimum turning radius ``turn_radius`` (m)
    flown by L1 guidance updated at ``rate_hz``.

    Guidance defaults (override any of them):

    * ``l1_period`` such that L1 = max(2 r_c, V / rate_hz): short enough to track turns of
      radius 2 r_c, and at least one guidance step of flight so that the sampled loop
      stays well behaved as r_c -> 0; ``l1_damping`` 0.75 (ArduPlane);
    * lateral acceleration limit V^2 / r_c (the turn-rate bound); ``bank_limit`` (rad)
      optional, and if it is the tighter bound the effective radius is V^2 / (g tan bank);
    * ``acceptance_radius`` = max(r_c, L1 / K), the radius the loop really turns at (at
      |eta| = 90 deg, a = K V^2 / L1): switching one turn radius before the corner is what
      keeps the r_c -> 0 limit on the kinematic vehicle's track; ``loiter_radius`` = max(2 r_c, 2.5 V / rate_hz), orbiting
      the last waypoint counter-clockwise (``loiter_direction`` +1) or clockwise (-1).

    ``record_track`` keeps the last ``track_capacity`` guidance-rate samples (default one
    hour at 50 Hz) for flyability reports; see :attr:`track`.
    """

    label = "dubins"  # what a mission summary calls it

    def __init__(
        self,
        speed: float,
        turn_radius: float,
        rate_hz: float = 50.0,
        *,
        l1_period: float | None = None,
        l1_damping: float = 0.75,
        bank_limit: float | None = None,
        acceptance_radius: float | None = None,
        loiter_radius: float | None = None,
        loiter_direction: int = 1,
        record_track: bool = False,
        track_capacity: int = 180_000,
        wind: tuple[float, float] = (0.0, 0.0),
        roll_time_constant: float | None = None,
        roll_rate_limit: float | None = None,
    ) -> None:
        _check_positive("vehicle speed", speed, "m/s")
        _check_positive("turn_radius", turn_radius, "m (the minimum turning radius r_c)")
        _check_positive("rate_hz", rate_hz, "Hz (guidance and integration rate)")
        self.speed = float(speed)
        self.turn_radius = float(turn_radius)
        wx, wy = (float(w) for w in wind)
        if not (math.isfinite(wx) and math.isfinite(wy)) or math.hypot(wx, wy) >= self.speed:
            raise ValueError(
                f"wind = {tuple(wind)!r} is not allowed; allowed: two finite numbers (m/s, "
                f"east, north) slower than the airspeed {self.speed:g} m/s"
            )
        self.wind = (wx, wy)
        for name, v in (("roll_time_constant", roll_time_constant),
                        ("roll_rate_limit", roll_rate_limit)):
            if v is not None:
                _check_positive(name, v, "s" if name == "roll_time_constant" else "rad/s")
        self.roll_time_constant = roll_time_constant
        self.roll_rate_limit = roll_rate_limit if roll_rate_limit is not None else math.inf
        self.rate_hz = float(rate_hz)
        self._step = 1.0 / self.rate_hz
        step_length = self.speed * self._step
        if l1_period is None:
            _check_positive("l1_damping", l1_damping, "(damping ratio)")
            l1 = max(2.0 * self.turn_radius, _L1_STEPS * step_length)
            l1_period = math.pi * l1 / (l1_damping * self.speed)
        self.params = L1Params(
            period=l1_period,
            damping=l1_damping,
            bank_limit=bank_limit,
            lateral_accel_limit=self.speed * self.speed / self.turn_radius,
            acceptance_radius=(
                # L1 / K with L1 = damping * period * V / pi and K = 4 damping^2
                max(self.turn_radius, l1_period * self.speed / (4.0 * math.pi * l1_damping))
                if acceptance_radius is None
                else acceptance_radius
            ),
            loiter_radius=(
                max(2.0 * self.turn_radius, _LOITER_STEPS * step_length)
                if loiter_radius is None
                else loiter_radius
            ),
            loiter_direction=loiter_direction,
            airspeed=self.speed,
            wind=self.wind,
        )
        self.guidance = L1Guidance(self.params)
        self._recorder = TrackRecorder(track_capacity) if record_track else None
        self._max_rate = self.speed / self.effective_turn_radius
        self.reset(0.0, 0.0, 0.0)

    # ------------------------------------------------------------------ Vehicle protocol

    @property
    def state(self) -> VehicleState:
        """Position, ground course and ground speed (the air heading without wind)."""
        wx, wy = self.wind
        if wx == 0.0 and wy == 0.0:
            return VehicleState(self._x, self._y, self._heading, self.speed, self._time)
        gx, gy = self._ground_velocity()
        return VehicleState(self._x, self._y, math.atan2(gy, gx), math.hypot(gx, gy), self._time)

    @property
    def air_heading(self) -> float:
        """Where the nose points (rad, CCW from east): the course through the air."""
        return self._heading

    def _ground_velocity(self) -> tuple[float, float]:
        v, h = self.speed, self._heading
        return v * math.cos(h) + self.wind[0], v * math.sin(h) + self.wind[1]

    def reset(self, x: float, y: float, heading: float) -> VehicleState:
        """Place the vehicle at (x, y) on course ``heading`` at time 0, with no path (it
        flies straight on until :meth:`follow`) and an empty track record."""
        for name, v in (("x", x), ("y", y), ("heading", heading)):
            if not math.isfinite(float(v)):
                raise ValueError(f"reset {name} = {v!r} is not allowed; allowed: a finite number")
        self._x, self._y = float(x), float(y)
        # ``heading`` is the ground course asked for: the nose points into the wind by the
        # crab angle that makes the ground track go that way
        self._heading = wrap_to_pi(float(heading) - self._crab(float(heading)))
        self._time = 0.0
        self._next_update = 0  # index of the next guidance update, at _next_update * step
        self._rate: float | None = None  # held turn rate (rad/s); None = recompute now
        self._turn_left = math.inf  # s of turning left in the current hold
        self._command: GuidanceCommand | None = None
        self._has_path = False
        self._bank = 0.0  # rad, + turns left (with roll dynamics)
        self._rolled_at = -1  # the guidance step the bank was last advanced in
        if self._recorder is not None:
            self._recorder.clear()
        return self.state

    def follow(self, path: WaypointPath) -> None:
        """Fly ``path`` from now on (replacing any previous one at once).

        The first leg starts where the vehicle is. If ``path.points[0]`` (where the plan
        was made from) is farther than the acceptance radius and the L1 distance, the
        vehicle first flies to it, as :class:`ssm.vehicle.KinematicVehicle` does; a nearer
        one is treated as the vehicle's own position (turning back to it would loop).
        The vehicle keeps its own constant speed; ``path.speed`` is not used.
        """
        here = np.array([self._x, self._y])
        # WaypointPath checks this itself; duck-typed paths (plan files, MAVLink missions)
        # reach here too, and a one-point "path" would silently become an orbit
        pts = np.asarray(path.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] < 2:
            raise ValueError(
                "a path needs at least two vertices (start and one waypoint) of (x, y) m; "
                f"got shape {pts.shape}"
            )
        if not np.all(np.isfinite(pts)):
            raise ValueError("path points must be finite numbers (m)")
        self.guidance.set_path(legs_from(here, pts, self.params, self.speed))
        self._has_path = True
        self._rate = None

    def advance(self, dt: float) -> VehicleState:
        """Fly for ``dt`` s (>= 0) and return the state at the new time."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"advance dt = {dt!r} is not allowed; allowed: a finite time >= 0 s")
        step = self._step
        eps = 1e-9 * step
        t_end = self._time + dt
        while t_end - self._time > eps:
            if self._time >= self._next_update * step - eps:
                self._next_update += 1
                self._rate = None
            if self._rate is None:
                self._update_command()
            tau = min(t_end, self._next_update * step) - self._time
            start = (self._x, self._y, self._heading, self._turn_left)
            end = self._propagate(start, tau)
            if self._has_path and self.guidance.waypoint_reached(end[:2]):
                # switch legs at the instant the waypoint is reached, not at the next update:
                # otherwise each waypoint costs up to one step of overshoot (V / rate_hz m)
                tau = self._first_arrival(start, tau)
                end = self._propagate(start, tau)
                self._rate = None
            self._x, self._y, self._heading, self._turn_left = end
            self._time += tau
        self._time = t_end
        if not (math.isfinite(self._x) and math.isfinite(self._y) and math.isfinite(self._heading)):
            raise VehicleFault(
                "nan_state",
                f"Dubins vehicle state became non-finite at t = {self._time:.3f} s "
                f"(x={self._x}, y={self._y}, heading={self._heading})",
                self._time,
            )
        return self.state

    def forecast(self, dt: float, steps: int) -> np.ndarray:
        """Where the vehicle will be after each of ``steps`` steps of ``dt`` s flying its
        current plan, (steps, 2): it is deterministic, so a twin flies it ahead. What an
        evader with knowledge and foresight of the pursuer knows (definition 5.1), and what
        its plan predicts it will sense (:class:`ssm.vehicle.Forecasting`)."""
        recorder, self._recorder = self._recorder, None  # the twin records nothing
        try:
            twin = copy.deepcopy(self)
        finally:
            self._recorder = recorder
        out = np.empty((int(steps), 2))
        for s in range(int(steps)):
            st = twin.advance(dt)
            out[s] = st.x, st.y
        return out

    # --------------------------------------------------------------------------- extras

    @property
    def effective_turn_radius(self) -> float:
        """The radius of the tightest turn flown: r_c, or larger if ``bank_limit`` binds."""
        return max(self.turn_radius, self.speed * self.speed / self.params.accel_limit)

    @property
    def roll(self) -> float:
        """Bank (rad, + right wing down) of a coordinated turn at the held turn rate."""
        if self.roll_time_constant is not None:
            return -self._bank
        rate = self._rate or 0.0
        return -math.atan(self.speed * rate / STANDARD_GRAVITY)

    @property
    def load_factor(self) -> float:
        """Load factor (g) of that coordinated turn, 1 / cos(bank)."""
        return 1.0 / math.cos(self.roll)

    @property
    def turn_rate_limit(self) -> float:
        """Largest turn rate (rad/s): speed / effective turn radius."""
        return self._max_rate

    @property
    def last_command(self) -> GuidanceCommand | None:
        """The guidance command held now (None before the first path)."""
        return self._command

    @property
    def track(self) -> FlownTrack | None:
        """The recorded track (None unless constructed with ``record_track=True``)."""
        return None if self._recorder is None else self._recorder.snapshot()

    # ------------------------------------------------------------------------ internals

    def _update_command(self) -> None:
        rate = 0.0
        turn_time = math.inf
        cmd = None
        if self._has_path:
            v = self.speed
            cmd = self.guidance.command((self._x, self._y), self._ground_velocity())
            rate = max(-self._max_rate, min(self._max_rate, cmd.lateral_accel / v))
            if self.roll_time_constant is not None:
                rate = self._rolled_rate(rate)
            if cmd.mode != "loiter" and rate != 0.0:
                # turn until the velocity points at the L1 reference point, then fly
                # straight: never rotate past it within one hold. Binds only when L1 is
                # within ~K steps of flight (r_c -> 0, or a user's short period).
                turn_time = abs(cmd.bearing_error / rate)
        self._rate = rate
        self._turn_left = turn_time
        self._command = cmd
        if self._recorder is not None:
            if cmd is None:
                extra = (0.0, 0.0, 0.0, -1.0)
            else:
                extra = (cmd.lateral_accel, cmd.bank, cmd.cross_track_error, cmd.active_segment)
            self._recorder.append((self._time, self._x, self._y, self._heading, rate, *extra))

    def _rolled_rate(self, demanded_rate: float) -> float:
        """The turn rate of the bank after one guidance step of first-order roll towards
        the bank of ``demanded_rate`` (module docstring, "Roll")."""
        v, g = self.speed, STANDARD_GRAVITY
        if self._rolled_at != self._next_update:  # once per step (a leg switch recomputes)
            self._rolled_at = self._next_update
            target = math.atan(v * demanded_rate / g)
            step = (target - self._bank) * -math.expm1(-self._step / self.roll_time_constant)
            limit = self.roll_rate_limit * self._step
            self._bank += max(-limit, min(limit, step))
        return max(-self._max_rate, min(self._max_rate, g * math.tan(self._bank) / v))

    def _propagate(
        self, start: tuple[float, float, float, float], tau: float
    ) -> tuple[float, float, float, float]:
        """(x, y, heading, turn time left) after ``tau`` s of the held demand: an exact arc at
        the held rate for up to the turn time left, then straight."""
        x, y, h, turn_left = start
        wx, wy = self.wind
        if wx != 0.0 or wy != 0.0:  # the air-relative motion, carried by the wind
            ax, ay, h, turn_left = self._propagate_air((0.0, 0.0, h, turn_left), tau)
            return x + ax + wx * tau, y + ay + wy * tau, h, turn_left
        return self._propagate_air(start, tau)

    def _propagate_air(
        self, start: tuple[float, float, float, float], tau: float
    ) -> tuple[float, float, float, float]:
        x, y, h, turn_left = start
        rate, v = self._rate, self.speed
        # branches instead of a loop over (arc, straight): this runs ~1.5 times per guidance
        # update, and the common case is a single arc or a single straight
        if turn_left >= tau:
            if rate == 0.0:
                return x + v * tau * math.cos(h), y + v * tau * math.sin(h), h, turn_left - tau
            x, y, h = _arc(x, y, h, rate, tau, v)
            return x, y, h, turn_left - tau
        if turn_left > 0.0 and rate != 0.0:
            x, y, h = _arc(x, y, h, rate, turn_left, v)
        rest = tau - max(turn_left, 0.0)
        return x + v * rest * math.cos(h), y + v * rest * math.sin(h), h, 0.0

    def _crab(self, course: float) -> float:
        """Angle from the nose to the ground course ``course`` in the wind (rad, + left)."""
        wx, wy = self.wind
        cross = -wx * math.sin(course) + wy * math.cos(course)  # wind across the course, + left
        return math.asin(max(-1.0, min(1.0, cross / self.speed)))

    def _first_arrival(self, start: tuple[float, float, float, float], tau: float) -> float:
        """Earliest time in (0, tau] at which the active waypoint counts as reached (the
        rule holds at tau); bisection to ~1e-12 of the step."""
        lo, hi = 0.0, tau
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            if self.guidance.waypoint_reached(self._propagate(start, mid)[:2]):
                hi = mid
            else:
                lo = mid
        return hi


def _arc(x: float, y: float, h: float, rate: float, dur: float, v: float):
    """Pose after ``dur`` s at turn ``rate`` (rad/s) and speed ``v``: the chord of the arc,
    v*dur*sinc(half), along the mean course, which is exact for any turn."""
    half = 0.5 * rate * dur
    sinc = 1.0 - half * half / 6.0 if abs(half) < 1e-4 else math.sin(half) / half
    chord = v * dur * sinc
    mid = h + half
    h += 2.0 * half
    # one correction suffices unless a (user-set) orbit turns > pi per update
    if h > math.pi:
        h -= 2.0 * math.pi
    elif h <= -math.pi:
        h += 2.0 * math.pi
    if not -math.pi < h <= math.pi:
        h = wrap_to_pi(h)
    return x + chord * math.cos(mid), y + chord * math.sin(mid), h


def _check_positive(name: str, value: float, unit: str) -> None:
    try:
        ok = math.isfinite(float(value)) and float(value) > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} = {value!r} is not allowed; allowed: a finite number > 0 {unit}")
