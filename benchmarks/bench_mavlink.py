"""MAVLink link benchmarks (issue 9). Prints a table; `make bench` runs it.

1. 100-item mission upload (MISSION_COUNT .. MISSION_ACK) from `mission.protocol.MissionClient`
   to MAVSDK's MissionRawServer (`tests/mission/mavsdk_peer.py`, its own process) on
   loopback UDP: median of RUNS uploads. Target: under 0.5 s.
2. `ssm serve --vehicle dubins` at real time (speed-up 1) streaming GLOBAL_POSITION_INT and
   ATTITUDE at 50 Hz (VFR_HUD 10 Hz, HEARTBEAT/SYSTEM_TIME/MISSION_CURRENT 1 Hz) to a
   listening ground station while flying a 100-item mission in AUTO: the rate received and
   the CPU the serve process used (user + system time from /proc over a WINDOW_S window),
   as a share of one core. Target: 50 Hz received, under 25 % of a core. (The issue's
   figure is for a JSBSim aircraft stepped at 120 Hz: measured with the Aerosonde, and with
   the Dubins vehicle, whose guidance runs at 50 Hz inside each tick.)

Exit status 1 if a measured figure misses its target.
"""

from __future__ import annotations

import importlib.util
import json
import os
import select
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
RUNS = 15
UPLOAD_TARGET_S = 0.5
WINDOW_S = 10.0
CPU_TARGET = 0.25


def _start(args: list[str]) -> subprocess.Popen:
    proc = subprocess.Popen(
        [sys.executable, *args],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
    )
    ready, _, _ = select.select([proc.stdout], [], [], 20)
    line = proc.stdout.readline() if ready else ""
    if not line.startswith("ready"):
        proc.kill()
        raise RuntimeError(f"{args[0]} did not start: {line!r}")
    return proc


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5)


def _mission():
    import numpy as np

    from flight.geo import GeoReference
    from mission.build import build_mission
    from ssm.vehicle import WaypointPath

    geo = GeoReference(-35.363261, 149.165230, 584.0, 0.0)
    pts = np.random.default_rng(1).uniform(0.0, 1000.0, (96, 2))
    return build_mission(WaypointPath(pts, 20.0), geo, 100.0)


def bench_mavsdk_upload() -> tuple[str, float | None, bool]:
    if importlib.util.find_spec("mavsdk") is None:
        return "skipped: the mavsdk wheel is not installed", None, True
    from mission.protocol import MissionClient, Timeouts

    m = _mission()
    times = []
    with (
        tempfile.TemporaryDirectory() as tmp,
        MissionClient("udpin:127.0.0.1:0", timeouts=Timeouts(heartbeat_s=20.0)) as client,
    ):
        port = client.link.local_address[1]
        out = Path(tmp) / "mavsdk.json"
        peer = _start(
            [str(ROOT / "tests/mission/mavsdk_peer.py"), "--connect", f"udpout://127.0.0.1:{port}",
             "--out", str(out), "--duration", "120"]
        )  # fmt: skip
        try:
            client.connect()
            client.upload(m)  # warm-up
            for _ in range(RUNS):
                t0 = time.perf_counter()
                client.upload(m)
                times.append(time.perf_counter() - t0)
            stored = json.loads(out.read_text())["uploads"]
            assert len(stored[-1]) == len(m)
        finally:
            _stop(peer)
    med = statistics.median(times)
    return (
        f"median {med * 1e3:.1f} ms, max {max(times) * 1e3:.1f} ms ({RUNS} runs)",
        med,
        med < UPLOAD_TARGET_S,
    )


def _cpu_s(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def bench_serve_cpu(vehicle: str = "dubins", speed: float = 20.0) -> tuple[str, float, bool]:
    from mission.protocol import MissionClient, Timeouts

    with MissionClient("udpin:127.0.0.1:0", timeouts=Timeouts(heartbeat_s=20.0)) as client:
        port = client.link.local_address[1]
        serve = _start(
            ["-m", "ssm", "serve", "--connect", f"udpout:127.0.0.1:{port}", "--rate", "50",
             "--vehicle", vehicle, "--speed", str(speed)]
        )
        try:
            v = client.connect()
            client.upload(_mission())
            mav = client.link.mav
            for cmd, p1, p2 in ((176, 1, 10), (400, 1, 0)):  # AUTO, arm
                client.link.send(
                    mav.command_long_encode(v.system, v.component, cmd, 0, p1, p2, 0, 0, 0, 0, 0)
                )
            end = time.monotonic() + 1.0
            while time.monotonic() < end:  # settle, and drain what queued meanwhile
                client.link.recv(0.1)
            n = 0
            c0, t0 = _cpu_s(serve.pid), time.monotonic()
            while time.monotonic() - t0 < WINDOW_S:
                msg = client.link.recv(0.1)
                if msg is not None and msg.get_type() == "GLOBAL_POSITION_INT":
                    n += 1
            cpu = (_cpu_s(serve.pid) - c0) / (time.monotonic() - t0)
            hz = n / WINDOW_S
        finally:
            _stop(serve)
    ok = cpu < CPU_TARGET and hz >= 49.0
    return f"{hz:.1f} Hz GLOBAL_POSITION_INT received, CPU {100 * cpu:.1f} % of one core", cpu, ok


def main() -> int:
    rows = [
        ("100-item upload to MAVSDK MissionRawServer (< 0.5 s)", *bench_mavsdk_upload()),
        ("ssm serve --vehicle dubins, 50 Hz telemetry, AUTO (< 25 % core)", *bench_serve_cpu()),
        ("ssm serve --vehicle jsbsim:aerosonde (120 Hz), 50 Hz telemetry (< 25 % core)",
         *bench_serve_cpu("jsbsim:aerosonde", 25.0)),
    ]
    width = max(len(r[0]) for r in rows)
    print(f"{'benchmark':<{width}}  result")
    for name, text, _value, ok in rows:
        print(f"{name:<{width}}  {text}{'' if ok else '  MISSES TARGET'}")
    return 0 if all(r[3] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
