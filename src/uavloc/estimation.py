"""Maximum-likelihood position estimate and the Cramer-Rao bound of the range model (3)-(4).

At waypoint ``k`` the ``M`` range samples are Gaussian with mean ``d_k(p) = sqrt(h^2 + |u_k - p|^2)``
and variance ``sigma_k^2 = (eta d_k^2)^2``. Through the sample mean ``d_bar_k`` and variance
``s_k^2`` (sufficient statistics), the negative log-likelihood of a position ``p`` is, up to a constant,

    L(p) = sum_k [ (M - 1) s_k^2 + M (d_bar_k - d_k)^2 ] / (2 sigma_k^2) + M log sigma_k,

a weighted nonlinear least squares with the distance-dependent variance, plus the variance's own
normalization term (without it the weights would pull the estimate away from the waypoints).
:func:`ml_estimate` minimizes it with a global grid over the area followed by local refinement
from the best grid points (a few batched Newton steps on the 2-D problem; L-BFGS-B with the
analytic gradient on the reference path), so mirror-image minima of a nearly collinear flight are
both tried.

The Fisher information of one waypoint's ``M`` samples about ``p`` is
``M (1 / sigma^2 + 8 / d^2) g g^T`` with ``g = grad d = (p - u) / d``; the second term is the
information in the variance, which also depends on ``p``. The Cramer-Rao bound on the position
error is ``tr(F^-1)`` (m^2).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike

from uavloc.arrays import FloatArray, IntArray
from uavloc.kernels import GeometryPath, compiled
from uavloc.scenario import Scenario
from uavloc.sensing import noise_std_m
from uavloc.validation import SolverPath


@dataclass(frozen=True)
class RangeStats:
    """Sufficient statistics of the range samples of each waypoint.

    Attributes
    ----------
    waypoints_m : numpy.ndarray, shape (K, 2)
        Ground positions, metres.
    mean_m, std_m : numpy.ndarray, shape (K,)
        Sample mean (5) and sample standard deviation (square root of (6)), metres.
    count : numpy.ndarray of int, shape (K,)
        Number of samples ``M`` of each waypoint.
    """

    waypoints_m: FloatArray
    mean_m: FloatArray
    std_m: FloatArray
    count: IntArray

    def __len__(self) -> int:
        return len(self.mean_m)


def negative_log_likelihood(
    points_m: ArrayLike, stats: RangeStats, scenario: Scenario, *, geometry: GeometryPath | None = None
) -> FloatArray:
    """``L(p)`` of the module docstring at each point (vectorized over ``points_m[..., 2]``).

    ``geometry`` chooses the compiled twin (:mod:`uavloc.kernels.likelihood`, the same sums in
    the same order) or the numpy code below; the process-wide choice by default.
    """
    p = np.asarray(points_m, dtype=float)
    if compiled(geometry) and p.shape[-1:] == (2,):
        from uavloc.kernels import likelihood as kernel

        flat = np.ascontiguousarray(p.reshape(-1, 2))
        values = kernel.negative_log_likelihood(
            flat, *_kernel_data(stats), scenario.altitude_m, scenario.eta_per_m
        )
        return values.reshape(p.shape[:-1])
    dx = p[..., 0, None] - stats.waypoints_m[:, 0]
    dy = p[..., 1, None] - stats.waypoints_m[:, 1]
    d2 = scenario.altitude_m**2 + dx * dx + dy * dy
    m = stats.count
    spread = (m - 1) * stats.std_m**2 + m * (stats.mean_m - np.sqrt(d2)) ** 2
    # var = (eta d^2)^2 (4): 0.5 M log var = M log eta + M log d^2
    eta = scenario.eta_per_m
    return np.sum(spread / (2.0 * eta * eta * d2 * d2) + m * np.log(d2), axis=-1) + float(
        np.sum(m)
    ) * math.log(eta)


def _nll_and_grad(p: FloatArray, stats: RangeStats, scenario: Scenario) -> tuple[float, FloatArray]:
    diff = p - stats.waypoints_m
    d = np.sqrt(scenario.altitude_m**2 + np.einsum("ki,ki->k", diff, diff))
    eta2 = scenario.eta_per_m**2
    m = stats.count
    resid = stats.mean_m - d
    a = (m - 1) * stats.std_m**2 + m * resid**2
    value = float(np.sum(a / (2.0 * eta2 * d**4) + 2.0 * m * np.log(d) + m * np.log(scenario.eta_per_m)))
    # dL/dd = -M resid / (eta^2 d^4) - 2 a / (eta^2 d^5) + 2 M / d ;  dd/dp = (p - u) / d
    dl_dd = -m * resid / (eta2 * d**4) - 2.0 * a / (eta2 * d**5) + 2.0 * m / d
    return value, (dl_dd / d) @ diff


def ml_estimate(
    stats: RangeStats,
    scenario: Scenario,
    grid_step_m: float = 25.0,
    starts: int = 3,
    *,
    solver_path: SolverPath = "fast",
    geometry: GeometryPath | None = None,
    loss: str = "gaussian",
) -> FloatArray:
    """Return the maximum-likelihood target position: a grid over the area, then local refinement.

    ``loss = "soft_l1"`` or ``"huber"`` gives the robust estimate instead
    (:func:`robust_estimate`), for measurements of which some may be NLoS.

    The vectorized likelihood on a grid over the area, and at the crossings of the ground circles
    of pairs of mean ranges, picks the ``starts`` best points (at least 1.5 grid steps apart,
    so mirror-image minima of a nearly collinear flight are both tried); each is refined to its
    local minimum, and the best wins. The crossings matter: near a waypoint the likelihood is a
    valley as narrow as ``sigma = eta h^2`` (0.12 m at h = 50 m), which a grid misses entirely.
    The refinement is Newton's method with the
    analytic Hessian, all starts at once (``solver_path="fast"``), or scipy's L-BFGS-B from each
    (``"reference"``). Both stop at the same stationary points, to ~1e-9 m.

    Parameters
    ----------
    stats : RangeStats
        The measurements so far.
    scenario : Scenario
        Supplies ``h``, ``eta`` and the area searched by the grid.
    grid_step_m : float
        Spacing of the global grid, metres.
    starts : int
        Number of the best grid points (at least 1.5 grid steps apart) refined locally.
    solver_path : {"fast", "reference"}
        The local refinement (see above).
    geometry : {"compiled", "numpy"}, optional
        The compiled twins of the likelihood and of Newton's method (:mod:`uavloc.kernels`) or
        the numpy code; the process-wide choice by default.
    """
    if loss != "gaussian":
        return robust_estimate(stats, scenario, loss, grid_step_m, starts)
    lx, ly = scenario.area_m
    area, crossings = _area_grid(lx, ly, grid_step_m), _range_crossings(stats, scenario)
    grid = np.vstack([area, crossings])
    if compiled(geometry):  # the area grid's terms of earlier waypoints are kept (_AreaTerms)
        values = np.concatenate(
            [
                _area_values(area, (lx, ly, grid_step_m), stats, scenario),
                negative_log_likelihood(crossings, stats, scenario),
            ]
        )
    else:
        values = negative_log_likelihood(grid, stats, scenario, geometry=geometry)
    chosen = _best_apart(grid, values, starts, grid_step_m)
    margin = 0.5 * max(lx, ly)  # the target may lie just outside the area; do not clip the refinement
    lo, hi = np.array([-margin, -margin]), np.array([lx + margin, ly + margin])
    if solver_path == "reference":
        from scipy.optimize import minimize  # the reference path only: scipy.optimize loads slowly

        best, best_val = chosen[0], float(np.min(values))
        for x0 in chosen:
            res = minimize(
                _nll_and_grad,
                x0,
                args=(stats, scenario),
                jac=True,
                method="L-BFGS-B",
                bounds=list(zip(lo, hi, strict=True)),
                options={"ftol": 1e-15, "gtol": 1e-9},
            )
            if res.fun < best_val:
                best, best_val = np.asarray(res.x, dtype=float), float(res.fun)
        return np.asarray(best, dtype=float)
    if compiled(geometry):
        from uavloc.kernels import likelihood as kernel

        refined, refined_val = kernel.newton(
            np.array(chosen, dtype=float),
            *_kernel_data(stats),
            scenario.altitude_m,
            scenario.eta_per_m,
            lo,
            hi,
            4.0 * grid_step_m,
            60,
        )
    else:
        refined, refined_val = _newton(np.array(chosen), stats, scenario, lo, hi, 4.0 * grid_step_m)
    return refined[int(np.argmin(refined_val))].copy()


class _AreaTerms(threading.local):
    """The likelihood's terms on the area grid, kept between the calls of one mission (per thread).

    A mission calls :func:`ml_estimate` at every waypoint with one more waypoint, on the same
    grid: the terms of the earlier waypoints there are the same numbers, so they are kept and only
    the new ones computed (the sums are redone in the reference's order: the values are the same
    bits). The statistics they were computed from are kept too, and checked exactly.
    """

    key: tuple[float, ...] | None = None
    data: tuple[FloatArray, ...] = ()
    terms: FloatArray = np.zeros((0, 0))
    k: int = 0


_AREA_TERMS = _AreaTerms()

#: Largest area-grid terms kept (points x waypoints): 32 MB.
_MAX_AREA_TERMS = 4_000_000


def _area_values(
    area: FloatArray, area_key: tuple[float, float, float], stats: RangeStats, scenario: Scenario
) -> FloatArray:
    """:func:`negative_log_likelihood` on the area grid (compiled), from the kept terms (_AreaTerms)."""
    from uavloc.kernels import likelihood as kernel

    data = _kernel_data(stats)
    k, h, eta = len(stats), scenario.altitude_m, scenario.eta_per_m
    if len(area) * k > _MAX_AREA_TERMS:
        return negative_log_likelihood(area, stats, scenario, geometry="compiled")
    kept = _AREA_TERMS
    key = (*area_key, h, eta)
    same = (
        kept.key == key
        and kept.k <= k
        and all(np.array_equal(old, new[: kept.k]) for old, new in zip(kept.data, data, strict=True))
    )
    if not same or kept.terms.shape[1] < k:
        terms = np.empty((len(area), max(2 * k, 8)))
        first = kept.k if same else 0
        if first:
            terms[:, :first] = kept.terms[:, :first]
        kept.terms = terms
    else:
        first = kept.k
    kernel.fill_terms(area, *data, h, eta, kept.terms, first)
    kept.key, kept.data, kept.k = key, tuple(a.copy() for a in data), k
    return kernel.sum_terms(kept.terms, data[1], eta)  # each row's first k terms


def _kernel_data(stats: RangeStats) -> tuple[FloatArray, IntArray, FloatArray, FloatArray]:
    """The statistics as the likelihood kernels take them: contiguous float and int64 arrays."""
    return (
        np.ascontiguousarray(stats.waypoints_m, dtype=float),
        np.ascontiguousarray(stats.count, dtype=np.int64),
        np.ascontiguousarray(stats.mean_m, dtype=float),
        np.ascontiguousarray(stats.std_m, dtype=float),
    )


def _best_apart(grid: FloatArray, values: FloatArray, starts: int, grid_step_m: float) -> list[FloatArray]:
    """The ``starts`` best grid points, each at least 1.5 grid steps from the ones before."""
    chosen = []
    remaining = values.copy()
    for _ in range(starts):  # the best points, each at least 1.5 grid steps from the ones before
        best = int(np.argmin(remaining))
        if not np.isfinite(remaining[best]):
            break
        chosen.append(grid[best])
        remaining[np.hypot(*(grid - grid[best]).T) <= 1.5 * grid_step_m] = np.inf
    return chosen


#: Residual scale of the robust losses, in standard errors of a sample mean: a residual beyond
#: it counts less than quadratically (an NLoS bias of metres is tens of standard errors).
ROBUST_SCALE = 3.0


def _standard_residuals(points_m: ArrayLike, stats: RangeStats, scenario: Scenario) -> FloatArray:
    """``(d_bar_k - d_k(p)) / (eta d_k(p)^2 / sqrt(M_k))`` at each point: residuals in standard errors."""
    p = np.asarray(points_m, dtype=float)
    dx = p[..., 0, None] - stats.waypoints_m[:, 0]
    dy = p[..., 1, None] - stats.waypoints_m[:, 1]
    d2 = scenario.altitude_m**2 + dx * dx + dy * dy
    return (stats.mean_m - np.sqrt(d2)) * np.sqrt(stats.count) / (scenario.eta_per_m * d2)


def _standard_residuals_jacobian(point_m: FloatArray, stats: RangeStats, scenario: Scenario) -> FloatArray:
    """The Jacobian of :func:`_standard_residuals` at one point, shape ``(K, 2)``.

    With ``s = d_k(p)``, ``s^2 = h^2 + |p - u_k|^2`` and ``r_k = (d_bar_k - s) sqrt(M_k) / (eta s^2)``,
    ``dr_k/dp = sqrt(M_k) (s - 2 d_bar_k) (p - u_k) / (eta s^4)``.
    """
    diff = np.asarray(point_m, dtype=float) - stats.waypoints_m
    d2 = scenario.altitude_m**2 + diff[:, 0] ** 2 + diff[:, 1] ** 2
    scale = np.sqrt(stats.count) * (np.sqrt(d2) - 2.0 * stats.mean_m) / (scenario.eta_per_m * d2 * d2)
    return scale[:, None] * diff


def _robust_rho(z: FloatArray, loss: str) -> FloatArray:
    """Scipy's ``rho(z)`` of ``least_squares`` for ``z = (r / scale)^2``."""
    if loss == "soft_l1":
        return 2.0 * (np.sqrt(1.0 + z) - 1.0)
    return np.where(z <= 1.0, z, 2.0 * np.sqrt(z) - 1.0)  # huber


def robust_estimate(
    stats: RangeStats, scenario: Scenario, loss: str = "soft_l1", grid_step_m: float = 25.0, starts: int = 3
) -> FloatArray:
    """The target position by robust least squares of the mean ranges (NLoS-tolerant).

    Minimizes ``sum_k rho((r_k / c)^2)`` of the standardized residuals ``r_k = (d_bar_k - d_k(p))
    sqrt(M) / (eta d_k(p)^2)`` with scipy's ``least_squares`` (``loss = "soft_l1"`` or
    ``"huber"``, ``f_scale = c =`` :data:`ROBUST_SCALE`): a few biased waypoints then pull the
    estimate much less than in the Gaussian likelihood, whose cost is quadratic in them. Started
    from the best points of the same grid and range crossings as :func:`ml_estimate`, by this cost.
    """
    if loss not in ("soft_l1", "huber"):
        raise ValueError(f"unknown robust loss {loss!r}")
    from scipy.optimize import least_squares  # loaded only when asked: scipy.optimize loads slowly

    lx, ly = scenario.area_m
    grid = np.vstack([_area_grid(lx, ly, grid_step_m), _range_crossings(stats, scenario)])
    z = (_standard_residuals(grid, stats, scenario) / ROBUST_SCALE) ** 2
    values = np.sum(_robust_rho(z, loss), axis=-1)
    margin = 0.5 * max(lx, ly)
    lo, hi = np.array([-margin, -margin]), np.array([lx + margin, ly + margin])
    best, best_cost = None, math.inf
    for x0 in _best_apart(grid, values, starts, grid_step_m):
        res = least_squares(
            lambda p: _standard_residuals(p, stats, scenario),
            np.clip(x0, lo, hi),
            jac=lambda p: _standard_residuals_jacobian(p, stats, scenario),
            loss=loss,
            f_scale=ROBUST_SCALE,
            bounds=(lo, hi),
            xtol=1e-12,
            ftol=1e-12,
        )
        if res.cost < best_cost:
            best, best_cost = np.asarray(res.x, dtype=float), float(res.cost)
    assert best is not None  # the grid is never empty
    return best


@lru_cache(maxsize=8)  # one grid per area and step: a sweep over many areas keeps a few
def _area_grid(lx: float, ly: float, step_m: float) -> FloatArray:
    """The grid of the global search over the area ``[0, lx] x [0, ly]`` (read-only, shared)."""
    xs = np.linspace(0.0, lx, max(round(lx / step_m) + 1, 2))
    ys = np.linspace(0.0, ly, max(round(ly / step_m) + 1, 2))
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    grid.setflags(write=False)
    return grid


def _range_crossings(stats: RangeStats, scenario: Scenario) -> FloatArray:
    """Where the ground circles of the mean ranges of two waypoints cross, for O(K) pairs.

    The pairs are consecutive waypoints and each waypoint with the latest one: enough to put a
    start in every narrow valley, and linear in the number of waypoints (all pairs would be
    quadratic, and the likelihood is evaluated at each point).
    """
    radius = np.sqrt(np.maximum(stats.mean_m**2 - scenario.altitude_m**2, 0.0))
    k = len(radius)
    if k < 2:
        return np.zeros((0, 2))
    first = np.concatenate([np.arange(k - 1), np.arange(k - 2)])
    second = np.concatenate([np.arange(1, k), np.full(k - 2, k - 1)])
    ci, cj = stats.waypoints_m[first], stats.waypoints_m[second]
    d = np.hypot(*(cj - ci).T)
    ok = d > 1e-9
    ci, cj, ri, rj, d = ci[ok], cj[ok], radius[first][ok], radius[second][ok], d[ok]
    along = (ri * ri - rj * rj + d * d) / (2.0 * d)
    # Circles that miss each other still give their nearest points (the half chord clipped at 0).
    half = np.sqrt(np.maximum(ri * ri - along * along, 0.0))
    axis = (cj - ci) / d[:, None]
    normal = np.stack([-axis[:, 1], axis[:, 0]], axis=1)
    foot = ci + along[:, None] * axis
    return np.vstack([foot + half[:, None] * normal, foot - half[:, None] * normal])


#: Step fractions tried by the line search of :func:`_newton`, largest first.
_HALVINGS = 0.5 ** np.arange(10)


def _newton(
    x0: FloatArray,
    stats: RangeStats,
    scenario: Scenario,
    lo: FloatArray,
    hi: FloatArray,
    max_step_m: float,
    max_iter: int = 60,
) -> tuple[FloatArray, FloatArray]:
    """Damped Newton descent of ``L`` from every row of ``x0`` at once, kept in the box ``[lo, hi]``.

    With ``d_k`` the slant range, ``r_k = d_bar_k - d_k`` and ``A_k = (M-1) s_k^2 + M r_k^2``:
    ``L' = -M r / (eta^2 d^4) - 2 A / (eta^2 d^5) + 2 M / d`` and
    ``L'' = M / (eta^2 d^4) + 8 M r / (eta^2 d^5) + 10 A / (eta^2 d^6) - 2 M / d^2`` in ``d``; with
    ``g = grad d = (p - u) / d`` and ``grad^2 d = (I - g g^T) / d`` the Hessian is
    ``sum_k L'' g g^T + L' (I - g g^T) / d``. Where it is not positive definite it is shifted until
    it is, steps are capped at ``max_step_m``, and an Armijo backtracking line search makes every
    step descend.
    """
    h2, eta2 = scenario.altitude_m**2, scenario.eta_per_m**2
    u, m, mean = stats.waypoints_m, stats.count.astype(float), stats.mean_m
    spread = (m - 1.0) * stats.std_m**2

    def value(x: FloatArray) -> FloatArray:  # negative_log_likelihood less its constant, inlined: 6% faster
        dx, dy = x[:, 0, None] - u[:, 0], x[:, 1, None] - u[:, 1]
        d2 = h2 + dx * dx + dy * dy
        a = spread + m * (mean - np.sqrt(d2)) ** 2
        return np.sum(a / (2.0 * eta2 * d2 * d2) + m * np.log(d2), axis=1)

    x = np.clip(x0.astype(float), lo, hi)
    val = value(x)
    active = np.arange(len(x))  # the starts still descending; only they are computed
    for _ in range(max_iter):
        xa = x[active]
        dx, dy = xa[:, 0, None] - u[:, 0], xa[:, 1, None] - u[:, 1]
        d = np.sqrt(h2 + dx * dx + dy * dy)
        inv_d = 1.0 / d
        e = inv_d * inv_d / eta2
        e *= e * eta2  # 1 / (eta^2 d^4)
        r = mean - d
        a = spread + m * r * r
        l1 = (-m * r - 2.0 * a * inv_d) * e + 2.0 * m * inv_d
        l2 = (m + (8.0 * m * r + 10.0 * a * inv_d) * inv_d) * e - 2.0 * m * inv_d * inv_d
        gx, gy = dx * inv_d, dy * inv_d
        grad_x, grad_y = np.sum(l1 * gx, axis=1), np.sum(l1 * gy, axis=1)
        c = l1 * inv_d
        hxx = np.sum(l2 * gx * gx + c * (1.0 - gx * gx), axis=1)
        hyy = np.sum(l2 * gy * gy + c * (1.0 - gy * gy), axis=1)
        hxy = np.sum((l2 - c) * gx * gy, axis=1)
        # Shift an indefinite Hessian to positive definite (then the step descends), and keep
        # steps within max_step_m, where the quadratic model is still worth trusting.
        low = 0.5 * (hxx + hyy) - np.hypot(0.5 * (hxx - hyy), hxy)
        norm = np.maximum(np.abs(hxx), np.abs(hyy)) + np.abs(hxy) + 1e-300
        shift = np.where(low > 1e-9 * norm, 0.0, 1e-6 * norm - low)
        hxx, hyy = hxx + shift, hyy + shift
        det = hxx * hyy - hxy * hxy
        step = np.stack([(hxy * grad_y - hyy * grad_x) / det, (hxy * grad_x - hxx * grad_y) / det], axis=1)
        length = np.hypot(step[:, 0], step[:, 1])
        step *= np.minimum(1.0, max_step_m / np.maximum(length, 1e-300))[:, None]
        slope = grad_x * step[:, 0] + grad_y * step[:, 1]
        # Converged where Newton's predicted decrease is negligible: 1e-10 in L (a log-likelihood)
        # is a position change of ~1e-6 m at the curvature of a thin annulus.
        going = -slope > 1e-10
        active, xa, step, slope = active[going], xa[going], step[going], slope[going]
        if not active.size:
            break
        # Armijo backtracking, every halving of every start evaluated in one vectorized call.
        trial = np.clip(xa[:, None, :] + _HALVINGS[None, :, None] * step[:, None, :], lo, hi)
        trial_val = value(trial.reshape(-1, 2)).reshape(len(xa), -1)
        ok = trial_val <= val[active, None] + 1e-4 * _HALVINGS[None, :] * slope[:, None]
        first = np.where(ok.any(axis=1), ok.argmax(axis=1), len(_HALVINGS) - 1)
        rows = np.arange(len(xa))
        best, best_val = trial[rows, first], trial_val[rows, first]
        improved = best_val < val[active]
        moved = np.abs(best - xa).max(axis=1)
        x[active[improved]] = best[improved]
        val[active[improved]] = best_val[improved]
        # Converged where the step no longer moves the point beyond rounding of its coordinates.
        active = active[improved & (moved > 1e-12 * (1.0 + np.abs(best).max(axis=1)))]
        if not active.size:
            break
    return x, val


def fisher_information(
    point_m: ArrayLike, waypoints_m: ArrayLike, counts: ArrayLike, scenario: Scenario
) -> FloatArray:
    """Fisher information (2x2, 1/m^2) about the position ``point_m`` of samples at the waypoints."""
    p = np.asarray(point_m, dtype=float)
    diff = p - np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    d2 = scenario.altitude_m**2 + np.einsum("ki,ki->k", diff, diff)
    var = noise_std_m(np.sqrt(d2), scenario.eta_per_m) ** 2
    weight = np.asarray(counts, dtype=float) * (1.0 / var + 8.0 / d2) / d2
    return np.einsum("k,ki,kj->ij", weight, diff, diff)


def crb_with_candidates(
    point_m: ArrayLike, base_fim: FloatArray, candidates_m: ArrayLike, count: int, scenario: Scenario
) -> FloatArray:
    """``tr((F + F_c)^-1)`` for each candidate waypoint ``c`` (m^2), by Sherman-Morrison.

    ``F_c = w g g^T`` is rank one, so ``tr((F + w g g^T)^-1) = tr(F^-1) - w g^T F^-2 g / (1 + w g^T F^-1 g)``.
    """
    p = np.asarray(point_m, dtype=float)
    diff = p - np.asarray(candidates_m, dtype=float).reshape(-1, 2)
    d2 = scenario.altitude_m**2 + np.einsum("ki,ki->k", diff, diff)
    w = count * (1.0 / noise_std_m(np.sqrt(d2), scenario.eta_per_m) ** 2 + 8.0 / d2) / d2
    # A vanishing ridge keeps F invertible with one or two collinear waypoints.
    f = base_fim + 1e-12 * max(np.trace(base_fim), 1e-12) * np.eye(2)
    f_inv = np.linalg.inv(f)
    a = diff @ f_inv  # rows: (F^-1 g)^T
    quad = np.einsum("ki,ki->k", a, diff)
    quad2 = np.einsum("ki,ki->k", a, a)
    return np.trace(f_inv) - w * quad2 / (1.0 + w * quad)
