"""Compiled exact predictions on regions that tolerate misses: many candidate annuli in one call.

The twin of the reference's candidate-by-candidate loop for a region of points that miss at most
``q > 0`` of its annuli (:func:`uavloc.region.prediction.tolerant_predictions`): for each
candidate annulus, the region with it added (its own length scale and tolerance, as
``ConfidenceRegion.with_annulus`` gives them), its boundary arcs by the sweep
(:func:`uavloc.kernels.arcs.boundary_arcs`, which the reference recomputes from scratch for such
regions), its exact Chebyshev circle (:func:`uavloc.kernels.enclosing.chebyshev`) and its area as
``area_m2`` sums it (the arcs' mean centre added row by row, the terms in numpy's pairwise
order). The same operations in the same order as the reference's calls, without a region object,
an arcs object and three Python calls per candidate.
"""

from __future__ import annotations

import math

import numpy as np

from uavloc.kernels._jit import njit
from uavloc.kernels.arcs import boundary_arcs
from uavloc.kernels.enclosing import chebyshev
from uavloc.kernels.likelihood import array_sum
from uavloc.kernels.prediction import arc_area_term


@njit
def _length_scale(centers, outer):
    """``ConfidenceRegion.length_scale_m``: the largest finite outer radius or centre spread, at least 1."""
    k = centers.shape[0]
    max_outer, has_finite = 0.0, False
    lo_x, lo_y, hi_x, hi_y = np.inf, np.inf, -np.inf, -np.inf
    for j in range(k):
        if math.isfinite(outer[j]):
            max_outer = outer[j] if not has_finite or outer[j] > max_outer else max_outer
            has_finite = True
        lo_x, hi_x = min(lo_x, centers[j, 0]), max(hi_x, centers[j, 0])
        lo_y, hi_y = min(lo_y, centers[j, 1]), max(hi_y, centers[j, 1])
    spread = max(hi_x - lo_x, hi_y - lo_y) if k > 0 else 0.0
    return max(max_outer, spread, 1.0)


@njit
def _area(cx, cy, rad, start, span, is_outer):
    """``area_m2`` of non-empty arcs of a bounded region, bit for bit."""
    n = rad.shape[0]
    mx, my = 0.0, 0.0
    for i in range(n):  # numpy's mean over rows: added row by row
        mx += cx[i]
        my += cy[i]
    mx, my = mx / n, my / n
    terms = np.empty(n)
    for i in range(n):
        part = arc_area_term(cx[i] - mx, cy[i] - my, rad[i], start[i], start[i] + span[i])
        terms[i] = part if is_outer[i] else -part
    total = array_sum(terms, n)
    return 0.0 if total < 0.0 else total  # Python's max(total, 0.0)


@njit
def tolerant_predictions(centers, inner_r, outer_r, level, uc, inner, outer):
    """Exact Chebyshev radius and area of the region with each candidate annulus added.

    ``centers``, ``inner_r``, ``outer_r``: the region's annuli (metres, absolute); ``level``: the
    misses it tolerates; ``uc``, ``inner``, ``outer``: the candidate annuli. A region left empty
    gives 0 and 0, an unbounded one inf and inf.
    """
    k = centers.shape[0]
    n_cand = uc.shape[0]
    radius, area = np.zeros(n_cand), np.zeros(n_cand)
    new_c = np.empty((k + 1, 2))
    new_in, new_out = np.empty(k + 1), np.empty(k + 1)
    finite = 0
    for j in range(k):
        new_c[j, 0], new_c[j, 1], new_in[j], new_out[j] = centers[j, 0], centers[j, 1], inner_r[j], outer_r[j]
        if math.isfinite(outer_r[j]):
            finite += 1
    for c in range(n_cand):
        new_c[k, 0], new_c[k, 1], new_in[k], new_out[k] = uc[c, 0], uc[c, 1], inner[c], outer[c]
        bounded = (finite + (1 if math.isfinite(outer[c]) else 0)) > level
        if not bounded:
            radius[c], area[c] = np.inf, np.inf
            continue
        scale = _length_scale(new_c, new_out)
        tol = 1e-9 * scale
        cx, cy, rad, start, span, is_outer, _ = boundary_arcs(new_c, new_in, new_out, level, tol)
        n = rad.shape[0]
        if n == 0:
            continue
        arc_c = np.empty((n, 2))
        for i in range(n):
            arc_c[i, 0], arc_c[i, 1] = cx[i], cy[i]
        radius[c] = chebyshev(arc_c, rad, start, span, scale, tol, np.int64(60), 1e-12)[2]
        area[c] = _area(cx, cy, rad, start, span, is_outer)
    return radius, area
