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

from ssm.validation import ConfigError, positive_float_arg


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
        "name its modes from the eigenvalues, design roll, yaw damper, pitch/altitude and "
        "airspeed loops with python-control by the rule of aircraft/autopilot.py, and report "
        "gain/phase margins and step responses.",
        epilog="Example: ssm aircraft design aerosonde --speed 25 --altitude 100",
    )
    design.add_argument("model", metavar="MODEL", help="model name, e.g. aerosonde, skywalker_x8, c172p")
    design.add_argument("--speed", type=positive_float_arg,
                        help="true airspeed in m/s (default: the model's cruise speed)")
    design.add_argument("--altitude", type=positive_float_arg, default=None,
                        help="height above ground in m (default 100; 1000 for c172p)")
    design.add_argument("--json", type=Path, help="also write the report as JSON here")
    design.set_defaults(func=run_aircraft)
    listing = sub.add_parser(
        "list",
        help="the aircraft models MODEL can name, with their flight envelope",
        description="List the JSBSim models of aircraft/specs.toml: where they are loaded "
        "from, cruise speed and range, bank limit, stall speed and minimum turning radius "
        "(the level-turn formula at the bank limit; `ssm aircraft design MODEL --json` also "
        "measures it).",
        epilog="Example: ssm aircraft list",
    )
    listing.set_defaults(func=list_aircraft)
    return aircraft


def list_aircraft(args) -> int:
    """Run ``ssm aircraft list``: one line per model of aircraft/specs.toml."""
    from aircraft.models import available_models, get_spec, model_root

    print(f"{'model':<14} {'cruise m/s':>10} {'range m/s':>11} {'bank deg':>8} "
          f"{'stall m/s':>9} {'r_min m':>8}  title (root)")  # stall: sea level, r_min: at cruise
    for name in available_models():
        s = get_spec(name)
        lo, hi = s.cruise_speed_min, s.cruise_speed_max
        print(f"{name:<14} {s.cruise_speed:>10.1f} {f'{lo:g}-{hi:g}':>11} "
              f"{math.degrees(s.bank_limit):>8.0f} {s.stall_speed:>9.1f} "
              f"{s.min_turn_radius:>8.1f}  {s.title} ({model_root(s)})")
    return 0


def run_aircraft(args) -> int:
    """Run ``ssm aircraft design``: print the report; 0 if every loop meets its margins,
    1 if one does not; ConfigError on a bad model name or an untrimmable condition."""
    from aircraft.autopilot import GM_DB_MIN, PM_DEG_MIN, closed_loop_poles, design_autopilot
    from aircraft.linearize import linearize
    from aircraft.models import get_spec
    from aircraft.trim import TrimError, trim_model

    try:
        spec = get_spec(args.model)
    except ValueError as e:
        raise ConfigError(str(e)) from None
    speed = args.speed if args.speed is not None else spec.cruise_speed
    altitude = args.altitude if args.altitude is not None else (1000.0 if spec.root == "jsbsim" else 100.0)
    try:
        fdm, trim = trim_model(args.model, speed, altitude)
    except TrimError as e:
        raise ConfigError(str(e)) from None
    lm = linearize(fdm, trim)
    rep = design_autopilot(lm, spec)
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
        f"pitch kp {g.pitch_kp:.3f} kd {g.pitch_kd:.3f}; alt kp {g.alt_kp:.4f} ki {g.alt_ki:.4f}; "
        f"speed kp {g.speed_kp:.4f} ki {g.speed_ki:.4f} ({rep.iterations} bandwidth reductions)"
    )
    lines.extend(f"note: {n}" for n in rep.notes)
    print("\n".join(lines))
    if args.json is not None:
        doc = {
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
        }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(doc, indent=2, default=float))
    return 0 if rep.ok() else 1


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
