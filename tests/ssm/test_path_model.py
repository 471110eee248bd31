"""The vehicle path model of the planners (D63): routes flown as curves of a turning radius."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from ssm.grid import Grid
from ssm.planners import KnownTarget, PlanningState
from ssm.planners.curve_kernels import CURVE, curve_capacity, fly_curve
from ssm.planners.model import PlanModel
from ssm.planners.policies import FSOA, REACTIVE, ReactivePlanner, Schedule
from ssm.scenario import load_scenario
from ssm.validation import ConfigError

CASE = "examples/chapter4_case_study.toml"


def curve(x0, y0, th0, r, pts, rho=0.0):
    n = len(pts)
    vx, vy = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    vk, vc = np.full(n, -1, dtype=np.int64), np.arange(n, dtype=np.int64)
    cap = curve_capacity(n, 0.0, r)
    ox, oy = np.empty(cap), np.empty(cap)
    ok, oc = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    m = fly_curve(x0, y0, th0, r, vx, vy, vk, vc, n, ox, oy, ok, oc, cap, rho)
    return np.column_stack([ox[:m], oy[:m]]), oc[:m]


def worst_excess_turn(start, th0, pts, r):
    """max over pairs of route points of |heading change| - (arc length between) / r: a
    route never turning tighter than r has it <= the chords' own angle (independent of the
    kernel: headings and lengths from the points alone)."""
    p = np.vstack([start, pts])
    d = np.diff(p, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    keep = length > 1e-9
    heading = np.unwrap(np.concatenate([[th0], np.arctan2(d[keep, 1], d[keep, 0])]))
    s = np.concatenate([[0.0], np.cumsum(length[keep]) - length[keep] / 2])
    worst = 0.0
    for i in range(len(s)):
        worst = max(worst, float(np.max(np.abs(heading[i:] - heading[i]) - (s[i:] - s[i]) / r)))
    return worst


@pytest.mark.parametrize("rho", [0.0, 6.0])
@pytest.mark.parametrize("r", [5.0, 20.0, 40.0, 80.0])
def test_curves_reach_every_vertex_in_order_and_never_turn_tighter_than_r(r, rho):
    rng = np.random.default_rng(int(r))
    for _ in range(20):
        pts = rng.uniform(0.0, 100.0, (6, 2))
        th0 = float(rng.uniform(-math.pi, math.pi))
        route, cand = curve(50.0, 50.0, th0, r, pts, rho)
        planned = cand != CURVE
        assert list(cand[planned]) == list(range(6))
        # each vertex is where the route first comes within rho of the planned point
        miss = np.hypot(*(route[planned] - pts).T)
        assert np.all(miss <= rho + 1e-5)
        if rho > 0:
            assert np.mean(miss > rho - 1e-5) > 0.5  # it stops at the edge, no closer
        # chords of at most pi/16 of turn: the polygon's own corners
        assert worst_excess_turn(np.array([50.0, 50.0]), th0, route, r) <= math.pi / 16 + 1e-9


def test_a_vertex_inside_the_turning_circle_is_reached_the_shorter_way():
    # 10 m to the left of a vehicle heading east with r = 40 m: inside the left circle.
    # Straight-then-turn: a run s with s^2 + (40 - 10)^2 = 40^2 puts it on the circle, then
    # nearly a full left turn; the right-turn CS path (circle centre (0, -40), 50 m away:
    # a 360 - 36.87 deg turn and a 30 m tangent) is longer.
    route, _ = curve(0.0, 0.0, 0.0, 40.0, np.array([[0.0, 10.0]]))
    length = np.hypot(*np.diff(np.vstack([[0.0, 0.0], route]), axis=0).T).sum()
    run = math.sqrt(40.0**2 - 30.0**2)
    straight_then_turn = run + 40.0 * (2 * math.pi - math.atan2(run, 30.0))
    far_cs = 40.0 * (2 * math.pi - math.acos(0.8)) + 30.0
    assert straight_then_turn < far_cs
    assert length == pytest.approx(straight_then_turn, rel=0.01)
    assert worst_excess_turn(np.zeros(2), 0.0, route, 40.0) <= math.pi / 16 + 1e-9
    # a vertex reached within 6 m is reached sooner
    near, _ = curve(0.0, 0.0, 0.0, 40.0, np.array([[0.0, 10.0]]), 6.0)
    assert np.hypot(*np.diff(np.vstack([[0.0, 0.0], near]), axis=0).T).sum() < length


def test_as_r_goes_to_zero_the_route_is_the_polyline():
    pts = np.array([[10.0, 0.0], [10.0, 10.0], [0.0, 0.0]])
    route, cand = curve(0.0, 0.0, math.pi, 1e-7, pts)
    assert np.allclose(route[cand != CURVE], pts, atol=1e-5)
    corners = np.vstack([[0.0, 0.0], pts])  # the turns' points are at the corners
    gap = np.hypot(*(route[:, None, :] - corners[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    assert gap.max() < 1e-5


def planning_state(heading=0.0):
    grid = Grid(25, 25, 4.0, 2)
    rng = np.random.default_rng(3)
    return PlanningState(
        time=0.0, grid=grid, dt=0.2, horizon=10.0, speed=20.0,
        positions=np.array([[50.0, 50.0]]), headings=np.array([heading]),
        p_unknown=rng.uniform(0.0, 0.01, grid.n_cells),
        known=(KnownTarget(0, 12 * 25 + 18, 0.0, 1.0), KnownTarget(1, 3 * 25 + 4, 1.0, 0.9)),
        degrade=0.95 ** np.arange(200))


def test_with_a_tiny_radius_the_values_are_the_agile_ones():
    state = planning_state(1.0)
    agile = PlanModel.from_state(state, 0.05)
    tiny = PlanModel.from_state(state, 0.05, turn_radius=1e-6)
    rng = np.random.default_rng(0)
    u = agile.rollout_uniforms(rng, 8)
    for _ in range(30):
        seq = rng.integers(0, agile.n_cand, rng.integers(1, 8))
        assert tiny.value(seq, FSOA) == pytest.approx(agile.value(seq, FSOA), abs=1e-6)
        assert tiny.value(seq, REACTIVE, u) == pytest.approx(agile.value(seq, REACTIVE, u),
                                                              abs=1e-6)


def test_a_turn_costs_value_and_the_plan_is_the_curve():
    """Heading away from the targets, the vehicle path model must turn first: its value is
    lower than the agile one, and the plan's waypoints are its curve (no turn tighter)."""
    state = planning_state(math.pi)
    r = 30.0
    planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05, np.random.default_rng(1), 8,
                              turn_radius=r)
    plan = planner.plan(state)
    pts = plan.paths[0].points
    assert worst_excess_turn(pts[0], math.pi, pts[1:], r) <= math.pi / 16 + 1e-9
    agile = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05, np.random.default_rng(1), 8)
    assert plan.value < agile.plan(state).value


def shared_cells(state, path, r_c, seconds=5.0):
    """The fraction of the cells the model's timing of ``path`` (V_p along its points)
    senses in ``seconds`` that the L1-guided Dubins vehicle of radius ``r_c`` flying it
    senses too."""
    from flight.dubins_vehicle import DubinsVehicle
    from ssm.vehicle import WaypointPath

    grid, pts = state.grid, path.points
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    v = DubinsVehicle(state.speed, r_c)
    v.reset(*state.positions[0], state.headings[0])
    v.follow(WaypointPath(pts, state.speed))
    model_cells, flown_cells = set(), set()
    for step in range(1, round(seconds / state.dt) + 1):
        d = min(step * state.speed * state.dt, s[-1])
        x, y = np.interp(d, s, pts[:, 0]), np.interp(d, s, pts[:, 1])
        model_cells.update(grid.footprint(grid.cell_at(x, y)).tolist())
        st = v.advance(state.dt)
        flown_cells.update(grid.footprint(grid.cell_at(st.x, st.y)).tolist())
    return len(model_cells & flown_cells) / len(model_cells)


@pytest.mark.parametrize("r_c", [20.0, 40.0])
def test_the_planning_model_predicts_the_cells_the_dubins_vehicle_senses(r_c):
    """Over one replan period the L1-guided Dubins vehicle senses most of the cells the
    vehicle path model predicts (measured 82 % and 89 % on average at r_c = 20 and 40 m:
    the guidance lags the curve, D63), far more than of an agile plan's (51 %, 27 %)."""
    curve, agile = [], []
    for i in range(8):
        state = planning_state(2 * math.pi * i / 8)
        for radius, out in ((r_c, curve), (0.0, agile)):
            planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05,
                                      np.random.default_rng(i), 8, turn_radius=radius)
            out.append(shared_cells(state, planner.plan(state).paths[0], r_c))
    assert np.mean(curve) >= 0.78 and min(curve) >= 0.7
    assert np.mean(curve) >= np.mean(agile) + 0.25


def test_the_path_model_defaults_to_the_vehicle_s_and_bad_choices_are_one_line():
    dubins = {"agents.vehicle": "dubins", "agents.turn_radius": 20.0, "planner.name": "reactive"}
    assert load_scenario(CASE, dubins).planner.path_model == "vehicle"
    assert load_scenario(CASE, {**dubins, "planner.path_model": "agile"}).planner.path_model \
        == "agile"
    assert load_scenario(CASE, {"planner.name": "reactive"}).planner.path_model == "agile"
    assert load_scenario(CASE, {**dubins, "planner.name": "greedy"}).planner.path_model \
        == "agile"
    with pytest.raises(ConfigError, match=re.escape("planner.path_model = 'vehicle' is not "
                                                    "available for planner.name = 'greedy'")):
        load_scenario(CASE, {**dubins, "planner.name": "greedy", "planner.path_model": "vehicle"})
    with pytest.raises(ConfigError, match=re.escape("planner.path_radius = 30.0 with "
                                                    "planner.path_model = 'agile' is not used")):
        load_scenario(CASE, {**dubins, "planner.path_model": "agile", "planner.path_radius": 30})
    with pytest.raises(ConfigError, match=re.escape("planner.path_model = 'curvy'")):
        load_scenario(CASE, {**dubins, "planner.path_model": "curvy"})


def test_the_planning_radius_comes_from_the_vehicle():
    from ssm.build import planning_turn_radius

    dubins = {"agents.vehicle": "dubins", "agents.turn_radius": 20.0, "planner.name": "fsoa"}
    assert planning_turn_radius(load_scenario(CASE, dubins)) == 20.0
    assert planning_turn_radius(load_scenario(CASE, {**dubins, "planner.path_radius": 33})) \
        == 33.0
    assert planning_turn_radius(load_scenario(CASE, {**dubins,
                                                     "planner.path_model": "agile"})) == 0.0
    # a vehicle that turns on the spot plans as it flies: the agile model (radius 0)
    kinematic = load_scenario(CASE, {"planner.name": "fsoa", "planner.path_model": "vehicle"})
    assert planning_turn_radius(kinematic) == 0.0


@pytest.mark.parametrize("r_c", [10.0, 20.0, 40.0])
def test_the_predicted_flight_is_what_the_dubins_vehicle_flies(r_c):
    """The planning model's replica of the vehicle's guidance (what the kernels value) and
    the Dubins vehicle flying the plan it is handed sense the same cells over the horizon
    (D63: positions within a metre or two)."""
    from flight.dubins_vehicle import DubinsVehicle
    from ssm.planners.model import route
    from ssm.vehicle import WaypointPath

    shared = []
    for i in range(6):
        state = planning_state(2 * math.pi * i / 6)
        planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05, np.random.default_rng(i),
                                  8, turn_radius=r_c)
        plan = planner.plan(state).paths[0]
        model = PlanModel.from_state(state, 0.05, turn_radius=r_c)
        seq = np.array(planner._previous[2])
        pts, _, cand = route(model, seq, model.x0, model.y0, model.th0, model.alive0,
                             model.H * model.step, model.H)
        flown = pts[cand == CURVE][:model.H]  # the model's position after each step
        v = DubinsVehicle(state.speed, r_c)
        v.reset(*state.positions[0], state.headings[0])
        v.follow(plan)
        grid = state.grid
        model_cells, real_cells = set(), set()
        for x, y in flown:
            st = v.advance(state.dt)
            model_cells.update(grid.footprint_union(grid.sensing_centres(
                np.array([[x, y]]))).tolist())
            real_cells.update(grid.footprint_union(grid.sensing_centres(
                np.array([[st.x, st.y]]))).tolist())
        shared.append(len(model_cells & real_cells) / max(len(model_cells | real_cells), 1))
        assert isinstance(plan, WaypointPath)
    assert min(shared) >= 0.9 and np.mean(shared) >= 0.95


def test_vehicle_plans_need_no_turn_tighter_than_r_c_and_agile_ones_do():
    """flight.route_check.short_legs (the check ``ssm export`` makes, D61): a leg is too
    short when it cannot hold the fillets of radius r_c at its corners. The vehicle path
    model's waypoints have none (up to the chords' own half-cell slack); the agile plans of
    the same states do."""
    from flight.route_check import short_legs

    r_c, slack = 20.0, 2.0
    vehicle_short, agile_short = 0, 0
    for i in range(6):
        state = planning_state(2 * math.pi * i / 6)
        for radius in (r_c, 0.0):
            planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05,
                                      np.random.default_rng(i), 8, turn_radius=radius)
            n = len(short_legs(planner.plan(state).paths[0].points, r_c, slack))
            if radius:
                vehicle_short += n
            else:
                agile_short += n
    assert vehicle_short == 0
    assert agile_short > 0

