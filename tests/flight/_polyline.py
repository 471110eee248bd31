"""Distance from flown points to a polyline: the tests' independent cross-track measure."""

from __future__ import annotations

import itertools

import numpy as np


def distance_to_polyline(x: np.ndarray, y: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """For each point (x[i], y[i]), its distance (m) to the nearest segment of ``pts``."""
    d = []
    for a, b in itertools.pairwise(np.asarray(pts, dtype=float)):
        ab = b - a
        t = np.clip(((x - a[0]) * ab[0] + (y - a[1]) * ab[1]) / ab.dot(ab), 0.0, 1.0)
        d.append(np.hypot(x - a[0] - t * ab[0], y - a[1] - t * ab[1]))
    return np.min(d, axis=0)
