"""Compiled twins of Welzl's circle, the farthest point and the exact Chebyshev circle.

Twins of :mod:`uavloc.region.enclosing`, :func:`uavloc.region.queries.farthest_point` and the
exchange method of :mod:`uavloc.region.chebyshev`.

The same predicates with the same tolerances (and Welzl's lengths rounded as Python's
``math.hypot`` rounds them, ``uavloc.kernels._hypot``): in-circle tests within ``1e-14`` of
the scale, the farthest candidate's ties within the region's tolerance broken by the smallest
``(x, y)``, the exchange stopped when the bounds agree to ``rtol`` of the scale. Points are rows
of an (n, 2) array; arcs are given by their centres (A, 2), radii, start angles and spans.
"""

from __future__ import annotations

import math

import numpy as np

from uavloc.kernels._hypot import hypot
from uavloc.kernels._jit import njit
from uavloc.kernels._sorting import argsort_stable

_REL_TOL = 1e-14


@njit
def _inside(cx, cy, cr, px, py, tol):
    """``hypot(p - c) <= cr + tol`` with Python's correctly rounded hypot, decided cheaply when clear.

    The squared distance in plain arithmetic is within a few units in the last place of the exact
    one, so outside a relative band of 1e-12 about the limit it decides as the correctly rounded
    length does (rounding is monotone and the limit is a float); only inside the band, or for
    inf and NaN, the exact length is computed.
    """
    dx, dy = px - cx, py - cy
    lim = cr + tol
    d2, l2 = dx * dx + dy * dy, lim * lim
    if d2 < l2 * (1.0 - 1e-12) and l2 > 1e-280:
        return True
    if d2 > l2 * (1.0 + 1e-12) and l2 > 1e-280:
        return False
    return hypot(dx, dy) <= lim


@njit
def _circle_two(ax, ay, bx, by):
    return 0.5 * (ax + bx), 0.5 * (ay + by), 0.5 * hypot(ax - bx, ay - by)


@njit
def _circle_three(ax, ay, bx_, by_, cx_, cy_):
    bx, by = bx_ - ax, by_ - ay
    cx, cy = cx_ - ax, cy_ - ay
    d = 2.0 * (bx * cy - by * cx)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    if abs(d) <= 1e-15 * (b2 + c2):  # collinear: the widest diametral circle (first of equals)
        best = _circle_two(ax, ay, bx_, by_)
        other = _circle_two(ax, ay, cx_, cy_)
        if other[2] > best[2]:
            best = other
        other = _circle_two(bx_, by_, cx_, cy_)
        if other[2] > best[2]:
            best = other
        return best
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return ux + ax, uy + ay, hypot(ux, uy)


@njit
def _with_boundary_point(pts, qx, qy, count, tol):
    """Smallest circle enclosing ``pts[:count]`` with ``q`` on its boundary."""
    cx, cy, cr = qx, qy, 0.0
    for j in range(count):
        px, py = pts[j, 0], pts[j, 1]
        if not _inside(cx, cy, cr, px, py, tol):
            cx, cy, cr = _circle_two(qx, qy, px, py)
            for m in range(j):
                rx, ry = pts[m, 0], pts[m, 1]
                if not _inside(cx, cy, cr, rx, ry, tol):
                    cx, cy, cr = _circle_three(qx, qy, px, py, rx, ry)
    return cx, cy, cr


@njit
def minimum_enclosing_circle(pts, n, scale):
    """``(cx, cy, r)`` of the smallest circle enclosing ``pts[:n]`` (``n >= 1``)."""
    tol = _REL_TOL * scale
    cx, cy, cr = pts[0, 0], pts[0, 1], 0.0
    for i in range(1, n):
        if not _inside(cx, cy, cr, pts[i, 0], pts[i, 1], tol):
            cx, cy, cr = _with_boundary_point(pts, pts[i, 0], pts[i, 1], i, tol)
    return cx, cy, cr


@njit
def _on_arc(theta, start, span):
    """Whether the angle lies on the arc, as ``Arcs.contains_angle``."""
    return (theta - start) % (2.0 * math.pi) <= span


@njit
def farthest_point(cen, rad, start, span, px, py, tol):
    """The point of the arcs farthest from ``p`` and its distance (the reference's candidates and ties)."""
    n = rad.shape[0]
    best = -np.inf
    # candidates: the radial point of every arc, then both ends of every arc
    cand = np.empty((3 * n, 2))
    dist = np.empty(3 * n)
    for i in range(n):
        vx, vy = cen[i, 0] - px, cen[i, 1] - py
        vn = math.hypot(vx, vy)
        theta = math.atan2(vy, vx)
        if _on_arc(theta, start[i], span[i]) and vn > 0.0:
            dist[i] = vn + rad[i]
            cand[i, 0], cand[i, 1] = cen[i, 0] + rad[i] * vx / vn, cen[i, 1] + rad[i] * vy / vn
        else:
            dist[i] = -np.inf
            cand[i, 0], cand[i, 1] = np.nan, np.nan
        for e in range(2):
            ang = start[i] + span[i] if e == 1 else start[i]
            qx, qy = cen[i, 0] + rad[i] * math.cos(ang), cen[i, 1] + rad[i] * math.sin(ang)
            m = n + 2 * i + e
            cand[m, 0], cand[m, 1] = qx, qy
            dist[m] = math.hypot(qx - px, qy - py)
    for m in range(3 * n):
        best = max(best, dist[m])
    # within the tolerance of the best: the smallest (x, y), the first of equals
    pick = -1
    for m in range(3 * n):
        if -dist[m] <= -best + tol and (
            pick < 0
            or cand[m, 0] < cand[pick, 0]
            or (cand[m, 0] == cand[pick, 0] and cand[m, 1] < cand[pick, 1])
        ):
            pick = m
    return cand[pick, 0], cand[pick, 1], dist[pick]


@njit
def chebyshev(cen, rad, start, span, scale, tol, max_iter, rtol):
    """The exchange method on non-empty arcs: (centre x, centre y, radius, lower bound, iterations)."""
    n = rad.shape[0]
    # origin: the middle of the box of the arcs' ends (Welzl's predicates round at the region's size)
    lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
    for i in range(n):
        for ang in (start[i], start[i] + span[i]):
            ex, ey = cen[i, 0] + rad[i] * math.cos(ang), cen[i, 1] + rad[i] * math.sin(ang)
            lo_x, hi_x = min(lo_x, ex), max(hi_x, ex)
            lo_y, hi_y = min(lo_y, ey), max(hi_y, ey)
    ox, oy = 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)
    # witnesses: four points of every arc, far ones (from their mean) first
    count = 4 * n
    pts = np.empty((count + max_iter, 2))
    for i in range(n):
        for f in range(4):
            ang = start[i] + span[i] * (f / 3.0)
            pts[4 * i + f, 0] = cen[i, 0] - ox + rad[i] * math.cos(ang)
            pts[4 * i + f, 1] = cen[i, 1] - oy + rad[i] * math.sin(ang)
    mx, my = 0.0, 0.0
    for m in range(count):
        mx += pts[m, 0]
        my += pts[m, 1]
    mx, my = mx / count, my / count
    key = np.empty(count)
    for m in range(count):
        key[m] = -math.sqrt((pts[m, 0] - mx) ** 2 + (pts[m, 1] - my) ** 2)
    order = argsort_stable(key, count)
    head = np.empty((count, 2))
    for m in range(count):
        head[m, 0], head[m, 1] = pts[m, 0], pts[m, 1]
    for m in range(count):
        pts[m, 0], pts[m, 1] = head[order[m], 0], head[order[m], 1]
    ccx, ccy, lower = minimum_enclosing_circle(pts, count, scale)
    best_x, best_y, best_r = ccx + ox, ccy + oy, np.inf
    iterations = 0
    welzl_tol = _REL_TOL * scale
    while iterations < max_iter:
        iterations += 1
        qx, qy, dist = farthest_point(cen, rad, start, span, ccx + ox, ccy + oy, tol)
        if dist < best_r:
            best_x, best_y, best_r = ccx + ox, ccy + oy, dist
        if best_r - lower <= rtol * scale:
            break
        pts[count, 0], pts[count, 1] = qx - ox, qy - oy
        count += 1
        if not _inside(ccx, ccy, lower, qx - ox, qy - oy, welzl_tol):
            ccx, ccy, lower = _with_boundary_point(pts, qx - ox, qy - oy, count - 1, welzl_tol)
    return best_x, best_y, best_r, min(lower, best_r), iterations
