"""The one style of every figure the project draws: names and units of the quantities, the
colours of agents and targets, the fixed colour scales of the maps, numeric sweep axes.

Every label comes from :data:`QUANTITIES` (the names of the results tables, docs/api.md), so
a figure's axis says "turning radius r_c (m)" where the store says ``turn_radius``. Agent
and target colours come from two palettes that share no hue, so an evader is never drawn in
a pursuer's colour, and agent ``a`` has the same colour in every figure and frame of a run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import matplotlib

matplotlib.use("Agg")
from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm


@dataclass(frozen=True)
class Quantity:
    """How a quantity is named on a figure: ``label`` (a phrase, maths in $...$) and
    ``unit`` ("" when it has none)."""

    label: str
    unit: str = ""

    def axis_label(self) -> str:
        return f"{self.label} ({self.unit})" if self.unit else self.label


QUANTITIES: dict[str, Quantity] = {
    # metrics of a mission (summary.json, results stores)
    "average_reward": Quantity(r"average reward $\bar R$"),  # over the mission's steps
    "average_uncertainty": Quantity(r"average total uncertainty $\bar E$", "cells"),
    "mean_known": Quantity("mean number of known targets"),
    "targets_detected": Quantity("targets detected"),
    "detections": Quantity("detections"),
    "redetections": Quantity("re-detections"),
    "losses": Quantity("targets lost"),
    "replans": Quantity("plans made"),
    "first_detection_s": Quantity("time to first detection", "s"),
    "sim_time_s": Quantity("mission time flown", "s"),
    "outside_arena_fraction": Quantity("share of steps outside the arena"),
    "planning_time_s.mean": Quantity("mean planning time per plan", "s"),
    "planning_time_s.median": Quantity("median planning time per plan", "s"),
    "planning_time_s.max": Quantity("longest planning time", "s"),
    "planning_time_s.count": Quantity("plans made"),
    "planning_cpu_s.mean": Quantity("mean planning CPU time per plan", "s"),
    "planning_cpu_s.median": Quantity("median planning CPU time per plan", "s"),
    "planning_cpu_s.max": Quantity("longest planning CPU time", "s"),
    "wall_time_s": Quantity("wall time per mission", "s"),
    "worker_max_rss_mb": Quantity("worker peak memory", "MB"),
    "reference_plan_cpu_s": Quantity("CPU time of the reference plan", "s"),
    # sweep axes (scenario keys and the experiments' named axes)
    "planner": Quantity("planner"),
    "turn_radius": Quantity(r"turning radius $r_c$", "m"),
    "agents.turn_radius": Quantity(r"turning radius $r_c$", "m"),
    "targets.count": Quantity(r"number of targets $n$"),
    "targets.p_stay": Quantity(r"probability of staying $p_s$ (eq. 3.2)"),
    "targets.speed": Quantity(r"target speed $V_e$", "m/s"),
    "agents.count": Quantity(r"number of UAVs $m$"),
    "agents.comm_range": Quantity(r"communication range $L_c$", "m"),
    "condition": Quantity("condition (section 6.7's limits)"),
    "agents.speed": Quantity(r"UAV speed $V_p$", "m/s"),
    "arena.width": Quantity(r"arena width $W$", "m"),
    "arena.length": Quantity(r"arena length $L$", "m"),
    "planner.iterations": Quantity("annealing iterations per plan"),
    "effort": Quantity("planning effort (annealing iterations or POMCP simulations per plan)"),
    "planner.horizon": Quantity(r"planning horizon $T$", "s"),
    "planner.path_model": Quantity("planners' path model"),
    "sensor.model": Quantity("sensor model"),
    "sensor.footprint": Quantity(r"footprint $2k+1$", "cells"),
    "vehicle": Quantity("vehicle"),
    "aircraft": Quantity("aircraft"),
    "path": Quantity("path model"),
    "r_min/W": Quantity(r"arena scale: the fixed wings' $r_c / W$"),
    # time series of a mission
    "t": Quantity("time", "s"),
    "reward": Quantity(r"reward $R = \sum_{\lambda \in A} \tilde B_\lambda$ (sec. 4.2)"),
    "belief": Quantity(r"belief probability $\tilde B_\lambda$ (eq. 3.14)"),
    "uncertainty": Quantity(r"uncertainty $E_\lambda$ (def. 3.2)", "cells"),
    "total_uncertainty": Quantity(r"total uncertainty $\sum_\lambda E_\lambda$", "cells"),
    "p_unknown": Quantity(r"$P_u$ (eq. 3.7), probability of an unknown target"),
    "occupancy": Quantity("targets that may be in the cell (occupancy maps)"),
    "x": Quantity("x (east)", "m"),
    "y": Quantity("y (north)", "m"),
}


def quantity(name: str) -> Quantity:
    """The quantity called ``name``; an unknown name is labelled with itself."""
    return QUANTITIES.get(name, Quantity(name))


def label(name: str) -> str:
    """The axis label of ``name``: "label (unit)"."""
    return quantity(name).axis_label()


def symbol(name: str) -> str:
    """The quantity's symbol ("$L_c$"), or "" when its label has none."""
    q = quantity(name)
    return f"${q.label.split('$')[1]}$" if q.label.count("$") >= 2 else ""


# how names read on a figure: planners, vehicles and other values kept as identifiers
DISPLAY_NAMES = {
    "fsoa": "FSOA", "fixed_pattern": "fixed pattern", "noncooperative": "non-cooperative",
    "cooperative": "cooperative", "reactive": "reactive", "hybrid": "hybrid",
    "greedy": "greedy", "lawnmower": "lawnmower", "dynamic": "dynamic", "pomcp": "POMCP",
    "kinematic": "kinematic", "jsbsim:aerosonde": "Aerosonde (JSBSim)",
    "jsbsim:skywalker_x8": "Skywalker X8 (JSBSim)", "jsbsim:c172p": "Cessna 172P (JSBSim)",
}


def display_name(value: Any) -> str:
    """A value as a reader reads it: "FSOA" for ``fsoa``, "Aerosonde (JSBSim)" for
    ``jsbsim:aerosonde``; anything else as it is."""
    import re

    text = str(value)
    if text in DISPLAY_NAMES:
        return DISPLAY_NAMES[text]
    radius = re.fullmatch(r"dubins (\S+) m", text)
    if radius:
        return f"Dubins ($r_c$ = {radius.group(1)} m)"
    if text == "dubins":
        return "Dubins"
    if text.startswith("jsbsim:"):
        return f"{text[7:]} (JSBSim)"
    return text


def value_label(name: str, value: Any) -> str:
    """One value of a sweep axis as a legend or title says it: "$L_c$ = 50 m", "FSOA
    planner", "imperfect sensor"."""
    q = quantity(name)
    if isinstance(value, str) and not symbol(name):
        noun = {"planner": "planner", "sensor.model": "sensor"}.get(name)
        return f"{display_name(value)} {noun}" if noun else display_name(value)
    shown = symbol(name) or q.label
    return f"{shown} = {value}" + (f" {q.unit}" if q.unit and _is_number(value) else "")


# Figures are drawn at the size they are printed: a journal's column (3.5 in) or page
# (7 in) width, text of 7-8 pt, 300 dpi (or vector, ``ssm plot --format pdf``).
COLUMN_WIDTH, PAGE_WIDTH = 3.5, 7.0  # inches
DPI = 300  # a study's figures (ssm plot), for print
RUN_DPI = 200  # a run's own figures: sharp on a screen and in a draft, and 0.4 s cheaper
PAPER_RC = {
    "font.size": 7.5, "axes.titlesize": 7.5, "axes.labelsize": 7.5, "xtick.labelsize": 7,
    "ytick.labelsize": 7, "legend.fontsize": 6.5, "figure.titlesize": 8,
    "axes.linewidth": 0.6, "lines.linewidth": 1.0, "lines.markersize": 4,
    "xtick.major.width": 0.6, "ytick.major.width": 0.6, "grid.linewidth": 0.4,
    "legend.frameon": False, "savefig.dpi": DPI, "pdf.fonttype": 42,
}


def paper():
    """A context in which figures take the project's print style (and nothing outside it
    changes: a notebook's own figures keep theirs)."""
    import matplotlib as mpl

    return mpl.rc_context(PAPER_RC)


def tex_symbols(text: str) -> str:
    """A title's plain-text symbols as maths: "p_s" -> "$p_{s}$", "r_c" -> "$r_{c}$"."""
    import re

    return re.sub(r"(?<![\w$])([A-Za-z])_([A-Za-z]+)(?![\w$])", r"$\1_{\2}$", text)


# Agents: strong, dark hues; targets: light or warm hues none of the agents has.
AGENT_COLOURS = ("#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#8c564b", "#111111",
                 "#e7298a", "#1b9e77")
TARGET_COLOURS = ("#f781bf", "#e6ab02", "#17becf", "#66c2a5", "#ff7f0e", "#a6761d",
                  "#b3de69", "#fdbf6f", "#80b1d3", "#fccde5")
SERIES_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
SERIES_LINES = ("-", "--", "-.", ":")


def agent_colour(a: int) -> str:
    return AGENT_COLOURS[a % len(AGENT_COLOURS)]


def target_colour(lam: int) -> str:
    return TARGET_COLOURS[lam % len(TARGET_COLOURS)]


# P_u per cell spans decades (about 1e-2 where nothing was seen, 1e-4 and below where the
# footprint swept): a fixed logarithmic scale, the same in every figure and frame of every
# run; values below it are drawn as the lowest colour.
P_UNKNOWN_RANGE = (1e-4, 1.0)


def p_unknown_norm() -> LogNorm:
    return LogNorm(*P_UNKNOWN_RANGE, clip=True)


P_UNKNOWN_CMAP = "Blues"


def occupancy_style(n_targets: int) -> tuple[ListedColormap, BoundaryNorm]:
    """A discrete grey scale for 0..n targets that may be in a cell (0 white)."""
    from matplotlib import colormaps

    greys = colormaps["Greys"]
    levels = max(1, n_targets)
    colours = [greys(0.0)] + [greys(0.25 + 0.6 * i / max(1, levels - 1)) for i in range(levels)]
    cmap = ListedColormap(colours)
    return cmap, BoundaryNorm([x - 0.5 for x in range(levels + 2)], cmap.N)


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def axis_scale(values: Sequence[Any]) -> tuple[str, dict[str, Any]]:
    """How a sweep axis is drawn: ``("category", {})`` unless every value is a finite
    number; then linear, or logarithmic where the positive values span a decade or more
    (``symlog`` with a linear part up to the smallest positive value when 0 is one of them,
    e.g. r_c = 0, 5, ..., 80 m)."""
    if not values or not all(_is_number(v) and math.isfinite(v) for v in values):
        return "category", {}
    positive = [float(v) for v in values if v > 0]
    if len(positive) < 2 or min(v for v in values) < 0 or max(positive) / min(positive) < 10:
        return "linear", {}
    if len(positive) == len(values):
        return "log", {}
    return "symlog", {"linthresh": min(positive), "linscale": 0.5}


def apply_axis_scale(ax, values: Sequence[Any]) -> list[float] | None:
    """Set ``ax``'s x scale for a sweep axis of ``values`` and tick exactly those values;
    returns the x positions to draw at (None: categories at 0, 1, 2, ...)."""
    kind, kw = axis_scale(values)
    if kind == "category":
        ax.set_xticks(range(len(values)), [str(v) for v in values])
        return None
    xs = [float(v) for v in values]
    if kind != "linear":
        ax.set_xscale(kind, **kw)
    ax.set_xticks(xs, [f"{v:g}" for v in xs])
    ax.minorticks_off()
    return xs
