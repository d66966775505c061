"""The compiled kernels against the numpy reference: same results on many regions, degenerate ones too.

Every comparison runs the same function twice on the same input, once with ``geometry="compiled"``
and once with ``geometry="numpy"``. The kernels repeat the reference's operations in the same
order, so most answers agree to the last bit; the tolerances below allow what rounding may still
change and nothing more:

* lengths (radii, centres, distances) within ``TOL_REL`` = 1e-9 of the region's length scale (its
  largest radius or spread): the geometry's own tolerance (``ConfidenceRegion.tolerance_m``), at
  which two answers cannot be told apart by the region's membership test;
* areas within 1e-9 of the scale squared; a status (empty, optimal, infeasible) exactly;
* the ML estimate within 1e-6 m: Newton stops when a step no longer changes the likelihood by
  1e-10, a position change of about 1e-6 m at the curvature of a thin annulus.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from uavloc.estimation import RangeStats, ml_estimate, negative_log_likelihood
from uavloc.kernels import ENV_VAR, check_geometry, compiled, geometry, using_geometry
from uavloc.region import (
    ConfidenceRegion,
    add_annulus,
    area_m2,
    boundary_arcs,
    chebyshev_circle,
    farthest_point,
    project_by_sampling,
    relaxed_fast,
)
from uavloc.region.prediction import exact_predictions, intersect_many
from uavloc.scenario import Scenario
from uavloc.sensing import expected_annulus_m, sample_ranges
from uavloc.testing import random_flight, random_region

TOL_REL = 1e-9

# numba is a dependency: without it every "compiled" call below would silently run numpy
assert compiled("compiled"), "the compiled kernels are not available"

#: Scenarios other than Table I: altitude (m), confidence level, samples per waypoint, noise scale.
SCENARIOS = [
    (50.0, 0.9, 11, 0.5),
    (50.0, 0.99, 41, 2.0),
    (150.0, 0.9, 41, 1.0),
    (150.0, 0.99, 11, 2.0),
    (80.0, 0.95, 21, 0.7),
    (120.0, 0.97, 31, 1.5),
]
IDS = [f"h{h:g}-a{a:g}-m{m}-x{s:g}" for h, a, m, s in SCENARIOS]


def scenario_of(h: float, alpha: float, m: int, noise: float) -> Scenario:
    """The scenario with the range noise std scaled by ``noise`` (eta grows as 1 / sqrt(P))."""
    paper = Scenario.paper()
    return paper.replace(
        altitude_m=h,
        confidence=alpha,
        samples_per_waypoint=m,
        transmit_power_w=paper.transmit_power_w / noise**2,
    )


def regions_of(params, seed: int, count: int, sizes=(2, 30)) -> list[ConfidenceRegion]:
    rng = np.random.default_rng(seed)
    sc = scenario_of(*params)
    return [random_region(rng, sc, int(rng.integers(sizes[0], sizes[1] + 1)))[0] for _ in range(count)]


def fresh(region: ConfidenceRegion) -> ConfidenceRegion:
    """The same region without cached state, so each path computes everything itself."""
    return ConfidenceRegion(region.centers_m, region.inner_m, region.outer_m, region.max_misses)


def _fields(arcs, keep):
    return tuple(
        getattr(arcs, name)[keep] for name in ("centers_m", "radii_m", "outer", "annulus", "endpoints_m")
    )


def _in_region(region: ConfidenceRegion, points: np.ndarray, tol: float) -> bool:
    """Whether every point lies in the region to ``tol``: at most ``max_misses`` annuli missed."""
    d = np.hypot(*(points[:, None, :] - region.centers_m[None, :, :]).transpose(2, 0, 1))
    missed = (d < region.inner_m - tol) | (d > region.outer_m + tol)
    return bool(np.all(missed.sum(axis=1) <= region.max_misses))


def assert_same_arcs(region: ConfidenceRegion) -> None:
    a, b = boundary_arcs(fresh(region), geometry="compiled"), boundary_arcs(fresh(region), geometry="numpy")
    tol = TOL_REL * region.length_scale_m
    if a.count != b.count and a.count and b.count and not (a.span_rad.any() or b.span_rad.any()):
        # A region that is one point (circles meeting there) is described by zero-length arcs,
        # one per circle through it; rounding decides which circles count as passing through it,
        # so only the point is compared.
        pa, pb = a.endpoints_m.reshape(-1, 2), b.endpoints_m.reshape(-1, 2)
        assert np.max(np.hypot(*(pa[:, None, :] - pb[None, :, :]).T)) <= tol
        return
    # Where a circle only touches the region, rounding (numpy's and LLVM's sin, cos and hypot
    # differ by ulps) decides whether the tangency is kept as a zero-length arc: such an arc is a
    # point of the region either way, so one that only one path reports must lie in the region.
    # Every arc of positive length is the same on both paths.
    long_a, long_b = a.span_rad * a.radii_m > tol, b.span_rad * b.radii_m > tol
    if a.count != b.count:
        for arcs, long in ((a, long_a), (b, long_b)):
            assert _in_region(region, arcs.endpoints_m[~long].reshape(-1, 2), tol)
        a_fields, b_fields = _fields(a, long_a), _fields(b, long_b)
    else:
        everything = np.ones(a.count, dtype=bool)
        a_fields, b_fields = _fields(a, everything), _fields(b, everything)
    centers_a, radii_a, outer_a, annulus_a, ends_a = a_fields
    centers_b, radii_b, outer_b, annulus_b, ends_b = b_fields
    assert len(radii_a) == len(radii_b)
    np.testing.assert_allclose(centers_a, centers_b, rtol=0, atol=tol)
    np.testing.assert_allclose(radii_a, radii_b, rtol=0, atol=tol)
    np.testing.assert_array_equal(outer_a, outer_b)
    np.testing.assert_array_equal(annulus_a, annulus_b)
    # angles: the arc endpoints, compared as points (an angle near 0 may come out near 2 pi)
    np.testing.assert_allclose(ends_a, ends_b, rtol=0, atol=tol)


def assert_same_circle(region: ConfidenceRegion) -> None:
    a = chebyshev_circle(fresh(region), geometry="compiled")
    b = chebyshev_circle(fresh(region), geometry="numpy")
    tol = TOL_REL * region.length_scale_m
    if (a is None) != (b is None):
        # Circles that only touch (zero-width annuli meeting at a point) leave a region of one
        # point, or none: rounding decides. Then the other path's region is that point.
        point = a if b is None else b
        assert point.radius_m <= tol and _in_region(region, np.array([point.center_m]), tol)
        return
    if a is None:
        return
    if math.isinf(b.radius_m):
        assert math.isinf(a.radius_m)
        return
    assert abs(a.radius_m - b.radius_m) <= tol
    assert abs(a.lower_bound_m - b.lower_bound_m) <= tol
    assert math.dist(a.center_m, b.center_m) <= tol


def assert_same_relaxed(region: ConfidenceRegion) -> None:
    a = relaxed_fast(fresh(region), geometry="compiled")
    b = relaxed_fast(fresh(region), geometry="numpy")
    assert a.status == b.status
    if not b.ok:
        return
    if math.isinf(b.radius_m):
        assert math.isinf(a.radius_m)
        return
    tol = TOL_REL * region.length_scale_m
    assert abs(a.radius_m - b.radius_m) <= tol
    assert math.dist(a.center_m, b.center_m) <= tol
    # the dual weights certify the same optimum (they may differ where the optimum is degenerate)
    np.testing.assert_allclose(a.phi.sum() + a.omega.sum(), b.phi.sum() + b.omega.sum(), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("params", SCENARIOS, ids=IDS)
def test_arcs_and_circles_agree_on_regions_of_held_out_scenarios(params):
    regions = regions_of(params, seed=hash(params) % 2**32, count=25)
    statuses = set()
    for region in regions:
        assert_same_arcs(region)
        assert_same_circle(region)
        assert_same_relaxed(region)
        statuses.add(relaxed_fast(region, geometry="numpy").status)
    assert "optimal" in statuses  # the regions exercise the solves, not only the shortcuts


@pytest.mark.parametrize("params", SCENARIOS[:3], ids=IDS[:3])
@pytest.mark.parametrize("misses", [1, 2])
def test_tolerant_regions_agree(params, misses):
    for region in regions_of(params, seed=17 + misses, count=12, sizes=(3, 14)):
        tolerant = region.tolerating(misses)
        assert_same_arcs(tolerant)
        assert_same_circle(tolerant)
        assert farthest_agrees(tolerant, region.centers_m[-1])


def farthest_agrees(region: ConfidenceRegion, point) -> bool:
    a = farthest_point(fresh(region), point, geometry="compiled")
    b = farthest_point(fresh(region), point, geometry="numpy")
    if a is None or b is None:
        return a is None and b is None
    if math.isinf(b[1]):
        return math.isinf(a[1])
    tol = TOL_REL * region.length_scale_m
    return abs(a[1] - b[1]) <= tol and bool(np.all(np.abs(a[0] - b[0]) <= tol))


def degenerate_regions() -> dict[str, ConfidenceRegion]:
    """Regions at the edges of the construction, each named by what makes it special."""
    inf = math.inf
    return {
        # the smallest outer radius is 0: the point under that waypoint, which the others contain
        "point": ConfidenceRegion.from_annuli([[0, 0], [30, 0], [0, 40]], [0, 20, 30], [0, 40, 50]),
        # a point outside one other annulus: empty
        "point-outside": ConfidenceRegion.from_annuli([[0, 0], [30, 0]], [0, 40], [0, 50]),
        "disjoint": ConfidenceRegion.from_annuli([[0, 0], [100, 0]], [10, 10], [20, 20]),
        "nested-hole": ConfidenceRegion.from_annuli([[0, 0], [0, 0]], [0, 30], [20, 40]),
        "unbounded": ConfidenceRegion.from_annuli([[0, 0], [10, 0]], [5, 5], [inf, inf]),
        "one-unbounded": ConfidenceRegion.from_annuli([[0, 0], [10, 0]], [5, 5], [inf, 30]),
        "single-annulus": ConfidenceRegion.from_annuli([[3, 4]], [1.0], [2.0]),
        "single-disk": ConfidenceRegion.from_annuli([[3, 4]], [0.0], [2.0]),
        "duplicates": ConfidenceRegion.from_annuli(
            [[0, 0], [0, 0], [8, 0], [8, 0]], [3, 3, 2, 2], [10, 10, 9, 9]
        ),
        # coincident circles of different annuli: one's outer circle is another's inner circle
        "shared-circle": ConfidenceRegion.from_annuli([[0, 0], [0, 0], [12, 0]], [5, 10, 0], [10, 15, 20]),
        "concentric": ConfidenceRegion.from_annuli([[5, 5], [5, 5], [5, 5]], [1, 2, 3], [6, 7, 8]),
        # two circles tangent from outside: the region is (within the tolerance) one point
        "tangent": ConfidenceRegion.from_annuli([[0, 0], [20, 0]], [0, 0], [10, 10]),
        "lens": ConfidenceRegion.from_annuli([[0, 0], [6, 0]], [0, 0], [5, 5]),
        "far-away": ConfidenceRegion.from_annuli(
            [[1e5, 1e5], [1e5 + 300, 1e5], [1e5, 1e5 + 300]], [250, 250, 250], [260, 260, 260]
        ),
        "no-annuli": ConfidenceRegion.from_annuli(np.zeros((0, 2)), [], []),
    }


@pytest.mark.parametrize("name", list(degenerate_regions()))
@pytest.mark.parametrize("misses", [0, 1])
def test_degenerate_regions_agree(name, misses):
    region = degenerate_regions()[name].tolerating(misses)
    assert_same_arcs(region)
    assert_same_circle(region)
    if misses == 0:
        assert_same_relaxed(region)
    assert farthest_agrees(region, [1.0, 2.0])


def annuli_about(target, centers, widths, shrink):
    """Annuli of the given centres that contain ``target`` unless ``shrink`` pulls them off it."""
    d = np.hypot(*(np.asarray(centers) - target).T)
    inner = np.maximum(d - widths + shrink, 0.0)
    outer = np.maximum(d + widths + shrink, inner)
    return ConfidenceRegion(np.asarray(centers, dtype=float), inner, outer)


@given(
    centers=st.lists(
        st.tuples(st.floats(-500, 500), st.floats(-500, 500)), min_size=1, max_size=12, unique=True
    ),
    width=st.floats(0.5, 80.0),
    shrink=st.floats(-20.0, 20.0),
    misses=st.integers(0, 2),
    grid=st.booleans(),
)
def test_random_annuli_agree(centers, width, shrink, misses, grid):
    c = np.array(centers)
    if grid:  # centres on a 25 m grid: coincident and collinear configurations are common
        c = np.round(c / 25.0) * 25.0
    region = annuli_about(np.array([3.0, -7.0]), c, np.full(len(c), width), shrink).tolerating(misses)
    assert_same_arcs(region)
    assert_same_circle(region)
    if misses == 0:
        assert_same_relaxed(region)


@pytest.mark.parametrize("params", SCENARIOS[:4], ids=IDS[:4])
def test_updates_and_predictions_agree(params):
    sc = scenario_of(*params)
    rng = np.random.default_rng(91)
    compared = 0
    for region in regions_of(params, seed=5, count=12, sizes=(3, 18)):
        arcs = boundary_arcs(region, geometry="numpy")
        if arcs.count == 0 or float(np.min(arcs.radii_m)) <= 0.0:
            continue
        cand = region.centers_m[-1] + rng.uniform(-sc.step_m, sc.step_m, (24, 2))
        target = arcs.centers_m[0] + arcs.radii_m[0] * np.array(
            [math.cos(arcs.start_rad[0]), math.sin(arcs.start_rad[0])]
        )
        inner, outer = expected_annulus_m(np.hypot(*(cand - target).T), sc)
        tol = TOL_REL * region.length_scale_m
        for geo_a, geo_b in [("compiled", "numpy")]:
            a = exact_predictions(arcs, cand, inner, outer, geometry=geo_a)
            b = exact_predictions(arcs, cand, inner, outer, geometry=geo_b)
            np.testing.assert_allclose(a.radius_m, b.radius_m, rtol=0, atol=tol)
            np.testing.assert_allclose(a.area_m2, b.area_m2, rtol=1e-9, atol=tol * region.length_scale_m)
            a = intersect_many(arcs, cand, inner, outer, geometry=geo_a)
            b = intersect_many(arcs, cand, inner, outer, geometry=geo_b)
            np.testing.assert_allclose(a.radius_m, b.radius_m, rtol=0, atol=tol)
            np.testing.assert_allclose(a.area_m2, b.area_m2, rtol=1e-9, atol=tol * region.length_scale_m)
        for u, i, o in zip(cand[:8], inner[:8], outer[:8], strict=True):  # the O(K) update itself
            ua = add_annulus(arcs, u, float(i), float(o), geometry="compiled")
            ub = add_annulus(arcs, u, float(i), float(o), geometry="numpy")
            assert ua.count == ub.count
            np.testing.assert_allclose(ua.endpoints_m, ub.endpoints_m, rtol=0, atol=tol)
            np.testing.assert_array_equal(ua.annulus, ub.annulus)
            assert abs(area_m2(ua) - area_m2(ub)) <= tol * region.length_scale_m
        compared += 1
    assert compared >= 4


@pytest.mark.parametrize("params", SCENARIOS[:4], ids=IDS[:4])
def test_relaxed_projection_agrees(params):
    for region in regions_of(params, seed=23, count=10, sizes=(3, 20)):
        point = region.centers_m[-1]
        a = b = None
        for path in ("compiled", "numpy"):
            with using_geometry(path):
                out = project_by_sampling(fresh(region), point, np.random.default_rng(4))
            a, b = (out, b) if path == "compiled" else (a, out)
        assert a.status == b.status
        if b.point_m is not None:
            # the same mean and spread feed the same seeded draws
            np.testing.assert_allclose(a.point_m, b.point_m, rtol=0, atol=TOL_REL * region.length_scale_m)


@pytest.mark.parametrize("params", SCENARIOS, ids=IDS)
def test_ml_scoring_agrees(params):
    sc = scenario_of(*params)
    rng = np.random.default_rng(77)
    for _ in range(4):
        target = rng.uniform(0.0, 1.0, 2) * np.asarray(sc.area_m)
        flight = random_flight(rng, sc, int(rng.integers(3, 25)), target)
        samples = sample_ranges(rng, flight, target, sc)
        stats = RangeStats(
            flight,
            samples.mean(axis=1),
            samples.std(axis=1, ddof=1),
            np.full(len(flight), sc.samples_per_waypoint),
        )
        grid = rng.uniform(-100.0, 1100.0, (300, 2))
        a = negative_log_likelihood(grid, stats, sc, geometry="compiled")
        b = negative_log_likelihood(grid, stats, sc, geometry="numpy")
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=0)
        ea = ml_estimate(stats, sc, geometry="compiled")
        eb = ml_estimate(stats, sc, geometry="numpy")
        assert math.dist(ea, eb) <= 1e-6


def test_the_switch(monkeypatch):
    assert check_geometry("numpy") == "numpy"
    with pytest.raises(Exception, match="geometry path 'fast' must be one of compiled, numpy"):
        check_geometry("fast")
    before = geometry()
    with using_geometry("numpy"):
        assert geometry() == "numpy"
    assert geometry() == before
    assert ENV_VAR == "UAVLOC_GEOMETRY"


def test_the_cache_falls_back_to_a_writable_directory(monkeypatch, tmp_path):
    from uavloc.kernels import _jit

    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    unwritable = blocker / "cache"  # mkdir fails under a regular file, even for root
    monkeypatch.setattr(_jit, "cache_candidates", lambda: [unwritable, tmp_path / "home-cache"])
    assert _jit.find_cache_dir() == tmp_path / "home-cache" / _jit.STAMP
    monkeypatch.setattr(_jit, "cache_candidates", lambda: [unwritable])
    assert _jit.find_cache_dir() is None  # then the kernels compile in each process, uncached


def test_the_cache_candidates(monkeypatch, tmp_path):
    from uavloc.kernels import _jit

    monkeypatch.setenv("UAVLOC_KERNEL_CACHE", str(tmp_path))
    assert _jit.cache_candidates() == [tmp_path]
    monkeypatch.setenv("UAVLOC_KERNEL_CACHE", "")
    assert _jit.cache_candidates() == []
    monkeypatch.delenv("UAVLOC_KERNEL_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    candidates = _jit.cache_candidates()
    assert candidates[0].parent.name == "kernels"  # the package's own __pycache__ first
    assert candidates[1] == tmp_path / "uavloc" / "kernels"
    assert len(_jit.STAMP) == 20


def test_an_unknown_geometry_is_one_line_and_exit_2():
    import os
    import subprocess
    import sys
    from pathlib import Path

    region = Path(__file__).resolve().parents[1] / "examples" / "region.json"
    out = subprocess.run(
        [sys.executable, "-m", "uavloc", "chebyshev", str(region)],
        capture_output=True,
        text=True,
        env={**os.environ, "UAVLOC_GEOMETRY": "fast"},
    )
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == ["error: geometry path 'fast' must be one of compiled, numpy"]
