"""Maximum-likelihood position estimate and the Cramer-Rao bound of the range model (3)-(4).

At waypoint ``k`` the ``M`` range samples are Gaussian with mean ``d_k(p) = sqrt(h^2 + |u_k - p|^2)``
and variance ``sigma_k^2 = (eta d_k^2)^2``. Through the sample mean ``d_bar_k`` and variance
``s_k^2`` (sufficient statistics), the negative log-likelihood of a position ``p`` is, up to a constant,

    L(p) = sum_k [ (M - 1) s_k^2 + M (d_bar_k - d_k)^2 ] / (2 sigma_k^2) + M log sigma_k,

a weighted nonlinear least squares with the distance-dependent variance, plus the variance's own
normalization term (without it the weights would pull the estimate away from the waypoints).
:func:`ml_estimate` minimizes it with a global grid over the area followed by local refinement
(L-BFGS-B with the analytic gradient) from the best grid points, so mirror-image minima of a
nearly collinear flight are both tried.

The Fisher information of one waypoint's ``M`` samples about ``p`` is
``M (1 / sigma^2 + 8 / d^2) g g^T`` with ``g = grad d = (p - u) / d``; the second term is the
information in the variance, which also depends on ``p``. The Cramer-Rao bound on the position
error is ``tr(F^-1)`` (m^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize

from uavloc.scenario import Scenario
from uavloc.sensing import noise_std_m
from uavloc.settings import SolverPath

FloatArray = NDArray[np.float64]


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
    count: NDArray[np.int_]

    def __len__(self) -> int:
        return len(self.mean_m)


def negative_log_likelihood(points_m: ArrayLike, stats: RangeStats, scenario: Scenario) -> FloatArray:
    """``L(p)`` of the module docstring at each point (vectorized over ``points_m[..., 2]``)."""
    p = np.asarray(points_m, dtype=float)
    diff = p[..., None, :] - stats.waypoints_m
    d = np.sqrt(scenario.altitude_m**2 + np.einsum("...ki,...ki->...k", diff, diff))
    var = noise_std_m(d, scenario.eta_per_m) ** 2
    m = stats.count
    spread = (m - 1) * stats.std_m**2 + m * (stats.mean_m - d) ** 2
    return np.sum(spread / (2.0 * var) + 0.5 * m * np.log(var), axis=-1)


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
) -> FloatArray:
    """Return the maximum-likelihood target position: a grid over the area, then local refinement.

    Parameters
    ----------
    stats : RangeStats
        The measurements so far.
    scenario : Scenario
        Supplies ``h``, ``eta`` and the area searched by the grid.
    grid_step_m : float
        Spacing of the global grid, metres.
    starts : int
        Number of the best grid points (at least one grid step apart) refined locally.
    """
    lx, ly = scenario.area_m
    xs = np.linspace(0.0, lx, max(round(lx / grid_step_m) + 1, 2))
    ys = np.linspace(0.0, ly, max(round(ly / grid_step_m) + 1, 2))
    grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
    values = negative_log_likelihood(grid, stats, scenario)
    order = np.argsort(values)
    chosen: list[FloatArray] = []
    for i in order:
        if all(np.hypot(*(grid[i] - c)) > 1.5 * grid_step_m for c in chosen):
            chosen.append(grid[i])
        if len(chosen) == starts:
            break
    best, best_val = chosen[0], float(values[order[0]])
    margin = 0.5 * max(lx, ly)  # the target may lie just outside the area; do not clip the refinement
    bounds = [(-margin, lx + margin), (-margin, ly + margin)]
    for x0 in chosen:
        res = minimize(
            _nll_and_grad,
            x0,
            args=(stats, scenario),
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"ftol": 1e-15, "gtol": 1e-9},
        )
        if res.fun < best_val:
            best, best_val = np.asarray(res.x, dtype=float), float(res.fun)
    return np.asarray(best, dtype=float)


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
