"""What ArduPilot and PX4 accept in a mission, and what ArduPilot gives back.

Peers that accept anything hide what a real autopilot refuses (a NaN in the wrong param
made ArduPlane reject every mission the loop sent). These rules are read from the
firmware sources, and each cites the function it follows:

* ArduPilot: ``libraries/AP_Mission/AP_Mission.cpp``, ``AP_Mission::sanity_check_params``,
  ``AP_Mission::mavlink_int_to_mission_cmd`` (upload) and ``mission_cmd_to_mavlink_int``
  (download); the same in ArduPlane 4.1 and in ArduPilot master of 2025.
* PX4: ``src/modules/mavlink/mavlink_mission.cpp``,
  ``MavlinkMissionManager::parse_mavlink_mission_item``.

:func:`item_result` is the firmware's verdict on one uploaded item (a MAV_MISSION_RESULT;
the upload is aborted with that result on the first refused item). :func:`stored_item`
is what ArduPilot gives back on download, which is not what was sent: NaN params become
0, the acceptance radius an integer below 256, altitudes whole centimetres, `_INT` frames
their float twins. ``ssm serve --firmware`` applies both, so the CI tests see what a real
autopilot would do; the SITL tests (``-m sitl``) check the model against a real ArduPlane.
"""

from __future__ import annotations

import enum
import math

import numpy as np

from mission.items import (
    MAV_FRAME_GLOBAL,
    MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT,
    MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    MAV_FRAME_MISSION,
    MissionItem,
    decode_xy,
)

# MAV_MISSION_RESULT (common.xml)
ACCEPTED = 0
ERROR = 1
UNSUPPORTED_FRAME = 2
UNSUPPORTED = 3
INVALID_PARAM1, INVALID_PARAM2, INVALID_PARAM3, INVALID_PARAM4 = 6, 7, 8, 9
INVALID_PARAM5_X, INVALID_PARAM6_Y, INVALID_PARAM7 = 10, 11, 12
_INVALID_PARAM = (INVALID_PARAM1, INVALID_PARAM2, INVALID_PARAM3, INVALID_PARAM4)

# MAV_CMD (common.xml)
NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME = 16, 17, 18, 19
NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF = 20, 21, 22
NAV_CONTINUE_AND_CHANGE_ALT, NAV_LOITER_TO_ALT = 30, 31
NAV_SPLINE_WAYPOINT, NAV_GUIDED_ENABLE, NAV_DELAY = 82, 92, 93
NAV_VTOL_TAKEOFF, NAV_VTOL_LAND = 84, 85
CONDITION_DELAY, CONDITION_DISTANCE, CONDITION_YAW = 112, 114, 115
DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME = 177, 178, 179
DO_SET_RELAY, DO_REPEAT_RELAY, DO_SET_SERVO, DO_REPEAT_SERVO = 181, 182, 183, 184
DO_LAND_START, DO_GO_AROUND, DO_SET_ROI = 189, 191, 201
DO_SET_CAM_TRIGG_DIST, DO_FENCE_ENABLE = 206, 207
NAV_FENCE_RETURN_POINT = 5000
NAV_FENCE_POLYGON_VERTEX_INCLUSION, NAV_FENCE_POLYGON_VERTEX_EXCLUSION = 5001, 5002
NAV_FENCE_CIRCLE_INCLUSION, NAV_FENCE_CIRCLE_EXCLUSION = 5003, 5004
NAV_RALLY_POINT = 5100
DO_REPOSITION = 192

MAV_AUTOPILOT_ARDUPILOTMEGA, MAV_AUTOPILOT_PX4 = 3, 12  # MAV_AUTOPILOT
LOCATION_ALT_MAX_M = 83000.0  # AP_Common/Location.h: the largest altitude a Location holds


class Firmware(enum.Enum):
    """The autopilot whose rules apply."""

    ARDUPILOT = "ardupilot"
    PX4 = "px4"

    @classmethod
    def parse(cls, text: str) -> Firmware:
        """``"ardupilot"`` / ``"px4"`` -> Firmware, with a one-line error otherwise."""
        try:
            return cls(text)
        except ValueError:
            raise ValueError(
                f"firmware = {text!r} is not allowed; allowed: 'ardupilot', 'px4'"
            ) from None

    @classmethod
    def of_autopilot(cls, mav_autopilot: int) -> Firmware:
        """The rules for a HEARTBEAT's ``autopilot`` (PX4's for MAV_AUTOPILOT_PX4, else ArduPilot's)."""
        return cls.PX4 if mav_autopilot == MAV_AUTOPILOT_PX4 else cls.ARDUPILOT


# --- ArduPilot ------------------------------------------------------------------------------

# AP_Mission::sanity_check_params: the params (0-based) that may be NaN, per command; every
# other param of every command must be a number, and no param may be infinite.
_ARDUPILOT_NAN_OK = {
    NAV_WAYPOINT: frozenset({3}),
    NAV_LAND: frozenset({3}),
    NAV_TAKEOFF: frozenset({3}),
    NAV_VTOL_TAKEOFF: frozenset({3}),
    NAV_VTOL_LAND: frozenset({2, 3}),
}

# AP_Mission::mavlink_int_to_mission_cmd's switch (the commands a fixed wing can store;
# anything else is MAV_MISSION_UNSUPPORTED, and NAV_SPLINE_WAYPOINT is refused by ArduPlane).
_ARDUPILOT_COMMANDS = frozenset(
    {
        NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME,
        NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF, NAV_CONTINUE_AND_CHANGE_ALT,
        NAV_LOITER_TO_ALT, NAV_GUIDED_ENABLE, NAV_DELAY, NAV_VTOL_TAKEOFF, NAV_VTOL_LAND,
        CONDITION_DELAY, CONDITION_DISTANCE, CONDITION_YAW, DO_JUMP, DO_CHANGE_SPEED,
        DO_SET_HOME, DO_SET_RELAY, DO_REPEAT_RELAY, DO_SET_SERVO, DO_REPEAT_SERVO,
        DO_LAND_START, DO_GO_AROUND, DO_SET_ROI, DO_SET_CAM_TRIGG_DIST, DO_FENCE_ENABLE,
    }
)  # fmt: skip

# AP_Mission::stored_in_location: the commands whose x/y/z are a checked, stored Location.
_ARDUPILOT_LOCATION = frozenset(
    {
        NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_LAND,
        NAV_TAKEOFF, NAV_CONTINUE_AND_CHANGE_ALT, NAV_LOITER_TO_ALT, NAV_SPLINE_WAYPOINT,
        NAV_GUIDED_ENABLE, DO_SET_HOME, DO_LAND_START, DO_GO_AROUND, DO_SET_ROI,
        NAV_VTOL_TAKEOFF, NAV_VTOL_LAND,
    }
)  # fmt: skip

# The frames mavlink_int_to_mission_cmd accepts for a Location (MISSION is taken as AMSL).
_ARDUPILOT_ABSOLUTE = frozenset({MAV_FRAME_MISSION, MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT})
_ARDUPILOT_RELATIVE = frozenset({MAV_FRAME_GLOBAL_RELATIVE_ALT, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT})
_TERRAIN = frozenset({MAV_FRAME_GLOBAL_TERRAIN_ALT, MAV_FRAME_GLOBAL_TERRAIN_ALT_INT})


def _params(item: MissionItem) -> tuple[float, float, float, float]:
    return (item.param1, item.param2, item.param3, item.param4)


# NaNs that sanity_check_params lets through but the conversion then reads: ArduPlane 4.1's
# mavlink_int_to_mission_cmd sets NAV_LAND's loiter_ccw = is_negative(param4), and its SITL
# dies on the NaN comparison ("Floating point exception", seen on our SITL); newer
# ArduPilot tests isnan() first. We refuse them as the firmware should.
_ARDUPILOT_NAN_HAZARD = {NAV_LAND: frozenset({3})}


def _ardupilot_result(item: MissionItem) -> int:
    nan_ok = _ARDUPILOT_NAN_OK.get(item.command, frozenset()) - _ARDUPILOT_NAN_HAZARD.get(
        item.command, frozenset())
    for i, v in enumerate(_params(item)):
        if math.isinf(v) or (math.isnan(v) and i not in nan_ok):
            return _INVALID_PARAM[i]
    if item.command not in _ARDUPILOT_COMMANDS:
        return UNSUPPORTED
    if item.command in _ARDUPILOT_LOCATION:
        # check_lat / check_lng on the wire's degE7 integers
        if not abs(item.x_int) <= 90 * 10**7:
            return INVALID_PARAM5_X
        if not abs(item.y_int) <= 180 * 10**7:
            return INVALID_PARAM6_Y
        if math.isnan(item.z) or abs(item.z) >= LOCATION_ALT_MAX_M:
            return INVALID_PARAM7
        if item.frame not in _ARDUPILOT_ABSOLUTE | _ARDUPILOT_RELATIVE | _TERRAIN:
            return UNSUPPORTED_FRAME
    return ACCEPTED


def _u8(v: float) -> int:
    # C's float -> uint16_t, then MIN(0xFF, ...), as mavlink_int_to_mission_cmd does
    return min(255, int(v) % 0x10000)


def _u16(v: float) -> int:
    return int(v) % 0x10000


def stored_item(item: MissionItem) -> MissionItem:
    """The item as ArduPlane returns it on download (mission_cmd_to_mavlink_int).

    Only the commands this project sends are modelled exactly (WAYPOINT, LOITER_UNLIM,
    RETURN_TO_LAUNCH, LAND, TAKEOFF, DO_CHANGE_SPEED, DO_LAND_START); others come back with
    their params as sent. ``item`` must be one ArduPilot accepts (:func:`item_result`).
    """
    p = [0.0, 0.0, 0.0, 0.0]
    c = item.command
    if c == NAV_WAYPOINT:
        # ArduPlane packs acceptance and pass radius into one uint16: whole metres, <= 255.
        p[1], p[2] = _u8(item.param2), _u8(item.param3)
    elif c == NAV_LOITER_UNLIM:
        r = _u16(abs(item.param3))
        p[2] = -float(r) if item.param3 < 0 else float(r)
    elif c == NAV_LAND:
        p[0] = float(_u16(item.param1))
        p[3] = -1.0 if (not math.isnan(item.param4) and item.param4 < 0) else 1.0
    elif c == NAV_TAKEOFF:
        p[0] = float(_u16(item.param1))
    elif c == DO_CHANGE_SPEED:
        p[0] = float(int(item.param1) & 0xFF)
        p[1] = item.param2
        p[2] = item.param3
    elif c in (NAV_RETURN_TO_LAUNCH, DO_LAND_START):
        pass
    else:
        p = list(_params(item))
    if c in _ARDUPILOT_LOCATION:
        # Location.alt is int32 centimetres (packet.z * 100.0f, truncated); back as alt * 0.01f.
        z = float(np.float32(np.float32(int(np.float32(item.z) * np.float32(100.0))) * np.float32(0.01)))
        if item.frame in _ARDUPILOT_RELATIVE:
            frame = MAV_FRAME_GLOBAL_RELATIVE_ALT
        elif item.frame in _TERRAIN:
            frame = MAV_FRAME_GLOBAL_TERRAIN_ALT
        else:
            frame = MAV_FRAME_GLOBAL
        x, y = decode_xy(MAV_FRAME_GLOBAL, item.x_int, item.y_int)
    else:
        frame, x, y, z = MAV_FRAME_GLOBAL, 0.0, 0.0, 0.0
    return MissionItem(item.seq, frame, c, item.current, item.autocontinue, *p, x, y, z)


# --- PX4 ------------------------------------------------------------------------------------

# parse_mavlink_mission_item: the commands with a global coordinate ...
_PX4_GLOBAL_COMMANDS = frozenset(
    {
        NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TIME, NAV_LAND, NAV_TAKEOFF,
        NAV_LOITER_TO_ALT, DO_SET_ROI, NAV_VTOL_TAKEOFF, NAV_VTOL_LAND, NAV_FENCE_RETURN_POINT,
        NAV_FENCE_POLYGON_VERTEX_INCLUSION, NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
        NAV_FENCE_CIRCLE_INCLUSION, NAV_FENCE_CIRCLE_EXCLUSION, NAV_RALLY_POINT,
        195,  # DO_SET_ROI_LOCATION
        4501,  # CONDITION_GATE
    }
)  # fmt: skip
# ... and those in MAV_FRAME_MISSION (the ones this project may send, and a few more).
_PX4_MISSION_COMMANDS = frozenset(
    {
        DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME, DO_LAND_START, NAV_DELAY,
        NAV_RETURN_TO_LAUNCH, CONDITION_DELAY, CONDITION_DISTANCE, DO_SET_CAM_TRIGG_DIST,
        DO_SET_ROI, 3000,  # DO_VTOL_TRANSITION
    }
)  # fmt: skip
_PX4_GLOBAL_FRAMES = frozenset(
    {
        MAV_FRAME_GLOBAL,
        MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MAV_FRAME_GLOBAL_INT,
        MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    }
)


def _px4_result(item: MissionItem) -> int:
    if item.frame in _PX4_GLOBAL_FRAMES:
        return ACCEPTED if item.command in _PX4_GLOBAL_COMMANDS else UNSUPPORTED
    if item.frame == MAV_FRAME_MISSION:
        return ACCEPTED if item.command in _PX4_MISSION_COMMANDS else UNSUPPORTED
    return UNSUPPORTED_FRAME


# --- fence and rally points -----------------------------------------------------------------

MISSION, FENCE, RALLY = 0, 1, 2  # MAV_MISSION_TYPE
_FENCE_COMMANDS = frozenset({
    NAV_FENCE_RETURN_POINT, NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    NAV_FENCE_POLYGON_VERTEX_EXCLUSION, NAV_FENCE_CIRCLE_INCLUSION, NAV_FENCE_CIRCLE_EXCLUSION,
})  # fmt: skip
_GLOBAL_FRAMES_ALL = _ARDUPILOT_ABSOLUTE - {MAV_FRAME_MISSION} | _ARDUPILOT_RELATIVE | _TERRAIN


def _fence_result(item: MissionItem, firmware: Firmware) -> int:
    # ArduPilot: MissionItemProtocol_Fence's convert_MISSION_ITEM_INT_to_AC_PolyFenceItem
    # (any global frame, the five fence commands); PX4: parse_mavlink_mission_item
    frames = _GLOBAL_FRAMES_ALL if firmware is Firmware.ARDUPILOT else _PX4_GLOBAL_FRAMES
    if item.frame not in frames:
        return UNSUPPORTED_FRAME
    if item.command not in _FENCE_COMMANDS:
        return UNSUPPORTED
    if not all(math.isfinite(v) for v in _params(item)):
        return INVALID_PARAM1
    return ACCEPTED


def _rally_result(item: MissionItem, firmware: Firmware) -> int:
    # ArduPilot: MissionItemProtocol_Rally's convert_MISSION_ITEM_INT_to_RallyLocation
    # (relative frames only, the altitude an int16 of metres)
    if item.command != NAV_RALLY_POINT:
        return UNSUPPORTED
    if firmware is Firmware.ARDUPILOT:
        if item.frame not in _ARDUPILOT_RELATIVE:
            return UNSUPPORTED_FRAME
        if not -32768 <= item.z <= 32767:
            return INVALID_PARAM7
    elif item.frame not in _PX4_GLOBAL_FRAMES:
        return UNSUPPORTED_FRAME
    return ACCEPTED


def stored_fence_item(item: MissionItem) -> MissionItem:
    """A fence item as current ArduPilot gives it back: the command, param1 (vertex count or
    radius, whole numbers), the position, no altitude, autocontinue 0
    (MissionItemProtocol_Fence::get_item). ArduPlane 4.1 has no fence over the mission
    protocol (its geofence is the older FENCE_POINT one): it answers MISSION_COUNT of a
    fence with MAV_MISSION_UNSUPPORTED."""
    return MissionItem(item.seq, MAV_FRAME_GLOBAL, item.command, item.current, 0,
                       float(int(item.param1)), x=item.x, y=item.y, z=0.0)  # fmt: skip


def stored_rally_item(item: MissionItem) -> MissionItem:
    """A rally point as ArduPilot gives it back: relative altitude in whole metres
    (RallyLocation.alt is an int16), autocontinue 0 (MissionItemProtocol_Rally::get_item
    leaves it unset; seen on ArduPlane 4.1 SITL)."""
    return MissionItem(item.seq, MAV_FRAME_GLOBAL_RELATIVE_ALT, NAV_RALLY_POINT, item.current,
                       0, x=item.x, y=item.y, z=float(int(item.z)))  # fmt: skip


def stored(item: MissionItem, mission_type: int = MISSION) -> MissionItem:
    """What ArduPilot gives back for ``item`` of ``mission_type``."""
    if mission_type == FENCE:
        return stored_fence_item(item)
    if mission_type == RALLY:
        return stored_rally_item(item)
    return stored_item(item)


# --- both -----------------------------------------------------------------------------------


def item_result(item: MissionItem, firmware: Firmware, mission_type: int = MISSION) -> int:
    """The MAV_MISSION_RESULT ``firmware`` answers an uploaded ``item`` of ``mission_type``
    (MISSION 0, FENCE 1, RALLY 2) with (0: accepted)."""
    if mission_type == FENCE:
        return _fence_result(item, firmware)
    if mission_type == RALLY:
        return _rally_result(item, firmware)
    return _ardupilot_result(item) if firmware is Firmware.ARDUPILOT else _px4_result(item)


def first_refusal(items, firmware: Firmware, mission_type: int = MISSION
                  ) -> tuple[int, int] | None:
    """``(seq, MAV_MISSION_RESULT)`` of the first item ``firmware`` refuses, or None."""
    for it in items:
        r = item_result(it, firmware, mission_type)
        if r != ACCEPTED:
            return it.seq, r
    return None


def reposition_problem(param4: float, firmware: Firmware) -> str | None:
    """Why ``firmware`` cannot take a MAV_CMD_DO_REPOSITION with this param4, or None.

    ArduPlane (GCS_MAVLINK_Plane::handle_command_int_do_reposition) reads param4 as the
    loiter direction with ``is_zero(param4)``: NaN crashes the SITL (floating point
    exception) and on hardware means counter-clockwise. PX4 takes NaN as "keep the yaw".
    """
    if firmware is Firmware.ARDUPILOT and not math.isfinite(param4):
        return (
            f"MAV_CMD_DO_REPOSITION param4 = {param4!r}: ArduPlane reads it as the loiter "
            "direction (0 clockwise, else counter-clockwise) and its SITL crashes on NaN"
        )
    return None


def ardupilot_home_item(home: tuple[float, float, float]) -> MissionItem:
    """Item 0 of an ArduPilot download: its home (lat, lon, AMSL), MAV_FRAME_GLOBAL.

    AP_Mission::read_cmd_from_storage answers index 0 with the AHRS home whatever was
    uploaded there; the altitude goes through Location's whole centimetres.
    """
    lat, lon, alt = home
    probe = MissionItem(0, MAV_FRAME_GLOBAL, NAV_WAYPOINT, x=lat, y=lon, z=alt)
    return stored_item(probe)


def ardupilot_readback(
    items, home: tuple[float, float, float] | None
) -> tuple[MissionItem, ...]:
    """What a download from ArduPilot gives back after an upload of ``items`` (all accepted).

    With ``home`` (ArduPilot's convention, item 0 is home) item 0 is that home.
    """
    out = [stored_item(it) for it in items]
    if home is not None and out:
        out[0] = ardupilot_home_item(home)
    return tuple(out)
