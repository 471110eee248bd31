"""Shortest Dubins paths between poses (x, y, heading) for a minimum turning radius r.

Dubins (1957) showed that a shortest path of bounded curvature is one of six words: three
arcs of radius r (``RLR``, ``LRL``) or arc-straight-arc (``LSL``, ``RSR``, ``LSR``,
``RSL``); the closed forms follow Shkel & Lumelsky (2001), written here in the world frame
from the turning-circle centres instead of the normalised (d, alpha, beta) frame, which is
the same algebra with one fewer atan2 and better conditioning when circles nearly coincide.

Conventions: metres, heading = course angle in rad counter-clockwise from +x (east);
``L`` turns counter-clockwise (left), ``R`` clockwise. A path's ``params`` (t, p, q) are the
three segment lengths divided by r (so an arc's parameter is its turn angle in rad).

Degenerate cases handled on purpose (where the common C implementation returns a path that
is 2*pi*r too long, or none at all):

* arcs that float noise puts a hair below 0 or onto 2*pi are zero arcs, not full turns
  (goal straight ahead, goal on the start turning circle);
* when the two circles of an LSL / RSR word coincide (coincident poses, anti-parallel poses
  2r apart) the straight direction is undefined; the word collapses to one arc;
* feasibility boundaries (tangent circles for LSR / RSL, circles 4r apart for RLR / LRL)
  are decided with a tolerance proportional to the input magnitude, and the square root /
  arcsine arguments are clamped, so a touching configuration is feasible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from flight.angles import INV_TWO_PI, TWO_PI, mod_2pi, wrap_to_pi

WORDS: tuple[str, ...] = ("LSL", "RSR", "LSR", "RSL", "RLR", "LRL")
"""The six Dubins words; batch results give a word as an index into this tuple."""

# Feasibility and zero-arc decisions use tol = _REL_TOL * (input magnitude in radii): about
# 5000 ulp, far above accumulated rounding, far below any geometrically meaningful gap.
_REL_TOL = 1e-12
_CHUNK = 16384  # batch pairs per pass: keeps the ~40 temporaries in cache
_TURN = {"L": 1.0, "R": -1.0, "S": 0.0}

Pose = Sequence[float]


@dataclass(frozen=True)
class DubinsPath:
    """One Dubins path: ``word`` with normalised segment parameters ``params`` = (t, p, q)
    (segment lengths / ``radius``) from ``start`` to ``goal``; ``length`` in metres."""

    start: tuple[float, float, float]
    goal: tuple[float, float, float]
    radius: float
    word: str
    params: tuple[float, float, float]

    @property
    def segment_lengths(self) -> tuple[float, float, float]:
        """Length (m) of each of the three segments."""
        t, p, q = self.params
        return (t * self.radius, p * self.radius, q * self.radius)

    @property
    def length(self) -> float:
        """Total length (m)."""
        return sum(self.params) * self.radius

    def end_pose(self) -> tuple[float, float, float]:
        """Pose reached by flying the three segments from ``start`` (heading in (-pi, pi])."""
        x, y, h = self.start
        for kind, seg in zip(self.word, self.segment_lengths, strict=True):
            x, y, h = _fly(x, y, h, _TURN[kind], seg, self.radius)
        return x, y, wrap_to_pi(h)

    def pose_at(self, s: float) -> tuple[float, float, float]:
        """Pose at arc length ``s`` (m, clamped to [0, length]); heading in (-pi, pi]."""
        pos, head = self.sample_at(np.array([float(s)]))
        return float(pos[0, 0]), float(pos[0, 1]), float(head[0])

    def sample(self, step: float, include_end: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Positions (n, 2) and headings (n,) every ``step`` metres of arc length from the
        start, plus the end pose if ``include_end`` and the length is not a multiple of
        ``step``."""
        if not (math.isfinite(step) and step > 0):
            raise ValueError(f"sampling step must be a positive number of metres; got {step}")
        total = self.length
        s = np.arange(0.0, total, step) if total > 0 else np.zeros(1)
        if include_end and (s.size == 0 or total - s[-1] > 1e-12 * max(1.0, total)):
            s = np.append(s, total)
        return self.sample_at(s)

    def sample_at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (n, 2) and headings (n,) at the arc lengths ``s`` (m, clamped)."""
        s = np.clip(np.asarray(s, dtype=float), 0.0, self.length)
        lengths = self.segment_lengths
        starts = [self.start]
        for kind, seg in zip(self.word, lengths, strict=True):
            starts.append(_fly(*starts[-1], _TURN[kind], seg, self.radius))
        bounds = np.cumsum((0.0, *lengths))
        idx = np.clip(np.searchsorted(bounds, s, side="right") - 1, 0, 2)
        base = np.array(starts[:3])[idx]
        k = np.array([_TURN[c] for c in self.word])[idx]
        u = s - bounds[idx]
        x, y, h = _fly_array(base[:, 0], base[:, 1], base[:, 2], k, u, self.radius)
        return np.column_stack((x, y)), np.arctan2(np.sin(h), np.cos(h))


@dataclass(frozen=True)
class DubinsBatch:
    """Shortest paths for many pose pairs: ``lengths`` (n,) in metres, ``words`` (n,) int8
    indices into :data:`WORDS`, ``params`` (n, 3) normalised segment parameters (t, p, q),
    and the inputs they were computed from."""

    starts: np.ndarray
    goals: np.ndarray
    radius: np.ndarray
    lengths: np.ndarray
    words: np.ndarray
    params: np.ndarray

    def __len__(self) -> int:
        return int(self.lengths.shape[0])

    def path(self, i: int) -> DubinsPath:
        """Pair ``i`` as a :class:`DubinsPath`."""
        return DubinsPath(
            tuple(float(v) for v in self.starts[i]),
            tuple(float(v) for v in self.goals[i]),
            float(self.radius[i]),
            WORDS[int(self.words[i])],
            tuple(float(v) for v in self.params[i]),
        )


# ----------------------------------------------------------------------------- scalar API


def shortest_path(start: Pose, goal: Pose, radius: float) -> DubinsPath:
    """The shortest Dubins path from ``start`` to ``goal`` (poses (x, y, heading)) with
    minimum turning radius ``radius`` (m). Ties go to the earlier word in :data:`WORDS`."""
    paths = _all_words(start, goal, radius)
    best = None
    for path in paths:
        if path is not None and (best is None or sum(path.params) < sum(best.params)):
            best = path
    assert best is not None  # LSL and RSR always exist
    return best


def path_length(start: Pose, goal: Pose, radius: float) -> float:
    """Length (m) of the shortest Dubins path."""
    return shortest_path(start, goal, radius).length


def word_path(start: Pose, goal: Pose, radius: float, word: str) -> DubinsPath | None:
    """The path of one ``word`` (one of :data:`WORDS`), or None where it does not exist."""
    if word not in WORDS:
        raise ValueError(f"Dubins word must be one of {', '.join(WORDS)}; got {word!r}")
    return _all_words(start, goal, radius)[WORDS.index(word)]


def all_paths(start: Pose, goal: Pose, radius: float) -> list[DubinsPath]:
    """Every word's path that exists, shortest first."""
    found = [p for p in _all_words(start, goal, radius) if p is not None]
    return sorted(found, key=lambda p: sum(p.params))


def _all_words(start: Pose, goal: Pose, radius: float) -> list[DubinsPath | None]:
    r = _check_radius(radius)
    x0, y0, h0 = _check_pose(start, "start")
    x1, y1, h1 = _check_pose(goal, "goal")
    tol = _REL_TOL * (
        4.0 + (abs(x0) + abs(y0) + abs(x1) + abs(y1)) / r + abs(h0) + abs(h1)
    )
    inv_r = 1.0 / r
    X, Y = (x1 - x0) * inv_r, (y1 - y0) * inv_r
    s0, c0, s1, c1 = math.sin(h0), math.cos(h0), math.sin(h1), math.cos(h1)

    def mod(a: float) -> float:
        return mod_2pi(a, tol)

    out: list[tuple[float, float, float] | None] = []
    # LSL / RSR: the straight joins the two circles' centres
    a, b = s0 - s1, c1 - c0
    ll = (X + a, Y + b)
    d_ll, g_ll = math.sqrt(ll[0] * ll[0] + ll[1] * ll[1]), math.atan2(ll[1], ll[0])
    if d_ll <= tol:  # same circle: one arc (its direction choice could add a full turn)
        out.append((0.0, d_ll, mod(h1 - h0)))
    else:
        out.append((mod(g_ll - h0), d_ll, mod(h1 - g_ll)))
    rr = (X - a, Y - b)
    d_rr, g_rr = math.sqrt(rr[0] * rr[0] + rr[1] * rr[1]), math.atan2(rr[1], rr[0])
    if d_rr <= tol:
        out.append((0.0, d_rr, mod(h0 - h1)))
    else:
        out.append((mod(h0 - g_rr), d_rr, mod(g_rr - h1)))
    # LSR / RSL: inner tangent, exists while the circles do not overlap
    ss, cs = s0 + s1, c0 + c1
    lr = (X + ss, Y - cs)
    d = math.sqrt(lr[0] * lr[0] + lr[1] * lr[1])
    if d >= 2.0 - tol:
        p = math.sqrt(max((d - 2.0) * (d + 2.0), 0.0))
        psi = math.atan2(lr[1], lr[0]) + math.atan2(2.0, p)
        out.append((mod(psi - h0), p, mod(psi - h1)))
    else:
        out.append(None)
    rl = (X - ss, Y + cs)
    d = math.sqrt(rl[0] * rl[0] + rl[1] * rl[1])
    if d >= 2.0 - tol:
        p = math.sqrt(max((d - 2.0) * (d + 2.0), 0.0))
        psi = math.atan2(rl[1], rl[0]) - math.atan2(2.0, p)
        out.append((mod(h0 - psi), p, mod(h1 - psi)))
    else:
        out.append(None)
    # RLR / LRL: middle circle tangent to both, exists while the centres are <= 4r apart;
    # of its two solutions only the one with a middle arc > pi can be optimal (Dubins 1957)
    if d_rr <= 4.0 + tol:
        p = TWO_PI - 2.0 * math.asin(min(0.25 * d_rr, 1.0))
        t = mod(h0 - g_rr + 0.5 * p)
        out.append((t, p, mod(h0 - h1 - t + p)))
    else:
        out.append(None)
    if d_ll <= 4.0 + tol:
        p = TWO_PI - 2.0 * math.asin(min(0.25 * d_ll, 1.0))
        t = mod(g_ll - h0 + 0.5 * p)
        out.append((t, p, mod(h1 - h0 - t + p)))
    else:
        out.append(None)
    s, g = (x0, y0, h0), (x1, y1, h1)
    return [
        None if prm is None else DubinsPath(s, g, r, w, prm)
        for w, prm in zip(WORDS, out, strict=True)
    ]


# ------------------------------------------------------------------------------ batch API


def batch_lengths(starts: np.ndarray, goals: np.ndarray, radius: float | np.ndarray) -> np.ndarray:
    """Shortest-path lengths (m) for pose pairs: ``starts`` and ``goals`` of shape (n, 3)
    (or (3,) to broadcast one pose), ``radius`` a scalar or (n,) array."""
    st, gl, r, n = _batch_inputs(starts, goals, radius)
    out = np.empty(n)
    for lo in range(0, n, _CHUNK):
        sl = slice(lo, lo + _CHUNK)
        best = None
        for length, _t, _p, _q in _chunk_words(*_columns(st, gl, sl), r[sl], params=False):
            best = length if best is None else np.minimum(best, length, out=best)
        out[sl] = best * r[sl]
    return out


def batch_shortest(
    starts: np.ndarray, goals: np.ndarray, radius: float | np.ndarray
) -> DubinsBatch:
    """Shortest paths for pose pairs (shapes as in :func:`batch_lengths`): lengths, words
    and normalised segment parameters, equal to :func:`shortest_path` pair by pair."""
    st, gl, r, n = _batch_inputs(starts, goals, radius)
    lengths = np.empty(n)
    words = np.empty(n, dtype=np.int8)
    params = np.empty((n, 3))
    for lo in range(0, n, _CHUNK):
        sl = slice(lo, lo + _CHUNK)
        res = list(_chunk_words(*_columns(st, gl, sl), r[sl], params=True))
        stack = np.stack([w[0] for w in res])
        # argmin returns the first minimum: the same tie rule as the scalar API
        best = np.argmin(stack, axis=0)
        cols_idx = np.arange(best.size)
        words[sl] = best
        lengths[sl] = stack[best, cols_idx] * r[sl]
        for j in range(3):
            params[sl, j] = np.stack([w[1 + j] for w in res])[best, cols_idx]
    return DubinsBatch(np.array(st), np.array(gl), r, lengths, words, params)


def _chunk_words(x0, y0, h0, x1, y1, h1, r, params: bool):
    """Yield (normalised length, t, p, q) for each word in :data:`WORDS` order; infeasible
    words have length inf. Mirrors :func:`_all_words` operation for operation."""
    inv_r = 1.0 / r
    X = (x1 - x0) * inv_r
    Y = (y1 - y0) * inv_r
    mag = np.abs(x0) + np.abs(y0)
    mag += np.abs(x1)
    mag += np.abs(y1)
    mag *= inv_r
    mag += np.abs(h0)
    mag += np.abs(h1)
    mag += 4.0
    tol = mag * _REL_TOL
    s0, c0, s1, c1 = np.sin(h0), np.cos(h0), np.sin(h1), np.cos(h1)

    shift = tol * INV_TWO_PI

    def mod(a: np.ndarray) -> np.ndarray:
        # a - 2pi*floor(a/2pi + tol/2pi): angles within tol below a full turn land a hair
        # below 0 and are clipped to 0 (zero arcs, not full turns); see angles.mod_2pi
        out = a * INV_TWO_PI
        out += shift
        np.floor(out, out=out)
        out *= -TWO_PI
        out += a
        return np.maximum(out, 0.0, out=out)

    def total(t, p, q):
        length = t + p
        length += q
        return length

    a, b = s0 - s1, c1 - c0
    # LSL
    vx, vy = X + a, Y + b
    d_ll, g_ll = _norm(vx, vy), np.arctan2(vy, vx)
    t, q = mod(g_ll - h0), mod(h1 - g_ll)
    same = d_ll <= tol
    if same.any():
        t[same] = 0.0
        q[same] = mod(h1 - h0)[same]
    yield total(t, d_ll, q), t, d_ll, q
    # RSR
    vx, vy = X - a, Y - b
    d_rr, g_rr = _norm(vx, vy), np.arctan2(vy, vx)
    t, q = mod(h0 - g_rr), mod(g_rr - h1)
    same = d_rr <= tol
    if same.any():
        t[same] = 0.0
        q[same] = mod(h0 - h1)[same]
    yield total(t, d_rr, q), t, d_rr, q
    # LSR / RSL
    ss, cs = s0 + s1, c0 + c1
    two = 2.0 - tol
    for sign in (1.0, -1.0):
        vx, vy = X + sign * ss, Y - sign * cs
        d = _norm(vx, vy)
        p = np.sqrt(np.maximum((d - 2.0) * (d + 2.0), 0.0))
        psi = np.arctan2(vy, vx)
        psi += sign * np.arctan2(2.0, p)
        if sign > 0:
            t, q = mod(psi - h0), mod(psi - h1)
        else:
            t, q = mod(h0 - psi), mod(h1 - psi)
        length = total(t, p, q)
        length[d < two] = np.inf
        yield length, t, p, q
    # RLR / LRL
    four = 4.0 + tol
    for d, g, sign in ((d_rr, g_rr, -1.0), (d_ll, g_ll, 1.0)):
        p = np.minimum(0.25 * d, 1.0)
        np.arcsin(p, out=p)
        p *= -2.0
        p += TWO_PI
        half = 0.5 * p
        if sign < 0:
            t = mod(h0 - g + half)
            q = mod(h0 - h1 - t + p)
        else:
            t = mod(g - h0 + half)
            q = mod(h1 - h0 - t + p)
        length = total(t, p, q)
        length[d > four] = np.inf
        yield length, t, p, q


def _norm(vx: np.ndarray, vy: np.ndarray) -> np.ndarray:
    # sqrt of squares, not hypot: libm hypot is several times slower and the arguments are
    # a few radii, nowhere near overflow; the scalar code uses the same formula
    out = vx * vx
    out += vy * vy
    return np.sqrt(out, out=out)


def _batch_inputs(starts, goals, radius):
    st = np.asarray(starts, dtype=float)
    gl = np.asarray(goals, dtype=float)
    for name, arr in (("starts", st), ("goals", gl)):
        if arr.ndim not in (1, 2) or arr.shape[-1] != 3:
            raise ValueError(
                f"{name} must have shape (n, 3) or (3,) of (x, y, heading); got {arr.shape}"
            )
    st, gl = np.atleast_2d(st), np.atleast_2d(gl)
    n = max(st.shape[0], gl.shape[0])
    for name, arr in (("starts", st), ("goals", gl)):
        if arr.shape[0] not in (1, n):
            raise ValueError(
                f"starts and goals must hold the same number of poses (or one); "
                f"got {st.shape[0]} and {gl.shape[0]}"
            )
        if not np.isfinite(arr).all():
            i = int(np.argmax(~np.isfinite(arr).all(axis=1)))
            raise ValueError(
                f"{name}[{i}] = {arr[i].tolist()} is not a finite pose; allowed: finite "
                "(x m, y m, heading rad)"
            )
    st = np.broadcast_to(st, (n, 3))
    gl = np.broadcast_to(gl, (n, 3))
    r = np.asarray(radius, dtype=float)
    if r.ndim > 1 or (r.ndim == 1 and r.shape[0] not in (1, n)):
        raise ValueError(f"radius must be a scalar or have shape ({n},); got {r.shape}")
    bad = ~(np.isfinite(r) & (r > 0))
    if bad.any():
        v = float(r.flat[int(np.argmax(bad))])
        raise ValueError(f"turning radius {v} is not allowed; allowed: a finite radius > 0 m")
    r = np.ascontiguousarray(np.broadcast_to(r, (n,)))
    return st, gl, r, n


def _columns(st: np.ndarray, gl: np.ndarray, sl: slice) -> tuple[np.ndarray, ...]:
    # one small transposed copy per chunk: contiguous columns stay in cache for ~40 uses
    a = np.ascontiguousarray(st[sl].T)
    b = np.ascontiguousarray(gl[sl].T)
    return a[0], a[1], a[2], b[0], b[1], b[2]


# ----------------------------------------------------------------------------- internals


def _check_radius(radius: float) -> float:
    try:
        r = float(radius)
    except (TypeError, ValueError):
        raise ValueError(
            f"turning radius {radius!r} is not allowed; allowed: a finite radius > 0 m"
        ) from None
    if not (math.isfinite(r) and r > 0):
        raise ValueError(f"turning radius {radius} is not allowed; allowed: a finite radius > 0 m")
    return r


def _check_pose(pose: Pose, name: str) -> tuple[float, float, float]:
    try:
        x, y, h = (float(v) for v in pose)
    except (TypeError, ValueError):
        raise ValueError(
            f"{name} pose {pose!r} is not allowed; allowed: three numbers (x m, y m, heading rad)"
        ) from None
    if not all(math.isfinite(v) for v in (x, y, h)):
        raise ValueError(
            f"{name} pose {(x, y, h)} is not finite; allowed: finite (x m, y m, heading rad)"
        )
    return x, y, h


def _fly(x: float, y: float, h: float, k: float, s: float, r: float):
    """Pose after ``s`` metres turning with curvature sign ``k`` (+1 L, -1 R, 0 S)."""
    if k == 0.0:
        return x + s * math.cos(h), y + s * math.sin(h), h
    dh = k * s / r
    # chord form: exact, and free of the cancellation of the centre form for tiny arcs
    chord = 2.0 * r * math.sin(0.5 * s / r)
    mid = h + 0.5 * dh
    return x + chord * math.cos(mid), y + chord * math.sin(mid), h + dh


def _fly_array(x, y, h, k, s, r):
    dh = k * s / r
    chord = np.where(k == 0.0, s, 2.0 * r * np.sin(0.5 * s / r))
    mid = h + 0.5 * dh
    return x + chord * np.cos(mid), y + chord * np.sin(mid), h + dh
