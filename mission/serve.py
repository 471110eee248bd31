"""``ssm serve``: one of our simulated aircraft as a MAVLink system.

A ground station (QGroundControl, MAVProxy, Mission Planner, MAVSDK) or
:class:`mission.mavlink_vehicle.MavlinkVehicle` connects to it as it would to an autopilot:

* it sends HEARTBEAT (1 Hz), GLOBAL_POSITION_INT and ATTITUDE (``rate_hz``, default 50 Hz of
  wall-clock time), VFR_HUD and GPS_RAW_INT (``rate_hz`` / 5), SYSTEM_TIME, SYS_STATUS,
  HOME_POSITION and MISSION_CURRENT (1 Hz and on every change), MISSION_ITEM_REACHED,
  COMMAND_ACK;
* it answers the parameter protocol with a small parameter set
  (:mod:`mission.serve_params`), as a ground station needs before it shows a vehicle;
* it is the vehicle side of the mission protocol (:class:`mission.vehicle_side.MissionVehicle`);
* it obeys MAV_CMD_COMPONENT_ARM_DISARM, MAV_CMD_DO_SET_MODE / SET_MODE (ArduPlane's custom
  mode numbers: MANUAL 0, AUTO 10, RTL 11, LOITER 12, GUIDED 15; with ``--firmware px4``
  PX4's main/sub modes: MANUAL, AUTO.MISSION, AUTO.LOITER, AUTO.RTL), MAV_CMD_MISSION_START,
  MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_DO_REPOSITION (COMMAND_INT or COMMAND_LONG) and
  SET_POSITION_TARGET_GLOBAL_INT (guided re-targeting).

**Clock.** The aircraft's clock (``time_boot_ms``) runs ``speedup`` times as fast as the
wall clock: each telemetry tick advances the simulation by ``speedup / rate_hz`` seconds.
A client that runs on this clock (as :class:`~mission.mavlink_vehicle.MavlinkVehicle` does)
then runs ``speedup`` times faster too, as with ArduPilot's ``--speedup``.

**Frames.** The simulation runs in the arena's local frame (x east, y north, origin at the
south-west corner) placed on the Earth by ``geo`` (:class:`~flight.geo.GeoReference`); home
is the start position at ground level (``geo.alt_amsl``). Headings go out as compass angles.

**Missions.** Item 0 is home and is not flown (ArduPilot's convention, and what QGC WPL files
and MAVProxy's ``wp load`` send); ``home_item=False`` flies every item (PX4 and the spec). In
AUTO the aircraft flies the NAV_WAYPOINTs from the current item on as one path, so guidance
turns onto the next leg smoothly; a NAV_LOITER_UNLIM, NAV_RETURN_TO_LAUNCH or NAV_LAND ends the
path (the last two at home; our aircraft orbit there rather than land); NAV_TAKEOFF counts as
reached at once (the Dubins vehicle flies at one height). DO_CHANGE_SPEED runs as ArduPlane
4.1 runs it (``Plane::do_change_speed``): when the NAV item before it starts, or at once as a
COMMAND_LONG/INT in AUTO or GUIDED (FAILED in other modes); speed type 0 with a speed > 0
sets the airspeed a vehicle with a ``speed_command`` holds (a JSBSim aircraft: its gains are
scheduled, aircraft/schedule.py), other types and the Dubins vehicle's fixed speed change
nothing. Other DO_* items are skipped.

**Vehicles.** ``--vehicle KIND[:ARG]`` (``dubins`` or ``jsbsim:MODEL``) is built by the
composition root, :func:`ssm.build.serve_vehicle` (as ``ssm run``'s vehicles are), which
``ssm serve`` (``python -m ssm serve``) hands to :func:`serve`; it gets the argument and the
:class:`ServeConfig` and returns an :class:`ssm.vehicle.Vehicle`; optional attributes
``height_m``, ``roll``, ``pitch``, ``airspeed`` and ``climb_rate`` (SI units) are reported
when the vehicle has them.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flight.geo import AltitudeFrame, GeoReference
from mission.firmware import Firmware, reposition_problem
from mission.items import (
    GLOBAL_FRAMES,
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MissionItem,
)
from mission.link import MavLink, parse_connection
from mission.protocol import RELATIVE_ALTITUDE_RANGE
from mission.serve_params import ParameterServer
from mission.vehicle_side import MissionVehicle, autopilot_of
from ssm.validation import HEIGHT_RANGE, MAX_TURN_RADIUS_M, SPEED_RANGE
from ssm.vehicle import Vehicle, VehicleFault, WaypointPath

# ArduPlane's custom modes (ArduPlane/mode.h), which MAVProxy and QGC name for a fixed wing.
MODE_MANUAL, MODE_CIRCLE, MODE_AUTO, MODE_RTL, MODE_LOITER, MODE_GUIDED = 0, 1, 10, 11, 12, 15
MODE_NAMES = {
    MODE_MANUAL: "MANUAL",
    MODE_CIRCLE: "CIRCLE",
    MODE_AUTO: "AUTO",
    MODE_RTL: "RTL",
    MODE_LOITER: "LOITER",
    MODE_GUIDED: "GUIDED",
}
# How each firmware pulls an upload: (s between requests of an item, re-requests before it
# cancels). ArduPilot's MissionItemProtocol::update re-requests every 1 s and cancels after
# 8 s without an item (upload_timeout_ms); PX4's mavlink_mission.cpp retries every 250 ms
# and gives up after 5 s (MAVLINK_MISSION_RETRY_TIMEOUT_DEFAULT, ..._PROTOCOL_TIMEOUT_...).
FIRMWARE_UPLOAD_TIMING = {Firmware.ARDUPILOT: (1.0, 7), Firmware.PX4: (0.25, 19)}

# PX4's custom modes (px4_custom_mode.h: main_mode << 16 | sub_mode << 24) for ours.
_PX4_MAIN_MANUAL, _PX4_MAIN_AUTO = 1, 4
_PX4_SUB = {MODE_AUTO: 4, MODE_LOITER: 3, MODE_GUIDED: 3, MODE_RTL: 5}  # MISSION, LOITER, RTL
_DEFAULT_ORIGIN = (-35.363261, 149.165230, 584.0)  # ArduPilot SITL's default home (CMAC)

CMD_ARM_DISARM = mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
CMD_SET_MODE = mavlink2.MAV_CMD_DO_SET_MODE
CMD_REPOSITION = mavlink2.MAV_CMD_DO_REPOSITION
CMD_MISSION_START = mavlink2.MAV_CMD_MISSION_START
CMD_RTL = mavlink2.MAV_CMD_NAV_RETURN_TO_LAUNCH
CMD_SET_MESSAGE_INTERVAL = mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL
CMD_REQUEST_MESSAGE = mavlink2.MAV_CMD_REQUEST_MESSAGE
CMD_REQUEST_CAPABILITIES = mavlink2.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES
CMD_DO_CHANGE_SPEED = mavlink2.MAV_CMD_DO_CHANGE_SPEED
REPOSITION_CHANGE_MODE = 1  # MAV_DO_REPOSITION_FLAGS_CHANGE_MODE
_INT32_MAX = 2**31 - 1
_CAPABILITIES = (
    mavlink2.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
    | mavlink2.MAV_PROTOCOL_CAPABILITY_MAVLINK2
)


@dataclass(frozen=True)
class ServeConfig:
    """What ``ssm serve`` simulates (see the module docstring and ``--help``)."""

    geo: GeoReference
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y (m), course (rad, CCW from x)
    speed: float = 20.0  # m/s
    turn_radius: float = 20.0  # m
    height_m: float = 100.0  # flying height above home until a mission item says otherwise
    speedup: float = 1.0
    rate_hz: float = 50.0
    system_id: int = 1
    component_id: int = mavlink2.MAV_COMP_ID_AUTOPILOT1
    home_item: bool = True
    # mission protocol: wait for each uploaded item, and re-requests of one item before
    # cancelling; None: the firmware's own (FIRMWARE_UPLOAD_TIMING)
    item_timeout_s: float | None = None
    retries: int | None = None
    firmware: Firmware = Firmware.ARDUPILOT  # whose mission rules, modes and heartbeat

    def __post_init__(self) -> None:
        timing = FIRMWARE_UPLOAD_TIMING[self.firmware]
        if self.item_timeout_s is None:
            object.__setattr__(self, "item_timeout_s", timing[0])
        if self.retries is None:
            object.__setattr__(self, "retries", timing[1])
        for name in ("speed", "turn_radius", "speedup", "rate_hz", "item_timeout_s"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValueError(
                    f"serve {name} = {v!r} is not allowed; allowed: a finite number > 0"
                )
        if not (0.0 < self.rate_hz <= 1000.0):
            raise ValueError(
                f"serve rate_hz = {self.rate_hz!r} is not allowed; allowed: (0, 1000] Hz"
            )
        for name, v in zip(("start x", "start y", "start course"), self.start, strict=True):
            if not math.isfinite(v):
                raise ValueError(f"serve {name} = {v!r} is not allowed; allowed: a finite number")


VehicleFactory = Callable[[str, ServeConfig], Vehicle]  # (--vehicle, config) -> Vehicle


def compass_deg(course_local: float, geo: GeoReference) -> float:
    """Compass heading (deg clockwise from north, [0, 360)) of a local course angle."""
    enu = math.degrees(course_local) + geo.heading_deg
    return (90.0 - enu) % 360.0


class ServedAircraft:
    """A simulated aircraft speaking MAVLink on one connection; :meth:`run` serves it."""

    def __init__(self, connection: str, vehicle: Vehicle, cfg: ServeConfig) -> None:
        self.cfg = cfg
        self.geo = cfg.geo
        self.vehicle = vehicle
        self.link = MavLink(connection, cfg.system_id, cfg.component_id)
        x, y, course = cfg.start
        vehicle.reset(x, y, course)
        self.home_xy = (float(x), float(y))
        self.home = self.geo.to_geodetic(x, y, 0.0)  # lat, lon, alt_amsl
        ardupilot = cfg.firmware is Firmware.ARDUPILOT
        self.missions = MissionVehicle(
            self.link,
            item_timeout_s=cfg.item_timeout_s,
            retries=cfg.retries,
            # ArduPilot gives its home back as item 0 of a download
            home=tuple(float(v) for v in self.home) if ardupilot and cfg.home_item else None,
            firmware=cfg.firmware,
            heartbeat=False,
            on_stored=self._on_mission_stored,
            on_set_current=self._on_set_current,
        )
        self.height = float(cfg.height_m)  # metres above home
        self.armed = False
        self.mode = MODE_MANUAL
        self.sim_time = 0.0
        self.ticks = 0
        self.guided_target: tuple[float, float] | None = None
        # AUTO bookkeeping: mission seq of each point after the first of the path flown
        self._route_items: list[list[int]] = []
        self._route_heights: list[float] = []
        self._route_reached = 0
        self._route_dos: dict[int, list[int]] = {}  # point index -> DO items run when it starts
        self._next_slow = 0.0
        self.fault: str | None = None
        self.counts = {"messages": 0, "commands": 0, "reached": 0}
        self.speedup = float(cfg.speedup)  # SIM_SPEEDUP may change it (set_speedup)
        self._clock_base = (0, 0.0)  # (ticks, sim_time) when the speed-up last changed
        self.params = ParameterServer(self)

    # ------------------------------------------------------------------------------ loop

    def run(self, duration: float | None = None, stop: Callable[[], bool] | None = None) -> None:
        """Serve for ``duration`` wall seconds (forever if None) or until ``stop()``."""
        period = 1.0 / self.cfg.rate_hz
        t_end = math.inf if duration is None else time.monotonic() + duration
        next_tick = time.monotonic()
        while True:
            now = time.monotonic()
            if now >= t_end or (stop is not None and stop()):
                return
            if now >= next_tick:
                late = int((now - next_tick) / period)
                if late > 5:  # stalled (machine busy): drop the backlog, keep real time
                    next_tick = now
                self.tick()
                next_tick += period
            self._slow_timers()
            self.missions.timers()
            due = min(next_tick, t_end, self._next_slow, self.missions.next_due())
            msg = self.link.recv(max(0.0, due - time.monotonic()))
            if msg is not None:
                self.counts["messages"] += 1
                self.handle(msg)

    def tick(self) -> None:
        """Advance the simulation one telemetry period and send the fast telemetry."""
        dt = self.speedup / self.cfg.rate_hz
        self.ticks += 1
        # from the last speed-up change, so that no drift comes from adding up dt
        self.sim_time = self._clock_base[1] + (self.ticks - self._clock_base[0]) * dt
        if self.armed and self.fault is None:
            try:
                self.vehicle.advance(dt)
            except VehicleFault as e:
                self.fault = f"{e.kind}: {e}"
                self._status(mavlink2.MAV_SEVERITY_CRITICAL, f"vehicle fault {self.fault}")
            self._progress()
        self._send_position()
        if self.ticks % 5 == 0:
            self._send_vfr_hud()
            self._send_gps_raw()

    # --------------------------------------------------------------------- telemetry out

    @property
    def _m(self):
        return self.link.mav

    def _boot_ms(self) -> int:
        return round(self.sim_time * 1000.0) & 0xFFFFFFFF

    def _send_position(self) -> None:
        st = self.vehicle.state
        lat, lon, _ = self.geo.to_geodetic(st.x, st.y, 0.0)
        height = float(getattr(self.vehicle, "height_m", self.height))
        alt_amsl = self.home[2] + height
        enu = st.heading + math.radians(self.geo.heading_deg)
        speed = st.speed if self.armed else 0.0
        ve, vn = speed * math.cos(enu), speed * math.sin(enu)
        climb = float(getattr(self.vehicle, "climb_rate", 0.0))
        yaw = math.radians(compass_deg(st.heading, self.geo))
        m = self._m
        self.link.send(
            m.global_position_int_encode(
                self._boot_ms(),
                _i32(lat * 1e7),
                _i32(lon * 1e7),
                _i32(alt_amsl * 1000.0),
                _i32(height * 1000.0),
                _i16(vn * 100.0),
                _i16(ve * 100.0),
                _i16(-climb * 100.0),
                round(math.degrees(yaw) * 100.0) % 36000,
            )
        )
        roll = getattr(self.vehicle, "roll", None)
        if roll is None:
            cmd = getattr(self.vehicle, "last_command", None)
            # + lateral acceleration turns left; + roll is right wing down
            roll = -cmd.bank if (cmd is not None and self.armed) else 0.0
        pitch = float(getattr(self.vehicle, "pitch", 0.0))
        self.link.send(
            m.attitude_encode(
                self._boot_ms(),
                float(roll),
                pitch,
                float(wrap_pi(yaw)),
                0.0,
                0.0,
                0.0,
            )
        )

    def _send_vfr_hud(self) -> None:
        st = self.vehicle.state
        speed = st.speed if self.armed else 0.0
        airspeed = float(getattr(self.vehicle, "airspeed", speed))
        height = float(getattr(self.vehicle, "height_m", self.height))
        self.link.send(
            self._m.vfr_hud_encode(
                airspeed,
                speed,
                round(compass_deg(st.heading, self.geo)) % 360,
                60 if self.armed else 0,
                self.home[2] + height,
                float(getattr(self.vehicle, "climb_rate", 0.0)),
            )
        )

    def _send_sys_status(self) -> None:
        # the sensors a fixed wing autopilot has, all present, enabled and healthy; a
        # fault clears AHRS health, as a failing estimator would
        sensors = (mavlink2.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink2.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                   | mavlink2.MAV_SYS_STATUS_SENSOR_3D_MAG
                   | mavlink2.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                   | mavlink2.MAV_SYS_STATUS_SENSOR_DIFFERENTIAL_PRESSURE
                   | mavlink2.MAV_SYS_STATUS_SENSOR_GPS | mavlink2.MAV_SYS_STATUS_AHRS)
        health = sensors & ~mavlink2.MAV_SYS_STATUS_AHRS if self.fault else sensors
        self.link.send(self._m.sys_status_encode(
            sensors, sensors, health, 0, 12600, -1, -1, 0, 0, 0, 0, 0, 0))  # fmt: skip

    def _send_gps_raw(self) -> None:
        st = self.vehicle.state
        lat, lon, _ = self.geo.to_geodetic(st.x, st.y, 0.0)
        height = float(getattr(self.vehicle, "height_m", self.height))
        speed = st.speed if self.armed else 0.0
        self.link.send(self._m.gps_raw_int_encode(
            int(self.sim_time * 1e6), mavlink2.GPS_FIX_TYPE_3D_FIX, _i32(lat * 1e7),
            _i32(lon * 1e7), _i32((self.home[2] + height) * 1000.0), 100, 150,
            round(speed * 100.0), round(compass_deg(st.heading, self.geo) * 100.0) % 36000, 12,
        ))  # fmt: skip

    def _send_home(self) -> None:
        lat, lon, alt = self.home
        self.link.send(self._m.home_position_encode(
            _i32(lat * 1e7), _i32(lon * 1e7), _i32(alt * 1000.0), 0.0, 0.0, 0.0,
            [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0))  # fmt: skip

    def _slow_timers(self) -> None:
        now = time.monotonic()
        if now < self._next_slow:
            return
        self._next_slow = now + 1.0
        self.send_heartbeat()
        self.link.send(self._m.system_time_encode(int(time.time() * 1e6), self._boot_ms()))
        self._send_sys_status()
        self._send_home()
        if self.missions.mission:
            self.missions.broadcast_current()

    def send_heartbeat(self) -> None:
        base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mavlink2.MAV_MODE_FLAG_SAFETY_ARMED
        if self.mode == MODE_AUTO:
            base |= mavlink2.MAV_MODE_FLAG_AUTO_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
        elif self.mode == MODE_GUIDED:
            base |= mavlink2.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink2.MAV_MODE_FLAG_STABILIZE_ENABLED
        status = mavlink2.MAV_STATE_ACTIVE if self.armed else mavlink2.MAV_STATE_STANDBY
        if self.fault is not None:
            status = mavlink2.MAV_STATE_CRITICAL
        self.link.send(
            self._m.heartbeat_encode(
                mavlink2.MAV_TYPE_FIXED_WING,
                autopilot_of(self.cfg.firmware),
                base,
                self.custom_mode(),
                status,
            )
        )

    def set_speedup(self, speedup: float) -> None:
        """Run the simulation at ``speedup`` from now on; its clock goes on from here."""
        self._clock_base = (self.ticks, self.sim_time)
        self.speedup = float(speedup)

    def custom_mode(self) -> int:
        """The HEARTBEAT's custom_mode of our mode, in the emulated firmware's numbers."""
        if self.cfg.firmware is Firmware.PX4:
            if self.mode in _PX4_SUB:
                return (_PX4_MAIN_AUTO << 16) | (_PX4_SUB[self.mode] << 24)
            return _PX4_MAIN_MANUAL << 16
        return self.mode

    def mode_of(self, custom_mode: int) -> int | None:
        """Our mode for a custom_mode in the emulated firmware's numbers (None: not flown)."""
        if self.cfg.firmware is Firmware.PX4:
            main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
            if main == _PX4_MAIN_MANUAL:
                return MODE_MANUAL
            if main == _PX4_MAIN_AUTO:
                return {4: MODE_AUTO, 3: MODE_GUIDED, 5: MODE_RTL}.get(sub)
            return None
        return custom_mode if custom_mode in MODE_NAMES else None

    def _status(self, severity: int, text: str) -> None:
        self.link.send(self._m.statustext_encode(severity, text[:50].encode()))

    # ------------------------------------------------------------------- messages in

    def handle(self, msg) -> None:
        """Act on one received message."""
        self.missions.handle(msg)
        if self._addressed(msg) and self.params.handle(msg):
            return
        kind = msg.get_type()
        if kind in ("COMMAND_LONG", "COMMAND_INT", "SET_MODE", "SET_POSITION_TARGET_GLOBAL_INT"):
            if not self._addressed(msg):
                return
            if kind == "SET_MODE":
                if msg.base_mode & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                    mode = self.mode_of(int(msg.custom_mode))
                    if mode is not None:
                        self.set_mode(mode)
                return
            if kind == "SET_POSITION_TARGET_GLOBAL_INT":
                self._on_position_target(msg)
                return
            self.counts["commands"] += 1
            partner = (msg.get_srcSystem(), msg.get_srcComponent())
            result = self._on_command(msg, kind == "COMMAND_INT")
            self.link.send(self._m.command_ack_encode(msg.command, result, 0, 0, *partner))

    def _addressed(self, msg) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        return ts in (0, self.cfg.system_id) and tc in (0, self.cfg.component_id)

    def _on_command(self, msg, is_int: bool) -> int:
        ok, denied = mavlink2.MAV_RESULT_ACCEPTED, mavlink2.MAV_RESULT_DENIED
        cmd = msg.command
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        if cmd == CMD_ARM_DISARM:
            if not math.isfinite(p[0]):
                return denied
            if p[0] >= 0.5:
                self.armed = True
            else:
                self.armed = False
            self.send_heartbeat()
            return ok
        if cmd == CMD_SET_MODE:
            if not (math.isfinite(p[0]) and math.isfinite(p[1])):
                return denied
            if not int(p[0]) & mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return mavlink2.MAV_RESULT_UNSUPPORTED
            mode = self.mode_of(int(p[1]))
            return ok if mode is not None and self.set_mode(mode) else denied
        if cmd == CMD_MISSION_START:
            if len(self._flyable_items()) == 0:
                return denied
            first = int(p[0]) if math.isfinite(p[0]) and p[0] > 0 else None
            if first is not None and first < len(self.missions.mission):
                self.missions.current = first
            self.set_mode(MODE_AUTO)
            return ok
        if cmd == CMD_RTL:
            self.set_mode(MODE_RTL)
            return ok
        if cmd == CMD_REPOSITION:
            return self._on_reposition(msg, is_int)
        if cmd == CMD_DO_CHANGE_SPEED:
            # ArduPlane's GCS_MAVLINK_Plane: only in AUTO and GUIDED, else MAV_RESULT_FAILED
            if self.mode not in (MODE_AUTO, MODE_GUIDED):
                return mavlink2.MAV_RESULT_FAILED
            self._change_speed(p[0], p[1])
            return ok
        if cmd in (CMD_SET_MESSAGE_INTERVAL,):
            return ok  # streams go out at fixed rates; accepted so that clients do not retry
        if cmd in (CMD_REQUEST_CAPABILITIES, CMD_REQUEST_MESSAGE):
            wanted = int(p[0]) if cmd == CMD_REQUEST_MESSAGE and math.isfinite(p[0]) else 148
            if wanted == mavlink2.MAVLINK_MSG_ID_HOME_POSITION:
                self._send_home()
                return ok
            if wanted != mavlink2.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
                return mavlink2.MAV_RESULT_UNSUPPORTED
            self.link.send(
                self._m.autopilot_version_encode(
                    _CAPABILITIES, 0, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 0
                )
            )
            return ok
        return mavlink2.MAV_RESULT_UNSUPPORTED

    def _on_reposition(self, msg, is_int: bool) -> int:
        p = [msg.param1, msg.param2, msg.param3, msg.param4]
        problem = reposition_problem(p[3], self.cfg.firmware)
        if problem is not None:
            # The real ArduPlane SITL dies here; we refuse loudly instead, so tests see it.
            self._status(mavlink2.MAV_SEVERITY_CRITICAL, "DO_REPOSITION param4 not a number")
            return mavlink2.MAV_RESULT_FAILED
        flags = int(p[1]) if math.isfinite(p[1]) else 0
        if self.mode != MODE_GUIDED and not flags & REPOSITION_CHANGE_MODE:
            return mavlink2.MAV_RESULT_TEMPORARILY_REJECTED
        if is_int:
            if msg.frame not in GLOBAL_FRAMES:
                return mavlink2.MAV_RESULT_UNSUPPORTED
            if msg.x == _INT32_MAX or msg.y == _INT32_MAX:
                lat = lon = None  # "keep the current position" (the spec's INT32_MAX)
            else:
                lat, lon = msg.x / 1e7, msg.y / 1e7
            alt, frame = msg.z, msg.frame
        else:
            lat, lon, alt = msg.param5, msg.param6, msg.param7
            frame = mavlink2.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT
            if not (math.isfinite(lat) and math.isfinite(lon)):
                lat = lon = None
        return self._go_to(lat, lon, alt, frame)

    def _on_position_target(self, msg) -> None:
        if self.mode != MODE_GUIDED or msg.type_mask & 0b111:  # position bits ignored: not ours
            return
        if msg.coordinate_frame not in GLOBAL_FRAMES:
            return
        self._go_to(msg.lat_int / 1e7, msg.lon_int / 1e7, msg.alt, msg.coordinate_frame)

    def _go_to(self, lat, lon, alt, frame: int) -> int:
        if lat is None:
            st = self.vehicle.state
            x, y = st.x, st.y
        else:
            if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
                return mavlink2.MAV_RESULT_DENIED
            x, y, _ = self.geo.to_local(lat, lon)
        if not (math.isfinite(x) and math.isfinite(y)):
            return mavlink2.MAV_RESULT_DENIED
        if math.isfinite(alt):
            h = self._height_of(alt, frame)
            if h is None:
                return mavlink2.MAV_RESULT_DENIED
            self.height = h
        self.guided_target = (float(x), float(y))
        self.mode = MODE_GUIDED
        self._fly_to_target()
        return mavlink2.MAV_RESULT_ACCEPTED

    def _height_of(self, z: float, frame: int) -> float | None:
        """Height above home of altitude ``z`` in ``frame``; None if not a sane one."""
        try:
            af = AltitudeFrame.from_mav_frame(frame)
        except ValueError:
            return self.height
        if not math.isfinite(z):
            return None
        h = self.geo.height_above_home(z, af, home_alt_amsl=self.home[2])
        lo, hi = RELATIVE_ALTITUDE_RANGE
        return h if lo <= h <= hi else None

    def set_mode(self, mode: int) -> bool:
        """Switch to a custom mode; False if we do not fly it."""
        if mode not in MODE_NAMES:
            return False
        self.mode = mode
        st = self.vehicle.state
        if mode == MODE_AUTO:
            self._start_route()
        elif mode == MODE_GUIDED:
            if self.guided_target is None:
                self.guided_target = (st.x, st.y)
            self._fly_to_target()
        elif mode in (MODE_LOITER, MODE_CIRCLE):
            self._follow([(st.x, st.y)])
        elif mode == MODE_RTL:
            self._follow([self.home_xy])
        else:  # MANUAL: wings level, straight on
            self._route_items = []
        self.send_heartbeat()
        return True

    # --------------------------------------------------------------------- navigation

    def _follow(self, points: list[tuple[float, float]]) -> None:
        st = self.vehicle.state
        pts = [(st.x, st.y), *points]
        self.vehicle.follow(WaypointPath(np.array(pts, dtype=float), max(st.speed, 1e-3) or 1.0))

    def _fly_to_target(self) -> None:
        self._route_items = []
        if self.guided_target is not None:
            self._follow([self.guided_target])

    def _on_mission_stored(self, items: tuple[MissionItem, ...]) -> None:
        self.missions.current = 1 if (self.cfg.home_item and len(items) > 1) else 0
        if self.mode == MODE_AUTO:
            self._start_route()

    def _on_set_current(self, seq: int) -> None:
        if self.cfg.home_item and seq == 0 and len(self.missions.mission) > 1:
            self.missions.current = 1  # home is not flown
        if self.mode == MODE_AUTO:
            self._start_route()

    def _flyable_items(self) -> tuple[MissionItem, ...]:
        items = self.missions.mission
        return items[1:] if self.cfg.home_item else items

    def _start_route(self) -> None:
        """Fly the mission from the current item on (module docstring, "Missions")."""
        items = self.missions.mission
        seq = self.missions.current
        if self.cfg.home_item and seq == 0:
            seq = 1
        points: list[tuple[float, float]] = []
        route: list[list[int]] = []  # the mission seqs that each point of the path reaches
        heights: list[float] = []
        st = self.vehicle.state
        last = (st.x, st.y)
        instantly: list[int] = []
        dos: dict[int, list[int]] = {}
        while seq < len(items):
            it = items[seq]
            cmd = it.command
            if cmd == MAV_CMD_DO_CHANGE_SPEED:
                # AP_Mission runs a DO item once the NAV item before it has started
                dos.setdefault(max(len(route) - 1, 0), []).append(seq)
            elif cmd == MAV_CMD_NAV_TAKEOFF:
                if route:
                    break  # a second take-off: the path so far ends here
                h = self._height_of(it.z, it.frame)
                self.height = self.height if h is None else h
                instantly.append(seq)
            elif cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH or (
                cmd in (MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LAND)
                and it.frame in GLOBAL_FRAMES
            ):
                if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH or (
                    cmd == MAV_CMD_NAV_LAND and it.x == 0 and it.y == 0
                ):
                    x, y = self.home_xy
                    h = self.height if cmd == MAV_CMD_NAV_RETURN_TO_LAUNCH else 0.0
                else:
                    x, y, _ = self.geo.to_local(it.x, it.y)
                    h = self._height_of(it.z, it.frame)
                    h = self.height if h is None else h
                if math.hypot(x - last[0], y - last[1]) > 1e-3:
                    points.append((float(x), float(y)))
                    route.append([seq])
                    heights.append(h)
                    last = (x, y)
                elif route:
                    route[-1].append(seq)  # the same place: reaching it reaches both
                else:
                    instantly.append(seq)
                if cmd != MAV_CMD_NAV_WAYPOINT:
                    break  # loiter, land and RTL end the path: our aircraft orbit there
            seq += 1
        for s in instantly:
            self._reached(s)
        self._route_items = route
        self._route_heights = heights
        self._route_reached = 0
        self._route_dos = dos
        self._run_dos(0)
        if points:
            self._follow(points)
            self.missions.current = route[0][0]
            self.height = heights[0]
        elif instantly:
            self.missions.current = instantly[-1]
        self.missions.broadcast_current()

    def _progress(self) -> None:
        """Report the mission items reached since the last tick."""
        route = self._route_items
        if self._route_reached >= len(route):
            return
        guidance = getattr(self.vehicle, "guidance", None)
        if guidance is not None:
            done = int(guidance.active_segment)  # legs done: points[1..done] are reached
        else:  # no guidance to ask: a point within the turn radius counts as reached
            done = self._route_reached
            st = self.vehicle.state
            pts = self._route_points()
            while done < len(route):
                wp = pts[done]
                if math.hypot(st.x - wp[0], st.y - wp[1]) > self.cfg.turn_radius:
                    break
                done += 1
        done = min(done, len(route))
        if done <= self._route_reached:
            return
        while self._route_reached < done:
            for seq in route[self._route_reached]:
                self._reached(seq)
            self._route_reached += 1
            self._run_dos(self._route_reached)
        k = min(self._route_reached, len(route) - 1)
        # the next point's first item; after the last one, the last item stays current
        self.missions.current = route[k][0] if self._route_reached < len(route) else route[k][-1]
        self.height = self._route_heights[k]
        self.missions.broadcast_current()

    def _run_dos(self, point: int) -> None:
        """Run the DO items that start with the route's point ``point``."""
        for seq in self._route_dos.pop(point, []):
            it = self.missions.mission[seq]
            self._change_speed(it.param1, it.param2)

    def _change_speed(self, speed_type: float, speed: float) -> None:
        """Plane::do_change_speed: type 0 (airspeed) with a speed > 0 sets the airspeed held."""
        if speed_type == 0 and math.isfinite(speed) and speed > 0.0 and hasattr(
                self.vehicle, "speed_command"):
            self.vehicle.speed_command = float(speed)

    def _route_points(self) -> list[tuple[float, float]]:
        pts = []
        for seqs in self._route_items:
            it = self.missions.mission[seqs[0]]
            if (
                it.command in (MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_CMD_NAV_LAND)
                and it.x == 0
                and it.y == 0
            ):
                pts.append(self.home_xy)
            else:
                x, y, _ = self.geo.to_local(it.x, it.y)
                pts.append((x, y))
        return pts

    def _reached(self, seq: int) -> None:
        self.counts["reached"] += 1
        self.link.send(self._m.mission_item_reached_encode(seq))

    def close(self) -> None:
        self.link.close()


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def _i32(v: float) -> int:
    return max(-(2**31), min(2**31 - 1, round(v))) if math.isfinite(v) else 0


def _i16(v: float) -> int:
    return max(-32768, min(32767, round(v)))


# ----------------------------------------------------------------------------------- CLI


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``ssm serve``."""
    p.add_argument(
        "--vehicle",
        default="dubins",
        help="which aircraft: 'dubins' (default) or 'jsbsim:MODEL' (a model of aircraft/, docs/aircraft.md)",
    )
    p.add_argument(
        "--connect",
        default="udpout:127.0.0.1:14550",
        help="MAVLink connection string (default udpout:127.0.0.1:14550, where a GCS listens)",
    )
    p.add_argument(
        "--origin",
        default=",".join(str(v) for v in _DEFAULT_ORIGIN),
        metavar="LAT,LON,ALT_AMSL[,HEADING_DEG]",
        help="arena origin (south-west corner) and its heading (deg, CCW from east); "
        "default: ArduPilot SITL's home",
    )
    p.add_argument(
        "--start",
        default="0,0,0",
        metavar="X,Y,COURSE_DEG",
        help="start and home position in the arena's local frame (m) and course "
        "(deg, CCW from local x); default 0,0,0",
    )
    p.add_argument("--speed", type=float, default=20.0, help="airspeed, m/s (default 20)")
    p.add_argument("--turn-radius", type=float, default=20.0, help="minimum turn radius, m")
    p.add_argument("--height", type=float, default=100.0, help="flying height above home, m")
    p.add_argument(
        "--speedup", type=float, default=1.0, help="simulated seconds per wall second (default 1)"
    )
    p.add_argument(
        "--rate",
        type=float,
        default=50.0,
        help="GLOBAL_POSITION_INT/ATTITUDE rate, Hz of wall time",
    )
    p.add_argument("--system", type=int, default=1, help="our MAVLink system id (default 1)")
    p.add_argument(
        "--no-home-item",
        action="store_true",
        help="fly mission item 0 too (PX4 style); default: item 0 is home (ArduPilot style)",
    )
    p.add_argument(
        "--item-timeout",
        type=float,
        default=None,
        help="mission upload: seconds to wait for each item before asking again (default: "
        "the firmware's, ArduPilot 1 s, PX4 0.25 s)",
    )
    p.add_argument(
        "--retries", type=int, default=None,
        help="mission upload: re-requests of an item before cancelling (default: the "
        "firmware's, ArduPilot 7 (8 s without an item), PX4 19 (5 s))",
    )
    p.add_argument(
        "--firmware",
        choices=[f.value for f in Firmware],
        default=Firmware.ARDUPILOT.value,
        help="whose mission rules, custom modes and HEARTBEAT to follow (default ardupilot; "
        "mission.firmware cites the source of each rule)",
    )
    p.add_argument("--duration", type=float, default=None, help="stop after this many wall seconds")


def _floats(text: str, what: str, n_min: int, n_max: int) -> list[float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if not (n_min <= len(vals) <= n_max) or not all(math.isfinite(v) for v in vals):
        need = f"{n_min}" if n_min == n_max else f"{n_min} or {n_max}"
        raise ValueError(
            f"{what} = {text!r} is not allowed; allowed: {need} comma-separated numbers"
        )
    return vals


# the ranges of the numeric options: what a MAVLink message can carry and an aircraft fly
# (--height 1e308 overflowed VFR_HUD's float), the scenario's bounds where it has them
_RANGES = {"--speed": (*SPEED_RANGE, "m/s"), "--turn-radius": (0.0, MAX_TURN_RADIUS_M, "m"),
           "--height": (*HEIGHT_RANGE, "m"), "--speedup": (0.001, 10_000.0, "x"),
           "--rate": (0.1, 1000.0, "Hz"), "--item-timeout": (0.001, 3600.0, "s"),
           "--duration": (0.0, 1e9, "s")}


def _check_ranges(args: argparse.Namespace) -> None:
    for option, (lo, hi, unit) in _RANGES.items():
        value = getattr(args, option[2:].replace("-", "_"))
        if value is not None and not lo <= value <= hi:  # NaN fails too
            raise ValueError(f"{option} = {value:g} is not allowed; allowed: {lo:g} to "
                             f"{hi:g} {unit}")


def config_from_args(args: argparse.Namespace) -> ServeConfig:
    """A :class:`ServeConfig` from parsed arguments; one-line ValueErrors on bad input."""
    _check_ranges(args)
    o = _floats(args.origin, "--origin", 3, 4)
    geo = GeoReference(o[0], o[1], o[2], o[3] if len(o) == 4 else 0.0)
    sx, sy, sc = _floats(args.start, "--start", 3, 3)
    if not (abs(sx) <= 1e7 and abs(sy) <= 1e7):
        raise ValueError(f"--start = {args.start!r} is not allowed; allowed: X,Y within "
                         "10,000 km of the origin")
    if args.retries is not None and not 0 <= args.retries <= 1000:
        raise ValueError(f"--retries = {args.retries} is not allowed; allowed: 0..1000")
    if not 1 <= args.system <= 255:
        raise ValueError(f"--system = {args.system} is not allowed; allowed: 1..255")
    return ServeConfig(
        geo=geo,
        start=(sx, sy, math.radians(sc)),
        speed=args.speed,
        turn_radius=args.turn_radius,
        height_m=args.height,
        speedup=args.speedup,
        rate_hz=args.rate,
        system_id=args.system,
        home_item=not (args.no_home_item or args.firmware == Firmware.PX4.value),
        item_timeout_s=args.item_timeout,
        retries=args.retries,
        firmware=Firmware(args.firmware),
    )


def serve(args: argparse.Namespace, make_vehicle: VehicleFactory) -> int:
    """Run ``ssm serve`` with parsed arguments and the composition root's vehicle factory;
    exit code 0, or 2 on bad input."""
    try:
        parse_connection(args.connect)
        cfg = config_from_args(args)
        vehicle = make_vehicle(args.vehicle, cfg)
        aircraft = ServedAircraft(args.connect, vehicle, cfg)
    except (ValueError, ConnectionError) as e:
        print(f"ssm serve: error: {e}", file=sys.stderr)
        return 2
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    host, port = aircraft.link.local_address
    print(f"ready {host} {port}", flush=True)
    try:
        aircraft.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        aircraft.close()
    c = aircraft.counts
    print(
        f"done sim_time={aircraft.sim_time:.3f} messages={c['messages']} commands={c['commands']} "
        f"reached={c['reached']} bad={aircraft.link.bad_messages} "
        f"uploads={aircraft.missions.uploads_completed}",
        flush=True,
    )
    return 0


if __name__ == "__main__":  # the module entry moved with the vehicles' composition (D70)
    sys.exit("python -m mission.serve is gone: run `python -m ssm serve` (or `ssm serve`), "
             "which builds the vehicle")
