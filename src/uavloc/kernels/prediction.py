"""Compiled twins of :mod:`uavloc.region.prediction`: the regions candidate annuli would leave.

:func:`intersect_many` is the reference's screening, candidate by candidate instead of as
(C, A, ...) arrays: the region's arcs cut by each candidate's circles and kept inside its annulus,
the candidate's circles cut by the arcs and kept inside the region, the area by Green's theorem
and the radius of the circle enclosing four points of every kept piece (the two-point test first,
Welzl's construction when it fails). :func:`exact_predictions` is the exact score of a few
candidates: the O(K) update of the arcs (:func:`uavloc.kernels.arcs.add_annulus`, or the sweep
where the reference recomputes), the exact Chebyshev circle and the exact area, without building
a region object per candidate.
"""

from __future__ import annotations

import math

import numpy as np

from uavloc.kernels._jit import njit
from uavloc.kernels._sorting import argsort_stable
from uavloc.kernels.arcs import TWO_PI, add_annulus, boundary_arcs, mod_two_pi
from uavloc.kernels.enclosing import chebyshev, minimum_enclosing_circle

_FRAC = (0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0)


@njit
def arc_area_term(cx, cy, r, t0, t1):
    """Green's integral ``1/2 (x dy - y dx)`` along the counter-clockwise arc from ``t0`` to ``t1``."""
    return 0.5 * (
        r * r * (t1 - t0) + r * cx * (math.sin(t1) - math.sin(t0)) - r * cy * (math.cos(t1) - math.cos(t0))
    )


@njit
def _samples(pts, n, cx, cy, r, t0, t1):
    """Append the four samples of the arc from ``t0`` to ``t1`` to ``pts``; the new count."""
    for f in range(4):
        th = t0 + (t1 - t0) * _FRAC[f]
        pts[n, 0], pts[n, 1] = cx + r * math.cos(th), cy + r * math.sin(th)
        n += 1
    return n


@njit
def _in_region(px, py, centers, inner, outer, tol):
    """``ConfidenceRegion.contains`` of the paper's rule."""
    for j in range(centers.shape[0]):
        dx, dy = px - centers[j, 0], py - centers[j, 1]
        d2 = dx * dx + dy * dy
        lo = max(inner[j] - tol, 0.0)
        if not (d2 >= lo * lo and d2 <= (outer[j] + tol) ** 2):
            return False
    return True


@njit
def _sort_in_place(values, n):
    """Sort ``values[:n]`` ascending in place (a few finite values: insertion sort, no allocation).

    Sorted values are the same array whatever the algorithm (equal floats are equal bits here:
    the angles are finite and never -0), so this matches the stable sorts of the reference.
    """
    for i in range(1, n):
        cur = values[i]
        j = i - 1
        while j >= 0 and values[j] > cur:
            values[j + 1] = values[j]
            j -= 1
        values[j + 1] = cur


@njit
def _enclosing_radius(pts, n, scale, loc):
    """Radius of the smallest circle enclosing ``pts[:n]``: the two-point test, else Welzl.

    ``loc`` is a buffer of at least ``n`` rows for the points in local coordinates.
    """
    if n == 0:
        return 0.0
    lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
    for m in range(n):
        lo_x, hi_x = min(lo_x, pts[m, 0]), max(hi_x, pts[m, 0])
        lo_y, hi_y = min(lo_y, pts[m, 1]), max(hi_y, pts[m, 1])
    mid_x, mid_y = 0.5 * (lo_x + hi_x), 0.5 * (lo_y + hi_y)
    for m in range(n):
        loc[m, 0], loc[m, 1] = pts[m, 0] - mid_x, pts[m, 1] - mid_y
    a, best = 0, -1.0
    for m in range(n):
        v = loc[m, 0] * loc[m, 0] + loc[m, 1] * loc[m, 1]
        if v > best:
            a, best = m, v
    b, best = 0, -1.0
    for m in range(n):
        v = (loc[m, 0] - loc[a, 0]) ** 2 + (loc[m, 1] - loc[a, 1]) ** 2
        if v > best:
            b, best = m, v
    cx, cy = 0.5 * (loc[a, 0] + loc[b, 0]), 0.5 * (loc[a, 1] + loc[b, 1])
    half = 0.5 * math.hypot(loc[a, 0] - loc[b, 0], loc[a, 1] - loc[b, 1])
    excess = -np.inf
    for m in range(n):
        excess = max(excess, math.hypot(loc[m, 0] - cx, loc[m, 1] - cy) - half)
    if excess <= 1e-12 * scale:
        return half
    key = np.empty(n)
    for m in range(n):
        key[m] = -(loc[m, 0] * loc[m, 0] + loc[m, 1] * loc[m, 1])
    order = argsort_stable(key, n)  # far points first: a short Welzl
    far = np.empty((n, 2))
    for m in range(n):
        far[m, 0], far[m, 1] = loc[order[m], 0], loc[order[m], 1]
    return minimum_enclosing_circle(far, n, scale)[2]


@njit
def intersect_many(
    cen,
    rad,
    start,
    span,
    is_outer,
    centers,
    inner_r,
    outer_r,
    origin_x,
    origin_y,
    uc,
    inner,
    outer,
    tol,
    scale,
    period,
):
    """Radius and area of ``S ∩ A_c`` for every candidate (``cen`` and ``uc`` about the origin).

    Rows ``c`` and ``c + period`` of ``uc`` are the same centre (the planner predicts each
    candidate for several hypotheses): the distances and bearings from a centre to the arcs'
    centres are computed once for all its rows.
    """
    n_arc, n_cand = rad.shape[0], uc.shape[0]
    radius = np.zeros(n_cand)
    area = np.zeros(n_cand)
    pts = np.empty((4 * (9 * n_arc + 2), 2))
    loc = np.empty_like(pts)
    bounds = np.empty(6)
    cuts = np.empty(2 * n_arc)
    dists, phis = np.empty(n_arc), np.empty(n_arc)
    for first in range(period):  # each centre's rows together: its distances and bearings once
        for a in range(n_arc):
            dx, dy = cen[a, 0] - uc[first, 0], cen[a, 1] - uc[first, 1]
            dists[a], phis[a] = math.hypot(dx, dy), math.atan2(dy, dx)
        for c in range(first, n_cand, period):
            ux, uy, ri, ro = uc[c, 0], uc[c, 1], inner[c], outer[c]
            use_inner = ri > tol
            lower = ri - tol if use_inner else -np.inf
            n_pts = 0
            total = 0.0
            # 1. the region's arcs, cut where they cross the candidate's circles, kept inside its annulus
            for a in range(n_arc):
                dist, phi = dists[a], phis[a]
                nb = 1
                bounds[0] = 0.0
                for q in range(2 if use_inner else 1):
                    r_c = ro if q == 0 else ri
                    kappa = (r_c * r_c - dist * dist - rad[a] * rad[a]) / (2.0 * rad[a] * dist)
                    if abs(kappa) <= 1.0 and dist > tol:
                        beta = math.acos(kappa)
                        for cut in (phi + beta, phi - beta):
                            rel = mod_two_pi(cut - start[a])
                            if rel < span[a]:
                                bounds[nb] = rel
                                nb += 1
                bounds[nb] = span[a]
                nb += 1
                _sort_in_place(bounds, nb)
                b = bounds
                for p in range(nb - 1):
                    lo, hi = b[p], b[p + 1]
                    if not hi > lo:
                        continue
                    ang = start[a] + 0.5 * (lo + hi)
                    px, py = cen[a, 0] + rad[a] * math.cos(ang), cen[a, 1] + rad[a] * math.sin(ang)
                    d_mid = math.hypot(px - ux, py - uy)
                    if d_mid <= ro + tol and d_mid >= lower:
                        t0, t1 = start[a] + lo, start[a] + hi
                        part = arc_area_term(cen[a, 0], cen[a, 1], rad[a], t0, t1)
                        total += part if is_outer[a] else -part
                        n_pts = _samples(pts, n_pts, cen[a, 0], cen[a, 1], rad[a], t0, t1)
            # 2. the candidate's circles, cut where they cross the arcs, kept inside the region
            for q in range(2 if use_inner else 1):
                r_c = ro if q == 0 else ri
                n_cut = 0
                for a in range(n_arc):
                    dist = dists[a]
                    kappa = (rad[a] * rad[a] - dist * dist - r_c * r_c) / (2.0 * r_c * dist)
                    if not (abs(kappa) <= 1.0 and dist > tol):
                        continue
                    beta = math.acos(kappa)
                    base = phis[a] + math.pi  # from the candidate towards the arc's centre
                    for ang in (base + beta, base - beta):
                        qx, qy = ux + r_c * math.cos(ang), uy + r_c * math.sin(ang)
                        seen = math.atan2(qy - cen[a, 1], qx - cen[a, 0])
                        if mod_two_pi(seen - start[a]) <= span[a] + 1e-12:
                            cuts[n_cut] = mod_two_pi(ang)
                            n_cut += 1
                _sort_in_place(cuts, n_cut)
                cut = cuts
                for p in range(max(n_cut, 1)):
                    if n_cut == 0:
                        lo, hi = 0.0, TWO_PI
                    else:
                        lo = cut[p]
                        hi = cut[p + 1] if p + 1 < n_cut else cut[0] + TWO_PI
                    if not hi > lo:
                        continue
                    mid = 0.5 * (lo + hi)
                    mx, my = ux + r_c * math.cos(mid), uy + r_c * math.sin(mid)
                    if _in_region(mx + origin_x, my + origin_y, centers, inner_r, outer_r, tol):
                        part = arc_area_term(ux, uy, r_c, lo, hi)
                        total += part if q == 0 else -part
                        n_pts = _samples(pts, n_pts, ux, uy, r_c, lo, hi)
            area[c] = max(total, 0.0)
            radius[c] = _enclosing_radius(pts, n_pts, scale, loc)
    return radius, area


@njit
def _area(cen, rad, start, span, is_outer):
    """``area_m2`` of non-empty arcs of a bounded region: Green's theorem about the mean centre."""
    n = rad.shape[0]
    mx, my = 0.0, 0.0
    for i in range(n):
        mx += cen[i, 0]
        my += cen[i, 1]
    mx, my = mx / n, my / n
    total = 0.0
    for i in range(n):
        part = arc_area_term(cen[i, 0] - mx, cen[i, 1] - my, rad[i], start[i], start[i] + span[i])
        total += part if is_outer[i] else -part
    return max(total, 0.0)


@njit
def exact_predictions(
    cen, rad, start, span, is_outer, annulus, centers, inner_r, outer_r, old_tol, uc, inner, outer
):
    """Exact Chebyshev radius and area of ``S ∩ A_c`` for every candidate (metres, absolute).

    ``S`` is a non-empty, bounded region of the paper's rule with arcs of positive radius; the
    new annuli have finite outer radii. The tolerance and scale of each new region are its own.
    """
    k = centers.shape[0]
    max_outer, lo_x, lo_y, hi_x, hi_y = 0.0, np.inf, np.inf, -np.inf, -np.inf
    for j in range(k):
        if math.isfinite(outer_r[j]):
            max_outer = max(max_outer, outer_r[j])
        lo_x, hi_x = min(lo_x, centers[j, 0]), max(hi_x, centers[j, 0])
        lo_y, hi_y = min(lo_y, centers[j, 1]), max(hi_y, centers[j, 1])
    cx, cy = np.empty(rad.shape[0]), np.empty(rad.shape[0])
    for i in range(rad.shape[0]):
        cx[i], cy[i] = cen[i, 0], cen[i, 1]
    min_rad = np.inf
    for i in range(rad.shape[0]):
        min_rad = min(min_rad, rad[i])
    n_cand = uc.shape[0]
    radius, area = np.zeros(n_cand), np.zeros(n_cand)
    new_c = np.empty((k + 1, 2))
    new_in, new_out = np.empty(k + 1), np.empty(k + 1)
    for j in range(k):
        new_c[j, 0], new_c[j, 1], new_in[j], new_out[j] = centers[j, 0], centers[j, 1], inner_r[j], outer_r[j]
    for c in range(n_cand):
        ux, uy, ri, ro = uc[c, 0], uc[c, 1], inner[c], outer[c]
        spread = max(max(hi_x, ux) - min(lo_x, ux), max(hi_y, uy) - min(lo_y, uy))
        scale = max(max(max_outer, ro) if math.isfinite(ro) else max_outer, spread, 1.0)
        tol = 1e-9 * scale
        if math.isfinite(ro) and ro > tol and min_rad > tol:
            parts = add_annulus(
                cx,
                cy,
                rad,
                start,
                span,
                is_outer,
                annulus,
                centers,
                inner_r,
                outer_r,
                old_tol,
                ux,
                uy,
                ri,
                ro,
                tol,
            )
        else:  # the reference recomputes these from scratch
            new_c[k, 0], new_c[k, 1], new_in[k], new_out[k] = ux, uy, ri, ro
            parts = boundary_arcs(new_c, new_in, new_out, np.int64(0), tol)
        n = parts[2].shape[0]
        if n == 0:
            continue
        arc_c = np.empty((n, 2))
        for i in range(n):
            arc_c[i, 0], arc_c[i, 1] = parts[0][i], parts[1][i]
        radius[c] = chebyshev(arc_c, parts[2], parts[3], parts[4], scale, tol, np.int64(60), 1e-12)[2]
        area[c] = _area(arc_c, parts[2], parts[3], parts[4], parts[5])
    return radius, area
