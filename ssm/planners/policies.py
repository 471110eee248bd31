"""The three online POMDP planners of chapter 4 on the simulated-annealing path planner
(section 4.4, Algorithm 5): the policy of a fixed sequence of actions (FSOA, Algorithm 2),
the heuristic reactive policy (Algorithms 1 and 4, eq. 4.16) and the hybrid policy
(Algorithm 3, eq. 4.13-4.15).

Each plan searches base trajectories chi (eq. 4.18) and reports its estimated value and,
through the loop, its planning time. The objective of every policy is that of section 4.2
under the planning model of :mod:`ssm.planners.kernels`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ssm.planners import kernels
from ssm.planners.base import Plan, PlanningState
from ssm.planners.curve_kernels import course_at
from ssm.planners.model import PlanModel, route
from ssm.vehicle import WaypointPath

FSOA, REACTIVE = 0, 1
CAPACITY = 48  # most vertices in a base trajectory (a 10 s horizon needs about ten)


@dataclass(frozen=True)
class Schedule:
    """Simulated annealing effort: ``iterations`` mutations, temperature falling
    geometrically from ``t_start`` to ``t_end`` (reward units; k_B = 1)."""

    iterations: int
    t_start: float
    t_end: float


def checked_restarts(restarts: int) -> int:
    """``restarts`` if it is a number of annealing runs (>= 1); ValueError otherwise."""
    if restarts < 1:
        raise ValueError(f"restarts = {restarts}; allowed: an integer >= 1")
    return restarts


def best_of_runs(restarts: int, iterations: int, run: Callable[[int], tuple]) -> tuple:
    """D55: ``restarts`` annealing runs sharing ``iterations``, one after another on the
    generator; ``run(n)`` makes one run of ``n`` iterations and returns a tuple whose third
    entry is its value. The best run's tuple, the first on a tie."""
    each = max(iterations // checked_restarts(restarts), 1)
    top = None
    for _ in range(restarts):
        result = run(each)
        if top is None or result[2] > top[2]:
            top = result
    return top


class AnnealingPlanner:
    """Shared machinery: model, first trajectory, the annealing run and the plan."""

    mode = FSOA
    name = "fsoa"

    def __init__(self, schedule: Schedule, loss_threshold: float, rng: np.random.Generator,
                 samples: int = 1, turn_radius: float = 0.0) -> None:
        self.schedule = schedule
        self.loss_threshold = loss_threshold
        self.rng = rng
        self.samples = samples
        self.turn_radius = turn_radius  # > 0: the vehicle path model (D63)

    def plan(self, state: PlanningState) -> Plan:
        if state.n_agents != 1:
            raise ValueError(f"the {self.name} planner plans for one agent; got {state.n_agents}")
        model = PlanModel.from_state(state, self.loss_threshold, turn_radius=self.turn_radius)
        kernels.seed(int(self.rng.integers(2**31 - 1)))
        seq, value = self.search(model, self.first_trajectory(model, state.time))
        self._previous = (state.time, model, seq)
        return self.make_plan(model, seq, value, state.speed)

    def first_trajectory(self, model: PlanModel, now: float) -> np.ndarray:
        """The annealing's start: the best (by FSOA value) of the nearest-candidate tour,
        a tour of the known targets only, and what is left of the previous plan."""
        starts = [model.nearest_tour()]
        if model.rc > 0.0:
            starts.append(model.nearest_tour(along_curve=True))
        if model.n_known:
            starts.append(model.nearest_tour(model.monitoring_candidates()))
        previous = getattr(self, "_previous", None)
        if previous is not None:
            rest = _remaining(previous, now, model)
            if len(rest):
                starts.append(rest)
        starts = [np.ascontiguousarray(s[:CAPACITY], dtype=np.int64) for s in starts]
        return max(starts, key=lambda s: model.value(s, FSOA))

    def search(self, model: PlanModel, seq0: np.ndarray) -> tuple[np.ndarray, float]:
        mode = self.mode if model.n_known else FSOA  # no known target: nothing to react to
        uniforms = (model.rollout_uniforms(self.rng, self.samples) if mode == REACTIVE
                    else model.no_uniforms())
        return anneal_root(model, seq0, mode, self.schedule, uniforms)

    def make_plan(self, model: PlanModel, seq: np.ndarray, value: float, speed: float) -> Plan:
        pts, kinds, _ = model.vertices(seq)
        points = np.vstack([[model.x0, model.y0], pts]) if len(pts) else np.array(
            [[model.x0, model.y0], [model.x0, model.y0]])
        cells = [int(model.cand_cell[c]) for c in seq]
        monitors = [model.targets[kd] for kd in kinds if kd >= 0]
        info = {"cells": [cells], "monitors": [monitors], "planner": self.name}
        return Plan((WaypointPath(points, speed),), float(value), info)


def _remaining(previous: tuple[float, PlanModel, np.ndarray], now: float,
               model: PlanModel) -> np.ndarray:
    """The vertices of the previous plan not reached by ``now``, as candidates of ``model``
    (a monitoring vertex of a target no longer known is dropped)."""
    t0, old, seq = previous
    pts = np.column_stack([old.cand_x[seq], old.cand_y[seq]])
    legs = np.hypot(*np.diff(np.vstack([[old.x0, old.y0], pts]), axis=0).T)
    reached = np.cumsum(legs) <= (now - t0) / old.dt * old.step + 1e-9
    out = []
    for c, done in zip(seq, reached):
        if done:
            continue
        kind = int(old.cand_kind[c])
        target = old.targets[kind] if kind >= 0 else None
        new = model.candidate_of(int(old.cand_cell[c]), target)
        if new is not None:
            out.append(new)
    return np.array(out, dtype=np.int64)


def anneal_root(model: PlanModel, seq0: np.ndarray, mode: int, schedule: Schedule,
                uniforms: np.ndarray) -> tuple[np.ndarray, float]:
    """Algorithm 5 from the state at t_i, compiled; returns the best sequence and value."""
    seq0 = np.ascontiguousarray(seq0, dtype=np.int64)
    best, n, v = kernels.anneal(
        mode, seq0, len(seq0), CAPACITY, schedule.iterations, schedule.t_start,
        schedule.t_end, 1.0, model.cand_x, model.cand_y, model.cand_kind, model.x0, model.y0,
        0, model.H, model.step, model.h, model.nx, model.ny, model.k, model.pu,
        model.covered0, model.bstar, model.cumb, model.ti, model.tj, model.anchor0,
        model.alive0, np.zeros(1, dtype=np.int64), 0, uniforms, model.th0, model.rc)
    return best[:n].copy(), float(v)


class FSOAPlanner(AnnealingPlanner):
    """Algorithm 2: the base trajectory is flown whatever happens; its value is the exact
    expectation under the planning model."""

    mode = FSOA
    name = "fsoa"


class ReactivePlanner(AnnealingPlanner):
    """Algorithms 1 and 4: on the loss of a known target the agent keeps its route or prunes,
    straightens and complements it (eq. 4.9); the value is the mean of ``samples`` rollouts
    (eq. 4.16), with the same random numbers for every candidate of one plan."""

    mode = REACTIVE
    name = "reactive"


# ----------------------------------------------------------------------------- hybrid


@dataclass
class BranchState:
    """The belief state at a branching event, in the planning model."""

    x: float
    y: float
    u: int
    covered: np.ndarray
    anchor: np.ndarray
    alive: np.ndarray
    found: np.ndarray
    n_found: int
    th: float = 0.0  # the course (the vehicle path model's flights start on it)

    def copy(self) -> BranchState:
        return BranchState(self.x, self.y, self.u, self.covered.copy(), self.anchor.copy(),
                           self.alive.copy(), self.found.copy(), self.n_found, self.th)

    def key(self) -> tuple:
        """Everything the FSOA value from this state depends on (with the model), exactly."""
        return (self.x, self.y, self.th, self.u, self.n_found, self.covered.tobytes(),
                self.anchor.tobytes(), self.alive.tobytes(),
                self.found[:self.n_found].tobytes())


class HybridPlanner(AnnealingPlanner):
    """Algorithm 3: up to K levels of branching, m(k) sampled branching events per level
    (eq. 4.14), re-planning inside every sampled branch by annealing -- the best FSOA after
    the K-th branching -- and backward induction (eq. 4.15)."""

    name = "hybrid"

    def __init__(self, schedule: Schedule, loss_threshold: float, rng: np.random.Generator,
                 levels: int, samples: tuple[int, ...], inner: Schedule,
                 estimator: str = "difference", start_iterations: int = 3000,
                 turn_radius: float = 0.0) -> None:
        super().__init__(schedule, loss_threshold, rng, turn_radius=turn_radius)
        self.levels = levels
        self.branch_samples = samples
        self.inner = inner
        self.control_variate = _control_variate(estimator)
        self.start_iterations = start_iterations

    def search(self, model: PlanModel, seq0: np.ndarray) -> tuple[np.ndarray, float]:
        # Start from the best FSOA trajectory chi_f (cheap: its value is exact), as the proof
        # of Theorem 4.5 builds the hybrid policy on chi_f: V_m(chi_f) >= V_f(chi_f).
        fsoa = Schedule(self.start_iterations, self.schedule.t_start, self.schedule.t_end)
        seq0, _ = anneal_root(model, seq0, FSOA, fsoa, model.no_uniforms())
        root = BranchState(model.x0, model.y0, 0, model.covered0, model.anchor0,
                           model.alive0, np.zeros(model.H + 1, dtype=np.int64), 0, model.th0)
        draws = model.H * (model.n_known + 1) + 1
        fixed = self.rng.random((self.branch_samples[0], draws))  # common random numbers

        replans: dict = {}  # per plan: the model is fixed within one search

        def objective(seq: np.ndarray) -> float:
            return hybrid_value(model, seq, root, 0, self.levels, self.branch_samples,
                                self.inner, self.rng, fixed, self.control_variate, replans)

        return anneal_python(objective, seq0, model.n_cand, self.schedule, self.rng)


def _control_variate(estimator: str) -> bool:
    if estimator not in ("difference", "direct"):
        raise ValueError(f"hybrid estimator {estimator!r} is not known; allowed: 'difference', "
                         "'direct'")
    return estimator == "difference"


def hybrid_value(model: PlanModel, seq: np.ndarray, state: BranchState, level: int,
                 levels: int, samples: tuple[int, ...], inner: Schedule,
                 rng: np.random.Generator, uniforms: np.ndarray | None = None,
                 control_variate: bool = True, replans: dict | None = None) -> float:
    """V_i of eq. 4.14 for base trajectory ``seq`` from ``state`` (per step): the mean over
    m(level) sampled first branching events x of delta_x V_h + (1 - delta_x) V_i(chi_x^o),
    where chi_x^o is re-planned in the branch (the best FSOA after the last level).

    ``control_variate`` (estimator "difference", the default) estimates it as the exact
    V_f(chi) plus the mean gain of re-planning, V_i(chi_x^o) - V_f(chi_x^r), over the
    sampled branches. V_f(chi) is the expectation of the first-event decomposition with chi^r
    continued, so with K = 1 both estimators have the same mean; the difference one cancels
    the noise of the event times and rewards and is never below V_f(chi) (Theorem 4.5 for
    every estimate: each re-plan starts from chi_x^r and keeps the best it sees). With
    K >= 2 the inner annealing keeps the best of noisy estimates, which biases both upward,
    the direct one more. ``control_variate=False`` is the direct mean of the sampled
    decompositions.

    ``replans`` (a dict kept over one plan's search) remembers the best re-planned value of
    every branch state met at the last level: with common random numbers the first event of
    most mutated trajectories lies before the mutation, so the same branch state recurs (97 %
    of the re-plans of a default plan) and its re-plan is not annealed again; the value kept
    is the best seen from any start, so it is still >= V_f(chi_x^r) (docs/decisions.md D23d)."""
    H, u0 = model.H, state.u
    pts, _, vc = route(model, seq, state.x, state.y, state.th, state.alive,
                       (H - u0) * model.step, H - u0)
    vx, vy, m = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1]), len(pts)
    draws = H * (model.n_known + 1) + 1
    total = 0.0
    n_samples = samples[level]
    for i in range(n_samples):
        b = state.copy()
        u = uniforms[i] if uniforms is not None else rng.random(draws)
        t_x, hind, px, py, seg, nf = kernels.first_event(
            b.x, b.y, vx, vy, m, u0, H, model.step, model.h, model.nx, model.ny, model.k,
            model.pu, b.covered, model.bstar, model.ti, model.tj, b.anchor, b.alive, b.found,
            b.n_found, u, model.rc)
        if t_x >= H:  # no event: no re-planning gain; the direct mean counts the hindsight
            if not control_variate:
                total += hind / (H - u0)
            continue
        b.x, b.y, b.u, b.n_found = px, py, t_x, nf
        b.th = course_at(px, py, seg, vx, vy, m, b.th) if model.rc > 0.0 else b.th
        rest = vc[seg:m]
        rest = rest[rest >= 0][:CAPACITY]
        if len(rest) == 0:
            rest = np.array([int(np.argmin(np.hypot(model.cand_x - px, model.cand_y - py)))])
        v_rest = fsoa_value_from(model, b, rest)  # V_f(chi_x^r, s_x)
        if level + 1 >= levels:
            cont = _replanned_value(model, b, rest, v_rest, inner, replans)
        else:
            def deeper(s: np.ndarray, b=b) -> float:
                return hybrid_value(model, s, b, level + 1, levels, samples, inner, rng,
                                    None, control_variate, replans)

            _, cont = anneal_python(deeper, rest, model.n_cand, inner, rng)
        if control_variate:  # gain >= 0: the re-plan's value is the best it saw from rest
            total += (cont - v_rest) * (H - t_x) / (H - u0)
        else:
            total += (hind + cont * (H - t_x)) / (H - u0)
    mean = total / n_samples
    return fsoa_value_from(model, state, seq) + mean if control_variate else mean


def fsoa_value_from(model: PlanModel, b: BranchState, seq: np.ndarray) -> float:
    """V_f(chi, s): the exact FSOA value (per step) of ``seq`` from the belief state ``b``."""
    seq = np.ascontiguousarray(seq, dtype=np.int64)
    return float(kernels.evaluate(
        FSOA, seq, len(seq), model.cand_x, model.cand_y, model.cand_kind, b.x, b.y, b.u,
        model.H, model.step, model.h, model.nx, model.ny, model.k, model.pu, b.covered,
        model.bstar, model.cumb, model.ti, model.tj, b.anchor, b.alive, b.found, b.n_found,
        np.zeros((1, 1)), b.th, model.rc))


def _replanned_value(model: PlanModel, b: BranchState, rest: np.ndarray, v_rest: float,
                     inner: Schedule, replans: dict | None) -> float:
    """max over chi of V_f(chi, s_x), annealed from chi^r once per branch state (``replans``);
    a recurring state keeps the best of its first re-plan and of its new chi^r."""
    if replans is None:
        return _best_fsoa(model, b, rest, inner)
    key = b.key()
    best = replans.get(key)
    best = (_best_fsoa(model, b, rest, inner) if best is None
            else max(best, v_rest))
    replans[key] = best
    return best


def _best_fsoa(model: PlanModel, b: BranchState, seq0: np.ndarray, inner: Schedule) -> float:
    """max over chi of V_f(chi, s_x) by annealing, from the remaining trajectory chi^r."""
    seq0 = np.ascontiguousarray(seq0, dtype=np.int64)
    _, _, v = kernels.anneal(
        FSOA, seq0, len(seq0), CAPACITY, inner.iterations, inner.t_start, inner.t_end, 1.0,
        model.cand_x, model.cand_y, model.cand_kind, b.x, b.y, b.u, model.H, model.step,
        model.h, model.nx, model.ny, model.k, model.pu, b.covered, model.bstar, model.cumb,
        model.ti, model.tj, b.anchor, b.alive, b.found, b.n_found, np.zeros((1, 1)), b.th,
        model.rc)
    return float(v)


def anneal_python(objective: Callable[[np.ndarray], float], seq0: np.ndarray, n_cand: int,
                  schedule: Schedule, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """Algorithm 5 with a Python objective (the hybrid and dynamic values); mutations are
    the compiled ones of section 4.4.2. Returns the best sequence seen and its value."""
    best, value = anneal_joint_python(lambda seqs: objective(seqs[0]), [seq0], n_cand,
                                      schedule, rng)
    return best[0], value


def anneal_joint_python(objective: Callable[[list[np.ndarray]], float],
                        seqs0: list[np.ndarray], n_cand: int, schedule: Schedule,
                        rng: np.random.Generator) -> tuple[list[np.ndarray], float]:
    """Algorithm 5 over joint plans (one candidate sequence per agent) with a Python
    objective and the joint mutation of section 6.2.4 (with one agent: exactly the
    mutations of section 4.4.2). Returns the best joint plan seen and its value."""
    m = len(seqs0)
    trial = np.empty((m, CAPACITY), dtype=np.int64)
    n = np.empty(m, dtype=np.int64)
    cur = [np.array(s[:CAPACITY], dtype=np.int64) for s in seqs0]
    v_cur = objective(cur)
    best, v_best = [c.copy() for c in cur], v_cur
    for it in range(schedule.iterations):
        temp = kernels.temperature(schedule.t_start, schedule.t_end, it, schedule.iterations)
        for a, c in enumerate(cur):
            trial[a, : len(c)] = c
            n[a] = len(c)
        kernels.mutate_joint(trial, n, CAPACITY, n_cand)
        cand = [trial[a, : n[a]].copy() for a in range(m)]
        v = objective(cand)
        if v >= v_cur or kernels.downhill_accepted(v, v_cur, temp, rng.random()):
            cur, v_cur = cand, v
            if v > v_best:
                best, v_best = [c.copy() for c in cand], v
    return best, v_best
