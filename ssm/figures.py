"""Mission figures, drawn from a :class:`ssm.replay.Replay`: an arena at one time like Fig.
3.2 (P_u, footprints, targets and their estimates, plans and tracks), the belief
probabilities and the reward over time like Fig. 4.15-4.17; for evasive targets (chapter 5)
the occupancy maps and the players at six times like Fig. 5.1-5.6 and the uncertainty E over
time. :class:`ArenaView` is also what ``ssm animate`` redraws at every frame. Colours, labels
and colour scales come from :mod:`ssm.figure_style`; drawn with matplotlib's Agg backend (no
screen needed)."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib

matplotlib.use("Agg")
import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle

from ssm.figure_style import (
    COLUMN_WIDTH,
    P_UNKNOWN_CMAP,
    PAGE_WIDTH,
    RUN_DPI,
    agent_colour,
    display_name,
    label,
    occupancy_style,
    p_unknown_norm,
    paper,
    target_colour,
)
from ssm.replay import Frame, Replay, replay_of

if TYPE_CHECKING:
    from ssm.grid import Grid
    from ssm.results import MissionResult

TRACK_WINDOW_S = 30.0  # the flown tracks drawn: the last half minute (older ones hide the map)
PLAN_AHEAD = 4  # waypoints of the plan drawn ahead of each UAV


def run_title(summary: dict[str, Any], kind: str = "random") -> str:
    """What a figure of a run shows, as a sentence: scenario, planner, the UAVs and what
    they are (with the turning radius), the targets, the seed."""
    vehicle = summary.get("vehicle", "")
    names = vehicle if isinstance(vehicle, list) else [vehicle]
    vehicle = ", ".join(display_name(v) for v in dict.fromkeys(names))
    r = summary.get("turn_radius_m")
    if r:
        vehicle = f"{vehicle}, $r_c$ = {r:.3g} m"
        if summary.get("path_model") == "vehicle":
            vehicle += ", planned for its turns"
    import re

    m, n = summary.get("agents", 1), summary.get("targets", 0)
    name = re.sub(r"([a-z])(\d)", r"\1 \2", str(summary.get("scenario", "")).replace("-", " "))
    who = "evaders" if kind == "evasive" else "targets"
    return (f"{name[:1].upper()}{name[1:]}: {display_name(summary.get('planner'))} planner, "
            f"{m} UAV{'s' if m != 1 else ''} ({vehicle}), {n} {who}, "
            f"seed {summary.get('seed')}")


def plan_ahead(plan: np.ndarray, x: float, y: float, waypoints: int,
               tolerance: float = 0.0) -> np.ndarray:
    """The part of ``plan`` still ahead of a UAV at (x, y): from it, through the next
    ``waypoints`` vertices after the leg it is on -- the first leg within ``tolerance`` of
    the nearest, since a plan may pass the same place twice and is flown in order (a whole
    plan of three UAVs is a tangle)."""
    if len(plan) < 2:
        return plan
    a, b = plan[:-1], plan[1:]
    d = b - a
    length2 = np.maximum((d * d).sum(axis=1), 1e-12)
    u = np.clip(((np.array([x, y]) - a) * d).sum(axis=1) / length2, 0.0, 1.0)
    gap = np.hypot(*(a + u[:, None] * d - [x, y]).T)
    leg = int(np.flatnonzero(gap <= gap.min() + tolerance)[0])
    return np.vstack([[x, y], plan[leg + 1:leg + 1 + waypoints]])


class ArenaView:
    """The arena of one mission on ``ax``, as artists made once and moved to each frame by
    :meth:`update` (what an animation needs to stay fast)."""

    def __init__(self, ax, replay: Replay, track_window_s: float | None = TRACK_WINDOW_S):
        # a team's tracks cross each other: each UAV's shorter, the whole no denser
        if track_window_s is not None and replay.n_agents > 1:
            track_window_s = round(track_window_s / replay.n_agents ** 0.5)
        self.ax, self.replay, self.window = ax, replay, track_window_s
        g = replay.grid
        self.h, self.k = g.h, g.k
        extent = (0, g.length, 0, g.width)
        blank = np.zeros((g.ny, g.nx))
        if replay.kind == "evasive":
            cmap, norm = occupancy_style(replay.n_targets)
            self.map_image = ax.imshow(blank, origin="lower", extent=extent, cmap=cmap,
                                       norm=norm, interpolation="nearest", zorder=0)
        else:
            self.map_image = ax.imshow(blank, origin="lower", extent=extent,
                                       cmap=P_UNKNOWN_CMAP, norm=p_unknown_norm(),
                                       interpolation="nearest", zorder=0)
        self.boundary = ax.add_patch(Rectangle((0, 0), g.length, g.width, fill=False,
                                               ec="0.3", lw=0.8, zorder=1))
        sc = g.centres[g.search_cells]
        self.search_cells = ax.plot(sc[:, 0], sc[:, 1], "+", color="0.55", ms=3, mew=0.6,
                                    zorder=1)[0]
        side = (2 * self.k + 1) * self.h
        self.tracks, self.plans, self.footprints, self.uavs, self.headings = [], [], [], [], []
        for a in range(replay.n_agents):
            c = agent_colour(a)
            self.tracks.append(ax.plot([], [], "-", color=c, lw=1.0, alpha=0.8, zorder=3)[0])
            self.plans.append(ax.plot([], [], "--", color=c, lw=1.0, zorder=3)[0])
            fp = Rectangle((0, 0), side, side, fill=False, ec=c, lw=1.0, zorder=4)
            ax.add_patch(fp)
            self.footprints.append(fp)
            self.headings.append(ax.plot([], [], "-", color=c, lw=1.4, zorder=5)[0])
            self.uavs.append(ax.plot([], [], "^", color=c, mec="k", mew=0.5, ms=5,
                                     zorder=6)[0])
        self.targets, self.estimates, self.target_tracks, self.target_names = [], [], [], []
        evasive = replay.kind == "evasive"
        for lam in range(replay.n_targets):
            c = target_colour(lam)
            if evasive:
                self.target_tracks.append(ax.plot([], [], ":", color=c, lw=1.1, zorder=2)[0])
            self.targets.append(ax.plot([], [], "o", ms=5, mec=c, mew=1.1, mfc="none",
                                        zorder=5)[0])
            self.estimates.append(ax.plot([], [], "x", color=c, ms=4.5, mew=1.2, zorder=5)[0])
            self.target_names.append(ax.annotate(str(lam), (0, 0), xytext=(4, -9),
                                                 textcoords="offset points", fontsize=5.5,
                                                 annotation_clip=True, clip_on=True,
                                                 color="0.15", zorder=6))
        x0, x1, y0, y1 = replay.bounds()
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_aspect("equal")
        ax.set_xlabel(label("x"))
        ax.set_ylabel(label("y"))

    def update(self, frame: Frame) -> None:
        g, h, k = self.replay.grid, self.h, self.k
        if frame.map is not None:
            values = frame.map.sum(axis=0) if frame.kind == "evasive" else frame.map
            self.map_image.set_data(values.reshape(g.ny, g.nx))
        for a, (x, y, course) in enumerate(frame.poses):
            self.tracks[a].set_data(frame.tracks[a][:, 0], frame.tracks[a][:, 1])
            plan = frame.plans[a] if a < len(frame.plans) else np.zeros((0, 2))
            plan = plan_ahead(plan, x, y, PLAN_AHEAD, tolerance=h)
            self.plans[a].set_data(plan[:, 0], plan[:, 1])
            i, j = g.ij(g.cell_at(x, y))  # the footprint is centred on the cell below
            self.footprints[a].set_xy(((i - k) * h, (j - k) * h))
            self.footprints[a].set_visible(bool(0 <= x < g.length and 0 <= y < g.width))
            self.uavs[a].set_data([x], [y])
            # course counter-clockwise from east (ssm.vehicle's convention)
            self.headings[a].set_data([x, x + 1.5 * h * np.cos(course)],
                                      [y, y + 1.5 * h * np.sin(course)])
        for lam, (x, y) in enumerate(frame.targets):
            known = bool(frame.known[lam])
            self.targets[lam].set_data([x], [y])
            self.targets[lam].set_markerfacecolor(target_colour(lam) if known else "none")
            ex, ey = frame.estimates[lam]
            show = frame.kind != "evasive" and known and np.isfinite(ex)
            self.estimates[lam].set_data([ex] if show else [], [ey] if show else [])
            self.target_names[lam].xy = (x, y)
            # the number on the arena's side of the target, never outside the axes
            self.target_names[lam].xyann = (4 if x < g.length / 2 else -9,
                                            3 if y < g.width / 2 else -9)
            if self.target_tracks:
                tr = frame.target_tracks[lam]
                self.target_tracks[lam].set_data(tr[:, 0], tr[:, 1])

    def artists(self) -> list:
        """Every artist inside the arena, in drawing order: what a frame redraws."""
        found = [self.map_image, self.boundary, self.search_cells, *self.tracks, *self.plans,
                 *self.footprints, *self.headings, *self.uavs, *self.target_tracks,
                 *self.targets, *self.estimates, *self.target_names]
        return sorted(found, key=lambda a: a.get_zorder())

    def legend_handles(self) -> list:
        """One entry per kind of mark (agent 0's and target 0's colours stand for all)."""
        c, t = agent_colour(0), target_colour(0)
        window = f", last {self.window:g} s" if self.window else ""
        evasive = self.replay.kind == "evasive"
        m, side = self.replay.n_agents, 2 * self.k + 1
        handles = [
            Line2D([], [], marker="^", ls="none", color=agent_colour(a), mec="k", mew=0.5,
                   ms=5, label=f"UAV {a}" if m > 1 else "UAV (line: course)")
            for a in range(m)
        ]
        handles += [
            Patch(fill=False, ec=c, lw=1.0, label=f"footprint ({side} x {side} cells)"),
            Line2D([], [], color=c, lw=1.0, label=f"flown track{window}"),
            Line2D([], [], color=c, ls="--", lw=1.0,
                   label=f"plan ahead (next {PLAN_AHEAD} waypoints)"),
            Line2D([], [], marker="o", ls="none", mec=t, mfc="none", mew=1.1, ms=5,
                   label=f"{'evader' if evasive else 'target'} (one colour each), "
                   f"{'not seen' if evasive else 'unknown'}"),
            Line2D([], [], marker="o", ls="none", mec=t, mfc=t, mew=1.1, ms=5,
                   label="evader, seen" if evasive else "target, known"),
        ]
        if evasive:
            handles.append(Line2D([], [], color=t, ls=":", lw=1.1,
                                  label=f"evader's track{window}"))
        else:
            handles.append(Line2D([], [], marker="x", ls="none", color=t, mew=1.2, ms=4.5,
                                  label=r"estimate $\hat x_\lambda$"))
        handles.append(Line2D([], [], marker="+", ls="none", color="0.55", ms=6,
                              label="search cells $C_s$"))
        return handles

    def colourbar(self, fig, cax=None):
        """The map's colour bar, beside the arena or in ``cax``."""
        where = ({"cax": cax} if cax is not None
                 else {"ax": self.ax, "shrink": 0.75, "fraction": 0.04, "pad": 0.03})
        if self.replay.kind == "evasive":
            n = self.replay.n_targets
            cb = fig.colorbar(self.map_image, ticks=range(n + 1), **where)
            cb.set_label("evaders that may be in the cell\n(occupancy maps, eq. 3.10-3.12)")
        else:
            cb = fig.colorbar(self.map_image, extend="min", **where)
            cb.set_label("$P_u$ (eq. 3.7): probability of an\nunknown target in the cell")
            # plain numbers (0.001, not 10^-3 typeset): as readable, and no maths to lay out
            cb.set_ticks([1e-4, 1e-3, 1e-2, 0.1, 1.0], labels=["1e-4", "0.001", "0.01", "0.1",
                                                               "1"])
            cb.minorticks_off()
        return cb


def write_mission_figures(result: MissionResult, grid: Grid, out: Path, kind: str,
                          map_log: tuple[np.ndarray, np.ndarray] | None) -> list[str]:
    """Write ``arena.png`` and ``belief.png`` into ``out`` (for evasive targets
    ``occupancy.png`` and ``uncertainty.png``); return their names."""
    from ssm.results import mission_arrays

    replay = replay_of(mission_arrays(result), grid, kind, result.summary, result.events,
                       map_log)
    if kind == "evasive":
        return [occupancy_figure(replay, out / "occupancy.png").name,
                series_figure(replay, out / "uncertainty.png").name]
    return [arena_figure(replay, out / "arena.png").name,
            series_figure(replay, out / "belief.png").name]


def arena_figure(replay: Replay, path: Path, t: float | None = None) -> Path:
    """The arena at time ``t`` (default: the end), with its legend and colour bar, at a
    journal's column width."""
    with paper():
        fig = Figure(figsize=(COLUMN_WIDTH, 4.25))
        ax = fig.subplots()
        view = ArenaView(ax, replay)
        frame = replay.frame(replay.duration if t is None else t, TRACK_WINDOW_S)
        view.update(frame)
        view.colourbar(fig)
        ax.set_title(f"t = {frame.time:.1f} s", pad=3)
        fig.suptitle(textwrap.fill(run_title(replay.summary, replay.kind), 62))
        fig.legend(handles=view.legend_handles(), loc="lower center", ncol=2, fontsize=6,
                   handletextpad=0.4, columnspacing=1.0)
        fig.subplots_adjust(left=0.14, right=0.8, top=0.87, bottom=0.27)
        fig.savefig(path, dpi=RUN_DPI)
    return path


def occupancy_figure(replay: Replay, path: Path, panels: int = 6) -> Path:
    """Chapter 5: the occupancy maps and the players at ``panels`` evenly spaced times, at
    a journal's page width."""
    times = np.linspace(0.0, replay.duration, panels)
    ncol = min(3, panels)
    nrow = -(-panels // ncol)
    with paper():
        fig = Figure(figsize=(PAGE_WIDTH, 2.05 * nrow + 1.0))
        axes = fig.subplots(nrow, ncol, squeeze=False, sharex=True, sharey=True)
        view = None
        for ax, t in zip(axes.flat, times):
            view = ArenaView(ax, replay, TRACK_WINDOW_S / 1.5)
            frame = replay.frame(t, view.window)
            view.update(frame)
            total = int(replay.per_target[replay.step_at(t)].sum())
            ax.set_title(f"t = {frame.time:.1f} s, $\\sum E$ = {total} cells", pad=3)
        for ax in axes.flat[panels:]:
            ax.set_visible(False)
        for ax in axes[:-1].flat:
            ax.set_xlabel("")
        for ax in axes[:, 1:].flat:
            ax.set_ylabel("")
        assert view is not None
        fig.suptitle(run_title(replay.summary, replay.kind))
        fig.legend(handles=view.legend_handles(), loc="lower center", ncol=5, fontsize=6,
                   handletextpad=0.4, columnspacing=1.0)
        bottom = 0.75 / fig.get_figheight()
        fig.subplots_adjust(bottom=bottom, top=1 - 0.42 / fig.get_figheight(), wspace=0.08,
                            hspace=0.28, left=0.08, right=0.86)
        view.colourbar(fig, fig.add_axes((0.88, bottom + 0.08, 0.015, 0.7 - bottom)))
        fig.savefig(path, dpi=RUN_DPI)
    return path


def series_figure(replay: Replay, path: Path) -> Path:
    """Per target over time (belief probability on its fixed 0-1 scale, grey while the
    target is unknown, or uncertainty E) as one row of a colour map each, above the
    mission's reward (or total uncertainty) and its average; the rows' labels have the
    targets' arena colours."""
    with paper():
        return _series_figure(replay, path)


def _series_figure(replay: Replay, path: Path) -> Path:
    evasive = replay.kind == "evasive"
    fig = Figure(figsize=(PAGE_WIDTH, 3.8))
    gs = fig.add_gridspec(2, 2, width_ratios=(50, 1), height_ratios=(1, 1.2), wspace=0.03)
    ax1 = fig.add_subplot(gs[0, 0])
    ax2 = fig.add_subplot(gs[1, 0], sharex=ax1)
    n, t = replay.n_targets, replay.times
    step = replay_step(replay)
    extent = (t[0] - step / 2, t[-1] + step / 2, -0.5, n - 0.5)
    if evasive:
        top = max(1.0, float(replay.per_target.max()))
        im = ax1.imshow(replay.per_target.T, aspect="auto", origin="lower", extent=extent,
                        cmap="OrRd", vmin=0, vmax=top, interpolation="nearest")
    else:
        cmap = colormaps["YlGnBu"].with_extremes(bad="0.82")
        shown = np.ma.masked_where(~replay.known.T.astype(bool), replay.per_target.T)
        im = ax1.imshow(shown, aspect="auto", origin="lower", extent=extent, cmap=cmap,
                        vmin=0.0, vmax=1.0, interpolation="nearest")
    cb = fig.colorbar(im, cax=fig.add_subplot(gs[0, 1]))
    cb.set_label(label("uncertainty" if evasive else "belief").replace(" (", "\n("))
    word = "evader" if evasive else "target"
    ax1.set_yticks(range(n), [f"{word} {lam}" for lam in range(n)])
    for lam, tick in enumerate(ax1.get_yticklabels()):
        tick.set_color(target_colour(lam))
        tick.set_fontweight("bold")
    ax1.set_title("uncertainty of each evader: the cells it may be in" if evasive
                  else "belief probability of each known target (grey: unknown)", pad=3)
    name = "total_uncertainty" if evasive else "reward"
    mean = replay.summary.get("average_uncertainty" if evasive else "average_reward")
    ax2.plot(t, replay.series, color="k", lw=0.8, label=label(name))
    if mean is not None:
        text = f"{mean:.1f} cells" if evasive else f"{mean:.2f}"
        ax2.axhline(mean, color="tab:red", ls="--", lw=0.8,
                    label=f"its time average over the mission, {text}")
    ax2.set_ylabel("total uncertainty $\\sum E$ (cells)" if evasive else "reward $R$")
    ax2.set_xlabel(label("t"))
    ax2.grid(alpha=0.3)
    ax2.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, borderaxespad=0.2)
    ax1.tick_params(labelbottom=False)
    fig.suptitle(run_title(replay.summary, replay.kind))
    fig.subplots_adjust(left=0.13, right=0.9, top=0.89, bottom=0.12, hspace=0.28)
    fig.savefig(path, dpi=RUN_DPI)
    return path


def replay_step(replay: Replay) -> float:
    return float(replay.times[1] - replay.times[0]) if len(replay.times) > 1 else 1.0
