"""The range model (1)-(4) and the alpha-confidence interval (5)-(8) as a ground annulus.

A UAV hovering at ground position ``u`` and altitude ``h`` measures the slant range
``d = sqrt(h^2 + |u - p_s|^2)`` (2) ``M`` times with Gaussian errors of standard deviation
``sigma = eta d^2`` (4). The sample mean and variance (5)-(6) give the two-sided t interval
``[d_bar - t s / sqrt(M), d_bar + t s / sqrt(M)]`` (8), which becomes a ground annulus around ``u``
with radii ``I = sqrt(I_bar^2 - h^2)`` and ``O = sqrt(O_bar^2 - h^2)`` (9).

Clamping: a slant bound below the altitude has no ground radius. Such a bound is clamped to ``h``
(ground radius 0), never NaN: an inner bound below ``h`` excludes nothing, an outer bound below
``h`` leaves only the point under the UAV (and the region is then usually empty).

All functions are vectorized over waypoints; randomness comes only from the ``np.random.Generator``
passed in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavloc.errors import InputError
from uavloc.scenario import Scenario, t_critical

FloatArray = NDArray[np.float64]


def slant_range_m(waypoints_m: ArrayLike, target_m: ArrayLike, altitude_m: float) -> FloatArray:
    """Return the slant range (2) from each waypoint at ``altitude_m`` to the ground target.

    Parameters
    ----------
    waypoints_m : array_like, shape (..., 2)
        Ground positions of the UAV, metres.
    target_m : array_like, shape (2,)
        Ground position of the target, metres.
    altitude_m : float
        Flight altitude ``h``, metres.
    """
    ground = np.asarray(waypoints_m, dtype=float) - np.asarray(target_m, dtype=float)
    return np.sqrt(altitude_m**2 + np.einsum("...i,...i->...", ground, ground))


def noise_std_m(slant_m: ArrayLike, eta_per_m: float) -> FloatArray:
    """Return the range-error standard deviation ``sigma_n = eta d_n^2`` of (4), metres."""
    d = np.asarray(slant_m, dtype=float)
    return eta_per_m * d * d


def sample_ranges(
    rng: np.random.Generator,
    waypoints_m: ArrayLike,
    target_m: ArrayLike,
    scenario: Scenario,
    num_samples: int | None = None,
) -> FloatArray:
    """Draw ``M`` noisy slant-range samples (3) at each waypoint.

    Parameters
    ----------
    rng : numpy.random.Generator
        The only source of randomness.
    waypoints_m : array_like, shape (K, 2) or (2,)
        Ground positions where the UAV hovers, metres.
    target_m : array_like, shape (2,)
        True ground position of the target, metres.
    scenario : Scenario
        Supplies ``h``, ``eta`` and (unless ``num_samples`` is given) ``M``.
    num_samples : int, optional
        Number of samples per waypoint; defaults to ``scenario.samples_per_waypoint``.

    Returns
    -------
    numpy.ndarray, shape (K, M) or (M,)
        Range samples ``d_hat = d + eps`` with ``eps ~ N(0, (eta d^2)^2)``, metres.
    """
    m = scenario.samples_per_waypoint if num_samples is None else int(num_samples)
    d = slant_range_m(waypoints_m, target_m, scenario.altitude_m)
    sigma = noise_std_m(d, scenario.eta_per_m)
    eps = rng.standard_normal((*d.shape, m))
    return d[..., None] + sigma[..., None] * eps


@dataclass(frozen=True)
class RangeInterval:
    """Confidence interval of the slant range and the ground annulus it implies.

    Attributes
    ----------
    mean_m, std_m : numpy.ndarray
        Sample mean (5) and sample standard deviation (square root of (6)), metres.
    slant_inner_m, slant_outer_m : numpy.ndarray
        The interval ``[I_bar, O_bar]`` of (8), before clamping, metres.
    inner_m, outer_m : numpy.ndarray
        Ground radii ``I_n, O_n`` of the annulus (9), metres, after clamping at ``h``.
    level : float
        Confidence level of each interval.
    """

    mean_m: FloatArray
    std_m: FloatArray
    slant_inner_m: FloatArray
    slant_outer_m: FloatArray
    inner_m: FloatArray
    outer_m: FloatArray
    level: float


def ground_radius_m(slant_m: ArrayLike, altitude_m: float) -> FloatArray:
    """Return ``sqrt(max(d, h)^2 - h^2)``: the ground radius of a slant distance, clamped at ``h``."""
    d = np.maximum(np.asarray(slant_m, dtype=float), altitude_m)
    # (d - h)(d + h) loses no precision when d is close to h, unlike d^2 - h^2.
    return np.sqrt((d - altitude_m) * (d + altitude_m))


def confidence_interval(samples_m: ArrayLike, altitude_m: float, level: float) -> RangeInterval:
    """Turn range samples into the t interval (5)-(8) and its ground annulus (9).

    Parameters
    ----------
    samples_m : array_like, shape (K, M) or (M,)
        Slant-range samples of each waypoint, metres; ``M >= 2``.
    altitude_m : float
        Flight altitude ``h``, metres.
    level : float
        Confidence level of each interval, in (0, 1]: the two-sided t quantile at
        ``(1 + level) / 2`` with ``M - 1`` degrees of freedom is used (the paper's ``t_{1-alpha}``).
    """
    x = np.asarray(samples_m, dtype=float)
    if x.ndim not in (1, 2):
        raise InputError(f"range samples must be a list or a matrix, got {x.ndim} dimensions")
    m = x.shape[-1]
    if m < 2:
        raise InputError(f"{m} range sample(s) per waypoint given; at least 2 are needed")
    if not np.all(np.isfinite(x)):
        raise InputError("range samples must be finite numbers (found NaN or inf)")
    t = t_critical(level, m)
    mean = x.mean(axis=-1)
    std = x.std(axis=-1, ddof=1)
    half = t * std / np.sqrt(m) if np.isfinite(t) else np.full_like(mean, np.inf)
    lo, hi = mean - half, mean + half
    return RangeInterval(
        mean_m=mean,
        std_m=std,
        slant_inner_m=lo,
        slant_outer_m=hi,
        inner_m=ground_radius_m(lo, altitude_m),
        outer_m=ground_radius_m(hi, altitude_m),
        level=level,
    )


def predicted_outer_paper_m(ground_distance_m: ArrayLike, eta_per_m: float) -> FloatArray:
    """Return the paper's approximation (22) of the outer radius: ``d~ + eta d~^2``.

    ``d~`` is the *ground* distance from the waypoint to the position estimate. This is what the
    paper's planners (P3, P4, Algorithm 2) use; it tends to 0 directly above the estimate.
    """
    d = np.asarray(ground_distance_m, dtype=float)
    return d + eta_per_m * d * d


def predicted_outer_model_m(ground_distance_m: ArrayLike, scenario: Scenario) -> FloatArray:
    """Return the outer ground radius the range model predicts for a noise-free sample spread.

    ``sqrt((d + t sigma / sqrt(M))^2 - h^2)`` with ``d`` the slant range and ``sigma = eta d^2``:
    the annulus (9) one would get if the sample mean were exact and the sample std equal to
    ``sigma``. Unlike (22) it stays about ``sqrt(2 h t sigma / sqrt(M))`` (~6 m with Table I)
    directly above the estimate. Offered as a model-consistent option for the planners.
    """
    rho = np.asarray(ground_distance_m, dtype=float)
    h = scenario.altitude_m
    d = np.sqrt(h * h + rho * rho)
    half = scenario.t_quantile * scenario.eta_per_m * d * d / np.sqrt(scenario.samples_per_waypoint)
    return ground_radius_m(d + half, h)
