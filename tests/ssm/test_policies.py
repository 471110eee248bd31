"""The chapter 4 planners: the planning model against an independent simulation, Theorems 4.5
and 4.7 as statistical tests, and bad parameters (Fig. 4.19: test_fig_4_19.py)."""

import math
from pathlib import Path

import numpy as np
import pytest

from ssm.cli import main
from ssm.planners import kernels, make_planner
from ssm.planners.base import PlanningState
from ssm.planners.model import PlanModel
from ssm.planners.policies import (
    FSOA,
    BranchState,
    ReactivePlanner,
    Schedule,
    hybrid_value,
)
from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
from ssm.simulation import MissionLoop

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"


def mission_state(seed: int, steps: int, p_stay: float = 0.8) -> tuple[PlanningState, float]:
    """A realistic belief state: the case study flown by the greedy baseline for a while."""
    doc = apply_overrides(load_toml(CASE_STUDY), {"targets.p_stay": p_stay,
                                                  "time.duration": 60.0})
    loop = MissionLoop(scenario_from_dict(doc), seed=seed)
    loop.start()
    for _ in range(steps):
        if loop.step():
            loop.replan("test")
    return loop.planning_state("test"), loop.scenario.belief.loss_threshold


def random_sequence(model: PlanModel, rng: np.random.Generator) -> np.ndarray:
    """A base trajectory mixing search and monitoring vertices."""
    n = int(rng.integers(2, 7))
    seq = list(rng.integers(0, model.n_cand, size=n))
    search = model.n_cand - model.n_known
    for lam in range(model.n_known):  # every known target monitored at least once
        seq.insert(int(rng.integers(0, len(seq) + 1)), search + lam)
    return np.array(seq, dtype=np.int64)


# ------------------------------------------------- FSOA vs an independent brute force


def brute_force_fsoa(model: PlanModel, seq: np.ndarray, rng: np.random.Generator,
                     runs: int) -> np.ndarray:
    """Closed-loop rollouts of the fixed trajectory under the planning model, written from
    the model's definition (positions by arc-length interpolation, Python sets for the
    covered cells, every detection and check sampled)."""
    pts, _, _ = model.vertices(seq)
    poly = np.vstack([[model.x0, model.y0], pts])
    cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))))
    s = np.minimum(np.arange(1, model.H + 1) * model.step, cum[-1])
    xs, ys = np.interp(s, cum, poly[:, 0]), np.interp(s, cum, poly[:, 1])
    cells = [(min(max(int(x // model.h), 0), model.nx - 1),
              min(max(int(y // model.h), 0), model.ny - 1)) for x, y in zip(xs, ys)]

    def b(age: int) -> float:
        return float(model.bstar[min(age, len(model.bstar) - 1)])

    def footprint(i: int, j: int) -> set[int]:
        return {jj * model.nx + ii
                for jj in range(max(0, j - model.k), min(model.ny, j + model.k + 1))
                for ii in range(max(0, i - model.k), min(model.nx, i + model.k + 1))}

    covered0 = set(np.flatnonzero(model.covered0).tolist())
    new_mass, seen = [], set(covered0)
    for i, j in cells:
        fresh = footprint(i, j) - seen
        seen |= fresh
        new_mass.append(sum(model.pu[c] for c in fresh))
    out = np.empty(runs)
    for r in range(runs):
        anchor = [int(a) for a in model.anchor0]
        alive = [True] * model.n_known
        found: list[int] = []
        total = 0.0
        for u, (i, j) in enumerate(cells, start=1):
            if rng.random() < new_mass[u - 1]:
                found.append(u)
            for lam in range(model.n_known):
                if not alive[lam]:
                    continue
                if max(abs(model.ti[lam] - i), abs(model.tj[lam] - j)) <= model.k:
                    if rng.random() < b(u - anchor[lam]):
                        anchor[lam] = u
                    else:
                        alive[lam] = False
            total += sum(b(u - anchor[lam]) for lam in range(model.n_known) if alive[lam])
            total += sum(b(u - f) for f in found)
        out[r] = total / model.H
    return out


@pytest.mark.parametrize("seed", [3, 8, 21])
def test_fsoa_value_is_the_mean_of_brute_force_rollouts(seed):
    state, thr = mission_state(seed, steps=120)
    model = PlanModel.from_state(state, thr)
    rng = np.random.default_rng(seed)
    seq = random_sequence(model, rng)
    exact = model.value(seq, FSOA)
    runs = brute_force_fsoa(model, seq, rng, 4000)
    se = runs.std(ddof=1) / math.sqrt(len(runs))
    assert abs(runs.mean() - exact) <= 4 * se + 1e-9, (runs.mean(), exact, se)


def test_complement_fills_the_horizon_with_the_monitoring_vertices_in_order():
    state, thr = mission_state(5, steps=150)
    model = PlanModel.from_state(state, thr)
    assert model.n_known >= 1
    search = model.n_cand - model.n_known
    own = list(range(min(model.n_known, 2)))
    seq = np.array([search + lam for lam in own], dtype=np.int64)
    pts, kinds, _ = model.vertices(seq)
    poly = np.vstack([[model.x0, model.y0], pts])
    assert np.hypot(*np.diff(poly, axis=0).T).sum() >= model.H * model.step - 1e-9
    assert len(kinds) > len(seq)  # the trajectory alone is shorter than the horizon
    # the complement repeats the monitoring vertices in their original order
    assert list(kinds) == [own[i % len(own)] for i in range(len(kinds))]


# -------------------------------------------------------------- Theorems 4.7 and 4.5


def states_with_known_targets(count: int) -> list[tuple[PlanModel, np.ndarray]]:
    out, seed = [], 0
    while len(out) < count:
        seed += 1
        state, thr = mission_state(seed, steps=100 + 13 * seed, p_stay=0.7)
        model = PlanModel.from_state(state, thr)
        if model.n_known >= 2:
            out.append((model, random_sequence(model, np.random.default_rng(seed))))
    return out


@pytest.mark.parametrize("case", range(4))
def test_theorem_4_7_reactive_value_at_least_fsoa(case):
    model, seq = states_with_known_targets(4)[case]
    v_f = model.value(seq, FSOA)
    rng = np.random.default_rng(case)
    batches = np.array([model.value(seq, 1, model.rollout_uniforms(rng, 200))
                        for _ in range(20)])
    se = batches.std(ddof=1) / math.sqrt(len(batches))
    assert batches.mean() >= v_f - 3 * se - 1e-12, (batches.mean(), v_f, se)


def _root(model) -> BranchState:
    return BranchState(model.x0, model.y0, 0, model.covered0, model.anchor0, model.alive0,
                       np.zeros(model.H + 1, dtype=np.int64), 0)


@pytest.mark.parametrize("case", range(3))
def test_theorem_4_5_hybrid_value_at_least_fsoa(case):
    """The direct Monte-Carlo mean of eq. 4.14 is >= V_f within its confidence bound, and
    the difference estimator is >= V_f in every single estimate (no clamp: each re-plan
    keeps the best value it sees from chi^r)."""
    model, seq = states_with_known_targets(3)[case]
    v_f = model.value(seq, FSOA)
    rng = np.random.default_rng(100 + case)
    inner = Schedule(20, 0.05, 0.0005)
    direct = np.array([hybrid_value(model, seq, _root(model), 0, 1, (1,), inner, rng,
                                    control_variate=False) for _ in range(300)])
    se = direct.std(ddof=1) / math.sqrt(len(direct))
    assert direct.mean() >= v_f - 3 * se - 1e-12, (direct.mean(), v_f, se)
    diff = np.array([hybrid_value(model, seq, _root(model), 0, 1, (2,), inner, rng)
                     for _ in range(30)])
    assert diff.min() >= v_f - 1e-12, (diff.min(), v_f)
    deeper = [hybrid_value(model, seq, _root(model), 0, 2, (2, 1), Schedule(3, 0.05, 0.0005),
                           rng) for _ in range(3)]  # K = 2
    assert min(deeper) >= v_f - 1e-12, (deeper, v_f)


@pytest.mark.parametrize("case", range(3))
def test_hybrid_difference_estimator_has_the_direct_mean(case):
    """On the same sampled events the two estimators of eq. 4.14 differ by exactly the
    sampled chi^r decomposition minus V_f (the re-planned values cancel), whose mean is 0
    (next test): so with K = 1 they estimate one expectation, the difference one with less
    spread."""
    model, seq = states_with_known_targets(3)[case]
    v_f = model.value(seq, FSOA)
    inner, none = Schedule(20, 0.05, 0.0005), Schedule(0, 1.0, 1.0)
    rng = np.random.default_rng(200 + case)
    draws = model.H * (model.n_known + 1) + 1
    direct, diff = [], []
    for i in range(200):
        u = rng.random((4, draws))
        kernels.seed(i)  # the same re-plans: the annealing's draws come from numba's stream
        d = hybrid_value(model, seq, _root(model), 0, 1, (4,), inner, rng, u,
                         control_variate=False)
        kernels.seed(i)
        c = hybrid_value(model, seq, _root(model), 0, 1, (4,), inner, rng, u)
        kept = hybrid_value(model, seq, _root(model), 0, 1, (4,), none, rng, u,
                            control_variate=False)
        assert d - c == pytest.approx(kept - v_f, abs=1e-12)
        direct.append(d)
        diff.append(c)
    assert np.std(diff) < np.std(direct)


def test_hybrid_decomposition_without_replanning_is_exactly_fsoa():
    """With no re-planning effort (0 inner iterations) every branch continues chi^r: the
    sampled first-event decomposition of eq. 4.14 must average to V_f itself, and the
    difference estimator must return V_f exactly."""
    model, seq = states_with_known_targets(1)[0]
    v_f = model.value(seq, FSOA)
    rng = np.random.default_rng(7)
    none = Schedule(0, 1.0, 1.0)
    samples = np.array([hybrid_value(model, seq, _root(model), 0, 1, (1,), none, rng,
                                     control_variate=False) for _ in range(3000)])
    se = samples.std(ddof=1) / math.sqrt(len(samples))
    assert abs(samples.mean() - v_f) <= 4 * se, (samples.mean(), v_f, se)
    assert hybrid_value(model, seq, _root(model), 0, 1, (4,), none, rng) == pytest.approx(
        v_f, abs=1e-12)


def test_hybrid_replans_are_reused_per_branch_state(monkeypatch):
    """The per-plan memo of re-planned values (D23d): a branch state met again is not
    re-annealed; its kept value is the best of the stored one and V_f(chi_x^r), so with
    every stored value set below V_f(chi_x^r) the difference estimator returns V_f(chi)
    exactly, and every estimate stays >= V_f (Theorem 4.5) for other trajectories too."""
    from ssm.planners import policies

    model, seq = states_with_known_targets(1)[0]
    v_f = model.value(seq, FSOA)
    rng = np.random.default_rng(11)
    inner = Schedule(20, 0.05, 0.0005)
    u = rng.random((6, model.H * (model.n_known + 1) + 1))
    replans: dict = {}
    first = hybrid_value(model, seq, _root(model), 0, 1, (6,), inner, rng, u, True, replans)
    assert first >= v_f - 1e-12 and 1 <= len(replans) <= 6

    def no_annealing(*args):
        raise AssertionError("a recurring branch state was annealed again")

    monkeypatch.setattr(policies, "_best_fsoa", no_annealing)
    again = hybrid_value(model, seq, _root(model), 0, 1, (6,), inner, rng, u, True, replans)
    assert again == first and len(replans) <= 6
    low = dict.fromkeys(replans, -1e9)
    assert hybrid_value(model, seq, _root(model), 0, 1, (6,), inner, rng, u, True,
                        low) == pytest.approx(v_f, abs=1e-12)
    monkeypatch.undo()
    for _ in range(20):  # other trajectories, the memo shared as in one plan's search
        other = random_sequence(model, rng)
        v = hybrid_value(model, other, _root(model), 0, 1, (6,), inner, rng, u, True, replans)
        assert v >= model.value(other, FSOA) - 1e-12


def test_branch_state_key_is_exact():
    model, _ = states_with_known_targets(1)[0]
    root = _root(model)
    assert root.copy().key() == root.key()
    changed = root.copy()
    changed.covered[np.flatnonzero(~changed.covered.astype(bool))[0]] = True
    moved = root.copy()
    moved.x += 1e-9
    later = root.copy()
    later.u += 1
    assert len({root.key(), changed.key(), moved.key(), later.key()}) == 4


def test_hybrid_settings_reach_the_planner():
    doc = apply_overrides(load_toml(CASE_STUDY), {
        "planner.name": "hybrid", "planner.estimator": "direct",
        "planner.start_iterations": 7})
    planner = make_planner(scenario_from_dict(doc), None, np.random.default_rng(0))
    assert (planner.control_variate, planner.start_iterations) == (False, 7)
    default = make_planner(scenario_from_dict(apply_overrides(
        load_toml(CASE_STUDY), {"planner.name": "hybrid"})), None, np.random.default_rng(0))
    assert (default.control_variate, default.start_iterations) == (True, 3000)


# Fig. 4.19 (two known targets): tests/ssm/test_fig_4_19.py


def test_same_seed_same_plan():
    state, thr = mission_state(4, steps=90)
    plans = [ReactivePlanner(Schedule(80, 0.05, 0.0005), thr, np.random.default_rng(9),
                             samples=8).plan(state) for _ in range(2)]
    np.testing.assert_array_equal(plans[0].paths[0].points, plans[1].paths[0].points)
    assert plans[0].value == plans[1].value


# ------------------------------------------------------------------------ bad input


@pytest.mark.parametrize(
    ("planner", "line", "message"),
    [
        ("reactive", "iterations = 0", "planner.iterations = 0 is out of range"),
        ("reactive", "samples = 2.5", "planner.samples = 2.5 has the wrong type"),
        ("fsoa", "iterations = 10.0", "planner.iterations = 10.0 is a float, not an integer"),
        ("fsoa", "t_start = -1.0", "planner.t_start = -1.0 is out of range"),
        ("fsoa", "t_end = 0.5", "planner.t_end = 0.5 is above planner.t_start = 0.05"),
        ("hybrid", "branch_levels = 0", "planner.branch_levels = 0 is out of range"),
        ("hybrid", "branch_samples = [4, 0]", "planner.branch_samples = 0 is out of range"),
        ("hybrid", "branch_levels = 2\nbranch_samples = [4, 2, 1]",
         "has 3 entries for planner.branch_levels = 2"),
        ("hybrid", "inner_iterations = -3", "planner.inner_iterations = -3 is out of range"),
        ("hybrid", "start_iterations = 0", "planner.start_iterations = 0 is out of range"),
        ("hybrid", 'estimator = "exact"', "planner.estimator = 'exact' is not a known value"),
    ],
)
def test_bad_planner_parameters_give_one_line(tmp_path, capsys, planner, line, message):
    text = CASE_STUDY.read_text().replace('name = "greedy"', f'name = "{planner}"\n{line}')
    p = tmp_path / "bad.toml"
    p.write_text(text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err, err


def test_single_agent_planner_refuses_several_agents(tmp_path, capsys):
    text = CASE_STUDY.read_text().replace('name = "greedy"', 'name = "reactive"')
    text = text.replace("[agents]\ncount = 1", "[agents]\ncount = 3")
    p = tmp_path / "many.toml"
    p.write_text(text)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err
    assert "plans for one UAV but agents.count = 3" in err
    # the allowed alternatives are every planner that plans for several agents
    assert "a multi-agent planner (cooperative, greedy, lawnmower, noncooperative)" in err
