"""Minimum enclosing circle of a finite point set (Welzl's incremental algorithm).

Neither numpy nor scipy offers this, and shapely's version returns a polygon approximation, so
the classic incremental construction is written out here, in plain floats because the point sets
are small (tens of points) and Python scalar arithmetic beats numpy call overhead at that size.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Pt = tuple[float, float]
Circ = tuple[float, float, float]  # centre x, centre y, radius

_REL_TOL = 1e-14


def _inside(c: Circ, p: Pt, tol: float) -> bool:
    return math.hypot(p[0] - c[0], p[1] - c[1]) <= c[2] + tol


def circle_two(a: Pt, b: Pt) -> Circ:
    """Return the circle with diameter ``ab``."""
    cx, cy = 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])
    return cx, cy, 0.5 * math.hypot(a[0] - b[0], a[1] - b[1])


def circle_three(a: Pt, b: Pt, c: Pt) -> Circ:
    """Return the circumcircle of ``abc``, or the widest diametral circle if they are collinear."""
    bx, by = b[0] - a[0], b[1] - a[1]
    cx, cy = c[0] - a[0], c[1] - a[1]
    d = 2.0 * (bx * cy - by * cx)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    if abs(d) <= 1e-15 * (b2 + c2):
        return max((circle_two(a, b), circle_two(a, c), circle_two(b, c)), key=lambda k: k[2])
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return ux + a[0], uy + a[1], math.hypot(ux, uy)


def _with_boundary_point(points: Sequence[Pt], q: Pt, count: int, tol: float) -> Circ:
    """Smallest circle enclosing ``points[:count]`` with ``q`` on its boundary."""
    c: Circ = (q[0], q[1], 0.0)
    for j in range(count):
        p = points[j]
        if not _inside(c, p, tol):
            c = circle_two(q, p)
            for k in range(j):
                r = points[k]
                if not _inside(c, r, tol):
                    c = circle_three(q, p, r)
    return c


def minimum_enclosing_circle(points: Sequence[Pt], scale: float | None = None) -> Circ:
    """Return ``(cx, cy, r)`` of the smallest circle enclosing ``points``.

    Parameters
    ----------
    points : sequence of (float, float)
        At least one point. Putting likely support points (far from the centroid) first makes the
        incremental construction do less work; the result does not depend on the order.
    scale : float, optional
        A length typical of the coordinates; the in-circle test allows ``1e-14 * scale`` of
        rounding. Defaults to the largest coordinate magnitude. Callers should pass points
        centred near the origin: the predicates are then exact to rounding of the circle's size
        rather than of the coordinates (a point judged outside by rounding would be forced onto
        the boundary and the circle would no longer be the smallest).
    """
    if not points:
        raise ValueError("minimum_enclosing_circle needs at least one point")
    if scale is None:
        scale = max(max(abs(p[0]), abs(p[1])) for p in points) or 1.0
    tol = _REL_TOL * scale
    c: Circ = (points[0][0], points[0][1], 0.0)
    for i in range(1, len(points)):
        if not _inside(c, points[i], tol):
            c = _with_boundary_point(points, points[i], i, tol)
    return c


def add_point(points: list[Pt], circle: Circ, q: Pt, scale: float) -> Circ:
    """Append ``q`` to ``points`` and return their minimum enclosing circle, given ``circle`` for the rest."""
    tol = _REL_TOL * scale
    points.append(q)
    if _inside(circle, q, tol):
        return circle
    return _with_boundary_point(points, q, len(points) - 1, tol)
