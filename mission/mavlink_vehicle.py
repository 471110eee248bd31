"""An autopilot as the vehicle of the SSM loop: :class:`MavlinkVehicle` implements
:class:`ssm.vehicle.Vehicle` over a MAVLink connection (``vehicle =
"mavlink:udpin:127.0.0.1:14550"`` in a scenario; connection strings as in :mod:`mission.link`).

* **Positions.** Every GLOBAL_POSITION_INT from the autopilot (latitude, longitude, ground
  velocity, ``time_boot_ms``) is turned into the arena's local frame with the scenario's
  :class:`~flight.geo.GeoReference`; the course is that of the ground velocity (the
  autopilot's heading when it is nearly still). A link listener keeps them coming while the
  mission client waits for its own replies.
* **Clock.** ``advance(dt)`` returns when the *autopilot's* clock (``time_boot_ms``) has run
  ``dt`` past the previous step, with the position interpolated to that instant: the loop
  runs at whatever speed the autopilot runs, so a SITL's speed-up speeds the loop up. A loop
  slower than the autopilot falls behind it; :attr:`lag_s` says by how much.
* **Plans.** Each ``follow(path)`` is sent as a mission (``mode="mission"``, default):
  DO_CHANGE_SPEED to the plan's speed, then ``path.points[1:]`` as NAV_WAYPOINTs at
  ``height_m`` ending in NAV_LOITER_UNLIM over the last one, uploaded with the mission protocol and made current with MISSION_SET_CURRENT (the
  autopilot goes on with its old plan while the new one uploads), or flown by guided
  re-targeting (``mode="guided"``): MAV_CMD_DO_REPOSITION to a point ``lookahead_m`` ahead
  of the aircraft's projection on the path (a carrot), moved on as the aircraft moves, so
  that it follows the path rather than flying to one vertex at a time; at the path's end
  the carrot stops there and the autopilot orbits it. With ``turn_radius_m`` (the
  aircraft's), a mission first drops the vertices whose legs are too short for its turns
  (:func:`flight.route_check.flyable_route`).
* **Start.** ``reset`` cannot move a real aircraft: it returns where the autopilot *is*,
  which the loop then uses. An aircraft on the ground (``takeoff``, default) is first taken
  off: a mission of NAV_TAKEOFF to ``height_m`` and a loiter ahead, AUTO, arming retried
  until the autopilot's pre-arm checks pass, and the mission clock starts once it is at
  height (all within ``takeoff_timeout_s`` of wall time). The first ``follow`` switches the
  autopilot to AUTO (or GUIDED) and arms it if it is not yet.
* **Failures.** An upload that times out or is cancelled is started again for up to 15 s
  (:data:`LOOP_TIMEOUTS`; the autopilot flies its previous plan meanwhile). A plan the
  autopilot rejects, a lost link or a dead clock end the mission
  through :class:`ssm.vehicle.VehicleFault` at the next ``advance`` (kinds
  ``"mission_upload"``, ``"command_rejected"``, ``"link_lost"``); a mission upload that failed
  is never taken as flown.

Home: ArduPilot keeps its home as mission item 0, PX4 does not; ``home_item=None`` decides from
the HEARTBEAT (true unless the autopilot is PX4). Our own ``ssm serve`` follows ArduPilot.
Custom modes: ArduPlane's numbers (AUTO 10, GUIDED 15), PX4's main/sub modes for PX4.
"""

from __future__ import annotations

import collections
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flight.geo import AltitudeFrame, GeoReference
from flight.route_check import segment_distance
from mission.build import EndAction, MissionOptions, build_mission
from mission.firmware import Firmware
from mission.protocol import MissionClient, MissionError, Timeouts, VehicleId
from ssm.vehicle import VehicleFault, VehicleState, WaypointPath

PREFIX = "mavlink:"
ARDUPLANE_MODES = {"AUTO": 10, "GUIDED": 15, "LOITER": 12, "RTL": 11}
# PX4 custom_mode = main_mode << 16 | sub_mode << 24 (px4_custom_mode.h)
PX4_MODES = {"AUTO": (4 << 16) | (4 << 24), "GUIDED": (4 << 16) | (3 << 24)}
_BASE_CUSTOM = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
_CLOCK_RESOLUTION_S = 5e-4  # time_boot_ms is whole milliseconds
# The loop's uploads: the spec's timeouts, and a failed transfer started again for at most
# 15 s (wall) -- the autopilot flies its previous plan meanwhile, and a plan that cannot get
# through in that time is a fault, not a stall of the mission
LOOP_TIMEOUTS = Timeouts(budget_s=15.0)


def strip_prefix(connection: str) -> str:
    """``mavlink:udpin:...`` -> ``udpin:...`` (the scenario's form -> the link's form)."""
    if not isinstance(connection, str):
        raise ValueError(f"bad MAVLink connection string {connection!r}; expected a string")
    return connection[len(PREFIX) :] if connection.startswith(PREFIX) else connection


def connection_for_agent(connection: str, agent: int) -> str:
    """The connection of agent ``agent`` when several agents share one setting: the port
    plus the agent's index (agent 0 keeps the port; a port 0, "any free port", stays 0)."""
    text = strip_prefix(connection)
    head, _, port = text.rpartition(":")
    if agent == 0 or not port.isdigit() or int(port) == 0:
        return text
    return f"{head}:{int(port) + agent}"


@dataclass(frozen=True)
class _Sample:
    t: float  # autopilot clock, s
    x: float
    y: float
    heading: float
    speed: float


class MavlinkVehicle:
    """The autopilot behind ``connection`` as a :class:`ssm.vehicle.Vehicle` (module docstring).

    ``geo`` places the arena on the Earth; ``height_m`` is the flying height above home;
    ``stall_timeout_s`` bounds (in wall seconds) the wait for the autopilot's clock in one
    ``advance``; ``timeouts`` are the mission protocol's (:class:`mission.protocol.Timeouts`).
    """

    @property
    def label(self) -> str:
        """What a mission summary calls it: ``mavlink:CONNECTION``."""
        return f"mavlink:{self.connection}"

    def __init__(
        self,
        connection: str,
        geo: GeoReference,
        *,
        height_m: float = 100.0,
        frame: AltitudeFrame = AltitudeFrame.RELATIVE,
        mode: str = "mission",
        acceptance_radius_m: float = 10.0,
        takeoff: bool = True,
        takeoff_timeout_s: float = 180.0,
        lookahead_m: float = 240.0,
        turn_radius_m: float = 0.0,
        home_item: bool | None = None,
        timeouts: Timeouts | None = None,
        stall_timeout_s: float = 5.0,
        history: int = 512,
    ) -> None:
        if mode not in ("mission", "guided"):
            raise ValueError(
                f"MavlinkVehicle mode = {mode!r} is not allowed; allowed: 'mission', 'guided'"
            )
        if not (math.isfinite(height_m) and height_m > 0):
            raise ValueError(
                f"MavlinkVehicle height_m = {height_m!r} is not allowed; allowed: > 0 m"
            )
        if not (math.isfinite(stall_timeout_s) and stall_timeout_s > 0):
            raise ValueError(
                f"stall_timeout_s = {stall_timeout_s!r} is not allowed; allowed: > 0 s"
            )
        self.geo = geo
        self.height_m = float(height_m)
        self.frame = frame
        self.mode = mode
        self.acceptance_radius_m = float(acceptance_radius_m)
        self.takeoff = bool(takeoff)
        if not (math.isfinite(lookahead_m) and lookahead_m > 0):
            raise ValueError(
                f"MavlinkVehicle lookahead_m = {lookahead_m!r} is not allowed; allowed: > 0 m"
            )
        self.lookahead_m = float(lookahead_m)
        if not (math.isfinite(turn_radius_m) and turn_radius_m >= 0):
            raise ValueError(
                f"MavlinkVehicle turn_radius_m = {turn_radius_m!r} is not allowed; allowed: >= 0 m"
            )
        self.turn_radius_m = float(turn_radius_m)
        self.takeoff_timeout_s = float(takeoff_timeout_s)
        self.stall_timeout_s = float(stall_timeout_s)
        self.connection = strip_prefix(connection)
        self.client = MissionClient(self.connection, timeouts=timeouts or LOOP_TIMEOUTS)
        self.link = self.client.link
        self.link.listeners.append(self._on_message)
        self._home_item = home_item
        self._samples: collections.deque[_Sample] = collections.deque(maxlen=history)
        self._t0: float | None = None  # autopilot time of reset
        self._t = 0.0  # our time since reset (the loop's clock, on the autopilot's)
        self._state = VehicleState(0.0, 0.0, 0.0, 0.0, 0.0)
        self._mode: str | None = None  # the mode we last set
        self.height_agl = math.nan  # relative altitude of the last GLOBAL_POSITION_INT, m
        self._pending_fault: VehicleFault | None = None
        self._guided: WaypointPath | None = None  # the path guided mode follows
        self._carrot_s = 0.0  # arc length of the carrot along it
        self._sent_carrot: tuple[float, float] | None = None
        self._armed = False
        self.lag_s = 0.0
        self.uploads = 0
        self.reached: list[int] = []

    # ------------------------------------------------------------------- construction

    @classmethod
    def from_scenario(cls, scenario, agent: int = 0, **kwargs) -> MavlinkVehicle:
        """The vehicle of agent ``agent`` of a scenario whose ``agents.vehicle`` is
        ``mavlink:CONNECTION``; its georeference from :func:`geo_from_scenario`."""
        conn = connection_for_agent(scenario.agents.vehicle, agent)
        m = scenario.mission
        kwargs.setdefault("height_m", m.height)
        kwargs.setdefault("frame", AltitudeFrame(m.frame))
        kwargs.setdefault("mode", m.mode)
        kwargs.setdefault("acceptance_radius_m", m.acceptance_radius)
        kwargs.setdefault("takeoff", m.takeoff)
        kwargs.setdefault("takeoff_timeout_s", m.takeoff_timeout)
        kwargs.setdefault("lookahead_m", m.lookahead)
        kwargs.setdefault("turn_radius_m", m.turn_radius)
        return cls(conn, geo_from_scenario(scenario), **kwargs)

    # --------------------------------------------------------------- Vehicle protocol

    @property
    def state(self) -> VehicleState:
        return self._state

    @property
    def vehicle(self) -> VehicleId | None:
        return self.client.vehicle

    def reset(self, x: float, y: float, heading: float) -> VehicleState:
        """Connect, wait for the first position and take the autopilot's clock as time 0.
        Returns where the autopilot is (a real aircraft cannot be placed at (x, y))."""
        try:
            vid = self.client.connect()
        except MissionError as e:
            raise ConnectionError(str(e)) from None
        if self._home_item is None:
            self._home_item = vid.autopilot != mavlink2.MAV_AUTOPILOT_PX4
        self._ask_for_position_stream()
        deadline = time.monotonic() + self.client.timeouts.heartbeat_s
        while not self._samples:
            if time.monotonic() > deadline:
                raise ConnectionError(
                    f"no GLOBAL_POSITION_INT from vehicle {vid.system}/{vid.component} on "
                    f"{self.connection} within {self.client.timeouts.heartbeat_s:g} s"
                )
            self._pump(0.05)
        s = self._samples[-1]
        if self.takeoff and self.height_agl < min(5.0, 0.25 * self.height_m) and s.speed < 3.0:
            self._take_off(s)
            s = self._samples[-1]
        self._t0, self._t = s.t, 0.0
        self._state = VehicleState(s.x, s.y, s.heading, s.speed, 0.0)
        off = math.hypot(s.x - x, s.y - y)
        if off > max(5.0, self.acceptance_radius_m):
            warnings.warn(
                f"the autopilot is {off:.1f} m from the start ({x:.1f}, {y:.1f}) the mission "
                "asked for; the mission starts where the autopilot is",
                stacklevel=2,
            )
        return self._state

    def follow(self, path: WaypointPath) -> None:
        """Send ``path`` to the autopilot (module docstring, "Plans"); failures come out of
        the next :meth:`advance` as a VehicleFault."""
        if self._pending_fault is not None:
            return
        try:
            if self.mode == "mission":
                self._send_mission(path)
            else:
                self._guided = path
                self._carrot_s, self._sent_carrot = 0.0, None
                if self._mode != "GUIDED":
                    self._start("GUIDED")
                self._retarget(force=True)
        except VehicleFault as f:
            self._pending_fault = f
        except (MissionError, ValueError, ConnectionError) as e:
            self._pending_fault = VehicleFault(
                "mission_upload", f"plan not sent to the autopilot: {e}"
            )

    def advance(self, dt: float) -> VehicleState:
        """Wait until the autopilot's clock is ``dt`` later; the state then (interpolated)."""
        if self._pending_fault is not None:
            raise self._pending_fault
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"advance dt = {dt!r} is not allowed; allowed: a finite time >= 0 s")
        if self._t0 is None:
            raise RuntimeError("MavlinkVehicle.advance before reset")
        target = self._t + dt
        t_abs = self._t0 + target
        wall_deadline = time.monotonic() + self.stall_timeout_s
        while self._samples[-1].t < t_abs - _CLOCK_RESOLUTION_S:
            before = self._samples[-1].t
            self._pump(min(0.05, max(0.0, wall_deadline - time.monotonic())))
            if self._samples[-1].t > before:
                wall_deadline = time.monotonic() + self.stall_timeout_s
            elif time.monotonic() > wall_deadline:
                raise VehicleFault(
                    "link_lost",
                    f"the autopilot's clock did not reach t = {target:.2f} s within "
                    f"{self.stall_timeout_s:g} s (no GLOBAL_POSITION_INT on {self.connection})",
                )
            if self.mode == "guided":
                self._retarget()
            if self._pending_fault is not None:
                raise self._pending_fault
        self._pump(0.0)  # whatever already arrived, so that the lag is current
        self.lag_s = self._samples[-1].t - t_abs
        self._t = target
        x, y, h, v = self._interpolate(t_abs)
        self._state = VehicleState(x, y, h, v, target)
        return self._state

    # ---------------------------------------------------------------------- extras

    def close(self) -> None:
        self.client.close()

    def __enter__(self) -> MavlinkVehicle:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # --------------------------------------------------------------------- internals

    def _pump(self, timeout: float) -> None:
        """Read until a new position arrives or ``timeout`` s pass, then whatever else is
        already there (listeners see every message)."""
        self.client._heartbeat_if_due()
        end = time.monotonic() + timeout
        n = len(self._samples) and self._samples[-1].t
        while self.link.recv(max(0.0, end - time.monotonic())) is not None:
            if self._samples and self._samples[-1].t != n:
                break
        while self.link.recv(0.0) is not None:
            pass

    def _from_vehicle(self, msg) -> bool:
        v = self.client.vehicle
        return v is not None and msg.get_srcSystem() == v.system

    def _on_message(self, msg) -> None:
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT" and self._from_vehicle(msg):
            t = msg.time_boot_ms / 1000.0
            if self._samples and t < self._samples[-1].t:
                if self._samples[-1].t - t > 1.0 and self._t0 is not None:
                    self._pending_fault = VehicleFault(
                        "link_lost",
                        f"the autopilot's clock went back from {self._samples[-1].t:.3f} s to "
                        f"{t:.3f} s (did it reboot?)",
                    )
                return  # reordered or repeated
            if self._samples and t == self._samples[-1].t:
                return
            lat, lon = msg.lat / 1e7, msg.lon / 1e7
            if not (-90 <= lat <= 90 and -180 <= lon <= 180):
                return
            x, y, _ = self.geo.to_local(lat, lon)
            vn, ve = msg.vx / 100.0, msg.vy / 100.0
            speed = math.hypot(vn, ve)
            th = math.radians(self.geo.heading_deg)
            if speed > 0.5:
                enu = math.atan2(vn, ve)
            elif msg.hdg != 65535:
                enu = math.radians(90.0 - msg.hdg / 100.0)
            else:
                enu = self._state.heading + th
            heading = (enu - th + math.pi) % (2 * math.pi) - math.pi
            self._samples.append(_Sample(t, float(x), float(y), heading, speed))
            self.height_agl = msg.relative_alt / 1000.0
        elif kind == "HEARTBEAT" and self._from_vehicle(msg):
            if msg.autopilot != mavlink2.MAV_AUTOPILOT_INVALID:
                self._armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        elif kind == "MISSION_ITEM_REACHED" and self._from_vehicle(msg):
            self.reached.append(msg.seq)

    def _interpolate(self, t: float) -> tuple[float, float, float, float]:
        s = self._samples
        b = s[-1]
        if b.t <= t or len(s) == 1:
            return b.x, b.y, b.heading, b.speed
        # newest sample at or before t (the deque is short; search from the new end)
        i = len(s) - 1
        while i > 0 and s[i].t > t:
            i -= 1
        a, b = s[i], s[min(i + 1, len(s) - 1)]
        if b.t <= a.t or t <= a.t:
            return a.x, a.y, a.heading, a.speed
        u = (t - a.t) / (b.t - a.t)
        dh = (b.heading - a.heading + math.pi) % (2 * math.pi) - math.pi
        h = (a.heading + u * dh + math.pi) % (2 * math.pi) - math.pi
        return a.x + u * (b.x - a.x), a.y + u * (b.y - a.y), h, a.speed + u * (b.speed - a.speed)

    def _ask_for_position_stream(self) -> None:
        """Ask for GLOBAL_POSITION_INT at 50 Hz (ArduPilot and PX4 honour it; best effort)."""
        v = self.client.vehicle
        assert v is not None
        self.link.send(
            self.link.mav.command_long_encode(
                v.system,
                v.component,
                mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL,
                0,
                mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
                20000,
                0,
                0,
                0,
                0,
                0,
            )
        )

    def _send_mission(self, path: WaypointPath) -> None:
        if self.turn_radius_m > 0:
            # legs the aircraft cannot turn onto are dropped (flight.route_check, the check
            # ssm export warns with): it flies the rest instead of looping back for them
            from flight.route_check import flyable_route

            pts = flyable_route(path.points, self.turn_radius_m, 0.5 * self.acceptance_radius_m)
            path = WaypointPath(pts, path.speed)
        opts = MissionOptions(
            frame=self.frame,
            home_item=bool(self._home_item),
            takeoff=False,
            set_speed=True,  # fly the planner's speed: DO_CHANGE_SPEED before the waypoints
            acceptance_radius_m=self.acceptance_radius_m,
            include_start=False,
            end=EndAction.LOITER,
        )
        mission = build_mission(path, self.geo, self.height_m, opts)
        self.client.upload(mission)
        self.uploads += 1
        first = 1 if self._home_item else 0
        self.client.set_current(first)
        if self._mode != "AUTO":
            self._start("AUTO")

    def _retarget(self, force: bool = False) -> None:
        """Move the guided carrot (module docstring) and send it when it moved by more than
        a tenth of the look-ahead (or ``force``)."""
        if self._guided is None:
            return
        st = self._samples[-1] if self._samples else None
        path = self._guided
        pts, cum = path.points, path.cumulative_length
        if st is not None:
            # the aircraft's projection on the path (the nearest point no further back than
            # one look-ahead behind the carrot): the carrot never moves backwards
            here = np.array([st.x, st.y])
            best_s, best_d = self._carrot_s - self.lookahead_m, math.inf
            for k in range(len(pts) - 1):
                d, u = segment_distance(here, pts[k], pts[k + 1])
                s_k = cum[k] + min(max(u, 0.0), 1.0) * (cum[k + 1] - cum[k])
                if d < best_d and s_k >= self._carrot_s - self.lookahead_m - 1e-9:
                    best_s, best_d = s_k, d
            self._carrot_s = max(self._carrot_s, min(best_s + self.lookahead_m, path.length))
        tx, ty = (float(v) for v in path.point_at(self._carrot_s)[0])
        sent = self._sent_carrot
        if not force and sent is not None and math.hypot(tx - sent[0], ty - sent[1]) < (
                0.1 * self.lookahead_m):
            return
        self._sent_carrot = (tx, ty)
        lat, lon, _ = self.geo.to_geodetic(tx, ty, 0.0)
        alt = self.geo.altitude(self.height_m, self.frame)
        v = self.client.vehicle
        assert v is not None
        # param4: 0 (loiter clockwise) for ArduPlane, which reads it with is_zero() and
        # crashes its SITL on NaN; NaN ("keep the yaw") for PX4 (mission.firmware).
        firmware = Firmware.of_autopilot(v.autopilot)
        param4 = float("nan") if firmware is Firmware.PX4 else 0.0
        self._command(
            "MAV_CMD_DO_REPOSITION",
            lambda _confirmation: self.link.mav.command_int_encode(
                v.system,
                v.component,
                self.frame.mav_frame,
                mavlink2.MAV_CMD_DO_REPOSITION,
                0,
                0,
                -1.0,
                1.0,  # MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
                0.0,
                param4,
                round(lat * 1e7),
                round(lon * 1e7),
                float(alt),
            ),
            mavlink2.MAV_CMD_DO_REPOSITION,
        )

    def _start(self, mode: str) -> None:
        v = self.client.vehicle
        assert v is not None
        table = PX4_MODES if v.autopilot == mavlink2.MAV_AUTOPILOT_PX4 else ARDUPLANE_MODES
        custom = table[mode]
        m = self.link.mav

        def set_mode(confirmation: int = 0):
            return m.command_long_encode(
                v.system, v.component, mavlink2.MAV_CMD_DO_SET_MODE, confirmation,
                _BASE_CUSTOM, custom, 0, 0, 0, 0, 0,
            )  # fmt: skip

        def arm(confirmation: int = 0):
            return m.command_long_encode(
                v.system, v.component, mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, confirmation,
                1, 0, 0, 0, 0, 0, 0,
            )  # fmt: skip

        self._command(f"MAV_CMD_DO_SET_MODE {mode}", set_mode, mavlink2.MAV_CMD_DO_SET_MODE)
        self._mode = mode
        was_armed = self._armed
        if not was_armed:
            self._command("MAV_CMD_COMPONENT_ARM_DISARM", arm,
                          mavlink2.MAV_CMD_COMPONENT_ARM_DISARM)  # fmt: skip
            self._armed = True
        if not was_armed and self._t == 0.0 and self._samples:
            # It stood still until now: start the mission clock when it starts to fly, as
            # an in-process vehicle does, not when we connected.
            self._t0 = self._samples[-1].t

    def _take_off(self, here: _Sample) -> None:
        """Take off from the ground to ``height_m`` and loiter ahead (module docstring)."""
        deadline = time.monotonic() + self.takeoff_timeout_s
        ahead = 4.0 * max(self.acceptance_radius_m, 50.0)
        h = here.heading
        pts = np.array([[here.x, here.y], [here.x + ahead * math.cos(h), here.y + ahead * math.sin(h)]])
        opts = MissionOptions(frame=self.frame, home_item=bool(self._home_item), takeoff=True,
                              set_speed=False, acceptance_radius_m=self.acceptance_radius_m,
                              include_start=False, end=EndAction.LOITER)  # fmt: skip
        try:
            self.client.upload(build_mission(WaypointPath(pts, max(here.speed, 1.0)), self.geo,
                                             self.height_m, opts))  # fmt: skip
            self.client.set_current(1 if self._home_item else 0)
        except (MissionError, ValueError) as e:
            raise ConnectionError(f"take-off: {e}") from None
        while True:  # arming is refused until the pre-arm checks pass (GPS, EKF)
            try:
                self._start("AUTO")
                break
            except VehicleFault as f:
                if f.kind != "command_rejected" or time.monotonic() > deadline:
                    raise ConnectionError(f"take-off: {f}") from None
                self._pump(1.0)
        while self.height_agl < 0.9 * self.height_m:
            if time.monotonic() > deadline:
                raise ConnectionError(
                    f"take-off: the aircraft is at {self.height_agl:.0f} m of {self.height_m:g} m "
                    f"after {self.takeoff_timeout_s:g} s"
                )
            self._pump(0.1)

    def _command(self, what: str, encode, command: int) -> None:
        """Send a command and wait for its COMMAND_ACK (retrying as the command protocol
        says, with ``confirmation`` counting up for COMMAND_LONG); raise on a refusal."""
        t = self.client.timeouts
        for attempt in range(t.retries + 1):
            self.link.send(encode(attempt))
            deadline = time.monotonic() + t.default_s
            while time.monotonic() < deadline:
                self.client._heartbeat_if_due()
                ack = self.link.recv(max(0.0, deadline - time.monotonic()))
                if ack is None or ack.get_type() != "COMMAND_ACK" or ack.command != command:
                    continue
                if not self._from_vehicle(ack):
                    continue
                if ack.result == mavlink2.MAV_RESULT_IN_PROGRESS:
                    deadline = time.monotonic() + t.default_s
                    continue
                if ack.result == mavlink2.MAV_RESULT_ACCEPTED:
                    return
                names = mavlink2.enums["MAV_RESULT"]
                name = names[ack.result].name if ack.result in names else str(ack.result)
                raise VehicleFault("command_rejected", f"the autopilot refused {what}: {name}")
        raise VehicleFault(
            "link_lost",
            f"no COMMAND_ACK for {what} after {t.retries + 1} tries on {self.connection}",
        )


# Defaults used until the scenario carries an arena origin (ArduPilot SITL's home, CMAC).
DEFAULT_ORIGIN = (-35.363261, 149.165230, 584.0, 0.0)


def geo_from_scenario(scenario, origin: tuple[float, ...] | None = None) -> GeoReference:
    """The scenario's georeference: ``arena.origin_lat``, ``origin_lon``, ``origin_alt``
    (AMSL, m) and ``heading_deg`` when the scenario has them; else ``origin`` or
    :data:`DEFAULT_ORIGIN` (lat, lon, alt_amsl, heading_deg)."""
    d = origin or DEFAULT_ORIGIN
    a = scenario.arena
    return GeoReference(
        float(getattr(a, "origin_lat", d[0])),
        float(getattr(a, "origin_lon", d[1])),
        float(getattr(a, "origin_alt", d[2])),
        float(getattr(a, "heading_deg", d[3] if len(d) > 3 else 0.0)),
    )


__all__ = [
    "DEFAULT_ORIGIN",
    "MavlinkVehicle",
    "connection_for_agent",
    "geo_from_scenario",
    "strip_prefix",
]
