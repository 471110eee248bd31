"""``ssm aircraft design MODEL``: trim, linearise, name the modes, design the autopilot and
report margins and step responses. The CLI (ssm/cli.py) wires :func:`add_aircraft_parser`
and :func:`run_aircraft`; a bad input (unknown model, untrimmable condition) is a
:class:`ssm.validation.ConfigError`, which the CLI prints as one line with exit code 2.
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import asdict
from pathlib import Path

from ssm.validation import ConfigError, output_file, positive_float_arg


def add_aircraft_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``aircraft`` command (sub-commands ``design`` and ``list``) to an
    ``add_subparsers()`` object; returns its parser."""
    aircraft = subparsers.add_parser(
        "aircraft",
        help="JSBSim aircraft models: trim, linearisation and autopilot design",
        description="Tools for the JSBSim fixed-wing models of aircraft/ (docs/aircraft.md).",
    )
    sub = aircraft.add_subparsers(dest="aircraft_command", metavar="SUBCOMMAND", required=True)
    design = sub.add_parser(
        "design",
        help="trim MODEL, linearise it and design its autopilot",
        description="Trim MODEL in level flight (FGTrim), linearise it by finite differences, "
        "name its modes from the eigenvalues, design the roll, yaw damper, pitch and TECS "
        "(height and speed by total energy) loops with python-control by the rule of "
        "aircraft/autopilot.py, and report gain/phase margins, step responses and every "
        "design target, met or not and why.",
        epilog="Example: ssm aircraft design aerosonde --speed 25 --altitude 100",
    )
    _design_point_arguments(design)
    design.set_defaults(func=run_aircraft)
    info = sub.add_parser(
        "info",
        help="what a flyability check needs of MODEL: envelope, stall, turning radius, modes",
        description="Where MODEL is loaded from, its spec (given and derived from the JSBSim "
        "model), the trim at its design point, its stall speed (formula and the lowest "
        "speed that trims), its minimum turning radius (level-turn formula and measured in "
        "a steady turn the autopilot flies at the bank limit), its modes and whether the "
        "designed autopilot meets its margins.",
        epilog="Examples: ssm aircraft info aerosonde; ssm aircraft info ./my_aircraft/J3Cub",
    )
    _design_point_arguments(info)
    info.set_defaults(func=info_aircraft)
    listing = sub.add_parser(
        "list",
        help="the aircraft models MODEL can name, with their flight envelope",
        description="List the JSBSim models of aircraft/specs.toml and the aircraft "
        "folders on the search path SSM_AIRCRAFT_PATH: where they are loaded from, cruise "
        "speed and range, bank limit, stall speed and minimum turning radius "
        "(the level-turn formula at the bank limit; `ssm aircraft design MODEL --json` also "
        "measures it).",
        epilog="Example: ssm aircraft list",
    )
    listing.set_defaults(func=list_aircraft)
    return aircraft


def _design_point_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", metavar="MODEL",
                   help="a model name (aerosonde, skywalker_x8, c172p, or one on "
                   "SSM_AIRCRAFT_PATH) or the path of an aircraft folder (docs/aircraft.md)")
    p.add_argument("--speed", type=positive_float_arg,
                   help="true airspeed in m/s (default: the model's cruise speed)")
    p.add_argument("--altitude", type=positive_float_arg, default=None,
                   help="height above ground in m (default: the model's design altitude)")
    p.add_argument("--json", type=Path, help="also write the report as JSON here")


def list_aircraft(args) -> int:
    """Run ``ssm aircraft list``: one line per model of aircraft/specs.toml and of the
    search path."""
    from aircraft.folders import SEARCH_PATH_ENV, search_path
    from aircraft.models import available_models, get_spec, model_location

    print(f"{'model':<14} {'cruise m/s':>10} {'range m/s':>11} {'bank deg':>8} "
          f"{'stall m/s':>9} {'r_min m':>8}  title (folder)")  # stall: sea level, r_min: at cruise
    for name in available_models():
        try:
            s = get_spec(name)
        except ValueError as e:  # a broken folder on the search path: say so, list the rest
            print(f"{name:<14} cannot be used: {e}")
            continue
        lo, hi = s.cruise_speed_min, s.cruise_speed_max
        print(f"{name:<14} {s.cruise_speed:>10.1f} {f'{lo:.3g}-{hi:.3g}':>11} "
              f"{math.degrees(s.bank_limit):>8.0f} {s.stall_speed:>9.1f} "
              f"{s.min_turn_radius:>8.1f}  {s.title} ({model_location(s)})")
    entries = search_path()
    print(f"search path {SEARCH_PATH_ENV}: "
          + (", ".join(str(p) for p in entries) if entries else "not set")
          + "; any aircraft folder can also be named by its path (docs/aircraft.md)")
    return 0


def _designed(args):
    """Trim, linearise and design the autopilot of ``args.model`` at ``args.speed`` and
    ``args.altitude`` (defaults: its cruise speed and design altitude); bad input is a
    ConfigError."""
    from aircraft.autopilot import design_autopilot
    from aircraft.linearize import linearize
    from aircraft.models import get_spec
    from aircraft.trim import TrimError, trim_model

    if args.json is not None:  # before the design: bad output is bad input, found at once
        output_file(args.json, "--json")
    try:
        spec = get_spec(args.model)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    speed = args.speed if args.speed is not None else spec.cruise_speed
    altitude = args.altitude if args.altitude is not None else spec.design_altitude
    try:
        fdm, trim = trim_model(args.model, speed, altitude)
    except TrimError as e:
        raise ConfigError(str(e)) from None
    lm = linearize(fdm, trim)
    return spec, fdm, trim, lm, design_autopilot(lm, spec)


def run_aircraft(args) -> int:
    """Run ``ssm aircraft design``: print the report; 0 if every loop meets its margins,
    1 if one does not; ConfigError on a bad model name or an untrimmable condition."""
    from aircraft.autopilot import GM_DB_MIN, PM_DEG_MIN, closed_loop_poles

    spec, fdm, trim, lm, rep = _designed(args)
    lines = [
        f"{spec.title}",
        f"trim at {trim.airspeed:.2f} m/s, {trim.altitude:.0f} m: alpha {math.degrees(trim.alpha):.2f} deg, "
        f"throttle {trim.throttle:.3f}, elevator {trim.elevator:+.3f} ({math.degrees(trim.elevator_rad):+.2f} deg), "
        f"thrust {trim.thrust:.2f} N",
        "modes (open loop):",
    ]
    for m in rep.modes.values():
        lam = m.eigenvalue
        lines.append(f"  {m.name:<13} lambda = {lam.real:+.4f} {lam.imag:+.4f}j  wn {m.wn:.3f} rad/s  zeta {m.zeta:.3f}")
    lines.append(f"margins (loop broken at its input, others closed; required GM >= {GM_DB_MIN:g} dB, PM >= {PM_DEG_MIN:g} deg):")
    for k, m in rep.margins.items():
        ok = "ok" if m.ok() else "FAIL"
        lines.append(f"  {k:<10} GM {m.gm_db:6.1f} dB  lower GM {m.gm_low_db:7.1f} dB  PM {m.pm_deg:6.1f} deg  at {m.crossover:.3f} rad/s  {ok}")
    lines.append("linear closed-loop steps (10-90 % rise, 2 % settling, overshoot):")
    for k, s in rep.steps.items():
        lines.append(f"  {k:<9} rise {s.rise_time:6.2f} s  settle {s.settling_time:6.2f} s  overshoot {s.overshoot:5.1f} %")
    g = rep.gains
    lines.append(
        f"gains: roll kp {g.roll_kp:.3f} ki {g.roll_ki:.3f} kd {g.roll_kd:.3f}; yaw kr {g.yaw_kr:.3f}; "
        f"pitch kp {g.pitch_kp:.3f} kd {g.pitch_kd:.3f}; TECS k_h {g.tecs_kh:.4f} k_V "
        f"{g.tecs_kv:.4f}, throttle/E {g.energy_kt:.3f} (kp {g.energy_kp:g} ki "
        f"{g.energy_ki:.3f}), pitch/L kp {g.dist_kp:g} ki {g.dist_ki:.3f}; speed band "
        f"{g.speed_min:.1f}-{g.speed_max:.1f} m/s, climb <= {math.degrees(g.gamma_max):.1f} deg "
        f"({rep.iterations} bandwidth reductions)"
    )
    lines += ["targets:", *target_lines(rep.targets)]
    lines.extend(f"note: {n}" for n in rep.notes)
    checks = _schedule_checks(args.model, trim)
    lines += schedule_lines(checks)
    print("\n".join(lines))
    if args.json is not None:
        doc = {
            "targets": [asdict(t) for t in rep.targets],
            "model": args.model, "trim": {k: v for k, v in asdict(trim).items()},
            "linear_model": linear_model_doc(lm),
            "modes": {k: {"re": m.eigenvalue.real, "im": m.eigenvalue.imag, "wn": m.wn, "zeta": m.zeta}
                      for k, m in rep.modes.items()},
            "closed_loop_poles": [{"re": float(p.real), "im": float(p.imag)}
                                  for p in sorted(closed_loop_poles(lm, g),
                                                  key=lambda p: (p.real, p.imag))],
            "margins": {k: asdict(m) for k, m in rep.margins.items()},
            "steps": {k: asdict(s) for k, s in rep.steps.items()},
            "gains": asdict(g),
            "flyability": flyability_doc(args.model, spec, trim, fdm),
            "schedule": [asdict(c) for c in checks],
        }
        _write_json(args.json, doc)
    return 0 if rep.ok() and all(c.ok() for c in checks) else 1


def _schedule_checks(model: str, trim) -> list:
    """The gain schedule of an aircraft trimmed at ``trim``, checked at its design points
    and half-way between them (aircraft.schedule.check_schedule)."""
    from aircraft.jsbsim_vehicle import designed_autopilot, scheduled_autopilot
    from aircraft.schedule import check_schedule

    s = scheduled_autopilot(model, trim.airspeed, trim.altitude)
    reports = {v: designed_autopilot(model, v, trim.altitude) for v in s.speeds}
    return check_schedule(model, trim.altitude, s, reports)


def schedule_lines(checks) -> list[str]:
    """The gain schedule's part of the report: one line per design point and per speed
    half-way between two."""
    designed = [c.speed for c in checks if c.designed]
    out = [f"gain schedule: designed at {', '.join(f'{v:.4g}' for v in designed)} m/s, "
           "interpolated between (scheduled on the commanded airspeed; between two designs "
           "the scheduled gains are checked on the aircraft linearised there):"]
    for c in checks:
        zeta = "" if c.dutch_roll_zeta is None else f", Dutch roll zeta {c.dutch_roll_zeta:.2f}"
        state = ("margins met" if c.ok() else "margins NOT MET: " + ", ".join(c.short)
                 if c.stable else "closed loop UNSTABLE")
        missed = "" if not c.missed or not c.ok() else "; not met: " + "; ".join(c.missed)
        out.append(f"  {c.speed:7.2f} m/s {'design ' if c.designed else 'between'}  "
                   f"{state}{zeta}{missed}")
    return out


def info_aircraft(args) -> int:
    """Run ``ssm aircraft info``: the aircraft as a flyability check sees it; 0 if the
    designed autopilot meets its margins, 1 if not; ConfigError on bad input."""
    from aircraft.models import model_location, model_root
    from aircraft.trim import min_trim_speed

    spec, fdm, trim, _, rep = _designed(args)
    fly = flyability_doc(args.model, spec, trim, fdm)
    lowest = min_trim_speed(args.model, trim.altitude)
    where = model_location(spec)
    origin = (f"aircraft folder {where} (engines and systems not in it: {model_root(spec)})"
              if spec.folder else f"{where}")
    derived = ("from the model: mass, wing area, C_L max; by formula: stall speed, turning "
               "radius" if spec.folder else "aircraft/specs.toml, derived entries checked")
    failed = [k for k, m in rep.margins.items() if not m.ok()]
    lines = [
        f"{spec.name}: {spec.title}",
        f"  loaded from {origin}",
        f"  spec ({derived}): cruise {spec.cruise_speed:g} m/s (range "
        f"{spec.cruise_speed_min:.3g}-{spec.cruise_speed_max:.3g}), bank limit "
        f"{math.degrees(spec.bank_limit):g} deg, max load factor {spec.max_load_factor:g}, "
        f"mass {spec.mass:.4g} kg, wing area {spec.wing_area:.4g} m^2, C_L max "
        f"{spec.cl_max:.3f}, rudder: {'yes' if spec.has_rudder else 'no'}",
        f"trim at {trim.airspeed:.2f} m/s, {trim.altitude:.0f} m: alpha "
        f"{math.degrees(trim.alpha):.2f} deg, throttle {trim.throttle:.3f}, elevator "
        f"{trim.elevator:+.3f}",
        f"stall speed: {spec.stall_speed:.2f} m/s at sea level, "
        f"{fly['stall_speed_mps']:.2f} m/s here, {fly['stall_speed_in_turn_mps']:.2f} m/s "
        f"in a level turn at the bank limit (formula); lowest speed that trims here "
        f"{lowest:.2f} m/s",
        f"minimum turning radius at {trim.airspeed:g} m/s and "
        f"{math.degrees(spec.bank_limit):g} deg bank: {fly['turn_radius_formula_m']:.1f} m "
        f"(level-turn formula), {fly['turn_radius_measured_m']:.1f} m (measured, steady "
        "turn flown by the autopilot)",
        "modes (open loop): " + ", ".join(
            f"{m.name} wn {m.wn:.3g} zeta {m.zeta:.2f}" for m in rep.modes.values()),
        "autopilot: " + ("every loop meets its gain and phase margins" if not failed else
                         "margins missed on " + ", ".join(failed))
        + (f"; all {len(rep.targets)} design targets met" if all(t.met for t in rep.targets)
           else "; targets not met:") + " (`ssm aircraft design` for the details)",
        *target_lines([t for t in rep.targets if not t.met]),
    ]
    lines.extend(f"note: {n}" for n in rep.notes)
    print("\n".join(lines))
    if args.json is not None:
        doc = {"model": args.model, "spec": asdict(spec), "trim": asdict(trim),
               "lowest_trim_speed_mps": lowest, "flyability": fly,
               "modes": {k: {"wn": m.wn, "zeta": m.zeta} for k, m in rep.modes.items()},
               "margins_met": not failed, "targets": [asdict(t) for t in rep.targets]}
        _write_json(args.json, doc)
    return 0 if not failed else 1


def target_lines(targets) -> list[str]:
    """One line per design target: its value, what is required, met or why not."""
    return [f"  {t.name:<52} {t.value:9.3g}  required {t.required:<28} "
            + ("met" if t.met else f"NOT MET: {t.why}" if t.why else "NOT MET")
            for t in targets]


def _write_json(path: Path, doc: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc, indent=2, default=float))


def linear_model_doc(lm) -> dict:
    """The linear model about the trim as a state-space system one can check: x' = A x + B u,
    y = C x + D u with the full state as the output (C = I, D = 0), in the units of
    :mod:`aircraft.linearize` (m, m/s, rad, rad/s; inputs normalised commands)."""
    import numpy as np

    from aircraft.linearize import INPUTS, STATES

    n, m = len(STATES), len(INPUTS)
    return {"states": list(STATES), "inputs": list(INPUTS), "A": lm.A.tolist(),
            "B": lm.B.tolist(), "C": np.eye(n).tolist(), "D": np.zeros((n, m)).tolist()}


def flyability_doc(model: str, spec, trim, fdm) -> dict:
    """What a flyability check needs of the aircraft at the design point: its stall speed
    there (true airspeed at the trim's air density, level flight and at the bank limit's
    load factor), and its minimum turning radius at the bank limit, by the level-turn formula
    and measured in a steady turn flown by the autopilot (aircraft.turning)."""
    from aircraft.models import FT
    from aircraft.turning import measured_turn_radius

    density = fdm["atmosphere/rho-slugs_ft3"] * 14.5939029 / FT**3  # kg/m^3
    n_turn = 1.0 / math.cos(spec.bank_limit)
    return {
        "bank_limit_deg": math.degrees(spec.bank_limit),
        "air_density_kg_m3": density,
        "stall_speed_mps": spec.stall_speed_at(density),
        "stall_speed_in_turn_mps": spec.stall_speed_at(density, n_turn),
        "turn_radius_formula_m": spec.turn_radius(trim.airspeed),
        "turn_radius_measured_m": measured_turn_radius(model, trim.airspeed, trim.altitude),
    }
