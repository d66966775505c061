"""The regions that one more annulus would leave, for many candidate annuli at once.

A planner that looks ahead asks, for each candidate waypoint and each hypothesis of where the
target is: what would ``S ∩ A`` be, for the annulus ``A`` a measurement there is expected to give?
:func:`intersect_many` answers for a batch of annuli in one vectorized pass, with the geometry of
:func:`~uavloc.region.arcs.add_annulus`: the pieces of the region's arcs that lie in ``A``, and the
pieces of ``A``'s circles that lie in ``S`` (split where they cross the region's arcs). It returns,
per annulus, the predicted region's area (exact, by Green's theorem over its arcs) and the radius
of the minimum circle enclosing points sampled on its boundary (every piece's ends and two interior
points): a lower bound on the exact Chebyshev radius that is within ~1e-3 of it on the regions of a
mission, and exact whenever vertices support the circle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavloc.arrays import FloatArray, IntArray
from uavloc.kernels import GeometryPath, compiled
from uavloc.region.arcs import Arcs, add_annulus
from uavloc.region.chebyshev import chebyshev_circle
from uavloc.region.enclosing import minimum_enclosing_circle
from uavloc.region.queries import arc_area_term, area_m2

TWO_PI = 2.0 * math.pi


@dataclass(frozen=True)
class Predicted:
    """Radius and area of the predicted regions, one entry per candidate annulus.

    Attributes
    ----------
    radius_m : numpy.ndarray
        Radius of the minimum circle enclosing the boundary samples (0 for an empty region).
    area_m2 : numpy.ndarray
        Area of the predicted region.
    """

    radius_m: FloatArray
    area_m2: FloatArray


def intersect_many(
    arcs: Arcs,
    centers_m: FloatArray,
    inner_m: FloatArray,
    outer_m: FloatArray,
    *,
    geometry: GeometryPath | None = None,
) -> Predicted:
    """Predicted ``S ∩ A_c`` for every annulus ``A_c`` (centres (C, 2), finite radii (C,)).

    ``arcs`` must bound a non-empty, bounded region of the paper's rule (``max_misses = 0``) with
    arcs of positive radius; those are the regions a planner predicts from. ``geometry`` chooses
    the compiled twin (:mod:`uavloc.kernels.prediction`) or the numpy code below.
    """
    region = arcs.region
    tol = region.tolerance_m
    u = np.asarray(centers_m, dtype=float).reshape(-1, 2)
    inner = np.asarray(inner_m, dtype=float).reshape(-1)
    outer = np.asarray(outer_m, dtype=float).reshape(-1)
    n_cand, n_arc = len(u), arcs.count
    origin = arcs.centers_m.mean(axis=0)  # local coordinates: areas and circles round at the region's size
    cen = arcs.centers_m - origin
    uc = u - origin
    if compiled(geometry):
        from uavloc.kernels import prediction as kernel

        radius, area = kernel.intersect_many(
            cen,
            arcs.radii_m,
            arcs.start_rad,
            arcs.span_rad,
            arcs.outer,
            region.centers_m,
            region.inner_m,
            region.outer_m,
            float(origin[0]),
            float(origin[1]),
            uc,
            inner,
            outer,
            tol,
            region.length_scale_m,
            _period(uc),
        )
        return Predicted(radius, area)

    # 1. The region's arcs, cut where they cross each candidate's circles, kept inside its annulus.
    diff = cen[None, :, :] - uc[:, None, :]  # (C, A, 2)
    dist = np.hypot(diff[..., 0], diff[..., 1])
    phi = np.arctan2(diff[..., 1], diff[..., 0])
    rad = arcs.radii_m[None, :]
    cuts = []
    for r_c, use in ((outer, np.ones(n_cand, bool)), (inner, inner > tol)):
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = (r_c[:, None] ** 2 - dist**2 - rad**2) / (2.0 * rad * dist)
        ok = (np.abs(kappa) <= 1.0) & (dist > tol) & use[:, None]
        beta = np.arccos(np.clip(kappa, -1.0, 1.0))
        for sign in (1.0, -1.0):
            cuts.append(np.where(ok, phi + sign * beta, np.nan))
    rel = np.mod(np.stack(cuts, axis=-1) - arcs.start_rad[None, :, None], TWO_PI)  # (C, A, 4)
    rel = np.where(rel < arcs.span_rad[None, :, None], rel, np.nan)
    span = np.broadcast_to(arcs.span_rad[None, :, None], (n_cand, n_arc, 1))
    bounds = np.sort(np.concatenate([np.zeros((n_cand, n_arc, 1)), rel, span], axis=-1), axis=-1)
    lo1, hi1 = bounds[..., :-1], bounds[..., 1:]  # (C, A, 5); NaN pieces sort last
    ang1 = arcs.start_rad[None, :, None] + 0.5 * (lo1 + hi1)
    px = cen[None, :, 0, None] + arcs.radii_m[None, :, None] * np.cos(ang1)
    py = cen[None, :, 1, None] + arcs.radii_m[None, :, None] * np.sin(ang1)
    d_mid = np.hypot(px - uc[:, None, None, 0], py - uc[:, None, None, 1])
    lower = np.where(inner > tol, inner - tol, -np.inf)[:, None, None]
    keep1 = (hi1 > lo1) & (d_mid <= outer[:, None, None] + tol) & (d_mid >= lower)  # NaN compares False

    # 2. Each candidate's circles, cut where they cross the region's arcs, kept inside the region.
    pieces2 = []
    for r_c, use, is_outer in ((outer, np.ones(n_cand, bool), True), (inner, inner > tol, False)):
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = (rad**2 - dist**2 - r_c[:, None] ** 2) / (2.0 * r_c[:, None] * dist)
        ok = (np.abs(kappa) <= 1.0) & (dist > tol) & use[:, None]
        beta = np.arccos(np.clip(kappa, -1.0, 1.0))
        base = phi + math.pi  # the direction from the candidate towards the arc's centre
        ang = np.stack([base + beta, base - beta], axis=-1)  # (C, A, 2) on the candidate's circle
        qx = uc[:, None, None, 0] + r_c[:, None, None] * np.cos(ang)
        qy = uc[:, None, None, 1] + r_c[:, None, None] * np.sin(ang)
        seen = np.arctan2(qy - cen[None, :, None, 1], qx - cen[None, :, None, 0])
        on = np.mod(seen - arcs.start_rad[None, :, None], TWO_PI) <= arcs.span_rad[None, :, None] + 1e-12
        cut = np.sort(np.where(ok[..., None] & on, np.mod(ang, TWO_PI), np.nan).reshape(n_cand, -1), axis=1)
        n_cut = np.sum(np.isfinite(cut), axis=1)
        width = max(int(n_cut.max()), 1)
        cut = cut[:, :width]
        idx = np.arange(width)[None, :]
        nxt = np.where(idx + 1 < n_cut[:, None], np.roll(cut, -1, axis=1), cut[:, :1] + TWO_PI)
        lo2 = np.where(n_cut[:, None] > 0, cut, np.where(idx == 0, 0.0, np.nan))
        hi2 = np.where(n_cut[:, None] > 0, nxt, np.where(idx == 0, TWO_PI, np.nan))
        valid = (idx < np.maximum(n_cut, 1)[:, None]) & use[:, None] & (hi2 > lo2)
        mid = 0.5 * (lo2 + hi2)
        mx = uc[:, None, 0] + r_c[:, None] * np.cos(mid)
        my = uc[:, None, 1] + r_c[:, None] * np.sin(mid)
        inside = region.contains(np.stack([mx, my], axis=-1) + origin)
        pieces2.append((r_c, lo2, hi2, valid & inside, is_outer))

    # 3. Area by Green's theorem, and the boundary samples of every kept piece.
    area = np.zeros(n_cand)
    frac = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])
    t0 = arcs.start_rad[None, :, None] + lo1
    t1 = arcs.start_rad[None, :, None] + hi1
    part1 = arc_area_term(cen[None, :, None, :], arcs.radii_m[None, :, None], t0, t1)
    area += np.sum(np.where(keep1, np.where(arcs.outer[None, :, None], part1, -part1), 0.0), axis=(1, 2))
    for r_c, lo2, hi2, keep2, is_outer in pieces2:
        part2 = arc_area_term(uc[:, None, :], r_c[:, None], lo2, hi2)
        area += np.sum(np.where(keep2, part2 if is_outer else -part2, 0.0), axis=1)
    # Boundary samples of every kept piece, flattened with the index of their candidate.
    owners, xs, ys = [], [], []
    c_idx, a_idx, p_idx = np.nonzero(keep1)
    th = t0[c_idx, a_idx, p_idx][:, None] + (t1 - t0)[c_idx, a_idx, p_idx][:, None] * frac
    r = arcs.radii_m[a_idx][:, None]
    owners.append(np.repeat(c_idx, frac.size))
    xs.append((cen[a_idx, 0, None] + r * np.cos(th)).ravel())
    ys.append((cen[a_idx, 1, None] + r * np.sin(th)).ravel())
    for r_c, lo2, hi2, keep2, _ in pieces2:
        c_idx, w_idx = np.nonzero(keep2)
        th = lo2[c_idx, w_idx][:, None] + (hi2 - lo2)[c_idx, w_idx][:, None] * frac
        owners.append(np.repeat(c_idx, frac.size))
        xs.append((uc[c_idx, 0, None] + r_c[c_idx, None] * np.cos(th)).ravel())
        ys.append((uc[c_idx, 1, None] + r_c[c_idx, None] * np.sin(th)).ravel())
    radius = _enclosing_radii(
        np.concatenate(xs), np.concatenate(ys), np.concatenate(owners), n_cand, region.length_scale_m
    )
    return Predicted(radius, np.maximum(area, 0.0))


def exact_predictions(
    arcs: Arcs,
    centers_m: FloatArray,
    inner_m: FloatArray,
    outer_m: FloatArray,
    *,
    geometry: GeometryPath | None = None,
) -> Predicted:
    """Exact Chebyshev radius and area of ``S ∩ A_c`` for every annulus ``A_c``.

    The regions :func:`intersect_many` screens, predicted exactly: the O(K) update of the arcs
    (:func:`~uavloc.region.arcs.add_annulus`), the exact circle and the exact area of each (0 and
    0 for an empty one). The compiled path does all three in one kernel, without a region object
    per candidate; the numpy path calls the three functions. ``arcs`` as for
    :func:`intersect_many`, and the outer radii finite.
    """
    u = np.asarray(centers_m, dtype=float).reshape(-1, 2)
    inner = np.asarray(inner_m, dtype=float).reshape(-1)
    outer = np.asarray(outer_m, dtype=float).reshape(-1)
    region = arcs.region
    if compiled(geometry) and np.all(np.isfinite(outer)):
        from uavloc.kernels import prediction as kernel

        radius, area = kernel.exact_predictions(
            arcs.centers_m,
            arcs.radii_m,
            arcs.start_rad,
            arcs.span_rad,
            arcs.outer,
            arcs.annulus,
            region.centers_m,
            region.inner_m,
            region.outer_m,
            region.tolerance_m,
            u,
            inner,
            outer,
        )
        return Predicted(radius, area)
    return _one_by_one(arcs, u, inner, outer, geometry)


def tolerant_predictions(
    arcs: Arcs,
    centers_m: FloatArray,
    inner_m: FloatArray,
    outer_m: FloatArray,
    *,
    geometry: GeometryPath | None = None,
) -> Predicted:
    """Exact Chebyshev radius and area of the region with each annulus ``A_c`` added, for any rule.

    The region with one more annulus, for the regions :func:`exact_predictions` does not take: a
    region that tolerates ``q > 0`` misses (the points missing at most ``q`` of the ``K + 1``
    annuli), and the degenerate ones (no arcs, an arc of radius 0). Each is built by
    :func:`~uavloc.region.arcs.add_annulus` (which sweeps a tolerant region from scratch), its
    exact circle and its area taken (0 and 0 for an empty region, inf and inf for an unbounded
    one). The compiled path does the tolerant regions with arcs in one kernel
    (:mod:`uavloc.kernels.tolerant`), with the same operations in the same order, so both paths'
    answers are the reference's to the bit there; the numpy path, and the compiled path on the
    degenerate regions, call the three functions per annulus.
    """
    u = np.asarray(centers_m, dtype=float).reshape(-1, 2)
    inner = np.asarray(inner_m, dtype=float).reshape(-1)
    outer = np.asarray(outer_m, dtype=float).reshape(-1)
    region = arcs.region
    if compiled(geometry) and region.max_misses > 0 and arcs.count > 0:
        from uavloc.kernels import tolerant as kernel

        radius, area = kernel.tolerant_predictions(
            region.centers_m, region.inner_m, region.outer_m, np.int64(region.max_misses), u, inner, outer
        )
        return Predicted(radius, area)
    return _one_by_one(arcs, u, inner, outer, geometry)


def _one_by_one(
    arcs: Arcs, u: FloatArray, inner: FloatArray, outer: FloatArray, geometry: GeometryPath | None
) -> Predicted:
    """The reference of both predictions: each region built, its exact circle and area taken."""
    radius, area = np.zeros(len(u)), np.zeros(len(u))
    for c, (center, i, o) in enumerate(zip(u, inner, outer, strict=True)):
        predicted = add_annulus(arcs, center, float(i), float(o), geometry=geometry)
        circle = chebyshev_circle(predicted, geometry=geometry)
        radius[c] = 0.0 if circle is None else circle.radius_m
        area[c] = area_m2(predicted)
    return Predicted(radius, area)


def _period(centers: FloatArray) -> int:
    """The smallest ``p`` with ``centers[c] == centers[c + p]`` for every row (the row count if none).

    The planner stacks its candidates once per case (``np.tile``): each centre then recurs every
    ``p`` rows, and the kernel computes what depends on the centre alone once for all of them.
    """
    n = len(centers)
    repeats = np.flatnonzero(np.all(centers[1:] == centers[0], axis=1)) + 1
    for p in repeats.tolist():
        if n % p == 0 and np.array_equal(centers[p:], centers[:-p]):
            return int(p)
    return max(n, 1)


def _enclosing_radii(x: FloatArray, y: FloatArray, owner: IntArray, count: int, scale: float) -> FloatArray:
    """Radius of the minimum circle enclosing each candidate's points (0 for a candidate with none).

    Most predicted regions are thin, and their circle rests on two points: the point ``a`` farthest
    from the points' box centre and the point ``b`` farthest from ``a``. If the circle on ``ab`` as a
    diameter holds every point, it is the smallest (any enclosing circle holds ``a`` and ``b``); that
    test runs for all candidates at once, and only the others go through Welzl's algorithm.
    """
    radius = np.zeros(count)
    if owner.size == 0:
        return radius
    present = np.unique(owner)
    order = np.argsort(owner, kind="stable")  # group each candidate's points together
    x, y, owner = x[order], y[order], owner[order]
    first = np.searchsorted(owner, present)
    mid_x = 0.5 * (np.minimum.reduceat(x, first) + np.maximum.reduceat(x, first))
    mid_y = 0.5 * (np.minimum.reduceat(y, first) + np.maximum.reduceat(y, first))
    slot = np.searchsorted(present, owner)
    lx, ly = x - mid_x[slot], y - mid_y[slot]  # local coordinates: predicates at the region's size
    a = _argmax_per_group(lx * lx + ly * ly, first, slot)
    b = _argmax_per_group((lx - lx[a][slot]) ** 2 + (ly - ly[a][slot]) ** 2, first, slot)
    cx, cy = 0.5 * (lx[a] + lx[b]), 0.5 * (ly[a] + ly[b])
    half = 0.5 * np.hypot(lx[a] - lx[b], ly[a] - ly[b])
    excess = np.hypot(lx - cx[slot], ly - cy[slot]) - half[slot]
    tol = 1e-12 * scale
    fits = np.maximum.reduceat(excess, first) <= tol
    radius[present] = half
    bounds = np.append(first, owner.size)
    for g in np.flatnonzero(~fits):
        lo, hi = bounds[g], bounds[g + 1]
        far = lo + np.argsort(-(lx[lo:hi] ** 2 + ly[lo:hi] ** 2))  # far points first: a short Welzl
        points = list(zip(lx[far].tolist(), ly[far].tolist(), strict=True))
        radius[present[g]] = minimum_enclosing_circle(points, scale)[2]
    return radius


def _argmax_per_group(values: FloatArray, first: IntArray, slot: IntArray) -> IntArray:
    """Index of the largest value within each group of consecutive entries starting at ``first``."""
    best = np.maximum.reduceat(values, first)
    hits = np.flatnonzero(values == best[slot])
    return hits[np.searchsorted(slot[hits], np.arange(first.size))]
