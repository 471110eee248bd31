"""A first run in seconds (issue 47 item 3): what the demo and a sweep's first mission cost
before and after the planning kernels are in numba's cache.

Every figure is a fresh process, CPU time (user + system) and wall time, median of
``--repeats``:

- the demo (``make demo``: ``ssm run examples/chapter4_case_study.toml --planner reactive
  --seed 1``, figures included) with an empty ``NUMBA_CACHE_DIR`` (a fresh clone, before
  this change's install step: it compiles the kernels);
- the ahead-of-time compile that ``make`` runs at install (``python -m
  ssm.planners.warm_up``, into an empty cache), and the demo run right after it (target
  <= 10 s wall);
- the demo run again (warm; target <= 4 s wall), and with ``--no-figures`` (what the
  figures cost);
- a sweep's first mission on a fresh worker process against its next missions in the same
  worker (``LocalProcesses`` with 1 worker, the same case 3 times, the cache populated):
  CPU time of the case in the worker (target: first <= 2x the others) and the mission's
  recorded ``wall_time_s``; also the worker's CPU before its first case (start-up).

``--against OLD`` measures the tree ``OLD`` too (e.g. a ``git worktree`` of the previous
commit), alternating with this one, and prints this tree's figures as ratios of OLD's. A
tree is run as ``python -m ssm`` with it as the working directory and on ``PYTHONPATH``.

Usage: python benchmarks/bench_first_run.py [--repeats 3] [--against OLD] [--tree TREE]
[--skip-cold]. Exit status 1 if a target is missed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEMO = ["run", "examples/chapter4_case_study.toml", "--planner", "reactive", "--seed", "1",
        "--quiet"]
AOT = ["-m", "ssm.planners.warm_up"]
# the trees before the ahead-of-time entry point: the same compile through the warm-up
AOT_OLD = ["-c", "from ssm.planners.warm_up import warm_up_kernels as w; w('random'); "
                 "w('evasive')"]
WORKER_CASES = (  # (experiment, planner): a first case of a chapter 4 and a chapter 5 sweep
    ("examples/experiments/fig4_18.toml", "reactive"),
    ("examples/experiments/fig5_9_quick.toml", "dynamic"),
)
TARGETS = {"aot_demo": 10.0, "warm_demo": 4.0, "worker_ratio": 2.0}


# ------------------------------------------------------------------- in this process


def _env(tree: Path, cache: Path) -> dict[str, str]:
    return {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(tree)}


def timed(cmd: list[str], tree: Path, cache: Path) -> tuple[float, float, str]:
    """(wall s, CPU s of the child, its stdout) of ``python CMD`` run in ``tree``."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, *cmd], cwd=tree, env=_env(tree, cache),
                         capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode:
        raise RuntimeError(f"{' '.join(cmd)} in {tree} failed:\n{out.stderr[-3000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, out.stdout


def demo(tree: Path, cache: Path, out: Path, *extra: str) -> tuple[float, float]:
    wall, cpu, _ = timed(["-m", "ssm", *DEMO, "--out", str(out), *extra], tree, cache)
    return wall, cpu


def has_aot(tree: Path) -> bool:
    return "def main(" in (tree / "ssm" / "planners" / "warm_up.py").read_text()


def worker_probe(tree: Path, cache: Path, experiment: str, planner: str) -> dict:
    _, _, stdout = timed([str(Path(__file__).resolve()), "--worker-probe", experiment,
                          planner], tree, cache)
    return json.loads(stdout.strip().splitlines()[-1])


def measure(tree: Path, tmp: Path, skip_cold: bool) -> dict[str, tuple[float, float]]:
    """One repeat of every figure of ``tree``: name -> (wall s, CPU s); the worker figures
    are (CPU first case, CPU later case) and the like."""
    r: dict[str, tuple[float, float]] = {}
    out = tmp / "run"
    warm = tmp / "warm-cache"  # kept over the repeats: populated once
    if not skip_cold:
        cold = tmp / "cold-cache"
        shutil.rmtree(cold, ignore_errors=True)
        r["cold_demo"] = demo(tree, cold, out)
        if not warm.exists():
            cold.rename(warm)
    aot = tmp / "aot-cache"  # every kernel: the workers' cache
    if has_aot(tree):
        shutil.rmtree(aot, ignore_errors=True)
        r["aot"] = timed(AOT, tree, aot)[:2]
        r["aot_demo"] = demo(tree, aot, out)
    elif not aot.exists():  # a tree without the install step: populated once, not timed
        timed(AOT_OLD, tree, aot)
    if not warm.exists():
        shutil.copytree(aot, warm)
    r["warm_demo"] = demo(tree, warm, out)
    r["warm_demo_nofig"] = demo(tree, warm, out, "--no-figures")
    for experiment, planner in WORKER_CASES:
        p = worker_probe(tree, aot, experiment, planner)
        cpu, wall = p["case_cpu"], p["mission_wall"]
        later = statistics.median(cpu[1:])
        r[f"worker_{planner}_cpu"] = (cpu[0], later)
        r[f"worker_{planner}_wall"] = (wall[0], statistics.median(wall[1:]))
        r[f"worker_{planner}_ratio"] = (cpu[0] / later, wall[0] / statistics.median(wall[1:]))
        r[f"worker_{planner}_start"] = (p["start_cpu"], p["first_result_wall"])
    return r


ROWS = [  # (key, label, target key)
    ("cold_demo", "demo, empty cache (compiles)", None),
    ("aot", "ahead-of-time compile (make install step)", None),
    ("aot_demo", "demo right after the ahead-of-time compile", "aot_demo"),
    ("warm_demo", "demo again (warm)", "warm_demo"),
    ("warm_demo_nofig", "demo again, --no-figures", None),
]


def report(results: dict[Path, list[dict]], trees: list[Path]) -> bool:
    def med(tree: Path, key: str, i: int) -> float | None:
        vals = [r[key][i] for r in results[tree] if key in r]
        return statistics.median(vals) if vals else None

    def fmt(v: float | None, unit: str = "") -> str:
        return "-" if v is None else f"{v:.2f}{unit}"

    new, old = trees[0], trees[1] if len(trees) > 1 else None
    n = len(results[new])
    print(f"medians of {n} repeats; tree {new}" + (f", against {old}" if old else ""))
    head = f"{'figure':<48}{'wall s':>9}{'CPU s':>9}"
    if old:
        head += f"{'old wall':>10}{'old CPU':>9}{'wall ratio':>12}"
    print(head + f"{'target':>10}")
    ok = True
    for key, label, target in ROWS:
        w, c = med(new, key, 0), med(new, key, 1)
        if w is None and (old is None or med(old, key, 0) is None):
            continue
        line = f"{label:<48}{fmt(w):>9}{fmt(c):>9}"
        if old:
            ow, oc = med(old, key, 0), med(old, key, 1)
            # the first run after installing: today's is the cold one (nothing is compiled
            # at install), so that is what the ahead-of-time row is compared with
            if key == "aot_demo" and ow is None:
                ow, oc = med(old, "cold_demo", 0), med(old, "cold_demo", 1)
            ratio = f"{w / ow:.3f}" if w is not None and ow else "-"
            line += f"{fmt(ow):>10}{fmt(oc):>9}{ratio:>12}"
        if target:
            line += f"{'<= ' + str(TARGETS[target]):>10}"
            ok &= w is not None and w <= TARGETS[target]
        print(line)
    print(f"{'sweep worker, first case vs later (1 worker)':<48}"
          f"{'first':>9}{'later':>9}{'ratio':>9}" + (f"{'old ratio':>11}" if old else ""))
    for _, planner in WORKER_CASES:
        for what, label, idx in (("cpu", "case CPU in the worker (s)", 0),
                                 ("wall", "mission wall_time_s (s)", 1)):
            first, later = med(new, f"worker_{planner}_{what}", 0), med(
                new, f"worker_{planner}_{what}", 1)
            ratio = med(new, f"worker_{planner}_ratio", idx)
            line = f"  {planner}: {label:<38}{fmt(first):>9}{fmt(later):>9}{fmt(ratio, 'x'):>9}"
            if old:
                line += f"{fmt(med(old, f'worker_{planner}_ratio', idx), 'x'):>11}"
            if what == "cpu":
                line += f"{'<= 2x':>8}"
                ok &= ratio is not None and ratio <= TARGETS["worker_ratio"]
            print(line)
        s_cpu, s_wall = med(new, f"worker_{planner}_start", 0), med(
            new, f"worker_{planner}_start", 1)
        line = (f"  {planner}: worker CPU before its first case (s) {fmt(s_cpu):>9}; "
                f"submit to first result {fmt(s_wall)} s wall")
        if old:
            line += f" (old {fmt(med(old, f'worker_{planner}_start', 0))} / " \
                    f"{fmt(med(old, f'worker_{planner}_start', 1))})"
        print(line)
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3, help="repeats of every figure (3)")
    ap.add_argument("--tree", type=Path, default=ROOT, help="the tree measured (this one)")
    ap.add_argument("--against", type=Path, help="a tree to compare with, side by side")
    ap.add_argument("--skip-cold", action="store_true",
                    help="leave out the demo with an empty cache (about 1 min a repeat)")
    args = ap.parse_args()
    trees = [args.tree.resolve()] + ([args.against.resolve()] if args.against else [])
    results: dict[Path, list[dict]] = {t: [] for t in trees}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats):
            for j, tree in enumerate(trees):  # alternating: both see the same machine
                folder = Path(tmp) / str(j)
                folder.mkdir(exist_ok=True)
                t0 = time.perf_counter()
                results[tree].append(measure(tree, folder, args.skip_cold))
                print(f"repeat {i + 1}/{args.repeats} of {tree}: "
                      f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    ok = report(results, trees)
    if not ok:
        print("a target was missed", file=sys.stderr)
    return 0 if ok else 1


# ------------------------------------------------------- in a probe process (one tree)


def _timed_case(task) -> tuple[float, float, float, float, str]:
    """In the worker: (its CPU before this case, the case's CPU, its wall, the mission's
    recorded wall_time_s, status)."""
    from ssm.sweep import run_case

    start = time.process_time()
    t0 = time.perf_counter()
    row = run_case(task)
    return (start, time.process_time() - start, time.perf_counter() - t0,
            row.timing.get("wall_time_s") or 0.0, row.status)


def _worker_probe(experiment: str, planner: str) -> None:
    """One fresh worker (as a sweep starts it) runs the first case of ``planner`` 3 times."""
    from ssm import sweep
    from ssm.experiment import load_experiment

    exp = load_experiment(experiment)
    task = sweep.tasks_for(exp, [c for c in exp.case_list(1) if c.planner == planner][:1])[0]
    kinds = sweep.compiled_kinds([task]) if hasattr(sweep, "compiled_kinds") else None
    t0 = time.perf_counter()
    pool = sweep.LocalProcesses(1) if kinds is None else sweep.LocalProcesses(1, warm=kinds)
    runs, first = [], None
    try:
        for res in pool.run(_timed_case, [task] * 3):
            if first is None:
                first = time.perf_counter() - t0
            runs.append(res)
    finally:
        pool.close()
    assert all(r[4] == "completed" for r in runs), runs
    print(json.dumps({"start_cpu": runs[0][0], "first_result_wall": first,
                      "case_cpu": [r[1] for r in runs], "case_wall": [r[2] for r in runs],
                      "mission_wall": [r[3] for r in runs]}))


if __name__ == "__main__":
    if sys.argv[1:2] == ["--worker-probe"]:
        _worker_probe(*sys.argv[2:4])
        sys.exit(0)
    sys.exit(main())
