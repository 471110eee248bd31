"""A MAVLink 2 link over UDP or TCP, opened from a pymavlink-style connection string.

Connection strings (the forms of ``pymavlink.mavutil.mavlink_connection``):

============================  =================================================================
``udpin:HOST:PORT``           listen on HOST:PORT; reply to whoever sent the last datagram
                              (what a GCS does for a SITL that sends to it). PORT 0 picks a
                              free port, see :attr:`MavLink.local_address`.
``udp:HOST:PORT``             the same as ``udpin`` (pymavlink's alias)
``udpout:HOST:PORT``          send to HOST:PORT, receive its replies on our ephemeral port
``tcp:HOST:PORT``             connect to a TCP server (ArduPilot SITL serves tcp:127.0.0.1:5760)
``tcpin:HOST:PORT``           accept one TCP client on HOST:PORT
============================  =================================================================

Why not ``mavutil.mavlink_connection`` itself: it picks MAVLink 1 or 2 from the process
environment and switches it globally on the first byte it sees. This link always speaks
MAVLink 2 (needed for the ``mission_type`` extension fields) through its own
``pymavlink.dialects.v20.ardupilotmega.MAVLink`` codec (a superset of common.xml, so
ArduPilot's own messages parse too), with no global state, and its receive has a timeout.
"""

from __future__ import annotations

import collections
import contextlib
import re
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

FORMS = (
    "udpin:HOST:PORT, udp:HOST:PORT (= udpin), udpout:HOST:PORT, tcp:HOST:PORT or tcpin:HOST:PORT"
)
_RE = re.compile(r"^(udpin|udp|udpout|tcp|tcpin):([A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(\d{1,5})$")


@dataclass(frozen=True)
class Endpoint:
    """A parsed connection string."""

    kind: str  # "udpin", "udpout", "tcp" or "tcpin"
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_connection(text: str) -> Endpoint:
    """Parse a connection string (module docstring); a malformed one is a one-line ValueError."""
    m = _RE.match(text.strip()) if isinstance(text, str) else None
    if m is None:
        raise ValueError(f"bad MAVLink connection string {text!r}; expected {FORMS}")
    kind, host, port_s = m.groups()
    kind = "udpin" if kind == "udp" else kind
    port = int(port_s)
    listening = kind in ("udpin", "tcpin")
    if not (0 if listening else 1) <= port <= 65535:
        allowed = "0..65535 (0: any free port)" if listening else "1..65535"
        raise ValueError(
            f"bad port {port} in MAVLink connection string {text!r}; allowed {allowed}"
        )
    return Endpoint(kind, host.strip("[]"), port)


class MavLink:
    """One MAVLink 2 endpoint: ``send`` messages, ``recv`` them with a timeout.

    ``source_system``/``source_component`` are our own MAVLink ids (defaults: a GCS,
    255/MAV_COMP_ID_MISSIONPLANNER).
    """

    def __init__(
        self, connection: str, source_system: int = 255, source_component: int = 190
    ) -> None:
        self.endpoint = parse_connection(connection)
        self.mav = mavlink2.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        # Unknown or corrupt packets come back as BAD_DATA instead of raising mid-stream.
        self.mav.robust_parsing = True
        self._queue: collections.deque = collections.deque()
        # Called with every good message as it arrives, before any consumer sees it: lets a
        # telemetry reader keep up while e.g. the mission client waits for its own replies.
        self.bad_messages = 0
        self.listeners: list[Callable[[mavlink2.MAVLink_message], None]] = []
        self._peer: tuple | None = None
        self._listener: socket.socket | None = None
        self._sock: socket.socket | None = None
        ep = self.endpoint
        family = socket.AF_INET6 if ":" in ep.host else socket.AF_INET
        try:
            if ep.kind == "udpin":
                self._sock = socket.socket(family, socket.SOCK_DGRAM)
                self._sock.bind((ep.host, ep.port))
            elif ep.kind == "udpout":
                self._sock = socket.socket(family, socket.SOCK_DGRAM)
                # connect() binds us to the interface that reaches the peer (loopback for a
                # local SITL) rather than to every interface.
                self._sock.connect((ep.host, ep.port))
                self._peer = (ep.host, ep.port)
            elif ep.kind == "tcp":
                self._sock = socket.create_connection((ep.host, ep.port), timeout=5.0)
                self._sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            else:  # tcpin
                self._listener = socket.socket(family, socket.SOCK_STREAM)
                self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                self._listener.bind((ep.host, ep.port))
                self._listener.listen(1)
        except OSError as e:
            self.close()
            raise ConnectionError(
                f"cannot open MAVLink connection {connection!r}: {e.strerror or e}"
            ) from None
        for s in (self._sock, self._listener):
            if s is not None:
                s.setblocking(False)

    # --- file-like sink the pymavlink codec writes packed messages to ----------------------

    def write(self, buf: bytes) -> None:
        s = self._sock
        if s is None:
            return  # tcpin before a client connected: nobody to send to
        try:
            if self.endpoint.kind == "udpin":
                if self._peer is not None:  # nobody has talked to us yet: nowhere to send
                    s.sendto(buf, self._peer)
            elif self.endpoint.kind == "udpout":
                s.send(buf)
            else:
                s.sendall(buf)
        except (ConnectionRefusedError, BlockingIOError):
            # UDP: the peer's port is closed for now (ICMP unreachable) or the buffer is
            # full; MAVLink's timeouts and retries cover a lost datagram.
            pass
        except (BrokenPipeError, ConnectionResetError):
            # TCP: the peer closed before we read its EOF (a client that disconnects while
            # our streams go out); a server waits for the next client, a client is told.
            self._drop_tcp_peer()

    # --- public API -------------------------------------------------------------------------

    @property
    def local_address(self) -> tuple[str, int]:
        """(host, port) we are bound to (useful after ``udpin:...:0``)."""
        s = self._listener or self._sock
        if s is None:
            raise ConnectionError("MAVLink connection is closed")
        return s.getsockname()[:2]

    def send(self, msg: mavlink2.MAVLink_message) -> None:
        """Pack ``msg`` with our ids and send it."""
        self.mav.send(msg)

    def recv(self, timeout: float) -> mavlink2.MAVLink_message | None:
        """The next good message, waiting at most ``timeout`` seconds; None on timeout."""
        deadline = time.monotonic() + max(0.0, timeout)
        while True:
            while self._queue:
                msg = self._queue.popleft()
                if msg.get_type() != "BAD_DATA":
                    return msg
            # at least one (non-blocking) look at the socket, even with timeout 0
            self._read(max(0.0, deadline - time.monotonic()))
            if not self._queue and time.monotonic() >= deadline:
                return None

    def close(self) -> None:
        for s in (self._sock, self._listener):
            if s is not None:
                with contextlib.suppress(OSError):
                    s.close()
        self._sock = None
        self._listener = None

    def __enter__(self) -> MavLink:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --- internals ------------------------------------------------------------------------

    def _read(self, timeout: float) -> None:
        waiting = [s for s in (self._sock, self._listener) if s is not None]
        if not waiting:
            time.sleep(timeout)
            return
        ready, _, _ = select.select(waiting, [], [], timeout)
        for s in ready:
            if s is self._listener:
                self._accept()
                continue
            try:
                if self.endpoint.kind in ("udpin", "udpout"):
                    data, addr = s.recvfrom(65535)
                    if self.endpoint.kind == "udpin":
                        self._peer = addr
                else:
                    data = s.recv(65535)
                    if not data:  # the TCP peer closed
                        self._drop_tcp_peer()
                        continue
            except (BlockingIOError, ConnectionRefusedError, InterruptedError):
                continue
            except ConnectionResetError:
                if self.endpoint.kind in ("tcp", "tcpin"):
                    self._drop_tcp_peer()
                continue
            try:
                msgs = self.mav.parse_buffer(data)
            except Exception:  # a codec bug on hostile bytes must not kill us
                # robust_parsing turns bad bytes into BAD_DATA; this catches what slips past
                # it (pymavlink raises e.g. struct.error on some truncated payloads).
                self.bad_messages += 1
                self._reset_parser()
                msgs = None
            if self.endpoint.kind in ("udpin", "udpout"):
                # A datagram holds whole packets: a truncated one at its end must not swallow
                # the start of the next datagram.
                self._reset_parser()
            if msgs:
                for msg in msgs:
                    if msg.get_type() == "BAD_DATA":
                        self.bad_messages += 1
                        continue
                    for listener in self.listeners:
                        listener(msg)
                    self._queue.append(msg)

    def _reset_parser(self) -> None:
        mav = self.mav
        if mav.buf_len():
            mav.buf = bytearray()
            mav.buf_index = 0
            mav.expected_length = mavlink2.HEADER_LEN_V1 + 2

    def _accept(self) -> None:
        assert self._listener is not None
        try:
            conn, _ = self._listener.accept()
        except BlockingIOError:
            return
        if self._sock is not None:
            self._sock.close()
        conn.setblocking(False)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self._sock = conn

    def _drop_tcp_peer(self) -> None:
        if self._sock is not None:
            self._sock.close()
        self._sock = None
        if self.endpoint.kind == "tcp":
            raise ConnectionError(
                f"MAVLink TCP peer {self.endpoint.host}:{self.endpoint.port} closed the connection"
            )
