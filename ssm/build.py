"""The composition root: turns a validated scenario into the objects of one mission.

This is the only place (with the CLI) that knows every package: vehicles other than the
thesis's kinematic one live in ``flight`` (Dubins, JSBSim) and ``mission`` (MAVLink).
"""

from __future__ import annotations

import math
from collections.abc import Callable

from ssm.scenario import Scenario
from ssm.validation import MAX_TURN_RADIUS_M, ConfigError
from ssm.vehicle import KinematicVehicle, Vehicle, ground_turn_radius

AVAILABLE_VEHICLES = ("kinematic", "dubins", "jsbsim", "mavlink")


def check_buildable(scenario: Scenario) -> None:
    """Raise ConfigError if this build cannot run ``scenario`` (a part not available yet)."""
    a = scenario.agents
    if a.vehicle_kind not in AVAILABLE_VEHICLES:
        raise ConfigError(
            f"agents.vehicle = '{a.vehicle}' is not available yet; available: "
            + ", ".join(repr(v) for v in AVAILABLE_VEHICLES)
        )
    if a.vehicle_kind == "jsbsim":
        from aircraft.models import get_spec

        try:
            get_spec(a.vehicle_arg)
        except ValueError as e:
            raise ConfigError(f"agents.vehicle = '{a.vehicle}': {e}") from None
        from aircraft.jsbsim_vehicle import wind_problem

        problem = wind_problem(a.speed, a.wind)
        if problem:
            raise ConfigError(f"agents.wind = {list(a.wind)} {problem}")
    if a.vehicle_kind == "mavlink":
        from mission.link import parse_connection
        from mission.mavlink_vehicle import connection_for_agent

        try:  # every agent's (the port plus its index), before anything connects
            for i in range(a.count):
                parse_connection(connection_for_agent(a.vehicle, i))
        except ValueError as e:
            raise ConfigError(f"agents.vehicle = '{a.vehicle}': {e}") from None


def make_vehicles(scenario: Scenario) -> list[Vehicle]:
    """One vehicle per agent, of the kind ``agents.vehicle`` names."""
    check_buildable(scenario)
    a = scenario.agents
    if a.vehicle_kind == "dubins":
        from flight.dubins_vehicle import DubinsVehicle

        return [DubinsVehicle(a.speed, a.turn_radius, wind=a.wind) for _ in range(a.count)]
    if a.vehicle_kind == "jsbsim":
        return _jsbsim_vehicles(scenario)
    if a.vehicle_kind == "mavlink":
        from mission.mavlink_vehicle import MavlinkVehicle

        return [MavlinkVehicle.from_scenario(scenario, i) for i in range(a.count)]
    return [KinematicVehicle(a.speed) for _ in range(a.count)]


def run_scenario(scenario: Scenario, *, seed=None, out_dir=None, progress: bool = False,
                 warn: Callable[[list[str]], None] | None = None):
    """One mission of ``scenario`` flown by the vehicles it names: the one way every caller
    (``ssm run``, the Python API's :func:`ssm.run`, the sweeps' workers) builds and runs a
    mission. Once the vehicles are built (a speed an aircraft cannot trim at is refused
    first), ``warn`` gets :func:`flyability_warnings`. Returns the
    :class:`ssm.results.MissionResult`."""
    from ssm.resources import check_fits, estimate
    from ssm.runner import run_mission

    check_fits(estimate(scenario, recorded=out_dir is not None), out_dir=out_dir)
    vehicles = make_vehicles(scenario)
    if warn is not None:
        warn(flyability_warnings(scenario))
    return run_mission(scenario, seed=seed, vehicles=vehicles, out_dir=out_dir,
                       progress=progress)


def _jsbsim_vehicles(scenario: Scenario) -> list[Vehicle]:
    """One JSBSim aircraft per agent (one FGFDMExec each), trimmed at ``agents.speed``; a
    speed at which the model cannot trim is bad input, not a crash."""
    from aircraft.jsbsim_vehicle import JSBSimVehicle
    from aircraft.trim import TrimError

    a = scenario.agents
    try:
        # the planners plan at the measured steady turn: measured only when they do
        p = scenario.planner
        turn = (_measured_turn(a.vehicle_arg, a.speed)
                if p.path_model == "vehicle" and p.path_radius is None else None)
        return [JSBSimVehicle(a.vehicle_arg, a.speed, wind=a.wind, turbulence=a.turbulence,
                              seed=scenario.seed * 1000 + i, turn_radius=turn)
                for i in range(a.count)]
    except TrimError as exc:
        raise ConfigError(f"agents.speed = {a.speed} with agents.vehicle = '{a.vehicle}': "
                          f"{exc}") from None


def serve_vehicle(spec: str, cfg):
    """The vehicle ``ssm serve --vehicle KIND[:ARG]`` flies (``cfg``: its
    :class:`mission.serve.ServeConfig`): ``dubins`` at its speed and turn radius, or
    ``jsbsim:MODEL`` at its speed, height and georeference; a one-line ValueError else."""
    kind, _, arg = spec.partition(":")
    if kind == "dubins":
        from flight.dubins_vehicle import DubinsVehicle

        if arg:
            raise ValueError(f"--vehicle dubins takes no argument; got 'dubins:{arg}'")
        return DubinsVehicle(cfg.speed, cfg.turn_radius)
    if kind == "jsbsim":
        from aircraft.jsbsim_vehicle import JSBSimVehicle
        from aircraft.models import get_spec

        try:
            get_spec(arg)
        except ValueError as e:
            raise ValueError(f"--vehicle 'jsbsim:{arg}': {e}") from None
        return JSBSimVehicle(arg, cfg.speed, cfg.height_m, geo=cfg.geo)
    raise ValueError(f"--vehicle {spec!r} is not available; available: dubins, jsbsim:MODEL")


DEFAULT_BANK_LIMIT_DEG = 45.0  # a fixed wing's bank limit when no aircraft names one
DEFAULT_ROLL_TAU_S = 0.3  # first-order roll lag of a small fixed wing, when none is designed
ROLL_RATE_LIMIT_DEG_S = 60.0  # ... and its roll-rate limit


def fly_vehicle(
    scenario: Scenario | None,
    speed: float,
    vehicle: str | None = None,
    turn_radius: float | None = None,
    bank_limit_deg: float | None = None,
    wind: tuple[float, float] | None = None,
    roll_tau_s: float | None = None,
):
    """The vehicle ``ssm fly`` re-flies a run's plans on (a :class:`flight.refly.FlyVehicle`).

    By default the run's own: ``dubins`` with its ``turn_radius``, ``jsbsim:MODEL`` with
    its designed autopilot (wind and turbulence as in the run). A run on the kinematic
    vehicle (or an autopilot over MAVLink, or a plan file) is re-flown on a Dubins vehicle
    whose radius comes from ``speed`` and the bank limit (default 45 deg). ``vehicle``,
    ``turn_radius`` and ``bank_limit_deg`` override; a Dubins re-fly of a JSBSim run takes
    the aircraft's measured steady-turn radius and its bank limit. ``wind`` (m/s, east,
    north) defaults to the run's. The Dubins vehicle banks like an aircraft: a first-order
    roll lag ``roll_tau_s`` (default the designed bank loop's, rise time / 2.2, for a JSBSim
    aircraft, else 0.3 s; 0: it banks at once) limited to 60 deg/s. The report says where
    each number came from.
    """
    from flight.guidance import STANDARD_GRAVITY
    from flight.refly import FlyVehicle

    run_kind = scenario.agents.vehicle_kind if scenario is not None else "plan"
    run_vehicle = scenario.agents.vehicle if scenario is not None else "plan file"
    dubins_options = turn_radius is not None or roll_tau_s is not None
    label = vehicle or ("dubins" if dubins_options
                        else run_vehicle if run_kind in ("dubins", "jsbsim") else "dubins")
    kind, _, arg = label.partition(":")
    sources = {"vehicle": "--vehicle" if vehicle else (
        f"the run's agents.vehicle = '{run_vehicle}'" if label == run_vehicle else
        "--turn-radius or --roll-tau (a Dubins vehicle)" if dubins_options else
        f"default for a run on '{run_vehicle}' (no turning limit of its own)")}
    aircraft = arg if kind == "jsbsim" else (
        scenario.agents.vehicle_arg if run_kind == "jsbsim" and scenario is not None else "")
    if kind not in ("dubins", "jsbsim") or (kind == "dubins" and arg):
        raise ConfigError(f"--vehicle {label!r} is not allowed; allowed: 'dubins' or "
                          "'jsbsim:MODEL'")
    spec = None
    if aircraft:
        from aircraft.models import get_spec

        try:
            spec = get_spec(aircraft)
        except ValueError as e:
            raise ConfigError(f"--vehicle 'jsbsim:{aircraft}': {e}") from None
    if bank_limit_deg is not None:
        bank, sources["bank_limit_deg"] = bank_limit_deg, "--bank-limit"
    elif spec is not None:
        bank = math.degrees(spec.bank_limit)
        sources["bank_limit_deg"] = (f"{spec.folder}/ssm-aircraft.toml bank_limit_deg"
                                     if spec.folder else
                                     f"aircraft/specs.toml [{aircraft}] bank_limit_deg")
    else:
        bank, sources["bank_limit_deg"] = DEFAULT_BANK_LIMIT_DEG, "default for a fixed wing"
    if not 0.0 < bank < 90.0:
        raise ConfigError(f"--bank-limit = {bank:g} is not allowed; allowed: (0, 90) deg")
    if wind is not None:
        sources["wind_mps"] = "--wind"
    elif scenario is not None:
        wind, sources["wind_mps"] = scenario.agents.wind, "the run's agents.wind"
    else:
        wind, sources["wind_mps"] = (0.0, 0.0), "still air"
    wind = (float(wind[0]), float(wind[1]))
    if not math.hypot(*wind) < speed:
        raise ConfigError(f"--wind = {wind[0]:g},{wind[1]:g} ({math.hypot(*wind):.3g} m/s) is "
                          f"not allowed; allowed: slower than the airspeed {speed:g} m/s")

    if kind == "jsbsim":
        from aircraft.jsbsim_vehicle import JSBSimVehicle, wind_problem

        problem = wind_problem(speed, wind)
        if problem:
            raise ConfigError(f"wind {wind[0]:g},{wind[1]:g} ({sources['wind_mps']}) {problem}")

        for given, option in ((turn_radius, "--turn-radius"), (roll_tau_s, "--roll-tau")):
            if given is not None:
                raise ConfigError(f"{option} = {given:g} is not allowed with --vehicle "
                                  f"'{label}'; allowed: with --vehicle dubins (the JSBSim "
                                  "aircraft turns and rolls as its model does)")
        turb, seed = ((scenario.agents.turbulence, scenario.seed)
                      if scenario is not None and run_kind == "jsbsim" else ("none", 0))
        r_c = _measured_turn(aircraft, speed)
        sources["turn_radius_m"] = f"measured steady turn of jsbsim:{aircraft} at {speed:g} m/s"

        def make(agent: int = 0):  # the run's seeds: agent i's turbulence is seed * 1000 + i
            return JSBSimVehicle(aircraft, speed, wind=wind, turbulence=turb,
                                 seed=seed * 1000 + agent)

        return FlyVehicle(label, speed, r_c, bank, make, sources,
                          make().params.acceptance_radius, wind)

    from flight.dubins_vehicle import DubinsVehicle

    if roll_tau_s is not None:
        tau, sources["roll_time_constant_s"] = roll_tau_s, "--roll-tau"
    elif run_kind == "dubins" and label == run_vehicle:
        tau, sources["roll_time_constant_s"] = 0.0, "the run's Dubins vehicle (banks at once)"
    elif aircraft:
        from aircraft.jsbsim_vehicle import designed_autopilot

        rise = designed_autopilot(aircraft, speed, 100.0).steps["bank"].rise_time
        tau = rise / 2.2
        sources["roll_time_constant_s"] = (f"jsbsim:{aircraft}'s designed bank loop (rise time "
                                           f"{rise:.2f} s / 2.2)")
    else:
        tau, sources["roll_time_constant_s"] = DEFAULT_ROLL_TAU_S, "default for a small fixed wing"
    if not (math.isfinite(tau) and tau >= 0):
        raise ConfigError(f"--roll-tau = {tau!r} is not allowed; allowed: a time >= 0 s")
    if turn_radius is not None:
        r_c, sources["turn_radius_m"] = turn_radius, "--turn-radius"
    elif run_kind == "dubins" and scenario is not None:
        r_c, sources["turn_radius_m"] = scenario.agents.turn_radius, "the run's agents.turn_radius"
    elif aircraft:
        r_c = _measured_turn(aircraft, speed)
        sources["turn_radius_m"] = f"measured steady turn of jsbsim:{aircraft} at {speed:g} m/s"
    else:
        r_c = speed * speed / (STANDARD_GRAVITY * math.tan(math.radians(bank)))
        sources["turn_radius_m"] = f"V^2 / (g tan bank) at {speed:g} m/s and {bank:g} deg"
    if not (math.isfinite(r_c) and 0 < r_c <= MAX_TURN_RADIUS_M):
        raise ConfigError(f"--turn-radius = {r_c:g} is not allowed; allowed: a radius in (0, "
                          f"{MAX_TURN_RADIUS_M:g}] m")

    guidance = {}
    if spec is not None and turn_radius is None:
        # a Dubins model of an aircraft flies the aircraft's own guidance (L1 distance,
        # acceptance and loiter radii), only its turns are the simpler model's
        from aircraft.jsbsim_vehicle import guidance_params

        p = guidance_params(spec, speed)
        guidance = {"l1_period": p.period, "acceptance_radius": p.acceptance_radius,
                    "loiter_radius": p.loiter_radius}
        sources["guidance"] = f"jsbsim:{aircraft}'s L1 guidance"

    def make_dubins(agent: int = 0):
        return DubinsVehicle(speed, r_c, wind=wind, roll_time_constant=tau or None,
                             roll_rate_limit=math.radians(ROLL_RATE_LIMIT_DEG_S), **guidance)

    probe = make_dubins()
    return FlyVehicle(label, speed, r_c, bank, make_dubins, sources,
                      probe.params.acceptance_radius, wind)


def _measured_turn(aircraft: str, speed: float) -> float:
    """The aircraft's measured steady-turn radius at ``speed`` (a speed it cannot trim at
    is bad input, one line)."""
    from aircraft.trim import TrimError
    from aircraft.turning import measured_turn_radius

    try:
        return measured_turn_radius(aircraft, speed)
    except TrimError as exc:
        raise ConfigError(f"jsbsim:{aircraft} at {speed:g} m/s: {exc}") from None


def check_vehicles(scenario: Scenario) -> None:
    """What ``ssm check`` can check of the vehicles without flying or connecting: the kind
    is available, a JSBSim model trims at the speed, a MAVLink connection string parses
    (nothing is opened: an autopilot need not be up to check a scenario)."""
    check_buildable(scenario)
    a = scenario.agents
    if a.vehicle_kind == "mavlink":
        from mission.link import parse_connection
        from mission.mavlink_vehicle import connection_for_agent

        for i in range(a.count):
            try:
                parse_connection(connection_for_agent(a.vehicle, i))
            except ValueError as exc:
                raise ConfigError(f"agents.vehicle = '{a.vehicle}': {exc}") from None
    elif a.vehicle_kind == "jsbsim":
        from aircraft.jsbsim_vehicle import JSBSimVehicle
        from aircraft.trim import TrimError

        try:  # one aircraft trims as well as all of them
            JSBSimVehicle(a.vehicle_arg, a.speed, wind=a.wind, turbulence=a.turbulence)
        except TrimError as exc:
            raise ConfigError(f"agents.speed = {a.speed} with agents.vehicle = '{a.vehicle}': "
                              f"{exc}") from None


def turn_limit_of(scenario: Scenario) -> tuple[float, str] | None:
    """The agents' minimum turning radius over the ground and where it comes from (None: no
    limit known); in a steady wind the widest over the ground (ground_turn_radius)."""
    a = scenario.agents
    if a.vehicle_kind == "dubins":
        r, where = a.turn_radius, "agents.turn_radius"
    elif a.vehicle_kind == "jsbsim":
        from aircraft.models import get_spec

        spec = get_spec(a.vehicle_arg)
        r, where = spec.turn_radius(a.speed), f"{a.vehicle} at its bank limit (level-turn formula)"
    else:
        return None
    ground = ground_turn_radius(r, a.speed, a.wind)
    if ground != r:
        where += f", {ground / r:.2f} times as wide downwind in the {math.hypot(*a.wind):g} m/s wind"
    return ground, where


def path_radius_of(scenario: Scenario) -> float:
    """The turning radius the planners plan their routes at (m; 0: the agile path model),
    :func:`ssm.planners.planning_turn_radius` with a JSBSim aircraft's measured steady turn
    at agents.speed (the same source as ``ssm fly``)."""
    from ssm.planners import planning_turn_radius as resolve

    a = scenario.agents
    return resolve(scenario, lambda: _measured_turn(a.vehicle_arg, a.speed)
                   if a.vehicle_kind == "jsbsim" else a.turn_radius)


def flyability_warnings(scenario: Scenario) -> list[str]:
    """One line for each way the scenario's aircraft will not fly what the planners plan
    (the agile path model plans for a vehicle that turns on the spot, thesis section 3.2.1;
    the vehicle path model plans for the flight it will make, but no plan fits a turning
    circle into an arena smaller than it)."""
    from flight.guidance import STANDARD_GRAVITY

    found = turn_limit_of(scenario)
    if found is None:
        return []
    r, where = found
    a, s = scenario.arena, scenario.agents
    out = []
    if 2 * r > min(a.length, a.width):
        out.append(f"the turning circle ({2 * r:.0f} m across, r_c {r:.1f} m from {where}) does "
                   f"not fit the {a.length:g} m x {a.width:g} m arena: the aircraft will spend "
                   "much of the mission outside it; a larger arena (or cells) fits it")
    footprint = scenario.sensor.footprint * a.cell_size
    if r > footprint and scenario.planner.path_model != "vehicle":
        out.append(f"r_c {r:.1f} m is {r / footprint:.1f} footprints ({footprint:g} m) wide: "
                   "plans of short legs will be flown late, wide or not at all "
                   "('ssm fly RUN' measures it)")
    if s.vehicle_kind == "dubins":
        bank = math.degrees(math.atan(s.speed**2 / (STANDARD_GRAVITY * r)))
        if bank > DEFAULT_BANK_LIMIT_DEG:
            out.append(f"a {r:g} m turn at {s.speed:g} m/s needs {bank:.0f} deg of bank "
                       f"({1 / math.cos(math.radians(bank)):.1f} g); a fixed wing banks at "
                       f"most about {DEFAULT_BANK_LIMIT_DEG:g} deg "
                       f"(r_c >= {s.speed**2 / STANDARD_GRAVITY:.0f} m at this speed)")
    return out
