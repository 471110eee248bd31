"""Aircraft of one's own: any JSBSim aircraft folder, with a small spec beside the model.

An aircraft folder is laid out as JSBSim lays them out: ``NAME/NAME.xml``, with its own
``Engines/`` and ``Systems/`` if it has them (JSBSim's bundled ones are the fallback).
Beside the model, ``NAME/ssm-aircraft.toml`` gives what only its user knows::

    cruise_speed_mps = 30.0      # required: the speed the planners fly it at (true airspeed)
    bank_limit_deg = 30.0        # required: the autopilot's bank limit
    # optional:
    cruise_speed_range_mps = [26.0, 36.0]  # default [max(1.1 V_s, 0.85 V), 1.15 V]
    design_altitude_m = 100.0    # height above ground to trim at (default 100)
    max_load_factor = 2.0        # the manoeuvring limit of flyability checks (default 2)
    limit_load_factor = 3.8      # the structure's limit, gusts included: faults beyond (3.8)
    has_rudder = true            # default: the model has fcs/rudder-pos-rad
    title = "Piper J-3 Cub"      # default: NAME and the folder
    sources = ["..."]            # default: the folder

Everything else is derived from the model itself, as :mod:`aircraft.spec` defines it: the
mass (``inertia/weight-lbs``) and wing area (``metrics/Sw-sqft``) JSBSim loads, C_L max
from its lift curve (:func:`aircraft.jsbsim_load.lift_curve`), the stall speed and the
level-turn radius by their formulas.

A model is named by the path of its folder (``jsbsim:./my_aircraft/J3Cub``: it contains a
``/``) or, by its bare name, when its folder is in one of the folders of the search path
``SSM_AIRCRAFT_PATH`` (``os.pathsep``-separated, like ``PATH``; each entry is an aircraft
folder or a folder of them).
"""

from __future__ import annotations

import math
import os
import tomllib
from functools import lru_cache
from pathlib import Path

from aircraft.jsbsim_load import FT, JSBSIM_ROOT, LB, lift_curve, open_model
from aircraft.spec import G0, RHO0, AircraftSpec, parse_spec

SPEC_FILE = "ssm-aircraft.toml"
SEARCH_PATH_ENV = "SSM_AIRCRAFT_PATH"
_GIVEN = {"cruise_speed_mps", "bank_limit_deg", "cruise_speed_range_mps", "design_altitude_m",
          "max_load_factor", "limit_load_factor", "has_rudder", "title", "sources"}
_LAYOUT = (f"a folder NAME holding NAME.xml (a JSBSim model) and {SPEC_FILE} "
           "(docs/aircraft.md, 'Add your own aircraft')")


def is_folder_name(model: str) -> bool:
    """Whether ``model`` names an aircraft folder by its path (rather than by a name)."""
    return "/" in model or os.sep in model or model.startswith(("~", "."))


def search_path() -> tuple[Path, ...]:
    """The folders of ``SSM_AIRCRAFT_PATH``, in order."""
    raw = os.environ.get(SEARCH_PATH_ENV, "")
    return tuple(Path(p).expanduser() for p in raw.split(os.pathsep) if p.strip())


def search_path_models() -> dict[str, Path]:
    """Every aircraft folder the search path holds, by model name (the first one wins)."""
    found: dict[str, Path] = {}
    for entry in search_path():
        candidates = [entry] if _is_aircraft_folder(entry) else (
            sorted(p for p in entry.iterdir() if p.is_dir()) if entry.is_dir() else [])
        for folder in candidates:
            if _is_aircraft_folder(folder):
                found.setdefault(folder.name, folder)
    return found


def find_folder(model: str) -> Path | None:
    """The folder ``model`` names: its path, or its name on the search path; None if none."""
    if is_folder_name(model):
        return Path(model).expanduser()
    return search_path_models().get(model)


def folder_spec(folder: Path) -> AircraftSpec:
    """The spec of the aircraft in ``folder``: its ssm-aircraft.toml and what the model
    gives (module docstring). A missing file, a bad entry or a model JSBSim cannot load
    raises a one-line ValueError naming it and what is allowed."""
    return _folder_spec(str(folder.expanduser().resolve()))


@lru_cache(maxsize=32)
def _folder_spec(folder_text: str) -> AircraftSpec:
    folder = Path(folder_text)
    name = folder.name
    if not folder.is_dir():
        raise ValueError(f"aircraft folder {folder} does not exist; allowed: {_LAYOUT}")
    if not (folder / f"{name}.xml").is_file():
        raise ValueError(f"aircraft folder {folder} has no {name}.xml; allowed: {_LAYOUT}")
    spec_file = folder / SPEC_FILE
    try:
        given = tomllib.loads(spec_file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"aircraft folder {folder} has no {SPEC_FILE}; allowed: {_LAYOUT}, "
                         "giving at least cruise_speed_mps and bank_limit_deg") from None
    except (UnicodeDecodeError, tomllib.TOMLDecodeError, OSError) as e:
        raise ValueError(f"{spec_file}: cannot be read as TOML ({e}); allowed: a UTF-8 TOML "
                         f"file giving {', '.join(sorted(_GIVEN))}") from None
    unknown = sorted(set(given) - _GIVEN)
    if unknown:
        raise ValueError(f"{spec_file}: unknown key(s) {', '.join(unknown)}; allowed: "
                         f"{', '.join(sorted(_GIVEN))} (the rest comes from the model)")
    for key in ("cruise_speed_mps", "bank_limit_deg"):
        if key not in given:
            raise ValueError(f"{spec_file}: {key} is missing; allowed: a number (required)")

    fdm = open_model(JSBSIM_ROOT, name, folder.parent)
    mass = fdm["inertia/weight-lbs"] * LB
    area = fdm["metrics/Sw-sqft"] * FT**2
    # up to the model's declared stall angle, where its stall check acts (open_model gives
    # one derived from the curve to a model that declares none)
    cl_max = lift_curve(str(JSBSIM_ROOT), name, str(folder.parent)).cl_max(
        fdm["aero/alpha-max-rad"])
    # a table of the full spec, checked by the one validator (its derived entries included)
    table = {"root": "folder", "folder": folder_text, "mass_kg": mass, "wing_area_m2": area,
             "cl_max": cl_max, "design_altitude_m": 100.0, "max_load_factor": 2.0,
             "limit_load_factor": 3.8,
             "has_rudder": fdm.get_property_manager().hasNode("fcs/rudder-pos-rad"),
             "title": f"{name}, JSBSim model of the aircraft folder {folder}",
             "sources": [f"the JSBSim model and {SPEC_FILE} of {folder}"]}
    table.update(given)
    stall = math.sqrt(2.0 * mass * G0 / (RHO0 * area * cl_max))
    table["stall_speed_mps"] = stall
    cruise, bank = given["cruise_speed_mps"], given["bank_limit_deg"]
    if isinstance(cruise, int | float) and isinstance(bank, int | float) and 5.0 <= bank <= 75.0:
        table["turn_radius_m"] = cruise**2 / (G0 * math.tan(math.radians(bank)))
        table.setdefault("cruise_speed_range_mps",
                         [max(1.1 * stall, 0.85 * cruise), 1.15 * cruise])
    try:
        return parse_spec(name, table)
    except ValueError as e:
        raise ValueError(f"{spec_file}: {e} (the model's stall speed is {stall:.1f} m/s)") from None


def _is_aircraft_folder(folder: Path) -> bool:
    return (folder / f"{folder.name}.xml").is_file() and (folder / SPEC_FILE).is_file()
