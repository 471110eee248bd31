"""Experiment files: a base scenario, the axes to sweep, the planners to compare, the number of
cases and the figures and tables to draw (docs/experiments.md).

Loading validates everything up front, including every scenario the axes produce, so a sweep
never starts with a value that would fail half-way. Each case's seed comes from the
experiment seed and the case's key (its scenario cell and case index) through
``numpy.random.SeedSequence``: a result never depends on worker count, executor or order.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ssm.scenario import apply_overrides, scenario_from_dict
from ssm.validation import (
    MAX_CASES,
    ConfigError,
    Field,
    choice,
    describe,
    integer,
    load_toml,
    name_string,
    read_table,
    string,
)

# Deterministic per-case metrics (flattened summary keys) and the timing ones, which vary
# from run to run and are kept apart so result rows can be compared exactly.
METRICS = (
    "average_reward",
    "average_uncertainty",  # chapter 5: mean over steps of sum_lambda E_lambda (def. 3.2)
    "mean_known",
    "targets_detected",
    "detections",
    "redetections",
    "losses",
    "replans",
    "first_detection_s",
    "sim_time_s",
    "outside_arena_fraction",  # of the steps, averaged over the agents
)
TIMINGS = (
    "planning_time_s.mean",
    "planning_time_s.median",
    "planning_time_s.max",
    "planning_time_s.count",
    "planning_cpu_s.mean",  # CPU time of the planning thread: unlike the wall time above,
    "planning_cpu_s.median",  # not inflated by other processes on the same cores
    "planning_cpu_s.max",
    "wall_time_s",
    "worker_max_rss_mb",  # peak memory of the worker process after this case
    "reference_plan_cpu_s",  # ssm.reference_plan: the same plan, timed beside the case
)


@dataclass(frozen=True)
class Axis:
    """One swept dimension: ``name`` and, per value, the dotted scenario keys it sets and
    the label used in tables and plots."""

    name: str
    settings: tuple[dict[str, Any], ...]
    labels: tuple[Any, ...]


@dataclass(frozen=True)
class FigureSpec:
    name: str
    metric: str
    x: str  # an axis name
    series: str  # "planner" or an axis name
    panels: tuple[str, ...]  # axes with one subplot per value combination
    kind: str  # "line" | "bar"
    title: str


@dataclass(frozen=True)
class TableSpec:
    name: str
    metric: str
    rows: str  # "planner" or an axis name
    columns: str  # an axis name or "planner"
    title: str
    planner: str = ""  # only this planner's cases ("": every planner, pooled unless a dimension)


@dataclass(frozen=True)
class Case:
    key: str  # canonical JSON of (cell, planner, case index): the results store's key
    cell: dict[str, Any]  # axis name -> label
    planner: str
    index: int
    scenario: dict[str, Any]  # the raw scenario document of this case
    seed_words: tuple[int, ...]  # SeedSequence spawn key


@dataclass(frozen=True)
class Experiment:
    name: str
    title: str
    source: str
    seed: int
    cases: int
    planners: tuple[str, ...]
    metrics: tuple[str, ...]
    base: dict[str, Any]  # the base scenario document with [set] applied
    axes: tuple[Axis, ...]
    planner_settings: dict[str, dict[str, Any]]
    figures: tuple[FigureSpec, ...]
    tables: tuple[TableSpec, ...]
    constraints: tuple[Constraint, ...] = ()
    paired_axes: tuple[str, ...] = ()  # axes left out of the case seed (paired comparisons)

    @property
    def cells(self) -> list[dict[str, Any]]:
        """Every combination of axis values that satisfies the constraints, as axis name ->
        label, in file order."""
        out = []
        for combo in itertools.product(*[range(len(a.labels)) for a in self.axes]):
            cell = {a.name: a.labels[i] for a, i in zip(self.axes, combo)}
            # constraints compare the values an axis sets (inf, not its label "inf")
            values = {a.name: a.settings[i].get(a.name, a.labels[i])
                      for a, i in zip(self.axes, combo)}
            if all(k.holds(values) for k in self.constraints):
                out.append(cell)
        return out

    def identity(self) -> str:
        """A hash of everything that determines the results (not the number of cases, the
        workers or the output folder): a results store remembers it and refuses another."""
        doc = {
            "base": self.base,
            "axes": [[a.name, list(a.settings), list(a.labels)] for a in self.axes],
            "planners": list(self.planners),
            "planner_settings": self.planner_settings,
            "seed": self.seed,
            "constraints": [c.text for c in self.constraints],
        }
        if self.paired_axes:  # (absent when empty: stores made before the key stay valid)
            doc["paired_axes"] = list(self.paired_axes)
        return hashlib.sha256(_canonical(doc).encode()).hexdigest()

    def case_list(self, cases: int | None = None) -> list[Case]:
        """All cases, case index outermost so partial results cover every cell evenly."""
        n = self.cases if cases is None else cases
        out = []
        cells = self.cells
        for index in range(n):
            for cell in cells:
                words = _seed_words(
                    {k: v for k, v in cell.items() if k not in self.paired_axes}, index)
                for planner in self.planners:
                    out.append(Case(
                        key=_canonical({"cell": cell, "planner": planner, "case": index}),
                        cell=cell,
                        planner=planner,
                        index=index,
                        scenario=self.scenario_for(cell, planner),
                        seed_words=words,
                    ))
        return out

    def scenario_for(self, cell: dict[str, Any], planner: str) -> dict[str, Any]:
        overrides: dict[str, Any] = {}
        for axis in self.axes:
            overrides.update(axis.settings[axis.labels.index(cell[axis.name])])
        overrides["planner.name"] = planner
        for key, value in self.planner_settings.get(planner, {}).items():
            overrides[f"planner.{key}"] = value
        return apply_overrides(self.base, overrides)


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _seed_words(cell: dict[str, Any], index: int) -> tuple[int, ...]:
    # The planner is deliberately not part of the seed: every planner meets the same targets
    # in case i of a cell (paired comparisons, docs/decisions.md).
    digest = hashlib.sha256(_canonical(cell).encode()).digest()
    return (*np.frombuffer(digest[:8], dtype="<u4").tolist(), index)


# ------------------------------------------------------------------------------ loading

_TOP = {
    "name": Field(name_string, help="name the experiment (used for the results folder)"),
    "title": Field(string, ""),
    "scenario": Field(string, help="give the base scenario file, relative to this file"),
    "seed": Field(integer(0, 2**63 - 1), 0),
    "cases": Field(integer(1, MAX_CASES), 100),
    "planners": Field(lambda k, v: _names(k, v), help="list the planners to compare"),
    "metrics": Field(lambda k, v: _metric_list(k, v), ("average_reward",)),
    "set": Field(lambda k, v: v, {}),
    "axes": Field(lambda k, v: v, {}),
    "planner_settings": Field(lambda k, v: v, {}),
    "figures": Field(lambda k, v: v, []),
    "tables": Field(lambda k, v: v, []),
    "constraints": Field(lambda k, v: _constraints(k, v), ()),
    "paired_axes": Field(lambda k, v: _axis_list(k, v), ()),
}

_OPS = {
    "<": lambda a, b: a < b,
    "<=": lambda a, b: a <= b,
    ">": lambda a, b: a > b,
    ">=": lambda a, b: a >= b,
    "==": lambda a, b: a == b,
    "!=": lambda a, b: a != b,
}


@dataclass(frozen=True)
class Constraint:
    """``"LEFT OP RIGHT"``: a cell is swept only when it holds; LEFT and RIGHT are axis names
    or numbers (e.g. ``"targets.count >= agents.count"``: the thesis's n >= m)."""

    text: str
    left: str
    op: str
    right: str

    def holds(self, cell: dict[str, Any]) -> bool:
        a, b = _operand(self.left, cell), _operand(self.right, cell)
        try:
            return _OPS[self.op](a, b)
        except TypeError:
            raise ConfigError(
                f"constraints: {self.text!r} compares {describe(a)} with {describe(b)}; "
                "allowed: axes with numeric values"
            ) from None


def _operand(token: str, cell: dict[str, Any]) -> Any:
    if token in cell:
        return cell[token]
    return float(token)


def _constraints(key: str, value: Any) -> tuple[Constraint, ...]:
    allowed = "an array of strings 'AXIS OP AXIS' or 'AXIS OP NUMBER' with OP one of " + (
        ", ".join(_OPS)
    )
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{key} = {describe(value)} is not allowed; allowed: {allowed}")
    out = []
    for text in value:
        parts = text.split()
        if len(parts) != 3 or parts[1] not in _OPS:
            raise ConfigError(f"{key} entry {text!r} is not allowed; allowed: {allowed}")
        out.append(Constraint(text, *parts))
    return tuple(out)


def _names(key: str, value: Any) -> tuple[str, ...]:
    ok = isinstance(value, list) and value and all(isinstance(v, str) and v for v in value)
    if not ok or len(set(value)) != len(value):
        raise ConfigError(
            f"{key} = {describe(value)} is not allowed; allowed: a non-empty array of distinct "
            "planner names, e.g. [\"reactive\", \"fsoa\"]"
        )
    return tuple(value)


def _axis_list(key: str, value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{key} = {describe(value)} is not allowed; allowed: an array of axis "
                          "names, e.g. [\"agents.turn_radius\"]")
    return tuple(value)


def _metric(key: str, value: Any) -> str:
    known = (*METRICS, *TIMINGS)
    if value not in known:
        raise ConfigError(
            f"{key} = {describe(value)} is not a known metric; allowed: {', '.join(known)}"
        )
    return value


def _metric_list(key: str, value: Any) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigError(f"{key} = {describe(value)} is not allowed; allowed: an array of metrics")
    return tuple(_metric(key, v) for v in value)


def _flatten(table: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested TOML tables -> dotted keys (``[set.time] duration = 1`` == ``"time.duration"``)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        full = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, full))
        else:
            out[full] = v
    return out


def _read_axes(raw: Any) -> tuple[Axis, ...]:
    if not isinstance(raw, dict):
        raise ConfigError(f"axes = {describe(raw)} has the wrong type; allowed: a table")
    axes = []
    for name, values in _flatten_axes(raw).items():
        key = f"axes.{name}"
        if not isinstance(values, list) or not values:
            raise ConfigError(
                f"{key} = {describe(values)} is not allowed; allowed: a non-empty array of "
                "values, or of tables of dotted scenario keys (with an optional 'label')"
            )
        settings, labels = [], []
        for v in values:
            if isinstance(v, dict):
                v = dict(v)
                label = v.pop("label", None)
                flat = _flatten(v)
                if not flat:
                    raise ConfigError(f"{key} has an empty table; allowed: dotted scenario keys")
                settings.append(flat)
                labels.append(label if label is not None else _label(flat))
            elif name == TURN_RADIUS_AXIS:
                settings.append(_turn_radius_setting(key, v))
                labels.append(v)
            else:
                settings.append({name: v})
                labels.append("inf" if isinstance(v, float) and math.isinf(v) else v)
        if len(set(map(str, labels))) != len(labels):
            raise ConfigError(f"{key} has repeated values {describe(labels)}; allowed: distinct")
        axes.append(Axis(name, tuple(settings), tuple(labels)))
    return tuple(axes)


TURN_RADIUS_AXIS = "turn_radius"  # the turning radius as a study's axis (a quantity, not a key)


def _turn_radius_setting(key: str, value: Any) -> dict[str, Any]:
    """An axis ``turn_radius = [0, 5, ...]`` (m): 0 is the thesis's vehicle, which turns on
    the spot (kinematic); r > 0 the Dubins vehicle of minimum turning radius r."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not (
            math.isfinite(value) and value >= 0):
        raise ConfigError(f"{key} value {describe(value)} is not allowed; allowed: a turning "
                          "radius in m, 0 for the kinematic vehicle")
    if value == 0:
        return {"agents.vehicle": "kinematic"}
    return {"agents.vehicle": "dubins", "agents.turn_radius": float(value)}


def _flatten_axes(raw: dict[str, Any]) -> dict[str, Any]:
    # [axes.targets] count = [...] and "targets.count" = [...] are the same axis
    out: dict[str, Any] = {}
    for k, v in raw.items():
        if isinstance(v, dict):
            for kk, vv in _flatten_axes(v).items():
                out[f"{k}.{kk}"] = vv
        else:
            out[k] = v
    return out


def _label(flat: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in flat.items())


_FIGURE = {
    "name": Field(name_string, help="name the figure (its PNG file name)"),
    "metric": Field(_metric, "average_reward"),
    "x": Field(string, help="name the axis on the x axis"),
    "series": Field(string, "planner"),
    "panels": Field(lambda k, v: tuple(_names(k, v)) if v else (), ()),
    "kind": Field(choice("line", "bar"), "line"),
    "title": Field(string, ""),
}
_TABLE = {
    "name": Field(name_string, help="name the table"),
    "metric": Field(_metric, "planning_cpu_s.mean"),
    "rows": Field(string, "planner"),
    "columns": Field(string, help="name the axis whose values are the columns"),
    "title": Field(string, ""),
    "planner": Field(string, ""),
}


def experiment_from_dict(raw: dict[str, Any], source: Path) -> Experiment:
    top = read_table(raw, _TOP, "")
    base_path = (source.parent / top["scenario"]).resolve()
    try:
        base_doc = load_toml(base_path)
    except ConfigError as exc:
        where = ("" if Path(top["scenario"]).is_absolute() else
                 f" (a relative path is taken from the experiment file's folder, "
                 f"{source.parent.resolve()})")
        raise ConfigError(f"scenario = {describe(top['scenario'])}: {exc}{where}") from None
    if not isinstance(top["set"], dict):
        raise ConfigError(f"set = {describe(top['set'])} has the wrong type; allowed: a table")
    base = apply_overrides(base_doc, _flatten(top["set"]))
    axes = _read_axes(top["axes"])
    names = {a.name for a in axes}
    settings = top["planner_settings"]
    if not isinstance(settings, dict) or not all(isinstance(v, dict) for v in settings.values()):
        raise ConfigError("planner_settings must hold one table per planner, e.g. "
                          "[planner_settings.reactive]")
    axis_keys = {key for a in axes for setting in a.settings for key in setting}
    for p, table in settings.items():
        for key in table:
            if f"planner.{key}" in axis_keys:
                raise ConfigError(
                    f"planner_settings.{p}.{key} would override the axis that sets "
                    f"planner.{key}; allowed: a planner setting or an axis for a key, not both"
                )
    for p in settings:
        if p not in top["planners"]:
            raise ConfigError(
                f"planner_settings.{p} names a planner that is not in planners; allowed: "
                + ", ".join(top["planners"])
            )
    figures = tuple(
        FigureSpec(**read_table(f, _FIGURE, f"figures[{i}]"))
        for i, f in enumerate(_table_list(top["figures"], "figures"))
    )
    tables = tuple(
        TableSpec(**read_table(t, _TABLE, f"tables[{i}]"))
        for i, t in enumerate(_table_list(top["tables"], "tables"))
    )
    dims = names | {"planner"}
    for c in top["constraints"]:
        for token in (c.left, c.right):
            if token not in names:
                try:
                    float(token)
                except ValueError:
                    raise ConfigError(
                        f"constraints entry {c.text!r} names {token!r}, which is neither an axis "
                        f"nor a number; allowed axes: {', '.join(sorted(names))}"
                    ) from None
    for name in top["paired_axes"]:
        if name not in names:
            raise ConfigError(
                f"paired_axes names {name!r}, which is not an axis; allowed: "
                + ", ".join(sorted(names))
            )
    for i, f in enumerate(figures):
        for key, value in [("x", f.x), ("series", f.series)] + [("panels", p) for p in f.panels]:
            if value not in dims:
                raise ConfigError(
                    f"figures[{i}].{key} = {describe(value)} is not an axis; allowed: "
                    + ", ".join(sorted(dims))
                )
    for i, t in enumerate(tables):
        for key, value in (("rows", t.rows), ("columns", t.columns)):
            if value not in dims:
                raise ConfigError(
                    f"tables[{i}].{key} = {describe(value)} is not an axis; allowed: "
                    + ", ".join(sorted(dims))
                )
        if t.planner and t.planner not in top["planners"]:
            raise ConfigError(
                f"tables[{i}].planner = {describe(t.planner)} is not one of the planners; "
                "allowed: " + ", ".join(repr(p) for p in top["planners"])
            )
    exp = Experiment(
        name=top["name"],
        title=top["title"] or top["name"],
        source=str(source),
        seed=top["seed"],
        cases=top["cases"],
        planners=top["planners"],
        metrics=top["metrics"],
        base=base,
        axes=axes,
        planner_settings={k: dict(v) for k, v in settings.items()},
        figures=figures,
        tables=tables,
        constraints=top["constraints"],
        paired_axes=top["paired_axes"],
    )
    if not exp.cells:
        raise ConfigError("constraints exclude every cell of the axes; allowed: constraints that "
                          "keep at least one cell")
    _check_every_cell(exp)
    return exp


def _table_list(value: Any, key: str) -> list[dict[str, Any]]:
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ConfigError(f"{key} must be an array of tables, e.g. [[{key}]]")
    return value


def _check_every_cell(exp: Experiment) -> None:
    """Validate the scenario of every (cell, planner) now, naming the cell on failure."""
    from ssm.build import check_buildable

    for cell in exp.cells:
        for planner in exp.planners:
            try:
                check_buildable(scenario_from_dict(exp.scenario_for(cell, planner)))
            except ConfigError as exc:
                where = ", ".join(f"{k}={v}" for k, v in cell.items()) or "the base scenario"
                raise ConfigError(f"{exc} (in cell {where}, planner {planner})") from None


def study_of_scenario(scenario: str | Path, vary: dict[str, list[Any]], *,
                      planners: tuple[str, ...] = (), cases: int = 30,
                      overrides: dict[str, Any] | None = None, name: str | None = None,
                      seed: int | None = None,
                      planner_settings: dict[str, dict[str, Any]] | None = None) -> Experiment:
    """A one-command study (``ssm sweep SCENARIO --vary KEY=V1,V2,...``): the experiment
    whose axes are the dotted scenario keys of ``vary`` with their values, over
    ``planners`` (default the scenario's own) with ``planner_settings`` and ``seed`` (default
    the scenario's), the same as an experiment file with those ``[axes]`` would be; a line
    figure and a table of its metric against the first axis."""
    p = Path(scenario)
    doc = load_toml(p)
    base = apply_overrides(doc, overrides or {})
    kind = base.get("targets", {}).get("kind", "random")
    metric = "average_uncertainty" if kind == "evasive" else "average_reward"
    own = base.get("planner", {}).get("name")
    first = next(iter(vary), None)
    if first is None:
        raise ConfigError("--vary is missing; allowed: one or more --vary KEY=V1,V2,...")
    stem = "".join(ch if ch.isalnum() or ch in "-_" else "_" for ch in p.stem)
    raw: dict[str, Any] = {
        "name": name or f"{stem}-vary",
        "title": f"{p.stem}: {metric} against " + ", ".join(vary),
        "scenario": p.name,
        "seed": int(base.get("seed", 0)) if seed is None else seed,
        "cases": cases,
        "planners": list(planners) or ([own] if own else []),
        "metrics": [metric, "planning_cpu_s.mean"],
        "set": dict(overrides or {}),
        "axes": {k: list(v) for k, v in vary.items()},
        "planner_settings": dict(planner_settings or {}),
        "figures": [{"name": "study", "metric": metric, "x": first, "series": "planner",
                     "kind": "line", "panels": [k for k in vary if k != first][:2]}],
        "tables": [{"name": "study", "metric": metric, "rows": "planner", "columns": first},
                   {"name": "planning_time", "metric": "planning_cpu_s.mean", "rows": "planner",
                    "columns": first, "title": "mean planning CPU time per plan"}],
    }
    try:
        return experiment_from_dict(raw, p)
    except ConfigError as exc:
        raise ConfigError(f"{p} --vary: {exc}") from None


def load_experiment(path: str | Path, overrides: dict[str, Any] | None = None) -> Experiment:
    """Read and validate an experiment file; ``overrides`` (dotted scenario keys) are set on
    its base scenario after its own ``[set]`` (``ssm sweep --set``)."""
    p = Path(path)
    try:
        raw = load_toml(p)
        own = raw.get("set", {})
        if overrides and isinstance(own, dict):  # (a [set] of the wrong type is reported)
            raw = {**raw, "set": {**_flatten(own), **overrides}}
        return experiment_from_dict(raw, p)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None


def flatten_summary(summary: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """The deterministic metrics and the timings of one run's summary, as flat dicts."""
    flat = _flatten(summary)
    metrics = {k: flat.get(k) for k in METRICS}
    outside = metrics["outside_arena_fraction"]
    if isinstance(outside, list):
        metrics["outside_arena_fraction"] = sum(outside) / len(outside) if outside else None
    return metrics, {k: flat.get(k) for k in TIMINGS}

