"""GeoJSON (RFC 7946) export of an arena and its planned paths, for maps and GIS tools.

One FeatureCollection holding:

* the arena rectangle as a Polygon (``"kind": "arena"``),
* each planned path as a LineString (``"kind": "path"``, with ``agent``, ``index`` of the
  path among that agent's plans, and ``speed_m_s``),
* optionally sensor footprints as Polygons (``"kind": "footprint"``, with ``agent``).

RFC 7946 rules followed: positions are ``[longitude, latitude]`` (section 3.1.1) in WGS-84
with no ``crs`` member (section 4), polygon rings are closed and exterior rings are
counter-clockwise (section 3.1.6; the local-to-geodetic map preserves orientation, so a
ring counter-clockwise in the local frame stays so), and coordinates carry 7 decimals
(about 1 cm; section 11.2 recommends not inventing more precision).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from flight.geo import GeoReference
from ssm.vehicle import WaypointPath

_DECIMALS = 7


def _positions(geo: GeoReference, xy: np.ndarray) -> list[list[float]]:
    lat, lon, _ = geo.to_geodetic(xy[:, 0], xy[:, 1], 0.0)
    return [
        [round(float(lo), _DECIMALS), round(float(la), _DECIMALS)]
        for la, lo in zip(lat, lon, strict=True)
    ]


def _ring(geo: GeoReference, xy: Any) -> list[list[float]]:
    pts = np.asarray(xy, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 3:
        raise ValueError(f"a polygon needs at least 3 (x, y) vertices; got shape {pts.shape}")
    if np.allclose(pts[0], pts[-1]):
        pts = pts[:-1]
    # Shoelace sign: make the exterior ring counter-clockwise as RFC 7946 asks.
    area2 = float(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1]))
    if area2 < 0:
        pts = pts[::-1]
    pts = np.vstack([pts, pts[:1]])
    return _positions(geo, pts)


def _feature(geometry: dict[str, Any], properties: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": geometry, "properties": properties}


def arena_geojson(
    geo: GeoReference,
    arena_size: tuple[float, float],
    paths: Mapping[str, WaypointPath | Sequence[WaypointPath]] | None = None,
    footprints: Mapping[str, Sequence[Any]] | None = None,
) -> dict[str, Any]:
    """The FeatureCollection (a dict) of the arena of ``arena_size`` = (length along x,
    width along y) metres, the agents' ``paths`` and optional ``footprints`` (local (x, y)
    polygons per agent)."""
    length, width = (float(v) for v in arena_size)
    if not (length > 0 and width > 0 and np.isfinite(length) and np.isfinite(width)):
        raise ValueError(f"arena_size must be two positive numbers of metres; got {arena_size!r}")
    corners = [(0.0, 0.0), (length, 0.0), (length, width), (0.0, width)]
    features = [
        _feature(
            {"type": "Polygon", "coordinates": [_ring(geo, corners)]},
            {"kind": "arena", "length_m": length, "width_m": width, "heading_deg": geo.heading_deg},
        )
    ]
    for agent, agent_paths in (paths or {}).items():
        plist = [agent_paths] if isinstance(agent_paths, WaypointPath) else list(agent_paths)
        for i, p in enumerate(plist):
            features.append(
                _feature(
                    {"type": "LineString", "coordinates": _positions(geo, p.points)},
                    {"kind": "path", "agent": str(agent), "index": i, "speed_m_s": float(p.speed)},
                )
            )
    for agent, polys in (footprints or {}).items():
        for poly in polys:
            features.append(
                _feature(
                    {"type": "Polygon", "coordinates": [_ring(geo, poly)]},
                    {"kind": "footprint", "agent": str(agent)},
                )
            )
    return {"type": "FeatureCollection", "features": features}


def write_geojson(collection: dict[str, Any], path: str | os.PathLike) -> Path:
    """Write a FeatureCollection from :func:`arena_geojson`; returns the path."""
    p = Path(path)
    p.write_text(json.dumps(collection, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    return p
