"""Chapter 6 for random targets: the joint planner is distributed (equal states give equal
joint plans), beats independent planning (Theorem 6.2), and limited communication keeps the
agents' states apart while the pseudo agent sees everything."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ssm.communication import SubjectiveStates, measure_each, neighbours
from ssm.grid import Grid
from ssm.planners import kernels
from ssm.planners.cooperative import CooperativePlanner, NonCooperativePlanner
from ssm.planners.model import PlanModel
from ssm.planners.policies import REACTIVE, ReactivePlanner, Schedule
from ssm.scenario import apply_overrides, load_toml, scenario_from_dict
from ssm.sensor import SensorModel
from ssm.simulation import MissionLoop
from ssm.targets import move_table
from tests.ssm._missions import run_to_end

ROOT = Path(__file__).resolve().parents[2]
CASE_STUDY = ROOT / "examples" / "chapter4_case_study.toml"
SCHEDULE = Schedule(80, 0.05, 0.0005)


def team_state(seed: int, agents: int, steps: int):
    doc = apply_overrides(load_toml(CASE_STUDY), {"agents.count": agents, "time.duration": 60.0,
                                                  "targets.p_stay": 0.7})
    loop = MissionLoop(scenario_from_dict(doc), seed=seed)
    loop.start()
    for _ in range(steps):
        if loop.step():
            loop.replan("test")
    return loop.planning_state("test")


def test_every_agent_computes_the_same_joint_plan_from_the_same_state_and_history():
    earlier = team_state(3, agents=3, steps=95)
    state = team_state(3, agents=3, steps=120)
    planners = [CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(11), samples=8)
                for _ in range(3)]
    for me, p in enumerate(planners):  # the same previous round in every agent
        p.plan(replace(earlier, self_index=me))
    keys = [p.memo_key(replace(state, self_index=me)) for me, p in enumerate(planners)]
    plans = [p.plan(replace(state, self_index=me)) for me, p in enumerate(planners)]
    assert keys[0] == keys[1] == keys[2]
    for p in plans[1:]:
        assert p.value == plans[0].value
        for a in range(3):
            np.testing.assert_array_equal(p.paths[a].points, plans[0].paths[a].points)
    # an agent with another history remembers another plan: another key, never handed theirs
    fresh = CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(11), samples=8)
    assert fresh.memo_key(state) != keys[0]
    fresh.plan(team_state(8, agents=3, steps=90))
    assert fresh.memo_key(state) != keys[0]


def test_the_previous_joint_plan_is_a_start_mapped_by_agent_id():
    from ssm.planners.policies import _remaining

    state = team_state(3, agents=3, steps=120)
    planner = CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(11), samples=8)
    planner.plan(state)
    prev = planner.previous
    assert prev.agents == (0, 1, 2) and prev.time == state.time
    model = PlanModel.from_state(state, 0.05, agents=(0, 1, 2))
    # no time flown: every route is left whole
    for got, seq in zip(prev.remainder(state.time, model, (0, 1, 2)), prev.seqs):
        np.testing.assert_array_equal(got, seq)
    # agents 2 and 0 only, in that order, 4 s later: each gets its own route's rest
    later = replace(state, time=state.time + 4.0).restricted_to((2, 0))
    assert later.agent_ids == (2, 0)
    sub = PlanModel.from_state(later, 0.05, agents=(0, 1))
    rest = prev.remainder(later.time, sub, later.agent_ids)
    for j, g in enumerate((2, 0)):
        want = _remaining((prev.time, prev.model.for_agent(g), prev.seqs[g]), later.time,
                          sub.for_agent(j))
        np.testing.assert_array_equal(rest[j], want)
        route = np.column_stack([model.cand_x[prev.seqs[g]], model.cand_y[prev.seqs[g]]])
        legs = np.linalg.norm(np.diff(np.vstack([state.positions[g], route]), axis=0), axis=1)
        flown = int((np.cumsum(legs) <= 4.0 * state.speed).sum())
        assert flown > 0 and len(want) == len(route) - flown
    # an agent that was not in the previous plan starts from its nearest tour
    newcomer = replace(later, agents=(2, 7))
    rest = prev.remainder(newcomer.time, sub, newcomer.agent_ids)
    np.testing.assert_array_equal(rest[1], sub.for_agent(1).nearest_tour())
    # long after the horizon nothing is left: no warm start
    assert prev.remainder(state.time + 100.0, model, (0, 1, 2)) is None
    assert len(planner.warm_starts(state, model)) == 1
    planner.warm_start = False
    assert planner.warm_starts(state, model) == []


def test_a_different_state_gives_a_different_seed_and_plan():
    state = team_state(3, agents=2, steps=120)
    moved = replace(state, positions=state.positions + 4.0)
    a = CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(11), samples=8).plan(state)
    b = CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(11), samples=8).plan(moved)
    assert not np.array_equal(a.paths[0].points, b.paths[0].points)


@pytest.mark.parametrize(("seed", "agents"), [(4, 2), (6, 3), (9, 2)])
def test_theorem_6_2_joint_plan_at_least_independent_plans(seed, agents):
    """The joint plan's value >= that of the independently planned single-UAV policies
    flown together with no reward counted twice (Theorem 6.2): by construction under the
    planner's own rollouts, and on fresh rollouts (paired), so it is not an artefact of the
    planner's samples."""
    state = team_state(seed, agents=agents, steps=100 + 10 * seed)
    model = PlanModel.from_state(state, 0.05, agents=tuple(range(agents)))
    coop = CooperativePlanner(Schedule(150, 0.05, 0.0005), 0.05, np.random.default_rng(seed),
                              samples=32).plan(state)
    assert coop.value >= coop.info["independent_value"]
    joint = [np.array(c, dtype=np.int64) for c in coop.info["candidates"]]
    alone = [np.array(c, dtype=np.int64) for c in coop.info["independent_candidates"]]
    mode = REACTIVE if model.n_known else 0
    rng = np.random.default_rng(1000 + seed)
    diffs = []
    for _ in range(15):
        u = model.rollout_uniforms(rng, 100)
        diffs.append(model.joint_value(joint, mode, u) - model.joint_value(alone, mode, u))
    diffs = np.array(diffs)
    se = diffs.std(ddof=1) / math.sqrt(len(diffs))
    assert diffs.mean() >= -3 * se - 1e-12, (diffs.mean(), se)


def test_an_agent_alone_in_range_plans_without_the_independent_start():
    """With one agent in the state (alone within L_c) the joint search is that agent's own
    search, so the independent start, a second search of the same problem, is skipped: the
    plan is the one the planner makes without it."""
    state = replace(team_state(5, agents=3, steps=110), self_index=1).restricted_to((1,))
    plans = [CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(4), samples=8,
                                independent_start=flag).plan(state) for flag in (True, False)]
    assert "independent_value" not in plans[0].info
    assert plans[0].value == plans[1].value
    np.testing.assert_array_equal(plans[0].paths[0].points, plans[1].paths[0].points)
    # with two agents the start is there (Theorem 6.2)
    two = team_state(5, agents=3, steps=110).restricted_to((0, 1))
    plan = CooperativePlanner(SCHEDULE, 0.05, np.random.default_rng(4), samples=8).plan(two)
    assert plan.value >= plan.info["independent_value"]


def _rollout_sum(model: PlanModel, seqs: list[np.ndarray], uniforms: np.ndarray) -> float:
    """kernels.reactive_sum_joint on the agents' flown paths, as evaluate_joint builds them."""
    m, H = model.n_agents, model.H
    cap = 2 * max(len(s) for s in seqs) + 2 * H + 8
    vx, vy = np.empty((m, cap)), np.empty((m, cap))
    vk, vc = np.empty((m, cap), dtype=np.int64), np.empty((m, cap), dtype=np.int64)
    nv = np.array([kernels.build_path(s, len(s), model.cand_x, model.cand_y, model.cand_kind,
                                      model.alive0, model.xs[a], model.ys[a], H * model.step,
                                      vx[a], vy[a], vk[a], vc[a])
                   for a, s in enumerate(seqs)], dtype=np.int64)
    return kernels.reactive_sum_joint(
        model.xs, model.ys, vx, vy, vk, vc, nv, H, model.step, model.h, model.nx, model.ny,
        model.k, model.pu, model.covered0, model.bstar, model.cumb, model.ti, model.tj,
        model.anchor0, model.alive0, uniforms, 0.0, model.cand_x, model.cand_y)


@pytest.mark.parametrize(("seed", "agents"), [(4, 1), (6, 3), (9, 2), (12, 5)])
def test_grouped_rollouts_give_each_rollouts_own_sum_bit_for_bit(seed, agents):
    """Rollouts are flown as one group until their check outcomes part (docs/decisions.md
    D48). A one-rollout call never groups, so the value over 48 rollouts must equal the
    in-order mean of the 48 one-rollout sums exactly, on random joint plans whose rollouts
    part and re-plan (each plan is checked to have several distinct rollouts)."""
    state = team_state(seed, agents=max(agents, 2), steps=100 + 10 * seed)
    model = PlanModel.from_state(state, 0.05, agents=tuple(range(state.n_agents)))
    model = model.for_agent(0) if agents == 1 else model
    assert model.n_known >= 1
    rng = np.random.default_rng(seed)
    u = model.rollout_uniforms(rng, 48)
    parted = 0
    for _ in range(8):
        seqs = [np.concatenate([rng.integers(0, model.n_cand, size=int(rng.integers(1, 6))),
                                model.monitoring_candidates()]).astype(np.int64)
                for _ in range(model.n_agents)]
        for s in seqs:
            rng.shuffle(s)
        singles = [_rollout_sum(model, seqs, u[r:r + 1]) for r in range(len(u))]
        mean = 0.0
        for v in singles:
            mean += v
        assert _rollout_sum(model, seqs, u) == mean / len(u)
        parted += len(set(singles)) > 2
    assert parted >= 4  # the groups did split: the test is not about identical rollouts


def test_noncooperative_agent_plans_alone_and_holds_the_others():
    state = team_state(5, agents=3, steps=90)
    rng = np.random.default_rng(1)
    plan = NonCooperativePlanner(lambda: ReactivePlanner(SCHEDULE, 0.05, rng, 8)).plan(
        replace(state, self_index=1))
    for a in (0, 2):  # the others' entries hold them where they are
        assert np.allclose(plan.paths[a].points, state.positions[a])
    assert len(plan.paths[1].points) >= 2 and not np.allclose(plan.paths[1].points,
                                                              state.positions[1])


def test_joint_mutations_are_the_five_of_sections_4_4_2_and_6_2_4():
    """Each joint mutation adds or prunes one vertex of one agent, replaces one, moves
    vertices without losing any (swap, segment swap), or changes nothing."""
    kernels.seed(3)
    seqs = np.zeros((3, 16), dtype=np.int64)
    n = np.array([4, 3, 5], dtype=np.int64)
    seqs[0, :4], seqs[1, :3], seqs[2, :5] = [1, 2, 3, 4], [5, 6, 7], [8, 9, 10, 11, 12]
    seen = set()
    for _ in range(600):
        before = [seqs[a, : n[a]].tolist() for a in range(3)]
        kernels.mutate_joint(seqs, n, 16, 30)
        after = [seqs[a, : n[a]].tolist() for a in range(3)]
        assert (n >= 1).all() and (n <= 16).all()
        flat_b = sorted(x for part in before for x in part)
        flat_a = sorted(x for part in after for x in part)
        changed = [a for a in range(3) if before[a] != after[a]]
        if flat_a == flat_b:
            seen.add("segment swap" if len(changed) == 2 else "swap or null")
        elif len(flat_a) == len(flat_b) + 1 and len(changed) == 1:
            seen.add("add")
        elif len(flat_a) == len(flat_b) - 1 and len(changed) == 1:
            seen.add("prune")
        else:
            a, = changed
            assert len(before[a]) == len(after[a])
            assert sum(x != y for x, y in zip(before[a], after[a])) == 1
            seen.add("replace")
    assert seen == {"segment swap", "swap or null", "add", "prune", "replace"}


def test_joint_fsoa_equals_brute_force_rollouts_of_two_agents():
    """The joint FSOA value (shared coverage, one check per target and step) against an
    independent simulation of two agents flying their fixed routes."""
    state = team_state(4, agents=2, steps=140)
    model = PlanModel.from_state(state, 0.05, agents=(0, 1))
    rng = np.random.default_rng(4)
    seqs = [rng.integers(0, model.n_cand, size=4) for _ in range(2)]
    exact = model.joint_value(seqs, 0)
    cells = []
    for a in range(2):
        pts, _, _ = model.vertices_from(seqs[a], model.xs[a], model.ys[a])
        poly = np.vstack([[model.xs[a], model.ys[a]], pts])
        cum = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))))
        d = np.minimum(np.arange(1, model.H + 1) * model.step, cum[-1])
        cells.append([(min(max(int(x // model.h), 0), model.nx - 1),
                       min(max(int(y // model.h), 0), model.ny - 1))
                      for x, y in zip(np.interp(d, cum, poly[:, 0]), np.interp(d, cum, poly[:, 1]))])
    seen = set(np.flatnonzero(model.covered0).tolist())
    mass = []
    for u in range(model.H):
        new = set()
        for i, j in (cells[0][u], cells[1][u]):
            new |= {jj * model.nx + ii
                    for jj in range(max(0, j - model.k), min(model.ny, j + model.k + 1))
                    for ii in range(max(0, i - model.k), min(model.nx, i + model.k + 1))}
        fresh = new - seen
        seen |= fresh
        mass.append(sum(model.pu[c] for c in fresh))

    def b(age):
        return float(model.bstar[min(age, len(model.bstar) - 1)])

    runs = []
    for _ in range(4000):
        anchor, alive, found, total = list(model.anchor0), [True] * model.n_known, [], 0.0
        for u in range(1, model.H + 1):
            if rng.random() < mass[u - 1]:
                found.append(u)
            for lam in range(model.n_known):
                if alive[lam] and any(max(abs(model.ti[lam] - i), abs(model.tj[lam] - j))
                                      <= model.k for i, j in (cells[0][u - 1], cells[1][u - 1])):
                    if rng.random() < b(u - anchor[lam]):
                        anchor[lam] = u
                    else:
                        alive[lam] = False
            total += sum(b(u - anchor[lam]) for lam in range(model.n_known) if alive[lam])
            total += sum(b(u - f) for f in found)
        runs.append(total / model.H)
    runs = np.array(runs)
    se = runs.std(ddof=1) / math.sqrt(len(runs))
    assert abs(runs.mean() - exact) <= 4 * se + 1e-9, (runs.mean(), exact, se)


def test_reactive_value_refuses_missing_rollouts():
    state = team_state(4, agents=2, steps=140)
    model = PlanModel.from_state(state, 0.05, agents=(0, 1))
    with pytest.raises(ValueError, match="needs rollout uniforms"):
        model.joint_value([np.array([0]), np.array([1])], REACTIVE)
    no_rows = model.rollout_uniforms(np.random.default_rng(1), 0)
    with pytest.raises(ValueError, match=r"shape \(m >= 1"):
        model.joint_value([np.array([0]), np.array([1])], REACTIVE, no_rows)
    with pytest.raises(ValueError, match="at least one rollout"):  # the kernel itself
        _rollout_sum(model, [np.array([0]), np.array([1])], no_rows)


# ------------------------------------------------------------------ communication


def test_neighbours_within_range():
    pos = np.array([[0.0, 0.0], [20.0, 0.0], [60.0, 0.0]])
    assert neighbours(pos, math.inf) == [(0, 1, 2)] * 3
    assert neighbours(pos, 30.0) == [(0, 1), (0, 1), (2,)]
    assert neighbours(pos, 50.0) == [(0, 1), (0, 1, 2), (1, 2)]


def test_limited_range_states_diverge_and_the_pseudo_agent_sees_everything():
    grid = Grid(25, 25, 4.0, 2)
    table = move_table(grid, 0.8)
    sensor = SensorModel(0.0, 0.0)
    rng = np.random.default_rng(0)
    far = SubjectiveStates(table, 3, grid, 0.05, 2, comm_range=30.0)
    full = SubjectiveStates(table, 3, grid, 0.05, 2, comm_range=math.inf)
    positions = np.array([[10.0, 10.0], [90.0, 90.0]])  # 113 m apart: out of range
    cells = grid.cells_at(positions)
    true_cells = np.array([cells[0], cells[1], grid.cell_at(50.0, 50.0)])
    for states in (far, full):
        ms = measure_each(grid, sensor, true_cells, cells, rng)
        events = states.update(0.0, ms, positions, sensor)
        assert {(e.kind, e.target) for e in events} == {("detection", 0), ("detection", 1)}
    assert full.maps[0] is full.maps[1] is full.pseudo_maps
    # each far agent knows only the target under itself
    assert far.tracks[0].known.tolist() == [True, False, False]
    assert far.tracks[1].known.tolist() == [False, True, False]
    assert far.pseudo_tracks.known.tolist() == [True, True, False]
    assert not np.allclose(far.maps[0].p, far.maps[1].p)


def test_agents_in_range_share_current_measurements_never_their_histories():
    """Section 6.5: within L_c an agent receives its neighbours' *current* measurements;
    coming into range later hands over nothing of the past."""
    grid = Grid(25, 25, 4.0, 2)
    sensor = SensorModel(0.0, 0.0)
    states = SubjectiveStates(move_table(grid, 1.0), 2, grid, 0.05, 2, comm_range=30.0)
    rng = np.random.default_rng(0)
    apart = np.array([[10.0, 10.0], [90.0, 90.0]])
    near = np.array([[10.0, 10.0], [30.0, 10.0]])  # 20 m apart: in range
    targets = np.array([grid.cell_at(10.0, 10.0), grid.cell_at(70.0, 50.0)])  # p_s = 1: stay
    # step 1, apart: agent 0 detects target 0; agent 1 learns nothing of it
    states.update(0.0, measure_each(grid, sensor, targets, grid.cells_at(apart), rng), apart,
                  sensor)
    assert states.tracks[0].known.tolist() == [True, False]
    assert states.tracks[1].known.tolist() == [False, False]
    # step 2, in range (28 m) with neither target in a footprint: agent 1 gets agent 0's
    # current (empty) footprint, which clears those cells in its maps, but not the earlier
    # detection
    elsewhere = np.array([[10.0, 50.0], [30.0, 30.0]])
    before = states.maps[1].p.copy()
    states.update(0.2, measure_each(grid, sensor, targets, grid.cells_at(elsewhere), rng),
                  elsewhere, sensor)
    assert states.tracks[1].known.tolist() == [False, False]
    cleared = grid.footprint(grid.cell_at(10.0, 50.0))
    assert before[cleared].sum() > 0 and states.maps[1].p[cleared].sum() == 0.0
    # step 3, in range, agent 0 sees target 0 again: now agent 1 knows it too
    states.update(0.4, measure_each(grid, sensor, targets, grid.cells_at(near), rng), near,
                  sensor)
    assert states.tracks[1].known.tolist() == [True, False]
    assert [e.kind for e in states.agent_events[1]] == ["detection"]


# -------------------------------------------------------------- the team in the loop


def team_loop(comm_range: float, planner: str = "cooperative", seed: int = 2,
              duration: float = 30.0):
    doc = apply_overrides(load_toml(CASE_STUDY), {
        "agents.count": 3, "agents.comm_range": comm_range, "time.duration": duration,
        "planner.name": planner, "planner.iterations": 40, "planner.samples": 6})
    return MissionLoop(scenario_from_dict(doc), seed=seed)


def test_full_communication_every_agent_holds_the_pseudo_state_and_shares_the_plan():
    from ssm.team import TeamPlanning

    loop = run_to_end(team_loop(math.inf))
    assert isinstance(loop.planning, TeamPlanning)
    states = loop.targets.states
    assert states.maps[0] is states.maps[2] is states.pseudo_maps
    assert loop.plan.info["shared"] == [False, True, True]  # computed once, same for all
    assert loop.plan.info["groups"] == [[0, 1, 2]] * 3
    assert loop.plan.info["planned"] == [0, 1, 2]  # every agent replans at every round
    digests = {p.previous.digest() for p in loop.planning.planners}
    assert len(digests) == 1  # every agent remembers the joint plan it flies a part of


def test_sharing_a_joint_plan_changes_nothing_against_every_agent_computing_it():
    shared = run_to_end(team_loop(math.inf, seed=5, duration=20.0))
    alone = team_loop(math.inf, seed=5, duration=20.0)
    for p in alone.planning.planners:
        p.memo_key = lambda state: None  # no sharing: each agent computes its own plan
    run_to_end(alone)
    assert alone.plan.info["shared"] == [False, False, False]
    np.testing.assert_array_equal(shared.targets.reward_hist, alone.targets.reward_hist)
    np.testing.assert_array_equal(shared.track_hist, alone.track_hist)
    for a, b in zip(shared.plan.paths, alone.plan.paths):
        np.testing.assert_array_equal(a.points, b.points)


def test_limited_range_states_diverge_and_the_reward_is_the_pseudo_agents():
    loop = team_loop(30.0, duration=40.0)
    loop.start()
    diverged = False
    while not loop.done:
        trigger = loop.step()
        if trigger and not loop.done:
            loop.replan(trigger)
        own = [t.known.copy() for t in loop.targets.states.tracks]
        diverged |= any(not np.array_equal(k, loop.targets.states.pseudo_tracks.known) for k in own)
        assert loop.targets.tracks is loop.targets.states.pseudo_tracks
        assert loop.targets.reward_hist[loop.step_index] == pytest.approx(loop.targets.tracks.reward())
    assert diverged
    assert not np.allclose(loop.targets.states.maps[0].p, loop.targets.states.maps[1].p)


def test_limited_range_each_agent_replans_on_its_own_state():
    """Under L_c each agent replans when its *own* state meets a contingency (a target
    becomes known or is lost in it) or T_p after its own last plan, never on what only the
    pseudo agent saw; the others fly on (docs/decisions.md D50). The expected agents are
    computed here from the states, not from the loop's events."""
    loop = team_loop(30.0, duration=60.0)
    loop.start()
    last = np.zeros(3)
    partial = pseudo_only = 0
    while not loop.done:
        before = [t.known.copy() for t in loop.targets.states.tracks]
        pseudo_before = loop.targets.states.pseudo_tracks.known.copy()
        paths = list(loop.plan.paths)
        trigger = loop.step()
        t = loop.time
        expected = [a for a, tr in enumerate(loop.targets.states.tracks)
                    if (tr.known != before[a]).any() or t - last[a] >= 5.0 - 1e-9]
        pseudo_changed = (loop.targets.states.pseudo_tracks.known != pseudo_before).any()
        pseudo_only += bool(pseudo_changed and not expected)
        assert (trigger is not None) == bool(expected), (t, trigger, expected)
        if trigger and not loop.done:
            plan = loop.replan(trigger)
            assert plan.info["planned"] == expected
            for a in range(3):
                if a not in expected:  # flies on: the same path object as before
                    assert plan.paths[a] is paths[a]
            last[expected] = t
            partial += len(expected) < 3
    assert partial > 0  # the test saw rounds where only some agents replanned
    assert pseudo_only > 0  # and contingencies of the pseudo agent alone, which trigger nothing


def test_limited_range_non_cooperative_agents_keep_their_own_planner():
    """The baseline keeps each agent's single-UAV planner (and its warm start) by mission
    id, whatever the agent's place among its neighbours."""
    loop = team_loop(30.0, planner="noncooperative", duration=40.0)
    loop.start()
    moved = False  # an agent planned at another place than its id (a smaller group)
    while not loop.done:
        trigger = loop.step()
        if trigger and not loop.done:
            loop.replan(trigger)
            moved |= any(r is not None and r.index != a
                         for a, r in enumerate(loop.planning.agent_plans))
    assert moved
    for a, planner in enumerate(loop.planning.planners):
        assert set(planner._single) == {a}


@pytest.fixture(scope="module")
def limited_range_run(tmp_path_factory):
    from ssm.runner import run_mission

    out = tmp_path_factory.mktemp("team_run")
    doc = apply_overrides(load_toml(CASE_STUDY), {
        "agents.count": 3, "agents.comm_range": 30.0, "time.duration": 40.0,
        "planner.name": "cooperative", "planner.iterations": 40, "planner.samples": 6,
        "output.figures": False})
    run_mission(scenario_from_dict(doc), seed=2, out_dir=out)
    return out


def test_a_run_replanned_agent_by_agent_is_re_flown_and_exported_per_agent(limited_range_run):
    """``ssm fly`` and ``ssm export`` follow each agent from its own plan to its next one:
    an agent that did not plan at a replan flies on along its previous path."""
    import json

    from flight.flyability import load_input
    from mission.commands import plans_of

    events = [json.loads(line) for line in
              (limited_range_run / "events.jsonl").read_text().splitlines()]
    replans = [e for e in events if e["event"] == "replan"]
    assert any(len(e["planned"]) < 3 for e in replans)
    inp = load_input(limited_range_run)
    end = json.loads((limited_range_run / "summary.json").read_text())["sim_time_s"]
    for a in range(3):
        own = [e["t"] for e in replans if a in e["planned"]]
        wins = [w for w in inp.windows if w.agent == a]
        assert [w.t0 for w in wins] == own
        assert [w.t1 for w in wins] == [*own[1:], end]  # back to back, none repeated
        assert [p["t"] for p in plans_of(replans, a)] == own
    assert plans_of([{"t": 0.0, "paths": []}], 2) == [{"t": 0.0, "paths": []}]  # older runs


def test_team_mission_is_reproducible_from_its_seed():
    a = run_to_end(team_loop(50.0, seed=7, duration=20.0))
    b = run_to_end(team_loop(50.0, seed=7, duration=20.0))
    np.testing.assert_array_equal(a.targets.reward_hist, b.targets.reward_hist)
    np.testing.assert_array_equal(a.track_hist, b.track_hist)
    # each round logs what the agents' planners took, in CPU and in wall time
    summary = a.summary(0.0)
    # one entry per agent's plan: the agents that planned in each round
    assert summary["replans"] < summary["planning_cpu_s"]["count"] <= 3 * summary["replans"]
    assert 0 < summary["planning_cpu_s"]["mean"] <= summary["planning_time_s"]["mean"] + 1e-5


@pytest.mark.parametrize("agents", [1, 3])
def test_value_memo_leaves_the_annealing_unchanged(agents):
    """kernels.anneal_joint answers repeated candidates from its memo; with common random
    numbers the value is a deterministic function of the plan, so the search must return
    exactly what a loop that evaluates every candidate returns on the same random stream."""
    state = team_state(7, agents=agents, steps=140)
    model = PlanModel.from_state(state, 0.05, agents=tuple(range(agents)))
    mode = REACTIVE if model.n_known else 0
    u = model.rollout_uniforms(np.random.default_rng(3), 8)
    starts = [model.for_agent(a).nearest_tour()[:10] for a in range(agents)]
    seqs0, n0 = kernels_pack(starts)
    sch = Schedule(300, 0.05, 0.0005)
    kernels.seed(11)
    best, n_best, v_best = kernels.anneal_joint(
        mode, seqs0, n0, 48, sch.iterations, sch.t_start, sch.t_end, 1.0, model.cand_x,
        model.cand_y, model.cand_kind, model.xs, model.ys, 0, model.H, model.step, model.h,
        model.nx, model.ny, model.k, model.pu, model.covered0, model.bstar, model.cumb,
        model.ti, model.tj, model.anchor0, model.alive0, np.zeros(1, dtype=np.int64), 0, u,
        model.ths, 0.0)
    # the reference: the same loop in Python, every candidate evaluated
    kernels.seed(11)
    cur, n_cur = kernels_pack(starts, 48)
    v_cur = model.joint_value([cur[a, :n_cur[a]] for a in range(agents)], mode, u)
    ref, v_ref = [cur[a, :n_cur[a]].copy() for a in range(agents)], v_cur
    trial, n_trial = cur.copy(), n_cur.copy()
    for it in range(sch.iterations):
        kernels.copy_plan(trial, n_trial, cur, n_cur)
        kernels.mutate_joint(trial, n_trial, 48, model.n_cand)
        v = model.joint_value([trial[a, :n_trial[a]] for a in range(agents)], mode, u)
        if kernels.accept(v, v_cur, 1.0, kernels.temperature(sch.t_start, sch.t_end, it,
                                                               sch.iterations)):
            kernels.copy_plan(cur, n_cur, trial, n_trial)
            v_cur = v
            if v > v_ref:
                ref, v_ref = [trial[a, :n_trial[a]].copy() for a in range(agents)], v
    assert v_best == v_ref
    assert [list(best[a, :n_best[a]]) for a in range(agents)] == [list(r) for r in ref]


def kernels_pack(seqs, cap=None):
    from ssm.planners.model import pack

    return pack([np.asarray(s, dtype=np.int64) for s in seqs], cap)


@pytest.mark.parametrize(("kind", "planner", "joint", "alone", "t_start", "restarts"), [
    ("random", "cooperative", 900, 150, 0.05, 1),
    ("random", "noncooperative", 300, 300, 0.05, None),
    ("evasive", "cooperative", 30000, 1000, 0.3, 3),
    ("evasive", "noncooperative", 10000, 10000, 5.0, None),
])
def test_team_defaults_follow_the_planner_and_the_kind_of_target(kind, planner, joint, alone,
                                                                 t_start, restarts):
    from ssm.planners import make_planner

    case = ROOT / "examples" / f"chapter6_{kind}_case_study.toml"
    doc = apply_overrides(load_toml(case), {"planner.name": planner})
    doc["planner"].pop("restarts", None)  # the default, whatever the case file names
    made = make_planner(scenario_from_dict(doc), None, np.random.default_rng(0))
    if planner == "cooperative":
        assert (made.schedule.iterations, made.independent.iterations) == (joint, alone)
        assert made.schedule.t_start == made.independent.t_start == t_start
        assert made.warm_start is True and made.restarts == restarts
    else:
        single = made.make_single()
        assert single.schedule.iterations == joint and single.schedule.t_start == t_start
    named = apply_overrides(load_toml(case), {"planner.name": "cooperative",
                                              "planner.independent_iterations": 7,
                                              "planner.warm_start": False,
                                              "planner.restarts": 2})
    made = make_planner(scenario_from_dict(named), None, np.random.default_rng(0))
    assert made.independent.iterations == 7 and made.warm_start is False
    assert made.restarts == 2


@pytest.mark.parametrize(("over", "message"), [
    ({"planner.restarts": 0}, r"planner.restarts = 0 is out of range; allowed: an integer in \[1, 1000\]"),
    ({"planner.restarts": 1.5}, r"planner.restarts = 1.5 .*allowed: an integer"),
    ({"planner.restarts": 50, "planner.iterations": 20},
     r"planner.restarts = 50 is more than the joint search's 20 iterations it shares; "
     r"allowed: 1 to planner.iterations"),
])
def test_bad_restarts_are_refused_with_what_is_allowed(over, message):
    from ssm.validation import ConfigError

    doc = apply_overrides(load_toml(ROOT / "examples" / "chapter6_random_case_study.toml"), over)
    with pytest.raises(ConfigError, match=message) as exc:
        scenario_from_dict(doc)
    assert "\n" not in str(exc.value)


def test_random_target_restarts_keep_the_best_of_runs_that_share_the_iterations():
    """The joint reactive search with ``restarts = 3`` ends on the best of three runs of a
    third of the iterations, drawn one after another (D55)."""
    from ssm.planners.joint_memory import state_seed
    from ssm.planners.model import pack
    from ssm.planners.policies import CAPACITY, FSOA

    state = team_state(seed=4, agents=3, steps=60)
    planner = CooperativePlanner(Schedule(90, 0.05, 0.0005), 0.2, np.random.default_rng(1),
                                 samples=8, independent_start=False, restarts=3)
    plan = planner.plan(state)
    # the same run by hand: the planner's seed, start and rollouts, then three runs of 30
    model = PlanModel.from_state(state, 0.2, agents=(0, 1, 2))
    rng = np.random.default_rng(state_seed(state, planner.salt))
    kernels.seed(int(rng.integers(2**31 - 1)))
    mode = REACTIVE if model.n_known else FSOA
    uniforms = (model.rollout_uniforms(rng, 8) if mode == REACTIVE else model.no_uniforms())
    start = [model.for_agent(a).nearest_tour()[:CAPACITY] for a in range(3)]
    seqs0, n0 = pack(start, CAPACITY)
    values = [kernels.anneal_joint(
        mode, seqs0, n0, CAPACITY, 30, 0.05, 0.0005, 1.0, model.cand_x, model.cand_y,
        model.cand_kind, model.xs, model.ys, 0, model.H, model.step, model.h, model.nx,
        model.ny, model.k, model.pu, model.covered0, model.bstar, model.cumb, model.ti,
        model.tj, model.anchor0, model.alive0, np.zeros(1, dtype=np.int64), 0, uniforms,
        model.ths, 0.0)[2]
        for _ in range(3)]
    assert len(set(values)) > 1 and plan.value == max(values)
    assert mode == REACTIVE  # known targets: the rollouts' draws are shared by the runs


def test_a_non_positive_independent_effort_is_refused_with_the_allowed_range():
    from ssm.validation import ConfigError

    doc = apply_overrides(load_toml(ROOT / "examples" / "chapter6_random_case_study.toml"),
                          {"planner.independent_iterations": 0})
    with pytest.raises(ConfigError, match=r"planner.independent_iterations = 0 .*allowed"):
        scenario_from_dict(doc)
