"""The decorator of the compiled planning kernels: numba's ``njit`` with its on-disk cache
kept apart for each version of the kernel sources.

numba checks a cached function against the file it is defined in only, while the machine
code it caches includes the functions it calls from other files. ``evasive_kernels`` calls
``kernels``, so after an edit (or a ``git pull``) that changed ``kernels.py`` alone the
evasive planner would load the old mutations and run them silently (numba issue #1833).
So the cache lives in a directory named by a hash of every kernel module's source, and a
change to any of them compiles all of them afresh (docs/decisions.md D57).

Processes that start cold at once (a sweep's workers, a run beside a test session) take
turns through :func:`compile_turn`: the first compiles into the cache, the others wait and
load what it wrote, instead of all compiling the same kernels (and two processes saving
different signatures of one function at once can leave numba's index naming the other's
code).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager, suppress
from pathlib import Path

import numba
from numba import config, njit

from ssm.file_lock import exclusive_lock

HERE = Path(__file__).resolve().parent
KERNEL_SOURCES = (HERE / "kernels.py", HERE / "evasive_kernels.py", HERE / "curve_kernels.py",
                  HERE / "pomcp_kernels.py")
PREFIX = "ssm-kernels-"


def sources_digest(sources: Sequence[Path]) -> str:
    """A short hash of the names and contents of ``sources``."""
    h = hashlib.sha256()
    for path in sources:
        h.update(path.name.encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def writable(folder: Path) -> bool:
    """Whether a file can be made in ``folder`` (made if missing)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def cache_root(sources: Sequence[Path]) -> Path:
    """Where the digest directories go: ``NUMBA_CACHE_DIR`` if the user set one, else the
    ``__pycache__`` beside the sources, else (a read-only install) the user's cache."""
    if config.CACHE_DIR:
        return Path(config.CACHE_DIR)
    in_tree = sources[0].parent / "__pycache__"
    if writable(in_tree):
        return in_tree
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "ssm"


def cache_dir(sources: Sequence[Path]) -> Path:
    """The cache of this version of ``sources``. Creating it removes the caches of earlier
    versions beside it, so that editing the kernels does not pile up compiled code."""
    root = cache_root(sources)
    here = root / f"{PREFIX}{sources_digest(sources)}"
    if not here.exists() and root.is_dir():
        for old in root.glob(f"{PREFIX}*"):
            if old != here:  # a process of this version may have just made it
                shutil.rmtree(old, ignore_errors=True)
    return here


def cached_njit(sources: Sequence[Path]) -> Callable[[Callable], Callable]:
    """A decorator: ``numba.njit(cache=True)``, cached in :func:`cache_dir` of ``sources``
    (which should hold the file of every kernel the decorated ones call)."""
    folder = str(cache_dir(sources))

    def decorate(fn: Callable) -> Callable:
        saved = config.CACHE_DIR
        config.CACHE_DIR = folder  # numba picks the cache's place when it decorates
        try:
            return njit(cache=True)(fn)
        finally:
            config.CACHE_DIR = saved

    return decorate


def sources_stamp(sources: Sequence[Path]) -> str:
    """What numba checks a cached function against: its file's modification time and size,
    and the versions of numba and Python it was compiled for."""
    files = [f"{p.name} {p.stat().st_mtime_ns} {p.stat().st_size}" for p in sources]
    return "\n".join([*files, f"numba {numba.__version__} python {sys.version_info[:2]}"])


@contextmanager
def compile_turn(tag: str, sources: Sequence[Path] = KERNEL_SOURCES) -> Iterator[None]:
    """Around code that compiles kernels of ``sources`` or loads them from the cache
    (``tag``: which ones, e.g. a target kind). Once that code has run to the end with this
    version of the sources, a marker in the cache says so and later processes go straight
    through (the loads need no turn); until then they take turns on an exclusive lock in
    the cache (:func:`ssm.file_lock.exclusive_lock`). Where the cache cannot be written, no
    lock."""
    folder = cache_dir(sources)
    mark = folder / f".ready-{tag}"
    stamp = sources_stamp(sources)
    try:
        ready = mark.read_text() == stamp
    except OSError:
        ready = False
    if ready or not writable(folder):  # unwritable: nothing to share, no turn to take
        yield
        return
    with exclusive_lock(folder / ".lock"):
        yield
    with suppress(OSError):
        mark.write_text(stamp)


kernel = cached_njit(KERNEL_SOURCES)
