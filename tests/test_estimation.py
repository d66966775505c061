"""ML estimate and Cramer-Rao bound: gradients, closed forms and a Monte-Carlo efficiency check."""

import numpy as np
import pytest

from uavloc.estimation import (
    RangeStats,
    _nll_and_grad,
    crb_with_candidates,
    fisher_information,
    ml_estimate,
    negative_log_likelihood,
)
from uavloc.sensing import noise_std_m, sample_ranges, slant_range_m

WAYPOINTS = np.array([[100.0, 0.0], [100.0, 100.0], [0.0, 50.0], [300.0, 250.0], [500.0, 300.0]])
TARGET = np.array([620.0, 410.0])


def _stats(rng, sc, waypoints=WAYPOINTS, target=TARGET):
    s = sample_ranges(rng, waypoints, target, sc)
    return RangeStats(waypoints, s.mean(axis=1), s.std(axis=1, ddof=1), np.full(len(waypoints), s.shape[1]))


def test_gradient_matches_finite_differences(paper, rng):
    st = _stats(rng, paper)
    p = TARGET + np.array([7.0, -4.0])
    value, grad = _nll_and_grad(p, st, paper)
    assert value == pytest.approx(float(negative_log_likelihood(p, st, paper)), rel=1e-12)
    h = 1e-4
    num = [
        (negative_log_likelihood(p + h * e, st, paper) - negative_log_likelihood(p - h * e, st, paper))
        / (2 * h)
        for e in np.eye(2)
    ]
    assert grad == pytest.approx(num, rel=1e-5, abs=1e-6)


def test_ml_estimate_minimizes_the_likelihood_and_finds_a_nearly_noiseless_target(paper, rng):
    st = _stats(rng, paper)
    p = ml_estimate(st, paper)
    assert negative_log_likelihood(p, st, paper) <= negative_log_likelihood(TARGET, st, paper) + 1e-9
    quiet = paper.replace(noise_power_dbm=-150.0)  # 40 dB less noise: sigma ~ 5 mm at take-off
    assert np.hypot(*(ml_estimate(_stats(rng, quiet), quiet) - TARGET)) < 0.01


def test_fisher_information_equals_the_gaussian_formula_by_numerical_derivatives(paper):
    """F = sum_k M [ (d mu / dp)^2 / v + (d v / dp)^2 / (2 v^2) ] with mu = d(p), v = (eta d^2)^2."""
    p = TARGET
    h = 1e-3
    expected = np.zeros((2, 2))
    for u in WAYPOINTS:
        mu = lambda q, u=u: float(slant_range_m(q, u, paper.altitude_m))  # noqa: E731
        var = lambda q, mu=mu: float(noise_std_m(mu(q), paper.eta_per_m)) ** 2  # noqa: E731
        dmu = np.array([(mu(p + h * e) - mu(p - h * e)) / (2 * h) for e in np.eye(2)])
        dv = np.array([(var(p + h * e) - var(p - h * e)) / (2 * h) for e in np.eye(2)])
        v = var(p)
        expected += 41 * (np.outer(dmu, dmu) / v + np.outer(dv, dv) / (2 * v * v))
    got = fisher_information(p, WAYPOINTS, np.full(len(WAYPOINTS), 41), paper)
    assert got == pytest.approx(expected, rel=1e-6)


def test_crb_of_candidates_by_sherman_morrison_equals_inversion(paper):
    base = fisher_information(TARGET, WAYPOINTS, np.full(5, 41), paper)
    cands = np.array([[600.0, 400.0], [700.0, 500.0], [620.0, 410.0], [0.0, 0.0]])
    got = crb_with_candidates(TARGET, base, cands, 41, paper)
    for c, value in zip(cands, got, strict=True):
        full = base + fisher_information(TARGET, c[None, :], [41], paper)
        assert value == pytest.approx(np.trace(np.linalg.inv(full)), rel=1e-8)


@pytest.mark.slow
def test_ml_estimate_attains_the_crb_in_monte_carlo(paper):
    """With 41 samples at each of 5 waypoints the ML estimate is efficient: its mean squared error
    matches tr(F^-1) within the Monte-Carlo error (400 trials: about 10% on a variance)."""
    rng = np.random.default_rng(3)
    errs = np.array([ml_estimate(_stats(rng, paper), paper) - TARGET for _ in range(400)])
    crb = np.trace(np.linalg.inv(fisher_information(TARGET, WAYPOINTS, np.full(5, 41), paper)))
    mse = float(np.mean(np.sum(errs**2, axis=1)))
    assert mse == pytest.approx(crb, rel=0.25)
