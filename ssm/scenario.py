"""Scenario files: TOML validated into frozen dataclasses (DESIGN.md "Conventions").

A bad value raises :class:`~ssm.validation.ConfigError` with one line naming the key, the
value and what is allowed; nothing runs. ``docs/scenarios.md`` documents every key.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ssm.validation import (
    HEIGHT_RANGE,
    MAX_TURN_RADIUS_M,
    SPEED_RANGE,
    ConfigError,
    Field,
    boolean,
    choice,
    describe,
    integer,
    load_toml,
    name_string,
    number,
    point_list,
    read_table,
    string,
)

# Vehicle kinds a scenario may name; the composition root (ssm.build) says which exist now.
VEHICLE_KINDS = ("kinematic", "dubins", "jsbsim", "mavlink")


@dataclass(frozen=True)
class ArenaConfig:
    length: float  # L, extent along x (east), m
    width: float  # W, extent along y (north), m
    cell_size: float  # h, m
    # Georeference of the local frame's origin (the south-west corner), used only by the
    # MAVLink side: WGS-84 latitude/longitude (deg), altitude AMSL (m), and the direction of
    # the arena's x axis (deg counter-clockwise from east). Default: ArduPilot SITL's home.
    origin_lat: float = -35.363261
    origin_lon: float = 149.165230
    origin_alt: float = 584.0
    heading_deg: float = 0.0

    @property
    def nx(self) -> int:
        return round(self.length / self.cell_size)

    @property
    def ny(self) -> int:
        return round(self.width / self.cell_size)


@dataclass(frozen=True)
class TimeConfig:
    dt: float  # Delta T, s
    duration: float  # mission length, s

    @property
    def steps(self) -> int:
        return round(self.duration / self.dt)


@dataclass(frozen=True)
class SensorConfig:
    footprint: int  # 2k + 1 cells on a side
    model: str  # "perfect" | "imperfect"
    false_positive: float  # per target per step (section 4.5.2: 0.2 %)
    false_negative: float  # per target per step (section 4.5.2: 5 %)

    @property
    def k(self) -> int:
        return self.footprint // 2


@dataclass(frozen=True)
class TargetConfig:
    kind: str  # "random" (section 3.3.1) | "evasive" (section 3.3.2)
    count: int
    p_stay: float  # p_s of eq. 3.2
    initial: tuple[tuple[float, float], ...] | None  # None: scattered at random
    speed: float  # V_t of the evasive targets, m/s
    prior: str = "uniform"  # "uniform" maps, or "known": initial locations known (sec. 5.6.1)


@dataclass(frozen=True)
class AgentConfig:
    count: int
    speed: float  # V_p, m/s
    start: tuple[tuple[float, float], ...] | None  # None: scattered at random
    vehicle: str  # "kinematic", "dubins", "jsbsim:MODEL", "mavlink:CONNECTION"
    turn_radius: float  # r_c of the Dubins vehicle, m
    comm_range: float  # L_c (section 6.5), m; inf = unlimited
    wind: tuple[float, float] = (0.0, 0.0)  # steady wind towards (east, north), m/s (JSBSim)
    turbulence: str = "none"  # none | light | moderate | severe (JSBSim, MIL-F-8785C)

    @property
    def vehicle_kind(self) -> str:
        return self.vehicle.split(":", 1)[0]

    @property
    def vehicle_arg(self) -> str:
        return self.vehicle.split(":", 1)[1] if ":" in self.vehicle else ""


@dataclass(frozen=True)
class PlannerConfig:
    name: str
    horizon: float  # T, s
    replan_period: float  # T_p, s
    params: tuple[tuple[str, Any], ...] = ()  # planner-specific settings, validated by it
    path_model: str = "agile"  # "agile" (the thesis's, turns on the spot) or "vehicle" (D63)
    path_radius: float | None = None  # the vehicle path model's turning radius override, m

    def param(self, key: str, default: Any = None) -> Any:
        return dict(self.params).get(key, default)


@dataclass(frozen=True)
class BeliefConfig:
    loss_threshold: float  # a known target whose belief probability falls below is lost


@dataclass(frozen=True)
class OutputConfig:
    figures: bool
    trace: bool


@dataclass(frozen=True)
class MissionConfig:
    """How plans go to an autopilot (``mavlink:`` vehicles; docs/autopilots.md)."""

    height: float = 100.0  # flying height above home, m
    frame: str = "relative"  # altitudes relative to home, or "amsl"
    mode: str = "mission"  # each plan uploaded as a mission, or "guided" re-targeting
    acceptance_radius: float = 10.0  # NAV_WAYPOINT param2 / guided switching, m
    takeoff: bool = True  # take off first when the aircraft is on the ground
    takeoff_timeout: float = 180.0  # wall s for arming and the climb
    lookahead: float = 240.0  # guided mode: the carrot's distance ahead on the path, m
    turn_radius: float = 0.0  # the aircraft's; > 0: drop vertices of legs too short for it, m


@dataclass(frozen=True)
class Scenario:
    name: str
    seed: int
    arena: ArenaConfig
    time: TimeConfig
    sensor: SensorConfig
    targets: TargetConfig
    agents: AgentConfig
    planner: PlannerConfig
    belief: BeliefConfig
    output: OutputConfig
    mission: MissionConfig = MissionConfig()
    source: str = ""  # the file it came from, for messages and run metadata
    # the validated document as JSON (with CLI overrides applied): a run folder keeps it as
    # scenario.json, so 'ssm fly' and 'ssm export' read the same scenario from any folder
    document: str = field(default="", compare=False, repr=False)


# ---------------------------------------------------------------------------------- schema

_POSITIVE = number(0.0, lo_open=True)
MAX_CELLS = 1_000_000  # grid cells in an arena
MAX_STEPS = 5_000_000  # steps in a mission
MAX_HORIZON_STEPS = 10_000  # steps in a plan
_PROB = number(0.0, 1.0)

_TOP = {
    "name": Field(name_string, "scenario"),
    "seed": Field(integer(0, 2**63 - 1), 0),
    "arena": Field(lambda k, v: v, help="add an [arena] table with length, width, cell_size"),
    "time": Field(lambda k, v: v, {}),
    "sensor": Field(lambda k, v: v, {}),
    "targets": Field(lambda k, v: v, {}),
    "agents": Field(lambda k, v: v, {}),
    "planner": Field(lambda k, v: v, {}),
    "belief": Field(lambda k, v: v, {}),
    "output": Field(lambda k, v: v, {}),
    "mission": Field(lambda k, v: v, {}),
}
_ARENA = {
    "length": Field(_POSITIVE, help="the arena's extent along x in metres"),
    "width": Field(_POSITIVE, help="the arena's extent along y in metres"),
    "cell_size": Field(_POSITIVE, help="the side of a square grid cell in metres"),
    "origin_lat": Field(number(-90.0, 90.0), -35.363261),
    "origin_lon": Field(number(-180.0, 180.0), 149.165230),
    "origin_alt": Field(number(-500.0, 9000.0), 584.0),
    "heading_deg": Field(number(-360.0, 360.0), 0.0),
}
_TIME = {"dt": Field(_POSITIVE, 0.2), "duration": Field(_POSITIVE, 200.0)}
_SENSOR = {
    "footprint": Field(integer(1), 5),
    "model": Field(choice("perfect", "imperfect"), "perfect"),
    "false_positive": Field(_PROB, 0.002),
    "false_negative": Field(_PROB, 0.05),
}
_TARGETS = {
    "kind": Field(choice("random", "evasive"), "random"),
    "count": Field(integer(1, 10_000), 5),
    "p_stay": Field(_PROB, 0.8),
    "initial": Field(lambda k, v: _points_or_random(k, v), None),
    "speed": Field(_POSITIVE, 1.0),
    "prior": Field(choice("uniform", "known"), "uniform"),
}
_AGENTS = {
    "count": Field(integer(1), 1),
    "speed": Field(number(*SPEED_RANGE), 20.0),
    "start": Field(lambda k, v: _points_or_random(k, v), None),
    "vehicle": Field(string, "kinematic"),
    "turn_radius": Field(number(0.0), 0.0),
    "comm_range": Field(lambda k, v: _range_check(k, v), math.inf),
    "wind": Field(lambda k, v: _wind(k, v), (0.0, 0.0)),
    "turbulence": Field(choice("none", "light", "moderate", "severe"), "none"),
}
_PLANNER_COMMON = {
    "name": Field(string, "greedy"),
    "horizon": Field(_POSITIVE, 10.0),
    "replan_period": Field(_POSITIVE, 5.0),
    "path_model": Field(choice("agile", "vehicle"), None, "the planners' routes: 'agile' "
                        "(turns on the spot, the thesis's) or 'vehicle' (valued on the flight "
                        "the vehicle makes); default 'vehicle' when the vehicle has a "
                        "turning limit"),
    "path_radius": Field(number(0.0, MAX_TURN_RADIUS_M, lo_open=True), None, "the turning radius the "
                         "vehicle path model plans at, m (default the vehicle's own)"),
}
_BELIEF = {"loss_threshold": Field(number(0.0, 1.0, hi_open=True), 0.05)}
_OUTPUT = {"figures": Field(boolean, True), "trace": Field(boolean, True)}
_MISSION = {
    "height": Field(number(*HEIGHT_RANGE), 100.0),
    "frame": Field(choice("relative", "amsl"), "relative"),
    "mode": Field(choice("mission", "guided"), "mission"),
    "acceptance_radius": Field(number(0.0, 10_000.0), 10.0),
    "takeoff": Field(boolean, True),
    "takeoff_timeout": Field(number(1.0, 3600.0), 180.0),
    "lookahead": Field(number(1.0, 100_000.0), 240.0),
    "turn_radius": Field(number(0.0, MAX_TURN_RADIUS_M), 0.0),
}


def _points_or_random(key: str, value: Any):
    return None if value == "random" else point_list(key, value)


def _wind(key: str, value: Any) -> tuple[float, float]:
    allowed = "[east, north] in m/s, two finite numbers, e.g. [3.0, -1.5]"
    ok = isinstance(value, list) and len(value) == 2 and all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        for v in value)
    if not ok:
        raise ConfigError(f"{key} = {describe(value)} is not allowed; allowed: {allowed}")
    return (float(value[0]), float(value[1]))


def _range_check(key: str, value: Any) -> float:
    if isinstance(value, int | float) and not isinstance(value, bool) and value == math.inf:
        return math.inf
    return number(0.0, lo_open=True)(key, value)


def scenario_from_dict(raw: dict[str, Any], source: str = "") -> Scenario:
    """Validate a parsed TOML document into a :class:`Scenario` (raises ConfigError)."""
    from ssm.planners import (  # planners own their keys
        TEAM_PLANNERS,
        check_planner_params,
        check_planner_targets,
        planner_schema,
    )

    top = read_table(raw, _TOP, "")
    arena = ArenaConfig(**read_table(top["arena"], _ARENA, "arena"))
    time = TimeConfig(**read_table(top["time"], _TIME, "time"))
    sensor = SensorConfig(**read_table(top["sensor"], _SENSOR, "sensor"))
    targets = TargetConfig(**read_table(top["targets"], _TARGETS, "targets"))
    agents = AgentConfig(**read_table(top["agents"], _AGENTS, "agents"))
    planner_raw = top["planner"]
    common = read_table(planner_raw, _PLANNER_COMMON, "planner", extra_ok=True)
    extra = planner_schema(common["name"])  # unknown planner -> ConfigError listing the known
    params = read_table(
        {k: v for k, v in planner_raw.items() if k not in _PLANNER_COMMON},
        extra,
        "planner",
    )
    check_planner_params(common["name"], params, agents.count)
    check_planner_targets(common["name"], targets.kind)
    central = common["name"] not in TEAM_PLANNERS
    if central and agents.count > 1 and not math.isinf(agents.comm_range):
        raise ConfigError(
            f"agents.comm_range = {agents.comm_range:g} limits what the agents of a team "
            f"planner share, but planner.name = '{common['name']}' plans for all agents "
            f"at once; allowed: planner.name in {', '.join(TEAM_PLANNERS)}, or no "
            "agents.comm_range")
    if targets.kind == "evasive":
        from ssm.occupancy import crossing_steps

        # V_t not positive, or T_x = h / (V_t dT) below one step: one-line ConfigError
        crossing_steps(arena.cell_size, targets.speed, time.dt)
    planner = PlannerConfig(
        common["name"], common["horizon"], common["replan_period"], tuple(sorted(params.items())),
        _path_model(common, agents, planner_raw), common["path_radius"],
    )
    belief = BeliefConfig(**read_table(top["belief"], _BELIEF, "belief"))
    output = OutputConfig(**read_table(top["output"], _OUTPUT, "output"))
    mission = MissionConfig(**read_table(top["mission"], _MISSION, "mission"))
    scenario = Scenario(
        top["name"], top["seed"], arena, time, sensor, targets, agents, planner, belief, output,
        mission, source, _document(raw),
    )
    _check_consistency(scenario)
    return scenario


def _path_model(common: dict[str, Any], agents: AgentConfig, raw: dict[str, Any]) -> str:
    """planner.path_model, its default resolved: 'vehicle' when the planner has the vehicle
    path model and the vehicle has a turning limit (Dubins or JSBSim), else 'agile'.
    'vehicle' for a vehicle without a turning limit (kinematic, or an autopilot over MAVLink)
    plans at planner.path_radius, or as the agile model when none is given (radius 0)."""
    from ssm.planners import VEHICLE_PATH_PLANNERS

    name, given = common["name"], common["path_model"]
    turning = agents.vehicle_kind in ("dubins", "jsbsim")
    planned = name in VEHICLE_PATH_PLANNERS
    if given is None:
        return "vehicle" if turning and planned else "agile"
    if given == "vehicle":
        if not planned:
            raise ConfigError(
                f"planner.path_model = 'vehicle' is not available for planner.name = '{name}'; "
                f"allowed: 'agile', or a planner among {', '.join(VEHICLE_PATH_PLANNERS)}")
    elif "path_radius" in raw:
        raise ConfigError(
            f"planner.path_radius = {describe(common['path_radius'])} with planner.path_model = "
            "'agile' is not used; allowed: planner.path_model = 'vehicle', or no path_radius")
    return given


def _document(raw: dict[str, Any]) -> str:
    # an infinite comm_range (TOML's inf) goes out as Infinity, which is not strict JSON but
    # what Python's json reads back; default=str covers values a Python caller passed in
    return json.dumps(raw, sort_keys=True, default=str)


def _check_consistency(s: Scenario) -> None:
    """Rules that tie several keys together (each still names one key)."""
    a = s.arena
    for key, extent in (("length", a.length), ("width", a.width)):
        cells = extent / a.cell_size
        if not cells <= MAX_CELLS:  # before anything counts them (1e308 m hung ssm check)
            raise ConfigError(
                f"arena.{key} = {describe(extent)} is {cells:.3g} cells of arena.cell_size = "
                f"{describe(a.cell_size)}; allowed: at most {MAX_CELLS:,} cells in all (a "
                "larger cell_size or a smaller arena)")
        if abs(cells - round(cells)) > 1e-9 * max(1.0, cells) or round(cells) < 1:
            raise ConfigError(
                f"arena.cell_size = {describe(a.cell_size)} does not divide arena.{key} = "
                f"{describe(extent)} into whole cells; allowed: a cell size such that "
                f"{key} / cell_size is a whole number"
            )
    if a.nx * a.ny > MAX_CELLS:
        raise ConfigError(
            f"arena.cell_size = {describe(a.cell_size)} makes {a.nx} x {a.ny} = "
            f"{a.nx * a.ny:,} cells; allowed: at most {MAX_CELLS:,} (each belief map holds "
            "one number per cell and per agent, each planner step reads them all)")
    if a.nx * a.ny < 2:
        raise ConfigError(
            f"arena.cell_size = {describe(a.cell_size)} makes the arena one cell; allowed: "
            "at least two cells (a target needs somewhere to move)")
    fp = s.sensor.footprint
    if fp % 2 == 0:
        raise ConfigError(
            f"sensor.footprint = {fp} is even; allowed: an odd number of cells 2k+1 "
            "(the footprint is centred on the vehicle's cell)"
        )
    for key, cells in (("length", a.nx), ("width", a.ny)):
        if fp > cells:
            raise ConfigError(
                f"sensor.footprint = {fp} cells is larger than the arena ({cells} cells along "
                f"arena.{key}); allowed: an odd number of cells <= {cells} that divides {cells}"
            )
        if cells % fp:
            divisors = [d for d in range(1, cells + 1, 2) if cells % d == 0]
            raise ConfigError(
                f"sensor.footprint = {fp} does not divide the grid ({cells} cells along "
                f"arena.{key}); allowed: one of {divisors}"
            )
    t = s.time
    steps = t.duration / t.dt
    if not steps <= MAX_STEPS:  # before rounding it (dt = 1e-309 made it inf)
        raise ConfigError(
            f"time.duration = {describe(t.duration)} is {steps:.3g} steps of time.dt = "
            f"{describe(t.dt)}; allowed: at most {MAX_STEPS:,} steps in a mission")
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps):
        raise ConfigError(
            f"time.duration = {describe(t.duration)} is not a whole number of time.dt = "
            f"{describe(t.dt)} steps; allowed: a multiple of dt"
        )
    if round(steps) < 1:
        raise ConfigError(
            f"time.duration = {describe(t.duration)} is shorter than one step; allowed: a "
            f"multiple of time.dt = {describe(t.dt)}, at least one step")
    p = s.planner
    if p.horizon / t.dt > MAX_HORIZON_STEPS:
        raise ConfigError(
            f"planner.horizon = {describe(p.horizon)} is {p.horizon / t.dt:.3g} steps of "
            f"time.dt = {describe(t.dt)}; allowed: at most {MAX_HORIZON_STEPS:,} steps (a "
            "plan holds a position and a footprint per step; the thesis plans 50)")
    if p.horizon < t.dt:
        raise ConfigError(
            f"planner.horizon = {describe(p.horizon)} is shorter than one step; allowed: a number "
            f">= time.dt = {describe(t.dt)}"
        )
    if p.replan_period > p.horizon:
        raise ConfigError(
            f"planner.replan_period = {describe(p.replan_period)} is longer than the plan; "
            f"allowed: a number in (0, planner.horizon = {describe(p.horizon)}]"
        )
    n_search = (a.nx // fp) * (a.ny // fp)
    if s.agents.count > n_search:
        raise ConfigError(
            f"agents.count = {s.agents.count} is more agents than search cells; allowed: "
            f"an integer in [1, {n_search}] ({a.nx // fp} x {a.ny // fp} search cells)"
        )
    _check_points("targets.initial", s.targets.initial, s.targets.count, a)
    _check_points("agents.start", s.agents.start, s.agents.count, a)
    kind = s.agents.vehicle_kind
    if kind not in VEHICLE_KINDS:
        raise ConfigError(
            f"agents.vehicle = {describe(s.agents.vehicle)} is not a known vehicle; allowed: "
            "'kinematic', 'dubins', 'jsbsim:MODEL' or 'mavlink:CONNECTION'"
        )
    if kind not in ("jsbsim", "dubins") and s.agents.wind != (0.0, 0.0):
        raise ConfigError(
            f"agents.wind = {list(s.agents.wind)} with agents.vehicle = '{s.agents.vehicle}'; "
            "allowed: wind only for a 'dubins' or 'jsbsim:MODEL' vehicle (the kinematic one "
            "flies the thesis's still air; an autopilot meets its own)"
        )
    if kind != "jsbsim" and s.agents.turbulence != "none":
        raise ConfigError(
            f"agents.turbulence = '{s.agents.turbulence}' with agents.vehicle = "
            f"'{s.agents.vehicle}'; allowed: turbulence only for a 'jsbsim:MODEL' vehicle"
        )
    if kind in ("jsbsim", "dubins") and math.hypot(*s.agents.wind) >= s.agents.speed:
        raise ConfigError(
            f"agents.wind = {list(s.agents.wind)} ({math.hypot(*s.agents.wind):.3g} m/s) is not "
            f"slower than agents.speed = {describe(s.agents.speed)} m/s; allowed: a wind the "
            "aircraft can make progress against"
        )
    far = 2.0 * max(a.length, a.width)
    if kind == "dubins" and s.agents.turn_radius > far:
        raise ConfigError(
            f"agents.turn_radius = {describe(s.agents.turn_radius)} is more than twice the "
            f"arena's {max(a.length, a.width):g} m; allowed: a radius in (0, {far:g}] m (a "
            "turning circle that wide leaves the vehicle outside the arena nearly all the time)")
    if kind == "dubins" and s.agents.turn_radius <= 0:
        raise ConfigError(
            f"agents.turn_radius = {describe(s.agents.turn_radius)} is not positive; allowed: "
            "a minimum turning radius r_c > 0 m for the Dubins vehicle"
        )
    if kind in ("jsbsim", "mavlink") and not s.agents.vehicle_arg:
        what = "a model name, e.g. 'jsbsim:aerosonde'" if kind == "jsbsim" else (
            "a connection string, e.g. 'mavlink:udpin:127.0.0.1:14550'"
        )
        raise ConfigError(
            f"agents.vehicle = {describe(s.agents.vehicle)} names no {kind} target; allowed: {what}"
        )


def _check_points(key: str, points, count: int, a: ArenaConfig) -> None:
    if points is None:
        return
    if len(points) != count:
        raise ConfigError(
            f"{key} has {len(points)} points for {count} {key.split('.')[0]}; allowed: "
            f"exactly {count} [x, y] points or 'random'"
        )
    for x, y in points:
        if not (0.0 <= x < a.length and 0.0 <= y < a.width):
            raise ConfigError(
                f"{key} point [{x}, {y}] is outside the arena; allowed: 0 <= x < {a.length} and "
                f"0 <= y < {a.width} (metres from the south-west corner)"
            )


def apply_overrides(raw: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """Set dotted keys (``"planner.name"``) on a copy of a raw document before validation."""
    doc = copy.deepcopy(raw)
    for dotted, value in overrides.items():
        *tables, key = dotted.split(".")
        node = doc
        for depth, t in enumerate(tables):
            node = node.setdefault(t, {})
            if not isinstance(node, dict):  # e.g. agents = 1 set before agents.speed
                where = ".".join(tables[:depth + 1])
                raise ConfigError(f"{dotted} cannot be set: {where} = {describe(node)} is not "
                                  f"a table; allowed: a dotted key into a table, e.g. "
                                  "agents.speed")
        node[key] = value
    return doc


def with_overrides(scenario: Scenario, overrides: dict[str, Any]) -> Scenario:
    """``scenario`` with dotted-key overrides set on its document, validated again."""
    if not overrides:
        return scenario
    if not scenario.document:
        raise ConfigError("this scenario keeps no document to override; make it with "
                          "load_scenario or scenario_from_dict")
    return scenario_from_dict(apply_overrides(json.loads(scenario.document), overrides),
                              scenario.source)


def load_scenario(path: str | Path, overrides: dict[str, Any] | None = None) -> Scenario:
    """Read and validate a scenario file, with optional dotted-key overrides (CLI flags)."""
    raw = load_toml(path)
    if overrides:
        raw = apply_overrides(raw, overrides)
    try:
        return scenario_from_dict(raw, str(path))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
