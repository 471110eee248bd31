"""Re-fly plans on a vehicle and sample what it did (the input of the flyability metrics).

Each agent's plans (:class:`Window`: the path a replan handed the vehicle, and how long it
flew it) are handed to a fresh vehicle in order, as the closed loop did, and the vehicle's
state is sampled every ``sample_dt``. The same windows flown by the thesis's kinematic
vehicle (the agile path model), or by the Dubins vehicle whose guidance the vehicle path model
predicts, are the "planned" track: what the planner assumed would happen.

The vehicle comes from a :class:`FlyVehicle`, built by the composition root
(:func:`ssm.build.fly_vehicle`) from the run's own scenario, so this module flies Dubins
and JSBSim aircraft alike without importing either.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from flight.guidance import STANDARD_GRAVITY
from ssm.vehicle import KinematicVehicle, Vehicle, WaypointPath


@dataclass
class Window:
    """One agent's plan flown over [t0, t1): ``points`` (k, 2) as planned (``points[0]`` is
    where the planner had the vehicle at t0); ``monitor_cells`` the cells x_hat of the
    targets the plan revisits (run folders only); ``prob_map`` the P_u it was made with."""

    agent: int
    t0: float
    t1: float
    points: np.ndarray
    monitor_cells: list[int] = field(default_factory=list)
    prob_map: np.ndarray | None = None


@dataclass(frozen=True)
class FlyVehicle:
    """The vehicle a flyability check flies, and where its numbers came from.

    ``make(agent)`` returns a fresh :class:`ssm.vehicle.Vehicle` for that agent (its own
    turbulence seed, as in the run); ``turn_radius_m`` and
    ``bank_limit_deg`` are the limits the report judges against; ``sources`` says for each
    of ``vehicle``, ``turn_radius_m`` and ``bank_limit_deg`` where it came from.
    """

    label: str  # e.g. "dubins" or "jsbsim:aerosonde"
    speed: float
    turn_radius_m: float
    bank_limit_deg: float
    make: Callable[[int], Vehicle]
    sources: dict[str, str]
    acceptance_radius_m: float | None = None  # the guidance's own, for the report
    wind: tuple[float, float] = (0.0, 0.0)  # m/s, towards east, north

    def describe(self) -> dict:
        return {
            "vehicle": self.label,
            "speed_mps": self.speed,
            "turn_radius_m": self.turn_radius_m,
            "bank_limit_deg": self.bank_limit_deg,
            "guidance_acceptance_radius_m": self.acceptance_radius_m,
            "wind_mps": list(self.wind),
            "sources": dict(self.sources),
        }


@dataclass(frozen=True)
class Samples:
    """A track sampled every ``dt``: times (s), positions (n, 2) m, and for a flown track
    |bank| (rad), load factor (g) and whether the vehicle's guidance was orbiting the end of
    its plan (its own loiter rule, not the plan)."""

    t: np.ndarray
    xy: np.ndarray
    bank: np.ndarray | None = None
    load_factor: np.ndarray | None = None
    orbiting: np.ndarray | None = None
    heading: np.ndarray | None = None  # course (rad, CCW from east) of a flown track


def _bank_and_load(v: Vehicle, previous: float, state_heading: float, dt: float) -> tuple[float, float]:
    """|bank| and load factor now: the vehicle's own if it reports them (JSBSim, Dubins),
    else a coordinated turn at the sampled turn rate."""
    roll = getattr(v, "roll", None)
    if roll is None:
        rate = math.remainder(state_heading - previous, 2 * math.pi) / dt if dt > 0 else 0.0
        roll = math.atan(v.state.speed * rate / STANDARD_GRAVITY)
    n = getattr(v, "load_factor", None)
    if n is None:
        n = 1.0 / math.cos(roll)
    return abs(float(roll)), float(n)


def fly_windows(
    windows: list[Window],
    vehicle: Vehicle,
    speed: float,
    sample_dt: float,
    initial_heading: float | None = None,
    progress: Callable[[float], None] | None = None,
) -> Samples:
    """Fly ``windows`` (one agent's, in time order) on ``vehicle`` and sample it.

    The vehicle starts at the first plan's start on ``initial_heading`` (default: along its
    first leg); every window's path is handed over at its t0, as the closed loop did. A
    :class:`ssm.vehicle.VehicleFault` propagates (the caller reports it).
    """
    first = windows[0].points
    h0 = initial_heading
    if h0 is None:
        d = first[1] - first[0]
        h0 = math.atan2(d[1], d[0])
    st = vehicle.reset(float(first[0, 0]), float(first[0, 1]), float(h0))
    t = windows[0].t0
    flown = not isinstance(vehicle, KinematicVehicle)
    ts, xy, bank, load, orbit = [t], [(st.x, st.y)], [0.0], [1.0], [False]
    heading = st.heading
    courses = [heading]
    for w in windows:
        vehicle.follow(WaypointPath(w.points, speed))
        n = max(0, round((w.t1 - t) / sample_dt))
        for _ in range(n):
            st = vehicle.advance(sample_dt)
            t += sample_dt
            ts.append(t)
            xy.append((st.x, st.y))
            if flown:
                b, nz = _bank_and_load(vehicle, heading, st.heading, sample_dt)
                bank.append(b)
                load.append(nz)
                cmd = getattr(vehicle, "last_command", None)
                orbit.append(cmd is not None and cmd.mode in ("loiter", "capture"))
            heading = st.heading
            courses.append(heading)
        if progress is not None:
            progress(t)
    return Samples(
        np.array(ts), np.array(xy, dtype=float),
        np.array(bank) if flown else None, np.array(load) if flown else None,
        np.array(orbit) if flown else None, np.array(courses),
    )  # fmt: skip


def fly_planned(windows: list[Window], speed: float, sample_dt: float) -> Samples:
    """What the agile planner assumed would happen: the windows flown by the thesis's
    kinematic vehicle."""
    return fly_windows(windows, KinematicVehicle(speed), speed, sample_dt)


def fly_predicted(windows: list[Window], flown: Samples, speed: float, sample_dt: float,
                  path_radius: float) -> Samples:
    """What the vehicle path model assumed would happen (docs/decisions.md D66): each
    window's waypoints flown by the Dubins vehicle of ``path_radius`` -- the vehicle whose
    guidance the planner predicted -- from where the plan was made: the plan's start on the
    course ``flown`` had then. Sampled as ``flown`` is (each window from its own t0)."""
    from flight.dubins_vehicle import DubinsVehicle

    xy = flown.xy.copy()
    for w in windows:
        sel = np.flatnonzero((flown.t >= w.t0 - 1e-9) & (flown.t <= w.t1 + 1e-9))
        if len(sel) == 0:
            continue
        course = float(flown.heading[sel[0]]) if flown.heading is not None else None
        part = fly_windows([Window(w.agent, flown.t[sel[0]], flown.t[sel[-1]], w.points)],
                           DubinsVehicle(speed, path_radius), speed, sample_dt, course)
        n = min(len(sel), len(part.xy))
        xy[sel[:n]] = part.xy[:n]
    return Samples(flown.t.copy(), xy)
