"""The vehicle path model of the planners (compiled, docs/decisions.md D63, D66): a planned
waypoint sequence flown by a vehicle with a minimum turning radius r.

* The predicted flight (:func:`fly_l1`): the Dubins vehicle's L1 guidance (ArduPlane's law)
  flying the waypoints, integrated on the distance flown -- where the planners' footprints
  are, step by step, when they value a base trajectory.
* Turning distances (:func:`shortest_leg`): the shortest way from a pose to within a reach
  of a point (a Dubins CS path with free final heading, or straight-then-turn inside the
  turning circle), for the first base trajectory nearest along the vehicle's turns
  (:func:`ssm.planners.kernels.nearest_tour`).

The points the flight adds carry the kind SEARCH and the candidate index ``CURVE``; the
waypoints keep theirs.
"""

from __future__ import annotations

import math

from ssm.planners.jit import kernel

CURVE = -2  # candidate index of a point the flight adds (not a planned vertex)
SEARCH = -1  # kind of a search vertex; a monitoring vertex's kind is its known-target index
_TWO_PI = 2.0 * math.pi
_EPS = 1e-9


@kernel
def _ccw(a):
    """``a`` wrapped to [0, 2 pi), with a turn of 2 pi - eps (rounding) as none."""
    a = a % _TWO_PI
    return 0.0 if a > _TWO_PI - 1e-9 else a


@kernel
def _cs(px, py, th, side, r, tx, ty):
    """The turn (rad, >= 0) and straight (m) of the CS path from pose (px, py, th) turning
    to ``side`` (+1 left, -1 right) at radius r to (tx, ty); turn -1 if (tx, ty) lies inside
    that turning circle."""
    cx = px - side * r * math.sin(th)
    cy = py + side * r * math.cos(th)
    dc = math.hypot(tx - cx, ty - cy)
    if dc < r * (1.0 - 1e-12):
        return -1.0, 0.0
    beta = math.acos(min(r / dc, 1.0)) if dc > 0.0 else 0.0
    phi_t = math.atan2(ty - cy, tx - cx)
    phi0 = math.atan2(py - cy, px - cx)
    leave = phi_t - side * beta
    turn = _ccw(side * (leave - phi0))
    return turn, math.sqrt(max(dc * dc - r * r, 0.0))


@kernel
def _entry_on_line(px, py, ux, uy, tx, ty, rho):
    """The first distance s >= 0 along the ray (px, py) + s u within ``rho`` of (tx, ty)
    (inf if none)."""
    wx, wy = tx - px, ty - py
    wu = wx * ux + wy * uy
    disc = wu * wu - (wx * wx + wy * wy) + rho * rho
    if disc < 0.0:
        return math.inf
    s = wu - math.sqrt(disc)
    if s >= 0.0:
        return s
    return 0.0 if wu + math.sqrt(disc) >= 0.0 else math.inf


@kernel
def _entry_on_arc(px, py, th, side, r, tx, ty, rho):
    """The first turn a >= 0 on the circle of radius r to ``side`` from pose (px, py, th)
    after which the vehicle is within ``rho`` of (tx, ty) (inf if never)."""
    cx = px - side * r * math.sin(th)
    cy = py + side * r * math.cos(th)
    dc = math.hypot(tx - cx, ty - cy)
    if dc <= 0.0:
        return 0.0 if r <= rho else math.inf
    c = (r * r + dc * dc - rho * rho) / (2.0 * r * dc)
    if c > 1.0:
        return math.inf
    alpha = math.acos(max(c, -1.0))
    psi0 = math.atan2(py - cy, px - cx) - math.atan2(ty - cy, tx - cx)
    if side > 0.0:
        return _ccw(-alpha - psi0)
    return _ccw(psi0 - alpha)


@kernel
def _truncated(px, py, th, r, run, side, turn, straight, tx, ty, rho):
    """The S(run) C(side, turn) S(straight) path from pose (px, py, th), cut where it first
    comes within ``rho`` of (tx, ty): (run, turn, straight, length) of the cut path."""
    ux, uy = math.cos(th), math.sin(th)
    s = _entry_on_line(px, py, ux, uy, tx, ty, rho)
    if s <= run:
        return s, 0.0, 0.0, s
    qx, qy = px + run * ux, py + run * uy
    a = _entry_on_arc(qx, qy, th, side, r, tx, ty, rho)
    if a <= turn:
        return run, a, 0.0, run + r * a
    cx = qx - side * r * uy
    cy = qy + side * r * ux
    phi = math.atan2(qy - cy, qx - cx) + side * turn
    hx, hy = cx + r * math.cos(phi), cy + r * math.sin(phi)
    h = th + side * turn
    s = min(_entry_on_line(hx, hy, math.cos(h), math.sin(h), tx, ty, rho), straight)
    return run, turn, s, run + r * turn + s


@kernel
def shortest_leg(px, py, th, r, tx, ty, rho):
    """The shortest way at turning radius r from pose (px, py, th) to within ``rho`` of
    (tx, ty): of the near CS path, the far CS path and the straight-then-turn path, each cut
    where it first comes within ``rho``: (length, run, side, turn, straight) of
    S(run) C(side, turn) S(straight)."""
    cross = math.cos(th) * (ty - py) - math.sin(th) * (tx - px)
    side = 1.0 if cross >= 0.0 else -1.0
    best, b_run, b_side, b_turn, b_str = math.inf, 0.0, side, 0.0, 0.0
    inside = False  # the vertex lies inside the near turning circle
    for option in range(3):
        o_side, run = (side if option != 1 else -side), 0.0
        if option == 2:
            if not inside:
                continue  # outside the near circle: the near CS is the one
            run, turn = _straight_then_turn(px, py, th, side, r, tx, ty)
            straight = 0.0
        else:
            if option == 1 and best < math.inf and not inside:
                continue  # outside the near circle the far CS is the longer way
            turn, straight = _cs(px, py, th, o_side, r, tx, ty)
            if turn < 0.0:  # inside this circle: its arc may still pass near enough
                turn, straight = math.inf, 0.0
                inside = inside or option == 0
        c_run, c_turn, c_str, length = _truncated(px, py, th, r, run, o_side, turn, straight,
                                                  tx, ty, rho)
        if length < best:
            best, b_run, b_side, b_turn, b_str = length, c_run, o_side, c_turn, c_str
    return best, b_run, b_side, b_turn, b_str


@kernel
def leg_end(px, py, th, r, run, side, turn, straight):
    """The pose at the end of S(run) C(side, turn) S(straight) from (px, py, th)."""
    px += run * math.cos(th)
    py += run * math.sin(th)
    if turn > 0.0:
        cx = px - side * r * math.sin(th)
        cy = py + side * r * math.cos(th)
        phi = math.atan2(py - cy, px - cx) + side * turn
        px, py, th = cx + r * math.cos(phi), cy + r * math.sin(phi), th + side * turn
    return px + straight * math.cos(th), py + straight * math.sin(th), th


@kernel
def _straight_then_turn(px, py, th, side, r, tx, ty):
    """For (tx, ty) inside the turning circle on ``side``: the straight run (m) on course
    ``th`` after which it lies on the circle, and the turn (rad) that then reaches it."""
    ux, uy = math.cos(th), math.sin(th)
    wx = tx - (px - side * r * uy)
    wy = ty - (py + side * r * ux)
    wu = wx * ux + wy * uy
    run = wu + math.sqrt(max(wu * wu - (wx * wx + wy * wy) + r * r, 0.0))
    qx, qy = px + run * ux, py + run * uy
    cx = qx - side * r * uy
    cy = qy + side * r * ux
    turn = _ccw(side * (math.atan2(ty - cy, tx - cx) - math.atan2(qy - cy, qx - cx)))
    return run, turn


@kernel
def course_at(px, py, seg, vx, vy, n, fallback):
    """The course of a vehicle at (px, py) on a dense route flying towards vertex ``seg``
    (the last leg's course once it is past the end; ``fallback`` with no leg)."""
    if seg < n:
        dx, dy = vx[seg] - px, vy[seg] - py
        if math.hypot(dx, dy) > _EPS:
            return math.atan2(dy, dx)
    for s in range(min(seg, n) - 1, 0, -1):
        dx, dy = vx[s] - vx[s - 1], vy[s] - vy[s - 1]
        if math.hypot(dx, dy) > _EPS:
            return math.atan2(dy, dx)
    return fallback


@kernel
def reach(k, h, r):
    """How near (m) a route of turning radius r must come to a vertex: within (k - 1/2)
    cells of a cell's centre the (2k+1)-cell footprint covers it with half a cell to spare;
    at most r, so that as r -> 0 the route passes through the vertices (the agile model)."""
    return min(max(k - 0.5, 0.0) * h, r)


# ------------------------------------------------------------------ the predicted flight

L1_DAMPING = 0.75  # the Dubins vehicle's (and ArduPlane's) L1 damping; K = 4 damping^2
# The replica updates its guidance at least every metre flown (the Dubins vehicle's 50 Hz is
# 0.4 m at 20 m/s): every 4 m, a waypoint behind the vehicle was turned to the other way in
# a quarter of the plans at r = 20 m (D66).
GUIDANCE_STEP = 1.0
_SIN_CAPTURE = math.sqrt(0.5)
_COS_INDECISION = math.cos(0.9 * math.pi)  # |eta| beyond 0.9 pi: keep the turn (ArduPlane)


@kernel
def _sin_eta(px, py, c, s, ax, ay, ux, uy, l1):
    """(sin eta, cos eta) of flight.guidance._track_eta for a vehicle at (px, py) on course
    (cos, sin) = (c, s), without its angles (the speed cancels)."""
    rx, ry = px - ax, py - ay
    xtrack = ux * ry - uy * rx
    along = ux * rx + uy * ry
    d2 = rx * rx + ry * ry
    if d2 > l1 * l1 and along < 0.0 and along * along > 0.5 * d2:
        # behind the leg (more than 45 deg off it, beyond L1): fly to its start
        dist_a = math.sqrt(d2)
        return (c * -ry - s * -rx) / dist_a, (c * -rx + s * -ry) / dist_a
    s1 = -max(-_SIN_CAPTURE, min(_SIN_CAPTURE, xtrack / l1))
    c1 = math.sqrt(1.0 - s1 * s1)
    s2 = c * uy - s * ux
    c2 = c * ux + s * uy
    return s1 * c2 + c1 * s2, c1 * c2 - s1 * s2


@kernel
def _loiter_curvature(px, py, c, s, cx, cy, r, l1, gain):
    """The curvature (1/m) of flight.guidance's loiter demand (ArduPlane's L1 loiter, the
    Dubins vehicle's default: radius 2 r counter-clockwise about (cx, cy)) for a vehicle at
    (px, py) on course (c, s), per V^2 (the speed cancels), bounded by 1 / r."""
    radius = 2.0 * r
    rx, ry = px - cx, py - cy
    rho = math.hypot(rx, ry)
    if rho > 1e-9:
        ux, uy = rx / rho, ry / rho
    else:  # on the centre: any radial direction works, take the course's
        ux, uy = c, s
    v_radial = c * ux + s * uy
    v_tangent = ux * s - uy * c  # + when circling counter-clockwise
    # sin of eta_cap = atan2(v_tangent, -v_radial) clamped to +-90 deg ((c, s) is a unit
    # vector, so its components are eta_cap's sine and cosine)
    sin_cap = v_tangent if v_radial <= 0.0 else (1.0 if v_tangent >= 0.0 else -1.0)
    k_capture = gain / l1 * sin_cap
    error = rho - radius
    omega = 2.0 * L1_DAMPING / l1  # 2 pi / period, per V
    k_pd = omega * omega * error + 2.0 * L1_DAMPING * omega * v_radial
    if v_radial > 0.0 and v_tangent < 0.0:  # leaving the wrong way round
        k_pd = max(k_pd, 0.0)
    k_circle = k_pd + v_tangent * v_tangent / max(0.5 * radius, radius + error)
    k = k_capture if error > 0.0 and k_capture < k_circle else k_circle
    return max(-1.0 / r, min(1.0 / r, k))


@kernel
def predicts_flight(r, step):
    """Whether the model times the vehicle's guidance along a route (radius r) rather than
    the route itself: not for a radius below one step of flight, where the vehicle turns
    within a step and the route (the polyline, as r -> 0) is what it flies."""
    return r >= step


@kernel
def fly_l1(x0, y0, th0, r, step, steps, rx, ry, rk, rc, n, out_x, out_y, out_k, out_c, cap):
    """The flight the Dubins vehicle of turning radius ``r`` makes of the route ``r*[:n]``
    from pose (x0, y0, th0): its L1 guidance with the vehicle's defaults (L1 = 2 r, damping
    0.75, acceptance radius r, lateral acceleration at most V^2 / r; flight.dubins_vehicle,
    flight.guidance), integrated on the distance flown (the speed cancels) with guidance
    updates every r / 4 and every GUIDANCE_STEP metres at most; past the last vertex it
    loiters about it (:func:`_loiter_curvature`). ``out`` gets the position after each of
    ``steps`` steps of ``step`` metres, and each route vertex (kind SEARCH or a target's,
    candidate index not CURVE) where the guidance passes it; after them the vertices not
    reached, as planned. Returns the point count (at most ``cap``)."""
    l1 = 2.0 * r
    gain = 4.0 * L1_DAMPING * L1_DAMPING
    accept = max(r, l1 / gain)
    sub = max(1, math.ceil(4.0 * step / r), math.ceil(step / GUIDANCE_STEP))
    ds = step / sub
    k_max = 1.0 / r
    ct_max, st_max = math.cos(k_max * ds), math.sin(k_max * ds)  # a turn at the limit
    accept2 = accept * accept
    px, py = x0, y0
    c, s = math.cos(th0), math.sin(th0)
    ax, ay = x0, y0
    leg = 0
    bx, by, ux, uy, length = 0.0, 0.0, 1.0, 0.0, 0.0
    fresh = True  # the active leg's geometry is to be computed
    last_s, last_c = 0.0, 1.0
    m = 0
    for _ in range(steps):
        for _q in range(sub):
            while leg < n:
                if fresh:
                    bx, by = rx[leg], ry[leg]
                    length = math.hypot(bx - ax, by - ay)
                    if length > 1e-9:
                        ux, uy = (bx - ax) / length, (by - ay) / length
                    fresh = False
                if length > 1e-9 and ((px - ax) * ux + (py - ay) * uy < length
                                      and (bx - px) ** 2 + (by - py) ** 2 > accept2):
                    break
                if rc[leg] != CURVE and m < cap:
                    out_x[m], out_y[m], out_k[m], out_c[m] = px, py, rk[leg], rc[leg]
                    m += 1
                if length > 1e-9:
                    ax, ay = bx, by
                leg += 1
                fresh = True
                last_s, last_c = 0.0, 1.0
            if leg < n:
                se, ce = _sin_eta(px, py, c, s, ax, ay, ux, uy, l1)
                # ArduPlane's indecision rule: with the L1 point nearly behind, keep the turn
                if ce < _COS_INDECISION and last_c < _COS_INDECISION and se * last_s < 0.0:
                    se, ce = last_s, last_c
                last_s, last_c = se, ce
                if ce < 0.0:  # |eta| clamped to 90 deg
                    se = 1.0 if se >= 0.0 else -1.0
                curv = max(-k_max, min(k_max, gain / l1 * se))
            elif n > 0:  # past the last vertex: ArduPlane's loiter about it, as the vehicle
                curv = _loiter_curvature(px, py, c, s, rx[n - 1], ry[n - 1], r, l1, gain)
            else:
                curv = 0.5 / r
            turn = curv * ds
            if abs(turn) < 1e-12:
                px += ds * c
                py += ds * s
            else:
                if curv == k_max or curv == -k_max:
                    ct, st = ct_max, st_max if curv > 0.0 else -st_max
                else:
                    ct, st = math.cos(turn), math.sin(turn)
                c2, s2 = c * ct - s * st, s * ct + c * st
                px += (s2 - s) / curv
                py -= (c2 - c) / curv
                c, s = c2, s2
        if m < cap:
            out_x[m], out_y[m], out_k[m], out_c[m] = px, py, SEARCH, CURVE
            m += 1
    for v in range(leg, n):
        if rc[v] != CURVE and m < cap:
            out_x[m], out_y[m], out_k[m], out_c[m] = rx[v], ry[v], rk[v], rc[v]
            m += 1
    return m
