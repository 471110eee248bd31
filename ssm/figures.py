"""Mission figures: an arena snapshot like Fig. 3.2 and belief probability / reward over
time like Fig. 4.15-4.17; for evasive targets (chapter 5) occupancy maps and the players'
tracks over time like Fig. 5.1-5.6 and the uncertainty E over time. Drawn with matplotlib's
Agg backend (no screen needed)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from ssm.grid import Grid

if TYPE_CHECKING:
    from ssm.results import MissionResult, Snapshot


def draw_arena(ax, snap: Snapshot, grid: Grid, title: str = "") -> None:
    """P_u contour, search cells (+), footprints (rectangles), true targets (circles, filled
    when known), estimates x_hat (crosses), flown tracks and the current plans (arrows)."""
    h, k = grid.h, grid.k
    xs = (np.arange(grid.nx) + 0.5) * h
    ys = (np.arange(grid.ny) + 0.5) * h
    pu = snap.p_unknown.reshape(grid.ny, grid.nx)
    if np.ptp(pu) > 1e-12:
        cs = ax.contourf(xs, ys, pu, levels=12, cmap="Blues")
        plt.colorbar(cs, ax=ax, label="$P_u$ (eq. 3.7)", shrink=0.8)
    sc = grid.centres[grid.search_cells]
    ax.plot(sc[:, 0], sc[:, 1], "+", color="0.45", ms=6, label="search cells $C_s$")
    for a, (x, y) in enumerate(snap.positions):
        c = grid.cell_at(x, y)
        i, j = grid.ij(c)
        ax.add_patch(Rectangle(((i - k) * h, (j - k) * h), (2 * k + 1) * h, (2 * k + 1) * h,
                               fill=False, ec="tab:red", lw=1.5))
        tr = snap.tracks[:, a]
        ax.plot(tr[-100:, 0], tr[-100:, 1], "-", color="tab:red", lw=0.8, alpha=0.5)
        ax.annotate(f"{a}", (x, y), color="tab:red", weight="bold", xytext=(3, 3),
                    textcoords="offset points")
        ax.plot([x], [y], "^", color="tab:red", ms=8)
    for path in snap.paths:
        ax.annotate("", xy=path[1], xytext=path[0],
                    arrowprops={"arrowstyle": "->", "color": "tab:green", "lw": 1.2})
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:green", lw=1.2)
    tc = grid.centres[snap.true_cells]
    for lam, (x, y) in enumerate(tc):
        known = bool(snap.known[lam])
        ax.plot([x], [y], "o", ms=8, mfc="tab:orange" if known else "none", mec="tab:orange")
        ax.annotate(str(lam), (x, y), xytext=(4, -10), textcoords="offset points", fontsize=8)
        if known:
            ex, ey = grid.centres[snap.x_hat[lam]]
            ax.plot([ex], [ey], "x", color="k", ms=8)
    ax.set_xlim(0, grid.length)
    ax.set_ylim(0, grid.width)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.set_title(title or f"t = {snap.time:.1f} s")


def write_mission_figures(result: MissionResult, grid: Grid, out: Path) -> list[str]:
    """Write ``arena.png`` and ``belief.png`` into ``out`` (for evasive targets
    ``occupancy.png`` and ``uncertainty.png``); return their names."""
    if result.occupancy is not None:
        return write_evasive_figures(result, grid, out)
    s = result.summary
    fig, ax = plt.subplots(figsize=(7, 6))
    draw_arena(ax, result.snapshot, grid,
               f"{s['scenario']} / {s['planner']}: t = {result.snapshot.time:.1f} s")
    fig.tight_layout()
    fig.savefig(out / "arena.png", dpi=110)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for lam in range(result.belief.shape[1]):
        ax1.plot(result.times, result.belief[:, lam], lw=0.9, label=f"target {lam}")
    ax1.set_ylabel(r"belief probability $\tilde B_\lambda$")
    ax1.set_ylim(-0.02, 1.05)
    ax1.legend(fontsize=7, ncol=5, loc="upper right")
    ax2.plot(result.times, result.reward, color="k", lw=0.9)
    ax2.axhline(s["average_reward"], color="tab:red", ls="--", lw=0.8,
                label=f"average {s['average_reward']:.3f}")
    ax2.set_ylabel(r"reward $R = \sum_{\lambda \in A} \tilde B_\lambda$")
    ax2.set_xlabel("time (s)")
    ax2.legend(fontsize=8)
    fig.suptitle(f"{s['scenario']} / {s['planner']} (seed {s['seed']})")
    fig.tight_layout()
    fig.savefig(out / "belief.png", dpi=110)
    plt.close(fig)
    return ["arena.png", "belief.png"]


def draw_occupancy(ax, result: MissionResult, grid: Grid, index: int) -> None:
    """One panel like Fig. 5.1-5.6 at the ``index``-th snapshot: the occupancy maps (shade:
    how many targets may be in a cell), the pursuers' flown tracks (solid) and current plans
    (green), the footprints, the evaders' tracks (dashed) and cells (filled: seen)."""
    occ = result.occupancy
    k = occ.snap_steps[index]
    h, kk = grid.h, grid.k
    count = occ.snap_maps[index].sum(axis=0).reshape(grid.ny, grid.nx)
    n = occ.target_cells.shape[1]
    ax.imshow(count, origin="lower", extent=(0, grid.length, 0, grid.width), cmap="Greys",
              vmin=0, vmax=max(2, n), alpha=0.55, interpolation="nearest")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for lam in range(n):
        col = colours[lam % len(colours)]
        own = occ.snap_maps[index][lam].reshape(grid.ny, grid.nx)
        if own.any() and own.sum() < grid.n_cells:
            ax.contour((np.arange(grid.nx) + 0.5) * h, (np.arange(grid.ny) + 0.5) * h,
                       own.astype(float), levels=[0.5], colors=[col], linewidths=0.8)
        tr = grid.centres[occ.target_cells[: k + 1, lam]]
        ax.plot(tr[:, 0], tr[:, 1], "--", color=col, lw=1.0)
        seen = bool(occ.seen[k, lam])
        ax.plot(tr[-1:, 0], tr[-1:, 1], "o", ms=7, mec=col, mfc=col if seen else "white")
    tracks = result.snapshot.tracks
    for a in range(tracks.shape[1]):
        tr = tracks[: k + 1, a]
        ax.plot(tr[:, 0], tr[:, 1], "-", color="tab:red", lw=1.2)
        x, y = tr[-1]
        i, j = grid.ij(grid.cell_at(x, y))
        ax.add_patch(Rectangle(((i - kk) * h, (j - kk) * h), (2 * kk + 1) * h,
                               (2 * kk + 1) * h, fill=False, ec="tab:red", lw=1.2))
        ax.plot([x], [y], "^", color="tab:red", ms=7)
    for path in occ.snap_paths[index]:
        ax.plot(path[:, 0], path[:, 1], "-", color="tab:green", lw=1.0, alpha=0.8)
    total = int(occ.uncertainty[k].sum())
    ax.set_xlim(0, grid.length)
    ax.set_ylim(0, grid.width)
    ax.set_aspect("equal")
    ax.set_title(f"t = {k * (result.times[1] - result.times[0]) if len(result.times) > 1 else 0:.1f}"
                 f" s, $\\sum E$ = {total}", fontsize=9)


def write_evasive_figures(result: MissionResult, grid: Grid, out: Path) -> list[str]:
    """``occupancy.png`` (maps and tracks at a few times, like Fig. 5.1-5.6) and
    ``uncertainty.png`` (E per target and sum E over time, with the average)."""
    s, occ = result.summary, result.occupancy
    panels = len(occ.snap_steps)
    ncol = min(3, panels)
    nrow = -(-panels // ncol)
    fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 4.0 * nrow), squeeze=False)
    for idx, ax in enumerate(axes.flat):
        if idx < panels:
            draw_occupancy(ax, result, grid, idx)
        else:
            ax.set_visible(False)
    fig.suptitle(f"{s['scenario']} / {s['planner']}: occupancy maps (shade), pursuer (red), "
                 f"plan (green), evaders (dashed; filled = seen)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / "occupancy.png", dpi=100)
    plt.close(fig)

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for lam in range(occ.uncertainty.shape[1]):
        ax1.plot(result.times, occ.uncertainty[:, lam], lw=0.9, label=f"target {lam}")
    ax1.set_ylabel(r"uncertainty $E_\lambda$ (cells)")
    ax1.legend(fontsize=7, ncol=5, loc="upper left")
    total = occ.uncertainty.sum(axis=1)
    ax2.plot(result.times, total, color="k", lw=0.9)
    ax2.axhline(s["average_uncertainty"], color="tab:red", ls="--", lw=0.8,
                label=f"average {s['average_uncertainty']:.1f}")
    ax2.set_ylabel(r"total uncertainty $\sum_\lambda E_\lambda$")
    ax2.set_xlabel("time (s)")
    ax2.legend(fontsize=8)
    fig.suptitle(f"{s['scenario']} / {s['planner']} (seed {s['seed']})")
    fig.tight_layout()
    fig.savefig(out / "uncertainty.png", dpi=110)
    plt.close(fig)
    return ["occupancy.png", "uncertainty.png"]
