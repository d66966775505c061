"""The step set ``U_n(u_{n-1})`` of (11): where the next waypoint may be.

``U_n(u_{n-1}) = {u in [0, L_x] x [0, L_y] : |u - u_{n-1}| <= V_max Delta_f}``, a disk of the step
radius intersected with the area. Every planner's waypoint is checked against it, and the helpers
here give exact projections onto it and polar grids of candidate points in it.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from uavloc.arrays import BoolArray, FloatArray
from uavloc.kernels import GeometryPath, compiled
from uavloc.scenario import Scenario

#: Slack allowed on the step bound and the area when checking a waypoint, metres.
FEASIBILITY_TOL_M = 1e-6


def infeasibility(waypoint_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario) -> str:
    """Return why ``waypoint_m`` is not in ``U_n(previous_m)``, or ``""`` if it is."""
    u = np.asarray(waypoint_m, dtype=float)
    if u.shape != (2,) or not np.all(np.isfinite(u)):
        return f"is not a finite point: {u!r}"
    lx, ly = scenario.area_m
    tol = FEASIBILITY_TOL_M
    if not (-tol <= u[0] <= lx + tol and -tol <= u[1] <= ly + tol):
        return f"({u[0]:.3f}, {u[1]:.3f}) is outside the area"
    step = float(np.hypot(*(u - np.asarray(previous_m, dtype=float))))
    if step > scenario.step_m + tol:
        return f"is {step:.3f} m from the previous one, more than the step bound {scenario.step_m:g} m"
    return ""


def in_area(points_m: ArrayLike, scenario: Scenario) -> BoolArray:
    """Whether each point (rows of ``points_m``, or one point) lies in ``[0, L_x] x [0, L_y]``."""
    p = np.asarray(points_m, dtype=float)
    return np.all((p >= 0.0) & (p <= np.asarray(scenario.area_m, dtype=float)), axis=-1)


def project_to_step_set(point_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario) -> FloatArray:
    """Return the point of ``U_n(previous_m)`` nearest to ``point_m``, exactly.

    ``U_n`` is the disk of the step radius intersected with the area. The nearest point of this
    convex set lies in its interior (the point itself), on the disk's arc, on a box edge, or at
    a corner where they meet; the candidates of each kind are checked and the nearest feasible
    one is returned.
    """
    p = np.asarray(point_m, dtype=float)
    c = np.asarray(previous_m, dtype=float)
    r = scenario.step_m
    lx, ly = scenario.area_m
    lo, hi = np.zeros(2), np.array([lx, ly])

    def ok(q: FloatArray) -> bool:
        return bool(np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9) and np.hypot(*(q - c)) <= r + 1e-9)

    cands = [np.clip(p, lo, hi)]
    d = p - c
    dn = float(np.hypot(*d))
    cands.append(c + d * (r / dn) if dn > r else p.copy())
    for axis, value in ((0, 0.0), (0, lx), (1, 0.0), (1, ly)):
        other = 1 - axis
        off = value - c[axis]
        if abs(off) > r:
            continue
        half = math.sqrt(r * r - off * off)
        lo_o, hi_o = max(c[other] - half, lo[other]), min(c[other] + half, hi[other])
        if lo_o > hi_o:
            continue
        for t in (np.clip(p[other], lo_o, hi_o), lo_o, hi_o):
            q = np.empty(2)
            q[axis], q[other] = value, t
            cands.append(q)
    feasible = [q for q in cands if ok(q)]
    if not feasible:  # c itself is feasible whenever the mission is; keep it as the last resort
        return np.clip(c, lo, hi)
    best = min(feasible, key=lambda q: float(np.hypot(*(q - p))))
    # Clip the rounding of the arc candidates back into the set.
    best = np.clip(best, lo, hi)
    dist = float(np.hypot(*(best - c)))
    return best if dist <= r else c + (best - c) * (r / dist)


def project_many(
    points_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario, *, geometry: GeometryPath | None = None
) -> FloatArray:
    """:func:`project_to_step_set` of every row of ``points_m``, shape (n, 2).

    ``geometry`` chooses the compiled twin (:mod:`uavloc.kernels.stepset`, the same operations in
    the same order) or the loop over :func:`project_to_step_set`.
    """
    pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
    c = np.asarray(previous_m, dtype=float).reshape(2)
    if compiled(geometry):
        from uavloc.kernels import stepset as kernel

        lx, ly = (float(v) for v in scenario.area_m)
        return kernel.project_many(pts, float(c[0]), float(c[1]), float(scenario.step_m), lx, ly)
    return np.array([project_to_step_set(p, c, scenario) for p in pts]).reshape(-1, 2)


def toward(target_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario) -> FloatArray:
    """The point of ``U_n(previous_m)`` nearest to ``target_m``: one full step toward it, or onto it."""
    return project_to_step_set(target_m, previous_m, scenario)


def step_set_grid(
    previous_m: FloatArray,
    scenario: Scenario,
    rings: int,
    angles: int,
    radius_m: float | None = None,
    center_m: FloatArray | None = None,
) -> FloatArray:
    """Polar grid points of ``U_n(previous_m)`` (or of a smaller disk around ``center_m``), inside it.

    The centre comes first, then ``rings`` circles of ``angles`` points each; points outside
    ``U_n`` are dropped.
    """
    r = scenario.step_m if radius_m is None else radius_m
    c = previous_m if center_m is None else center_m
    rad = r * np.arange(1, rings + 1) / rings
    ang = 2 * np.pi * np.arange(angles) / angles
    pts = c + np.stack([np.outer(rad, np.cos(ang)), np.outer(rad, np.sin(ang))], axis=-1).reshape(-1, 2)
    pts = np.vstack([c[None, :], pts])
    lx, ly = scenario.area_m
    ok = (
        (pts[:, 0] >= 0)
        & (pts[:, 0] <= lx)
        & (pts[:, 1] >= 0)
        & (pts[:, 1] <= ly)
        & (np.hypot(*(pts - previous_m).T) <= scenario.step_m)
    )
    return pts[ok]


# --------------------------------------------------------------------------- convex minimization
#: ``fgh(x, y) -> (f, f_x, f_y, f_xx, f_xy, f_yy)``: a smooth function of two variables and its derivatives.
Derivatives = Callable[[float, float], tuple[float, float, float, float, float, float]]

#: Points sampled on each boundary piece of the step set before the local refinement.
_BOUNDARY_SAMPLES = 25


def minimize_over_step_set(
    fgh: Derivatives,
    center: tuple[float, float],
    radius: float,
    lo: tuple[float, float],
    hi: tuple[float, float],
    start: tuple[float, float] | None = None,
) -> tuple[float, float]:
    """Minimize a smooth convex function over a disk intersected with a box, to ~1e-12 of the radius.

    This is ``U_n`` (the step disk around ``u_{n-1}`` inside the area), in whatever units the caller
    uses. The planners' two-variable subproblems (an SCA step, the waypoint block of ACO) are this
    problem: solved here in plain floats in tens of microseconds, where a conic solver through cvxpy
    takes milliseconds. Damped Newton from ``start`` finds the unconstrained minimum; if it lies
    outside, the minimum is on the boundary: the circle's arcs inside the box and the box's edges
    inside the circle. Each piece is sampled and its best sample refined by a safeguarded Newton
    method along the piece (the function is convex, so the best refined point is the minimum).
    """
    cx, cy = center
    x, y = (cx, cy) if start is None else start
    f, gx, gy, hxx, hxy, hyy = fgh(x, y)
    tol = 1e-13 * radius
    for _ in range(100):
        sx, sy = _newton_step(gx, gy, hxx, hxy, hyy)
        slope = gx * sx + gy * sy
        t = 1.0
        for _ in range(60):
            ft = fgh(x + t * sx, y + t * sy)
            if ft[0] <= f + 1e-4 * t * slope:
                break
            t *= 0.5
        else:
            break
        x, y = x + t * sx, y + t * sy
        f, gx, gy, hxx, hxy, hyy = ft
        if t * math.hypot(sx, sy) <= tol:
            break
    slack = 1e-12 * radius
    in_box = lo[0] - slack <= x <= hi[0] + slack and lo[1] - slack <= y <= hi[1] + slack
    if in_box and math.hypot(x - cx, y - cy) <= radius + slack:
        return x, y
    best, best_f = (cx, cy), math.inf
    for piece in _boundary_pieces(center, radius, lo, hi):
        point = _minimize_on_piece(piece, fgh)
        value = fgh(*point)[0]
        if value < best_f:
            best, best_f = point, value
    return best


def _newton_step(gx: float, gy: float, hxx: float, hxy: float, hyy: float) -> tuple[float, float]:
    """The Newton step, on a Hessian shifted to positive definite where it is not."""
    low = 0.5 * (hxx + hyy) - math.hypot(0.5 * (hxx - hyy), hxy)
    norm = max(abs(hxx), abs(hyy), abs(hxy), 1e-300)
    if low <= 1e-12 * norm:
        shift = 1e-9 * norm - low
        hxx, hyy = hxx + shift, hyy + shift
    det = hxx * hyy - hxy * hxy
    return (hxy * gy - hyy * gx) / det, (hxy * gx - hxx * gy) / det


Piece = tuple[str, tuple[float, ...]]


def _boundary_pieces(
    center: tuple[float, float], radius: float, lo: tuple[float, float], hi: tuple[float, float]
) -> list[Piece]:
    """The disk's boundary inside the box, and the box's inside the disk, as arcs and segments.

    ``("arc", (cx, cy, r, theta0, theta1))`` and ``("segment", (ax, ay, bx, by))``.
    """
    cx, cy = center
    pieces: list[Piece] = []
    cuts: list[float] = []
    for axis, level in ((0, lo[0]), (0, hi[0]), (1, lo[1]), (1, hi[1])):
        off = level - (cx, cy)[axis]
        if abs(off) > radius:
            continue
        half = math.sqrt(radius * radius - off * off)
        other = 1 - axis
        c_o = (cx, cy)[other]
        a_o, b_o = max(c_o - half, lo[other]), min(c_o + half, hi[other])
        if a_o <= b_o:
            ends = (level, a_o, level, b_o) if axis == 0 else (a_o, level, b_o, level)
            pieces.append(("segment", ends))
        # Where the circle crosses this edge's line: x = cx + r cos(t), y = cy + r cos(t - pi/2).
        base = 0.0 if axis == 0 else 0.5 * math.pi
        ang = math.acos(max(-1.0, min(1.0, off / radius)))
        cuts += [(base + ang) % (2.0 * math.pi), (base - ang) % (2.0 * math.pi)]
    cuts.sort()
    arcs = (
        list(zip(cuts, [*cuts[1:], cuts[0] + 2.0 * math.pi], strict=True)) if cuts else [(0.0, 2.0 * math.pi)]
    )
    slack = 1e-9 * radius
    for t0, t1 in arcs:
        mid = 0.5 * (t0 + t1)
        px, py = cx + radius * math.cos(mid), cy + radius * math.sin(mid)
        inside = lo[0] - slack <= px <= hi[0] + slack and lo[1] - slack <= py <= hi[1] + slack
        if t1 > t0 and inside:
            pieces.append(("arc", (cx, cy, radius, t0, t1)))
    return pieces


def _minimize_on_piece(piece: Piece, fgh: Derivatives) -> tuple[float, float]:
    """Sample one boundary piece, then refine its best sample by bracketed 1-D Newton along it."""
    kind, p = piece
    if kind == "arc":
        cx, cy, r, lo, hi = p

        def at(s: float) -> tuple[float, float]:
            return cx + r * math.cos(s), cy + r * math.sin(s)

        def along(s: float) -> tuple[float, float, float]:
            x, y = at(s)
            f, gx, gy, hxx, hxy, hyy = fgh(x, y)
            tx, ty = -r * math.sin(s), r * math.cos(s)
            d1 = gx * tx + gy * ty
            d2 = tx * (hxx * tx + hxy * ty) + ty * (hxy * tx + hyy * ty) - (gx * (x - cx) + gy * (y - cy))
            return f, d1, d2

    else:
        ax, ay, bx, by = p
        lo, hi = 0.0, 1.0
        dx, dy = bx - ax, by - ay

        def at(s: float) -> tuple[float, float]:
            return ax + s * dx, ay + s * dy

        def along(s: float) -> tuple[float, float, float]:
            f, gx, gy, hxx, hxy, hyy = fgh(*at(s))
            return f, gx * dx + gy * dy, dx * (hxx * dx + hxy * dy) + dy * (hxy * dx + hyy * dy)

    n = _BOUNDARY_SAMPLES
    full = kind == "arc" and hi - lo >= 2.0 * math.pi - 1e-12  # periodic: brackets wrap around
    grid = [lo + (hi - lo) * i / (n - 1) for i in range(n - 1 if full else n)]
    values = [fgh(*at(s))[0] for s in grid]
    i = min(range(len(grid)), key=values.__getitem__)
    step = (hi - lo) / (n - 1)
    s = grid[i]
    if full:
        left, right = s - step, s + step
    else:
        left, right = grid[max(i - 1, 0)], grid[min(i + 1, n - 1)]
    for _ in range(60):
        _, d1, d2 = along(s)
        if d1 > 0.0:
            right = s
        elif d1 < 0.0:
            left = s
        else:
            break
        new = s - d1 / d2 if d2 > 0.0 else 0.5 * (left + right)
        if not left < new < right:
            new = 0.5 * (left + right)  # Newton left the bracket: bisect
        if abs(new - s) <= 1e-14 * max(1.0, abs(s)) or right - left <= 1e-14 * max(1.0, abs(s)):
            s = new
            break
        s = new
    return at(s)
