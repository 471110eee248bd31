"""Aircraft specs: the few numbers a planner or a flyability check needs.

The specs live in ``aircraft/specs.toml``; :func:`parse_spec` validates one table
of it. Derived entries (stall speed, minimum turning radius) are stored in the
file for people to read, and checked here against the formulas that define
them, so that a spec cannot silently disagree with itself:

* 1 g stall speed at ISA sea level, ``V_s = sqrt(2 m g / (rho0 S CL_max))``;
* radius of a level coordinated turn at the bank limit,
  ``r = V^2 / (g tan(phi_max))``.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from types import MappingProxyType
from typing import Any

from flight.guidance import STANDARD_GRAVITY as G0  # one definition of g (m/s^2)

#: ISA sea-level density, kg/m^3.
RHO0 = 1.225
#: Relative tolerance for derived entries: they are written with 4 digits.
DERIVED_RTOL = 2e-3

SPECS_FILE = Path(__file__).with_name("specs.toml")

ROOTS = ("project", "jsbsim", "folder")


@dataclass(frozen=True)
class AircraftSpec:
    """Spec of one aircraft model (SI units, angles in radians)."""

    name: str
    title: str
    root: str
    mass: float
    wing_area: float
    cl_max: float
    stall_speed: float
    cruise_speed: float
    cruise_speed_min: float
    cruise_speed_max: float
    bank_limit: float
    min_turn_radius: float
    max_load_factor: float
    limit_load_factor: float  # g the structure takes (gusts included): the vehicle faults beyond
    design_altitude: float  # m above ground: where `ssm aircraft design/info` trim by default
    has_rudder: bool
    sources: tuple[str, ...]
    folder: str = ""  # root "folder": the aircraft folder (NAME/NAME.xml) it is loaded from

    def turn_radius(self, airspeed: float, bank: float | None = None) -> float:
        """Radius of a level coordinated turn, m, at ``bank`` (default: the limit)."""
        phi = self.bank_limit if bank is None else bank
        return airspeed**2 / (G0 * math.tan(phi))

    def stall_speed_at(self, density: float, load_factor: float = 1.0) -> float:
        """Stall true airspeed, m/s, at an air density and load factor."""
        return math.sqrt(2.0 * self.mass * G0 * load_factor / (density * self.wing_area * self.cl_max))


def _number(table: Mapping[str, Any], name: str, key: str, low: float, high: float) -> float:
    value = table.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"aircraft spec {name}: {key} = {value!r} must be a number in [{low}, {high}]")
    if not low <= value <= high:
        raise ValueError(f"aircraft spec {name}: {key} = {value!r} is outside [{low}, {high}]")
    return float(value)


def _flag(table: Mapping[str, Any], name: str, key: str) -> bool:
    value = table.get(key)
    if not isinstance(value, bool):
        raise ValueError(f"aircraft spec {name}: {key} = {value!r} must be true or false")
    return value


def _text(table: Mapping[str, Any], name: str, key: str, allowed: tuple[str, ...] = ()) -> str:
    value = table.get(key)
    if not isinstance(value, str) or (allowed and value not in allowed):
        choice = f"one of {', '.join(allowed)}" if allowed else "a string"
        raise ValueError(f"aircraft spec {name}: {key} = {value!r} must be {choice}")
    return value


def _check_derived(name: str, key: str, stored: float, formula: float) -> None:
    if not math.isclose(stored, formula, rel_tol=DERIVED_RTOL):
        raise ValueError(
            f"aircraft spec {name}: {key} = {stored!r} disagrees with its formula, "
            f"which gives {formula:.4g}"
        )


def parse_spec(name: str, table: Mapping[str, Any]) -> AircraftSpec:
    """Validate one ``[name]`` table of specs.toml; a bad entry raises ValueError naming it."""
    known = {
        "title", "root", "mass_kg", "wing_area_m2", "cl_max", "stall_speed_mps",
        "cruise_speed_mps", "cruise_speed_range_mps", "bank_limit_deg",
        "turn_radius_m", "max_load_factor", "limit_load_factor", "design_altitude_m",
        "has_rudder", "sources",
        "folder",
    }
    if "min_turn_radius_m" in table:  # its name before the turning radius had one name
        table = {("turn_radius_m" if k == "min_turn_radius_m" else k): v
                 for k, v in table.items()}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ValueError(f"aircraft spec {name}: unknown key(s) {', '.join(unknown)}")
    mass = _number(table, name, "mass_kg", 0.1, 1e5)
    area = _number(table, name, "wing_area_m2", 0.01, 1e3)
    cl_max = _number(table, name, "cl_max", 0.3, 4.0)
    stall = _number(table, name, "stall_speed_mps", 1.0, 150.0)
    cruise = _number(table, name, "cruise_speed_mps", 1.0, 300.0)
    bank_deg = _number(table, name, "bank_limit_deg", 5.0, 75.0)
    radius = _number(table, name, "turn_radius_m", 1.0, 1e5)
    n_max = _number(table, name, "max_load_factor", 1.0, 10.0)
    n_limit = _number(table, name, "limit_load_factor", 1.0, 15.0)
    altitude = _number(table, name, "design_altitude_m", 1.0, 20000.0)
    if n_limit < n_max:
        raise ValueError(f"aircraft spec {name}: limit_load_factor = {n_limit!r} is below "
                         f"max_load_factor = {n_max!r}; allowed: the structure's limit, at least "
                         "the manoeuvring limit the planners fly to")

    speeds = table.get("cruise_speed_range_mps")
    if (
        not isinstance(speeds, list)
        or len(speeds) != 2
        or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in speeds)
        or not stall < speeds[0] <= cruise <= speeds[1]
    ):
        raise ValueError(
            f"aircraft spec {name}: cruise_speed_range_mps = {speeds!r} must be "
            f"[low, high] with stall_speed_mps ({stall}) < low <= cruise_speed_mps ({cruise}) <= high"
        )
    sources = table.get("sources")
    if not isinstance(sources, list) or not sources or not all(isinstance(s, str) for s in sources):
        raise ValueError(f"aircraft spec {name}: sources = {sources!r} must be a non-empty list of strings")

    bank = math.radians(bank_deg)
    _check_derived(name, "stall_speed_mps", stall, math.sqrt(2.0 * mass * G0 / (RHO0 * area * cl_max)))
    _check_derived(name, "turn_radius_m", radius, cruise**2 / (G0 * math.tan(bank)))
    if n_max < 1.0 / math.cos(bank):
        raise ValueError(
            f"aircraft spec {name}: max_load_factor = {n_max!r} is below the "
            f"{1.0 / math.cos(bank):.3f} of a level turn at bank_limit_deg = {bank_deg!r}"
        )

    root = _text(table, name, "root", ROOTS)
    folder = table.get("folder", "")
    if (root == "folder") != bool(folder) or not isinstance(folder, str):
        raise ValueError(f"aircraft spec {name}: folder = {folder!r} must name the aircraft "
                         "folder exactly when root = 'folder'")
    return AircraftSpec(
        name=name,
        title=_text(table, name, "title"),
        root=root,
        mass=mass,
        wing_area=area,
        cl_max=cl_max,
        stall_speed=stall,
        cruise_speed=cruise,
        cruise_speed_min=float(speeds[0]),
        cruise_speed_max=float(speeds[1]),
        bank_limit=bank,
        min_turn_radius=radius,
        max_load_factor=n_max,
        limit_load_factor=n_limit,
        design_altitude=altitude,
        has_rudder=_flag(table, name, "has_rudder"),
        sources=tuple(sources),
        folder=folder,
    )


@cache
def all_specs() -> Mapping[str, AircraftSpec]:
    """Every spec in specs.toml, validated, by model name (read once, read-only)."""
    with SPECS_FILE.open("rb") as f:
        document = tomllib.load(f)
    return MappingProxyType({name: parse_spec(name, table) for name, table in document.items()})
