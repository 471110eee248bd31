"""Issue 45's SIGKILL soak: a sweep killed again and again (the sweep's own process, and
single workers under it), resumed each time, must end with the store an uninterrupted sweep
writes: no case lost, none twice, every metric bit for bit.

    python benchmarks/soak_sigkill.py [--kills 10] [--dask] [--seed 1]

Local workers always; with --dask also a dask.distributed cluster on 127.0.0.1 (a scheduler
and two workers started here, workers killed and started again). Prints one line per kill
and a verdict; exits 1 if the stores differ. Results in docs/reliability.md.
"""

from __future__ import annotations

import argparse
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PYTHON = sys.executable
# a small study whose missions take well under a second each: 4 cells x 2 planners x 6 cases
STUDY = ["sweep", str(ROOT / "examples" / "chapter4_case_study.toml"),
         "--vary", "targets.count=2,3,5,7", "--planners", "greedy,reactive", "--cases", "6",
         "--set", "time.duration=40", "--name", "soak", "--quiet"]


def ssm(*args: str) -> list[str]:
    return [PYTHON, "-c", "import sys; from ssm.cli import main; sys.exit(main())", *args]


def rows(store: Path) -> dict[str, tuple]:
    from ssm.store import ResultsStore

    s = ResultsStore.open_existing(store)
    try:
        return {r.key: (r.status, r.error, r.planner, r.case, repr(sorted(r.metrics.items())))
                for r in s.rows()}
    finally:
        s.close()


def sweep(out: Path, extra: list[str] = ()) -> subprocess.Popen:
    return subprocess.Popen(ssm(*STUDY, "--out", str(out), *extra), cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)


def children(pid: int) -> list[int]:
    out = subprocess.run(["pgrep", "-P", str(pid)], capture_output=True, text=True).stdout
    return [int(p) for p in out.split()]


def _is_worker(pid: int) -> bool:
    try:
        return "spawn_main" in Path(f"/proc/{pid}/cmdline").read_text(errors="replace")
    except OSError:  # gone already
        return False


def finish(out: Path, extra: list[str] = ()) -> None:
    p = sweep(out, extra)
    _, err = p.communicate(timeout=900)
    if p.returncode != 0:
        raise SystemExit(f"the resumed sweep failed ({p.returncode}): {err.strip()}")


def kill_sweeps(out: Path, kills: int, rng: random.Random, extra: list[str] = ()) -> int:
    """SIGKILL the sweep's process at a random moment, resume, until ``kills`` landed."""
    done = 0
    while done < kills:
        p = sweep(out, extra)
        time.sleep(rng.uniform(1.5, 6.0))
        if p.poll() is not None:  # finished before the kill: start the soak's store afresh
            shutil.rmtree(out)
            continue
        os.kill(p.pid, signal.SIGKILL)
        p.wait()
        done += 1
        n = len(rows(out)) if (out / "results.sqlite").exists() else 0
        print(f"sweep killed {done}/{kills}: {n} cases in the store", flush=True)
    finish(out, extra)
    return done


def kill_workers(base: Path, kills: int, rng: random.Random, want: dict) -> bool:
    """``kills`` sweeps, each with one local worker SIGKILLed at a random moment while the
    sweep runs on, each compared with the reference. One kill a sweep: a case whose worker
    dies twice is given up by design (it may be the case that kills it, as the
    out-of-memory killer would), so a second kill could hit the same case."""
    ok = True
    for done in range(1, kills + 1):
        out = base / f"sweep{done}"
        p = sweep(out)
        killed = False
        while p.poll() is None and not killed:
            time.sleep(rng.uniform(0.5, 1.5))
            # the pool's workers (spawn_main), not the resource tracker beside them
            workers = [c for c in children(p.pid) if _is_worker(c)]
            if workers and (out / "results.sqlite").exists():
                os.kill(rng.choice(workers), signal.SIGKILL)
                killed = True
        p.communicate(timeout=900)
        n = len(rows(out))
        print(f"worker killed {done}/{kills} ({'while running' if killed else 'too late'}): "
              f"exit {p.returncode}, {n} cases", flush=True)
        ok &= compare(f"  sweep {done}", rows(out), want)
    return ok


def compare(label: str, got: dict, want: dict) -> bool:
    lost = sorted(set(want) - set(got))
    extra = sorted(set(got) - set(want))
    differ = sorted(k for k in set(got) & set(want) if got[k] != want[k])
    ok = not (lost or extra or differ)
    print(f"{label}: {len(got)} cases, lost {len(lost)}, extra {len(extra)}, differing "
          f"{len(differ)} -> {'IDENTICAL' if ok else 'DIFFERENT'}", flush=True)
    for k in differ[:5]:
        print(f"  {k}: {got[k]} != {want[k]}")
    return ok


def dask_cluster(tmp: Path):
    """A scheduler and two single-threaded workers on 127.0.0.1; returns (address, procs)."""
    port = 8786 + os.getpid() % 1000
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    sched = subprocess.Popen([PYTHON, "-m", "distributed.cli.dask_scheduler", "--host",
                              "127.0.0.1", "--port", str(port), "--no-dashboard"], cwd=tmp,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
                             start_new_session=True)
    time.sleep(3)

    def worker() -> subprocess.Popen:
        return subprocess.Popen([PYTHON, "-m", "distributed.cli.dask_worker", address,
                                 "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                                 "--host", "127.0.0.1"], cwd=tmp, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=env, start_new_session=True)

    return address, sched, worker


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kills", type=int, default=10)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--dask", action="store_true")
    args = ap.parse_args()
    rng = random.Random(args.seed)
    tmp = Path(tempfile.mkdtemp(prefix="soak-"))
    ok = True
    try:
        t0 = time.perf_counter()
        finish(tmp / "reference")
        want = rows(tmp / "reference")
        print(f"reference: {len(want)} cases in {time.perf_counter() - t0:.1f} s", flush=True)
        kill_sweeps(tmp / "killed", args.kills, rng)
        ok &= compare("local, sweep process killed", rows(tmp / "killed"), want)
        ok &= kill_workers(tmp / "workers", args.kills, rng, want)
        if args.dask:
            address, sched, worker = dask_cluster(tmp)
            workers = [worker(), worker()]
            try:
                time.sleep(3)
                done = 0
                out = tmp / "dask"
                p = sweep(out, ["--scheduler", address])
                while p.poll() is None and done < args.kills:
                    time.sleep(rng.uniform(1.0, 3.0))
                    victim = rng.randrange(len(workers))
                    os.killpg(workers[victim].pid, signal.SIGKILL)
                    workers[victim].wait()
                    workers[victim] = worker()  # a cluster replaces what it loses
                    done += 1
                    print(f"dask worker killed {done}/{args.kills}", flush=True)
                _, err = p.communicate(timeout=900)
                if p.returncode != 0:  # a case that lost its worker too often: resume
                    print(f"  the sweep ended with {p.returncode}: {err.strip()[:200]}")
                    finish(out, ["--scheduler", address])
                ok &= compare("dask, workers killed", rows(out), want)
            finally:
                for w in workers:
                    os.killpg(w.pid, signal.SIGKILL)
                os.killpg(sched.pid, signal.SIGKILL)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("verdict:", "every store identical to the uninterrupted one" if ok else "DIFFERENT")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
