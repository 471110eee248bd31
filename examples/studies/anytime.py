"""Anytime profiles at equal planning time (issue 49 item 3): reward against CPU per plan
for FSOA, the reactive and hybrid planners and POMCP on the chapter 4 case study, with the
greedy planner as one point, from the stores of examples/experiments/anytime_ch4.toml,
anytime_ch4_pomcp.toml, anytime_ch4_hybrid.toml and anytime_ch4_greedy.toml (same seed: case
i of every planner and effort meets the same targets).

Prints one Markdown row per (planner, effort): mean reward with its 95 % interval, mean CPU
per plan, and the paired difference against the reactive planner at 150 iterations (the
effort of the thesis's comparisons here); draws the profile with --out FILE.

    python examples/studies/anytime.py [STORE ...] [--out FIGURE]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

import ssm
from ssm.figure_style import COLUMN_WIDTH, SERIES_MARKERS, display_name, label, paper

REFERENCE = ("reactive", 150)  # the planner and effort the others are paired against


def profile(stores: list[Path]) -> pd.DataFrame:
    """One row per completed mission: planner, effort (its iterations or simulations; 0
    for a planner without one, whose store has no effort axis: greedy), case, reward, CPU
    per plan (s)."""
    frames = []
    for store in stores:
        d = ssm.load_results(store)
        d = d[d.status == "completed"]
        effort = d.effort.astype(int) if "effort" in d else 0
        frames.append(pd.DataFrame({
            "planner": d.planner, "effort": effort, "case": d.case,
            "reward": d.average_reward, "cpu": d["timing.planning_cpu_s.mean"]}))
    return pd.concat(frames, ignore_index=True)


def interval(x: np.ndarray) -> tuple[float, float]:
    """Mean and half-width of the Student-t 95 % interval."""
    x = np.asarray(x, dtype=float)
    if len(x) < 2:
        return float(x.mean()), float("nan")
    return float(x.mean()), float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))


def table(p: pd.DataFrame) -> pd.DataFrame:
    """Per (planner, effort): cases, reward mean and interval, CPU per plan, and the paired
    difference against :data:`REFERENCE` on the cases both completed."""
    ref = p[(p.planner == REFERENCE[0]) & (p.effort == REFERENCE[1])].set_index("case").reward
    rows = []
    for (planner, effort), g in p.groupby(["planner", "effort"]):
        m, h = interval(g.reward)
        both = g.set_index("case").reward.align(ref, join="inner")
        dm, dh = interval(both[0] - both[1]) if len(both[0]) else (np.nan, np.nan)
        rows.append({"planner": planner, "effort": effort, "cases": len(g), "reward": m,
                     "reward_ci": h, "cpu_ms": 1e3 * g.cpu.mean(), "diff": dm, "diff_ci": dh})
    return pd.DataFrame(rows).sort_values(["planner", "effort"])


def equal_cpu(p: pd.DataFrame, t: pd.DataFrame, planner: str = "pomcp",
              against: str = "reactive") -> list[tuple[int, int, float, float, float, float]]:
    """For each effort of ``planner``, the effort of ``against`` nearest in CPU per plan (on
    a log scale) and the paired difference: (effort, its CPU ms, other effort, other CPU ms,
    mean difference, 95 % half-width)."""
    mine, other = t[t.planner == planner], t[t.planner == against]
    out = []
    for r in mine.itertuples():
        o = other.iloc[int(np.argmin(np.abs(np.log(other.cpu_ms.to_numpy() / r.cpu_ms))))]
        a = p[(p.planner == planner) & (p.effort == r.effort)].set_index("case").reward
        b = p[(p.planner == against) & (p.effort == o.effort)].set_index("case").reward
        x, y = a.align(b, join="inner")
        out.append((r.effort, r.cpu_ms, int(o.effort), o.cpu_ms, *interval(x - y)))
    return out


def draw(t: pd.DataFrame, out: Path) -> None:
    import matplotlib.pyplot as plt

    with paper():
        fig, ax = plt.subplots(figsize=(COLUMN_WIDTH, 2.6))
        for i, (planner, g) in enumerate(t.groupby("planner")):
            ax.errorbar(g.cpu_ms, g.reward, yerr=g.reward_ci, marker=SERIES_MARKERS[i],
                        capsize=2, label=display_name(planner))
        ax.set_xscale("log")
        ax.set_xlabel("mean planning CPU time per plan (ms)")
        ax.set_ylabel(label("average_reward"))
        n = int(t.cases.min())
        ax.set_title(f"case study ($n$ = 5, $p_s$ = 0.8), {n} cases, 95 % CI")
        ax.legend()
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        fig.savefig(out)
        plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("stores", nargs="*", type=Path,
                    default=[Path("results/anytime_ch4"), Path("results/anytime_ch4_pomcp"),
                             Path("results/anytime_ch4_hybrid"), Path("results/anytime_ch4_greedy")])
    ap.add_argument("--out", type=Path, help="draw the profile into this image file")
    args = ap.parse_args()
    p = profile(args.stores)
    t = table(p)
    print("| planner | effort | cases | reward (95 % CI) | CPU per plan | vs reactive 150 (paired) |")
    print("|---|---|---|---|---|---|")
    for r in t.itertuples():
        effort = r.effort if r.effort else "–"  # (greedy: no effort to vary)
        print(f"| {display_name(r.planner)} | {effort} | {r.cases} | {r.reward:.3f} "
              f"± {r.reward_ci:.3f} | {r.cpu_ms:.2f} ms | {r.diff:+.3f} ± {r.diff_ci:.3f} |")
    for against in ("reactive", "hybrid"):
        if against not in set(t.planner) or "pomcp" not in set(t.planner):
            continue
        print(f"\nPOMCP against {against} at about equal CPU per plan (paired on the same "
              "cases):\n")
        print(f"| POMCP simulations (CPU) | {against} iterations (CPU) | POMCP - {against} "
              "(95 % CI) |")
        print("|---|---|---|")
        for e, c, oe, oc, dm, dh in equal_cpu(p, t, against=against):
            print(f"| {e} ({c:.1f} ms) | {oe} ({oc:.1f} ms) | {dm:+.3f} [{dm - dh:+.3f}, "
                  f"{dm + dh:+.3f}] |")
    if args.out:
        draw(t, args.out)


if __name__ == "__main__":
    main()
