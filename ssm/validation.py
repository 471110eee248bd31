"""Declarative validation of TOML tables into plain Python values.

Every failure is a :class:`ConfigError` whose message is one line naming the key, the value
and what is allowed (DESIGN.md "Conventions"). Scenario and experiment files share this.
"""

from __future__ import annotations

import math
import re
import tempfile
import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any


class ConfigError(ValueError):
    """A bad configuration value; the message is a single line meant for the user."""


_MISSING = object()


def one_line(message: object) -> str:
    """``message`` as one line: a value quoted in it may hold newlines or other control
    characters (a name = "0\n" from a user's file), which are shown escaped."""
    text = str(message)
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in text)


def describe(value: Any) -> str:
    """A short rendering of a TOML value for error messages."""
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, dict):
        return "a table"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def type_name(value: Any) -> str:
    return {
        bool: "boolean",
        int: "integer",
        float: "float",
        str: "string",
        list: "array",
        dict: "table",
    }.get(type(value), type(value).__name__)


@dataclass(frozen=True)
class Field:
    """One key of a table: how to check it and its default (``required`` when none)."""

    check: Callable[[str, Any], Any]
    default: Any = _MISSING
    help: str = ""

    @property
    def required(self) -> bool:
        return self.default is _MISSING


def fail(key: str, value: Any, allowed: str, problem: str = "is not allowed") -> ConfigError:
    return ConfigError(f"{key} = {describe(value)} {problem}; allowed: {allowed}")


# ---------------------------------------------------------------------------------- checks


def number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> Callable[[str, Any], float]:
    """A real number in an interval (integers are accepted and converted)."""
    allowed = _interval_text("a number", lo, hi, lo_open, hi_open)

    def check(key: str, value: Any) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise fail(key, value, allowed, f"has the wrong type ({type_name(value)})")
        v = float(value)
        if not math.isfinite(v) or not _in_interval(v, lo, hi, lo_open, hi_open):
            raise fail(key, value, allowed, "is out of range")
        return v

    return check


def integer(lo: int | None = None, hi: int | None = None) -> Callable[[str, Any], int]:
    """A whole number in a closed interval."""
    allowed = _interval_text("an integer", lo, hi, False, False)

    def check(key: str, value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                problem = "is a float, not an integer"
            else:
                problem = f"has the wrong type ({type_name(value)})"
            raise fail(key, value, allowed, problem)
        if not _in_interval(value, lo, hi, False, False):
            raise fail(key, value, allowed, "is out of range")
        return int(value)

    return check


def choice(*options: str) -> Callable[[str, Any], str]:
    allowed = "one of " + ", ".join(repr(o) for o in options)

    def check(key: str, value: Any) -> str:
        if not isinstance(value, str):
            raise fail(key, value, allowed, f"has the wrong type ({type_name(value)})")
        if value not in options:
            raise fail(key, value, allowed, "is not a known value")
        return value

    return check


def boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise fail(key, value, "true or false", f"has the wrong type ({type_name(value)})")
    return value


def string(key: str, value: Any) -> str:
    if not isinstance(value, str) or not value.strip():
        raise fail(key, value, "a non-empty string", f"has the wrong type ({type_name(value)})")
    return value


_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")


def name_string(key: str, value: Any) -> str:
    """A name that becomes a file or folder name: letters, digits, '.', '_' and '-', not
    starting with '.' (so it cannot climb out of the folder it is written in)."""
    allowed = "a name of letters, digits, '.', '_' and '-' (at most 100, not starting with '.')"
    if not isinstance(value, str) or not _NAME.match(value):
        raise fail(key, value, allowed)
    return value


def point_list(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    """An array of [x, y] pairs of finite numbers (metres)."""
    allowed = "an array of [x, y] pairs in metres, e.g. [[10.0, 20.0], [50.0, 50.0]]"
    if not isinstance(value, list) or not value:
        raise fail(key, value, allowed, "is not a non-empty array of points")
    out = []
    for p in value:
        ok = (
            isinstance(p, list)
            and len(p) == 2
            and all(isinstance(c, int | float) and not isinstance(c, bool) for c in p)
            and all(math.isfinite(float(c)) for c in p)
        )
        if not ok:
            raise fail(key, value, allowed, f"has an entry {describe(p)} that is not an [x, y] pair")
        out.append((float(p[0]), float(p[1])))
    return tuple(out)


def _in_interval(v: float, lo, hi, lo_open: bool, hi_open: bool) -> bool:
    if lo is not None and (v < lo or (lo_open and v == lo)):
        return False
    return not (hi is not None and (v > hi or (hi_open and v == hi)))


def _interval_text(kind: str, lo, hi, lo_open: bool, hi_open: bool) -> str:
    if lo is not None and hi is not None:
        return f"{kind} in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}"
    if lo is not None:
        return f"{kind} {'>' if lo_open else '>='} {lo}"
    if hi is not None:
        return f"{kind} {'<' if hi_open else '<='} {hi}"
    return kind


# ---------------------------------------------------------------------------------- tables


def read_table(
    table: Any, schema: Mapping[str, Field], prefix: str, *, extra_ok: bool = False
) -> dict[str, Any]:
    """Check ``table`` against ``schema``: unknown keys, missing keys, each value's check.

    ``prefix`` is the dotted name of the table (``"targets"``) used in messages.
    """
    where = prefix or "the top level"
    if not isinstance(table, dict):
        raise ConfigError(
            f"{prefix} = {describe(table)} has the wrong type ({type_name(table)}); allowed: a table"
        )
    if not extra_ok:
        for key in table:
            if key not in schema:
                allowed = ", ".join(sorted(schema)) or "none"
                raise ConfigError(
                    f"unknown key '{_join(prefix, key)}'; allowed keys in {where}: {allowed}"
                )
    out: dict[str, Any] = {}
    for key, spec in schema.items():
        full = _join(prefix, key)
        if key in table:
            out[key] = spec.check(full, table[key])
        elif spec.required:
            raise ConfigError(f"missing key '{full}'; {spec.help or 'it is required'}")
        else:
            out[key] = spec.default
    return out


def _join(prefix: str, key: str) -> str:
    return f"{prefix}.{key}" if prefix else key


def read_text_file(path: str | Path, expected: str) -> str:
    """The text of a UTF-8 file the user named; a missing, unreadable, folder or binary
    file is a one-line ConfigError that says what ``expected`` (e.g. "a TOML file") is."""
    p = Path(path)
    try:
        return p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"no such file: {p}; expected {expected}") from None
    except IsADirectoryError:
        raise ConfigError(f"{p} is a folder; expected {expected}") from None
    except PermissionError:
        raise ConfigError(f"{p} cannot be read (permission denied); expected {expected} "
                          "you may read") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{p} is not a UTF-8 text file (byte {exc.start} is "
                          f"0x{exc.object[exc.start]:02x}); expected {expected}") from None
    except OSError as exc:
        raise ConfigError(f"{p} cannot be read ({exc.strerror or exc}); expected "
                          f"{expected}") from None


def output_folder(path: str | Path, option: str) -> Path:
    """``path`` as a folder to write into -- checked before any work starts, and nothing
    made: the folder itself if it exists, else the nearest folder above it that does, must
    take a file; a one-line ConfigError naming ``option`` if a part of it is a file or it
    cannot be written."""
    p = Path(path)
    allowed = "allowed: a folder (new or existing) you can write to"
    if p.exists() and not p.is_dir():
        raise ConfigError(f"{option} '{p}' is a file; {allowed}")
    base = p
    while not base.exists() and base != base.parent:
        base = base.parent
    if not base.is_dir():
        raise ConfigError(f"{option} '{p}' cannot be created ('{base}' is a file); {allowed}")
    try:  # the one test that holds for every user and file system: write a file there
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        raise ConfigError(f"{option} '{p}' is not writable ({exc.strerror or exc}); "
                          f"{allowed}") from None
    return p


def output_file(path: str | Path, option: str) -> Path:
    """``path`` as a file to write, its folder created if missing -- checked before any
    work starts; a one-line ConfigError naming ``option`` if it is a folder or cannot be
    written."""
    p = Path(path)
    allowed = "allowed: a file path in a folder you can write to"
    if p.is_dir():
        raise ConfigError(f"{option} '{p}' is a folder; {allowed}")
    parent = p.parent
    if parent.exists() and not parent.is_dir():
        raise ConfigError(f"{option} '{p}': '{parent}' is a file, not a folder; {allowed}")
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"{option} '{p}': its folder cannot be created "
                          f"({exc.strerror or exc}); {allowed}") from None
    existed = p.exists()
    try:  # open it for appending (nothing written), and leave no empty file behind
        with p.open("a"):
            pass
    except OSError as exc:
        raise ConfigError(f"{option} '{p}' is not writable ({exc.strerror or exc}); "
                          f"{allowed}") from None
    if not existed:
        p.unlink()
    return p


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file; a missing, unreadable or binary file or a syntax error is a
    one-line ConfigError."""
    p = Path(path)
    text = read_text_file(p, "a TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p} is not valid TOML: {exc}") from None


# ------------------------------------------------------------- command-line arguments


def add_turn_radius_option(parser, help: str, type: Callable[[str], float] = float) -> None:
    """``--turn-radius M`` (dest ``turn_radius``): the one name of the turning radius on
    every command (scenario key ``agents.turn_radius``, outputs ``turn_radius_m``); the old
    ``--r-c`` still works, with a one-line deprecation warning."""
    import argparse
    import sys

    class _Deprecated(argparse.Action):
        def __call__(self, parser, namespace, values, option_string=None):
            print(f"{parser.prog}: warning: {option_string} is deprecated; use --turn-radius",
                  file=sys.stderr)
            setattr(namespace, self.dest, values)

    parser.add_argument("--turn-radius", dest="turn_radius", type=type, metavar="M", help=help)
    parser.add_argument("--r-c", dest="turn_radius", type=type, action=_Deprecated,
                        help=argparse.SUPPRESS)


def positive_float_arg(text: str) -> float:
    """argparse ``type=``: a finite number > 0 (argparse prints the one-line error)."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: a number > 0")
    return value


MAX_CASES = 1_000_000  # cases per cell and planner, in an experiment file or --cases
MAX_WORKERS = 1024  # local worker processes of a sweep (each a Python process of 0.1-0.3 GB)
#: The speeds a UAV (an agent, a plan file's, --speed) may fly, m/s: below, a flight of a
#: plan's legs takes years of simulated time (a plan at 1e-12 m/s hung ssm export)
SPEED_RANGE = (0.1, 1000.0)
#: The largest turning radius a scenario, a plan or a re-fly names, m (beyond it no turn
#: is flown: the legs are straight lines)
MAX_TURN_RADIUS_M = 100_000.0
#: Flying heights above home, m (mission.height, ssm serve --height)
HEIGHT_RANGE = (1.0, 10_000.0)


def speed_problem(value: Any) -> str | None:
    """Why ``value`` is not a UAV speed (the tail of a one-line error), or None."""
    lo, hi = SPEED_RANGE
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and lo <= value <= hi):
        return f"is not allowed; allowed: a speed in [{lo:g}, {hi:g}] m/s"
    return None


def speed_arg(text: str) -> float:
    """argparse ``type=`` for a UAV speed (:data:`SPEED_RANGE`)."""
    import argparse

    try:
        value = float(text)
    except ValueError:
        value = math.nan
    problem = speed_problem(value)
    if problem:
        raise argparse.ArgumentTypeError(f"{text!r} {problem}")
    return value


def _bounded_int_arg(limit: int, what: str):
    """argparse ``type=``: a whole number in [1, ``limit``] (``what`` it counts)."""

    def parse(text: str) -> int:
        import argparse

        value = positive_int_arg(text)
        if value > limit:
            raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: an integer in "
                                             f"[1, {limit}] ({what})")
        return value

    return parse


#: argparse ``type=`` for --cases, bounded as the file's key, and for --workers
cases_arg = _bounded_int_arg(MAX_CASES, "as an experiment's cases")
workers_arg = _bounded_int_arg(MAX_WORKERS, "local worker processes")


def positive_int_arg(text: str) -> int:
    """argparse ``type=``: a whole number >= 1."""
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; allowed: an integer >= 1")
    return value
