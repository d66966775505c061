"""The step set ``U_n(u_{n-1})`` of (11): where the next waypoint may be.

``U_n(u_{n-1}) = {u in [0, L_x] x [0, L_y] : |u - u_{n-1}| <= V_max Delta_f}``, a disk of the step
radius intersected with the area. Every planner's waypoint is checked against it, and the helpers
here give exact projections onto it and polar grids of candidate points in it.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavloc.scenario import Scenario

FloatArray = NDArray[np.float64]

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
