"""Issue 45: a local worker that dies under a case (SIGKILL, the out-of-memory killer)
broke the process pool and aborted the whole sweep with a BrokenProcessPool traceback. Now
the pool is replaced, the cases in flight run again one at a time, and only the one that
kills its worker is given up (recorded as failed, with why)."""

from __future__ import annotations

import os
import signal

from ssm.sweep import LocalProcesses


def tenfold_or_die(x: int) -> int:
    if x in (3, 7):
        os.kill(os.getpid(), signal.SIGKILL)
    return 10 * x


def tenfold_or_die_once(arg: tuple[int, str]) -> int:
    """Kills its worker the first time it sees item 5 (a marker file says it did)."""
    x, marker = arg
    if x == 5 and not os.path.exists(marker):
        open(marker, "w").close()
        os.kill(os.getpid(), signal.SIGKILL)
    return 10 * x


def test_a_case_that_kills_its_worker_is_given_up_and_the_others_run():
    pool = LocalProcesses(2)
    try:
        out = list(pool.run(tenfold_or_die, range(12), lost=lambda x, why: ("lost", x, why)))
    finally:
        pool.close()
    results = sorted(r for r in out if not isinstance(r, tuple))
    lost = sorted(r[1] for r in out if isinstance(r, tuple))
    assert results == [10 * x for x in range(12) if x not in (3, 7)]  # none lost, none twice
    assert lost == [3, 7]
    assert all("died twice" in r[2] for r in out if isinstance(r, tuple))


def test_a_worker_killed_once_loses_nothing(tmp_path):
    marker = str(tmp_path / "killed")
    pool = LocalProcesses(2)
    try:
        out = list(pool.run(tenfold_or_die_once, [(x, marker) for x in range(10)],
                            lost=lambda x, why: ("lost", x)))
    finally:
        pool.close()
    assert os.path.exists(marker)  # it did die
    assert sorted(out) == [10 * x for x in range(10)]
