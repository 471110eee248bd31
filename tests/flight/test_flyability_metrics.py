"""The flyability metrics and verdict on tracks made by hand, with hand-computed answers
(flight.flyability_metrics, flight.verdict; issue "Flyability a UAV engineer can sign off")."""

from __future__ import annotations

import numpy as np
import pytest

from flight.flyability_metrics import Tolerances, agent_metrics, footprint_pairs, plan_progress
from flight.refly import Samples, Window
from flight.verdict import Thresholds, Verdict, judge_agent
from ssm.grid import Grid

V = 10.0  # m/s
DT = 0.05  # s
GRID = Grid(25, 25, 4.0, 2)  # the thesis's 100 m arena, 4 m cells, 5 x 5 footprint


def along(points, pauses=None, t0=0.0, speed=V, dt=DT):
    """Samples of a vehicle flying the polyline at ``speed`` that stops ``pauses[j]`` s at
    vertex j (exact positions every dt)."""
    pts = np.asarray(points, float)
    pauses = pauses or [0.0] * len(pts)
    # (time, position) knots: arrive at each vertex, leave it after its pause
    knots_t, knots_p, t = [t0], [pts[0]], t0 + pauses[0]
    knots_t.append(t)
    knots_p.append(pts[0])
    for j in range(1, len(pts)):
        t += np.hypot(*(pts[j] - pts[j - 1])) / speed
        knots_t.append(t)
        knots_p.append(pts[j])
        t += pauses[j]
        knots_t.append(t)
        knots_p.append(pts[j])
    ts = t0 + dt * np.arange(round((knots_t[-1] - t0) / dt) + 1)
    kp = np.array(knots_p)
    xy = np.column_stack([np.interp(ts, knots_t, kp[:, 0]), np.interp(ts, knots_t, kp[:, 1])])
    return ts, xy


def samples(ts, xy, bank_deg=0.0):
    n = len(ts)
    return Samples(ts, xy, np.full(n, np.radians(bank_deg)),
                   np.full(n, 1.0 / np.cos(np.radians(bank_deg))))


def test_lag_is_measured_against_the_plans_own_schedule_and_accumulates():
    pts = [[10, 50], [30, 50], [30, 70], [50, 70], [50, 90]]  # legs of 20 m: 2 s each
    w = Window(0, 0.0, 20.0, np.array(pts, float))
    ts, xy = along(pts, pauses=[0, 0.5, 0.5, 0.5, 0])  # half a second lost at every turn
    pr = plan_progress(w, ts, xy, V, reach=1.0)
    np.testing.assert_allclose(pr.planned_arrival, [2.0, 4.0, 6.0, 8.0])
    # arrival = the first closest approach: the start of each pause
    np.testing.assert_allclose(pr.flown_arrival - pr.planned_arrival, [0.0, 0.5, 1.0, 1.5],
                               atol=1e-9)
    m = agent_metrics([w], samples(*along(pts)), samples(ts, xy), GRID, V, Tolerances(1.0),
                      run=False)
    assert m["lag_s"]["last"] == pytest.approx(1.5)
    assert m["lag_s"]["max"] == pytest.approx(1.5)
    assert m["lag_s"]["trend_s_per_min"] == pytest.approx(0.25 * 60, rel=1e-6)  # 0.5 s / 2 s


def test_cross_track_is_to_the_active_leg_not_the_nearest_one():
    # out along y = 0, back along y = 10; the vehicle flies the first leg 8 m to the left,
    # 2 m from the return leg: 8 m off the leg it is on
    pts = np.array([[0, 0], [100, 0], [100, 10], [0, 10]], float)
    w = Window(0, 0.0, 12.0, pts)
    ts = np.arange(0, 100) * 0.1
    xy = np.column_stack([ts * V, np.full_like(ts, 8.0)])
    pr = plan_progress(w, ts, xy, V, reach=9.0)
    np.testing.assert_allclose(pr.cross_track[: len(ts)], 8.0)
    nearest = min(8.0, abs(8.0 - 10.0))
    assert nearest == 2.0  # what the old whole-path metric reported


def test_a_waypoint_passed_outside_the_reach_circle_is_missed_and_the_next_one_counts():
    pts = np.array([[0, 0], [50, 0], [100, 0]], float)
    w = Window(0, 0.0, 10.0, pts)
    ts = np.arange(0, 101) * 0.1
    xy = np.column_stack([ts * V, np.where(ts * V < 75, 20.0, 0.0)])  # 20 m off at the 1st
    pr = plan_progress(w, ts, xy, V, reach=5.0)
    assert np.isnan(pr.flown_arrival[0])
    assert pr.flown_arrival[1] == pytest.approx(10.0)


def test_a_visit_half_a_second_late_is_covered_within_the_tolerance_and_not_beyond():
    pts = [[10, 50], [90, 50]]
    w = Window(0, 0.0, 8.0, np.array(pts, float))
    planned = samples(*along(pts))
    late = along(pts, pauses=[0.5, 0])  # the same line, 0.5 s behind
    m = agent_metrics([w], planned, samples(*late), GRID, V, Tolerances(10.0, 1.0), run=False)
    assert m["coverage"]["timed_fraction"] == pytest.approx(1.0)
    strict = agent_metrics([w], planned, samples(*late), GRID, V, Tolerances(10.0, 0.2),
                           run=False)
    assert strict["coverage"]["timed_fraction"] < 0.5
    assert strict["coverage"]["mission_fraction"] == pytest.approx(1.0)


def test_thirty_percent_outside_the_arena_is_not_flyable_and_says_so():
    pts = [[10, 50], [90, 50]]
    w = Window(0, 0.0, 8.0, np.array(pts, float))
    ts, xy = along(pts)
    flown = xy.copy()
    n_out = round(0.3 * len(ts))
    flown[-n_out:, 1] = 130.0  # the last 30 % of the time 30 m north of the arena
    m = agent_metrics([w], samples(ts, xy), samples(ts, flown), GRID, V, Tolerances(10.0),
                      run=False)
    assert m["outside_arena"]["fraction"] == pytest.approx(n_out / len(ts))
    assert m["outside_arena"]["max_m"] == pytest.approx(30.0)
    verdict, reasons = judge_agent(m, GRID.h, 45.0)
    assert verdict is Verdict.NOT_FLYABLE
    assert any(r.startswith("outside the arena 29.") or r.startswith("outside the arena 30.")
               for r in reasons), reasons
    # nothing outside the arena is covered: the footprint is not clamped to the edge
    assert len(footprint_pairs(GRID, flown[-n_out:])[1]) == 0
    assert m["coverage"]["timed_fraction"] < 0.8


def _metrics(coverage=1.0, missed=0, planned=10, xt=0.0, outside=0.0, bank=30.0):
    return {"coverage": {"timed_fraction": coverage},
            "monitoring_visits": {"planned": planned, "missed": missed,
                                  "missed_fraction": missed / planned},
            "cross_track_m": {"rms": xt}, "outside_arena": {"fraction": outside, "max_m": 5.0},
            "peak_bank_deg": bank, "peak_load_factor": 1.2}


@pytest.mark.parametrize(("kw", "expected"), [
    ({"coverage": 0.90}, Verdict.FLYABLE), ({"coverage": 0.8999}, Verdict.DEGRADED),
    ({"coverage": 0.70}, Verdict.DEGRADED), ({"coverage": 0.6999}, Verdict.NOT_FLYABLE),
    ({"missed": 1}, Verdict.FLYABLE), ({"missed": 2}, Verdict.DEGRADED),
    ({"missed": 3}, Verdict.DEGRADED), ({"missed": 4}, Verdict.NOT_FLYABLE),
    ({"xt": 4.0}, Verdict.FLYABLE), ({"xt": 4.01}, Verdict.DEGRADED),
    ({"xt": 10.0}, Verdict.DEGRADED), ({"xt": 10.01}, Verdict.NOT_FLYABLE),
    ({"outside": 0.05}, Verdict.FLYABLE), ({"outside": 0.051}, Verdict.DEGRADED),
    ({"outside": 0.2}, Verdict.DEGRADED), ({"outside": 0.21}, Verdict.NOT_FLYABLE),
    ({"bank": 47.0}, Verdict.FLYABLE), ({"bank": 47.1}, Verdict.NOT_FLYABLE),
])  # fmt: skip
def test_the_verdict_flips_at_the_documented_thresholds(kw, expected):
    verdict, reasons = judge_agent(_metrics(**kw), cell_size=4.0, bank_limit_deg=45.0)
    assert verdict is expected
    assert (reasons == []) == (expected is Verdict.FLYABLE)
    assert all("\n" not in r for r in reasons)


def test_thresholds_from_the_command_line():
    th = Thresholds().with_text("coverage=0.95,0.8")
    assert th.coverage == (0.95, 0.8)
    assert judge_agent(_metrics(coverage=0.93), 4.0, 45.0, th)[0] is Verdict.DEGRADED
    for bad, why in [("coverage=0.8,0.95", "FLYABLE >= DEGRADED"), ("speed=1,2", "one of"),
                     ("outside_arena=a,b", "two numbers")]:
        with pytest.raises(ValueError, match=why):
            Thresholds().with_text(bad)


def test_a_plan_to_stay_put_has_nothing_to_reach():
    w = Window(0, 0.0, 2.0, np.array([[50.0, 50.0], [50.0, 50.0]]))
    ts = np.arange(0, 41) * DT
    pr = plan_progress(w, ts, np.full((41, 2), 50.0), V, reach=5.0)
    assert len(pr.planned_arrival) == 0 and np.isnan(pr.cross_track).all()
