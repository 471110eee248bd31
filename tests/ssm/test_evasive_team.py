"""Chapter 6 against evasive targets (section 6.3): joint fixed paths of several pursuers,
the non-cooperative baseline, and the joint objective's union footprint."""

import math
from pathlib import Path

import numpy as np
import pytest

from ssm.evasive_targets import EvasiveTargets
from ssm.planners.dynamic import DynamicObjective, DynamicPlanner, JointDynamicPlanner
from ssm.planners.model import PlanModel
from ssm.planners.policies import Schedule
from ssm.scenario import load_scenario
from ssm.simulation import MissionLoop
from ssm.vehicle import WaypointPath
from tests.ssm._missions import run_to_end

ROOT = Path(__file__).resolve().parents[2]
CASE = ROOT / "examples" / "chapter6_evasive_case_study.toml"
RANDOM_CASE = ROOT / "examples" / "chapter6_random_case_study.toml"
FAST = {"planner.iterations": 300, "time.duration": 30.0, "output.figures": False}


def mission(planner: str, seed: int, **over):
    return run_to_end(MissionLoop(load_scenario(CASE, {"planner.name": planner, **FAST, **over}),
                                  seed=seed))


def test_cooperative_pursuers_keep_less_uncertainty_than_independent_ones():
    diffs = []
    for seed in range(1, 7):
        coop = mission("cooperative", seed)
        alone = mission("noncooperative", seed)
        assert isinstance(coop.targets, EvasiveTargets) and len(coop.plan.paths) == 3
        diffs.append(coop.summary(0.0)["average_uncertainty"]
                     - alone.summary(0.0)["average_uncertainty"])
    d = np.array(diffs)
    assert d.mean() + 2.57 * d.std(ddof=1) / math.sqrt(len(d)) < 0, d  # 99 % one-sided


def test_joint_plan_is_never_worse_than_the_pursuers_planning_alone():
    loop = mission("cooperative", 3, **{"time.duration": 10.0})
    state = loop.planning_state("test")
    plan = JointDynamicPlanner(Schedule(200, 5.0, 0.05), np.random.default_rng(2)).plan(state)
    assert plan.value >= plan.info["independent_value"]


def test_independent_start_setting_reaches_the_evasive_joint_planner():
    """``planner.independent_start = false`` drops the pursuers' own plans as a start for
    evasive targets too (it was accepted and ignored)."""
    from ssm.planners import make_planner

    loop = mission("cooperative", 3, **{"time.duration": 10.0})
    state = loop.planning_state("test")
    for flag in (True, False):
        s = load_scenario(CASE, {**FAST, "planner.independent_start": flag})
        planner = make_planner(s, loop.grid, np.random.default_rng(2))
        assert ("independent_value" in planner.plan(state).info) is flag


@pytest.mark.parametrize(("seed", "steps"), [(3, 40), (6, 90), (9, 140), (12, 60)])
def test_theorem_6_2_for_evasive_targets_on_an_independent_evaluation(seed, steps):
    """Theorem 6.2 with evasive targets: the joint fixed paths are worth at least the
    pursuers' own single-pursuer paths flown together (their footprints' union clearing the
    maps, no area counted twice). Both are valued here by the set-based occupancy evolution
    of :mod:`ssm.occupancy` (not the planner's compiled kernel) along the paths as flown,
    which must also give the values the planner reports."""
    from ssm.occupancy import path_value, planned_cells, uncertainty_trajectory

    loop = MissionLoop(load_scenario(CASE, {**FAST, "time.duration": 40.0}), seed=seed)
    loop.start()
    for _ in range(steps):
        if (trigger := loop.step()) and not loop.done:
            loop.replan(trigger)
    state = loop.planning_state("test")
    plan = JointDynamicPlanner(Schedule(2000, 0.3, 0.003), np.random.default_rng(seed),
                               independent=Schedule(300, 0.3, 0.003)).plan(state)
    model = PlanModel.from_state(state, 0.0, agents=(0, 1, 2))
    horizon = round(state.horizon / state.dt)

    def value(paths):
        cells = planned_cells(state.grid, paths, state.dt, horizon)
        return path_value(uncertainty_trajectory(state.maps, cells, state.step), state.dt,
                          state.horizon)

    alone = []
    for a, seq in enumerate(plan.info["independent_candidates"]):
        solo = model.for_agent(a)
        pts, _, _ = solo.vertices(np.array(seq, dtype=np.int64))
        alone.append(WaypointPath(np.vstack([[solo.x0, solo.y0], pts]), state.speed))
    assert value(plan.paths) == pytest.approx(plan.value, abs=1e-9)
    assert value(alone) == pytest.approx(plan.info["independent_value"], abs=1e-9)
    assert value(plan.paths) >= value(alone)


def test_joint_objective_of_identical_routes_is_the_single_pursuers():
    """Two pursuers on one route clear what one clears (the union footprint)."""
    loop = MissionLoop(load_scenario(CASE, {**FAST, "agents.count": 2,
                                            "agents.start": [[30.0, 30.0], [30.0, 30.0]]}),
                       seed=4)
    loop.start()
    state = loop.planning_state("test")  # at t = 0, both at the same start
    model = PlanModel.from_state(state, 0.0, agents=(0, 1))
    seq = model.for_agent(0).nearest_tour()
    joint = DynamicObjective(model, state.maps, state.step)
    single = DynamicPlanner.objective(model.for_agent(0), state.maps, state.step)
    assert np.allclose(state.positions[0], state.positions[1])
    assert joint([seq, seq]) == single(seq)
    other = model.for_agent(1).nearest_tour()[::-1].copy()
    assert joint([seq, other]) >= min(single(seq), single(other))


def test_limited_range_pursuers_keep_their_own_maps_and_the_pseudo_agent_scores():
    from ssm.team import TeamPlanning

    loop = MissionLoop(load_scenario(CASE, {**FAST, "agents.comm_range": 30.0,
                                            "time.duration": 20.0}), seed=5)
    assert isinstance(loop.planning, TeamPlanning) and loop.targets.subjective
    loop.start()
    diverged = small = False
    while not loop.done:
        trigger = loop.step()
        if trigger and not loop.done:
            loop.replan(trigger)
            small |= any(len(g) < 3 for g in loop.plan.info["groups"])
        own = [m.maps for m in loop.targets.agent_maps]
        diverged |= any(not np.array_equal(o, loop.targets.maps.maps) for o in own)
        # every pursuer's map holds the pseudo agent's (it saw less, so it rules out less)
        assert all((o | loop.targets.maps.maps).sum() == o.sum() for o in own)
        assert loop.targets.reward_hist[loop.step_index] == -loop.targets.maps.uncertainty().sum()
    assert diverged
    assert small  # some pursuer planned with fewer than all


def test_limited_range_pursuers_replan_one_by_one_and_the_evaders_still_know_every_plan():
    """Under L_c each pursuer replans on its own view (D50): some rounds replan only some
    pursuers, the others fly on along their paths, and the foresight evaders' knowledge of
    every pursuer's future cells stays exact (checked against where the kinematic vehicles
    really are), including for pursuers part-way along an earlier path."""
    for planner in ("cooperative", "noncooperative"):
        loop = MissionLoop(load_scenario(CASE, {**FAST, "planner.name": planner,
                                                "agents.comm_range": 30.0,
                                                "time.duration": 40.0}), seed=4)
        loop.start()
        partial = checked = 0
        while not loop.done:
            paths = list(loop.plan.paths)
            trigger = loop.step()
            ev = loop.targets.evaders
            s = loop.step_index - ev._t_plan
            if 1 <= s <= len(ev._pursuer):
                actual = loop.grid.cells_at(loop.poses[:, :2])
                np.testing.assert_array_equal(np.sort(ev._pursuer[s - 1]), np.sort(actual))
                checked += 1
            if trigger and not loop.done:
                plan = loop.replan(trigger)
                planned = plan.info["planned"]
                partial += len(planned) < 3
                for a in set(range(3)) - set(planned):
                    assert plan.paths[a] is paths[a]
        assert partial > 0 and checked > 100, (planner, partial, checked)


def test_pursuers_sharing_a_joint_plan_fly_as_if_each_had_computed_it():
    """The joint planner starts also from its previous plan (joint_memory); under full
    communication the loop computes each round's plan once and hands it, and the memory of
    it, to every pursuer. Planning separately must give the same mission."""
    over = {"planner.name": "cooperative", **FAST, "time.duration": 15.0}
    shared = run_to_end(MissionLoop(load_scenario(CASE, over), seed=6))
    alone = MissionLoop(load_scenario(CASE, over), seed=6)
    for p in alone.planning.planners:
        p.memo_key = lambda state: None
    run_to_end(alone)
    assert shared.plan.info["shared"] == [False, True, True]
    assert alone.plan.info["shared"] == [False, False, False]
    assert shared.planning.planners[0].previous is not None
    np.testing.assert_array_equal(shared.targets.e_hist, alone.targets.e_hist)
    np.testing.assert_array_equal(shared.track_hist, alone.track_hist)
    for a, b in zip(shared.plan.paths, alone.plan.paths):
        np.testing.assert_array_equal(a.points, b.points)


@pytest.mark.parametrize("case", [CASE, RANDOM_CASE], ids=["evasive", "random"])
@pytest.mark.parametrize("planner", ["cooperative", "noncooperative"])
def test_a_range_that_covers_the_arena_flies_the_unlimited_mission(case, planner):
    """Section 6.5 differs from 6.4 only in the range: with every agent always in range
    (L_c = 1000 m in the 80 m and 100 m arenas) each agent's state is the pseudo agent's, so the
    mission -- who replans when, the paths, the score -- is the one with an unlimited range,
    for both planners and both kinds of target (D52: a non-cooperative pursuer checks its own
    sensor against its own path whatever L_c)."""
    over = {} if case == CASE else {"planner.iterations": 60}

    def fly(comm_range):
        loop = MissionLoop(load_scenario(case, {
            **FAST, **over, "planner.name": planner, "agents.comm_range": comm_range}), seed=4)
        loop.start()
        replans = []
        while not loop.done:
            trigger = loop.step()
            if trigger and not loop.done:
                planned = loop.replan(trigger).info["planned"]
                replans.append((loop.step_index, trigger, planned))
        return loop.targets.reward_hist.copy(), replans, [p.points for p in loop.plan.paths]

    reward_all, replans_all, paths_all = fly(1000.0)
    reward_inf, replans_inf, paths_inf = fly(math.inf)
    assert len(replans_inf) > 3
    assert replans_all == replans_inf
    np.testing.assert_array_equal(reward_all, reward_inf)
    for a, b in zip(paths_all, paths_inf, strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("planner", ["cooperative", "noncooperative"])
def test_limited_range_pursuers_replan_on_what_their_own_plan_did_not_predict(planner):
    """Under L_c = 30 m the pursuers that replan at each step are exactly those whose view
    saw what their plan predicted it would not, or missed what it predicted, or whose T_p
    has passed since their own last plan. The view is computed here from the true target
    cells and the perfect sensor's footprints: a cooperative pursuer's group's sightings
    against the joint plan it made for them (D50); a non-cooperative pursuer's own sensor
    against its own path, so a target only others see triggers nothing (D52)."""
    from ssm.communication import neighbours
    from ssm.evasive_targets import unpredicted
    from ssm.occupancy import planned_cells, predicted_seen

    loop = MissionLoop(load_scenario(CASE, {**FAST, "planner.name": planner,
                                            "agents.comm_range": 30.0,
                                            "time.duration": 40.0}), seed=4)
    assert loop.scenario.sensor.model == "perfect"
    grid, m = loop.grid, loop.scenario.agents.count
    period = loop.scenario.planner.replan_period

    def prediction(a):  # at pursuer a's plan, on its maps
        r = loop.planning.agent_plans[a]
        paths = r.plan.paths if planner == "cooperative" else [r.path]
        cells = planned_cells(grid, paths, loop.dt, loop.targets.horizon_steps)
        return loop.step_index, predicted_seen(loop.targets.agent_maps[a], cells, loop.step_index)

    loop.start()
    made = [prediction(a) for a in range(m)]
    wider_only = partial = 0
    while not loop.done:
        trigger = loop.step()
        k, cells = loop.step_index, grid.cells_at(loop.poses[:, :2])
        groups = neighbours(loop.poses[:, :2], 30.0)
        anyone = grid.in_footprint(loop.targets.true_cells, cells)
        due = set()
        for a, (k0, predicted) in enumerate(made):
            group = grid.in_footprint(loop.targets.true_cells, cells[list(groups[a])])
            seen = group if planner == "cooperative" else grid.in_footprint(
                loop.targets.true_cells, cells[a:a + 1])
            surprise = unpredicted(seen, predicted, k - k0)
            # steps that tell this rule from the next wider one: for a non-cooperative
            # pursuer its group's sightings (D50's rule for it), for a cooperative one
            # everyone's (the mission's rule)
            wider = anyone if planner == "cooperative" else group
            wider_only += surprise is None and unpredicted(wider, predicted, k - k0) is not None
            if surprise is not None or (k - k0) * loop.dt >= period - 1e-9:
                due.add(a)
        assert (trigger is not None) == bool(due), k
        if trigger and not loop.done:
            planned = loop.replan(trigger).info["planned"]
            assert set(planned) == due, k
            partial += len(planned) < m
            for a in planned:
                made[a] = prediction(a)
    assert partial > 5 and wider_only > 10, (partial, wider_only)


def _annealing_state(agents: int, seed: int, steps: int):
    """A pursuer team's planning state after ``steps`` steps of a mission, its model and
    eq. 5.2's objective on it."""
    loop = MissionLoop(load_scenario(CASE, {**FAST, "agents.count": agents,
                                            "time.duration": 40.0}), seed=seed)
    loop.start()
    for _ in range(steps):
        if (trigger := loop.step()) and not loop.done:
            loop.replan(trigger)
    state = loop.planning_state("test")
    model = PlanModel.from_state(state, 0.0, agents=tuple(range(agents)))
    objective = DynamicObjective(model, state.maps, state.step)
    return state, model, objective


@pytest.mark.parametrize(("agents", "seed", "steps"), [(1, 2, 30), (3, 5, 60), (5, 8, 110)])
def test_resumed_eq_5_2_gives_the_annealing_the_same_run(agents, seed, steps):
    """Evolving a candidate from the reference plan's (the last accepted plan evaluated) last
    checkpoint before their cells part gives every candidate the value it has evolved from the
    start: the same best plan, value and number of evaluations, from the same draws."""
    from ssm.planners import evasive_kernels, kernels
    from ssm.planners.model import pack
    from ssm.planners.policies import CAPACITY

    _, model, objective = _annealing_state(agents, seed, steps)
    assert objective.rows.shape[2] == 1  # one word a row: the resumed path
    packed, n = pack([model.for_agent(a).nearest_tour()[:CAPACITY] for a in range(agents)],
                     CAPACITY)
    runs = []
    for resume in (True, False):
        kernels.seed(seed)
        runs.append(evasive_kernels.anneal_dynamic(packed, n, CAPACITY, 4000, 0.3, 0.003,
                                                   *objective._args(), resume))
    (best, n_best, value, evaluations), (best0, n_best0, value0, evaluations0) = runs
    assert list(n_best) == list(n_best0)
    assert all(list(best[a, : n_best[a]]) == list(best0[a, : n_best0[a]])
               for a in range(agents))
    assert value == value0 and evaluations == evaluations0
    assert evaluations > 100  # enough candidates evolved to exercise the checkpoints
    assert objective([best[a, : n_best[a]] for a in range(agents)]) == value


@pytest.mark.parametrize(("agents", "seed", "steps"), [(1, 3, 40), (3, 4, 60), (5, 6, 100)])
def test_early_rejection_changes_no_decision_and_no_draw(agents, seed, steps):
    """Stopping a candidate's evolution once Algorithm 5's test surely rejects it gives the
    run that evolves every candidate to the end: the same best plan and value, and the same
    draws (the generator is where the full run leaves it)."""
    from ssm.planners import evasive_kernels, kernels
    from ssm.planners.model import pack
    from ssm.planners.policies import CAPACITY

    _, model, objective = _annealing_state(agents, seed, steps)
    packed, n = pack([model.for_agent(a).nearest_tour()[:CAPACITY] for a in range(agents)],
                     CAPACITY)
    runs = []
    for early in (True, False):
        for resume in (True, False):
            kernels.seed(seed)
            run = evasive_kernels.anneal_dynamic(packed, n, CAPACITY, 4000, 0.3, 0.003,
                                                 *objective._args(), resume, early)
            runs.append((run, kernels.uniform()))
    (best, n_best, value, _), draw = runs[0]
    for (best0, n_best0, value0, _), draw0 in runs[1:]:
        assert list(n_best) == list(n_best0)
        assert all(list(best[a, : n_best[a]]) == list(best0[a, : n_best0[a]])
                   for a in range(agents))
        assert value == value0 and draw == draw0
    # with and without the checkpoints, the same candidates are stopped at the same steps
    assert runs[0][0][3] == runs[1][0][3] and runs[2][0][3] == runs[3][0][3]


def test_a_candidate_is_rejected_early_only_on_a_bound_its_value_meets():
    """After the early stop the uniform is drawn, the stored bound is at least the value the
    full evolution gives, and Algorithm 5's test rejects that value with that uniform; the
    sums evolved so far are the full evolution's."""
    from ssm.planners import evasive_kernels as ek
    from ssm.planners import kernels

    state, model, objective = _annealing_state(3, 2, 60)
    rows, H = objective.rows, model.H
    rng = np.random.default_rng(5)
    floor = ek._nonempty(rows)
    assert floor == int(np.count_nonzero(state.maps.maps.any(axis=1)))
    stopped = 0
    for trial in range(40):
        cells = rng.integers(0, model.nx * model.ny, size=(H, state.n_agents))
        ws = ek._workspace(rows, state.n_agents, model.k)
        full = np.empty(H, dtype=np.int64)
        assert ek._steps(rows, cells, state.step, objective.tx, model.nx, model.k, full, ws,
                         ek._rule()) == H
        v = -float(full.sum()) / H
        assert full.min() >= floor
        kernels.seed(trial)
        rule = ek._rule(floor, v + float(rng.uniform(0.0, 2.0)), float(rng.uniform(0.01, 1.0)))
        out = np.empty(H, dtype=np.int64)
        done = ek._steps(rows, cells, state.step, objective.tx, model.nx, model.k, out, ws,
                         rule)
        assert list(out[:done]) == list(full[:done])
        if done < H:
            stopped += 1
            assert rule[ek._DRAWN] == 1.0 and rule[ek._BOUND] >= v
            assert not ek._accept(v, rule)
        else:  # ran to the end: the test on the full value decides, with the same draw
            kernels.seed(trial)
            assert ek._accept(v, rule) == kernels.accept(v, rule[ek._V_CUR], 1.0,
                                                         rule[ek._TEMP])
    assert 5 < stopped < 40


def test_restarts_keep_the_best_of_runs_that_share_the_iterations():
    """``restarts = 3`` is three annealing runs of a third of the iterations each, one after
    another on the generator, from the same start; the best of them is the plan (D55)."""
    from ssm.planners import evasive_kernels, kernels
    from ssm.planners.model import pack
    from ssm.planners.policies import CAPACITY

    _, model, objective = _annealing_state(3, 5, 60)
    start = [model.for_agent(a).nearest_tour()[:CAPACITY] for a in range(3)]
    packed, n = pack(start, CAPACITY)
    kernels.seed(17)
    runs = [evasive_kernels.anneal_dynamic(packed, n, CAPACITY, 1000, 0.3, 0.003,
                                           *objective._args()) for _ in range(3)]
    values = [r[2] for r in runs]
    assert len(set(values)) > 1  # the runs end apart, so the choice among them matters
    best, n_best, value, _ = runs[int(np.argmax(values))]
    kernels.seed(17)
    seqs, got = objective.anneal(start, Schedule(3000, 0.3, 0.003), restarts=3)
    assert got == value == max(values)
    assert [list(s) for s in seqs] == [list(best[a, : n_best[a]]) for a in range(3)]
    assert objective.evaluations == sum(r[3] for r in runs)
    with pytest.raises(ValueError, match="restarts = 0; allowed: an integer >= 1"):
        objective.anneal(start, Schedule(3000, 0.3, 0.003), restarts=0)
