"""Compiled twin of :func:`uavloc.planners.stepset.project_to_step_set`, for many points at once.

The same candidates in the same order (the point clipped to the area, its radial projection onto
the step disk, the box edges' points within the disk), the same feasibility test and the same
choice of the nearest (the first of equals), with numpy's and Python's rounding: C's ``hypot`` as
``np.hypot`` calls it, ``np.clip`` as numpy's clip loop, Python's ``max`` and
``min`` of two floats. The ``exact`` planner projects its few dozen candidates per step here.
"""

from __future__ import annotations

import math

import numpy as np

from uavloc.kernels._jit import njit


@njit
def _clip(x, lo, hi):
    """``np.clip`` of a float as numpy's clip loop computes it: ``x > lo ? x : lo``, then ``< hi``."""
    m = x if x > lo else lo
    return m if m < hi else hi


@njit
def _py_max(a, b):
    return b if b > a else a


@njit
def _py_min(a, b):
    return b if b < a else a


@njit
def _ok(q0, q1, c0, c1, r, lx, ly):
    return (
        q0 >= 0.0 - 1e-9
        and q1 >= 0.0 - 1e-9
        and q0 <= lx + 1e-9
        and q1 <= ly + 1e-9
        and math.hypot(q0 - c0, q1 - c1) <= r + 1e-9
    )


@njit
def project_many(points, c0, c1, r, lx, ly):
    """The point of the step set (disk ``(c, r)`` within ``[0, lx] x [0, ly]``) nearest to each point."""
    n = points.shape[0]
    out = np.empty((n, 2))
    cand = np.empty((14, 2))
    for i in range(n):
        p0, p1 = points[i, 0], points[i, 1]
        cand[0, 0], cand[0, 1] = _clip(p0, 0.0, lx), _clip(p1, 0.0, ly)
        d0, d1 = p0 - c0, p1 - c1
        dn = math.hypot(d0, d1)
        if dn > r:
            cand[1, 0], cand[1, 1] = c0 + d0 * (r / dn), c1 + d1 * (r / dn)
        else:
            cand[1, 0], cand[1, 1] = p0, p1
        m = 2
        for e in range(4):
            axis = 0 if e < 2 else 1
            value = (0.0 if e == 0 else lx) if axis == 0 else (0.0 if e == 2 else ly)
            c_axis, c_other = (c0, c1) if axis == 0 else (c1, c0)
            p_other = p1 if axis == 0 else p0
            hi_other = ly if axis == 0 else lx
            off = value - c_axis
            if abs(off) > r:
                continue
            half = math.sqrt(r * r - off * off)
            lo_o, hi_o = _py_max(c_other - half, 0.0), _py_min(c_other + half, hi_other)
            if lo_o > hi_o:
                continue
            for k in range(3):
                t = _clip(p_other, lo_o, hi_o) if k == 0 else (lo_o if k == 1 else hi_o)
                if axis == 0:
                    cand[m, 0], cand[m, 1] = value, t
                else:
                    cand[m, 0], cand[m, 1] = t, value
                m += 1
        best, best_d = -1, 0.0
        for k in range(m):
            if _ok(cand[k, 0], cand[k, 1], c0, c1, r, lx, ly):
                d = math.hypot(cand[k, 0] - p0, cand[k, 1] - p1)
                if best < 0 or d < best_d:
                    best, best_d = k, d
        if best < 0:  # the reference's last resort: the previous waypoint, clipped
            out[i, 0], out[i, 1] = _clip(c0, 0.0, lx), _clip(c1, 0.0, ly)
            continue
        b0, b1 = _clip(cand[best, 0], 0.0, lx), _clip(cand[best, 1], 0.0, ly)
        dist = math.hypot(b0 - c0, b1 - c1)
        if dist <= r:
            out[i, 0], out[i, 1] = b0, b1
        else:
            out[i, 0], out[i, 1] = c0 + (b0 - c0) * (r / dist), c1 + (b1 - c1) * (r / dist)
    return out
