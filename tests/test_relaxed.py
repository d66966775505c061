"""The relaxed circle (16): fast path vs the paper's SDP vs the dual (17), known optima, KKT."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from conftest import paper_regions
from test_exact import _rotate, small_regions
from uavloc.region import ConfidenceRegion, chebyshev_circle, relaxed_dual, relaxed_fast, relaxed_sdp
from uavloc.region.relaxed import dual_objective, relaxed_circle

# Agreement required of the fast path: 1e-6 relative on the radius, 1e-6 of the radius on the centre.
# The refined SDP/dual reach ~1e-10 and ~1e-8 (Clarabel at 1e-10 tolerances), the fast path is
# exact to rounding, so 1e-6 leaves a wide margin.
RTOL = 1e-6


# The dual's centre sum (phi - omega) u / t multiplies the weights' solver error (~1e-10) by
# |u - s| / R, up to ~1e3 late in a mission: it is held to 1e-4 of the radius.
DUAL_CENTER_RTOL = 1e-4


def _agree(a, b, center_rtol=RTOL):
    assert a.status == b.status
    if a.ok:
        assert b.radius_m == pytest.approx(a.radius_m, rel=RTOL)
        assert math.dist(a.center_m, b.center_m) <= center_rtol * max(a.radius_m, 1e-9)


def test_known_optima():
    disk = ConfidenceRegion.from_annuli([[2.0, 1.0]], [0.0], [4.0])
    ring = ConfidenceRegion.from_annuli([[2.0, 1.0]], [3.0], [4.0])
    r, d = 5.0, 6.0
    lens = ConfidenceRegion.from_annuli([[0.0, 0.0], [d, 0.0]], [0.0, 0.0], [r, r])
    for solver in (relaxed_fast, relaxed_sdp, relaxed_dual):
        for region, center, radius in (
            (disk, (2, 1), 4.0),
            (ring, (2, 1), 4.0),
            (lens, (3, 0), math.sqrt(r * r - d * d / 4)),
        ):
            sol = solver(region)
            assert sol.ok, (solver, sol.status)
            assert sol.radius_m == pytest.approx(radius, rel=1e-7)
            assert math.dist(sol.center_m, center) <= 1e-6 * radius


def test_unequal_lens_is_tight_and_three_disks_are_loose():
    # Two disks: the relaxation is exact (the optimum lies on the radical axis, at the half chord).
    lens = ConfidenceRegion.from_annuli([[0.0, 0.0], [4.0, 0.0]], [0.0, 0.0], [5.0, 3.0])
    assert relaxed_fast(lens).radius_m == pytest.approx(chebyshev_circle(lens).radius_m, rel=1e-12)
    # An inner bound makes the true region smaller than the relaxed one.
    cut = lens.with_annulus([4.0, 4.0], 3.5, 10.0)
    assert relaxed_fast(cut).radius_m > chebyshev_circle(cut).radius_m * 1.01


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_fast_sdp_dual_agree_on_paper_model_regions(seed):
    for region, _ in paper_regions(seed, 12):
        fast, sdp, dual = relaxed_fast(region), relaxed_sdp(region), relaxed_dual(region)
        _agree(fast, sdp)
        _agree(fast, dual, DUAL_CENTER_RTOL)
        if fast.ok:
            # primal = dual: the SDP's optimal value equals the dual's (strong duality)
            assert dual.radius_m**2 == pytest.approx(sdp.radius_m**2, rel=1e-6)
            assert dual.t == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("seed", [21, 22])
def test_fast_path_kkt_certificate(seed):
    """The fast path's weights are dual feasible and their dual value equals its primal value."""
    checked = 0
    for region, _ in paper_regions(seed, 40):
        sol = relaxed_fast(region)
        if not sol.ok:
            continue
        checked += 1
        phi, omega = sol.phi, sol.omega
        assert np.all(phi >= 0) and np.all(omega >= 0)
        assert phi.sum() - omega.sum() == pytest.approx(1.0, abs=1e-9)  # t = 1
        # centre formula: s = sum (phi - omega) u / t
        center = region.centers_m.T @ (phi - omega)
        assert math.dist(center, sol.center_m) <= 1e-7 * region.length_scale_m
        # weak duality makes any dual-feasible value an upper bound; equality certifies optimality
        assert dual_objective(region, phi, omega, 1.0) == pytest.approx(
            sol.radius_m**2, rel=1e-8, abs=1e-9 * region.length_scale_m**2
        )
        # primal feasibility of (s, w) in (13) and complementary slackness
        s = np.asarray(sol.center_m)
        lin = (
            np.einsum("ij,ij->i", region.centers_m, region.centers_m) - 2 * region.centers_m @ s + sol.trace_w
        )
        tol = 1e-9 * region.length_scale_m**2
        assert np.all(lin <= region.outer_m**2 + tol) and np.all(lin >= region.inner_m**2 - tol)
        assert np.all(phi * (region.outer_m**2 - lin) <= tol)
        assert np.all(omega * (lin - region.inner_m**2) <= tol)
    assert checked >= 30


def test_sdp_multipliers_are_the_dual_weights():
    checked = 0
    for region, _ in paper_regions(31, 6, sizes=(6, 18)):
        sdp, fast = relaxed_sdp(region), relaxed_fast(region)
        if not fast.ok:
            continue
        checked += 1
        assert np.allclose(sdp.phi, fast.phi, atol=1e-5) and np.allclose(sdp.omega, fast.omega, atol=1e-5)
        assert sdp.t == pytest.approx(1.0, abs=1e-6)
        assert np.trace(sdp.cov_m2) == pytest.approx(sdp.radius_m**2, rel=1e-5)
    assert checked >= 4


def test_infeasible_and_unbounded():
    far = ConfidenceRegion.from_annuli([[0.0, 0.0], [10.0, 0.0]], [0.0, 0.0], [3.0, 3.0])
    for solver in (relaxed_fast, relaxed_sdp, relaxed_dual):
        sol = solver(far)
        assert sol.status == "infeasible" and sol.center_m is None and math.isnan(sol.radius_m)
    open_ring = ConfidenceRegion.from_annuli([[0.0, 0.0]], [2.0], [np.inf])
    assert relaxed_fast(open_ring).status == "unbounded"
    with pytest.raises(ValueError, match="unknown relaxed method"):
        relaxed_circle(far, "newton")


@pytest.mark.parametrize("seed", [41, 42])
def test_relaxed_radius_bounds_the_exact_radius(seed):
    for region, _ in paper_regions(seed, 40):
        exact, relaxed = chebyshev_circle(region), relaxed_fast(region)
        if exact is not None:
            assert relaxed.ok  # S non-empty implies the relaxed set is non-empty
            assert relaxed.radius_m >= exact.radius_m * (1 - 1e-9)


@given(small_regions(), st.floats(0, 2 * math.pi), st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))
def test_fast_path_invariant_under_rigid_motion_and_bounds_exact(region, angle, dx, dy):
    moved, rot = _rotate(region, angle, np.array([dx, dy]))
    a, b = relaxed_fast(region), relaxed_fast(moved)
    assert a.status == b.status or min(a.radius_m, b.radius_m) < 1e-6
    if a.ok and b.ok:
        assert b.radius_m == pytest.approx(a.radius_m, rel=1e-7, abs=1e-6)
        assert np.asarray(b.center_m) == pytest.approx(rot @ np.asarray(a.center_m) + [dx, dy], abs=1e-5)
        exact = chebyshev_circle(region)
        if exact is not None:
            assert a.radius_m >= exact.radius_m * (1 - 1e-9) - 1e-9


def test_radii_spanning_six_orders_of_magnitude():
    """A far annulus of 1e7 m beside 8 m disks: the binding constraints are resolved at the
    scale of the smallest disk. True R = sqrt(14): the radical centre (5, 5) of the three disks
    gives R^2 = 64 - 50."""
    region = ConfidenceRegion.from_annuli([[0, 0], [10, 0], [0, 10], [5e6, 0]], [0, 0, 0, 0], [8, 8, 8, 1e7])
    small = ConfidenceRegion.from_annuli([[0, 0], [10, 0], [0, 10]], [0, 0, 0], [8, 8, 8])
    expected = relaxed_fast(small).radius_m
    assert expected == pytest.approx(math.sqrt(14.0), rel=1e-12)
    assert relaxed_fast(region).radius_m == pytest.approx(expected, rel=1e-9)
    assert relaxed_dual(region).radius_m == pytest.approx(expected, rel=1e-5)
