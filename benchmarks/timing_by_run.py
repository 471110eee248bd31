"""Planning CPU in a sweep store, run by run, so that machines of different speed compare.

A store filled over several sessions pools CPU times measured on machines that were not
equally fast. This script splits the store's missions into runs wherever no mission finished
for GAP minutes, and prints for each run:

- how many missions it holds and when it ran;
- per planner, the median over cells of (the run's mean CPU per plan in a cell) / (the first
  run's in the same cell): how much slower or faster the machine was;
- the cooperative to non-cooperative CPU ratio per cell, averaged per number of agents: the
  figure of docs/performance.md that the machine's speed moves much less.

Usage: python benchmarks/timing_by_run.py docs/results/fig6_15.sqlite [--gap 12]
Read only: the store is opened immutable.
"""

from __future__ import annotations

import argparse
import datetime
import json
import sqlite3
import statistics
from collections import defaultdict
from pathlib import Path

CPU_KEY = "planning_cpu_s.mean"
AGENTS_KEY = "agents.count"


def load_rows(store: Path) -> list[tuple[str, str, float, float]]:
    """(cell JSON, planner, finished_at, mean CPU per plan) of every finished mission."""
    if not store.is_file():
        raise SystemExit(f"error: no store at {store}; give the path of a sweep's .sqlite file")
    con = sqlite3.connect(f"file:{store}?immutable=1", uri=True)
    try:
        rows = con.execute(
            "select cell, planner, finished_at, timing from results"
            " where status = 'completed' order by finished_at"
        ).fetchall()
    finally:
        con.close()
    timed = [(c, p, f, json.loads(t)) for c, p, f, t in rows]
    return [(c, p, f, t[CPU_KEY]) for c, p, f, t in timed if CPU_KEY in t]


def split_runs(rows: list, gap_s: float) -> list[list]:
    """Consecutive missions, split where the gap between two finish times exceeds gap_s."""
    runs: list[list] = []
    for row in rows:
        if not runs or row[2] - runs[-1][-1][2] > gap_s:
            runs.append([])
        runs[-1].append(row)
    return runs


def cell_means(run: list) -> dict[tuple[str, str], float]:
    per: dict[tuple[str, str], list[float]] = defaultdict(list)
    for cell, planner, _, cpu in run:
        per[(cell, planner)].append(cpu)
    return {k: statistics.fmean(v) for k, v in per.items()}


def ratio_per_m(means: dict[tuple[str, str], float]) -> dict[int, float]:
    """Cooperative / non-cooperative CPU per cell, averaged over the cells of each m."""
    per_m: dict[int, list[float]] = defaultdict(list)
    for (cell, planner), cpu in means.items():
        other = means.get((cell, "noncooperative"))
        if planner == "cooperative" and other:
            per_m[json.loads(cell).get(AGENTS_KEY, 0)].append(cpu / other)
    return {m: statistics.fmean(v) for m, v in sorted(per_m.items())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("store", type=Path)
    ap.add_argument("--gap", type=float, default=12.0,
                    help="minutes without a finished mission that start a new run (default 12)")
    args = ap.parse_args()
    if args.gap <= 0:
        raise SystemExit(f"error: --gap must be a positive number of minutes, got {args.gap}")
    runs = split_runs(load_rows(args.store), args.gap * 60)
    if not runs:
        raise SystemExit(f"error: {args.store} holds no finished mission with {CPU_KEY}")
    first = cell_means(runs[0])
    stamp = datetime.datetime.fromtimestamp
    for i, run in enumerate(runs):
        means = cell_means(run)
        span = f"{stamp(run[0][2]):%Y-%m-%d %H:%M} to {stamp(run[-1][2]):%H:%M}"
        print(f"run {i + 1}: {len(run)} missions, {span}")
        for planner in sorted({p for _, p in means}) if i else ():  # run 1 is the reference
            r = [means[k] / first[k] for k in means if k[1] == planner and k in first]
            if r:
                print(f"  {planner}: CPU per plan x{statistics.median(r):.2f} of run 1"
                      f" (median over {len(r)} cells, x{min(r):.2f}-{max(r):.2f})")
        ratios = ratio_per_m(means)
        if ratios:
            text = ", ".join(f"m = {m}: {v:.2f}" for m, v in ratios.items())
            print(f"  cooperative / non-cooperative CPU: {text}")


if __name__ == "__main__":
    main()
