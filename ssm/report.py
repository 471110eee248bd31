"""`ssm report`: tables of a results store -- means with 95 % confidence intervals per
scenario cell and planner, the first planner against each other one paired on the same
cases (and each level of a paired axis against its first), and pivot tables such as the
thesis's planning-time Tables 4.1, 5.1 and 6.1-6.6."""

from __future__ import annotations

import json
import math
from collections import Counter, defaultdict
from typing import Any

from ssm.stats import Estimate, mean_ci, paired_ratio_ci
from ssm.store import ResultRow


def metric_value(row: ResultRow, metric: str) -> Any:
    """A metric or timing figure of the row; "A/B" is the ratio of two (e.g. the planning
    CPU per plan in reference plans, ``planning_cpu_s.mean/reference_plan_cpu_s``)."""
    if "/" in metric:
        a, b = (metric_value(row, m) for m in metric.split("/", 1))
        return a / b if isinstance(a, int | float) and isinstance(b, int | float) and b else None
    return row.metrics.get(metric, row.timing.get(metric))


def dimension_value(row: ResultRow, dim: str) -> Any:
    """The row's planner, or its cell's label on axis ``dim``."""
    return row.planner if dim == "planner" else row.cell.get(dim)


def group(rows: list[ResultRow], dims: list[str]) -> dict[tuple, list[ResultRow]]:
    out: dict[tuple, list[ResultRow]] = defaultdict(list)
    for r in rows:
        out[tuple(dimension_value(r, d) for d in dims)].append(r)
    return out


def estimate(rows: list[ResultRow], metric: str) -> tuple[Estimate, str]:
    """The estimate over the completed cases, and a status word for the group."""
    if rows and all(r.status == "infeasible" for r in rows):
        return mean_ci([]), "infeasible"
    done = [r for r in rows if r.status == "completed"]
    est = mean_ci(metric_value(r, metric) for r in done)
    infeasible = sum(r.status == "infeasible" for r in rows)
    failed = len(rows) - len(done) - infeasible
    notes = [f"{infeasible} infeasible"] if infeasible else []
    notes += [f"{failed} failed"] if failed else []
    return est, ", ".join(notes)


def _fmt(x: float, digits: int = 4) -> str:
    return "–" if not math.isfinite(x) else f"{x:.{digits}g}"


def metric_table(exp: dict[str, Any], rows: list[ResultRow], metric: str) -> str:
    dims = [a["name"] for a in exp["axes"]] + ["planner"]
    groups = group(rows, dims)
    head = [*dims, "cases", f"{metric} mean", "95 % CI", "note"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in _ordered_keys(exp, dims):
        if key not in groups:
            continue
        est, note = estimate(groups[key], metric)
        ci = f"[{_fmt(est.low)}, {_fmt(est.high)}]" if est.n > 1 else "–"
        mean = "infeasible" if note == "infeasible" else _fmt(est.mean)
        lines.append("| " + " | ".join([*map(str, key), str(est.n), mean, ci, note]) + " |")
    return "\n".join(lines)


def pivot_table(exp: dict[str, Any], rows: list[ResultRow], spec: dict[str, Any]) -> str:
    """Mean of ``spec['metric']`` with rows x columns from two dimensions (others pooled)."""
    r_dim, c_dim = spec["rows"], spec["columns"]
    r_vals, c_vals = dimension_labels(exp, r_dim), dimension_labels(exp, c_dim)
    if spec.get("planner"):  # (absent from stores made before the key)
        rows = [r for r in rows if r.planner == spec["planner"]]
    groups = group(rows, [r_dim, c_dim])
    unit = " s" if spec["metric"].startswith(("planning_", "wall_time_s")) and "/" not in spec[
        "metric"] else ""
    lines = [f"| {r_dim} \\ {c_dim} | " + " | ".join(map(str, c_vals)) + " |",
             "|" + "---|" * (len(c_vals) + 1)]
    for rv in r_vals:
        cells = []
        for cv in c_vals:
            est, note = estimate(groups.get((rv, cv), []), spec["metric"])
            if note == "infeasible":
                cells.append("infeasible")
            else:
                mixed = f" ({note})" if "infeasible" in note else ""  # pooled cells
                cells.append(_fmt(est.mean, 3) + (unit if est.n else "") + mixed)
        lines.append(f"| {rv} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def paired_values(rows: list[ResultRow], metric: str, dim: str, a: Any, b: Any
                  ) -> tuple[list[float], list[float]]:
    """The values of ``metric`` at level ``a`` and at level ``b`` of ``dim`` (a planner,
    or a value of a paired axis) on the cases both completed, in case order: the same case
    number flies the same seeds, so they pair."""
    by_case: dict[Any, dict[int, float]] = {a: {}, b: {}}
    for r in rows:
        side = dimension_value(r, dim)
        value = metric_value(r, metric)
        if side in by_case and r.status == "completed" and value is not None:
            by_case[side][r.case] = float(value)
    cases = sorted(set(by_case[a]) & set(by_case[b]))
    return [by_case[a][c] for c in cases], [by_case[b][c] for c in cases]


def paired_table(exp: dict[str, Any], rows: list[ResultRow], metric: str, dim: str, a: Any,
                 b: Any) -> str:
    """Per cell of the other dimensions, level ``a`` of ``dim`` (a planner, or a value of a
    paired axis) minus level ``b`` on the cases both completed (they fly the same seed): the
    mean difference with its Student-t 95 % interval, the ratio of a's mean to b's over those
    cases as a per-cent change with Fieller's 95 % interval, and in how many pairs ``a``
    scored higher."""
    dims = [x["name"] for x in exp["axes"] if x["name"] != dim]
    if dim != "planner":
        dims.append("planner")
    groups = group(rows, dims)
    head = [*dims, "pairs", f"{a} − {b}", "95 % CI", f"{a} higher", f"relative to {b}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in _ordered_keys(exp, dims):
        va, vb = paired_values(groups.get(key, []), metric, dim, a, b)
        if not va:
            continue
        diffs = [x - y for x, y in zip(va, vb)]
        est = mean_ci(diffs)
        ci = f"[{_fmt(est.low)}, {_fmt(est.high)}]" if est.n > 1 else "–"
        higher = f"{sum(d > 0 for d in diffs)} of {len(diffs)}"
        rel = _relative(va, vb)
        lines.append("| " + " | ".join([*map(str, key), str(est.n), _fmt(est.mean), ci,
                                         higher, rel]) + " |")
    return "\n".join(lines)


def _relative(a: list[float], b: list[float]) -> str:
    """(mean a − mean b) / |mean b| in per cent, with Fieller's interval of the paired ratio
    (dividing the difference's interval by mean b would ignore the noise in mean b)."""
    ratio = paired_ratio_ci(a, b)
    if not math.isfinite(ratio.mean):
        return "–"
    sign = math.copysign(1.0, sum(b))  # per cent of |mean b| keeps the sign of a − b

    def pct(r: float) -> float:
        return 100 * sign * (r - 1)

    text = f"{pct(ratio.mean):+.1f} %"
    if ratio.n > 1:
        low, high = sorted((pct(ratio.low), pct(ratio.high)))
        text += (f" [{low:+.1f}, {high:+.1f}] %" if math.isfinite(ratio.low)
                 else " [unbounded]")
    return text


def dimension_labels(exp: dict[str, Any], dim: str) -> list[Any]:
    if dim == "planner":
        return list(exp["planners"])
    return next(a["labels"] for a in exp["axes"] if a["name"] == dim)


def _ordered_keys(exp: dict[str, Any], dims: list[str]) -> list[tuple]:
    keys: list[tuple] = [()]
    for d in dims:
        keys = [(*k, v) for k in keys for v in dimension_labels(exp, d)]
    return keys


def provenance_line(rows: list[ResultRow]) -> str:
    """Which code versions the tables pool (issue 49), and how many rows each made."""
    from ssm.provenance import code_label

    labels = Counter(code_label(r.code) for r in rows)
    counts = ", ".join(f"{n} rows of {label}" for label, n in
                       sorted(labels.items(), key=lambda kv: (-kv[1], kv[0])))
    settings: dict[tuple, set] = defaultdict(set)
    for r in rows:
        settings[json.dumps(r.cell, sort_keys=True), r.planner].add(r.settings)
    mixed = sum(len(v - {None}) > 1 for v in settings.values())
    note = (f" {mixed} cell-planner pairs pool rows run with different settings."
            if mixed else "")
    if len(labels) > 1:
        return f"**The tables pool rows of {len(labels)} code versions:** {counts}.{note}"
    if not labels:
        return "No rows yet."
    (label, n), = labels.items()
    if label == "unknown":
        return (f"Code version: not recorded for all {n} rows (they predate the store's "
                f"provenance columns).{note}")
    return f"Code version: {label} (all {n} rows).{note}"


def _cpu(metric: str) -> str:
    """The CPU-time figure of a planning-time metric (planning_time_s.X -> planning_cpu_s.X)."""
    return metric.replace("planning_time_s", "planning_cpu_s")


def render_report(exp: dict[str, Any], rows: list[ResultRow]) -> str:
    total = len(rows)
    failed = [r for r in rows if r.status not in ("completed", "infeasible")]
    parts = [
        f"# {exp['title']}",
        "",
        f"Experiment `{exp['name']}` ({exp['source']}), seed {exp['seed']}: {total} cases "
        f"recorded of {exp['cases']} per cell and planner; {len(failed)} failed.",
        "Means over completed cases with Student-t 95 % confidence intervals.",
        "",
        provenance_line(rows),
    ]
    for metric in exp["metrics"]:
        parts += ["", f"## {metric}", "", metric_table(exp, rows, metric)]
    first, *others = exp["planners"]
    for other in others:
        for metric in exp["metrics"]:
            parts += ["", f"## {metric}: {first} − {other}, paired on the same cases", "",
                      paired_table(exp, rows, metric, "planner", first, other)]
    for dim in exp.get("paired_axes", []):  # (absent from stores made before the key)
        base, *levels = dimension_labels(exp, dim)
        for level in levels:
            for metric in exp["metrics"]:
                parts += ["", f"## {metric}: {dim} {level} − {base}, paired on the same cases",
                          "", paired_table(exp, rows, metric, dim, level, base)]
    specs = list(exp["tables"] or ([{
        "name": "planning_time", "metric": "planning_cpu_s.mean", "rows": "planner",
        "columns": exp["axes"][0]["name"], "title": "mean planning CPU time per plan",
    }] if exp["axes"] else []))
    if any("reference_plan_cpu_s" in r.timing for r in rows):
        specs += [dict(spec, name=f"{spec['name']}_in_reference_plans",
                       metric=f"{_cpu(spec['metric'])}/reference_plan_cpu_s",
                       title=f"{spec['title'] or spec['name']}, in reference plans (the "
                       "same plan timed beside each case: comparable across machines)")
                  for spec in specs if spec["metric"].startswith("planning_")]
    for spec in specs:
        parts += ["", f"## {spec['title'] or spec['name']}", "",
                  f"mean of `{spec['metric']}` per case"
                  + (f", {spec['planner']} only" if spec.get("planner") else ""), "",
                  pivot_table(exp, rows, spec)]
    infeasible: dict[tuple, str] = {}
    for r in rows:
        if r.status == "infeasible":
            infeasible.setdefault((r.planner, tuple(sorted(r.cell.items()))), r.error or "")
    if infeasible:
        parts += ["", "## Infeasible cells (not run)", ""]
        parts += [f"- {planner} {dict(cell)}: {reason}"
                  for (planner, cell), reason in infeasible.items()]
    if failed:
        parts += ["", "## Failed cases", ""]
        parts += [f"- {r.planner} {r.cell} case {r.case}: {r.status}: {r.error}"
                  for r in failed[:50]]
        if len(failed) > 50:
            parts.append(f"- ... and {len(failed) - 50} more")
    return "\n".join(parts) + "\n"
