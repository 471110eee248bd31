"""Georeferencing: the arena's local frame <-> WGS-84.

The local frame (DESIGN.md "Conventions") has x east, y north and z up, in metres, with its
origin at the arena's south-west corner. A scenario places that frame on the Earth with a
:class:`GeoReference`:

* ``lat``, ``lon`` (degrees, WGS-84) and ``alt_amsl`` (metres above mean sea level) of the
  local origin, which is also the ground level of the (flat) arena;
* ``heading_deg``: the rotation of the local x axis from east, in degrees,
  **counter-clockwise positive** (seen from above, the mathematical sense). ``0`` puts x
  east and y north; ``90`` puts x north and y west; ``-90`` puts x south and y east.
  It is *not* a compass bearing: a compass bearing of the x axis is ``90 - heading_deg``.

The conversion itself is pymap3d's exact ENU <-> geodetic transform (``enu2geodetic`` /
``geodetic2enu``) about the origin, so it stays exact however far the points are from it.
pymap3d works with ellipsoidal heights; we feed it ``alt_amsl`` as the origin's height and
report heights on the same datum. This treats the geoid-ellipsoid separation as constant
over the arena, which it is to well under a centimetre over a few kilometres, and it keeps
altitudes in the AMSL datum that autopilots use (MAV_FRAME_GLOBAL_INT is AMSL).

Mission items give altitude in one of two MAVLink frames, made explicit by
:class:`AltitudeFrame`: relative to home (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT) or above mean
sea level (MAV_FRAME_GLOBAL_INT). See https://mavlink.io/en/services/mission.html
("Frames & Positional Information").
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
import pymap3d

# MAV_FRAME values (common.xml). Spelled out here rather than imported from pymavlink so
# that georeferencing does not pull in a MAVLink dialect.
MAV_FRAME_GLOBAL_INT = 5
MAV_FRAME_GLOBAL_RELATIVE_ALT_INT = 6


class AltitudeFrame(enum.Enum):
    """Which datum a mission altitude is measured from, and its MAVLink frame."""

    RELATIVE = "relative"
    """Metres above the home position (MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)."""
    AMSL = "amsl"
    """Metres above mean sea level (MAV_FRAME_GLOBAL_INT)."""

    @property
    def mav_frame(self) -> int:
        """The MAV_FRAME value of this altitude frame."""
        return _MAV_FRAME_OF[self]

    @classmethod
    def from_mav_frame(cls, frame: int) -> AltitudeFrame:
        """The altitude frame of a global MAV_FRAME (the non-INT variants map the same way)."""
        try:
            return _FRAME_OF_MAV[int(frame)]
        except KeyError:
            raise ValueError(
                f"MAV_FRAME {frame} has no altitude frame here; allowed: 0/5 (AMSL), 3/6 (relative)"
            ) from None


_MAV_FRAME_OF = {
    AltitudeFrame.RELATIVE: MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
    AltitudeFrame.AMSL: MAV_FRAME_GLOBAL_INT,
}
# MAV_FRAME_GLOBAL (0) and MAV_FRAME_GLOBAL_RELATIVE_ALT (3) are the float-message variants
# of the same datums; files written by older tools use them.
_FRAME_OF_MAV = {
    0: AltitudeFrame.AMSL,
    5: AltitudeFrame.AMSL,
    3: AltitudeFrame.RELATIVE,
    6: AltitudeFrame.RELATIVE,
}


def check_lat_lon(lat: float, lon: float, what: str = "") -> None:
    """Raise a one-line ValueError unless ``lat`` is in [-90, 90] and ``lon`` in [-180, 180]."""
    prefix = f"{what} " if what else ""
    if not (isinstance(lat, (int, float, np.floating, np.integer)) and -90.0 <= lat <= 90.0):
        raise ValueError(f"{prefix}lat must be in [-90, 90] degrees; got {lat!r}")
    if not (isinstance(lon, (int, float, np.floating, np.integer)) and -180.0 <= lon <= 180.0):
        raise ValueError(f"{prefix}lon must be in [-180, 180] degrees; got {lon!r}")


def check_finite(name: str, value: float) -> None:
    """Raise a one-line ValueError unless ``value`` is a finite number."""
    if not (isinstance(value, (int, float, np.floating, np.integer)) and math.isfinite(value)):
        raise ValueError(f"{name} must be a finite number of metres; got {value!r}")


@dataclass(frozen=True)
class GeoReference:
    """Where the arena's local frame sits on the Earth (see the module docstring).

    ``lat``/``lon`` in degrees (WGS-84), ``alt_amsl`` in metres above mean sea level,
    ``heading_deg`` the counter-clockwise rotation of local x from east, in degrees.
    """

    lat: float
    lon: float
    alt_amsl: float
    heading_deg: float = 0.0

    def __post_init__(self) -> None:
        check_lat_lon(self.lat, self.lon, "arena origin")
        check_finite("arena origin alt_amsl", self.alt_amsl)
        if not (
            isinstance(self.heading_deg, (int, float, np.floating, np.integer))
            and math.isfinite(self.heading_deg)
        ):
            raise ValueError(
                f"arena heading_deg must be a finite number of degrees; got {self.heading_deg!r}"
            )
        for name in ("lat", "lon", "alt_amsl", "heading_deg"):
            object.__setattr__(self, name, float(getattr(self, name)))

    # --- local <-> ENU (a plane rotation about the origin) ---------------------------------

    def _local_to_enu(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th = math.radians(self.heading_deg)
        c, s = math.cos(th), math.sin(th)
        return c * x - s * y, s * x + c * y

    def _enu_to_local(self, e: np.ndarray, n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        th = math.radians(self.heading_deg)
        c, s = math.cos(th), math.sin(th)
        return c * e + s * n, -s * e + c * n

    # --- public conversions -----------------------------------------------------------------

    def to_geodetic(self, x, y, z_up=0.0):
        """Local (x, y, z_up) in metres -> (lat, lon, alt_amsl) in degrees and metres.

        Scalars give floats; arrays (broadcast together) give arrays of the same shape.
        """
        xa, ya, za = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, z_up)))
        e, n = self._local_to_enu(xa, ya)
        lat, lon, alt = pymap3d.enu2geodetic(e, n, za, self.lat, self.lon, self.alt_amsl)
        return _scalar_or_array(lat, lon, alt, like=xa)

    def to_local(self, lat, lon, alt_amsl=None):
        """(lat, lon, alt_amsl) -> local (x, y, z_up) in metres; the inverse of
        :meth:`to_geodetic`. ``alt_amsl`` defaults to the arena's ground level."""
        if alt_amsl is None:
            alt_amsl = self.alt_amsl
        la, lo, al = np.broadcast_arrays(
            *(np.asarray(v, dtype=float) for v in (lat, lon, alt_amsl))
        )
        e, n, u = pymap3d.geodetic2enu(la, lo, al, self.lat, self.lon, self.alt_amsl)
        x, y = self._enu_to_local(np.asarray(e), np.asarray(n))
        return _scalar_or_array(x, y, u, like=la)

    def altitude(
        self, height_above_home: float, frame: AltitudeFrame, home_alt_amsl: float | None = None
    ) -> float:
        """A flight height above home expressed in ``frame``.

        Relative frames take it as is; AMSL adds the home altitude (default: the arena's
        ground level ``alt_amsl``), which is what an autopilot does with a relative
        waypoint once it knows home.
        """
        check_finite("height above home", height_above_home)
        if frame is AltitudeFrame.RELATIVE:
            return float(height_above_home)
        base = self.alt_amsl if home_alt_amsl is None else float(home_alt_amsl)
        return base + float(height_above_home)

    def height_above_home(
        self, altitude: float, frame: AltitudeFrame, home_alt_amsl: float | None = None
    ) -> float:
        """Inverse of :meth:`altitude`."""
        check_finite("altitude", altitude)
        if frame is AltitudeFrame.RELATIVE:
            return float(altitude)
        base = self.alt_amsl if home_alt_amsl is None else float(home_alt_amsl)
        return float(altitude) - base


def _scalar_or_array(*arrays, like: np.ndarray):
    if like.ndim == 0:
        return tuple(float(a) for a in arrays)
    return tuple(np.asarray(a, dtype=float).reshape(like.shape) for a in arrays)
