"""Error models, the median interval, tolerant regions and their coverage statement."""

from __future__ import annotations

import io
import itertools
import json
import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from uavloc.errors import ConfigError, InputError, ScenarioError
from uavloc.estimation import ml_estimate
from uavloc.experiments.config import RunConfig
from uavloc.experiments.sweep import config_digest
from uavloc.interfaces.cli import main
from uavloc.kernels import using_geometry
from uavloc.planners import make_planner
from uavloc.region import ConfidenceRegion, chebyshev_circle
from uavloc.region.arcs import boundary_arcs
from uavloc.region.coverage import miss_distribution, smallest_tolerance, tolerant_coverage
from uavloc.scenario import Scenario
from uavloc.sensing import confidence_interval, median_interval, median_ranks, sample_ranges, slant_range_m
from uavloc.session import MissionSettings, OnlinePlanner, fly
from uavloc.testing import random_region


# --------------------------------------------------------------------------- defaults unchanged
def test_defaults_are_bit_for_bit_the_paper_model():
    # Values computed with the commit before the error models existed (same seed and target).
    sc = Scenario.paper()
    assert sc.digest() == "658abeb7888f915c"
    assert config_digest("exact", {}, MissionSettings()) == "36ff82195a67d7ee"
    assert set(sc.to_dict()).isdisjoint({"nlos_probability", "nlos_bias_mean_m", "noise_dof"})
    golden = {
        "orbit": (0.3480619656405813, 0.1670332948153892, 0.0459191314186856),
        "exact": (0.32708940867693087, 0.1298178389413976, 0.10866358009336681),
    }
    # The golden values come from the numpy geometry; the compiled kernels agree with it to
    # rounding (tests/test_kernels.py), so bit-for-bit equality is asked of the numpy path.
    with using_geometry("numpy"):
        for name, (radius, err, err_ml) in golden.items():
            final = fly(sc.replace(target_m=(420.0, 130.0)), make_planner(name), 11).final
            assert (final.R_exact, final.err, final.err_ml) == (radius, err, err_ml)


def test_gaussian_samples_are_the_same_draws_as_before():
    sc = Scenario.paper()
    w = np.array([[0.0, 50.0], [300.0, 200.0]])
    got = sample_ranges(np.random.default_rng(4), w, (420.0, 130.0), sc)
    d = slant_range_m(w, (420.0, 130.0), sc.altitude_m)
    expected = d[:, None] + (sc.eta_per_m * d * d)[:, None] * np.random.default_rng(4).standard_normal(
        (2, 41)
    )
    assert np.array_equal(got, expected)


# --------------------------------------------------------------------------- error models
def test_student_t_noise_has_the_paper_variance():
    sc = Scenario.paper().replace(noise_dof=5.0)
    w = np.zeros((1, 2))
    x = sample_ranges(np.random.default_rng(0), w, (0.0, 0.0), sc, num_samples=400_000)[0]
    sigma = sc.eta_per_m * sc.altitude_m**2
    # The variance of 400,000 t5 samples has a standard error of sqrt((kurtosis - 1) / n) ~ 0.5%
    # of it (excess kurtosis 6); 3% is six standard errors.
    assert np.var(x - sc.altitude_m) == pytest.approx(sigma**2, rel=0.03)
    # Heavier tails than Gaussian: beyond 4 sigma about 0.4% of t5 (scaled), 6e-5 of a normal.
    assert np.mean(np.abs(x - sc.altitude_m) > 4 * sigma) > 1e-3


def test_nlos_waypoints_carry_one_exponential_bias():
    sc = Scenario.paper().replace(nlos_probability=0.3, nlos_bias_mean_m=50.0)
    w = np.tile([[10.0, 20.0]], (20_000, 1))
    x = sample_ranges(np.random.default_rng(1), w, (0.0, 0.0), sc, num_samples=5)
    d = float(slant_range_m(w[:1], (0.0, 0.0), sc.altitude_m)[0])
    offset = x.mean(axis=1) - d
    blocked = offset > 1.0  # the noise's std is ~0.5 m / sqrt(5); a bias below 1 m is 2% of them
    # Share of NLoS waypoints: 0.3 less the 2% with a bias under 1 m; 20,000 draws give +-0.01.
    assert blocked.mean() == pytest.approx(0.3 * math.exp(-1.0 / 50.0), abs=0.015)
    # The bias is exponential with mean 50: mean of the excess over 1 m is 50 (memorylessness).
    assert np.mean(offset[blocked] - 1.0) == pytest.approx(50.0, rel=0.05)
    # All samples of a waypoint carry the same bias: their spread is the noise's alone.
    assert np.std(x[blocked] - x[blocked].mean(axis=1, keepdims=True)) < 1.0


def test_error_model_fields_are_validated():
    with pytest.raises(ScenarioError, match="noise_dof"):
        Scenario.paper().replace(noise_dof=2.0)
    with pytest.raises(ScenarioError, match="nlos_probability"):
        Scenario.paper().replace(nlos_probability=1.5)
    with pytest.raises(ScenarioError, match="nlos_bias_mean_m"):
        Scenario.paper().replace(nlos_bias_mean_m=0.0)
    sc = Scenario.paper().replace(noise_dof=3.0, nlos_probability=0.1)
    assert Scenario.from_dict(sc.to_dict()) == sc and sc.digest() != Scenario.paper().digest()


# --------------------------------------------------------------------------- median interval
@pytest.mark.parametrize("m", [5, 11, 21, 41, 100])
@pytest.mark.parametrize("level", [0.9, 0.95, 0.99])
def test_median_ranks_are_the_largest_with_the_level(m, level):
    ranks = median_ranks(m, level)

    def cover(low: int) -> float:
        return 1.0 - 2.0 * stats.binom.cdf(low - 1, m, 0.5)

    if ranks is None:
        assert cover(1) < level
        return
    low, high = ranks
    assert high == m + 1 - low and cover(low) >= level - 1e-12
    assert low == m // 2 + 1 or cover(low + 1) < level


def test_median_interval_covers_heavy_tailed_noise():
    # 4,000 intervals of 21 samples of Cauchy-like t2.5 noise (no fourth moment): the median
    # interval keeps its level, the t interval's is not guaranteed.
    rng = np.random.default_rng(3)
    x = 100.0 + rng.standard_t(2.5, (4000, 21))
    ci = median_interval(x, 10.0, 0.95)
    hit = (ci.slant_inner_m <= 100.0) & (ci.slant_outer_m >= 100.0)
    low, _ = stats.binomtest(int(hit.sum()), len(hit)).proportion_ci(0.99, method="wilson")
    exact = 1.0 - 2.0 * stats.binom.cdf(median_ranks(21, 0.95)[0] - 1, 21, 0.5)
    assert low <= exact and hit.mean() >= 0.95 - 0.01
    ci_t = confidence_interval(x[:1], 10.0, 0.95)
    assert ci_t.level == ci.level


def test_median_interval_with_too_few_samples_is_unbounded():
    ci = median_interval([[100.0, 101.0, 102.0]], 10.0, 0.99)
    assert ci.inner_m[0] == 0.0 and math.isinf(ci.outer_m[0])


# --------------------------------------------------------------------------- coverage statement
def test_miss_distribution_is_the_binomial_for_equal_probabilities():
    for k, b in ((1, 0.3), (18, 0.01), (18, 0.21), (40, 0.5)):
        assert np.allclose(miss_distribution([b] * k), stats.binom.pmf(np.arange(k + 1), k, b), atol=1e-15)


def test_miss_distribution_matches_enumeration_for_unequal_probabilities():
    b = np.array([0.05, 0.3, 0.01, 0.2, 0.5, 0.12])
    dist = np.zeros(len(b) + 1)
    for misses in itertools.product((0, 1), repeat=len(b)):
        m = np.array(misses)
        dist[m.sum()] += np.prod(np.where(m == 1, b, 1 - b))
    assert np.allclose(miss_distribution(b), dist, atol=1e-15)
    assert tolerant_coverage(b, 2) == pytest.approx(dist[:3].sum(), abs=1e-15)


def test_smallest_tolerance_reaches_the_target():
    level, k = 0.99, 18
    assert smallest_tolerance([1 - level] * k, level**k) == 0  # no NLoS: the paper's region
    for e in (0.05, 0.1, 0.2, 0.3):
        b = [(1 - level) + e] * k
        q = smallest_tolerance(b, level**k)
        assert tolerant_coverage(b, q) >= level**k > tolerant_coverage(b, q - 1)
    assert smallest_tolerance([0.9] * 3, 0.999) == 2  # capped below K: never the whole plane


def test_mission_settings_choose_q_and_state_coverage():
    st = MissionSettings(miss_rate_bound=0.1)
    sc = Scenario.paper().replace(confidence=0.99, coverage="per_interval")
    q = st.misses_for(sc, 18)
    assert st.coverage(sc, 18) == pytest.approx(tolerant_coverage([0.11] * 18, q), abs=1e-14)
    assert st.coverage(sc, 18) >= 0.99**18
    assert MissionSettings(tolerate=5).misses_for(sc, 3) == 2
    assert MissionSettings().coverage(sc, 18) == 0.99**18


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"tolerate": -1}, "tolerate = -1 must be >= 0"),
        ({"miss_rate_bound": 1.0}, "miss_rate_bound = 1.0 is outside the allowed range [0, 1)"),
        ({"miss_rate_bound": -0.1}, "miss_rate_bound = -0.1 is outside the allowed range [0, 1)"),
        ({"interval": "mean"}, "interval = 'mean'"),
        ({"tolerate": 1, "miss_rate_bound": 0.1}, "set one"),
    ],
)
def test_robust_settings_are_validated(settings, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        MissionSettings(**settings)


@pytest.mark.slow
def test_coverage_statement_holds_under_declared_nlos():
    # Monte Carlo of the statement itself: 18 fixed waypoints around a target, NLoS rate 0.1 and
    # the bound set to it. The measured coverage of the tolerant region must reach the stated one;
    # 3,000 trials give a 99% Wilson interval of about +-0.01.
    sc = Scenario.paper().replace(nlos_probability=0.1, nlos_bias_mean_m=10.0)
    target = np.array([500.0, 500.0])
    ang = np.linspace(0, 2 * np.pi, 18, endpoint=False)
    w = target + 70.0 * np.c_[np.cos(ang), np.sin(ang)] * np.linspace(0.5, 2.0, 18)[:, None]
    st = MissionSettings(miss_rate_bound=0.1)
    q = st.misses_for(sc, 18)
    stated = st.coverage(sc, 18)
    rng = np.random.default_rng(8)
    hits = 0
    trials = 3000
    for _ in range(trials):
        ci = confidence_interval(sample_ranges(rng, w, target, sc), sc.altitude_m, sc.interval_level)
        hits += bool(ConfidenceRegion(w, ci.inner_m, ci.outer_m, q).contains(target))
    _, high = stats.binomtest(hits, trials).proportion_ci(0.99, method="wilson")
    assert high >= stated
    # And the paper's region fails there, below its own level^K (docs/robustness.md).
    paper_hits = 0
    for _ in range(500):
        ci = confidence_interval(sample_ranges(rng, w, target, sc), sc.altitude_m, sc.interval_level)
        paper_hits += bool(ConfidenceRegion(w, ci.inner_m, ci.outer_m).contains(target))
    assert paper_hits / 500 < 0.99**18 - 0.1


# --------------------------------------------------------------------------- tolerant geometry
@pytest.mark.slow
def test_tolerant_chebyshev_circle_encloses_dense_samples_and_is_tight():
    rng = np.random.default_rng(12)
    sc = Scenario.paper().replace(nlos_probability=0.2, nlos_bias_mean_m=10.0)
    checked = 0
    for _ in range(6):
        region, _ = random_region(rng, sc, 18)
        for q in (1, 2):
            r = region.tolerating(q)
            circle = chebyshev_circle(r)
            if circle is None:
                continue
            c, radius = np.asarray(circle.center_m), circle.radius_m
            # A dense grid of the circle's box: every point of the region is inside the circle,
            # and the region's points need a circle of nearly the radius (grid step h: the
            # enclosing radius of the grid's region points is within h of the exact one).
            h = radius / 150
            xs = np.arange(c[0] - radius - 2 * h, c[0] + radius + 2 * h, h)
            ys = np.arange(c[1] - radius - 2 * h, c[1] + radius + 2 * h, h)
            grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
            inside = grid[r.contains(grid, tol_m=0.0)]
            assert len(inside)
            assert np.hypot(*(inside - c).T).max() <= radius + 1e-9
            from scipy.spatial import ConvexHull

            from uavloc.region.enclosing import minimum_enclosing_circle

            hull = inside[ConvexHull(inside).vertices]  # the same enclosing circle, fewer points
            origin = hull.mean(axis=0)
            lower = minimum_enclosing_circle([tuple(p) for p in hull - origin])[2]
            assert circle.lower_bound_m - 1e-9 <= radius and lower <= radius + 1e-9
            # Tight up to the grid: a region's tip thinner than the step holds no grid point, so
            # 3% of the radius is allowed beside the step's own 2 sqrt(2) h (the strict test of
            # tightness is Codac's paving, tests/test_codac.py).
            assert radius - lower <= 2 * math.sqrt(2) * h + 0.03 * radius
            checked += 1
    assert checked >= 4


@pytest.mark.slow
def test_exact_planner_fast_and_reference_agree_on_tolerant_regions():
    sc = Scenario.paper().replace(num_waypoints=2, nlos_probability=0.2, nlos_bias_mean_m=10.0)
    st = MissionSettings(tolerate=1)
    fast = fly(sc, make_planner("exact"), 2, st)
    ref = fly(sc, make_planner("exact", solver_path="reference"), 2, st)
    assert [(r.x, r.y) for r in fast.records] == [(r.x, r.y) for r in ref.records]


# --------------------------------------------------------------------------- sessions
def test_session_reports_tolerant_region_statement_and_outliers():
    sc = Scenario.paper().replace(num_waypoints=4, nlos_probability=0.3, nlos_bias_mean_m=50.0)
    st = MissionSettings(miss_rate_bound=0.3, estimator="exact")
    res = fly(sc, make_planner("orbit"), 5, st)
    session = OnlinePlanner(sc, make_planner("orbit"), settings=st, seed=5)
    rng = np.random.default_rng(session.measurement_seed)
    for r in res.records:
        session.add_measurement((r.x, r.y), sample_ranges(rng, np.array([r.x, r.y]), sc.target_m, sc))
    e = session.estimate()
    k = len(res.records)
    q = st.misses_for(sc, k)
    assert e.misses_tolerated == q > 0 and e.coverage == st.coverage(sc, k)
    assert e.interval_miss_bound == pytest.approx(0.31)
    assert len(e.outliers) <= q and set(e.outliers) <= set(range(k))
    region = session.summary.region
    assert region.max_misses == q
    mask = np.ones(k, bool)
    mask[list(e.outliers)] = False
    inside = ConfidenceRegion(region.centers_m[mask], region.inner_m[mask], region.outer_m[mask])
    assert inside.contains(e.estimate_m)  # the estimate lies in every annulus not listed


def test_robust_ml_estimate_resists_a_biased_waypoint():
    sc = Scenario.paper()
    target = np.array([400.0, 300.0])
    ang = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    w = target + 80.0 * np.c_[np.cos(ang), np.sin(ang)]
    session = OnlinePlanner(sc, make_planner("orbit"), settings=MissionSettings(), seed=0)
    robust = OnlinePlanner(sc, make_planner("orbit"), settings=MissionSettings(tolerate=1), seed=0)
    rng = np.random.default_rng(0)
    for i, u in enumerate(w):
        x = sample_ranges(rng, u, target, sc) + (30.0 if i == 0 else 0.0)
        session.add_measurement(u, x)
        robust.add_measurement(u, x)
    err_gauss = float(np.hypot(*(session.ml_estimate() - target)))
    err_robust = float(np.hypot(*(robust.ml_estimate() - target)))
    assert err_robust < 0.5 and err_robust < err_gauss / 5
    stats_ = session.range_stats()
    assert np.array_equal(ml_estimate(stats_, sc, loss="huber"), ml_estimate(stats_, sc, loss="huber"))


# --------------------------------------------------------------------------- command line
class _Result:
    def __init__(self, code, out, err):
        self.returncode, self.stdout, self.stderr = code, out, err


@pytest.fixture
def _run(tmp_path, capsys):
    """The command line in this process: a request file instead of stdin."""

    def run(args, stdin=None):
        if stdin is not None:
            path = tmp_path / "request.json"
            path.write_text(stdin)
            args = [str(path) if a == "-" else a for a in args]
        code = main([str(a) for a in args])
        out, err = capsys.readouterr()
        return _Result(code, out, err)

    return run


def test_chebyshev_tolerant_request_and_its_refusals(_run):
    rng = np.random.default_rng(2)
    sc = Scenario.paper()
    target = np.array([300.0, 300.0])
    ang = np.linspace(0, 2 * np.pi, 8, endpoint=False)
    w = target + 80.0 * np.c_[np.cos(ang), np.sin(ang)]
    ranges = sample_ranges(rng, w, target, sc)
    ranges[3] += 20.0  # one NLoS waypoint
    req = {"waypoints": w.tolist(), "ranges": ranges.tolist(), "tolerate": 1}
    out = _run(["chebyshev", "-"], json.dumps(req))
    assert out.returncode == 0, out.stderr
    answer = json.loads(out.stdout)
    assert answer["misses_tolerated"] == 1 and answer["outliers"] == [3]
    assert answer["coverage"] == pytest.approx(tolerant_coverage([0.01] * 8, 1))
    plain = json.loads(_run(["chebyshev", "-"], json.dumps({**req, "tolerate": 0})).stdout)
    assert plain["empty"] and "misses_tolerated" not in plain
    median = json.loads(_run(["chebyshev", "-"], json.dumps({**req, "interval": "median"})).stdout)
    assert median["outliers"] == [3]
    for bad, words in (
        ({"tolerate": 8}, "whole plane"),
        ({"tolerate": -1}, "tolerate = -1 must be >= 0"),
        ({"miss_rate_bound": 1.0}, "outside the allowed range [0, 1)"),
        ({"interval": "mean"}, "not an interval rule"),
    ):
        res = _run(["chebyshev", "-"], json.dumps({**req, **bad}))
        assert res.returncode == 2 and words in res.stderr and len(res.stderr.strip().splitlines()) == 1
    radii = {"waypoints": [[0, 0], [10, 0]], "inner": [1, 1], "outer": [2, 2], "miss_rate_bound": 0.1}
    res = _run(["chebyshev", "-"], json.dumps(radii))
    assert res.returncode == 2 and 'only to "ranges" requests' in res.stderr


def test_scenario_command_refuses_a_bad_noise_dof(tmp_path, _run):
    cfg = tmp_path / "s.toml"
    cfg.write_text("[scenario]\nnoise_dof = 2\n")
    res = _run(["scenario", "--config", str(cfg)])
    assert res.returncode == 2 and "noise_dof" in res.stderr and len(res.stderr.strip().splitlines()) == 1
    cfg.write_text("[scenario]\nnoise_dof = 3\nnlos_probability = 0.1\n")
    res = _run(["scenario", "--config", str(cfg)])
    assert res.returncode == 0 and "noise_dof = 3.0" in res.stdout and "nlos_probability = 0.1" in res.stdout


def test_plan_stdio_start_takes_robust_mission_settings():
    from uavloc.interfaces.service.server import Server

    sc = Scenario.paper()
    rng = np.random.default_rng(0)
    init = [
        {"waypoint": list(u), "ranges": sample_ranges(rng, np.array(u), sc.target_m, sc).tolist()}
        for u in sc.initial_waypoints_m
    ]
    lines = [
        {"op": "start", "planner": "orbit", "initial": init, "mission": {"tolerate": 1}},
        {"op": "estimate"},
        {"op": "stop"},
        {"op": "start", "planner": "orbit", "initial": init, "mission": {"tolerate": -2}},
    ]
    server = Server(None, io.StringIO())
    answers = [server.handle(json.dumps(x)) for x in lines]
    est = answers[1]
    assert est["ok"] and est["misses_tolerated"] == 1 and isinstance(est["outliers"], list)
    assert est["coverage"] == pytest.approx(tolerant_coverage([0.01] * 3, 1))
    assert not answers[3]["ok"] and "tolerate = -2 must be >= 0" in answers[3]["error"]


def test_tolerate_at_least_k_is_refused_by_the_region_request():
    with pytest.raises(InputError, match="whole plane"):
        from uavloc.interfaces.formats.chebyshev_io import parse_request

        parse_request({"waypoints": [[0, 0], [1, 0]], "inner": [0, 0], "outer": [2, 2], "tolerate": 2})


def test_boundary_arcs_of_tolerant_region_are_not_empty_when_q_is_large():
    r = ConfidenceRegion([[0, 0], [100, 0], [0, 100]], [1, 1, 1], [2, 2, 2], 2)
    assert not boundary_arcs(r).empty  # the union of three disjoint annuli


def test_a_tolerance_of_every_interval_is_refused_wherever_a_mission_starts(tmp_path, _run):
    # q >= K would make the final region the whole plane: refused at the configuration, in the
    # session (plan --stdio, fly, the environment) and at the CLI, before anything flies.
    sc = Scenario.paper().replace(num_waypoints=2)  # K = 3 initial + 2
    words = "so the region would be the whole plane; give tolerate < 5"
    with pytest.raises(ConfigError, match=re.escape(words)):
        RunConfig(sc, MissionSettings(tolerate=5))
    with pytest.raises(ConfigError, match=re.escape(words)):
        OnlinePlanner(sc, make_planner("orbit"), settings=MissionSettings(tolerate=7))
    RunConfig(sc, MissionSettings(tolerate=4))  # K - 1 is allowed
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nnum_waypoints = 2\n[mission]\ntolerate = 5\n")
    res = _run(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "r")])
    assert res.returncode == 2 and words in res.stderr and len(res.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()
    sweep = tmp_path / "s.toml"
    sweep.write_text(
        '[mission]\ntolerate = 5\n[sweep]\nplanners = ["orbit"]\ntargets = 1\nseeds = 1\n'
        "[sweep.grid]\nnum_waypoints = [2, 15]\n"
    )
    res = _run(["sweep", str(sweep), "--db", str(tmp_path / "s.db")])
    assert res.returncode == 2 and "{'num_waypoints': 2}" in res.stderr and words in res.stderr
    assert not (tmp_path / "s.db").exists()


@settings(max_examples=40, deadline=None)
@given(
    h=st.floats(30.0, 200.0),
    m=st.integers(5, 60),
    px=st.floats(-300.0, 1300.0),
    py=st.floats(-300.0, 1300.0),
    seed=st.integers(0, 2**31),
)
def test_the_robust_residuals_jacobian_is_their_derivative(h, m, px, py, seed):
    # The analytic Jacobian the robust estimate hands to least_squares, against central
    # differences: step 1e-3 m gives a truncation error ~1e-6 of the second derivative's scale, far
    # below the 1e-5 relative tolerance, and rounding ~1e-13 / 1e-3.
    from uavloc.estimation import RangeStats, _standard_residuals, _standard_residuals_jacobian

    sc = Scenario.paper().replace(altitude_m=h)
    rng = np.random.default_rng(seed)
    k = 9
    waypoints = rng.uniform(0.0, 1000.0, (k, 2))
    means = np.hypot(np.hypot(*(waypoints - [500.0, 400.0]).T), h) + rng.normal(0.0, 5.0, k)
    stats_ = RangeStats(waypoints, means, np.ones(k), np.full(k, m))
    p = np.array([px, py])
    jac = _standard_residuals_jacobian(p, stats_, sc)
    step = 1e-3
    for axis in range(2):
        e = np.zeros(2)
        e[axis] = step
        ahead, behind = _standard_residuals(p + e, stats_, sc), _standard_residuals(p - e, stats_, sc)
        numeric = (ahead - behind) / (2 * step)
        assert np.allclose(jac[:, axis], numeric, rtol=1e-5, atol=1e-9 * np.abs(jac).max())


def test_the_robust_estimate_is_a_stationary_point_of_its_cost():
    # KKT at an interior optimum: the gradient of sum rho((r / c)^2) vanishes, computed here with
    # scipy's own rho'(z) = 1 / sqrt(1 + z) for soft_l1, independent of least_squares's internals.
    from uavloc.estimation import ROBUST_SCALE, RangeStats, _standard_residuals, _standard_residuals_jacobian

    sc = Scenario.paper().replace(altitude_m=80.0)
    rng = np.random.default_rng(11)
    target = np.array([620.0, 410.0])
    ang = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    w = target + 90.0 * np.c_[np.cos(ang), np.sin(ang)]
    samples = [sample_ranges(rng, u, target, sc) + (25.0 if i in (2, 7) else 0.0) for i, u in enumerate(w)]
    stats_ = RangeStats(w, np.array([x.mean() for x in samples]), np.array([x.std(ddof=1) for x in samples]),
                        np.array([len(x) for x in samples]))  # fmt: skip
    est = ml_estimate(stats_, sc, loss="soft_l1")
    r = _standard_residuals(est, stats_, sc)
    grad = (r / np.sqrt(1.0 + (r / ROBUST_SCALE) ** 2)) @ _standard_residuals_jacobian(est, stats_, sc)
    scale = np.abs(r) @ np.abs(_standard_residuals_jacobian(est, stats_, sc))
    assert np.all(np.abs(grad) <= 1e-6 * scale)
    assert np.hypot(*(est - target)) < 1.0
