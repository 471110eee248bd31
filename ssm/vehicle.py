"""The vehicle protocol of the closed loop, the waypoint path it flies, and the thesis's
kinematic vehicle (section 3.2.1: an arbitrary trajectory within the speed bound V_p).

Conventions (DESIGN.md): local frame x east, y north, metres; ``heading`` is the course
angle in radians measured counter-clockwise from +x (east), wrapped to (-pi, pi].
Compass headings (clockwise from north) appear only at the JSBSim and MAVLink boundaries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


class VehicleFault(RuntimeError):
    """A vehicle could not go on (stall, loss of control, NaN state, limit exceeded...).

    The closed loop records it as an event and ends that vehicle's run; ``kind`` is a short
    machine-readable name (``"stall"``, ``"nan_state"``...) and the message says what
    happened; ``time`` (s, the vehicle's clock) when it happened, where the vehicle knows it.
    """

    def __init__(self, kind: str, message: str, time: float | None = None) -> None:
        super().__init__(message)
        self.kind = kind
        self.time = time


@dataclass(frozen=True)
class VehicleState:
    """Where a vehicle is: position (m, local frame), course angle (rad, CCW from east),
    ground speed (m/s) and time (s) on the vehicle's own clock."""

    x: float
    y: float
    heading: float
    speed: float
    time: float = 0.0

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y])


@dataclass(frozen=True, eq=False)
class WaypointPath:
    """A planned path: straight segments between ``points`` flown at ``speed``.

    ``points[0]`` is where the plan starts (the vehicle's position when it was planned, the
    thesis's x'(t_i) = x_rho(t_i)); the vehicle flies through ``points[1:]`` in order.
    """

    points: np.ndarray
    speed: float
    _cumulative: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 2:
            raise ValueError(f"path points must have shape (k, 2); got {pts.shape}")
        if pts.shape[0] < 2:
            raise ValueError(
                f"a path needs at least two vertices (start and one waypoint); got {pts.shape[0]}"
            )
        if not np.all(np.isfinite(pts)):
            raise ValueError("path points must be finite numbers")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise ValueError(f"path speed must be a positive number of m/s; got {self.speed}")
        pts.setflags(write=False)
        object.__setattr__(self, "points", pts)
        seg = np.hypot(*np.diff(pts, axis=0).T)
        cum = np.concatenate(([0.0], np.cumsum(seg)))
        cum.setflags(write=False)
        object.__setattr__(self, "_cumulative", cum)

    @property
    def cumulative_length(self) -> np.ndarray:
        """Arc length (m) from ``points[0]`` to each vertex."""
        return self._cumulative

    @property
    def length(self) -> float:
        return float(self._cumulative[-1])

    @property
    def arrival_times(self) -> np.ndarray:
        """Planned time (s after the plan starts) at which each vertex is reached."""
        return self._cumulative / self.speed

    def point_at(self, s: float) -> tuple[np.ndarray, float]:
        """Position and segment course angle at arc length ``s`` (clamped to the path)."""
        cum = self._cumulative
        s = min(max(s, 0.0), float(cum[-1]))
        i = int(np.searchsorted(cum, s, side="right")) - 1
        i = min(max(i, 0), len(cum) - 2)
        # skip zero-length segments so the heading is always defined by a real segment
        while i < len(cum) - 2 and cum[i + 1] - cum[i] <= 0.0:
            i += 1
        a, b = self.points[i], self.points[i + 1]
        seg = cum[i + 1] - cum[i]
        u = 0.0 if seg <= 0.0 else (s - cum[i]) / seg
        heading = math.atan2(b[1] - a[1], b[0] - a[0]) if seg > 0.0 else float("nan")
        return a + u * (b - a), heading


@runtime_checkable
class Vehicle(Protocol):
    """What the closed loop needs from a vehicle (DESIGN.md "Data flow").

    ``reset`` places it, ``follow`` hands it a new plan (replacing the old one at once),
    ``advance`` flies it for ``dt`` seconds and returns where it is then. A vehicle that
    cannot go on raises :class:`VehicleFault`.
    """

    def reset(self, x: float, y: float, heading: float) -> VehicleState: ...

    def follow(self, path: WaypointPath) -> None: ...

    def advance(self, dt: float) -> VehicleState: ...

    @property
    def state(self) -> VehicleState: ...


def vehicle_label(vehicles: Sequence[Vehicle]) -> str | list[str]:
    """What flew, as a mission summary names it (``label``: kinematic, dubins,
    jsbsim:MODEL, mavlink:CONNECTION; else the class's name): one name if all agents flew
    the same kind, else one per agent."""
    labels = [str(getattr(v, "label", type(v).__name__)) for v in vehicles]
    return labels[0] if len(set(labels)) == 1 else labels


def ground_turn_radius(air_radius: float, airspeed: float, wind: tuple[float, float]) -> float:
    """The widest radius over the ground (m) of the tightest turn of a vehicle whose turn
    through the air has radius ``air_radius`` at ``airspeed``, in the steady ``wind`` (m/s,
    east, north): air_radius (1 + W / V)^2, flown downwind, where the ground speed is
    highest (D78). A path with no tighter curve can be flown on every course."""
    w = math.hypot(*wind)
    return air_radius * (1.0 + w / airspeed) ** 2 if w else air_radius


def turn_radius_of(vehicle: Vehicle) -> float:
    """A vehicle's minimum turning radius (m; 0 if it turns on the spot or does not say)."""
    return float(getattr(vehicle, "turn_radius", 0.0))


@runtime_checkable
class Forecasting(Protocol):
    """A vehicle that can say where its current plan will take it: ``forecast(dt, steps)``
    gives its positions (steps, 2) after each of the next ``steps`` steps of ``dt`` s,
    without moving it. The evasive loop gives the foresight evaders (definition 5.1) and the
    plan's predicted detections what the vehicle will really fly where every vehicle can
    forecast (a deterministic model such as the Dubins vehicle), else the plan's path flown
    as the kinematic vehicle would (docs/decisions.md D65)."""

    def forecast(self, dt: float, steps: int) -> np.ndarray: ...


class KinematicVehicle:
    """The thesis's vehicle (section 3.2.1): no inertia, it moves along the straight
    segments of its path at the path's speed and holds position at the path's end."""

    turn_radius = 0.0  # it turns on the spot
    label = "kinematic"  # what a mission summary calls it

    def __init__(self, speed: float) -> None:
        if not (math.isfinite(speed) and speed > 0):
            raise ValueError(f"vehicle speed must be a positive number of m/s; got {speed}")
        self.speed = float(speed)
        self._path: WaypointPath | None = None
        self._s = 0.0
        self._state = VehicleState(0.0, 0.0, 0.0, 0.0, 0.0)

    @property
    def state(self) -> VehicleState:
        return self._state

    def reset(self, x: float, y: float, heading: float) -> VehicleState:
        self._path = None
        self._s = 0.0
        self._state = VehicleState(float(x), float(y), float(heading), 0.0, 0.0)
        return self._state

    def follow(self, path: WaypointPath) -> None:
        # The plan starts where it was made; if the vehicle is elsewhere, fly there first.
        here = self._state.position
        if np.hypot(*(path.points[0] - here)) > 1e-9:
            path = WaypointPath(np.vstack([here, path.points]), path.speed)
        self._path = path
        self._s = 0.0

    def advance(self, dt: float) -> VehicleState:
        st = self._state
        if self._path is None or self._s >= self._path.length:
            self._state = VehicleState(st.x, st.y, st.heading, 0.0, st.time + dt)
            return self._state
        speed = min(self.speed, self._path.speed)
        self._s = min(self._s + speed * dt, self._path.length)
        pos, heading = self._path.point_at(self._s)
        if not math.isfinite(heading):
            heading = st.heading
        moving = speed if self._s < self._path.length else 0.0
        self._state = VehicleState(float(pos[0]), float(pos[1]), heading, moving, st.time + dt)
        return self._state
