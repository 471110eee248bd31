"""The parameter protocol of ``ssm serve`` (https://mavlink.io/en/services/parameter.html):
a small parameter set a ground station can list, read and, where it means something, set.

A ground station such as QGroundControl downloads every parameter before it shows the
vehicle (PARAM_REQUEST_LIST, then waits for ``param_count`` PARAM_VALUEs), so even a
simulated aircraft must answer. The names are the emulated firmware's:

============================  =================  =====================================
ArduPilot                     PX4                what it is
============================  =================  =====================================
SYSID_THISMAV (read-only)     MAV_SYS_ID         our MAVLink system id
TRIM_ARSPD_CM (read-only)     FW_AIRSPD_TRIM     the airspeed it flies (cm/s; PX4 m/s)
LIM_ROLL_CD (read-only)       FW_R_LIM           the bank of its tightest turn (cdeg; deg)
WP_LOITER_RAD (read-only)     NAV_LOITER_RAD     the radius it orbits at (m)
SIM_SPEEDUP                   SIM_SPEEDUP        simulated seconds per wall second
============================  =================  =====================================

Setting a read-only parameter is refused as ArduPilot refuses one (a STATUSTEXT, and the
PARAM_VALUE of the value it keeps); an unknown name gets no answer, as on ArduPilot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from flight.guidance import STANDARD_GRAVITY
from mission.firmware import Firmware

REAL32 = mavlink2.MAV_PARAM_TYPE_REAL32
INT32 = mavlink2.MAV_PARAM_TYPE_INT32


@dataclass(frozen=True)
class Param:
    ardupilot: str
    px4: str
    kind: int
    writable: bool = False
    low: float = -math.inf
    high: float = math.inf


PARAMS = (
    Param("SYSID_THISMAV", "MAV_SYS_ID", INT32),
    Param("TRIM_ARSPD_CM", "FW_AIRSPD_TRIM", REAL32),
    Param("LIM_ROLL_CD", "FW_R_LIM", REAL32),
    Param("WP_LOITER_RAD", "NAV_LOITER_RAD", REAL32),
    Param("SIM_SPEEDUP", "SIM_SPEEDUP", REAL32, writable=True, low=0.01, high=1000.0),
)


class ParameterServer:
    """Answers PARAM_REQUEST_LIST / _READ and PARAM_SET for a :class:`mission.serve.ServedAircraft`."""

    def __init__(self, aircraft) -> None:
        self.aircraft = aircraft
        self.firmware = aircraft.cfg.firmware

    def name(self, p: Param) -> str:
        return p.px4 if self.firmware is Firmware.PX4 else p.ardupilot

    def value(self, p: Param) -> float:
        a = self.aircraft
        px4 = self.firmware is Firmware.PX4
        if p.ardupilot == "SYSID_THISMAV":
            return float(a.cfg.system_id)
        if p.ardupilot == "TRIM_ARSPD_CM":
            return a.cfg.speed if px4 else 100.0 * a.cfg.speed
        if p.ardupilot == "LIM_ROLL_CD":
            bank = math.degrees(math.atan(a.cfg.speed**2 / (STANDARD_GRAVITY * a.cfg.turn_radius)))
            return bank if px4 else 100.0 * bank
        if p.ardupilot == "WP_LOITER_RAD":
            params = getattr(a.vehicle, "params", None)
            return float(getattr(params, "loiter_radius", 2.0 * a.cfg.turn_radius))
        return float(a.speedup)

    def handle(self, msg) -> bool:
        """Act on a parameter message; False if ``msg`` is none of them."""
        kind = msg.get_type()
        if kind == "PARAM_REQUEST_LIST":
            for i, p in enumerate(PARAMS):
                self._send(p, i)
        elif kind == "PARAM_REQUEST_READ":
            p, i = self._find(msg.param_id, msg.param_index)
            if p is not None:
                self._send(p, i)
        elif kind == "PARAM_SET":
            p, i = self._find(msg.param_id, -1)
            if p is None:
                return True
            v = float(msg.param_value)
            if not p.writable:
                self.aircraft._status(mavlink2.MAV_SEVERITY_WARNING,
                                      f"Param write denied ({self.name(p)})")
            elif math.isfinite(v) and p.low <= v <= p.high:
                self._set(p, v)
            else:
                self.aircraft._status(mavlink2.MAV_SEVERITY_WARNING,
                                      f"{self.name(p)} out of range [{p.low:g}, {p.high:g}]")
            self._send(p, i)
        else:
            return False
        return True

    def _find(self, param_id, index: int) -> tuple[Param | None, int]:
        name = param_id.decode() if isinstance(param_id, bytes) else str(param_id)
        name = name.rstrip("\x00")
        if index is not None and index >= 0:
            return (PARAMS[index], index) if index < len(PARAMS) else (None, -1)
        for i, p in enumerate(PARAMS):
            if self.name(p) == name:
                return p, i
        return None, -1

    def _set(self, p: Param, v: float) -> None:
        if p.ardupilot == "SIM_SPEEDUP":
            self.aircraft.set_speedup(v)

    def _send(self, p: Param, index: int) -> None:
        m = self.aircraft.link.mav
        self.aircraft.link.send(m.param_value_encode(
            self.name(p).encode(), self.value(p), p.kind, len(PARAMS), index))  # fmt: skip
