"""`ssm plot`: comparative figures in the style of the thesis (a metric against one axis, one
line or bar group per planner, one panel per value of the panel axes), with 95 % intervals.
Cells reported infeasible are marked, never drawn as a value."""

from __future__ import annotations

import itertools
import textwrap
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from ssm.report import dimension_labels, estimate, group
from ssm.store import ResultRow
from ssm.validation import ConfigError

STYLES = ["-o", "--s", "-.^", ":D", "-v", "--P", "-.X", ":*"]


def recorded_panels(exp: dict[str, Any], groups: dict[tuple, list[ResultRow]],
                    panel_dims: list[str]) -> list[tuple]:
    """The panel axes' value combinations, in file order, that hold at least one recorded
    case. A panel none was recorded for (a cell the constraints exclude, e.g. n < m, or one a
    partial sweep has not reached yet) is left out rather than drawn empty."""
    recorded = {key[:len(panel_dims)] for key in groups}
    combos = itertools.product(*[dimension_labels(exp, d) for d in panel_dims])
    return [pv for pv in combos if pv in recorded] or [()]


def draw_figure(exp: dict[str, Any], rows: list[ResultRow], spec: dict[str, Any],
                path: Path) -> Path:
    x_dim, s_dim = spec["x"], spec["series"]
    used = {x_dim, s_dim, *spec["panels"]}
    # any other axis with several values gets its own panels rather than being pooled
    extra = [a["name"] for a in exp["axes"] if a["name"] not in used and len(a["labels"]) > 1]
    panel_dims = list(spec["panels"]) + extra
    xs, series = dimension_labels(exp, x_dim), dimension_labels(exp, s_dim)
    groups = group(rows, [*panel_dims, s_dim, x_dim])
    panel_vals = recorded_panels(exp, groups, panel_dims)
    ncol = min(3, len(panel_vals))
    nrow = -(-len(panel_vals) // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.6 * ncol, 3.6 * nrow), squeeze=False,
                             sharey=True)
    pos = np.arange(len(xs))
    width = 0.8 / max(1, len(series))
    for ax, pv in zip(axes.flat, panel_vals):
        for si, sv in enumerate(series):
            means, errs, infeasible = [], [], []
            for xv in xs:
                est, note = estimate(groups.get((*pv, sv, xv), []), spec["metric"])
                means.append(est.mean)
                errs.append(est.half_width)
                infeasible.append(note == "infeasible")
            means, errs = np.array(means, float), np.array(errs, float)
            label = f"{s_dim}={sv}" if s_dim != "planner" else str(sv)
            if spec["kind"] == "bar":
                ok = np.isfinite(means)  # a cell not run (e.g. n < m) gets no bar, not a 0
                ax.bar(pos[ok] + (si - (len(series) - 1) / 2) * width, means[ok], width,
                       yerr=np.nan_to_num(errs[ok]), capsize=2, label=label, color=f"C{si}")
            else:
                ax.errorbar(pos, means, yerr=errs, fmt=STYLES[si % len(STYLES)], capsize=3,
                            ms=4, lw=1.2, label=label)
            for xi, bad in enumerate(infeasible):
                if bad:
                    ax.annotate("infeasible", (pos[xi], 0), xycoords=("data", "axes fraction"),
                                xytext=(0, 4 + 10 * si), textcoords="offset points",
                                ha="center", fontsize=7, color="tab:red")
        ax.set_xticks(pos, [str(x) for x in xs])
        ax.set_xlabel(x_dim)
        ax.set_title(", ".join(f"{d}={v}" for d, v in zip(panel_dims, pv)), fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(panel_vals):]:
        ax.set_visible(False)
    for ax in axes[:, 0]:
        ax.set_ylabel(spec["metric"])
    axes.flat[0].legend(fontsize=8)
    # a title wider than the figure is wrapped, not cut off at the PNG's edge
    title = textwrap.fill(spec["title"] or f"{exp['title']}: {spec['metric']} (95 % CI)",
                          max(30, int(fig.get_figwidth() * 11)))
    fig.suptitle(title, fontsize=10)
    lines = title.count("\n") + 1
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.12 * (lines - 1) / fig.get_figheight()))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def default_figure(exp: dict[str, Any]) -> dict[str, Any]:
    if not exp["axes"]:
        raise ConfigError("the experiment has no axes to plot against; add a [[figures]] table")
    return {"name": exp["name"], "metric": exp["metrics"][0], "x": exp["axes"][0]["name"],
            "series": "planner", "panels": [], "kind": "line", "title": ""}


def plot_store(exp: dict[str, Any], rows: list[ResultRow], out_dir: Path,
               name: str | None = None) -> list[Path]:
    specs = exp["figures"] or [default_figure(exp)]
    if name is not None:
        chosen = [s for s in specs if s["name"] == name]
        if not chosen:
            raise ConfigError(
                f"--figure {name!r} is not a figure of this experiment; allowed: "
                + ", ".join(s["name"] for s in specs)
            )
        specs = chosen
    return [draw_figure(exp, rows, s, out_dir / f"{s['name']}.png") for s in specs]
