"""The batched exact predictions on tolerant regions against the loop they replace, and the reference.

:func:`~uavloc.region.prediction.tolerant_predictions` answers, for many candidate annuli at once,
what the ``exact`` planner used to compute one candidate at a time: the region with the annulus
added (:func:`add_annulus`), its exact circle and its area. Its compiled kernel must give those
calls' answers *to the bit* on the compiled path (the planner's choices, and every stored result
of the robustness study, depend on them), and agree with the numpy reference to the region's
tolerance (``TOL_REL`` of its length scale, as in ``tests/test_kernels.py``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from test_kernels import IDS, SCENARIOS, TOL_REL, scenario_of
from uavloc.region import ConfidenceRegion, add_annulus, area_m2, boundary_arcs, chebyshev_circle
from uavloc.region.prediction import tolerant_predictions
from uavloc.sensing import expected_annulus_m
from uavloc.testing import random_region


def one_by_one(arcs, cand, inner, outer, geometry):
    """The loop the batch replaces: one update, circle and area per candidate."""
    radius, area = [], []
    for u, i, o in zip(cand, inner, outer, strict=True):
        region = add_annulus(arcs, u, float(i), float(o), geometry=geometry)
        circle = chebyshev_circle(region, geometry=geometry)
        radius.append(0.0 if circle is None else circle.radius_m)
        area.append(area_m2(region))
    return np.array(radius), np.array(area)


def cases(params, seed, misses, count=8):
    """Tolerant regions of one scenario with candidate annuli around their last waypoint."""
    sc = scenario_of(*params)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        region, target = random_region(rng, sc, int(rng.integers(misses + 2, 16)))
        arcs = boundary_arcs(region.tolerating(misses), geometry="compiled")
        if arcs.count == 0:
            continue
        cand = region.centers_m[-1] + rng.uniform(-2 * sc.step_m, 2 * sc.step_m, (12, 2))
        hyp = target + rng.normal(0.0, 3.0, 2)
        inner, outer = expected_annulus_m(np.hypot(*(cand - hyp).T), sc, float(rng.normal()))
        out.append((arcs, cand, inner, outer))
    return out


@pytest.mark.parametrize("params", SCENARIOS[:4], ids=IDS[:4])
@pytest.mark.parametrize("misses", [1, 2, 3])
def test_batch_equals_the_loop_to_the_bit_and_the_reference_to_tolerance(params, misses):
    compared = 0
    for arcs, cand, inner, outer in cases(params, 40 + misses, misses):
        batch = tolerant_predictions(arcs, cand, inner, outer, geometry="compiled")
        radius, area = one_by_one(arcs, cand, inner, outer, "compiled")
        np.testing.assert_array_equal(batch.radius_m, radius)  # bit for bit, not at tolerance
        np.testing.assert_array_equal(batch.area_m2, area)
        ref = tolerant_predictions(arcs, cand, inner, outer, geometry="numpy")
        scale = arcs.region.length_scale_m
        np.testing.assert_allclose(batch.radius_m, ref.radius_m, rtol=0, atol=TOL_REL * scale)
        np.testing.assert_allclose(batch.area_m2, ref.area_m2, rtol=1e-9, atol=TOL_REL * scale * scale)
        compared += 1
    assert compared >= 4


def test_degenerate_candidates():
    """An annulus that empties the region, one that repeats an annulus, one with no outer circle."""
    region = ConfidenceRegion.from_annuli(
        [[0, 0], [30, 0], [0, 30], [30, 30]], [10, 12, 14, 9], [25, 26, 28, 24]
    ).tolerating(1)
    arcs = boundary_arcs(region, geometry="compiled")
    assert arcs.count > 0
    cand = np.array([[500.0, 500.0], [30.0, 0.0], [15.0, 15.0], [15.0, 15.0], [-20.0, 5.0]])
    inner = np.array([1.0, 12.0, 0.0, 3.0, 0.0])
    outer = np.array([2.0, 26.0, math.inf, 4.0, 1e-12])
    batch = tolerant_predictions(arcs, cand, inner, outer, geometry="compiled")
    radius, area = one_by_one(arcs, cand, inner, outer, "compiled")
    np.testing.assert_array_equal(batch.radius_m, radius)
    np.testing.assert_array_equal(batch.area_m2, area)
    ref = tolerant_predictions(arcs, cand, inner, outer, geometry="numpy")
    np.testing.assert_allclose(batch.radius_m, ref.radius_m, rtol=0, atol=TOL_REL * region.length_scale_m)
    # unbounded: with one outer radius infinite, nothing bounds the points missing 3 of 4 annuli
    # (they have inner arcs); a candidate without an outer circle leaves them so (inf and inf)
    loose = ConfidenceRegion.from_annuli(
        [[0, 0], [30, 0], [0, 30], [30, 30]], [10, 12, 14, 9], [25, 26, 28, math.inf]
    ).tolerating(3)
    loose_arcs = boundary_arcs(loose, geometry="compiled")
    assert loose_arcs.count > 0 and not loose.is_bounded
    both = tolerant_predictions(loose_arcs, cand[2:4], inner[2:4], outer[2:4], geometry="compiled")
    assert math.isinf(both.radius_m[0]) and math.isinf(both.area_m2[0])
    assert math.isfinite(both.radius_m[1])
    radius, area = one_by_one(loose_arcs, cand[2:4], inner[2:4], outer[2:4], "compiled")
    np.testing.assert_array_equal(both.radius_m, radius)
    np.testing.assert_array_equal(both.area_m2, area)


def test_regions_the_kernel_does_not_take_fall_back_to_the_loop():
    """Paper's-rule regions, and tolerant ones with no arcs, go through the loop on both paths."""
    region = ConfidenceRegion.from_annuli([[0, 0], [100, 0], [0, 100]], [10, 10, 10], [20, 20, 20])
    for misses in (0, 1):
        arcs = boundary_arcs(region.tolerating(misses), geometry="compiled")
        cand, inner, outer = np.array([[5.0, 5.0]]), np.array([0.0]), np.array([30.0])
        batch = tolerant_predictions(arcs, cand, inner, outer, geometry="compiled")
        radius, area = one_by_one(arcs, cand, inner, outer, "compiled")
        np.testing.assert_array_equal(batch.radius_m, radius)
        np.testing.assert_array_equal(batch.area_m2, area)
