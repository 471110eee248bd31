"""An exclusive advisory lock on a file (``flock``), released by the kernel when its holder
exits, however it exits (SIGKILL included): the sweep's hold on a store, a store's creation,
and the turns of processes that compile the planning kernels into an empty cache."""

from __future__ import annotations

import fcntl
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


@contextmanager
def exclusive_lock(path: Path, wait: bool = True) -> Iterator[int | None]:
    """An exclusive flock of ``path`` (created if missing) held for the block: its file
    descriptor, or None if ``wait`` is False and another process holds it."""
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
            held = True
        except BlockingIOError:
            held = False
        yield fd if held else None
    finally:
        os.close(fd)
