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

import math
import typing
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from uavloc.arrays import FloatArray
from uavloc.errors import InputError
from uavloc.scenario import Scenario, t_critical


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
        Range samples ``d_hat = d + b + eps``, metres. With the paper's model (the scenario's
        defaults) ``eps ~ N(0, (eta d^2)^2)`` and ``b = 0``, drawn as ``M`` standard normals per
        waypoint and nothing else. With ``noise_dof = nu`` the noise is Student-t with ``nu``
        degrees of freedom times ``sqrt((nu - 2) / nu)``, which has the same variance. With
        ``nlos_probability = p > 0`` each waypoint then draws one uniform and one standard
        exponential: below ``p`` it is NLoS and all its samples carry the bias
        ``b = nlos_bias_mean_m * exponential`` (else ``b = 0``). Every waypoint draws the same
        number of variates whatever happens, so schemes flown on one seed share their noise.
    """
    m = scenario.samples_per_waypoint if num_samples is None else int(num_samples)
    d = slant_range_m(waypoints_m, target_m, scenario.altitude_m)
    sigma = noise_std_m(d, scenario.eta_per_m)
    nu = scenario.noise_dof
    if math.isinf(nu):
        eps = rng.standard_normal((*d.shape, m))
    else:
        eps = rng.standard_t(nu, (*d.shape, m)) * math.sqrt((nu - 2.0) / nu)
    samples = d[..., None] + sigma[..., None] * eps
    if scenario.nlos_probability > 0.0:
        blocked = rng.uniform(size=d.shape) < scenario.nlos_probability
        bias = scenario.nlos_bias_mean_m * rng.standard_exponential(d.shape)
        samples = samples + np.where(blocked, bias, 0.0)[..., None]
    return samples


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
    x = _checked_samples(samples_m)
    m = x.shape[-1]
    t = t_critical(level, m)
    mean = x.mean(axis=-1)
    std = x.std(axis=-1, ddof=1)
    half = t * std / np.sqrt(m) if np.isfinite(t) else np.full_like(mean, np.inf)
    lo, hi = mean - half, mean + half
    return _annulus_of(mean, std, lo, hi, altitude_m, level)


IntervalRule = Literal["t", "median"]
INTERVAL_RULES: tuple[str, ...] = typing.get_args(IntervalRule)


def median_ranks(num_samples: int, level: float) -> tuple[int, int] | None:
    """The order-statistic ranks ``(l, M + 1 - l)`` of the distribution-free median interval.

    For ``M`` independent samples of a continuous distribution with median ``d``, the number of
    samples below ``d`` is Binomial(``M``, 1/2), so ``[x_(l), x_(M+1-l)]`` (1-based order
    statistics) holds ``d`` with probability ``1 - 2 Pr(B <= l - 1)``. ``l`` is the largest rank
    with that probability at least ``level``; None if even ``l = 1`` (the sample's range) falls
    short (then the interval is unbounded), and for ``level = 1``.
    """
    from scipy import stats

    if level >= 1.0:
        return None
    tail = 0.5 * (1.0 - level)
    # Pr(B <= l - 1) <= tail: l - 1 is at most the largest k with cdf(k) <= tail.
    ks = np.arange(num_samples // 2 + 1)
    ok = np.flatnonzero(stats.binom.cdf(ks, num_samples, 0.5) <= tail * (1.0 + 1e-12))
    if ok.size == 0:
        return None
    low = int(ok[-1]) + 1
    return low, num_samples + 1 - low


def median_interval(samples_m: ArrayLike, altitude_m: float, level: float) -> RangeInterval:
    """The distribution-free interval of each waypoint's median range, as a ground annulus.

    The order statistics of :func:`median_ranks`: its coverage holds for any continuous noise
    whose median is zero (Gaussian or Student-t, whatever its variance), where the t interval
    needs Gaussian samples. ``mean_m`` and ``std_m`` are the sample mean and deviation, as for
    the t interval (the ML estimate reads them). Unbounded (inner 0, outer ``inf``) when ``M``
    is too small for ``level``.
    """
    x = _checked_samples(samples_m)
    m = x.shape[-1]
    mean, std = x.mean(axis=-1), x.std(axis=-1, ddof=1)
    ranks = median_ranks(m, level)
    if ranks is None:
        lo, hi = np.full_like(mean, -np.inf), np.full_like(mean, np.inf)
    else:
        ordered = np.sort(x, axis=-1)
        lo, hi = ordered[..., ranks[0] - 1], ordered[..., ranks[1] - 1]
    return _annulus_of(mean, std, lo, hi, altitude_m, level)


def interval(samples_m: ArrayLike, altitude_m: float, level: float, rule: str = "t") -> RangeInterval:
    """The interval of ``rule``: the paper's t interval (5)-(8) or the median interval."""
    if rule == "t":
        return confidence_interval(samples_m, altitude_m, level)
    if rule == "median":
        return median_interval(samples_m, altitude_m, level)
    raise InputError(f"interval = {rule!r} must be one of {', '.join(INTERVAL_RULES)}")


def _checked_samples(samples_m: ArrayLike) -> FloatArray:
    x = np.asarray(samples_m, dtype=float)
    if x.ndim not in (1, 2):
        raise InputError(f"range samples must be a list or a matrix, got {x.ndim} dimensions")
    m = x.shape[-1]
    if m < 2:
        raise InputError(f"{m} range sample(s) per waypoint given; at least 2 are needed")
    if not np.all(np.isfinite(x)):
        raise InputError("range samples must be finite numbers (found NaN or inf)")
    return x


OuterModelName = Literal["paper", "model"]
OUTER_MODELS: tuple[str, ...] = typing.get_args(OuterModelName)


@dataclass(frozen=True)
class OuterRadiusModel:
    """The predicted outer ground radius of a new measurement, ``rho`` metres from a point ``p``.

    Planners that cannot know a future interval predict its outer radius around a position ``p``
    (the estimate, or the target when it is known). Both predictions have the form

        O^2 = rho^2 + a D^3 + b D^4,   D = sqrt(rho^2 + height^2),

    which is convex in the waypoint (that makes the ACO and SCA subproblems convex):

    * ``"paper"``, (22): ``O = rho + eta rho^2`` with ``rho`` the ground distance, so ``a = 2 eta``,
      ``b = eta^2`` and ``height = 0``. It tends to 0 directly above ``p``;
    * ``"model"``: the range model's ``O = sqrt((D + c D^2)^2 - h^2)`` with ``D`` the slant range and
      ``c = t eta / sqrt(M)``: the annulus (9) of an exact sample mean and a sample deviation
      equal to ``sigma = eta D^2``. So ``a = 2 c``, ``b = c^2``, ``height = h``. Directly above
      ``p`` it is about ``sqrt(2 h t sigma / sqrt(M))`` (~6 m with Table I).

    Attributes
    ----------
    a : float
        Coefficient of ``D^3``, 1/m.
    b : float
        Coefficient of ``D^4``, 1/m^2.
    height_m : float
        The height in ``D``, metres (0 for the paper's ground-distance form).
    """

    a: float
    b: float
    height_m: float

    @classmethod
    def of(cls, scenario: Scenario, name: str) -> OuterRadiusModel:
        """The model ``name`` (``"paper"`` or ``"model"``) of a scenario."""
        if name == "paper":
            eta = scenario.eta_per_m
            return cls(2.0 * eta, eta * eta, 0.0)
        if name == "model":
            c = scenario.t_quantile * scenario.eta_per_m / np.sqrt(scenario.samples_per_waypoint)
            return cls(2.0 * c, c * c, scenario.altitude_m)
        raise InputError(f"outer_model = {name!r} must be one of {', '.join(OUTER_MODELS)}")

    def in_units_of(self, length_m: float) -> OuterRadiusModel:
        """The same model with lengths measured in units of ``length_m`` (for scaled solvers)."""
        return OuterRadiusModel(self.a * length_m, self.b * length_m * length_m, self.height_m / length_m)

    def excess_m2(self, ground_distance_m: ArrayLike) -> FloatArray:
        """``O^2 - rho^2 = a D^3 + b D^4``, m^2."""
        rho = np.asarray(ground_distance_m, dtype=float)
        d = np.sqrt(rho * rho + self.height_m * self.height_m)
        return self.a * d**3 + self.b * d**4

    def outer_sq_m2(self, ground_distance_m: ArrayLike) -> FloatArray:
        """The predicted ``O^2``, m^2."""
        rho = np.asarray(ground_distance_m, dtype=float)
        return rho * rho + self.excess_m2(rho)

    def outer_m(self, ground_distance_m: ArrayLike) -> FloatArray:
        """The predicted outer ground radius ``O``, metres."""
        return np.sqrt(self.outer_sq_m2(ground_distance_m))


def expected_annulus_m(
    ground_distance_m: ArrayLike, scenario: Scenario, offset_sigmas: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """The inner and outer ground radii of the annulus a measurement is expected to give.

    The interval (8) of a measurement at ground distance ``rho`` from the target, when the sample
    deviation equals ``sigma = eta D^2`` and the sample mean is ``D + offset sigma / sqrt(M)`` (the
    mean is off the true slant range ``D = sqrt(rho^2 + h^2)`` by ``N(0, sigma^2 / M)``; 0 gives the
    centred interval): ``[mean - t sigma / sqrt(M), mean + t sigma / sqrt(M)]``, clamped at ``h``.
    """
    rho = np.asarray(ground_distance_m, dtype=float)
    h = scenario.altitude_m
    d = np.sqrt(h * h + rho * rho)
    spread = scenario.eta_per_m * d * d / np.sqrt(scenario.samples_per_waypoint)  # sigma / sqrt(M)
    mean = d + offset_sigmas * spread
    half = scenario.t_quantile * spread
    return ground_radius_m(mean - half, h), ground_radius_m(mean + half, h)


def best_ground_distance_m(scenario: Scenario) -> float:
    """The ground distance at which the expected annulus is thinnest, metres.

    The ground width grows like ``D^3 / rho`` (the slant half-width ``t eta D^2 / sqrt(M)`` divided
    by ``dD/drho = rho / D``), so it is smallest near ``rho = h / sqrt(2)`` when the annulus is thin
    (70.7 m for Table I); the exact minimum depends on ``h``, ``alpha`` and ``M`` and is found
    numerically here. At confidence 1 (``t`` infinite) every annulus is the whole plane; the
    thin-annulus limit ``h / sqrt(2)`` is returned.
    """
    if not math.isfinite(scenario.t_quantile):
        return scenario.altitude_m / math.sqrt(2.0)

    def width(rho: float) -> float:
        inner, outer = expected_annulus_m(rho, scenario)
        return float(outer - inner)

    h = scenario.altitude_m
    return bounded_minimum(width, 1e-3 * h, 10.0 * h, xatol=1e-6 * h)


def _sign(x: float) -> float:
    """The ``sign(x) + (x == 0)`` of numpy: 1 for x >= 0, -1 below (NaN stays NaN)."""
    if x != x:
        return x
    return 1.0 if x >= 0.0 else -1.0


def bounded_minimum(
    func: typing.Callable[[float], float], lo: float, hi: float, xatol: float = 1e-5, maxiter: int = 500
) -> float:
    """The minimizer of ``func`` on ``[lo, hi]`` by Brent's bounded method (golden section and parabolas).

    The operations of scipy's ``minimize_scalar(method="bounded")`` (``fminbound``), one for one,
    so the answer is the same float (``tests/test_sensing.py`` compares them on many functions):
    importing ``scipy.optimize``, one of scipy's slowest imports, for this one minimum would delay
    a planner's first answer. Adapted from SciPy (BSD-3-Clause licence, Copyright (c) 2001-2002
    Enthought, Inc., 2003-2024 SciPy Developers).
    """
    sqrt_eps = math.sqrt(2.2e-16)
    golden_mean = 0.5 * (3.0 - math.sqrt(5.0))
    a, b = float(lo), float(hi)
    fulc = a + golden_mean * (b - a)
    nfc, xf = fulc, fulc
    rat = e = 0.0
    x = xf
    fx = func(x)
    num = 1
    ffulc = fnfc = fx
    xm = 0.5 * (a + b)
    tol1 = sqrt_eps * abs(xf) + xatol / 3.0
    tol2 = 2.0 * tol1
    while abs(xf - xm) > (tol2 - 0.5 * (b - a)):
        golden = True
        if abs(e) > tol1:  # try a parabolic fit
            golden = False
            r = (xf - nfc) * (fx - ffulc)
            q = (xf - fulc) * (fx - fnfc)
            p = (xf - fulc) * q - (xf - nfc) * r
            q = 2.0 * (q - r)
            if q > 0.0:
                p = -p
            q = abs(q)
            r = e
            e = rat
            if abs(p) < abs(0.5 * q * r) and p > q * (a - xf) and p < q * (b - xf):
                rat = (p + 0.0) / q
                x = xf + rat
                if (x - a) < tol2 or (b - x) < tol2:
                    rat = tol1 * _sign(xm - xf)
            else:
                golden = True
        if golden:
            e = (a - xf) if xf >= xm else (b - xf)
            rat = golden_mean * e
        x = xf + _sign(rat) * max(abs(rat), tol1)
        fu = func(x)
        num += 1
        if fu <= fx:
            if x >= xf:
                a = xf
            else:
                b = xf
            fulc, ffulc = nfc, fnfc
            nfc, fnfc = xf, fx
            xf, fx = x, fu
        else:
            if x < xf:
                a = x
            else:
                b = x
            if fu <= fnfc or nfc == xf:
                fulc, ffulc = nfc, fnfc
                nfc, fnfc = x, fu
            elif fu <= ffulc or fulc == xf or fulc == nfc:  # noqa: SIM109 - `in` is True for one NaN object
                fulc, ffulc = x, fu
        xm = 0.5 * (a + b)
        tol1 = sqrt_eps * abs(xf) + xatol / 3.0
        tol2 = 2.0 * tol1
        if num >= maxiter:
            break
    return float(xf)


def _annulus_of(
    mean: FloatArray, std: FloatArray, lo: FloatArray, hi: FloatArray, altitude_m: float, level: float
) -> RangeInterval:
    """The interval ``[lo, hi]`` of slant ranges and the ground annulus it gives, at height ``h``."""
    return RangeInterval(
        mean_m=mean,
        std_m=std,
        slant_inner_m=lo,
        slant_outer_m=hi,
        inner_m=ground_radius_m(lo, altitude_m),
        outer_m=ground_radius_m(hi, altitude_m),
        level=level,
    )
