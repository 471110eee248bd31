"""The vehicle path model of the planners (D63): routes flown as curves of a turning radius."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from ssm.grid import Grid
from ssm.planners import KnownTarget, PlanningState
from ssm.planners.curve_kernels import CURVE
from ssm.planners.model import PlanModel
from ssm.planners.policies import FSOA, REACTIVE, ReactivePlanner, Schedule
from ssm.scenario import load_scenario
from ssm.validation import ConfigError

CASE = "examples/chapter4_case_study.toml"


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


def test_below_one_step_of_radius_the_route_is_the_polyline():
    """A vehicle that turns within a step flies the polyline: the model keeps the agile
    route (no predicted flight) and its footprints' timing."""
    from ssm.planners.curve_kernels import predicts_flight

    assert not predicts_flight(3.9, 4.0) and predicts_flight(4.0, 4.0)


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


def test_a_turn_costs_value_and_the_plan_is_its_waypoints_flown_within_r():
    """Heading away from the targets, the vehicle path model must turn first: its value is
    lower than the agile one. The plan handed to the vehicle is the waypoints (D66); the
    flight it is valued on never turns tighter than r."""
    from ssm.planners.model import route

    state = planning_state(math.pi)
    r = 30.0
    planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05, np.random.default_rng(1), 8,
                              turn_radius=r)
    plan = planner.plan(state)
    model = PlanModel.from_state(state, 0.05, turn_radius=r)
    pts = plan.paths[0].points
    centres = np.column_stack([model.cand_x, model.cand_y])
    assert all(np.hypot(*(centres - p).T).min() < 1e-9 for p in pts[1:])  # cell centres
    flight, _, cand = route(model, np.array(planner._previous[2]), model.x0, model.y0,
                            model.th0, model.alive0, model.H * model.step, model.H)
    steps = flight[cand == CURVE]
    # 4 m chords of arcs of radius >= r: each turns at most its own angle
    assert worst_excess_turn(pts[0], math.pi, steps, r) <= model.step / r + 1e-9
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
def test_the_agile_model_does_not_predict_what_the_dubins_vehicle_senses(r_c):
    """What the vehicle path model fixes: the agile model times its plans as the kinematic
    vehicle along the waypoints, and the L1-guided Dubins vehicle flying them senses only
    part of the cells it predicts (the vehicle path model's prediction: next test)."""
    agile = []
    for i in range(8):
        state = planning_state(2 * math.pi * i / 8)
        planner = ReactivePlanner(Schedule(150, 0.05, 0.0005), 0.05, np.random.default_rng(i),
                                  8)
        agile.append(shared_cells(state, planner.plan(state).paths[0], r_c))
    assert np.mean(agile) <= 0.7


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
    from ssm.build import path_radius_of as planning_turn_radius

    dubins = {"agents.vehicle": "dubins", "agents.turn_radius": 20.0, "planner.name": "fsoa"}
    assert planning_turn_radius(load_scenario(CASE, dubins)) == 20.0
    assert planning_turn_radius(load_scenario(CASE, {**dubins, "planner.path_radius": 33})) \
        == 33.0
    assert planning_turn_radius(load_scenario(CASE, {**dubins,
                                                     "planner.path_model": "agile"})) == 0.0
    # a vehicle that turns on the spot plans as it flies: the agile model (radius 0)
    kinematic = load_scenario(CASE, {"planner.name": "fsoa", "planner.path_model": "vehicle"})
    assert planning_turn_radius(kinematic) == 0.0


def test_in_wind_the_planners_plan_the_turn_s_widest_radius_over_the_ground():
    """A plan is a ground track: in a steady wind W the vehicle's tightest turn is
    r (1 + W / V)^2 wide downwind (D78), and that is what the planners plan at and what the
    flyability warnings compare with; a given planner.path_radius is kept as given."""
    from ssm.build import flyability_warnings, path_radius_of, turn_limit_of

    windy = {"agents.vehicle": "dubins", "agents.turn_radius": 20.0, "agents.speed": 10.0,
             "agents.wind": [3.0, 4.0], "planner.name": "fsoa"}
    s = load_scenario(CASE, windy)
    assert path_radius_of(s) == pytest.approx(20.0 * 1.5**2)
    r, where = turn_limit_of(s)
    assert r == pytest.approx(45.0)
    assert "2.25 times as wide downwind in the 5 m/s wind" in where
    assert path_radius_of(load_scenario(CASE, {**windy, "planner.path_radius": 20})) == 20.0
    # a 6 m/s wind widens the 40 m circle to 102 m: no longer inside the 100 m arena
    assert not any("across" in w for w in flyability_warnings(s))
    strong = load_scenario(CASE, {**windy, "agents.wind": [6.0, 0.0]})
    assert any("turning circle (102 m across" in w for w in flyability_warnings(strong))
    calm = load_scenario(CASE, {**windy, "agents.wind": [0.0, 0.0]})
    assert path_radius_of(calm) == 20.0 and turn_limit_of(calm)[0] == 20.0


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


def test_export_checks_a_vehicle_plan_against_the_acceptance_radius_it_was_planned_with():
    """ssm export's route check (D61): an agile plan's legs too short for the turns are
    reported; a vehicle path model plan's are its plan (valued as flown, D66), and what is
    checked is that the autopilot accepts waypoints at the turning radius as planned."""
    from types import SimpleNamespace

    from mission.commands import route_problems
    from ssm.build import fly_vehicle

    route = np.array([[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0], [10.0, 50.0]])
    for model, acceptance, expect in (("agile", 20.0, "legs are shorter"),
                                      ("vehicle", 20.0, None),
                                      ("vehicle", 40.0, "not about the turning radius")):
        scenario = load_scenario(CASE, {"agents.vehicle": "dubins",
                                        "agents.turn_radius": 20.0,
                                        "planner.name": "reactive",
                                        "planner.path_model": model})
        args = SimpleNamespace(resolve_vehicle=fly_vehicle, vehicle=None, turn_radius=None,
                               acceptance_radius=acceptance)
        problems = route_problems(args, scenario, route, 20.0, None)
        if expect is None:
            assert not any("legs are shorter" in p or "not about" in p for p in problems)
        else:
            assert any(expect in p for p in problems), problems
