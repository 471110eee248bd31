"""Autopilot gains designed at several airspeeds and scheduled between them.

One point design (:func:`aircraft.autopilot.design_autopilot`) holds at its trim speed. At
other speeds the control derivatives scale with the dynamic pressure and the trims move:
the Aerosonde's yaw damper designed at 25 m/s (k_r 1.55) leaves the rudder loop without a
phase margin at 28 and 32 m/s, where the point designs give 1.23 and 1.03, and its throttle
per unit of energy rate goes from 2.8 at 22 m/s to 4.0 at 32 m/s. A :class:`GainSchedule`
holds point designs at :data:`SCHEDULE_POINTS` speeds spread over the aircraft's cruise
range and at its trim speed, and interpolates every gain, limit and trim linearly in
airspeed between neighbours (held at the end points outside them).

The scheduling variable is the commanded airspeed passed through the speed loop's own
first-order response (time constant 1 / k_V, :class:`aircraft.autopilot.Autopilot`): a
slowly varying reference rather than a fast state, so the frozen-point designs stay valid
and the schedule adds no hidden feedback loop (Rugh and Shamma, "Research on gain
scheduling", Automatica 36, 2000; Leith and Leithead 2000). A flight at a constant speed
command flies its trim speed's point design exactly (D78).
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, fields, replace

import numpy as np

from aircraft.autopilot import DUTCH_ROLL_ZETA_MIN, AutopilotGains

SCHEDULE_POINTS = 4  # design speeds spread evenly over the cruise range (plus the trim's)
#: fields that must be the same at every design point (signs of control derivatives, the
#: spec's limits): a schedule between points that disagree would interpolate through zero
_FIXED = ("model", "roll_sign", "yaw_sign", "pitch_sign", "bank_limit", "theta_limit")
_NUMERIC = tuple(f.name for f in fields(AutopilotGains) if f.name not in _FIXED)


def schedule_speeds(low: float, high: float, trim: float, n: int = SCHEDULE_POINTS
                    ) -> tuple[float, ...]:
    """The design speeds (m/s, ascending): ``n`` spread evenly over [low, high], the one
    nearest the trim speed moved onto it when within a quarter of the spacing (a design
    next to the trim's adds nothing), else the trim speed added."""
    if not (math.isfinite(low) and math.isfinite(high) and 0.0 < low <= high <= 1e4):
        raise ValueError(f"speed range {low!r}-{high!r} is not allowed; allowed: "
                         "0 < low <= high m/s")
    grid = [float(v) for v in np.linspace(low, high, max(n, 2))]
    near = min(range(len(grid)), key=lambda i: abs(grid[i] - trim))
    spacing = (high - low) / (len(grid) - 1)
    if abs(grid[near] - trim) <= 0.25 * spacing and 0 < near < len(grid) - 1:
        grid[near] = float(trim)
    return tuple(sorted(set(grid) | {float(trim)}))


@dataclass(frozen=True)
class GainSchedule:
    """Point designs ``points`` at ascending airspeeds ``speeds`` (m/s); :meth:`at`
    interpolates them."""

    speeds: tuple[float, ...]
    points: tuple[AutopilotGains, ...]

    def __post_init__(self) -> None:
        if len(self.speeds) != len(self.points) or not self.points:
            raise ValueError("a gain schedule needs one design per speed, and at least one")
        if any(b <= a for a, b in zip(self.speeds, self.speeds[1:], strict=False)):
            raise ValueError(f"schedule speeds {self.speeds} must be strictly ascending")
        first = self.points[0]
        for g, v in zip(self.points, self.speeds, strict=True):
            differ = [k for k in _FIXED if getattr(g, k) != getattr(first, k)]
            if differ:
                raise ValueError(
                    f"the design at {v:g} m/s differs from the one at {self.speeds[0]:g} m/s "
                    f"in {', '.join(differ)}: its gains cannot be scheduled between them")
        table = np.array([[float(getattr(g, k)) for k in _NUMERIC] for g in self.points])
        object.__setattr__(self, "_table", table)

    @property
    def low(self) -> float:
        return self.speeds[0]

    @property
    def high(self) -> float:
        return self.speeds[-1]

    def at(self, airspeed: float) -> AutopilotGains:
        """The gains at ``airspeed`` (m/s): a design point's own at its speed, linear
        between neighbours, the end point's outside the schedule."""
        sp = self.speeds
        if airspeed <= sp[0]:
            return self.points[0]
        if airspeed >= sp[-1]:
            return self.points[-1]
        i = bisect.bisect_right(sp, airspeed) - 1
        if airspeed == sp[i]:
            return self.points[i]
        w = (airspeed - sp[i]) / (sp[i + 1] - sp[i])
        t = self._table  # type: ignore[attr-defined]
        values = (t[i] + w * (t[i + 1] - t[i])).tolist()
        first = self.points[0]
        return AutopilotGains(**{k: getattr(first, k) for k in _FIXED},
                              **dict(zip(_NUMERIC, values, strict=True)))


@dataclass(frozen=True)
class ScheduleCheck:
    """The schedule at one airspeed: a design point (``designed``) or half-way between two,
    where the scheduled gains are checked on the aircraft linearised at that speed.
    ``short``: the loops short of their margins there; ``missed``: the design targets not
    met (design points: every target of the point's report; between: the margins)."""

    speed: float
    designed: bool
    stable: bool
    short: tuple[str, ...]
    dutch_roll_zeta: float | None
    missed: tuple[str, ...]

    def ok(self) -> bool:
        return self.stable and not self.short


def check_schedule(model: str, altitude: float, schedule: GainSchedule, reports: dict
                   ) -> list[ScheduleCheck]:
    """Check ``schedule`` at each design speed (``reports``: speed -> its
    :class:`aircraft.autopilot.DesignReport`) and half-way between neighbours, on the
    aircraft trimmed and linearised there (the trims its integrators fly at)."""
    from aircraft.autopilot import closed_loop_poles, dutch_roll_damping, loop_margins
    from aircraft.linearize import linearize
    from aircraft.trim import trim_model

    out = []
    sp = schedule.speeds
    for v in sorted({*sp, *((a + b) / 2 for a, b in itertools.pairwise(sp))}):
        if v in reports:
            rep = reports[v]
            short = tuple(k for k, m in rep.margins.items() if not m.ok())
            out.append(ScheduleCheck(
                v, True, bool(rep.closed_loop_modes["max_real_part"] <= 1e-6), short,
                rep.closed_loop_modes["dutch_roll_zeta"],
                tuple(f"{t.name} {t.value:.3g}" + (f" ({t.why})" if t.why else "")
                      for t in rep.targets if not t.met)))
            continue
        fdm, trim = trim_model(model, v, altitude)
        lm = linearize(fdm, trim)
        g = replace(schedule.at(v), airspeed=trim.airspeed, alpha_trim=trim.alpha,
                    theta_trim=trim.theta)
        short = tuple(k for k, m in loop_margins(lm, g).items() if not m.ok())
        stable = bool(closed_loop_poles(lm, g).real.max() <= 1e-6)
        zeta = dutch_roll_damping(lm, g)
        missed = tuple(f"{k} loop margins" for k in short) + (
            () if stable else ("closed loop stable",)) + (
            (f"closed-loop Dutch roll damping ratio {zeta:.3g} (between designs that say why "
             "they miss it)",) if zeta is not None and zeta < DUTCH_ROLL_ZETA_MIN else ())
        out.append(ScheduleCheck(v, False, stable, short, zeta, missed))
    return out
