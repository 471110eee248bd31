"""A real ArduPlane SITL for the ``sitl`` tests: started in its own folder on loopback,
stopped by its process id.

The tests run when ``SSM_ARDUPLANE_SITL`` names an ArduPlane SITL binary
(``build/sitl/bin/arduplane`` of an ArduPilot checkout, built with ``./waf configure --board
sitl && ./waf plane``); its parameter defaults are taken from ``SSM_ARDUPLANE_DEFAULTS`` or
the checkout's ``Tools/autotest/default_params/plane.parm``. docs/autopilots.md says how.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

ENV_BINARY = "SSM_ARDUPLANE_SITL"
ENV_DEFAULTS = "SSM_ARDUPLANE_DEFAULTS"
LOCALHOST = "127.0.0.1"


def sitl_binary() -> Path | None:
    path = os.environ.get(ENV_BINARY)
    return Path(path) if path else None


def requires_sitl():
    """Skip unless an ArduPlane SITL binary is named (the ``sitl`` marker's condition)."""
    binary = sitl_binary()
    return pytest.mark.skipif(
        binary is None or not binary.is_file(),
        reason=f"no ArduPlane SITL: set {ENV_BINARY} to its binary (docs/autopilots.md)",
    )


def defaults_file(binary: Path) -> Path:
    env = os.environ.get(ENV_DEFAULTS)
    if env:
        return Path(env)
    # <checkout>/build/sitl/bin/arduplane -> <checkout>/Tools/autotest/default_params
    return binary.resolve().parents[3] / "Tools" / "autotest" / "default_params" / "plane.parm"


def _free_instance() -> int:
    """A SITL instance number whose ports (5760 + 10 i, and the serial ports after it) are
    free on loopback."""
    for i in range(1, 60):
        ports = [5760 + 10 * i + k for k in range(4)]
        try:
            socks = []
            for p in ports:
                s = socket.socket()
                s.bind((LOCALHOST, p))
                socks.append(s)
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
        return i
    raise RuntimeError("no free SITL instance ports on 127.0.0.1")


class ArduPlaneSITL:
    """One ArduPlane SITL process (fresh parameters in ``folder``) at ``speedup``."""

    def __init__(self, folder: Path, speedup: float = 10.0, home: str | None = None) -> None:
        binary = sitl_binary()
        assert binary is not None
        folder.mkdir(parents=True, exist_ok=True)
        self.instance = _free_instance()
        self.port = 5760 + 10 * self.instance
        args = [str(binary), "--model", "plane", "--speedup", f"{speedup:g}",
                "--defaults", str(defaults_file(binary)), "-I", str(self.instance)]
        if home:
            args += ["--home", home]
        self.log = folder / "sitl.log"
        with self.log.open("w") as out:
            self.proc = subprocess.Popen(args, cwd=folder, stdout=out, stderr=subprocess.STDOUT,
                                         start_new_session=True)
        deadline = time.monotonic() + 30
        while "Waiting for connection" not in self.log.read_text(errors="replace"):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"ArduPlane SITL did not start: {self.log.read_text()[-2000:]}")
            time.sleep(0.05)

    @property
    def connection(self) -> str:
        return f"tcp:{LOCALHOST}:{self.port}"

    @property
    def crashed(self) -> bool:
        return self.proc.poll() is not None

    def stop(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
