"""Georeference: round trips, an independent flat-earth check, conventions, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from flight.geo import AltitudeFrame, GeoReference

# WGS-84 (independent of pymap3d): semi-major axis and first eccentricity squared.
A = 6378137.0
E2 = 6.69437999014e-3


def flat_earth(geo: GeoReference, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local -> lat/lon by the tangent-plane (equirectangular) approximation with the
    meridian and prime-vertical radii of curvature at the origin."""
    th = math.radians(geo.heading_deg)
    e = math.cos(th) * x - math.sin(th) * y
    n = math.sin(th) * x + math.cos(th) * y
    phi = math.radians(geo.lat)
    w = math.sqrt(1 - E2 * math.sin(phi) ** 2)
    r_meridian = A * (1 - E2) / w**3
    r_normal = A / w
    lat = geo.lat + np.degrees(n / r_meridian)
    lon = geo.lon + np.degrees(e / (r_normal * math.cos(phi)))
    return lat, lon


def metres_between(geo: GeoReference, lat1, lon1, lat2, lon2) -> np.ndarray:
    phi = math.radians(geo.lat)
    w = math.sqrt(1 - E2 * math.sin(phi) ** 2)
    dn = np.radians(np.asarray(lat1) - lat2) * A * (1 - E2) / w**3
    de = np.radians(np.asarray(lon1) - lon2) * A / w * math.cos(phi)
    return np.hypot(dn, de)


ARENA = np.stack(np.meshgrid(np.linspace(0, 1000, 21), np.linspace(0, 1000, 21)), -1).reshape(-1, 2)


@pytest.mark.parametrize("heading", [0.0, 30.0, -90.0, 137.5])
@pytest.mark.parametrize(
    "origin", [(47.397742, 8.545594, 488.0), (-35.363261, 149.165230, 584.0), (64.0, -150.0, 10.0)]
)
def test_round_trip_under_a_millimetre_over_1km(origin, heading):
    geo = GeoReference(*origin, heading_deg=heading)
    z = np.full(len(ARENA), 120.0)
    lat, lon, alt = geo.to_geodetic(ARENA[:, 0], ARENA[:, 1], z)
    x, y, zu = geo.to_local(lat, lon, alt)
    err = np.sqrt((x - ARENA[:, 0]) ** 2 + (y - ARENA[:, 1]) ** 2 + (zu - z) ** 2)
    assert err.max() < 1e-3


@pytest.mark.parametrize("heading", [0.0, 30.0, 200.0])
def test_matches_flat_earth_within_half_a_metre_at_1km(heading):
    geo = GeoReference(52.0, -1.5, 100.0, heading)
    lat, lon, _ = geo.to_geodetic(ARENA[:, 0], ARENA[:, 1], 0.0)
    flat_lat, flat_lon = flat_earth(geo, ARENA[:, 0], ARENA[:, 1])
    dist = metres_between(geo, lat, lon, flat_lat, flat_lon)
    assert dist.max() < 0.5
    # and it is a real comparison, not two copies of the same numbers
    assert dist.max() > 1e-4


@settings(max_examples=60, deadline=None)
@given(
    lat=st.floats(-80, 80),
    lon=st.floats(-179, 179),
    alt=st.floats(-100, 4000),
    heading=st.floats(-360, 360),
    x=st.floats(-1000, 2000),
    y=st.floats(-1000, 2000),
    z=st.floats(0, 500),
)
def test_round_trip_property(lat, lon, alt, heading, x, y, z):
    geo = GeoReference(lat, lon, alt, heading)
    back = geo.to_local(*geo.to_geodetic(x, y, z))
    assert math.dist(back, (x, y, z)) < 1e-3


def test_heading_is_counter_clockwise_from_east():
    # heading 90: local x points north, local y points west
    geo = GeoReference(10.0, 20.0, 0.0, 90.0)
    lat, lon, _ = geo.to_geodetic(100.0, 0.0, 0.0)
    assert lat > 10.0 and abs(lon - 20.0) < 1e-9
    lat, lon, _ = geo.to_geodetic(0.0, 100.0, 0.0)
    assert lon < 20.0 and abs(lat - 10.0) < 1e-6
    # heading 0: x east, y north
    geo0 = GeoReference(10.0, 20.0, 0.0)
    lat, lon, _ = geo0.to_geodetic(100.0, 0.0)
    assert lon > 20.0 and abs(lat - 10.0) < 1e-6


def test_origin_maps_to_origin_and_scalars_stay_scalars():
    geo = GeoReference(47.0, 8.0, 400.0, 12.0)
    lat, lon, alt = geo.to_geodetic(0.0, 0.0, 0.0)
    assert (lat, lon) == pytest.approx((47.0, 8.0), abs=1e-12) and alt == pytest.approx(400.0)
    assert all(isinstance(v, float) for v in (lat, lon, alt))
    x, y, z = geo.to_local(47.0, 8.0)
    assert max(abs(x), abs(y), abs(z)) < 1e-6


def test_altitude_frames():
    geo = GeoReference(47.0, 8.0, 400.0)
    assert AltitudeFrame.RELATIVE.mav_frame == 6 and AltitudeFrame.AMSL.mav_frame == 5
    assert geo.altitude(100.0, AltitudeFrame.RELATIVE) == 100.0
    assert geo.altitude(100.0, AltitudeFrame.AMSL) == 500.0
    assert geo.altitude(100.0, AltitudeFrame.AMSL, home_alt_amsl=410.0) == 510.0
    assert geo.height_above_home(500.0, AltitudeFrame.AMSL) == 100.0
    assert AltitudeFrame.from_mav_frame(3) is AltitudeFrame.RELATIVE
    assert AltitudeFrame.from_mav_frame(0) is AltitudeFrame.AMSL
    with pytest.raises(ValueError, match="MAV_FRAME 2"):
        AltitudeFrame.from_mav_frame(2)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"lat": 95.0}, r"lat must be in \[-90, 90\] degrees; got 95.0"),
        ({"lat": -90.5}, r"lat must be in \[-90, 90\]"),
        ({"lon": 180.5}, r"lon must be in \[-180, 180\] degrees; got 180.5"),
        ({"lat": float("nan")}, r"lat must be in \[-90, 90\] degrees; got nan"),
        ({"alt_amsl": float("inf")}, r"alt_amsl must be a finite number of metres; got inf"),
        ({"alt_amsl": float("nan")}, r"alt_amsl must be a finite number"),
        ({"heading_deg": float("nan")}, r"heading_deg must be a finite number of degrees"),
    ],
)
def test_validation_is_one_line_naming_value_and_range(kwargs, pattern):
    args = {"lat": 47.0, "lon": 8.0, "alt_amsl": 400.0, "heading_deg": 0.0} | kwargs
    with pytest.raises(ValueError, match=pattern) as e:
        GeoReference(**args)
    assert "\n" not in str(e.value)


def test_edges_of_the_ranges_are_allowed_and_frozen():
    geo = GeoReference(90.0, -180.0, -400.0)
    with pytest.raises(AttributeError):
        geo.lat = 1.0  # type: ignore[misc]
