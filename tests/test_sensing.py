import numpy as np
import pytest
from scipy import stats

from uavloc.errors import InputError
from uavloc.region import ConfidenceRegion
from uavloc.sensing import (
    OuterRadiusModel,
    confidence_interval,
    ground_radius_m,
    noise_std_m,
    sample_ranges,
    slant_range_m,
)


def test_slant_range_and_noise(paper):
    d = slant_range_m([[0.0, 50.0], [900.0, 600.0]], paper.target_m, paper.altitude_m)
    assert d[0] == pytest.approx(np.sqrt(100**2 + 900**2 + 550**2))
    assert d[1] == pytest.approx(100.0)
    sigma = noise_std_m(d, paper.eta_per_m)
    # sigma = eta d^2: ~50 m at take-off (d ~ 1060 m), 0.45 m directly above the target (d = h)
    assert sigma[0] == pytest.approx(50.0, rel=0.02)
    assert sigma[1] == pytest.approx(0.4472, rel=1e-3)


def test_samples_are_seeded_and_follow_the_model(paper):
    w = np.array([[0.0, 50.0], [700.0, 500.0]])
    a = sample_ranges(np.random.default_rng(3), w, paper.target_m, paper, num_samples=20000)
    b = sample_ranges(np.random.default_rng(3), w, paper.target_m, paper, num_samples=20000)
    assert np.array_equal(a, b)
    d = slant_range_m(w, paper.target_m, paper.altitude_m)
    sigma = noise_std_m(d, paper.eta_per_m)
    # mean within 5 standard errors, std within 3% (20,000 samples: se of std ~0.5%)
    assert np.all(np.abs(a.mean(axis=1) - d) < 5 * sigma / np.sqrt(20000))
    assert np.allclose(a.std(axis=1, ddof=1), sigma, rtol=0.03)


def test_interval_formula_by_hand():
    samples = np.array([101.0, 103.0, 102.0, 104.0, 100.0])
    ci = confidence_interval(samples, altitude_m=10.0, level=0.9)
    mean, s = 102.0, np.sqrt(2.5)
    half = stats.t.ppf(0.95, 4) * s / np.sqrt(5)
    assert float(ci.mean_m) == pytest.approx(mean)
    assert float(ci.slant_inner_m) == pytest.approx(mean - half)
    assert float(ci.slant_outer_m) == pytest.approx(mean + half)
    assert float(ci.inner_m) == pytest.approx(np.sqrt((mean - half) ** 2 - 100.0))
    assert float(ci.outer_m) == pytest.approx(np.sqrt((mean + half) ** 2 - 100.0))


def test_clamping_at_altitude_never_gives_nan():
    # Inner bound below h -> inner radius 0; both below h -> outer radius 0 too.
    ci = confidence_interval(
        np.array([[99.0, 101.5, 100.2, 100.4], [98.0, 98.2, 98.1, 98.1]]), altitude_m=100.0, level=0.9
    )
    assert ci.slant_inner_m[0] < 100.0 and ci.inner_m[0] == 0.0 and ci.outer_m[0] > 0.0
    assert ci.slant_outer_m[1] < 100.0 and ci.inner_m[1] == 0.0 and ci.outer_m[1] == 0.0
    assert np.all(np.isfinite([ci.inner_m, ci.outer_m]))
    eps = 2.0**-20  # exactly representable above 100, so (d - h)(d + h) is exact
    assert ground_radius_m(100.0 + eps, 100.0) == pytest.approx(np.sqrt(eps * (200.0 + eps)), rel=1e-15)


def test_confidence_one_gives_unbounded_interval():
    ci = confidence_interval(np.array([100.0, 101.0, 102.0]), altitude_m=10.0, level=1.0)
    assert float(ci.inner_m) == 0.0 and float(ci.outer_m) == np.inf


def test_bad_samples_are_rejected():
    with pytest.raises(InputError, match="at least 2"):
        confidence_interval(np.array([100.0]), 10.0, 0.9)
    with pytest.raises(InputError, match="finite"):
        confidence_interval(np.array([100.0, np.nan]), 10.0, 0.9)


def test_predicted_outer_radii(paper):
    eta = paper.eta_per_m
    paper22 = OuterRadiusModel.of(paper, "paper")
    assert paper22.outer_m(0.0) == 0.0
    assert paper22.outer_m(1000.0) == pytest.approx(1000.0 + eta * 1e6)
    # directly above: about sqrt(2 h t sigma / sqrt(M)), ~6 m (docs/decisions.md)
    above = float(OuterRadiusModel.of(paper, "model").outer_m(0.0))
    half = paper.t_quantile * eta * 100.0**2 / np.sqrt(41)
    assert above == pytest.approx(np.sqrt((100 + half) ** 2 - 100**2))
    assert 5.0 < above < 7.0


def _coverage(scenario, trials, seed):
    """Empirical joint coverage of K intervals (and via the region, on a subset).

    No waypoint is directly above the target: there the clamping of an outer bound below ``h`` to
    radius 0 keeps the point under the UAV in the region although the interval misses ``d = h``.
    """
    rng = np.random.default_rng(seed)
    w = np.array(list(scenario.initial_waypoints_m) + [[55.0 * i, 40.0 * i] for i in range(1, 16)])
    target = np.array(scenario.target_m)
    d = slant_range_m(w, target, scenario.altitude_m)
    covered = np.empty(trials, dtype=bool)
    for start in range(0, trials, 2000):
        n = min(2000, trials - start)
        samples = d[None, :, None] + noise_std_m(d, scenario.eta_per_m)[None, :, None] * rng.standard_normal(
            (n, len(w), scenario.samples_per_waypoint)
        )
        ci = confidence_interval(
            samples.reshape(-1, scenario.samples_per_waypoint), scenario.altitude_m, scenario.interval_level
        )
        lo, hi = ci.slant_inner_m.reshape(n, -1), ci.slant_outer_m.reshape(n, -1)
        covered[start : start + n] = np.all((lo <= d) & (d <= hi), axis=1)
        if start == 0:  # the region view agrees with the interval view, trial by trial
            inner, outer = ci.inner_m.reshape(n, -1), ci.outer_m.reshape(n, -1)
            in_region = [
                bool(ConfidenceRegion(w, inner[i], outer[i]).contains(target, tol_m=0.0)) for i in range(300)
            ]
            assert in_region == covered[:300].tolist()
    return covered.mean()


@pytest.mark.slow
def test_monte_carlo_joint_coverage_is_alpha_to_the_k(paper):
    # 20,000 trials: binomial standard error sqrt(0.835 * 0.165 / 20000) = 0.0026; allow 4 of them.
    p = _coverage(paper, 20000, seed=1)
    assert abs(p - 0.99**18) < 4 * 0.0026
    # The paper's claim 1 - (1 - alpha)^(N+1) ~ 1 is far off.
    assert p < 0.9
    joint = paper.replace(coverage="joint")
    q = _coverage(joint, 20000, seed=2)
    assert abs(q - 0.99) < 4 * np.sqrt(0.99 * 0.01 / 20000)


# --------------------------------------------------------------------------- bounded_minimum
def _scipy_bounded(func, lo, hi, xatol):
    from scipy.optimize import minimize_scalar

    return float(minimize_scalar(func, bounds=(lo, hi), method="bounded", options={"xatol": xatol}).x)


def test_bounded_minimum_is_scipys_to_the_bit_on_held_out_scenarios():
    # best_ground_distance_m no longer imports scipy.optimize: its port of the bounded Brent
    # method must return the very float scipy's does, or every `exact` mission would change.
    from uavloc.scenario import Scenario
    from uavloc.sensing import best_ground_distance_m, bounded_minimum, expected_annulus_m

    rng = np.random.default_rng(913)
    for _ in range(40):
        sc = Scenario.paper().replace(
            altitude_m=float(rng.uniform(20.0, 400.0)),
            confidence=float(rng.uniform(0.8, 0.999)),
            samples_per_waypoint=int(rng.integers(3, 60)),
            power_gain_db=float(rng.uniform(-60.0, -40.0)),
        )
        h = sc.altitude_m

        def width(rho, sc=sc):
            inner, outer = expected_annulus_m(rho, sc)
            return float(outer - inner)

        expected = _scipy_bounded(width, 1e-3 * h, 10.0 * h, 1e-6 * h)
        assert best_ground_distance_m(sc) == expected
        assert bounded_minimum(width, 1e-3 * h, 10.0 * h, xatol=1e-6 * h) == expected


@pytest.mark.parametrize("seed", range(6))
def test_bounded_minimum_is_scipys_to_the_bit_on_other_functions(seed):
    # Minima inside, at either bound, flat stretches and kinks: every branch of the method
    # (parabolic steps, golden steps, steps clipped near a bound).
    from uavloc.sensing import bounded_minimum

    rng = np.random.default_rng(seed)
    c, w = float(rng.uniform(-3, 3)), float(rng.uniform(0.1, 5))
    functions = [
        lambda x: (x - c) ** 2,
        lambda x: abs(x - c) + 0.1 * np.sin(w * x),
        lambda x: float(np.cos(w * x) + 0.01 * x),
        lambda x: max(x - c, 0.0),
        lambda x: float(np.exp(x) - w * x),
        lambda x: -x,
    ]
    for func in functions:
        lo = float(rng.uniform(-4, 0))
        hi = lo + float(rng.uniform(0.5, 8))
        for xatol in (1e-5, 1e-9, 1e-2):
            assert bounded_minimum(func, lo, hi, xatol=xatol) == _scipy_bounded(func, lo, hi, xatol)
