"""Mission transfer over a link that loses 20 % of the datagrams each way and reorders some."""

from __future__ import annotations

import time

from mission_testkit import LOCALHOST, LossyRelay, hundred_item_mission, start_vehicle, stop_process

from mission.protocol import MissionClient, Timeouts

# Both ends retry generously, so that a 36 % round-trip loss cannot exhaust them (50
# consecutive losses of one message: p ~ 0.36**51) and a busy machine stalling for a second
# does not either; and they time out fast (loopback answers in well under a millisecond) so
# that the test is quick.
CLIENT_TIMEOUTS = Timeouts(default_s=0.1, item_s=0.03, retries=50, heartbeat_s=10.0)
VEHICLE_ARGS = ("--item-timeout", "0.03", "--retries", "50")


def test_upload_and_download_complete_through_a_lossy_reordering_relay():
    m = hundred_item_mission()
    with (
        MissionClient(f"udpin:{LOCALHOST}:0", timeouts=CLIENT_TIMEOUTS) as client,
        LossyRelay(client.link.local_address[1], drop=0.2, reorder=0.1, seed=7) as relay,
    ):
        vehicle = start_vehicle(f"udpout:{LOCALHOST}:{relay.vehicle_port}", *VEHICLE_ARGS)
        try:
            t0 = time.monotonic()
            client.upload(m)
            upload_s = time.monotonic() - t0
            back = client.download(home_item=True)
        finally:
            summary = stop_process(vehicle)
    assert back == m  # every field of every item, at wire precision
    assert "uploads=1 items=100" in summary  # the vehicle stored exactly one complete mission
    assert relay.stats["dropped"] > 20 and relay.stats["reordered"] > 5, relay.stats
    assert upload_s < 20.0


def test_uploads_with_the_spec_timeouts_survive_20_and_40_percent_loss_to_an_arduplane_peer():
    """The issue's lossy-link target on a seeded relay: 100 items through 20 % and 40 % loss
    each way (and 10 % reordering), the client at the spec's timeouts and ssm serve at
    ArduPilot's own timing (a request every 1 s, cancel after 8 s without an item), each
    upload within 60 s. benchmarks/bench_lossy_upload.py measures the success rates."""
    from mission_testkit import start_serve

    from mission.firmware import ardupilot_readback

    for drop, seed in ((0.2, 3), (0.4, 4)):
        m = hundred_item_mission(seed=seed)
        with (
            MissionClient(f"udpin:{LOCALHOST}:0", timeouts=Timeouts(heartbeat_s=20.0)) as client,
            LossyRelay(client.link.local_address[1], drop=drop, reorder=0.1, seed=seed) as relay,
        ):
            serve = start_serve(f"udpout:{LOCALHOST}:{relay.vehicle_port}", "--rate", "10",
                                duration=240.0)
            try:
                client.connect()
                t0 = time.monotonic()
                client.upload(m)
                took = time.monotonic() - t0
                back = None
                if drop < 0.3:  # (a download at 40 % takes as long again)
                    client.timeouts = Timeouts(heartbeat_s=20.0, retries=50)
                    back = client.download(home_item=True)
            finally:
                summary = stop_process(serve)
        assert took < 60.0, (drop, took)
        assert "uploads=1" in summary  # one complete mission stored, no partial one
        if back is not None:
            got = [it.with_seq(it.seq, 0) for it in back.items[1:]]
            assert got == list(ardupilot_readback([it.with_seq(it.seq, 0) for it in m.items],
                                                  None)[1:])  # fmt: skip
        assert relay.stats["dropped"] > drop * 300, relay.stats
