"""The flyability metrics: how a flown track compares with the plans it was meant to fly.

Pure functions of the plans (:class:`flight.refly.Window`), the planned track (the
kinematic vehicle on the same plans) and the flown track (:class:`flight.refly.Samples`).
Every number is measured against what the plan promised, not against where the vehicle
happened to be (docs/flight.md, "What the numbers mean"; docs/decisions.md):

* **Reaching a waypoint.** A waypoint is reached when the flown track comes within the
  stated ``reach_m`` of it (default: the footprint's half-width, so the waypoint's cell was
  sensed); the arrival time is that pass's closest approach. A track that crosses the
  waypoint's finish line (the perpendicular through it) farther away has *missed* it.
* **Lag** is arrival minus the plan's own schedule, t0 + (arc length from the plan's start)
  / V: a vehicle that fell behind under earlier plans carries that delay into the next one,
  so the lag accumulates over the mission as it really does.
* **Cross-track error** is the distance to the plan's *active* leg (the one ending at the
  next waypoint not yet reached or missed), not to the nearest leg of the whole path,
  which under-reports plans that double back. After a plan's last waypoint the vehicle
  orbits; that time is not cross-track error, nor does its bank count as the plan's.
* **Coverage** counts the cells the planned footprint covered and asks whether the flown
  footprint covered each within +-``visit_tolerance_s`` of the planned time (timed), or at
  any time of the mission (mission-wide). A footprint covers only the cells it physically
  overlaps: outside the arena it covers fewer, far outside none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flight.refly import Samples, Window
from flight.route_check import segment_distance, without_repeats
from ssm.grid import Grid, distance_outside
from ssm.vehicle import WaypointPath


@dataclass(frozen=True)
class Tolerances:
    """How close counts as reached (m) and how late or early a visit may be (s)."""

    reach_m: float
    visit_tolerance_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("reach_m", "visit_tolerance_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} = {v!r} is not allowed; allowed: a finite number >= 0")


def default_reach(grid: Grid) -> float:
    """The footprint's half-width, (k + 1/2) h: passing closer than this puts the
    waypoint's cell under the footprint."""
    return (grid.k + 0.5) * grid.h


# ------------------------------------------------------------------------ waypoints, legs


@dataclass(frozen=True)
class PlanProgress:
    """One plan flown: per due waypoint the planned and flown arrival (NaN: missed), and per
    flown sample of the window its active leg's cross-track error (NaN after the plan)."""

    planned_arrival: np.ndarray
    flown_arrival: np.ndarray
    cross_track: np.ndarray


def plan_progress(
    window: Window, t: np.ndarray, xy: np.ndarray, speed: float, reach: float,
    due_until: float | None = None,
) -> PlanProgress:  # fmt: skip
    """Follow one plan's waypoints along the flown samples ``t``, ``xy`` of its window.

    Waypoints whose planned arrival is after ``due_until`` (the replan that replaced the
    plan) are not due: they appear in neither arrival array.
    """
    pts = without_repeats(window.points)
    if len(pts) < 2:  # a plan to stay where it is: nothing to reach, no leg to be off
        return PlanProgress(np.zeros(0), np.zeros(0), np.full(len(t), np.nan))
    planned = window.t0 + WaypointPath(pts, speed).arrival_times
    n_due = len(pts) - 1
    if due_until is not None:
        n_due = int(np.searchsorted(planned[1:], due_until + 1e-9, side="right"))
    flown = np.full(len(pts), np.nan)
    xt = np.full(len(t), np.nan)
    j = 1  # the waypoint flown towards
    best_d, best_t = math.inf, math.nan  # closest approach within the current reach pass
    for i in range(len(t)):
        if j >= len(pts):
            break
        p = xy[i]
        d_leg, u = segment_distance(p, pts[j - 1], pts[j])
        xt[i] = d_leg
        d = float(np.hypot(*(p - pts[j])))
        if d <= reach:
            if d < best_d:
                best_d, best_t = d, t[i]
            if d <= best_d:
                continue  # closing in, or holding at the closest (the first such instant counts)
            # moving away again inside the circle: the pass's closest approach was best_t
        elif not math.isfinite(best_d) and u < 1.0:
            continue  # still on the way
        if math.isfinite(best_d):
            flown[j] = best_t
        # else: crossed the finish line outside the reach circle -> missed (NaN)
        j += 1
        best_d, best_t = math.inf, math.nan
        # this sample is already on the next leg
        xt[i] = segment_distance(p, pts[j - 1], pts[j])[0] if j < len(pts) else math.nan
    if j < len(pts) and math.isfinite(best_d):
        flown[j] = best_t  # the window ended inside the circle of its next waypoint
    return PlanProgress(planned[1 : n_due + 1], flown[1 : n_due + 1], xt)


# ------------------------------------------------------------------------------ footprints


def footprint_pairs(grid: Grid, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sample index, cell) of every cell the footprint at each position overlaps.

    The footprint is the (2k+1)^2 cells around the cell containing the position, clipped
    to the grid, and not clamped: a vehicle outside the arena covers only what it overlaps.
    """
    k, h = grid.k, grid.h
    ci = np.floor(xy[:, 0] / h).astype(np.int64)
    cj = np.floor(xy[:, 1] / h).astype(np.int64)
    off = np.arange(-k, k + 1)
    ii = (ci[:, None, None] + off[None, :, None]) + 0 * off[None, None, :]
    jj = (cj[:, None, None] + 0 * off[None, :, None]) + off[None, None, :]
    idx = np.broadcast_to(np.arange(len(xy))[:, None, None], ii.shape)
    inside = (ii >= 0) & (ii < grid.nx) & (jj >= 0) & (jj < grid.ny)
    return idx[inside], (jj * grid.nx + ii)[inside]


def first_visits(grid: Grid, t: np.ndarray, xy: np.ndarray) -> dict[int, float]:
    """Each cell the footprint covered and the first time it did."""
    s, c = footprint_pairs(grid, xy)
    out: dict[int, float] = {}
    for si, ci in zip(s.tolist(), c.tolist(), strict=True):
        if ci not in out:
            out[ci] = float(t[si])
    return out


def visit_times(grid: Grid, t: np.ndarray, xy: np.ndarray) -> dict[int, np.ndarray]:
    """Each cell the footprint covered and every time it did (sorted)."""
    s, c = footprint_pairs(grid, xy)
    order = np.lexsort((t[s], c))
    s, c = s[order], c[order]
    cells, starts = np.unique(c, return_index=True)
    bounds = [*starts.tolist(), len(c)]
    return {int(cells[n]): t[s[bounds[n] : bounds[n + 1]]] for n in range(len(cells))}


def visited_within(times: np.ndarray | None, t: float, tol: float) -> bool:
    """Whether a sorted array of visit times has one in [t - tol, t + tol]."""
    if times is None or len(times) == 0:
        return False
    i = int(np.searchsorted(times, t - tol - 1e-9))
    return i < len(times) and times[i] <= t + tol + 1e-9


# ------------------------------------------------------------------------------ one agent


def _stats(v: np.ndarray) -> dict[str, float | None]:
    if len(v) == 0:
        return {"median": None, "p90": None, "max": None, "mean": None}
    return {
        "median": float(np.median(v)),
        "p90": float(np.percentile(v, 90)),
        "max": float(v.max()),
        "mean": float(v.mean()),
    }


def agent_metrics(
    windows: list[Window],
    planned: Samples,
    flown: Samples,
    grid: Grid,
    speed: float,
    tol: Tolerances,
    sense_every: int = 1,
    run: bool = True,
    planned_flight: bool = False,
) -> dict:
    """The metrics of one agent (module docstring). ``sense_every``: coverage uses every
    n-th sample (the closed loop's dT when the samples are finer); ``run``: the windows are
    replans of a run (a plan's waypoints due after its replacement are not counted);
    ``planned_flight``: the planned track is the flight the planner predicted (the vehicle
    path model, D66), and the cross-track error is the distance from it at each sample
    rather than from the waypoints' legs (which that plan never meant to fly along)."""
    lags, unreached, reached, xts = [], 0, 0, []
    following = np.zeros(len(flown.t), bool)  # samples flown along a plan (not orbiting)
    for w in windows:
        sel = (flown.t >= w.t0 - 1e-9) & (flown.t <= w.t1 + 1e-9)
        pr = plan_progress(w, flown.t[sel], flown.xy[sel], speed, tol.reach_m,
                           due_until=w.t1 if run else None)  # fmt: skip
        on_plan = np.isfinite(pr.cross_track)
        if flown.orbiting is not None:
            on_plan &= ~flown.orbiting[sel]
        following[np.flatnonzero(sel)[on_plan]] = True
        ok = np.isfinite(pr.flown_arrival)
        reached += int(ok.sum())
        unreached += int((~ok).sum())
        lags.extend(zip(pr.planned_arrival[ok].tolist(),
                        (pr.flown_arrival[ok] - pr.planned_arrival[ok]).tolist(), strict=True))
        xts.append(pr.cross_track[on_plan])
    xt = np.concatenate(xts) if xts else np.zeros(0)
    if planned_flight and len(planned.t) == len(flown.t):
        xt = np.hypot(*(flown.xy - planned.xy).T)  # its loiters were predicted too
    lag = np.array([v for _, v in lags])
    lag_t = np.array([t for t, _ in lags])
    trend = None
    if len(lag) >= 3 and np.ptp(lag_t) > 0:
        trend = float(np.polyfit(lag_t, lag, 1)[0] * 60.0)

    # coverage at the loop's sensing instants
    ps = slice(None, None, sense_every)
    f_times = visit_times(grid, flown.t[ps], flown.xy[ps])
    n_plan = n_timed = 0
    m_plan = m_timed = 0.0
    has_mass = any(w.prob_map is not None for w in windows)
    mon_planned = mon_missed = 0
    p_cells: set[int] = set()  # every cell the planned footprint covered
    for w in windows:
        sel = (planned.t[ps] >= w.t0 - 1e-9) & (planned.t[ps] <= w.t1 + 1e-9)
        visits = first_visits(grid, planned.t[ps][sel], planned.xy[ps][sel])
        p_cells.update(visits)  # the windows tile the mission: their union is its cells
        for c, tp in visits.items():
            hit = visited_within(f_times.get(c), tp, tol.visit_tolerance_s)
            n_plan += 1
            n_timed += hit
            if w.prob_map is not None:
                m_plan += float(w.prob_map[c])
                m_timed += float(w.prob_map[c]) if hit else 0.0
        for c in set(w.monitor_cells):
            if c in visits:
                mon_planned += 1
                mon_missed += not visited_within(f_times.get(c), visits[c], tol.visit_tolerance_s)
    f_cells = set(f_times)
    coverage = {
        "planned_visits": n_plan,
        "timed_fraction": n_timed / n_plan if n_plan else 1.0,
        "mission_planned_cells": len(p_cells),
        "mission_fraction": len(p_cells & f_cells) / len(p_cells) if p_cells else 1.0,
    }
    if has_mass:
        coverage["timed_mass_fraction"] = m_timed / m_plan if m_plan > 0 else 1.0

    outside = distance_outside(flown.xy, grid.length, grid.width)
    out = {
        "plans": len(windows),
        "cross_track_m": {"rms": float(np.sqrt(np.mean(xt**2))) if len(xt) else 0.0,
                          "median": float(np.median(xt)) if len(xt) else 0.0,
                          "p90": float(np.percentile(xt, 90)) if len(xt) else 0.0,
                          "p95": float(np.percentile(xt, 95)) if len(xt) else 0.0,
                          "max": float(xt.max()) if len(xt) else 0.0},
        "waypoints": {"due": reached + unreached, "reached": reached, "missed": unreached},
        "lag_s": {**_stats(lag), "last": float(lag[-1]) if len(lag) else None,
                  "trend_s_per_min": trend},
        "coverage": coverage,
        "monitoring_visits": {"planned": mon_planned, "missed": mon_missed,
                              "missed_fraction": mon_missed / mon_planned if mon_planned else 0.0},
        "outside_arena": {"fraction": float((outside > 0).mean()),
                          "max_m": float(outside.max())},
    }  # fmt: skip
    if flown.bank is not None:
        # what flying the plans asks of the aircraft; after a plan's end it orbits by its
        # own loiter rule, which is the vehicle's, not the plan's
        sel = following if following.any() else slice(None)
        out["peak_bank_deg"] = float(np.degrees(flown.bank[sel].max()))
        out["peak_load_factor"] = float(flown.load_factor[sel].max())
    return out
