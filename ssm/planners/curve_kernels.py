"""The vehicle path model of the planners (compiled): a planned vertex sequence flown by a
vehicle with a minimum turning radius r, as the dense polyline the planning kernels time,
sweep and hand to the vehicle (docs/decisions.md D63).

From its pose the vehicle reaches each vertex in turn by a turn at radius r followed by a
straight line (a Dubins CS path to a point with free final heading). A vertex inside the
turning circle on the side it lies is reached by the shorter of a CS path turning the other
way and a straight run on the current course until the vertex is on the turning circle,
then the turn (S C). The next vertex starts from the course the vehicle arrives with, so
the route is curvature-bounded (radius >= r) and tangent-continuous throughout.

Arcs are emitted as chords of at most ``ARC_STEP`` of turn; their points carry the kind
SEARCH and the candidate index ``CURVE``, the vertices keep theirs. As r -> 0 the route is
the polyline of the vertices.
"""

from __future__ import annotations

import math

from ssm.planners.jit import kernel

ARC_STEP = math.pi / 16  # most turn per chord: the chord is within 0.5 % of r of the arc
ORBIT_TURNS = 8  # most turns of the orbit that ends a short route
CURVE = -2  # candidate index of a point the turns add (not a planned vertex)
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
def _arc_points(px, py, th, side, r, turn, out_x, out_y, out_k, out_c, m, cap):
    """Emit the chords of a turn of ``turn`` rad from pose (px, py, th); returns the pose at
    its end and the new count."""
    sn, cs = math.sin(th), math.cos(th)
    cx = px - side * r * sn
    cy = py + side * r * cs
    pieces = math.ceil(turn / ARC_STEP - 1e-9)
    if pieces <= 0:
        return px, py, th, m
    d = side * turn / pieces
    cd, sd = math.cos(d), math.sin(d)
    ox, oy = px - cx, py - cy  # the radius vector, rotated chord by chord
    for _ in range(pieces):
        ox, oy = ox * cd - oy * sd, ox * sd + oy * cd
        if m < cap:
            out_x[m] = cx + ox
            out_y[m] = cy + oy
            out_k[m] = SEARCH
            out_c[m] = CURVE
            m += 1
    return cx + ox, cy + oy, th + side * turn, m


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
def fly_curve(x0, y0, th0, r, vx, vy, vk, vc, n, out_x, out_y, out_k, out_c, cap, rho=0.0,
              need=0.0, stop=math.inf):
    """The route through vertices ``v[:n]`` (kinds ``vk``, candidates ``vc``) flown from
    pose (x0, y0, th0) at turning radius ``r`` > 0, into ``out``; returns the point count
    (at most ``cap``: a longer route is cut there).

    A vertex is reached where the route first comes within ``rho`` of it (the point there
    is the route's vertex): the footprint covers a cell from a distance, so the route need
    not loop to pass over the centre. Of the near CS path, the far CS path and the
    straight-then-turn path, the shortest to that point is flown.

    A fixed wing cannot hold at the last vertex: a route shorter than ``need`` metres goes
    on as an orbit of radius r turning towards the last vertex, as far as ``need`` (or
    ``ORBIT_TURNS`` turns: a tiny orbit is a hold, as in the agile model).

    With ``stop`` the route ends at the first vertex at least ``stop`` metres along it (what
    a flight of a known length can use)."""
    px, py, th = x0, y0, th0
    m = 0
    length = 0.0
    for s in range(n):
        if m >= cap or length >= stop:
            break
        tx, ty = vx[s], vy[s]
        if math.hypot(tx - px, ty - py) > max(rho, _EPS):
            best, b_run, b_side, b_turn, b_str = shortest_leg(px, py, th, r, tx, ty, rho)
            if b_run > _EPS:
                px += b_run * math.cos(th)
                py += b_run * math.sin(th)
                if (b_turn > 0.0 or b_str > _EPS) and m < cap:
                    out_x[m], out_y[m], out_k[m], out_c[m] = px, py, SEARCH, CURVE
                    m += 1
            px, py, th, m = _arc_points(px, py, th, b_side, r, b_turn, out_x, out_y, out_k,
                                        out_c, m, cap)
            if b_str > _EPS:
                px += b_str * math.cos(th)
                py += b_str * math.sin(th)
            elif m > 0 and out_c[m - 1] == CURVE and b_turn > 0.0:
                m -= 1  # the turn ends on the vertex: the vertex replaces its last chord
            length += best
        if m < cap:
            out_x[m], out_y[m], out_k[m], out_c[m] = px, py, vk[s], vc[s]
            m += 1
    if length < need and m < cap:
        side = 1.0
        if n > 0:
            dx, dy = vx[n - 1] - px, vy[n - 1] - py
            side = -1.0 if math.cos(th) * dy - math.sin(th) * dx < 0.0 else 1.0
        turn = min((need - length) / r, ORBIT_TURNS * _TWO_PI)
        px, py, th, m = _arc_points(px, py, th, side, r, turn, out_x, out_y, out_k, out_c, m,
                                    cap)
    return m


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


@kernel
def curve_capacity(n, need, r):
    """Most points :func:`fly_curve` makes of ``n`` vertices (a full turn before each) and
    an orbit of ``need`` metres at radius ``r``."""
    orbit = min(need / (r * ARC_STEP), ORBIT_TURNS * _TWO_PI / ARC_STEP)
    return n * (int(_TWO_PI / ARC_STEP) + 3) + int(orbit) + 10


# ------------------------------------------------------------------ the predicted flight

L1_DAMPING = 0.75  # the Dubins vehicle's (and ArduPlane's) L1 damping; K = 4 damping^2
_SIN_CAPTURE = math.sqrt(0.5)
_COS_INDECISION = math.cos(0.9 * math.pi)  # |eta| beyond 0.9 pi: keep the turn (ArduPlane)


@kernel
def _sin_eta(px, py, c, s, ax, ay, ux, uy, l1):
    """(sin eta, cos eta) of flight.guidance._track_eta for a vehicle at (px, py) on course
    (cos, sin) = (c, s), without its angles (the speed cancels)."""
    rx, ry = px - ax, py - ay
    xtrack = ux * ry - uy * rx
    along = ux * rx + uy * ry
    dist_a = math.hypot(rx, ry)
    if dist_a > l1 and along < -_SIN_CAPTURE * dist_a:  # behind the leg: fly to its start
        return (c * -ry - s * -rx) / dist_a, (c * -rx + s * -ry) / dist_a
    s1 = -max(-_SIN_CAPTURE, min(_SIN_CAPTURE, xtrack / l1))
    c1 = math.sqrt(1.0 - s1 * s1)
    s2 = c * uy - s * ux
    c2 = c * ux + s * uy
    return s1 * c2 + c1 * s2, c1 * c2 - s1 * s2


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
    updates every r / 4 metres at most. ``out`` gets the position after each of ``steps``
    steps of ``step`` metres, and each route vertex (kind SEARCH or a target's, candidate
    index not CURVE) where the guidance passes it; after them the vertices not reached, as
    planned. Returns the point count (at most ``cap``)."""
    l1 = 2.0 * r
    gain = 4.0 * L1_DAMPING * L1_DAMPING
    accept = max(r, l1 / gain)
    sub = max(1, math.ceil(4.0 * step / r))
    ds = step / sub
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
                                      and math.hypot(bx - px, by - py) > accept):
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
                curv = max(-1.0 / r, min(1.0 / r, gain / l1 * se))
            else:
                curv = 0.5 / r  # orbiting the last vertex (at twice r, counter-clockwise)
            turn = curv * ds
            if abs(turn) < 1e-12:
                px += ds * c
                py += ds * s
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
