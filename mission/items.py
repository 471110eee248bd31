"""Mission items and missions: the data every file format and the link exchange.

A :class:`MissionItem` carries exactly the fields of MAVLink's MISSION_ITEM_INT
(https://mavlink.io/en/messages/common.html#MISSION_ITEM_INT) except addressing:
``seq, frame, command, current, autocontinue, param1..param4, x, y, z``.
``x``/``y`` are held in the frame's natural unit -- latitude/longitude in degrees for global
frames, metres for local frames, the raw integer for MAV_FRAME_MISSION -- and are encoded to
the message's int32 fields by :func:`encode_xy` (degrees * 1e7, metres * 1e4, as is), as the
mission protocol's "Frames & Positional Information" section prescribes.

Every value is stored *at wire precision* on construction: params and ``z`` as float32
(the message's type), ``x``/``y`` on the int32 grid of their frame. What you build is then
exactly what a vehicle receives and what a download gives back, so round trips compare with
``==``. NaN params (MAVLink's "unset", e.g. yaw of a waypoint) compare equal to each other.

A :class:`Mission` is the ordered list of items that is uploaded (``seq`` 0..n-1) plus the
planned home position. ``home_item`` says whether ``items[0]`` *is* that home, which is
ArduPilot's convention (its mission item 0 is home) and the convention of QGC WPL files.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from flight.geo import check_lat_lon

# --- MAVLink constants (common.xml) used by this package ---------------------------------
# Spelled out so that the data model does not import a dialect; tests check them against
# pymavlink's values.
MAV_FRAME_GLOBAL = 0
MAV_FRAME_MISSION = 2
MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6
MAV_FRAME_GLOBAL_TERRAIN_ALT = 10
MAV_FRAME_GLOBAL_TERRAIN_ALT_INT = 11

MAV_CMD_NAV_WAYPOINT = 16
MAV_CMD_NAV_LOITER_UNLIM = 17
MAV_CMD_NAV_RETURN_TO_LAUNCH = 20
MAV_CMD_NAV_LAND = 21
MAV_CMD_NAV_TAKEOFF = 22
MAV_CMD_DO_CHANGE_SPEED = 178
MAV_CMD_DO_LAND_START = 189
MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION = 5001
MAV_CMD_NAV_RALLY_POINT = 5100

# Frames whose x/y are latitude/longitude. The spec asks for the _INT variants in
# MISSION_ITEM_INT; the float variants are still met in files, and ArduPilot, PX4 and QGC
# all treat their x/y as degrees * 1e7 there too, so they encode the same way.
GLOBAL_FRAMES = frozenset(
    {
        MAV_FRAME_GLOBAL,
        MAV_FRAME_GLOBAL_RELATIVE_ALT,
        MAV_FRAME_GLOBAL_INT,
        MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT,
        MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)
AMSL_FRAMES = frozenset({MAV_FRAME_GLOBAL, MAV_FRAME_GLOBAL_INT})
# Local frames (MAV_FRAME_LOCAL_NED, LOCAL_ENU, LOCAL_OFFSET_NED, BODY_NED, BODY_OFFSET_NED,
# BODY_FRD, LOCAL_FRD, LOCAL_FLU): x/y are metres, sent as metres * 1e4.
LOCAL_FRAMES = frozenset({1, 4, 7, 8, 9, 12, 20, 21})

# Commands whose x/y/z are a position (they need a global frame and a real coordinate).
POSITIONAL_COMMANDS = frozenset(
    {MAV_CMD_NAV_WAYPOINT, MAV_CMD_NAV_LOITER_UNLIM, MAV_CMD_NAV_LAND, MAV_CMD_NAV_TAKEOFF}
)

MAX_ITEMS = 65535  # seq and count are uint16 in the mission protocol
_INT32 = (-(2**31), 2**31 - 1)


def _f32(v: float) -> float:
    """``v`` rounded to float32, the type of MISSION_ITEM_INT's params and z."""
    return float(np.float32(v))


def xy_scale(frame: int) -> float:
    """Factor from the natural unit of x/y in ``frame`` to MISSION_ITEM_INT's int32 fields."""
    if frame in GLOBAL_FRAMES:
        return 1e7
    if frame in LOCAL_FRAMES:
        return 1e4
    return 1.0


def encode_xy(frame: int, x: float, y: float) -> tuple[int, int]:
    """x/y in the frame's natural unit -> MISSION_ITEM_INT's int32 x, y."""
    k = xy_scale(frame)
    return round(x * k), round(y * k)


def decode_xy(frame: int, x: int, y: int) -> tuple[float, float]:
    """MISSION_ITEM_INT's int32 x, y -> the frame's natural unit."""
    k = xy_scale(frame)
    return int(x) / k, int(y) / k


def _nan_eq(a: float, b: float) -> bool:
    return a == b or (
        isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    )


@dataclass(frozen=True, eq=False)
class MissionItem:
    """One mission item, the fields of MISSION_ITEM_INT at wire precision (module docstring)."""

    seq: int
    frame: int
    command: int
    current: int = 0
    autocontinue: int = 1
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0

    def __post_init__(self) -> None:
        for name, lo, hi in (
            ("seq", 0, MAX_ITEMS - 1),
            ("frame", 0, 255),
            ("command", 0, 65535),
            ("current", 0, 1),
            ("autocontinue", 0, 1),
        ):
            v = getattr(self, name)
            if isinstance(v, bool):
                v = int(v)
            if not (isinstance(v, (int, np.integer)) and lo <= v <= hi):
                raise ValueError(
                    f"mission item {name} must be an integer in [{lo}, {hi}]; got {v!r}"
                )
            object.__setattr__(self, name, int(v))
        for name in ("param1", "param2", "param3", "param4", "z"):
            v = getattr(self, name)
            # NaN is MAVLink's "unset"; an infinity is never meant.
            if not isinstance(v, (int, float, np.floating, np.integer)) or math.isinf(v):
                raise ValueError(
                    f"mission item {self.seq} {name} must be a finite number or NaN; got {v!r}"
                )
            object.__setattr__(self, name, _f32(float(v)))
        for name in ("x", "y"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v)):
                raise ValueError(
                    f"mission item {self.seq} {name} must be a finite number; got {v!r}"
                )
        if self.frame in GLOBAL_FRAMES:
            check_lat_lon(self.x, self.y, f"mission item {self.seq}")
            if math.isnan(self.z):
                raise ValueError(
                    f"mission item {self.seq} z (altitude) must be a finite number in a global frame; got nan"
                )
        xi, yi = encode_xy(self.frame, self.x, self.y)
        for name, v in (("x", xi), ("y", yi)):
            if not _INT32[0] <= v <= _INT32[1]:
                raise ValueError(
                    f"mission item {self.seq} {name} does not fit MISSION_ITEM_INT's int32 "
                    f"after scaling by {xy_scale(self.frame):g}; got {getattr(self, name)!r}"
                )
        x, y = decode_xy(self.frame, xi, yi)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "y", y)

    # --- comparison (NaN params are equal: they all mean "unset") ---------------------------

    def astuple(self) -> tuple:
        return tuple(getattr(self, f.name) for f in fields(self))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, MissionItem):
            return NotImplemented
        return all(_nan_eq(a, b) for a, b in zip(self.astuple(), other.astuple(), strict=True))

    def __hash__(self) -> int:
        return hash(
            tuple("nan" if isinstance(v, float) and math.isnan(v) else v for v in self.astuple())
        )

    # --- wire form ----------------------------------------------------------------------------

    @property
    def x_int(self) -> int:
        """``x`` as sent in MISSION_ITEM_INT."""
        return encode_xy(self.frame, self.x, self.y)[0]

    @property
    def y_int(self) -> int:
        """``y`` as sent in MISSION_ITEM_INT."""
        return encode_xy(self.frame, self.x, self.y)[1]

    def wire_fields(self) -> dict[str, float | int]:
        """The MISSION_ITEM_INT fields (without addressing and mission_type)."""
        return {
            "seq": self.seq,
            "frame": self.frame,
            "command": self.command,
            "current": self.current,
            "autocontinue": self.autocontinue,
            "param1": self.param1,
            "param2": self.param2,
            "param3": self.param3,
            "param4": self.param4,
            "x": self.x_int,
            "y": self.y_int,
            "z": self.z,
        }

    @classmethod
    def from_wire(
        cls,
        seq: int,
        frame: int,
        command: int,
        current: int,
        autocontinue: int,
        param1: float,
        param2: float,
        param3: float,
        param4: float,
        x: int,
        y: int,
        z: float,
    ) -> MissionItem:
        """Build an item from MISSION_ITEM_INT field values (int32 x/y)."""
        xd, yd = decode_xy(frame, x, y)
        return cls(
            seq, frame, command, current, autocontinue, param1, param2, param3, param4, xd, yd, z
        )

    def encode_int(self, mav, system: int, component: int, seq: int, current: int,
                   mission_type: int = 0):
        """This item as a MISSION_ITEM_INT message (int32 x/y) for ``mav`` (a pymavlink
        ``MAVLink`` object) to (``system``, ``component``), numbered ``seq``."""
        return mav.mission_item_int_encode(
            system, component, seq, self.frame, self.command, current, self.autocontinue,
            self.param1, self.param2, self.param3, self.param4, self.x_int, self.y_int, self.z,
            mission_type)

    @classmethod
    def from_message(cls, msg) -> MissionItem:
        """An item from a received MISSION_ITEM_INT (int32 x/y, scaled) or the deprecated
        MISSION_ITEM (float x/y, degrees for global frames); ValueError if invalid."""
        values = (msg.seq, msg.frame, msg.command, msg.current, msg.autocontinue, msg.param1,
                  msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
        if msg.get_type() == "MISSION_ITEM_INT":
            return cls.from_wire(*values)
        return cls(*values)

    def with_seq(self, seq: int, current: int | None = None) -> MissionItem:
        """A copy renumbered to ``seq`` (and with ``current`` if given)."""
        vals = dict(zip([f.name for f in fields(self)], self.astuple(), strict=True))
        vals["seq"] = seq
        if current is not None:
            vals["current"] = current
        return MissionItem(**vals)


def make_home_item(lat: float, lon: float, alt_amsl: float) -> MissionItem:
    """The home position as mission item 0, the way ArduPilot and QGC WPL files hold it:
    a NAV_WAYPOINT in MAV_FRAME_GLOBAL_INT (altitude AMSL) marked current."""
    return MissionItem(
        0,
        MAV_FRAME_GLOBAL_INT,
        MAV_CMD_NAV_WAYPOINT,
        current=1,
        autocontinue=1,
        x=lat,
        y=lon,
        z=alt_amsl,
    )


@dataclass(frozen=True)
class Mission:
    """An ordered mission (``items[i].seq == i``) and its planned home.

    ``home`` is (lat, lon, alt_amsl) of the planned home or ``None`` if unknown; when
    ``home_item`` is true ``items[0]`` is that home (ArduPilot's convention) and ``home`` is
    always taken from it, so the two cannot disagree.
    """

    items: tuple[MissionItem, ...]
    home: tuple[float, float, float] | None = None
    home_item: bool = False

    def __post_init__(self) -> None:
        items = tuple(self.items)
        if len(items) > MAX_ITEMS:
            raise ValueError(
                f"a mission holds at most {MAX_ITEMS} items (uint16 count); got {len(items)}"
            )
        for i, it in enumerate(items):
            if not isinstance(it, MissionItem):
                raise ValueError(f"mission item {i} must be a MissionItem; got {type(it).__name__}")
            if it.seq != i:
                raise ValueError(
                    f"mission item {i} has seq {it.seq}; seq must run 0..{len(items) - 1} in order"
                )
        object.__setattr__(self, "items", items)
        if self.home_item:
            if not items:
                raise ValueError("home_item is set but the mission has no items")
            h = items[0]
            if h.frame not in AMSL_FRAMES:
                raise ValueError(
                    f"home item 0 must be in an AMSL frame (MAV_FRAME_GLOBAL_INT); got frame {h.frame}"
                )
            object.__setattr__(self, "home", (h.x, h.y, h.z))
        if self.home is not None:
            lat, lon, alt = (float(v) for v in self.home)
            check_lat_lon(lat, lon, "mission home")
            if not math.isfinite(alt):
                raise ValueError(
                    f"mission home altitude must be a finite number of metres; got {alt!r}"
                )
            object.__setattr__(self, "home", (lat, lon, alt))

    def __len__(self) -> int:
        return len(self.items)

    @property
    def body(self) -> tuple[MissionItem, ...]:
        """The items after the home item (all items if there is none)."""
        return self.items[1:] if self.home_item else self.items

    @classmethod
    def from_body(cls, body, home: tuple[float, float, float] | None, home_item: bool) -> Mission:
        """Number ``body`` items after an optional home item 0 made from ``home``."""
        items: list[MissionItem] = []
        if home_item:
            if home is None:
                raise ValueError("a home item needs a home position; got none")
            items.append(make_home_item(*home))
        for it in body:
            items.append(it.with_seq(len(items), current=0 if items else it.current))
        return cls(tuple(items), home=home, home_item=home_item)
