"""Issue 5: the dynamic guaranteed-search planner (section 5.5)."""

from pathlib import Path

import numpy as np
import pytest

from ssm.cli import main
from ssm.grid import Grid
from ssm.occupancy import (
    OccupancyMaps,
    occupancy_model,
    path_value,
    planned_cells,
    uncertainty_trajectory,
)
from ssm.planners import PLANNERS
from ssm.planners.dynamic import DynamicPlanner, EvasivePlanningState
from ssm.planners.evasive_kernels import joint_cells
from ssm.planners.model import PlanModel
from ssm.planners.policies import Schedule
from ssm.scenario import load_scenario
from ssm.validation import ConfigError
from ssm.vehicle import WaypointPath

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter5_case_study.toml"
GRID = Grid(20, 20, 4.0, 2)


def state(seed=0, n=5, speed=2.5, grow=40, x0=(10.0, 70.0), step=0):
    """A planning state with maps grown for ``grow`` steps from random cells."""
    rng = np.random.default_rng(seed)
    model = occupancy_model(GRID, speed, 0.2)
    maps = OccupancyMaps.at_cells(model, rng.choice(GRID.n_cells, size=n, replace=False))
    for t in range(1, grow + 1):
        maps.predict(t)
    return EvasivePlanningState(
        time=step * 0.2, grid=GRID, dt=0.2, horizon=10.0, speed=20.0,
        positions=np.array([x0]), headings=np.zeros(1),
        p_unknown=maps.maps.any(axis=0).astype(float), known=(), degrade=np.ones(1),
        maps=maps, step=step,
    )


def planner(iterations=300, seed=1):
    return DynamicPlanner(Schedule(iterations, 5.0, 0.05), np.random.default_rng(seed))


def test_registered_and_no_longer_pending():
    for name in ("dynamic", "fixed_pattern"):
        assert name in PLANNERS
        assert PLANNERS[name].targets == ("evasive",) and PLANNERS[name].single_agent


def test_path_cells_match_the_kinematic_sampling():
    st = state()
    model = PlanModel.from_state(st, 0.0)
    rng = np.random.default_rng(5)
    for _ in range(20):
        seq = rng.integers(model.n_cand, size=rng.integers(1, 9)).astype(np.int64)
        cells = joint_cells(seq[None, :], np.array([len(seq)]), model.cand_x, model.cand_y,
                            model.xs, model.ys, model.ths, 0.0, model.H, model.step, model.h,
                            model.nx, model.ny, model.k)[:, 0]
        pts, _, _ = model.vertices(seq)
        path = WaypointPath(np.vstack([[model.x0, model.y0], pts]), 20.0)
        assert (cells == planned_cells(GRID, [path], 0.2, model.H)[:, 0]).all()


def test_plan_value_is_the_section_5_3_1_objective_of_its_path():
    st = state(step=7)
    plan = planner().plan(st)
    cells = planned_cells(GRID, plan.paths, 0.2, 50)
    e = uncertainty_trajectory(st.maps, cells, 7)
    assert plan.value == pytest.approx(path_value(e, 0.2, 10.0))
    assert plan.value < 0 and plan.info["planner"] == "dynamic"
    # the returned path stops at the vertex the vehicle heads for when the horizon ends
    legs = np.hypot(*np.diff(plan.paths[0].points, axis=0).T)
    assert legs[:-1].sum() < 50 * 4.0


def test_annealing_improves_on_its_first_trajectory_and_effort_helps():
    gains = []
    for seed in range(4):
        st = state(seed=seed)
        model = PlanModel.from_state(st, 0.0)
        first = DynamicPlanner.objective(model, st.maps, 0)(model.nearest_tour())
        low = planner(20, seed).plan(st).value
        high = planner(1500, seed).plan(st).value
        assert low >= first - 1e-9 and high >= first - 1e-9
        gains.append(high - low)
    assert np.mean(gains) >= 0


def test_same_seed_same_plan():
    st = state(seed=3)
    a, b = planner(seed=9).plan(st), planner(seed=9).plan(st)
    assert a.value == b.value and np.array_equal(a.paths[0].points, b.paths[0].points)


def test_needs_occupancy_maps_and_one_agent():
    st = state()
    with pytest.raises(ValueError, match="occupancy maps"):
        planner().plan(EvasivePlanningState(**{**st.__dict__, "maps": None}))
    two = EvasivePlanningState(**{**st.__dict__, "positions": np.zeros((2, 2))})
    with pytest.raises(ValueError, match="one agent"):
        planner().plan(two)


@pytest.mark.parametrize("key, value", [
    ("iterations", 0), ("iterations", -5), ("iterations", 2.5), ("iterations", '"many"'),
    ("t_start", 0), ("t_start", -1.0), ("t_end", 0), ("t_end", 10.0),
])
def test_bad_parameters_are_one_line_errors(tmp_path, capsys, key, value):
    text = CASE.read_text().replace('name = "dynamic"', f'name = "dynamic"\n{key} = {value}')
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_scenario(p)
    assert "\n" not in str(exc.value) and f"planner.{key}" in str(exc.value)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"planner.{key}" in err


def test_the_planner_plans_from_known_and_uniform_priors():
    for prior in ("known", "uniform"):
        s = load_scenario(CASE, {"targets.prior": prior, "time.duration": 4.0,
                                 "output.figures": False, "planner.iterations": 100})
        from ssm.runner import run_mission

        summary = run_mission(s).summary
        assert summary["status"] == "completed"
        if prior == "uniform":
            assert summary["average_uncertainty"] > 5 * 300  # maps start everywhere
