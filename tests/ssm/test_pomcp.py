"""The POMCP reference planner (issue 49 item 2, D79): its simulator against values computed
by hand from the belief model, its search, its plans, and its place in the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ssm.grid import Grid
from ssm.planners import make_planner
from ssm.planners.base import KnownTarget, PlanningState
from ssm.planners.pomcp import POMCPPlanner
from ssm.planners.pomcp_kernels import N_HEADINGS, search
from ssm.scenario import load_scenario
from ssm.targets import move_table
from ssm.validation import ConfigError

CASE = "examples/chapter4_case_study.toml"
GRID = Grid(25, 25, 4.0, 2)  # the case study's 100 m arena, footprint 5 x 5 cells


def _state(known=(), p_unknown=None, position=(50.0, 50.0), degrade=None) -> PlanningState:
    pu = np.zeros(GRID.n_cells) if p_unknown is None else p_unknown
    d = np.linspace(1.0, 0.0, 60) if degrade is None else degrade
    return PlanningState(time=0.0, grid=GRID, dt=0.2, horizon=10.0, speed=20.0,
                         positions=np.array([position]), headings=np.zeros(1), p_unknown=pu,
                         known=tuple(known), degrade=d)


def _root(planner_args, state, sims, depth=10, leg=5):
    """The kernel's root statistics for ``state`` (as POMCPPlanner.plan calls it), over
    ``depth`` legs of ``leg`` steps."""
    p_stay, n_targets, p_fn, thr = planner_args
    ages = np.array([round(k.age / state.dt) for k in state.known], dtype=np.int64)
    d = np.asarray(state.degrade, float)
    bstar = np.where(d >= thr, d, 0.0)
    table = move_table(GRID, p_stay)
    cells = np.array([k.cell for k in state.known], dtype=np.int64)
    pu_cdf = np.cumsum(state.p_unknown)
    n_unknown = max(n_targets - len(cells), 0) if pu_cdf[-1] > 0 else 0
    x0, y0 = state.positions[0]
    return search(sims, depth, leg, leg, float(x0), float(y0), 4.0, GRID.h, GRID.nx, GRID.ny, GRID.k,
                  100.0, 100.0, cells, np.ones(len(cells), dtype=np.bool_), ages, n_unknown,
                  pu_cdf, table.dest, table.cumulative, bstar, p_fn, 0.5, 7)


def test_a_held_target_is_worth_its_belief_every_step_and_one_left_behind_its_decay():
    """One leg of 50 steps, p_s = 1 (the target never moves), perfect sensor, one target
    known at the UAV's own cell: flying to its x_hat keeps it detected, worth B*(0) = 1 every
    step; flying east it is re-detected for two steps (the footprint reaches 2 cells = 8 m),
    then ages 1, 2, ... with B* (zero below the loss threshold) -- computed here by hand."""
    cell = GRID.cell_at(50.0, 50.0)
    degrade = np.linspace(1.0, 0.0, 60)
    st = _state([KnownTarget(0, cell, 0.0, 1.0)], degrade=degrade)
    visits, values, path, nodes, _ = _root((1.0, 1, 0.0, 0.05), st, 900, depth=1, leg=50)
    monitor = N_HEADINGS + 0
    assert values[monitor] == pytest.approx(1.0, abs=1e-12)
    bstar = np.where(degrade >= 0.05, degrade, 0.0)
    s = np.arange(1, 51)
    east = np.where(s <= 2, 1.0, bstar[np.maximum(s - 2, 0)]).mean()
    assert values[0] == pytest.approx(east, abs=1e-12)
    # west the same by symmetry (the UAV at the cell's centre); every action was tried
    assert values[4] == pytest.approx(east, abs=1e-12)
    assert np.all(visits[: N_HEADINGS + 1] > 0) and visits.sum() == 900
    assert path[0] == monitor and nodes >= 2


def test_with_no_known_target_it_heads_for_the_unknown_mass():
    """All of P_u in the north-east corner, the UAV in the south-west: the first leg is the
    north-east heading (45 deg, action 1)."""
    pu = np.zeros(GRID.n_cells)
    for x in (86.0, 90.0, 94.0):
        for y in (86.0, 90.0, 94.0):
            pu[GRID.cell_at(x, y)] = 1.0 / 9.0
    st = _state(p_unknown=pu, position=(10.0, 10.0))
    visits, values, path, _, _ = _root((0.8, 1, 0.0, 0.05), st, 3000)
    assert path[0] == 1, (visits, values)


def test_plans_are_reproducible_inside_the_arena_and_say_what_they_monitor():
    cell = GRID.cell_at(70.0, 30.0)
    pu = np.full(GRID.n_cells, 2.0 / GRID.n_cells)
    st = _state([KnownTarget(3, cell, 1.0, 0.8)], p_unknown=pu, position=(20.0, 80.0))
    plans = [POMCPPlanner(500, 0.5, None, 0.8, 3, 0.05, 0.05, np.random.default_rng(11)).plan(st)
             for _ in range(2)]
    a, b = plans
    np.testing.assert_array_equal(a.paths[0].points, b.paths[0].points)
    assert a.value == b.value and a.info["simulations"] == 500
    pts = a.paths[0].points
    assert np.all(np.isfinite(pts)) and np.all((pts >= 0.0) & (pts <= 100.0))
    np.testing.assert_array_equal(pts[0], [20.0, 80.0])
    # ten legs of 5 steps of 4 m: the plan covers the horizon (at most 200 m of flight)
    assert np.hypot(*np.diff(pts, axis=0).T).sum() <= 200.0 + 1e-9
    assert set(a.info["monitors"][0]) <= {3}
    assert 0.0 <= a.value <= 3.0


def test_the_registry_makes_it_from_the_scenario_and_refuses_what_it_cannot_plan():
    s = load_scenario(CASE, {"planner.name": "pomcp", "planner.simulations": 200,
                             "sensor.model": "imperfect"})
    p = make_planner(s, GRID, np.random.default_rng(0))
    assert isinstance(p, POMCPPlanner)
    assert (p.simulations, p.exploration, p.n_targets, p.false_negative, p.p_stay) == (
        200, 0.05, 5, 0.05, 0.8)
    with pytest.raises(ConfigError, match=r"planner.simulations = 0 is out of range; allowed: an integer in \[1, 10000000\]"):
        load_scenario(CASE, {"planner.name": "pomcp", "planner.simulations": 0})
    with pytest.raises(ConfigError, match="pomcp"):
        load_scenario("examples/chapter5_case_study.toml", {"planner.name": "pomcp"})
    with pytest.raises(ValueError, match="at most 62 targets"):
        POMCPPlanner(10, 0.5, None, 0.8, 63, 0.0, 0.05, np.random.default_rng(0))


def test_a_mission_with_it_is_seeded_and_its_estimate_is_a_reward_per_step():
    import ssm

    s = load_scenario(CASE, {"planner.name": "pomcp", "planner.simulations": 300,
                             "time.duration": 40.0})
    a, b = ssm.run(s, seed=3), ssm.run(s, seed=3)
    assert a.summary["average_reward"] == b.summary["average_reward"]
    assert 0.0 <= a.summary["average_reward"] <= 5.0
    assert math.isfinite(a.summary["average_reward"])
