"""`ssm plot`: comparative figures in the style of the thesis (a metric against one axis, one
line or bar group per planner, one panel per value of the panel axes), with 95 % intervals,
and beneath each panel the paired differences the conclusions rest on: planner A − planner
B (or level − first level of a paired axis) on the same cases, with its 95 % interval.

Labels and units come from :mod:`ssm.figure_style`; numeric axes are drawn to scale
(logarithmic where the values span a decade); the caption says what the points and the
bars are and over how many cases. Cells reported infeasible are marked, never drawn as a
value."""

from __future__ import annotations

import itertools
import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ssm.figure_style import (
    COLUMN_WIDTH,
    DPI,
    PAGE_WIDTH,
    SERIES_LINES,
    SERIES_MARKERS,
    apply_axis_scale,
    display_name,
    label,
    paper,
    quantity,
    symbol,
    tex_symbols,
    value_label,
)
from ssm.report import dimension_labels, estimate, group, paired_values
from ssm.stats import mean_ci
from ssm.store import ResultRow
from ssm.validation import ConfigError

FORMATS = ("png", "pdf", "svg")


def recorded_panels(exp: dict[str, Any], groups: dict[tuple, list[ResultRow]],
                    panel_dims: list[str]) -> list[tuple]:
    """The panel axes' value combinations, in file order, that hold at least one recorded
    case. A panel none was recorded for (a cell the constraints exclude, e.g. n < m, or one a
    partial sweep has not reached yet) is left out rather than drawn empty."""
    recorded = {key[:len(panel_dims)] for key in groups}
    combos = itertools.product(*[dimension_labels(exp, d) for d in panel_dims])
    return [pv for pv in combos if pv in recorded] or [()]


def paired_differences(rows: list[ResultRow], metric: str, dim: str, a: Any, b: Any):
    """Level ``a`` minus level ``b`` of ``dim`` on the cases both completed, as a
    :class:`ssm.stats.Estimate` (mean and Student-t 95 % interval)."""
    va, vb = paired_values(rows, metric, dim, a, b)
    return mean_ci(x - y for x, y in zip(va, vb))


def _different(a: str, b: str) -> bool:
    """Whether two titles say different things (not one a rewording of the other): under
    40 % of the words of the shorter are in the longer."""
    wa, wb = (set(t.lower().replace(",", " ").split()) for t in (a, b))
    return len(wa & wb) < 0.4 * min(len(wa), len(wb))


def _series_label(s_dim: str, value: Any) -> str:
    """A legend entry: a name as it is (a planner, a vehicle), a number with its symbol and
    unit ("$L_c$ = 50 m")."""
    if s_dim == "planner" or isinstance(value, str):
        return display_name(value)
    return value_label(s_dim, value)


def _count_text(counts: list[int]) -> str:
    counts = [c for c in counts if c > 0]
    if not counts:
        return "no"
    lo, hi = min(counts), max(counts)
    return f"{lo}" if lo == hi else f"{lo}-{hi}"


def panel_grid(exp: dict[str, Any], groups: dict[tuple, list[ResultRow]],
               panel_dims: list[str]) -> tuple[int, int, list[tuple[int, int, tuple]]]:
    """Rows, columns and the (row, column, values) of each panel: with two panel axes, a
    table of the first's values by the second's (a cell none was recorded for left blank,
    e.g. n < m), else the recorded panels in reading order, at most three a row."""
    panels = recorded_panels(exp, groups, panel_dims)
    if len(panel_dims) == 2 and panels != [()]:
        rows = list(dict.fromkeys(pv[0] for pv in panels))
        cols = list(dict.fromkeys(pv[1] for pv in panels))
        cols.sort(key=dimension_labels(exp, panel_dims[1]).index)
        return len(rows), len(cols), [(rows.index(a), cols.index(b), (a, b))
                                      for a, b in panels]
    n = len(panels)
    ncol = 1 if n == 1 else 2 if n in (2, 4) else 3
    return -(-n // ncol), ncol, [(*divmod(i, ncol), pv) for i, pv in enumerate(panels)]


def figure_title(exp: dict[str, Any], spec: dict[str, Any]) -> str:
    """The figure's title, and the experiment's beneath it where it says more (e.g. the
    L_c of Fig. 6.15), without repeating a "Fig. x.y:" both begin with."""
    import re

    figure = r"^(Fig(?:ure)?s?\.? ?[\d.\-–]+)\s*:\s*"  # "Fig. 6.15: ..."
    title = spec["title"] or f"{exp['title']}: {label(spec['metric'])}"
    extra = exp.get("title") or ""
    number = re.match(figure, title) or re.match(figure, extra)
    title, extra = re.sub(figure, "", title), re.sub(figure, "", extra)
    if spec["title"] and extra and _different(extra, title):
        title += f"\n{extra}"
    title = title[:1].upper() + title[1:]
    if number:
        first, _, rest = title.partition("\n")
        title = f"{first} (thesis {number.group(1)})" + (f"\n{rest}" if rest else "")
    return tex_symbols(title)


def draw_figure(exp: dict[str, Any], rows: list[ResultRow], spec: dict[str, Any],
                path: Path) -> Path:
    """One ``[[figures]]`` entry of ``exp`` drawn from ``rows`` into ``path`` (.png, .pdf or
    .svg), at the width it is printed (a column for one panel, else the page)."""
    with paper():
        return _draw_figure(exp, rows, spec, path)


def _draw_figure(exp, rows, spec, path) -> Path:
    x_dim, s_dim, metric = spec["x"], spec["series"], spec["metric"]
    used = {x_dim, s_dim, *spec["panels"]}
    # any other axis with several values gets its own panels rather than being pooled
    extra = [a["name"] for a in exp["axes"] if a["name"] not in used and len(a["labels"]) > 1]
    panel_dims = list(spec["panels"]) + extra
    xs_all, series = dimension_labels(exp, x_dim), dimension_labels(exp, s_dim)
    groups = group(rows, [*panel_dims, s_dim, x_dim])
    nrow, ncol, panels = panel_grid(exp, groups, panel_dims)
    paired = len(series) > 1 and (s_dim == "planner" or s_dim in exp.get("paired_axes", []))
    width = COLUMN_WIDTH if ncol == 1 else PAGE_WIDTH
    left = 0.8 if ncol == 1 else 0.9  # a shared label left of the rows' own Δ labels
    panel_w = (width - left) / ncol
    panel_h = panel_w * (0.95 if paired else 0.7) + 0.35
    title = figure_title(exp, spec)
    chars = int(width * 15)
    title = "\n".join(textwrap.fill(line, chars) for line in title.split("\n"))
    bar = spec["kind"] == "bar"
    head = 0.12 + 0.15 * (title.count("\n") + 1) + 0.12
    fig = plt.figure(figsize=(width, nrow * panel_h + head))  # the foot is added below
    # 0.6 in between rows: their titles and tick labels, whatever the panels' height
    outer = fig.add_gridspec(nrow, ncol, hspace=0.6 / (panel_h - 0.6), wspace=0.3)
    level_axes, diff_axes, counts = {}, {}, []
    for r, c, pv in panels:
        inner = (outer[r, c].subgridspec(2, 1, height_ratios=(1.9, 1.0), hspace=0.08)
                 if paired else None)
        first = next(iter(level_axes.values()), None)
        ax = fig.add_subplot(inner[0] if paired else outer[r, c], sharey=first)
        level_axes[r, c] = ax
        # x values with data in this panel (a cell the constraints exclude leaves no slot)
        xs = [x for x in xs_all if any(groups.get((*pv, sv, x)) for sv in series)] or xs_all
        counts += _draw_levels(ax, spec, groups, pv, series, s_dim, xs, x_dim)
        ax.set_title(", ".join(value_label(d, v) for d, v in zip(panel_dims, pv)), pad=3)
        if paired:
            dfirst = next(iter(diff_axes.values()), None)
            dax = fig.add_subplot(inner[1], sharex=ax, sharey=dfirst)
            diff_axes[r, c] = dax
            _draw_differences(dax, spec, groups, pv, series, s_dim, xs, x_dim)
            plt.setp(ax.get_xticklabels(), visible=False)
            ax.set_xlabel("")
        if r < max(rr for rr, _, _ in panels) and any(rr == r + 1 and cc == c
                                                     for rr, cc, _ in panels):
            (dax if paired else ax).set_xlabel("")  # the panel below says it
    unit = quantity(metric).unit
    if ncol == 1:
        next(iter(level_axes.values())).set_ylabel(textwrap.fill(label(metric), 30))
    else:
        fig.supylabel(label(metric), x=0.01, fontsize=7.5)
    for (r, c), dax in diff_axes.items():
        if c == min(cc for rr, cc in diff_axes if rr == r):
            dax.set_ylabel(f"Δ{symbol(metric)}" + (f" ({unit})" if unit else ""), labelpad=1)
    handles = next(iter(level_axes.values())).get_legend_handles_labels()[0]
    if diff_axes:
        handles += _difference_handles(series, s_dim)
    caption = (f"{'Bars' if bar else 'Markers'}: mean of {_count_text(counts)} cases each; "
               "error bars: Student-t 95 % confidence interval of that mean (unpaired).")
    if paired:
        caption += (" Lower panels (Δ): each minus the first, paired on the same cases (the "
                    "same seeds), with its Student-t 95 % interval.")
    if len(panels) < nrow * ncol:
        caption += " A blank panel: a cell the experiment's constraints exclude (not run)."
    caption = textwrap.fill(caption, int(width * 19))
    legend_cols = min(len(handles), 3 if ncol == 1 else 5)
    legend_rows = -(-len(handles) // legend_cols)
    foot = 0.5 + 0.13 * legend_rows + 0.11 * (caption.count("\n") + 1) + 0.06
    fig.set_figheight(nrow * panel_h + head + foot)
    height = fig.get_figheight()
    fig.text(0.5, 0.04 / height, caption, ha="center", va="bottom", fontsize=6.5,
             color="0.2")
    fig.legend(handles=handles, loc="lower center", ncol=legend_cols,
               bbox_to_anchor=(0.5, (0.08 + 0.11 * (caption.count("\n") + 1)) / height),
               handletextpad=0.4, columnspacing=1.0)
    fig.suptitle(title, y=1.0 - 0.06 / height, va="top")
    fig.subplots_adjust(top=1.0 - head / height, bottom=foot / height, left=left / width,
                        right=1.0 - 0.08 / width)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def _draw_levels(ax, spec, groups, pv, series, s_dim, xs, x_dim) -> list[int]:
    """One panel's means and unpaired intervals; returns the case count of every point."""
    bar = spec["kind"] == "bar"
    positions = None if bar else apply_axis_scale(ax, xs)
    if bar:
        ax.set_xticks(range(len(xs)), [str(x) for x in xs])
    pos = np.arange(len(xs), dtype=float) if positions is None else np.array(positions)
    # on a logarithmic axis 0 (e.g. the kinematic vehicle, r_c = 0) is a point of its own:
    # no line joins it to the first positive value across the axis's change of scale
    split = 1 if ax.get_xscale() == "symlog" and pos[0] == 0 else 0
    width = 0.8 / max(1, len(series))
    counts = []
    for si, sv in enumerate(series):
        means, errs, infeasible = [], [], []
        for xv in xs:
            est, note = estimate(groups.get((*pv, sv, xv), []), spec["metric"])
            means.append(est.mean)
            errs.append(est.half_width)
            infeasible.append(note == "infeasible")
            counts.append(est.n)
        means, errs = np.array(means, float), np.array(errs, float)
        name = _series_label(s_dim, sv)
        colour, marker = f"C{si}", SERIES_MARKERS[si % len(SERIES_MARKERS)]
        # series side by side, so that their intervals do not cover each other
        shifted = pos if bar else _dodged(ax, pos, si - (len(series) - 1) / 2)
        if bar:
            ok = np.isfinite(means)  # a cell not run gets no bar, not a 0
            ax.bar(pos[ok] + (si - (len(series) - 1) / 2) * width, means[ok], width,
                   yerr=np.nan_to_num(errs[ok]), capsize=1.5, label=name, color=colour,
                   error_kw={"elinewidth": 0.7})
        else:
            parts = (slice(0, split), slice(split, None)) if split else (slice(None),)
            for part in parts:
                ax.errorbar(shifted[part], means[part], yerr=errs[part], marker=marker,
                            ls=SERIES_LINES[si % len(SERIES_LINES)], capsize=2, color=colour,
                            label=name if part is parts[-1] else None)
        bad = [pos[xi] for xi, b in enumerate(infeasible) if b]
        if bad:  # one mark for the run of values where the planner cannot run at all
            step = float(np.min(np.diff(pos))) if len(pos) > 1 else 1.0
            ax.axvspan(min(bad) - step / 2, max(bad) + step / 2, color=colour, alpha=0.08,
                       lw=0)
            ax.text((min(bad) + max(bad)) / 2, 0.03 + 0.09 * si, f"{name}:\ninfeasible",
                    transform=ax.get_xaxis_transform(), ha="center", va="bottom",
                    fontsize=5.5, color=colour)
    ax.set_xlabel(label(x_dim))
    ax.margins(x=0.06)
    ax.grid(alpha=0.3)
    return counts


def _dodged(ax, pos: np.ndarray, k: float) -> np.ndarray:
    """``pos`` moved by ``k`` small steps along the panel's x scale: 1.2 % of the range on a
    linear axis, 4 % a step on a logarithmic one (0 on a symlog axis by 4 % of its linear
    part)."""
    if len(pos) < 2:
        return pos
    scale = ax.get_xscale()
    if scale == "linear":
        return pos + k * 0.012 * float(np.ptp(pos))
    step = 1.04 ** k
    zero = k * 0.04 * (float(np.min(pos[pos > 0])) if (pos > 0).any() else 1.0)
    return np.where(pos > 0, pos * step, pos + zero)


def _draw_differences(ax, spec, groups, pv, series, s_dim, xs, x_dim) -> None:
    """Each series minus the first, paired on the same cases, per x value; the marker is
    filled where the 95 % interval excludes 0."""
    bar = spec["kind"] == "bar"
    positions = None if bar else apply_axis_scale(ax, xs)
    pos = np.arange(len(xs), dtype=float) if positions is None else np.array(positions)
    ax.axhline(0.0, color="0.4", lw=0.7)
    ref = series[0]
    for si, sv in enumerate(series[1:], start=1):
        if bar:
            offset = (si - len(series) / 2) * 0.8 / len(series)
        elif ax.get_xscale() == "linear" and len(pos) > 1:  # beside the levels' dodge
            offset = (si - (len(series) - 1) / 2) * 0.012 * float(np.ptp(pos))
        else:
            offset = 0.0
        colour, marker = f"C{si}", SERIES_MARKERS[si % len(SERIES_MARKERS)]
        for xi, xv in enumerate(xs):
            cell = groups.get((*pv, sv, xv), []) + groups.get((*pv, ref, xv), [])
            est = paired_differences(cell, spec["metric"], s_dim, sv, ref)
            if est.n == 0:
                continue
            significant = est.n > 1 and (est.low > 0 or est.high < 0)
            half = [[est.half_width], [est.half_width]] if est.n > 1 else None
            ax.errorbar([pos[xi] + offset], [est.mean], yerr=half, marker=marker, capsize=2,
                        color=colour, mfc=colour if significant else "white", lw=0.8)
    ax.margins(y=0.15)  # the zero line off the frame
    ax.set_xlabel(label(x_dim))
    ax.grid(alpha=0.3)


def _difference_handles(series, s_dim) -> list:
    """The legend entries of the difference panels."""
    from matplotlib.lines import Line2D

    ref = _series_label(s_dim, series[0])
    handles = [Line2D([], [], marker=SERIES_MARKERS[si % len(SERIES_MARKERS)], ls="none",
                      color=f"C{si}", label=f"Δ: {_series_label(s_dim, sv)} − {ref}")
               for si, sv in enumerate(series[1:], start=1)]
    return [*handles,
            Line2D([], [], marker="o", ls="none", color="0.3", label="Δ's interval excludes 0"),
            Line2D([], [], marker="o", ls="none", color="0.3", mfc="white",
                   label="Δ's interval includes 0")]


def default_figure(exp: dict[str, Any]) -> dict[str, Any]:
    if not exp["axes"]:
        raise ConfigError("the experiment has no axes to plot against; add a [[figures]] table")
    return {"name": exp["name"], "metric": exp["metrics"][0], "x": exp["axes"][0]["name"],
            "series": "planner", "panels": [], "kind": "line", "title": ""}


def plot_store(exp: dict[str, Any], rows: list[ResultRow], out_dir: Path,
               name: str | None = None, fmt: str = "png") -> list[Path]:
    """Draw the experiment's figures (or the one called ``name``) into ``out_dir`` as
    ``fmt`` files (png at 300 dpi, or vector pdf / svg)."""
    if fmt not in FORMATS:
        raise ConfigError(f"--format {fmt!r} is not allowed; allowed: {', '.join(FORMATS)}")
    specs = exp["figures"] or [default_figure(exp)]
    if name is not None:
        chosen = [s for s in specs if s["name"] == name]
        if not chosen:
            raise ConfigError(
                f"--figure {name!r} is not a figure of this experiment; allowed: "
                + ", ".join(s["name"] for s in specs)
            )
        specs = chosen
    out_dir.mkdir(parents=True, exist_ok=True)
    return [draw_figure(exp, rows, s, out_dir / f"{s['name']}.{fmt}") for s in specs]
