"""Compiled twin of the ML estimate's scoring (:mod:`uavloc.estimation`).

The likelihood on many points and the batched damped Newton descent.

The formulas are the reference's, term for term, and every sum over the waypoints is added in
numpy's order (:func:`numpy_sum`: the first term, then the pairwise sum of the rest), so the
grid's best points and every Newton step are the reference's, not merely close to them.
"""

from __future__ import annotations

import math

import numpy as np

from uavloc.kernels._jit import njit


@njit
def _block(a, lo, n):
    """Numpy's pairwise summation of at most 128 terms ``a[lo:lo + n]`` (8 accumulators)."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        j = lo + i
        r0, r1, r2, r3 = r0 + a[j], r1 + a[j + 1], r2 + a[j + 2], r3 + a[j + 3]
        r4, r5, r6, r7 = r4 + a[j + 4], r5 + a[j + 5], r6 + a[j + 6], r7 + a[j + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit
def _pairwise(a, lo, n):
    """Numpy's pairwise summation of ``a[lo:lo + n]``: halves (multiples of 8) above 128 terms.

    Written with an explicit stack: numba's disk cache does not reload recursive functions safely.
    """
    if n <= 128:
        return _block(a, lo, n)
    depth = 64
    s_lo = np.empty(depth, dtype=np.int64)
    s_n = np.empty(depth, dtype=np.int64)
    s_left = np.empty(depth)
    s_state = np.zeros(depth, dtype=np.int64)  # 0: left half pending, 1: right half pending
    top = 0
    s_lo[0], s_n[0], s_state[0] = lo, n, 0
    result = 0.0
    while top >= 0:
        n_top = s_n[top]
        n2 = n_top // 2
        n2 -= n2 % 8
        if s_state[top] == 0:
            child_lo, child_n = s_lo[top], n2
        else:
            child_lo, child_n = s_lo[top] + n2, n_top - n2
        if child_n > 128:
            top += 1
            s_lo[top], s_n[top], s_state[top] = child_lo, child_n, 0
            continue
        value = _block(a, child_lo, child_n)
        while True:  # hand the value up until a node still waits for its right half
            if s_state[top] == 0:
                s_left[top], s_state[top] = value, 1
                break
            value = s_left[top] + value
            top -= 1
            if top < 0:
                result = value
                break
    return result


@njit
def array_sum(a, n):
    """``np.sum`` of a 1-D array ``a[:n]``, bit for bit: the pairwise sum from its first term."""
    return _pairwise(a, 0, n)


@njit
def numpy_sum(a, n):
    """``np.sum`` of ``a[:n]`` along a contiguous axis, bit for bit: ``a[0]`` plus the rest, pairwise."""
    if n == 0:
        return 0.0
    return a[0] + _pairwise(a, 1, n - 1)


@njit
def _value(px, py, u, m, mean, spread, h2, eta2, term):
    """``L`` at one point, less its constant (the reference's inlined ``value``)."""
    k = u.shape[0]
    for j in range(k):
        dx, dy = px - u[j, 0], py - u[j, 1]
        d2 = h2 + dx * dx + dy * dy
        a = spread[j] + m[j] * (mean[j] - math.sqrt(d2)) ** 2
        term[j] = a / (2.0 * eta2 * d2 * d2) + m[j] * math.log(d2)
    return numpy_sum(term, k)


@njit
def negative_log_likelihood(points, u, count, mean, std, h, eta):
    """``L(p)`` at every row of ``points`` (the reference's :func:`negative_log_likelihood`)."""
    k = u.shape[0]
    term = np.empty(k)
    m_total = 0
    for j in range(k):
        m_total += count[j]
    const = float(m_total) * math.log(eta)
    h2 = h * h
    out = np.empty(points.shape[0])
    for p in range(points.shape[0]):
        for j in range(k):
            dx, dy = points[p, 0] - u[j, 0], points[p, 1] - u[j, 1]
            d2 = h2 + dx * dx + dy * dy
            spread = (count[j] - 1) * (std[j] * std[j]) + count[j] * (mean[j] - math.sqrt(d2)) ** 2
            term[j] = spread / (2.0 * eta * eta * d2 * d2) + count[j] * math.log(d2)
        out[p] = numpy_sum(term, k) + const
    return out


@njit
def fill_terms(points, u, count, mean, std, h, eta, terms, first):
    """Columns ``first..K-1`` of ``terms[p, j]``: the term of waypoint ``j`` at point ``p``.

    The terms of :func:`negative_log_likelihood`, written where a caller keeps them: a mission's
    grid points are the same at every waypoint, so only the new waypoints' terms are computed.
    """
    k = u.shape[0]
    h2 = h * h
    for p in range(points.shape[0]):
        for j in range(first, k):
            dx, dy = points[p, 0] - u[j, 0], points[p, 1] - u[j, 1]
            d2 = h2 + dx * dx + dy * dy
            spread = (count[j] - 1) * (std[j] * std[j]) + count[j] * (mean[j] - math.sqrt(d2)) ** 2
            terms[p, j] = spread / (2.0 * eta * eta * d2 * d2) + count[j] * math.log(d2)


@njit
def sum_terms(terms, count, eta):
    """``L(p)`` from the terms of every waypoint: :func:`negative_log_likelihood`'s sums."""
    k = count.shape[0]
    m_total = 0
    for j in range(k):
        m_total += count[j]
    const = float(m_total) * math.log(eta)
    out = np.empty(terms.shape[0])
    for p in range(terms.shape[0]):
        out[p] = numpy_sum(terms[p], k) + const
    return out


@njit
def newton(x0, u, count, mean, std, h, eta, lo, hi, max_step, max_iter):
    """The reference's ``_newton``, one start at a time (they are independent): ``(x, value)``."""
    k = u.shape[0]
    h2, eta2 = h * h, eta * eta
    m = np.empty(k)
    spread = np.empty(k)
    for j in range(k):
        m[j] = float(count[j])
        spread[j] = (m[j] - 1.0) * (std[j] * std[j])
    n = x0.shape[0]
    x = np.empty((n, 2))
    val = np.empty(n)
    t1, t2, t3, t4, t5, t6 = np.empty(k), np.empty(k), np.empty(k), np.empty(k), np.empty(k), np.empty(k)
    for s in range(n):
        xs = min(max(x0[s, 0], lo[0]), hi[0])
        ys = min(max(x0[s, 1], lo[1]), hi[1])
        vs = _value(xs, ys, u, m, mean, spread, h2, eta2, t1)
        for _ in range(max_iter):
            for j in range(k):
                dx, dy = xs - u[j, 0], ys - u[j, 1]
                d = math.sqrt(h2 + dx * dx + dy * dy)
                inv_d = 1.0 / d
                e = inv_d * inv_d / eta2
                e *= e * eta2  # 1 / (eta^2 d^4)
                r = mean[j] - d
                a = spread[j] + m[j] * r * r
                l1 = (-m[j] * r - 2.0 * a * inv_d) * e + 2.0 * m[j] * inv_d
                l2 = (m[j] + (8.0 * m[j] * r + 10.0 * a * inv_d) * inv_d) * e - 2.0 * m[j] * inv_d * inv_d
                gx, gy = dx * inv_d, dy * inv_d
                c = l1 * inv_d
                t1[j], t2[j] = l1 * gx, l1 * gy
                t3[j] = l2 * gx * gx + c * (1.0 - gx * gx)
                t4[j] = l2 * gy * gy + c * (1.0 - gy * gy)
                t5[j] = (l2 - c) * gx * gy
            grad_x, grad_y = numpy_sum(t1, k), numpy_sum(t2, k)
            hxx, hyy, hxy = numpy_sum(t3, k), numpy_sum(t4, k), numpy_sum(t5, k)
            low = 0.5 * (hxx + hyy) - math.hypot(0.5 * (hxx - hyy), hxy)
            norm = max(abs(hxx), abs(hyy)) + abs(hxy) + 1e-300
            shift = 0.0 if low > 1e-9 * norm else 1e-6 * norm - low
            hxx, hyy = hxx + shift, hyy + shift
            det = hxx * hyy - hxy * hxy
            sx, sy = (hxy * grad_y - hyy * grad_x) / det, (hxy * grad_x - hxx * grad_y) / det
            length = math.hypot(sx, sy)
            f = min(1.0, max_step / max(length, 1e-300))
            sx, sy = sx * f, sy * f
            slope = grad_x * sx + grad_y * sy
            if not -slope > 1e-10:  # Newton's predicted decrease is negligible
                break
            # Armijo backtracking: the first halving that descends enough, else the smallest step
            best_x, best_y, best_v = 0.0, 0.0, 0.0
            for q in range(10):
                frac = 0.5**q
                tx = min(max(xs + frac * sx, lo[0]), hi[0])
                ty = min(max(ys + frac * sy, lo[1]), hi[1])
                tv = _value(tx, ty, u, m, mean, spread, h2, eta2, t6)
                best_x, best_y, best_v = tx, ty, tv
                if tv <= vs + 1e-4 * frac * slope:
                    break
            if not best_v < vs:
                break
            moved = max(abs(best_x - xs), abs(best_y - ys))
            xs, ys, vs = best_x, best_y, best_v
            if not moved > 1e-12 * (1.0 + max(abs(best_x), abs(best_y))):
                break
        x[s, 0], x[s, 1], val[s] = xs, ys, vs
    return x, val
