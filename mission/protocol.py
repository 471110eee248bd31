"""Ground side of the MAVLink mission protocol: upload, download, clear, set current.

Implements https://mavlink.io/en/services/mission.html for flight-plan missions
(MAV_MISSION_TYPE_MISSION):

* **Upload**: MISSION_COUNT -> the vehicle pulls each item with MISSION_REQUEST_INT (or
  the deprecated MISSION_REQUEST, which ArduPlane SITL still sends; both are answered with
  MISSION_ITEM_INT, as the spec says) -> MISSION_ACK. On our timeout we re-send our last
  message: MISSION_COUNT, or the item last sent (to ArduPilot after an item's timeout, and
  its INVALID_SEQUENCE answer to an item it has makes us send the next one; to others
  after the request timeout, since MAVSDK's MissionRawServer stores a re-sent middle item
  twice). A transfer that times out or that the vehicle cancels is started again, within
  ``Timeouts.attempts`` and ``Timeouts.budget_s``.
* **Download**: MISSION_REQUEST_LIST -> MISSION_COUNT -> MISSION_REQUEST_INT per item ->
  MISSION_ITEM_INT, closed by our MISSION_ACK; out-of-sequence items are dropped and the
  expected one re-requested.
* **Clear**: MISSION_CLEAR_ALL -> MISSION_ACK.
* **Set current**: MISSION_SET_CURRENT -> the vehicle broadcasts MISSION_CURRENT (or a
  STATUSTEXT error).

Timeouts and retries follow the spec's "Timeouts and Retries" section: 1500 ms by default
(waiting for a request, a count or an ack), 250 ms when waiting for a mission item, 5
retries of a message, i.e. an upload gives up after (5 + 1) x 1.5 s without progress; any
progress resets it. An error MISSION_ACK ends the operation with :class:`MissionRejected`
naming the MAV_MISSION_RESULT; only MAV_MISSION_INVALID_SEQUENCE is not an error
("out-of-sequence messages ... are recoverable"; ArduPilot answers a repeated item with
it). An upload is reported done only after MAV_MISSION_ACCEPTED *and* after every item was
sent; anything else raises.

The vehicle is found by its HEARTBEAT (an autopilot, i.e. ``autopilot`` !=
MAV_AUTOPILOT_INVALID); its source system/component become the target of every message.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from mission.firmware import FENCE, MISSION, RALLY, Firmware, first_refusal
from mission.items import (
    AMSL_FRAMES,
    GLOBAL_FRAMES,
    MAX_ITEMS,
    POSITIONAL_COMMANDS,
    Mission,
    MissionItem,
)
from mission.link import MavLink

T = TypeVar("T")

MISSION_TYPES = {"mission": MISSION, "fence": FENCE, "rally": RALLY}
ACCEPTED = mavlink2.MAV_MISSION_ACCEPTED
INVALID_SEQUENCE = mavlink2.MAV_MISSION_INVALID_SEQUENCE
CANCELLED = mavlink2.MAV_MISSION_OPERATION_CANCELLED

# Sanity bounds on altitudes (m) that catch unit mistakes (mm, cm, feet-as-metres twice)
# before anything is sent; far outside any small-UAV envelope, well inside float32.
AMSL_ALTITUDE_RANGE = (-500.0, 12000.0)
RELATIVE_ALTITUDE_RANGE = (-1000.0, 12000.0)


def result_name(code: int) -> str:
    """The MAV_MISSION_RESULT enum name of ``code`` (``MAV_MISSION_RESULT_<n>`` if unknown)."""
    entry = mavlink2.enums["MAV_MISSION_RESULT"].get(int(code))
    if entry is None or entry.name.endswith("_ENUM_END"):
        return f"MAV_MISSION_RESULT_{int(code)}"
    return entry.name


class MissionError(RuntimeError):
    """A mission operation failed; the message says what and where."""


class MissionTimeout(MissionError, TimeoutError):
    """The vehicle stopped answering (after the retries the spec allows)."""


class MissionProtocolError(MissionError):
    """The vehicle answered something the protocol does not allow."""


class MissionRejected(MissionError):
    """The vehicle ended the operation with an error MISSION_ACK (``result``, ``name``)."""

    def __init__(self, operation: str, result: int, detail: str = "") -> None:
        self.result = int(result)
        self.name = result_name(result)
        super().__init__(f"vehicle rejected the {operation}: {self.name}{detail}")


@dataclass(frozen=True)
class Timeouts:
    """Per-message timeouts (s) and retries; defaults are the mission protocol spec's.

    ``heartbeat_s`` bounds the wait for the vehicle's first HEARTBEAT in
    :meth:`MissionClient.connect`. Beyond the spec, a whole upload that timed out or that
    the vehicle cancelled (its own retries ran out on a lossy link) is started again, up to
    ``attempts`` times with a backoff doubling from ``backoff_s``; no new transfer starts
    later than ``budget_s`` wall seconds after the first MISSION_COUNT (the one under way
    may go on to its own no-progress bound).
    """

    default_s: float = 1.5
    item_s: float = 0.25
    retries: int = 5
    heartbeat_s: float = 5.0
    attempts: int = 5
    backoff_s: float = 0.25
    budget_s: float = 60.0

    def __post_init__(self) -> None:
        for name in ("default_s", "item_s", "heartbeat_s", "backoff_s", "budget_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(f"timeout {name} must be a positive number of seconds; got {v!r}")
        if not (isinstance(self.retries, int) and 0 <= self.retries <= 100):
            raise ValueError(f"retries must be an integer in [0, 100]; got {self.retries!r}")
        if not (isinstance(self.attempts, int) and 1 <= self.attempts <= 100):
            raise ValueError(f"attempts must be an integer in [1, 100]; got {self.attempts!r}")


@dataclass(frozen=True)
class VehicleId:
    """Who answered: the HEARTBEAT's source ids and its MAV_AUTOPILOT / MAV_TYPE."""

    system: int
    component: int
    autopilot: int
    mav_type: int


def validate_for_upload(mission: Mission, max_items: int = MAX_ITEMS) -> None:
    """Check a mission before any of it is sent; a one-line ValueError names the problem.

    Structural checks (contiguous seq, field ranges, lat/lon ranges) are done when a
    :class:`~mission.items.Mission` is built; here: the item count, global frames for
    positional commands (ArduPilot and PX4 accept only global frames in missions), and
    altitude sanity bounds per frame.
    """
    if not isinstance(mission, Mission):
        raise ValueError(f"upload needs a mission.items.Mission; got {type(mission).__name__}")
    limit = min(int(max_items), MAX_ITEMS)
    if len(mission) > limit:
        raise ValueError(f"mission has {len(mission)} items; at most {limit} can be uploaded")
    for it in mission.items:
        if it.command in POSITIONAL_COMMANDS and it.frame not in GLOBAL_FRAMES:
            raise ValueError(
                f"mission item {it.seq} (MAV_CMD {it.command}) needs a global frame "
                f"(5 MAV_FRAME_GLOBAL_INT or 6 MAV_FRAME_GLOBAL_RELATIVE_ALT_INT); got frame {it.frame}"
            )
        if it.frame in GLOBAL_FRAMES:
            lo, hi = AMSL_ALTITUDE_RANGE if it.frame in AMSL_FRAMES else RELATIVE_ALTITUDE_RANGE
            if not lo <= it.z <= hi:
                raise ValueError(
                    f"mission item {it.seq} altitude z={it.z:g} m is outside [{lo:g}, {hi:g}] "
                    f"for frame {it.frame}; wrong unit or frame?"
                )


def _check_type(mission_type: int) -> int:
    if mission_type not in MISSION_TYPES.values():
        raise ValueError(f"mission_type = {mission_type!r} is not allowed; allowed: "
                         f"{MISSION} (mission), {FENCE} (fence), {RALLY} (rally)")
    return int(mission_type)


def check_firmware_rules(mission: Mission, firmware: Firmware, mission_type: int = MISSION
                         ) -> None:
    """Raise a one-line ValueError if ``firmware`` would refuse an item of ``mission``."""
    refused = first_refusal(mission.items, firmware, mission_type)
    if refused is not None:
        seq, result = refused
        it = mission.items[seq]
        raise ValueError(
            f"mission item {seq} (MAV_CMD {it.command}, frame {it.frame}, params "
            f"{it.param1:g}, {it.param2:g}, {it.param3:g}, {it.param4:g}) would be refused by "
            f"{firmware.value} with {result_name(result)}; nothing was sent"
        )


class MissionClient:
    """Mission protocol client over one MAVLink connection string (see :mod:`mission.link`).

    Use as a context manager; :meth:`connect` (called by the operations if needed) waits for
    the vehicle's HEARTBEAT. ``target_system``/``target_component`` restrict which vehicle
    is accepted (default: the first autopilot heard).
    """

    HEARTBEAT_PERIOD_S = 1.0

    def __init__(
        self,
        connection: str,
        *,
        timeouts: Timeouts | None = None,
        source_system: int = 255,
        source_component: int = mavlink2.MAV_COMP_ID_MISSIONPLANNER,
        target_system: int | None = None,
        target_component: int | None = None,
    ) -> None:
        self.timeouts = timeouts or Timeouts()
        self.link = MavLink(connection, source_system, source_component)
        self.connection = connection
        self._want_system = target_system
        self._want_component = target_component
        self.vehicle: VehicleId | None = None
        self._last_heartbeat = -math.inf
        self.upload_attempts = 0  # how many transfers the last successful upload took
        self._type = MISSION  # the MAV_MISSION_TYPE of the operation under way

    # --- lifecycle ------------------------------------------------------------------------

    def close(self) -> None:
        self.link.close()

    def __enter__(self) -> MissionClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def connect(self) -> VehicleId:
        """Wait (at most ``timeouts.heartbeat_s``) for an autopilot HEARTBEAT; sending our
        own GCS heartbeat meanwhile so that a vehicle behind ``udpout``/``tcp`` learns of us."""
        if self.vehicle is not None:
            return self.vehicle
        deadline = time.monotonic() + self.timeouts.heartbeat_s
        while True:
            self._heartbeat_if_due()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                who = "" if self._want_system is None else f" (system {self._want_system})"
                raise MissionTimeout(
                    f"no HEARTBEAT from a vehicle{who} on {self.connection} within "
                    f"{self.timeouts.heartbeat_s:g} s; is the autopilot running and sending to this address?"
                )
            msg = self.link.recv(min(remaining, self.HEARTBEAT_PERIOD_S))
            if msg is None or msg.get_type() != "HEARTBEAT":
                continue
            if msg.autopilot == mavlink2.MAV_AUTOPILOT_INVALID:
                continue  # a GCS, camera or companion, not a vehicle
            sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
            if self._want_system is not None and sysid != self._want_system:
                continue
            if self._want_component is not None and compid != self._want_component:
                continue
            self.vehicle = VehicleId(sysid, compid, msg.autopilot, msg.type)
            return self.vehicle

    # --- operations ---------------------------------------------------------------------------

    def upload(
        self, mission: Mission, max_items: int = MAX_ITEMS, *, firmware_rules: bool = True,
        mission_type: int = MISSION,
    ) -> None:
        """Upload ``mission``; returns once the vehicle sent MAV_MISSION_ACCEPTED after
        requesting every item. Raises ValueError (invalid mission, or an item the vehicle's
        firmware would refuse, :mod:`mission.firmware`; nothing sent), :class:`MissionRejected`,
        :class:`MissionTimeout` or :class:`MissionProtocolError`. ``firmware_rules=False``
        skips the firmware check (for tests of what a vehicle does with a bad item). A
        transfer that times out or that the vehicle cancels is started again (``Timeouts``:
        ``attempts``, ``backoff_s``, ``budget_s``); :attr:`upload_attempts` says how many
        transfers the upload took. ``mission_type``: MISSION (default), FENCE or RALLY."""
        validate_for_upload(mission, max_items)
        mission_type = _check_type(mission_type)
        self.upload_attempts = 0
        v = self.connect()
        if firmware_rules:
            check_firmware_rules(mission, Firmware.of_autopilot(v.autopilot), mission_type)
        self._type = mission_type
        t = self.timeouts
        deadline = time.monotonic() + t.budget_s
        for attempt in range(1, t.attempts + 1):
            try:
                self._upload_once(mission)
                self.upload_attempts = attempt
                return
            except (MissionTimeout, MissionRejected) as e:
                retryable = isinstance(e, MissionTimeout) or e.result == CANCELLED
                wait = t.backoff_s * 2 ** (attempt - 1)
                if not retryable or attempt == t.attempts or time.monotonic() + wait > deadline:
                    if attempt > 1:
                        e.args = (f"{e.args[0]} (upload attempt {attempt} of {t.attempts})",)
                    raise
            # drain what the failed transfer left in flight, then start again
            end = time.monotonic() + wait
            while time.monotonic() < end:
                self._heartbeat_if_due()
                self.link.recv(max(0.0, end - time.monotonic()))

    def _upload_once(self, mission: Mission) -> None:
        """One upload transfer (MISSION_COUNT to MISSION_ACK); raises on failure."""
        v = self.connect()
        m = self.link.mav
        items = mission.items
        n = len(items)
        t = self.timeouts
        sent: set[int] = set()
        pending: int | None = None  # the item we sent last, the one the vehicle is taking
        resent = False  # whether ``pending`` went out again since its request
        # ArduPilot answers an item it has with INVALID_SEQUENCE, so the pending item can go
        # out again as soon as an item's timeout passes; MAVSDK's MissionRawServer stores a
        # re-sent middle item twice, so to others it goes again only after the spec's
        # timeout for a request
        ardupilot = v.autopilot == mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA
        resend_s = t.item_s if ardupilot else t.default_s
        window = (t.retries + 1) * t.default_s  # how long no progress is tolerated
        give_up = time.monotonic() + window
        self.link.send(m.mission_count_encode(v.system, v.component, n, self._type))

        def send_item(seq: int) -> None:
            it = items[seq]
            self.link.send(it.encode_int(m, v.system, v.component, seq, it.current, self._type))

        while True:
            # the spec: the sender of the last message re-sends it on its timeout
            msg = self._wait(self._upload_reply, t.default_s if pending is None else resend_s)
            if msg is None:
                if time.monotonic() >= give_up - 1e-3:
                    raise self._upload_timeout(sent, n)
                if pending is None:
                    self.link.send(m.mission_count_encode(v.system, v.component, n, self._type))
                else:
                    send_item(pending)  # our item, or the vehicle's next request, was lost
                    resent = True
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type == ACCEPTED:
                    if len(sent) == n:
                        return
                    if not sent:
                        continue  # a stale ack of an earlier operation; still waiting for requests
                    raise MissionProtocolError(
                        f"vehicle acknowledged the upload after {len(sent)} of {n} items were sent; "
                        "the mission on the vehicle is incomplete"
                    )
                if msg.type == INVALID_SEQUENCE:
                    # ArduPilot's answer to an item it already has: its request for the next
                    # one was lost, so send that one (it takes any item of the expected seq)
                    if ardupilot and resent and pending is not None and pending + 1 < n:
                        pending, resent = pending + 1, False
                        send_item(pending)
                        sent.add(pending)
                        give_up = time.monotonic() + window
                    continue
                raise MissionRejected(
                    "mission upload", msg.type, f" (after {len(sent)} of {n} items were sent)"
                )
            seq = msg.seq
            if seq >= n:
                continue  # a stale request from an earlier, longer upload
            if seq not in sent or (pending is not None and seq > pending):
                give_up = time.monotonic() + window  # progress
            elif time.monotonic() >= give_up - 1e-3:
                raise MissionTimeout(
                    f"vehicle requested mission item {seq} of {n} for {window:g} s without "
                    "progress; upload abandoned"
                )
            send_item(seq)
            sent.add(seq)
            pending, resent = seq, False

    def download(self, home_item: bool = False, mission_type: int = MISSION) -> Mission:
        """Download the vehicle's mission (or fence, rally points: ``mission_type``).
        ``home_item``: item 0 is home (ArduPilot's missions)."""
        self._type = _check_type(mission_type)
        home_item = home_item and mission_type == MISSION
        v = self.connect()
        m = self.link.mav
        t = self.timeouts
        retries_left = t.retries
        self.link.send(m.mission_request_list_encode(v.system, v.component, self._type))
        while True:
            msg = self._wait(self._count_reply, t.default_s)
            if msg is None:
                if retries_left == 0:
                    raise MissionTimeout(
                        f"no MISSION_COUNT from vehicle {v.system}/{v.component} after "
                        f"{t.retries + 1} MISSION_REQUEST_LIST"
                    )
                retries_left -= 1
                self.link.send(m.mission_request_list_encode(v.system, v.component, self._type))
                continue
            if msg.get_type() == "MISSION_ACK":
                if msg.type in (ACCEPTED, INVALID_SEQUENCE):
                    continue  # stale or recoverable, keep waiting for the count
                raise MissionRejected("mission download", msg.type)
            count = msg.count
            break

        items: list[MissionItem] = []
        for seq in range(count):
            retries_left = t.retries
            self.link.send(m.mission_request_int_encode(v.system, v.component, seq, self._type))
            while True:
                msg = self._wait(lambda x, s=seq: self._item_reply(x, s), t.item_s)
                if msg is None:
                    if retries_left == 0:
                        raise MissionTimeout(
                            f"no MISSION_ITEM_INT {seq} of {count} from vehicle after "
                            f"{t.retries + 1} requests; download abandoned"
                        )
                    retries_left -= 1
                    self.link.send(
                        m.mission_request_int_encode(v.system, v.component, seq, self._type)
                    )
                    continue
                if msg.get_type() == "MISSION_ACK":
                    raise MissionRejected(
                        "mission download", msg.type, f" (at item {seq} of {count})"
                    )
                try:
                    item = MissionItem.from_message(msg)
                except ValueError as e:
                    raise MissionProtocolError(
                        f"vehicle sent an invalid mission item {seq}: {e}"
                    ) from None
                items.append(item)
                break
        self.link.send(m.mission_ack_encode(v.system, v.component, ACCEPTED, self._type))
        return Mission(tuple(items), home_item=home_item and count > 0)

    def clear(self, mission_type: int = MISSION) -> None:
        """Clear the vehicle's mission (or fence, rally points: ``mission_type``;
        MISSION_CLEAR_ALL, acknowledged by MISSION_ACK)."""
        self._type = _check_type(mission_type)
        v = self.connect()
        m = self.link.mav
        t = self.timeouts
        for _ in range(t.retries + 1):
            self.link.send(m.mission_clear_all_encode(v.system, v.component, self._type))
            msg = self._wait(self._ack_reply, t.default_s)
            if msg is None:
                continue
            if msg.type == ACCEPTED:
                return
            raise MissionRejected("mission clear", msg.type)
        raise MissionTimeout(
            f"no MISSION_ACK for MISSION_CLEAR_ALL from vehicle {v.system}/{v.component} "
            f"after {t.retries + 1} tries"
        )

    def set_current(self, seq: int) -> None:
        """Make item ``seq`` current; returns when the vehicle's MISSION_CURRENT shows it."""
        if not (isinstance(seq, int) and 0 <= seq < MAX_ITEMS):
            raise ValueError(f"mission seq must be an integer in [0, {MAX_ITEMS - 1}]; got {seq!r}")
        v = self.connect()
        m = self.link.mav
        t = self.timeouts
        for _ in range(t.retries + 1):
            self.link.send(m.mission_set_current_encode(v.system, v.component, seq))
            msg = self._wait(lambda x: self._current_reply(x, seq), t.default_s)
            if msg is None:
                continue
            if msg.get_type() == "STATUSTEXT":
                raise MissionError(
                    f"vehicle refused MISSION_SET_CURRENT {seq}: {msg.text.strip()!r}"
                )
            return
        raise MissionTimeout(
            f"no MISSION_CURRENT showing item {seq} from vehicle {v.system}/{v.component} "
            f"after {t.retries + 1} MISSION_SET_CURRENT"
        )

    # --- receiving ----------------------------------------------------------------------------

    def _heartbeat_if_due(self) -> None:
        now = time.monotonic()
        if now - self._last_heartbeat >= self.HEARTBEAT_PERIOD_S:
            self._last_heartbeat = now
            self.link.send(
                self.link.mav.heartbeat_encode(
                    mavlink2.MAV_TYPE_GCS,
                    mavlink2.MAV_AUTOPILOT_INVALID,
                    0,
                    0,
                    mavlink2.MAV_STATE_ACTIVE,
                )
            )

    def _for_us(self, msg) -> bool:
        v = self.vehicle
        if v is None or msg.get_srcSystem() != v.system or msg.get_srcComponent() != v.component:
            return False
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.link.mav.srcSystem) and tc in (0, self.link.mav.srcComponent)

    def _wait(self, accept: Callable[[object], T | None], timeout: float) -> T | None:
        """First message from the vehicle, addressed to us, that ``accept`` maps to non-None."""
        deadline = time.monotonic() + timeout
        while True:
            self._heartbeat_if_due()
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return None
            msg = self.link.recv(min(remaining, self.HEARTBEAT_PERIOD_S))
            if msg is None or not self._for_us(msg):
                continue
            out = accept(msg)
            if out is not None:
                return out

    def _mission_type_ok(self, msg) -> bool:
        return getattr(msg, "mission_type", MISSION) == self._type

    def _upload_reply(self, msg):
        kind = msg.get_type()
        if kind in (
            "MISSION_REQUEST_INT",
            "MISSION_REQUEST",
            "MISSION_ACK",
        ) and self._mission_type_ok(msg):
            return msg
        return None

    def _count_reply(self, msg):
        if msg.get_type() in ("MISSION_COUNT", "MISSION_ACK") and self._mission_type_ok(msg):
            return msg
        return None

    def _item_reply(self, msg, seq: int):
        kind = msg.get_type()
        if not self._mission_type_ok(msg):
            return None
        if kind in ("MISSION_ITEM_INT", "MISSION_ITEM"):
            return (
                msg if msg.seq == seq else None
            )  # out of sequence: dropped, re-requested on timeout
        if kind == "MISSION_ACK" and msg.type not in (ACCEPTED, INVALID_SEQUENCE):
            return msg
        return None

    def _ack_reply(self, msg):
        if msg.get_type() == "MISSION_ACK" and self._mission_type_ok(msg):
            return msg
        return None

    @staticmethod
    def _current_reply(msg, seq: int):
        kind = msg.get_type()
        if kind == "MISSION_CURRENT" and msg.seq == seq:
            return msg
        if kind == "STATUSTEXT" and msg.severity <= mavlink2.MAV_SEVERITY_ERROR:
            return msg
        return None

    def _upload_timeout(self, sent: set[int], n: int) -> MissionTimeout:
        v = self.vehicle
        assert v is not None
        tries = self.timeouts.retries + 1
        if not sent:
            return MissionTimeout(
                f"vehicle {v.system}/{v.component} requested no item after MISSION_COUNT "
                f"({n} items) was sent {tries} times"
            )
        if len(sent) == n:
            return MissionTimeout(
                f"no MISSION_ACK after the last of {n} items (sent {tries} times); "
                "the vehicle may or may not have stored the mission: download it to check"
            )
        return MissionTimeout(
            f"vehicle stopped requesting items after {len(sent)} of {n}; upload abandoned"
        )
