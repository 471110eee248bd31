"""Chapter 5 with a turning pursuer (D65): the dynamic planner's vehicle path model, the
foresight evaders' knowledge of what the vehicle really flies, and Theorem 5.4 for it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from flight.dubins_vehicle import DubinsVehicle
from ssm.evader import ForesightEvaders
from ssm.grid import Grid
from ssm.occupancy import OccupancyMaps, OccupancyModel, planned_cells
from ssm.planners.dynamic import DynamicObjective, DynamicPlanner, EvasivePlanningState
from ssm.planners.evasive_kernels import joint_cells
from ssm.planners.model import PlanModel
from ssm.planners.policies import Schedule
from ssm.scenario import load_scenario
from ssm.sensor import NOT_SEEN
from ssm.vehicle import Forecasting, KinematicVehicle, WaypointPath

GRID = Grid(20, 20, 4.0, 2)  # the chapter 5 arena: 80 m, 4 m cells, 5 x 5 footprint
DT, SPEED = 0.2, 20.0
CASE = "examples/chapter5_case_study.toml"


def evasive_state(rng: np.random.Generator, heading: float) -> EvasivePlanningState:
    model = OccupancyModel(GRID, 6)
    maps = OccupancyMaps.at_cells(model, rng.integers(0, GRID.n_cells, 5))
    for t in range(1, 13):  # the targets have had time to spread
        maps.predict(t)
    return EvasivePlanningState(
        time=0.0, grid=GRID, dt=DT, horizon=10.0, speed=SPEED,
        positions=rng.uniform(20.0, 60.0, (1, 2)), headings=np.array([heading]),
        p_unknown=maps.maps.any(axis=0).astype(float), known=(), degrade=np.ones(1),
        trigger="initial", maps=maps, step=12)


def dubins_route(rng: np.random.Generator, r_c: float, n: int) -> tuple[WaypointPath, float]:
    """Waypoints at random search cells (what the vehicle path model hands the vehicle,
    D66), from the arena's centre on a random course."""
    pts = GRID.centres[rng.choice(GRID.search_cells, n)]
    th0 = float(rng.uniform(-math.pi, math.pi))
    return WaypointPath(np.vstack([[40.0, 40.0], pts]), SPEED), th0


def pursue(foresight: np.ndarray, flown: np.ndarray, start: np.ndarray, seed: int):
    """Evaders knowing the pursuer centres ``foresight`` per step, against a pursuer whose
    real centres are ``flown``: per step, (seen, map has no cell outside Delta)."""
    model = OccupancyModel(GRID, 6)
    maps = OccupancyMaps.at_cells(model, start)
    evaders = ForesightEvaders(model, start, rng=np.random.default_rng(seed))
    evaders.observe(0, np.zeros(len(start), dtype=bool))
    evaders.set_pursuer_plan(0, foresight)
    out = []
    for t in range(1, len(flown) + 1):
        cells = evaders.move(t)
        centres = flown[t - 1]
        delta = GRID.footprint_union(centres)
        seen = GRID.in_footprint(cells, centres)
        maps.predict(t)
        outside = (maps.maps & ~np.isin(np.arange(GRID.n_cells), delta)).any(axis=1)
        out.append((seen.copy(), ~outside))
        maps.correct(delta, np.where(seen, cells, NOT_SEEN))
        evaders.observe(t, seen, centres)
    return out


@pytest.mark.parametrize(("r_c", "seed"), [(20.0, 5), (20.0, 6), (40.0, 4), (40.0, 6)])
def test_theorem_5_4_holds_for_what_the_turning_pursuer_flies(r_c, seed):
    """A Dubins pursuer on a fixed curve (leaving the arena on its turns, where it senses
    only what its footprint overlaps, D64); the evaders know its flight (its forecast,
    definition 5.1). Each is seen exactly when its map has no cell left outside the
    footprint, at every step -- and the vehicle's flight is what it forecast."""
    rng = np.random.default_rng(seed)
    path, th0 = dubins_route(rng, r_c, 40)
    steps = 600
    vehicle = DubinsVehicle(SPEED, r_c)
    vehicle.reset(40.0, 40.0, th0)
    vehicle.follow(path)
    assert isinstance(vehicle, Forecasting)
    forecast = GRID.sensing_centres(vehicle.forecast(DT, steps))
    flown = np.array([GRID.sensing_centres(np.array([[s.x, s.y]]))[0]
                      for s in (vehicle.advance(DT) for _ in range(steps))])
    assert np.array_equal(forecast, flown)  # the twin flies as the vehicle does
    assert (flown < 0).any()  # it did leave the arena
    start = rng.integers(0, GRID.n_cells, 6)
    record = pursue(forecast[:, None], flown[:, None], start, seed)
    detections = 0
    for t, (seen, pushed) in enumerate(record, start=1):
        assert np.array_equal(seen, pushed), t
        detections += int(seen.sum())
    assert detections > 0


def test_foresight_of_the_waypoints_alone_breaks_theorem_5_4_for_a_turning_pursuer():
    """What the forecast is for: evaders that take the plan's path for what is flown (the
    kinematic vehicle along it) are caught before their maps are pushed to clear."""
    broken = 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        path, th0 = dubins_route(rng, 20.0, 40)
        vehicle = DubinsVehicle(SPEED, 20.0)
        vehicle.reset(40.0, 40.0, th0)
        vehicle.follow(path)
        flown = GRID.sensing_centres(vehicle.forecast(DT, 600))
        kinematic = planned_cells(GRID, [path], DT, 600)
        start = rng.integers(0, GRID.n_cells, 6)
        record = pursue(kinematic, flown[:, None], start, seed)
        broken += sum(int((seen & ~pushed).sum()) for seen, pushed in record)
    assert broken > 0


def test_the_kinematic_vehicle_does_not_forecast():
    """The kinematic vehicle keeps the waypoint sampling of the thesis (its committed
    stores replay bit for bit); forecasting is the turning vehicle's."""
    assert not isinstance(KinematicVehicle(SPEED), Forecasting)


@pytest.mark.parametrize("r_c", [20.0, 40.0])
def test_the_dynamic_planners_prediction_is_what_the_dubins_vehicle_senses(r_c):
    """The vehicle path model's footprint centres per step (what eq. 5.2 is evaluated on)
    and the Dubins vehicle flying the waypoints it is handed cover the same cells over the
    horizon (D66: the replica of its guidance is within a metre or two)."""
    shared = []
    for i in range(6):
        rng = np.random.default_rng(i)
        state = evasive_state(rng, 2 * math.pi * i / 6)
        planner = DynamicPlanner(Schedule(400, 0.3, 0.003), rng, turn_radius=r_c)
        plan = planner.plan(state)
        model = PlanModel.from_state(state, 0.0, turn_radius=r_c)
        seq = np.array(planner._previous[2])
        predicted = joint_cells(seq[None, :], np.array([len(seq)]), model.cand_x,
                                model.cand_y, model.xs, model.ys, model.ths, r_c, model.H,
                                model.step, model.h, model.nx, model.ny, model.k)[:, 0]
        vehicle = DubinsVehicle(SPEED, r_c)
        vehicle.reset(*state.positions[0], state.headings[0])
        vehicle.follow(plan.paths[0])
        real = GRID.sensing_centres(vehicle.forecast(DT, model.H))
        a = set(GRID.footprint_union(predicted).tolist())
        b = set(GRID.footprint_union(real).tolist())
        shared.append(len(a & b) / max(len(a | b), 1))
        # and the plan's value is eq. 5.2 along the predicted centres
        objective = DynamicObjective(model, state.maps, state.step)
        assert plan.value == pytest.approx(objective(seq))
    assert min(shared) >= 0.9 and np.mean(shared) >= 0.95


def test_r_c_to_zero_gives_the_agile_dynamic_values_and_plans():
    """With a tiny radius every sequence has the agile model's footprint centres and value
    (eq. 5.2), and the annealing from the same start and draws finds the same plan."""
    from ssm.planners import kernels

    for i in range(4):
        state = evasive_state(np.random.default_rng(10 + i), 0.7 * i)
        agile = DynamicObjective(PlanModel.from_state(state, 0.0), state.maps, state.step)
        tiny = DynamicObjective(PlanModel.from_state(state, 0.0, turn_radius=1e-6),
                                state.maps, state.step)
        rng = np.random.default_rng(i)
        for _ in range(30):
            seq = rng.integers(0, agile.model.n_cand, rng.integers(1, 10)).astype(np.int64)
            assert tiny(seq) == agile(seq)
        seq0 = agile.model.nearest_tour()
        runs = []
        for objective in (agile, tiny):
            kernels.seed(i)
            runs.append(objective.anneal([seq0], Schedule(600, 0.3, 0.003)))
        (a_seq,), a_value = runs[0]
        (t_seq,), t_value = runs[1]
        assert t_value == a_value and list(t_seq) == list(a_seq)


def test_vehicle_is_the_default_path_model_of_a_turning_pursuer(tmp_path):
    base = load_scenario(CASE)
    assert base.planner.path_model == "agile"  # the kinematic vehicle: the thesis's
    dubins = load_scenario(CASE, {"agents.vehicle": "dubins", "agents.turn_radius": 20.0})
    assert dubins.planner.path_model == "vehicle"
    pattern = load_scenario(CASE, {"agents.vehicle": "dubins", "agents.turn_radius": 20.0,
                                   "planner.name": "fixed_pattern"})
    assert pattern.planner.path_model == "agile"
