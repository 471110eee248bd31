"""Vehicle side of the MAVLink mission protocol: a small responder that stores a mission, a
fence and rally points (MAV_MISSION_TYPE_MISSION, _FENCE, _RALLY), each with its own
upload in progress, as ArduPilot keeps one protocol per type.

It answers a ground station the way https://mavlink.io/en/services/mission.html asks a
drone to: it pulls uploads item by item (MISSION_REQUEST_INT, or the deprecated
MISSION_REQUEST with ``legacy_requests`` as ArduPlane does) with its own item timeout and
retries, drops and re-requests out-of-sequence items, keeps the old mission until a new one
is complete (uploads are atomic), serves downloads, MISSION_CLEAR_ALL and
MISSION_SET_CURRENT, sends HEARTBEAT at 1 Hz and MISSION_CURRENT at 1 Hz.

With ``firmware`` (:class:`mission.firmware.Firmware`) it follows that autopilot's rules:
an item the firmware refuses aborts the upload with the firmware's MAV_MISSION_RESULT, and
ArduPilot's downloads give back the items as ArduPilot stores them (NaN params as 0, whole
metres of acceptance radius, ...); the HEARTBEAT names the autopilot.

It can also play a difficult vehicle: ``max_items`` (MAV_MISSION_NO_SPACE for larger
uploads), ``reject_commands`` (a MAV_MISSION_RESULT for items with those MAV_CMDs), and
``home`` (ArduPilot's habit of reporting its own home as item 0 on download).

Run it as a process: ``python -m mission.vehicle_side --connect udpout:127.0.0.1:14550``;
it prints ``ready HOST PORT`` once listening and stops by itself after ``--duration``.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from mission.firmware import (
    ACCEPTED,
    FENCE,
    MISSION,
    RALLY,
    Firmware,
    ardupilot_home_item,
    item_result,
    stored,
)
from mission.items import GLOBAL_FRAMES, MAX_ITEMS, POSITIONAL_COMMANDS, MissionItem
from mission.link import MavLink

TYPES = (MISSION, FENCE, RALLY)


@dataclass
class _Upload:
    partner: tuple[int, int]
    count: int
    mission_type: int = MISSION
    items: list[MissionItem] = field(default_factory=list)
    deadline: float = 0.0
    retries_left: int = 0


class MissionVehicle:
    """A vehicle that stores a mission; drive it with :meth:`run` or :meth:`poll`."""

    def __init__(
        self,
        connection: str | MavLink,
        *,
        system_id: int = 1,
        component_id: int = mavlink2.MAV_COMP_ID_AUTOPILOT1,
        item_timeout_s: float = 0.25,
        retries: int = 5,
        max_items: int = MAX_ITEMS,
        reject_commands: Mapping[int, int] | None = None,
        legacy_requests: bool = False,
        home: tuple[float, float, float] | None = None,
        firmware: Firmware | None = None,
        heartbeat: bool = True,
        on_stored: Callable[[tuple[MissionItem, ...]], None] | None = None,
        on_set_current: Callable[[int], None] | None = None,
    ) -> None:
        # A MavLink passed in is shared with its owner (``mission.serve``), which then sends
        # the HEARTBEAT itself (``heartbeat=False``) and hears of new missions and of
        # MISSION_SET_CURRENT through the callbacks.
        self.link = (
            connection
            if isinstance(connection, MavLink)
            else MavLink(connection, system_id, component_id)
        )
        self.heartbeat = heartbeat
        self.on_stored = on_stored
        self.on_set_current = on_set_current
        self.item_timeout_s = float(item_timeout_s)
        self.retries = int(retries)
        self.max_items = int(max_items)
        self.reject_commands = dict(reject_commands or {})
        self.legacy_requests = legacy_requests
        self.home = home
        self.firmware = firmware
        # what is stored, per MAV_MISSION_TYPE: the mission, the fence, the rally points
        self.stored: dict[int, tuple[MissionItem, ...]] = dict.fromkeys(TYPES, ())
        self.current = 0
        self.uploads_completed = 0
        # the upload in progress per mission type (ArduPilot keeps one protocol per type)
        self._ups: dict[int, _Upload] = {}
        # (partner, count, time) of the last completed upload: a repeated last item means
        # the ground station missed our MISSION_ACK, so we send it again.
        # (partner, mission type, count, time) of the last completed upload
        self._finished: tuple[tuple[int, int], int, int, float] | None = None
        self._next_heartbeat = 0.0
        self._peers: set[tuple[int, int]] = set()

    # --- driving ---------------------------------------------------------------------------

    def run(self, duration: float | None = None) -> None:
        """Serve until ``duration`` seconds have passed (forever if None)."""
        end = math.inf if duration is None else time.monotonic() + duration
        while time.monotonic() < end:
            self.poll(min(0.05, max(0.0, end - time.monotonic())))

    def poll(self, timeout: float) -> None:
        """Handle at most one message (waiting up to ``timeout`` s, less if a timer is due
        sooner) and due timers."""
        self.timers()
        due = min([self._next_heartbeat, *(u.deadline for u in self._ups.values())])
        msg = self.link.recv(max(0.0, min(timeout, due - time.monotonic())))
        if msg is not None:
            self.handle(msg)
        self.timers()

    def next_due(self) -> float:
        """``time.monotonic()`` at which :meth:`timers` has something to do next."""
        due = self._next_heartbeat if self.heartbeat else math.inf
        return min([due, *(u.deadline for u in self._ups.values())])

    def close(self) -> None:
        self.link.close()

    @property
    def mission(self) -> tuple[MissionItem, ...]:
        return self.stored[MISSION]

    @mission.setter
    def mission(self, items: tuple[MissionItem, ...]) -> None:
        self.stored[MISSION] = tuple(items)

    # --- helpers ---------------------------------------------------------------------------

    @property
    def _m(self):
        return self.link.mav

    def _ack(self, partner: tuple[int, int], result: int, mission_type: int = MISSION) -> None:
        self.link.send(self._m.mission_ack_encode(partner[0], partner[1], result, mission_type))

    def _request(self, up: _Upload, seq: int) -> None:
        enc = (
            self._m.mission_request_encode
            if self.legacy_requests
            else self._m.mission_request_int_encode
        )
        self.link.send(enc(up.partner[0], up.partner[1], seq, up.mission_type))
        up.deadline = time.monotonic() + self.item_timeout_s

    def broadcast_current(self) -> None:
        """Send MISSION_CURRENT (the current item and the mission's length)."""
        self._broadcast_current()

    def _broadcast_current(self) -> None:
        self.link.send(self._m.mission_current_encode(self.current, len(self.mission)))

    def timers(self) -> None:
        """Send what is due: HEARTBEAT and MISSION_CURRENT (1 Hz), item re-requests."""
        now = time.monotonic()
        if self.heartbeat and now >= self._next_heartbeat:
            self._next_heartbeat = now + 1.0
            self.link.send(
                self._m.heartbeat_encode(
                    mavlink2.MAV_TYPE_FIXED_WING,
                    autopilot_of(self.firmware),
                    0,
                    0,
                    mavlink2.MAV_STATE_STANDBY,
                )
            )
            if self.mission:
                self._broadcast_current()
        for mt, up in list(self._ups.items()):
            if now < up.deadline:
                continue
            if up.retries_left <= 0:
                # The spec's idle state after retries run out; the old mission stays.
                self._ack(up.partner, mavlink2.MAV_MISSION_OPERATION_CANCELLED, mt)
                del self._ups[mt]
            else:
                up.retries_left -= 1
                self._request(up, len(up.items))

    def _addressed(self, msg) -> bool:
        ts = getattr(msg, "target_system", None)
        tc = getattr(msg, "target_component", None)
        if ts is None:
            return True
        return ts in (0, self._m.srcSystem) and tc in (0, self._m.srcComponent)

    # --- message handling ---------------------------------------------------------------------

    def handle(self, msg) -> None:
        """Act on one received message (anything not of the mission protocol is ignored)."""
        partner = (msg.get_srcSystem(), msg.get_srcComponent())
        if partner not in self._peers:
            # Greet a new ground station at once rather than at the next 1 Hz beat (behind
            # udpin or tcpin our earlier heartbeats had nowhere to go).
            self._peers.add(partner)
            self._next_heartbeat = 0.0
            self.timers()
        mt = getattr(msg, "mission_type", MISSION)
        if not self._addressed(msg) or mt not in TYPES:
            return
        kind = msg.get_type()
        if kind == "MISSION_COUNT":
            self._on_count(partner, msg.count, mt)
        elif kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            self._on_item(partner, msg, mt)
        elif kind == "MISSION_REQUEST_LIST":
            self.link.send(
                self._m.mission_count_encode(partner[0], partner[1], len(self.stored[mt]), mt)
            )
        elif kind in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            self._on_download_request(partner, msg.seq, mt)
        elif kind == "MISSION_CLEAR_ALL":
            self._ups.pop(mt, None)
            self.stored[mt] = ()
            if mt == MISSION:
                self.current = 0
            self._ack(partner, mavlink2.MAV_MISSION_ACCEPTED, mt)
            if self.on_stored is not None and mt == MISSION:
                self.on_stored(self.mission)
        elif kind == "MISSION_SET_CURRENT":
            if msg.seq < len(self.mission):
                self.current = msg.seq
                self._broadcast_current()
                if self.on_set_current is not None:
                    self.on_set_current(msg.seq)
            else:
                text = f"Mission seq {msg.seq} invalid (have {len(self.mission)})".encode()
                self.link.send(self._m.statustext_encode(mavlink2.MAV_SEVERITY_ERROR, text))

    def _on_count(self, partner: tuple[int, int], count: int, mt: int = MISSION) -> None:
        up = self._ups.get(mt)
        if up is not None and up.partner == partner and up.count == count and not up.items:
            self._request(up, 0)  # a repeated MISSION_COUNT: our first request was lost
            return
        self._ups.pop(mt, None)  # a new count restarts this type's upload
        if count > self.max_items:
            self._ack(partner, mavlink2.MAV_MISSION_NO_SPACE, mt)
            return
        if count == 0:  # the spec: an empty upload clears the mission
            self._store(partner, [], mt)
            return
        self._ups[mt] = up = _Upload(partner, count, mt, retries_left=self.retries)
        self._finished = None
        self._request(up, 0)

    def _on_item(self, partner: tuple[int, int], msg, mt: int = MISSION) -> None:
        up = self._ups.get(mt)
        if up is None or up.partner != partner:
            fin = self._finished
            if (
                fin is not None
                and fin[:2] == (partner, mt)
                and msg.seq == fin[2] - 1
                and time.monotonic() - fin[3] < 10
            ):
                self._ack(partner, mavlink2.MAV_MISSION_ACCEPTED, mt)
            return
        expected = len(up.items)
        if msg.seq != expected:
            if self.firmware is Firmware.ARDUPILOT:
                # MissionItemProtocol::handle_mission_item: any other seq is acked with
                # INVALID_SEQUENCE; the expected one is re-requested on the 1 s timer
                self._ack(partner, mavlink2.MAV_MISSION_INVALID_SEQUENCE, up.mission_type)
            else:
                self._request(up, expected)  # out of sequence: dropped, expected one re-requested
            return
        try:
            item = MissionItem.from_message(msg)
        except ValueError:
            self._fail(up, mavlink2.MAV_MISSION_INVALID)
            return
        if item.command in self.reject_commands:
            self._fail(up, self.reject_commands[item.command])
            return
        if self.firmware is not None:
            result = item_result(item, self.firmware, up.mission_type)
            if result != ACCEPTED:
                self._fail(up, result)
                return
            if self.firmware is Firmware.ARDUPILOT:
                item = stored(item, up.mission_type)
        elif item.command in POSITIONAL_COMMANDS and item.frame not in GLOBAL_FRAMES:
            self._fail(up, mavlink2.MAV_MISSION_UNSUPPORTED_FRAME)
            return
        up.items.append(item)
        up.retries_left = self.retries
        if len(up.items) == up.count:
            del self._ups[mt]
            self._store(partner, up.items, mt)
        else:
            self._request(up, len(up.items))

    def _fail(self, up: _Upload, result: int) -> None:
        del self._ups[up.mission_type]  # the stored mission is left as it was
        self._ack(up.partner, result, up.mission_type)

    def _store(self, partner: tuple[int, int], items: list[MissionItem], mt: int = MISSION
               ) -> None:
        self.stored[mt] = tuple(items)
        self._finished = (partner, mt, len(items), time.monotonic())
        self._ack(partner, mavlink2.MAV_MISSION_ACCEPTED, mt)
        if mt != MISSION:
            return
        self.current = 0
        self.uploads_completed += 1
        if self.on_stored is not None:
            self.on_stored(self.mission)
        if self.mission:
            self._broadcast_current()

    def _on_download_request(self, partner: tuple[int, int], seq: int, mt: int = MISSION
                             ) -> None:
        items = self.stored[mt]
        if seq >= len(items):
            self._ack(partner, mavlink2.MAV_MISSION_INVALID_SEQUENCE, mt)
            return
        it = items[seq]
        if seq == 0 and self.home is not None and mt == MISSION:
            # ArduPilot reports its own home as item 0 (MAV_FRAME_GLOBAL, altitude AMSL).
            it = ardupilot_home_item(self.home)
        self.link.send(
            it.encode_int(self._m, partner[0], partner[1], seq,
                          1 if seq == self.current and mt == MISSION else 0, mt)
        )


def autopilot_of(firmware: Firmware | None) -> int:
    """The HEARTBEAT ``autopilot`` of a vehicle playing ``firmware`` (GENERIC for none)."""
    if firmware is Firmware.ARDUPILOT:
        return mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
    if firmware is Firmware.PX4:
        return mavlink2.MAV_AUTOPILOT_PX4
    return mavlink2.MAV_AUTOPILOT_GENERIC


def _reject_arg(text: str) -> tuple[int, int]:
    cmd, _, result = text.partition(":")
    code = mavlink2.MAV_MISSION_UNSUPPORTED
    if result:
        names = {e.name: k for k, e in mavlink2.enums["MAV_MISSION_RESULT"].items()}
        code = names[result] if result in names else int(result)
    return int(cmd), code


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m mission.vehicle_side", description=__doc__.splitlines()[0]
    )
    ap.add_argument(
        "--connect", required=True, help="MAVLink connection string, e.g. udpout:127.0.0.1:14550"
    )
    ap.add_argument("--system", type=int, default=1)
    ap.add_argument("--component", type=int, default=mavlink2.MAV_COMP_ID_AUTOPILOT1)
    ap.add_argument(
        "--item-timeout", type=float, default=0.25, help="seconds to wait for each item"
    )
    ap.add_argument("--retries", type=int, default=5)
    ap.add_argument("--max-items", type=int, default=MAX_ITEMS)
    ap.add_argument(
        "--reject-command",
        action="append",
        default=[],
        type=_reject_arg,
        metavar="CMD[:RESULT]",
        help="answer items with this MAV_CMD with RESULT (name or number)",
    )
    ap.add_argument(
        "--legacy-requests", action="store_true", help="request items with MISSION_REQUEST"
    )
    ap.add_argument(
        "--home", help="LAT,LON,ALT_AMSL reported as item 0 on download (ArduPilot style)"
    )
    ap.add_argument(
        "--firmware",
        choices=[f.value for f in Firmware],
        help="follow this autopilot's mission rules (mission.firmware)",
    )
    ap.add_argument("--duration", type=float, default=120.0, help="stop after this many seconds")
    args = ap.parse_args(argv)
    home = tuple(float(v) for v in args.home.split(",")) if args.home else None
    vehicle = MissionVehicle(
        args.connect,
        system_id=args.system,
        component_id=args.component,
        item_timeout_s=args.item_timeout,
        retries=args.retries,
        max_items=args.max_items,
        reject_commands=dict(args.reject_command),
        legacy_requests=args.legacy_requests,
        home=home,
        firmware=Firmware(args.firmware) if args.firmware else None,
    )
    # A SIGTERM (how tests and supervisors stop us) ends the loop like Ctrl-C does.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    host, port = vehicle.link.local_address
    print(f"ready {host} {port}", flush=True)
    try:
        vehicle.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        vehicle.close()
    print(f"done uploads={vehicle.uploads_completed} items={len(vehicle.mission)}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
