"""Thesis Fig. 4.19 (two known targets, p_s = 0.8, chapter 4 case study): what the three
planners measurably do under the planning model (issue 49 item 4; docs/chapter4.md
"Fig. 4.19", docs/decisions.md D77).

The thesis says FSOA follows one target (1.70), the hybrid visits both then follows one
(1.76), the reactive policy goes back and forth (1.92). Under this model:

* holding one fresh target is worth 1 + mean B*(1..50) = 1.706 (the thesis's 1.70);
* FSOA goes back and forth up to 36 m spacing and holds one target from 40 m;
* the reactive valuation adds only ~0.015-0.02 to the same back-and-forth route (the
  thesis needs >= 0.22), so the three-way split appears only in a narrow window
  (e.g. 41 m, off-axis, UAV in the middle), where the hybrid ties FSOA and the reactive
  planner's lead is mostly the optimism of maximising a 16-rollout estimate.
"""

from pathlib import Path

import numpy as np
import pytest

import ssm
from ssm.planners import make_planner
from ssm.planners.base import KnownTarget, PlanningState
from ssm.planners.model import PlanModel
from ssm.planners.policies import FSOA, REACTIVE
from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
from ssm.simulation import MissionLoop

ROOT = Path(ssm.__file__).resolve().parents[1]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"
DOC = apply_overrides(load_toml(CASE_STUDY), {"targets.p_stay": 0.8})
SCENARIO = scenario_from_dict(DOC)
LOOP = MissionLoop(SCENARIO, seed=1)
GRID = LOOP.grid
THR = SCENARIO.belief.loss_threshold
SEEDS = range(10)

# target cells (column, row) on the 25 x 25 grid of 4 m cells; the UAV halfway between
ROW = {28: ((7, 12), (14, 12)), 32: ((7, 12), (15, 12)), 36: ((7, 12), (16, 12)),
       40: ((7, 12), (17, 12)), 44: ((7, 12), (18, 12))}
OFF_AXIS_41 = ((7, 10), (16, 15))  # 36 m east, 20 m north: 41.2 m apart


def two_known_targets(cells, p_unknown=1e-6) -> PlanningState:
    (a, b) = (GRID.index(*c) for c in cells)
    uav = (GRID.centres[a] + GRID.centres[b]) / 2
    return PlanningState(
        time=0.0, grid=GRID, dt=0.2, horizon=10.0, speed=20.0,
        positions=np.array([uav]), headings=np.array([0.0]),
        p_unknown=np.full(GRID.n_cells, p_unknown),
        known=(KnownTarget(0, a, 0.0, 1.0), KnownTarget(1, b, 0.0, 1.0)),
        degrade=LOOP.targets.degrade)


def planner(name: str, seed: int):
    scenario = scenario_from_dict(apply_overrides(DOC, {"planner.name": name}))
    return make_planner(scenario, GRID, np.random.default_rng(seed))


def visits(state: PlanningState, points: np.ndarray) -> list[int]:
    """The known targets whose x_hat the footprint covers, step by step along the flown
    polyline (V_p dT per step, H steps), runs collapsed: [0, 1, 0, ...]."""
    step, H = state.speed * state.dt, state.horizon_steps
    legs = np.hypot(*np.diff(points, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(legs)])
    out: list[int] = []
    for u in range(1, H + 1):
        s = min(u * step, cum[-1])
        i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(legs) - 1)
        f = 0.0 if legs[i] == 0 else (s - cum[i]) / legs[i]
        x, y = points[i] + f * (points[i + 1] - points[i])
        ci, cj = int(x // GRID.h), int(y // GRID.h)
        for kt in state.known:
            ti, tj = kt.cell % GRID.nx, kt.cell // GRID.nx
            if abs(ti - ci) <= GRID.k and abs(tj - cj) <= GRID.k and (not out or out[-1] != kt.target):
                out.append(kt.target)
    return out


def pattern(state, plan) -> str:
    v = visits(state, plan.paths[0].points)
    return {0: "none", 1: "one", 2: "both-then-one"}.get(len(v), "back-and-forth")


def sequence_of(model: PlanModel, plan) -> np.ndarray:
    """The plan's candidate sequence (a target's cell is its monitoring vertex here: no
    target of these states sits on a search cell)."""
    targets = {int(c): t for c, t in zip(model.cand_cell[model.cand_kind >= 0], model.targets)}
    return np.array([model.candidate_of(c, targets.get(c)) for c in plan.info["cells"][0]],
                    dtype=np.int64)


def route_values(state, route):
    """(FSOA value, reactive value with 20000 fresh rollouts) of a candidate sequence."""
    model = PlanModel.from_state(state, THR)
    mon = model.monitoring_candidates()
    seq = np.array([mon[i] for i in route], dtype=np.int64)
    u = model.rollout_uniforms(np.random.default_rng(2024), 20000)
    return model.value(seq, FSOA), model.value(seq, REACTIVE, u)


def test_holding_one_fresh_target_is_worth_the_thesis_1_70():
    state = two_known_targets(ROW[40])
    hold, _ = route_values(state, [0])
    b = np.asarray(LOOP.targets.degrade)
    assert hold == pytest.approx(1.0 + b[1:51].mean(), abs=2e-3)  # 1.7058
    assert 1.70 <= hold < 1.71


@pytest.mark.parametrize(("spacing", "expected"), [(28, "back-and-forth"), (32, "back-and-forth"),
                                                   (36, "back-and-forth"), (40, "one"),
                                                   (44, "one")])
def test_fsoa_switches_from_back_and_forth_to_one_target_between_36_and_40_m(spacing, expected):
    state = two_known_targets(ROW[spacing])
    patterns = [pattern(state, planner("fsoa", s).plan(state)) for s in range(5)]
    assert patterns.count(expected) >= 4, patterns


@pytest.mark.parametrize("cells", [ROW[28], ROW[36], ROW[40], OFF_AXIS_41])
def test_reacting_to_a_loss_adds_little_to_a_back_and_forth_route(cells):
    state = two_known_targets(cells)
    hold, _ = route_values(state, [0])
    f, r = route_values(state, [0, 1])  # complemented: 0, 1, 0, 1, ...
    assert 0.005 < r - f < 0.03, (f, r)  # measured 0.012-0.019; the thesis needs >= 0.22
    # with the known targets' part <= 1 each and a lost target worth 0 under both policies,
    # the gain is at most 2 - r: the thesis's 1.92 would need FSOA's value of its route >= 1.84
    assert f >= 2 * r - 2
    if cells == ROW[40]:
        assert f < hold and r < hold  # at 40 m holding one target wins under both valuations


@pytest.mark.parametrize("spacing", [28, 40])
def test_reactive_value_is_not_below_fsoa_on_average(spacing):
    # per seed it can be (28 m, seed 4: 1.735 against 1.801): the 16-rollout estimate is noisy
    state = two_known_targets(ROW[spacing])
    fsoa = np.mean([planner("fsoa", s).plan(state).value for s in SEEDS])
    reactive = np.mean([planner("reactive", s).plan(state).value for s in SEEDS])
    assert reactive >= fsoa


def test_off_axis_41_m_shows_the_thesis_split_but_only_by_estimation_noise():
    state = two_known_targets(OFF_AXIS_41)
    plans = {n: [planner(n, s).plan(state) for s in SEEDS] for n in ("fsoa", "hybrid", "reactive")}
    pats = {n: [pattern(state, p) for p in ps] for n, ps in plans.items()}
    vals = {n: float(np.mean([p.value for p in ps])) for n, ps in plans.items()}
    assert pats["fsoa"].count("one") == len(SEEDS), pats["fsoa"]
    assert pats["hybrid"].count("both-then-one") >= 6, pats["hybrid"]  # measured 9/10
    assert pats["reactive"].count("back-and-forth") >= 6, pats["reactive"]  # measured 7/10
    # the thesis's order FSOA < hybrid < reactive holds, but the hybrid only ties FSOA ...
    assert vals["fsoa"] <= vals["hybrid"] < vals["fsoa"] + 0.005, vals
    assert vals["reactive"] > vals["hybrid"] + 0.03, vals  # measured 1.765 against 1.705
    # ... and a fresh estimate of the reactive planner's own routes is no better than holding
    # one target: its lead is the optimism of maximising a 16-rollout estimate
    model = PlanModel.from_state(state, THR)
    u = model.rollout_uniforms(np.random.default_rng(7), 2000)
    fresh = np.mean([model.value(sequence_of(model, p), REACTIVE, u) for p in plans["reactive"]])
    assert fresh < vals["fsoa"] + 0.01, (fresh, vals)  # measured 1.700 against 1.705
