"""Mission uploads through a lossy relay: how many succeed, and how long they take.

The issue's target ("Real autopilots accept and fly what we send"): 100-item uploads through
a relay on 127.0.0.1 that drops a share of the datagrams each way (and reorders 10 %),
at least 99 % of them succeeding at 20 % loss and 90 % at 40 %, each within 60 s. The
vehicle is ``ssm serve`` at ArduPilot's own upload timing (a request every 1 s, cancelled
after 8 s without an item); the client runs at the spec's timeouts with its whole-upload
retry. Every upload has its own relay seed, so the run is reproducible. Not part of
``make bench`` (it takes 15-45 s an upload):

    python benchmarks/lossy_uploads.py --drop 0.2 --uploads 100
    python benchmarks/lossy_uploads.py --drop 0.4 --uploads 50
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "mission"))

from mission_testkit import (  # noqa: E402 (the tests' relay and serve helpers)
    LOCALHOST,
    LossyRelay,
    hundred_item_mission,
    start_serve,
    stop_process,
)

from mission.protocol import MissionClient, MissionError, Timeouts  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drop", type=float, default=0.2)
    ap.add_argument("--uploads", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1000)
    args = ap.parse_args()
    ok, times, attempts = 0, [], []
    for k in range(args.uploads):
        m = hundred_item_mission(seed=k)
        with (
            MissionClient(f"udpin:{LOCALHOST}:0", timeouts=Timeouts(heartbeat_s=20.0)) as c,
            LossyRelay(c.link.local_address[1], drop=args.drop, reorder=0.1,
                       seed=args.seed + k) as relay,
        ):
            serve = start_serve(f"udpout:{LOCALHOST}:{relay.vehicle_port}", "--rate", "10",
                                duration=120.0)
            try:
                c.connect()
                t0 = time.monotonic()
                try:
                    c.upload(m)
                    took = time.monotonic() - t0
                    ok += took <= 60.0
                    times.append(took)
                    attempts.append(c.upload_attempts)
                    status = f"ok in {took:.1f} s, {c.upload_attempts} transfer(s)"
                except MissionError as e:
                    status = f"FAILED after {time.monotonic() - t0:.1f} s: {e}"
            finally:
                stop_process(serve)
        print(f"upload {k + 1}/{args.uploads} at {100 * args.drop:g} % loss: {status}", flush=True)
    med = statistics.median(times) if times else float("nan")
    print(f"drop {100 * args.drop:g} % each way: {ok} of {args.uploads} uploads succeeded within "
          f"60 s ({100 * ok / args.uploads:.0f} %); median {med:.1f} s, max "
          f"{max(times, default=float('nan')):.1f} s; {sum(a > 1 for a in attempts)} needed more "
          "than one transfer")


if __name__ == "__main__":
    main()
