"""Build a mission from a planned waypoint path.

Item order (https://mavlink.io/en/services/mission.html and the MAV_CMD definitions in
https://mavlink.io/en/messages/common.html#mav_commands):

1. home (optional, item 0: ArduPilot's convention; leave it out for PX4),
2. MAV_CMD_NAV_TAKEOFF to the takeoff height (optional),
3. MAV_CMD_DO_CHANGE_SPEED to the path's speed (optional; a DO command runs as soon as the
   preceding NAV command starts, so the speed is set during the climb),
4. one MAV_CMD_NAV_WAYPOINT per path vertex, param2 = acceptance radius,
5. the end: MAV_CMD_NAV_LOITER_UNLIM over the last vertex, MAV_CMD_NAV_RETURN_TO_LAUNCH, or
   a fixed-wing landing at home: MAV_CMD_DO_LAND_START, a waypoint ``approach_distance_m``
   before home on the landing heading at the flight height, one halfway in at
   ``approach_height_m``, and MAV_CMD_NAV_LAND at home (the autopilot glides down the last
   leg and flares).

Heights are above home (the arena ground at the local origin unless ``home_xy`` moves it);
:class:`~flight.geo.AltitudeFrame` picks whether items carry them relative to home
(MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) or as AMSL (MAV_FRAME_GLOBAL_INT).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from flight.geo import AltitudeFrame, GeoReference
from mission.items import (
    MAV_CMD_DO_CHANGE_SPEED,
    MAV_CMD_DO_LAND_START,
    MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION,
    MAV_CMD_NAV_LAND,
    MAV_CMD_NAV_LOITER_UNLIM,
    MAV_CMD_NAV_RALLY_POINT,
    MAV_CMD_NAV_RETURN_TO_LAUNCH,
    MAV_CMD_NAV_TAKEOFF,
    MAV_CMD_NAV_WAYPOINT,
    MAV_FRAME_GLOBAL_INT,
    MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    MAV_FRAME_MISSION,
    Mission,
    MissionItem,
)
from ssm.vehicle import WaypointPath

NAN = float("nan")


class EndAction(enum.Enum):
    """What the vehicle does after the last waypoint."""

    LOITER = "loiter"
    """MAV_CMD_NAV_LOITER_UNLIM over the last waypoint (circle it until told otherwise)."""
    RTL = "rtl"
    """MAV_CMD_NAV_RETURN_TO_LAUNCH."""
    LAND = "land"
    """DO_LAND_START, an approach on ``land_heading_deg`` and MAV_CMD_NAV_LAND at home."""


class SpeedType(enum.IntEnum):
    """param1 of MAV_CMD_DO_CHANGE_SPEED (SPEED_TYPE enum)."""

    AIRSPEED = 0
    GROUNDSPEED = 1


@dataclass(frozen=True)
class MissionOptions:
    """How :func:`build_mission` turns a path into items (module docstring for the order).

    ``acceptance_radius_m`` goes to param2 of each NAV_WAYPOINT; ``loiter_radius_m`` to
    param3 of the final LOITER_UNLIM (positive: clockwise, as MAV_CMD_NAV_LOITER_UNLIM says).
    ``takeoff_pitch_deg`` is NAV_TAKEOFF's param1 (minimum pitch, used by fixed-wings).
    ``include_start`` adds ``path.points[0]`` (where the plan was made) as a waypoint.
    """

    frame: AltitudeFrame = AltitudeFrame.RELATIVE
    home_item: bool = True
    home_xy: tuple[float, float] = (0.0, 0.0)
    takeoff: bool = True
    takeoff_height_m: float | None = None
    takeoff_pitch_deg: float = 15.0
    set_speed: bool = True
    speed_type: SpeedType = SpeedType.AIRSPEED
    acceptance_radius_m: float = 10.0
    include_start: bool = True
    end: EndAction = EndAction.LOITER
    loiter_radius_m: float = 60.0
    land_heading_deg: float = 0.0  # direction of the final approach, CCW from local x
    approach_distance_m: float = 400.0
    approach_height_m: float = 30.0

    def __post_init__(self) -> None:
        if not isinstance(self.frame, AltitudeFrame):
            raise ValueError(
                f"frame must be an AltitudeFrame (RELATIVE or AMSL); got {self.frame!r}"
            )
        if not isinstance(self.end, EndAction):
            raise ValueError(f"end must be an EndAction (LOITER, RTL or LAND); got {self.end!r}")
        _nonneg("acceptance_radius_m", self.acceptance_radius_m)
        _finite("loiter_radius_m", self.loiter_radius_m)
        _finite("takeoff_pitch_deg", self.takeoff_pitch_deg)
        _finite("land_heading_deg", self.land_heading_deg)
        _positive("approach_distance_m", self.approach_distance_m)
        _positive("approach_height_m", self.approach_height_m)
        if self.takeoff_height_m is not None:
            _positive("takeoff_height_m", self.takeoff_height_m)
        hx, hy = self.home_xy
        _finite("home_xy[0]", hx)
        _finite("home_xy[1]", hy)
        try:
            object.__setattr__(self, "speed_type", SpeedType(self.speed_type))
        except ValueError:
            raise ValueError(
                f"speed_type must be 0 (AIRSPEED) or 1 (GROUNDSPEED); got {self.speed_type!r}"
            ) from None


def _finite(name: str, v: float) -> None:
    if not (isinstance(v, (int, float)) and math.isfinite(v)):
        raise ValueError(f"{name} must be a finite number; got {v!r}")


def _nonneg(name: str, v: float) -> None:
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a number >= 0; got {v!r}")


def _positive(name: str, v: float) -> None:
    if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a number > 0; got {v!r}")


def build_mission(
    path: WaypointPath,
    geo: GeoReference,
    height_m: float,
    options: MissionOptions | None = None,
) -> Mission:
    """Mission flying ``path`` (local metres) at ``height_m`` above home, georeferenced by ``geo``."""
    opts = options or MissionOptions()
    _positive("height_m (flight height above home)", height_m)
    frame = opts.frame.mav_frame

    home_lat, home_lon, home_alt = geo.to_geodetic(*opts.home_xy, 0.0)
    # Waypoints fly at a constant height above home. Their lat/lon come from the exact
    # ENU transform; their altitude is the flight height in the chosen frame, not the
    # ENU "up" (which would add the Earth's curvature drop, ~8 cm at 1 km).
    alt = geo.altitude(height_m, opts.frame, home_alt_amsl=home_alt)

    body: list[MissionItem] = []

    def add(
        command: int, item_frame: int, p1=0.0, p2=0.0, p3=0.0, p4=0.0, x=0.0, y=0.0, z=0.0
    ) -> None:
        body.append(MissionItem(len(body), item_frame, command, 0, 1, p1, p2, p3, p4, x, y, z))

    if opts.takeoff:
        th = height_m if opts.takeoff_height_m is None else opts.takeoff_height_m
        t_alt = geo.altitude(th, opts.frame, home_alt_amsl=home_alt)
        # NAV_TAKEOFF: param1 min pitch, param4 yaw (NaN: keep current), position = home.
        add(
            MAV_CMD_NAV_TAKEOFF,
            frame,
            opts.takeoff_pitch_deg,
            0.0,
            0.0,
            NAN,
            home_lat,
            home_lon,
            t_alt,
        )
    if opts.set_speed:
        # DO_CHANGE_SPEED: param1 speed type, param2 speed (m/s), param3 throttle (-1: no change).
        add(
            MAV_CMD_DO_CHANGE_SPEED,
            MAV_FRAME_MISSION,
            float(opts.speed_type),
            path.speed,
            -1.0,
            0.0,
        )

    pts = path.points if opts.include_start else path.points[1:]
    lat, lon, _ = geo.to_geodetic(pts[:, 0], pts[:, 1], 0.0)
    for la, lo in zip(lat, lon, strict=True):
        # NAV_WAYPOINT: param1 hold (s), param2 acceptance radius (m), param3 pass radius
        # (0: through the waypoint), param4 yaw (NaN: autopilot default).
        add(
            MAV_CMD_NAV_WAYPOINT,
            frame,
            0.0,
            opts.acceptance_radius_m,
            0.0,
            NAN,
            float(la),
            float(lo),
            alt,
        )

    if opts.end is EndAction.LOITER:
        # param4 (yaw) is 0, not NaN: ArduPilot refuses NaN here (AP_Mission::
        # sanity_check_params allows it only in WAYPOINT, LAND and TAKEOFF), and a fixed
        # wing has no use for it.
        add(
            MAV_CMD_NAV_LOITER_UNLIM,
            frame,
            0.0,
            0.0,
            opts.loiter_radius_m,
            0.0,
            float(lat[-1]),
            float(lon[-1]),
            alt,
        )
    elif opts.end is EndAction.RTL:
        add(MAV_CMD_NAV_RETURN_TO_LAUNCH, MAV_FRAME_MISSION)
    else:
        hx, hy = opts.home_xy
        h = math.radians(opts.land_heading_deg)
        ux, uy = math.cos(h), math.sin(h)
        d = opts.approach_distance_m
        (far_la, half_la), (far_lo, half_lo), _ = geo.to_geodetic(
            np.array([hx - d * ux, hx - 0.5 * d * ux]), np.array([hy - d * uy, hy - 0.5 * d * uy]),
            0.0)  # fmt: skip
        # DO_LAND_START marks where the landing begins (ArduPlane's RTL_AUTOLAND and PX4's
        # mission landing look for it); MAV_FRAME_MISSION, as PX4 takes DO_ items only so,
        # with the approach's position as the degE7 integers ArduPilot reads it as
        add(MAV_CMD_DO_LAND_START, MAV_FRAME_MISSION, 0.0, 0.0, 0.0, 0.0,
            float(round(far_la * 1e7)), float(round(far_lo * 1e7)), 0.0)  # fmt: skip
        add(MAV_CMD_NAV_WAYPOINT, frame, 0.0, opts.acceptance_radius_m, 0.0, NAN,
            float(far_la), float(far_lo), alt)  # fmt: skip
        approach = geo.altitude(opts.approach_height_m, opts.frame, home_alt_amsl=home_alt)
        add(MAV_CMD_NAV_WAYPOINT, frame, 0.0, opts.acceptance_radius_m, 0.0, NAN,
            float(half_la), float(half_lo), approach)  # fmt: skip
        # NAV_LAND at home, height 0 above home; param1 abort altitude (0: default); param4
        # 0, not NaN: ArduPlane 4.1 reads it as the deep-stall direction with is_negative()
        # and its SITL dies on a NaN there (seen on our ArduPlane SITL; mission.firmware).
        land_alt = geo.altitude(0.0, opts.frame, home_alt_amsl=home_alt)
        add(MAV_CMD_NAV_LAND, frame, 0.0, 0.0, 0.0, 0.0, home_lat, home_lon, land_alt)

    return Mission.from_body(body, home=(home_lat, home_lon, home_alt), home_item=opts.home_item)


# --- fence and rally points (MAV_MISSION_TYPE_FENCE and _RALLY) ---------------------------

def arena_fence_corners(length: float, width: float, margin_m: float = 0.0) -> np.ndarray:
    """The arena's corners (local m, counter-clockwise from the south-west one), grown by
    ``margin_m`` on every side: the inclusion fence of a mission over the arena."""
    _finite("fence margin", margin_m)
    m = float(margin_m)
    if not (length + 2 * m > 0 and width + 2 * m > 0):
        raise ValueError(f"fence margin {margin_m!r} m leaves no area of the "
                         f"{length:g} m x {width:g} m arena; allowed: > -{min(length, width) / 2:g}")
    return np.array([[-m, -m], [length + m, -m], [length + m, width + m], [-m, width + m]])


def fence_mission(polygons) -> Mission:
    """Inclusion polygon fences (MAV_MISSION_TYPE_FENCE items) through each polygon's
    (lat, lon) vertices (>= 3 each): one MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION per
    vertex, param1 its polygon's vertex count, as ArduPilot's AC_PolyFence_loader and PX4
    read them."""
    items: list[MissionItem] = []
    for poly in polygons:
        if len(poly) < 3:
            raise ValueError(f"a fence polygon needs >= 3 vertices; got {len(poly)}")
        items += [MissionItem(len(items) + i, MAV_FRAME_GLOBAL_INT,
                              MAV_CMD_NAV_FENCE_POLYGON_VERTEX_INCLUSION, 0, 1, float(len(poly)),
                              x=float(la), y=float(lo), z=0.0)
                  for i, (la, lo) in enumerate(poly)]  # fmt: skip
    return Mission(tuple(items), home=None, home_item=False)


def rally_mission(points) -> Mission:
    """Rally points (MAV_MISSION_TYPE_RALLY items) at (lat, lon, height above home)."""
    items = []
    for i, (la, lo, h) in enumerate(points):
        _finite("rally height", h)
        items.append(MissionItem(i, MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, MAV_CMD_NAV_RALLY_POINT,
                                 0, 1, x=float(la), y=float(lo), z=float(h)))  # fmt: skip
    return Mission(tuple(items), home=None, home_item=False)


def fence_polygon(geo: GeoReference, corners: np.ndarray) -> list[tuple[float, float]]:
    """The (lat, lon) vertices of a polygon given in local metres."""
    pts = np.asarray(corners, float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise ValueError(f"a fence polygon needs >= 3 (x, y) vertices; got shape {pts.shape}")
    lat, lon, _ = geo.to_geodetic(pts[:, 0], pts[:, 1], 0.0)
    return [(float(la), float(lo)) for la, lo in zip(lat, lon, strict=True)]


def build_fence(geo: GeoReference, corners: np.ndarray) -> Mission:
    """An inclusion fence through ``corners`` (local m)."""
    return fence_mission([fence_polygon(geo, corners)])


def build_rally(geo: GeoReference, points: np.ndarray, height_m: float) -> Mission:
    """Rally points at ``points`` (local m), ``height_m`` above home: where the aircraft goes
    on RTL instead of home."""
    _positive("rally height_m", height_m)
    pts = np.asarray(points, float).reshape(-1, 2)
    lat, lon, _ = geo.to_geodetic(pts[:, 0], pts[:, 1], 0.0)
    return rally_mission([(la, lo, height_m) for la, lo in zip(lat, lon, strict=True)])
