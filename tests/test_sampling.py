"""The paper's SDP + Gaussian-sampling recoveries, against their exact counterparts."""

import numpy as np

from conftest import paper_regions
from uavloc.region import (
    ConfidenceRegion,
    extreme_point_by_sampling,
    farthest_point,
    is_empty,
    project,
    project_by_sampling,
    relaxed_fast,
    relaxed_sdp,
)


def test_projection_by_sampling_is_seeded_feasible_and_never_beats_exact():
    count = 0
    for region, target in paper_regions(51, 8, sizes=(3, 12)):
        if is_empty(region):
            continue
        point = target + np.array([80.0, -60.0])
        a = project_by_sampling(region, point, np.random.default_rng(5))
        b = project_by_sampling(region, point, np.random.default_rng(5))
        assert np.array_equal(a.point_m, b.point_m)
        _exact_q, exact_d = project(region, point)
        if a.in_region:
            count += 1
            assert region.contains(a.point_m)
            # Membership allows region.tolerance_m of slack on every radius, so a point may be that
            # much outside; at an acute vertex of two constraints that is a few times more.
            assert np.hypot(*(a.point_m - point)) >= exact_d - 10 * region.tolerance_m
    assert count > 0


def test_projection_by_sampling_returns_inside_point_itself():
    disk = ConfidenceRegion.from_annuli([[0.0, 0.0], [1.0, 0.0]], [0.0, 0.0], [3.0, 3.0])
    res = project_by_sampling(disk, [0.5, 0.2], np.random.default_rng(0))
    assert res.in_region and np.allclose(res.point_m, [0.5, 0.2], atol=1e-5)


def test_extreme_point_by_sampling_is_dominated_by_the_exact_farthest_point():
    checked = 0
    for region, _ in paper_regions(52, 8, sizes=(3, 12)):
        for relaxed in (relaxed_fast(region), relaxed_sdp(region)):
            if not relaxed.ok:
                continue
            checked += 1
            res = extreme_point_by_sampling(region, relaxed, np.random.default_rng(1), num_samples=500)
            _, far = farthest_point(region, relaxed.center_m)
            if res.in_region:
                assert np.hypot(*(res.point_m - relaxed.center_m)) <= far + 1e-9 * region.length_scale_m
            else:
                assert res.feasible_samples == 0
    assert checked >= 10
