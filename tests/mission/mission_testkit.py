"""Helpers for the mission tests: peer processes and a lossy UDP relay, all on 127.0.0.1."""

from __future__ import annotations

import random
import select
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from flight.geo import GeoReference
from mission.build import build_mission
from mission.items import Mission
from ssm.vehicle import WaypointPath

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]
LOCALHOST = "127.0.0.1"

GEO = GeoReference(lat=47.397742, lon=8.545594, alt_amsl=488.0, heading_deg=30.0)


def hundred_item_mission(seed: int = 1) -> Mission:
    """home + takeoff + speed + 96 waypoints over a 1 km arena + loiter = 100 items."""
    pts = np.random.default_rng(seed).uniform(0.0, 1000.0, (96, 2))
    m = build_mission(WaypointPath(pts, 15.0), GEO, 100.0)
    assert len(m) == 100
    return m


def start_process(args: list[str], ready_timeout: float = 20.0) -> tuple[subprocess.Popen, str]:
    """Start a peer process that prints one ``ready ...`` line; return it and that line."""
    # stderr to a file, not a pipe: a chatty peer must never block on a full pipe.
    err = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 -- closed by stop_process
    proc = subprocess.Popen(
        [sys.executable, *args], cwd=REPO, stdout=subprocess.PIPE, stderr=err, text=True
    )
    proc.stderr_file = err  # type: ignore[attr-defined]
    line = _readline(proc, ready_timeout)
    if not line.startswith("ready"):
        stop_process(proc)
        err.seek(0)
        raise RuntimeError(f"peer {args} did not start: {line!r} {err.read()[-2000:]}")
    return proc, line


def _readline(proc: subprocess.Popen, timeout: float) -> str:
    assert proc.stdout is not None
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    return proc.stdout.readline().strip() if ready else ""


def stop_process(proc: subprocess.Popen) -> str:
    """Stop a peer by its pid (SIGTERM, then SIGKILL) and return what it printed after ready."""
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)
    out = proc.stdout.read() if proc.stdout else ""
    if proc.stdout:
        proc.stdout.close()
    err = getattr(proc, "stderr_file", None)
    if err is not None:
        err.seek(0)
        proc.stderr_text = err.read()  # type: ignore[attr-defined]
        err.close()
    return out


def start_vehicle(connect: str, *extra: str, duration: float = 60.0) -> subprocess.Popen:
    """``mission.vehicle_side`` in its own process; ``proc.ready_port`` is the port it bound."""
    proc, line = start_process(
        ["-m", "mission.vehicle_side", "--connect", connect, "--duration", str(duration), *extra]
    )
    proc.ready_port = int(line.split()[2])  # type: ignore[attr-defined]
    return proc


class LossyRelay:
    """A UDP relay between a vehicle (sending ``udpout`` to :attr:`vehicle_port`) and a
    client listening on ``client_port``, dropping ``drop`` of the datagrams each way and
    delaying ``reorder`` of them behind the next one (or 30 ms), from a seeded generator."""

    def __init__(
        self, client_port: int, drop: float = 0.2, reorder: float = 0.1, seed: int = 0
    ) -> None:
        self.client = (LOCALHOST, client_port)
        self.drop, self.reorder = drop, reorder
        self.rng = random.Random(seed)
        self.s_vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.s_vehicle.bind((LOCALHOST, 0))
        self.s_client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.s_client.bind((LOCALHOST, 0))
        self.vehicle_addr: tuple | None = None
        self.stats = {"passed": 0, "dropped": 0, "reordered": 0}
        self._held: dict[str, tuple[bytes, float] | None] = {"up": None, "down": None}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    @property
    def vehicle_port(self) -> int:
        return self.s_vehicle.getsockname()[1]

    def __enter__(self) -> LossyRelay:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        self.s_vehicle.close()
        self.s_client.close()

    def _out(self, direction: str, data: bytes) -> None:
        if direction == "down":  # vehicle -> client
            self.s_client.sendto(data, self.client)
        elif self.vehicle_addr is not None:
            self.s_vehicle.sendto(data, self.vehicle_addr)

    def _forward(self, direction: str, data: bytes) -> None:
        if self.rng.random() < self.drop:
            self.stats["dropped"] += 1
            return
        held = self._held[direction]
        if held is None and self.rng.random() < self.reorder:
            self._held[direction] = (data, time.monotonic())
            self.stats["reordered"] += 1
            return
        self._out(direction, data)
        self.stats["passed"] += 1
        if held is not None:  # the held datagram goes out after this newer one
            self._held[direction] = None
            self._out(direction, held[0])

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.s_vehicle, self.s_client], [], [], 0.01)
            for s in ready:
                try:
                    data, addr = s.recvfrom(65535)
                except OSError:
                    continue
                if s is self.s_vehicle:
                    self.vehicle_addr = addr
                    self._forward("down", data)
                else:
                    self._forward("up", data)
            now = time.monotonic()
            for direction, held in self._held.items():
                if held is not None and now - held[1] > 0.03:
                    self._held[direction] = None
                    self._out(direction, held[0])


class ScriptedVehicle:
    """An in-process vehicle (system 1, component 1) that sends HEARTBEAT every 0.2 s and
    hands every received message to ``on_message(link, msg)``: for misbehaving vehicles."""

    def __init__(self, client_port: int, on_message=None) -> None:
        from mission.link import MavLink

        self.link = MavLink(f"udpout:{LOCALHOST}:{client_port}", 1, 1)
        self.on_message = on_message or (lambda link, msg: None)
        self.received: list[str] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> ScriptedVehicle:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(5)
        self.link.close()

    def _run(self) -> None:
        m = self.link.mav
        next_hb = 0.0
        while not self._stop.is_set():
            if time.monotonic() >= next_hb:
                next_hb = time.monotonic() + 0.2
                self.link.send(m.heartbeat_encode(1, 0, 0, 0, 3))
            msg = self.link.recv(0.02)
            if msg is not None:
                self.received.append(msg.get_type())
                self.on_message(self.link, msg)


def start_serve(connect: str, *extra: str, duration: float = 60.0) -> subprocess.Popen:
    """``ssm serve`` (``python -m ssm serve``) in its own process, stopped by the
    caller with :func:`stop_process`; ``proc.ready_port`` is the port it bound."""
    proc, line = start_process(
        ["-m", "ssm", "serve", "--connect", connect, "--duration", str(duration), *extra]
    )
    proc.ready_port = int(line.split()[2])  # type: ignore[attr-defined]
    return proc


def fuzz_datagrams(seed: int, n_frames: int, per_datagram: int = 50) -> list[bytes]:
    """``n_frames`` random and mutated MAVLink 2 frames packed ``per_datagram`` to a datagram.

    The pool of valid frames covers what the serve side and the client act on (mission
    protocol, commands with random parameters, position targets, telemetry with random
    fields), addressed to system 1 or to anyone; each frame is then sent as is (a valid but
    hostile message), with flipped bits, truncated, with a re-computed length byte, as random
    bytes behind a frame marker, or spliced with another frame.
    """
    from pymavlink.dialects.v20 import ardupilotmega as m2

    rng = random.Random(seed)

    class _Sink:
        def write(self, b: bytes) -> None:
            pass

    mav = m2.MAVLink(_Sink(), 200, 1)

    def f() -> float:
        return rng.choice(
            [0.0, 1.0, -1.0, 1e38, -1e38, float("nan"), float("inf"), rng.uniform(-1e6, 1e6)]
        )

    def i32() -> int:
        return rng.choice([0, 2**31 - 1, -(2**31), rng.randint(-(2**31), 2**31 - 1)])

    def u16() -> int:
        return rng.choice([0, 1, 65535, rng.randint(0, 65535)])

    cmds = [400, 176, 192, 300, 20, 511, 512, 520, 178, rng.randint(0, 65535)]
    makers = [
        lambda t: mav.mission_count_encode(t, 1, u16(), rng.choice([0, 1, 2, 255])),
        lambda t: mav.mission_item_int_encode(
            t,
            1,
            u16(),
            rng.randint(0, 255),
            rng.choice([16, 17, 20, 21, 22, 178, u16()]),
            rng.randint(0, 255),
            rng.randint(0, 255),
            f(),
            f(),
            f(),
            f(),
            i32(),
            i32(),
            f(),
            0,
        ),
        lambda t: mav.mission_item_encode(
            t,
            1,
            u16(),
            rng.randint(0, 255),
            rng.choice([16, 17, u16()]),
            0,
            1,
            f(),
            f(),
            f(),
            f(),
            f(),
            f(),
            f(),
            0,
        ),
        lambda t: mav.mission_request_int_encode(t, 1, u16(), 0),
        lambda t: mav.mission_request_encode(t, 1, u16(), 0),
        lambda t: mav.mission_request_list_encode(t, 1, rng.choice([0, 1, 2, 255])),
        lambda t: mav.mission_ack_encode(t, 1, rng.randint(0, 255), 0),
        lambda t: mav.mission_set_current_encode(t, 1, u16()),
        lambda t: mav.mission_clear_all_encode(t, 1, 0),
        lambda t: mav.command_long_encode(
            t, 1, rng.choice(cmds), rng.randint(0, 255), *(f() for _ in range(7))
        ),
        lambda t: mav.command_int_encode(
            t, 1, rng.randint(0, 255), rng.choice(cmds), 0, 0, f(), f(), f(), f(), i32(), i32(), f()
        ),
        lambda t: mav.set_mode_encode(t, rng.randint(0, 255), rng.randint(0, 2**32 - 1)),
        lambda t: mav.set_position_target_global_int_encode(
            0,
            t,
            1,
            rng.randint(0, 255),
            rng.randint(0, 65535),
            i32(),
            i32(),
            f(),
            *(f() for _ in range(8)),
        ),
        lambda t: mav.heartbeat_encode(
            rng.randint(0, 255),
            rng.randint(0, 255),
            rng.randint(0, 255),
            rng.randint(0, 2**32 - 1),
            rng.randint(0, 255),
        ),
        lambda t: mav.global_position_int_encode(
            rng.randint(0, 2**32 - 1),
            i32(),
            i32(),
            i32(),
            i32(),
            rng.randint(-32768, 32767),
            rng.randint(-32768, 32767),
            rng.randint(-32768, 32767),
            u16(),
        ),
        lambda t: mav.mission_item_reached_encode(u16()),
        lambda t: mav.command_ack_encode(rng.choice(cmds), rng.randint(0, 255), 0, 0, 255, 190),
    ]
    pool = []
    for _ in range(2000):
        mav.srcSystem = rng.choice([1, 200, 255, rng.randint(0, 255)])
        msg = rng.choice(makers)(rng.choice([0, 1, 1, rng.randint(0, 255)]))
        pool.append(bytes(msg.pack(mav)))

    def mutate(frame: bytes) -> bytes:
        k = rng.random()
        if k < 0.3:
            return frame  # valid frame, hostile content
        b = bytearray(frame)
        if k < 0.55:
            for _ in range(rng.randint(1, 4)):
                b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
            return bytes(b)
        if k < 0.7:
            return bytes(b[: rng.randrange(1, len(b))])
        if k < 0.8:
            b[1] = rng.randint(0, 255)  # wrong payload length
            return bytes(b)
        if k < 0.9:
            return bytes([0xFD]) + rng.randbytes(rng.randint(0, 300))
        other = rng.choice(pool)
        cut = rng.randrange(1, len(b))
        return bytes(b[:cut] + other[rng.randrange(len(other)) :])

    frames = [mutate(rng.choice(pool)) for _ in range(n_frames)]
    return [b"".join(frames[i : i + per_datagram]) for i in range(0, n_frames, per_datagram)]
