"""The planner registry: names a scenario may give in ``[planner] name``.

Each planner declares the extra ``[planner]`` keys it takes (validated with the scenario) and
a factory. The thesis's planners that are not built yet are listed so that a scenario naming
one gets a clear "not available" error instead of "unknown".
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ssm.grid import Grid
from ssm.planners.base import KnownTarget, Plan, Planner, PlanningState
from ssm.planners.greedy import GreedyPlanner
from ssm.planners.lawnmower import LawnmowerPlanner
from ssm.validation import ConfigError, Field, boolean, choice, describe, integer, number
from ssm.vehicle import ground_turn_radius

__all__ = [
    "PLANNERS",
    "KnownTarget",
    "Plan",
    "Planner",
    "PlannerSpec",
    "PlanningState",
    "make_planner",
    "planner_schema",
]


@dataclass(frozen=True)
class PlannerSpec:
    name: str
    summary: str
    factory: Callable[..., Planner]  # (scenario, grid, rng, turn_radius) -> Planner
    schema: dict[str, Field] = field(default_factory=dict)
    check: Callable[[dict], None] | None = None  # rules tying several [planner] keys
    single_agent: bool = False  # plans for one UAV only (chapters 4 and 5)
    targets: tuple[str, ...] = ("random",)  # the targets.kind values it plans for
    pending: dict[str, str] = field(default_factory=dict)  # target kinds still to come


def _samples_list(key: str, value) -> tuple[int, ...]:
    """m(k): one integer for every level, or an array with one per level."""
    allowed = "an integer >= 1, or an array of integers >= 1 (one per branching level)"
    values = value if isinstance(value, list) else [value]
    if not values:
        raise ConfigError(f"{key} = {describe(value)} is not allowed; allowed: {allowed}")
    return tuple(integer(1, 100_000)(key, v) for v in values)


_POS = number(0.0, lo_open=True)
_ANNEAL = {
    "t_start": Field(_POS, 0.05, "initial annealing temperature T_e0 (reward units)"),
    "t_end": Field(_POS, 0.0005, "final annealing temperature T_default"),
}


def _check_temperatures(params: dict) -> None:
    if params["t_end"] > params["t_start"]:
        raise ConfigError(
            f"planner.t_end = {describe(params['t_end'])} is above planner.t_start = "
            f"{describe(params['t_start'])}; allowed: a temperature that falls"
        )


def _check_team_temperatures(params: dict) -> None:
    if params["t_start"] is not None and params["t_end"] is not None:
        _check_temperatures(params)


def _check_cooperative(params: dict) -> None:
    _check_team_temperatures(params)
    if params["restarts"] is not None and params["iterations"] is not None:
        _check_restarts(params["restarts"], params["iterations"])


def _check_restarts(restarts: int, iterations: int) -> None:
    if restarts > iterations:
        raise ConfigError(
            f"planner.restarts = {restarts} is more than the joint search's {iterations} "
            "iterations it shares; allowed: 1 to planner.iterations"
        )


def _check_hybrid(params: dict) -> None:
    _check_temperatures(params)
    levels, samples = params["branch_levels"], params["branch_samples"]
    if len(samples) not in (1, levels):
        raise ConfigError(
            f"planner.branch_samples = {describe(list(samples))} has {len(samples)} entries "
            f"for planner.branch_levels = {levels}; allowed: one integer, or {levels} integers"
        )


def _schedule(p: dict):
    from ssm.planners.policies import Schedule  # compiled kernels: load numba only when used

    return Schedule(p["iterations"], p["t_start"], p["t_end"])


def _params(scenario) -> dict:
    return dict(scenario.planner.params)


def planning_turn_radius(scenario, vehicle_turn: Callable[[], float]) -> float:
    """The turning radius the planners plan their routes at (m; 0: the agile path model):
    planner.path_radius if given, else the turning radius of the vehicle that flies them (a
    Dubins vehicle's agents.turn_radius, a JSBSim aircraft's measured steady turn at
    agents.speed, the same source as ``ssm fly``). A vehicle that turns on the spot, or an
    autopilot over MAVLink, plans agile. Planning wider turns, to leave the guidance room,
    measured worse (D63). In a steady agents.wind it is that turn's widest radius over the
    ground (:func:`ssm.vehicle.ground_turn_radius`, D78): a plan is a ground track.
    ``vehicle_turn()`` gives the vehicle's radius, asked only when the planners plan at it."""
    p = scenario.planner
    if p.path_model != "vehicle":
        return 0.0
    if p.path_radius is not None:
        return float(p.path_radius)
    a = scenario.agents
    if a.vehicle_kind in ("dubins", "jsbsim"):
        return ground_turn_radius(float(vehicle_turn()), a.speed, a.wind)
    return 0.0


def _scenario_turn_radius(scenario) -> float:
    """:func:`planning_turn_radius` from the scenario alone (a JSBSim aircraft's turn is
    measured by the composition root, :func:`ssm.build.path_radius_of`)."""
    a = scenario.agents

    def vehicle_turn() -> float:
        if a.vehicle_kind != "dubins":
            raise ConfigError(
                f"agents.vehicle = '{a.vehicle}' plans at the aircraft's measured turn: give "
                "make_planner its turn_radius (ssm.build.path_radius_of) or set "
                "planner.path_radius")
        return a.turn_radius

    return planning_turn_radius(scenario, vehicle_turn)


def _fsoa(scenario, grid, rng, turn_radius):
    from ssm.planners.policies import FSOAPlanner

    return FSOAPlanner(_schedule(_params(scenario)), scenario.belief.loss_threshold, rng,
                       turn_radius=turn_radius)


def _reactive(scenario, grid, rng, turn_radius):
    from ssm.planners.policies import ReactivePlanner

    p = _params(scenario)
    return ReactivePlanner(_schedule(p), scenario.belief.loss_threshold, rng, p["samples"],
                           turn_radius=turn_radius)


def _hybrid(scenario, grid, rng, turn_radius):
    from ssm.planners.policies import HybridPlanner, Schedule

    p = _params(scenario)
    levels, samples = p["branch_levels"], p["branch_samples"]
    samples = samples * levels if len(samples) == 1 else samples
    inner = Schedule(p["inner_iterations"], p["t_start"], p["t_end"])
    return HybridPlanner(_schedule(p), scenario.belief.loss_threshold, rng, levels,
                         tuple(samples), inner, p["estimator"], p["start_iterations"],
                         turn_radius=turn_radius)


# The team planners plan for either kind of target; their annealing effort and temperature
# scale follow the kind (reward units for random targets, cells of uncertainty for evasive):
# (iterations, t_start, t_end, iterations of each agent's own plan for the cooperative
# planner's independent start; None: the same as the joint search). docs/decisions.md D45-D47, D56.
_TEAM_DEFAULTS = {
    ("cooperative", "random"): (900, 0.05, 0.0005, 150),
    ("cooperative", "evasive"): (30000, 0.3, 0.003, 1000),
    ("noncooperative", "random"): (300, 0.05, 0.0005, None),
    ("noncooperative", "evasive"): (10000, 5.0, 0.05, None),
}


# the joint search's annealing runs, sharing its iterations (docs/decisions.md D55)
_RESTARTS = {"random": 1, "evasive": 3}


def _team_schedules(scenario):
    """The planner's annealing schedule and the one of the independent start."""
    from ssm.planners.policies import Schedule

    p = _params(scenario)
    iterations, t_start, t_end, alone = _TEAM_DEFAULTS[scenario.planner.name,
                                                       scenario.targets.kind]
    schedule = Schedule(p["iterations"] or iterations, p["t_start"] or t_start,
                        p["t_end"] or t_end)
    _check_temperatures({"t_start": schedule.t_start, "t_end": schedule.t_end})
    alone = p.get("independent_iterations") or alone or schedule.iterations
    return schedule, Schedule(alone, schedule.t_start, schedule.t_end)


def _cooperative(scenario, grid, rng, turn_radius):
    p = _params(scenario)
    schedule, independent = _team_schedules(scenario)
    restarts = p["restarts"] or _RESTARTS[scenario.targets.kind]
    _check_restarts(restarts, schedule.iterations)  # against the default iterations too
    if scenario.targets.kind == "evasive":
        from ssm.planners.dynamic import JointDynamicPlanner

        return JointDynamicPlanner(schedule, rng, p["warm_start"], independent,
                                   p["independent_start"], restarts,
                                   turn_radius=turn_radius)
    from ssm.planners.cooperative import CooperativePlanner

    return CooperativePlanner(schedule, scenario.belief.loss_threshold, rng, p["samples"],
                              p["independent_start"], p["warm_start"], independent, restarts,
                              turn_radius=turn_radius)


def _noncooperative(scenario, grid, rng, turn_radius):
    from ssm.planners.cooperative import NonCooperativePlanner

    schedule, _ = _team_schedules(scenario)
    if scenario.targets.kind == "evasive":
        from ssm.planners.dynamic import DynamicPlanner

        return NonCooperativePlanner(
            lambda: DynamicPlanner(schedule, rng, turn_radius=turn_radius),
                                     own_only=False)
    from ssm.planners.policies import ReactivePlanner

    p = _params(scenario)
    thr = scenario.belief.loss_threshold
    return NonCooperativePlanner(lambda: ReactivePlanner(schedule, thr, rng, p["samples"],
                                                         turn_radius=turn_radius))


def _pomcp(scenario, grid, rng, turn_radius):
    from ssm.planners.pomcp import POMCPPlanner

    p = _params(scenario)
    s = scenario.sensor
    return POMCPPlanner(p["simulations"], p["exploration"], p["leg_steps"],
                        scenario.targets.p_stay, scenario.targets.count,
                        s.false_negative if s.model == "imperfect" else 0.0,
                        scenario.belief.loss_threshold, rng)


def _dynamic(scenario, grid, rng, turn_radius):
    from ssm.planners.dynamic import DynamicPlanner

    return DynamicPlanner(_schedule(_params(scenario)), rng, turn_radius=turn_radius)


def _fixed_pattern(scenario, grid, rng, turn_radius):
    from ssm.planners.fixed_pattern import FixedPatternPlanner

    return FixedPatternPlanner.for_scenario(scenario, grid)  # InfeasiblePattern if none exists


PLANNERS: dict[str, PlannerSpec] = {
    "greedy": PlannerSpec(
        "greedy",
        "baseline: head for the search/monitoring cell with the largest expected gain per second",
        lambda scenario, grid, rng, turn_radius: GreedyPlanner(),
    ),
    "lawnmower": PlannerSpec(
        "lawnmower",
        "baseline: back-and-forth sweep over the search cells, ignoring beliefs",
        lambda scenario, grid, rng, turn_radius: LawnmowerPlanner(grid),
    ),
    "fsoa": PlannerSpec(
        "fsoa",
        "policy of a fixed sequence of actions (Algorithm 2) on simulated annealing",
        _fsoa,
        {"iterations": Field(integer(1, 10_000_000), 150, "annealing iterations per plan"),
         **_ANNEAL},
        _check_temperatures,
        single_agent=True,
    ),
    "reactive": PlannerSpec(
        "reactive",
        "heuristic reactive policy (Algorithms 1 and 4, eq. 4.16) on simulated annealing",
        _reactive,
        {"iterations": Field(integer(1, 10_000_000), 150, "annealing iterations per plan"),
         "samples": Field(integer(1, 100_000), 16, "rollouts m per value (eq. 4.16)"),
         **_ANNEAL},
        _check_temperatures,
        single_agent=True,
    ),
    "hybrid": PlannerSpec(
        "hybrid",
        "hybrid of FSOA and K levels of branching (Algorithm 3, eq. 4.13-4.15)",
        _hybrid,
        {"iterations": Field(integer(1, 10_000_000), 240, "annealing iterations per plan"),
         "branch_levels": Field(integer(1, 50), 1, "K, levels of branching"),
         "branch_samples": Field(_samples_list, (8,), "m(k), sampled branchings per level"),
         "inner_iterations": Field(integer(1, 10_000_000), 100,
                                   "annealing iterations of each re-plan inside a branch"),
         "start_iterations": Field(integer(1, 10_000_000), 3000,
                                   "FSOA annealing iterations of the start trajectory chi_f"),
         "estimator": Field(choice("difference", "direct"), "difference",
                            "V_f(chi) + mean re-planning gain, or the direct mean (eq. 4.14)"),
         **_ANNEAL},
        _check_hybrid,
        single_agent=True,
    ),
    "pomcp": PlannerSpec(
        "pomcp",
        "reference: POMCP (Silver and Veness 2010), Monte-Carlo tree search over legs on the "
        "loop's belief, target model and reward",
        _pomcp,
        {"simulations": Field(integer(1, 10_000_000), 1000, "simulations per plan"),
         "exploration": Field(_POS, 0.05, "UCB1 exploration constant c, relative to the "
                             "largest return per step seen"),
         "leg_steps": Field(integer(1, 10_000), None, "steps of one macro action (default: "
                            "the footprint's width, (2k + 1) h / (V dT))")},
        single_agent=True,
    ),
    "dynamic": PlannerSpec(
        "dynamic",
        "dynamic guaranteed search (section 5.5): annealing on the occupancy-map objective",
        _dynamic,
        {"iterations": Field(integer(1, 10_000_000), 30000, "annealing iterations per plan"),
         "t_start": Field(_POS, 5.0, "initial annealing temperature (uncertainty, cells)"),
         "t_end": Field(_POS, 0.05, "final annealing temperature (cells)")},
        _check_temperatures,
        single_agent=True,
        targets=("evasive",),
    ),
    "fixed_pattern": PlannerSpec(
        "fixed_pattern",
        "baseline: fixed-pattern guaranteed search ([42], Fig. 5.7), infeasible where no "
        "overlap stops recontamination",
        _fixed_pattern,
        single_agent=True,
        targets=("evasive",),
    ),
    "cooperative": PlannerSpec(
        "cooperative",
        "joint plans of several UAVs, each agent planning from its own state: heuristic "
        "reactive policies (random targets, 6.2.2-6.2.4), fixed paths (evasive, 6.3)",
        _cooperative,
        {"iterations": Field(integer(1, 10_000_000), None, "annealing iterations of the joint "
                             "search (default 900 for random targets, 30000 for evasive)"),
         "t_start": Field(_POS, None, "initial temperature (default 0.05 random, 0.3 evasive)"),
         "t_end": Field(_POS, None, "final temperature (default 0.0005 random, 0.003 evasive)"),
         "samples": Field(integer(1, 100_000), 16, "rollouts per value (eq. 4.16), random "
                          "targets"),
         "independent_start": Field(boolean, True, "also start from every agent's own "
                                    "single-UAV plan (never worse than planning alone)"),
         "independent_iterations": Field(integer(1, 10_000_000), None, "annealing iterations "
                                         "of each agent's own plan for that start (default "
                                         "150 for random targets, 1000 for evasive)"),
         "warm_start": Field(boolean, True, "also start from what is left of the agent's "
                             "previous joint plan, like the single-UAV planners"),
         "restarts": Field(integer(1, 1000), None, "annealing runs sharing the joint search's "
                           "iterations, the best one winning (default 1 for random targets, "
                           "3 for evasive)")},
        _check_cooperative,
        targets=("random", "evasive"),
    ),
    "noncooperative": PlannerSpec(
        "noncooperative",
        "baseline (section 6.2.3): each UAV plans its own single-UAV policy, ignoring the others",
        _noncooperative,
        {"iterations": Field(integer(1, 10_000_000), None, "annealing iterations per plan "
                             "(default 300 for random targets, 10000 for evasive)"),
         "t_start": Field(_POS, None, "initial temperature (default 0.05 random, 5.0 evasive)"),
         "t_end": Field(_POS, None, "final temperature (default 0.0005 random, 0.05 evasive)"),
         "samples": Field(integer(1, 100_000), 16, "rollouts per value (eq. 4.16), random "
                          "targets")},
        _check_team_temperatures,
        targets=("random", "evasive"),
    ),
}

def planner_schema(name: str) -> dict[str, Field]:
    """The extra ``[planner]`` keys of planner ``name``; ConfigError if there is no such one."""
    if name in PLANNERS:
        return PLANNERS[name].schema
    available = ", ".join(sorted(PLANNERS))
    raise ConfigError(f"planner.name = '{name}' is not a known planner; available: {available}")


def check_planner_params(name: str, params: dict, agents: int = 1) -> None:
    """Rules that tie several ``[planner]`` keys of planner ``name`` (ConfigError)."""
    spec = PLANNERS[name]
    if spec.single_agent and agents != 1:
        team = ", ".join(sorted(n for n, s in PLANNERS.items() if not s.single_agent))
        raise ConfigError(
            f"planner.name = '{name}' plans for one UAV but agents.count = {agents}; allowed: "
            f"agents.count = 1, or a multi-agent planner ({team})"
        )
    if spec.check is not None:
        spec.check(params)


def check_planner_targets(name: str, kind: str) -> None:
    """ConfigError unless planner ``name`` plans for targets of ``kind`` (random: chapter 4,
    evasive: chapter 5)."""
    spec = PLANNERS[name]
    if kind in spec.pending:
        raise ConfigError(
            f"planner.name = '{name}' with targets.kind = '{kind}' ({spec.pending[kind]}) is "
            "not available yet; available with evasive targets: "
            + ", ".join(sorted(n for n, p in PLANNERS.items() if kind in p.targets))
        )
    if kind not in spec.targets:
        fits = ", ".join(sorted(n for n, p in PLANNERS.items() if kind in p.targets))
        raise ConfigError(
            f"planner.name = '{name}' plans for {' or '.join(spec.targets)} targets, not for "
            f"targets.kind = '{kind}'; allowed with {kind} targets: {fits}"
        )


# The planners that have the vehicle path model (D63, D65, D66): all but the baselines
# (greedy, and the lawnmower and guaranteed-search patterns, geometry of their own).
VEHICLE_PATH_PLANNERS = ("fsoa", "reactive", "hybrid", "cooperative", "noncooperative", "dynamic")
COMPILED = ("fsoa", "reactive", "hybrid", "cooperative", "noncooperative", "dynamic", "pomcp")
TEAM_PLANNERS = ("cooperative", "noncooperative")  # each agent plans for itself (chapter 6)


def make_planner(scenario, grid: Grid, rng: np.random.Generator,
                 turn_radius: float | None = None) -> Planner:
    """The scenario's planner; ``turn_radius``: the vehicle path model's radius,
    :func:`planning_turn_radius` (default: from the scenario alone)."""
    planner_schema(scenario.planner.name)
    if turn_radius is None:
        turn_radius = _scenario_turn_radius(scenario)
    if scenario.planner.name in COMPILED:
        from ssm.planners.warm_up import warm_up_kernels

        # this planner's kernels, not inside its first plan's planning time
        warm_up_kernels(scenario.targets.kind, scenario.planner.name, turn_radius > 0)
    return PLANNERS[scenario.planner.name].factory(scenario, grid, rng, turn_radius)
