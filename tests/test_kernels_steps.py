"""The compiled step-set projection and the batched screening's shared centres, to the bit.

:func:`~uavloc.planners.stepset.project_many` projects the ``exact`` planner's candidates onto the
step set in one compiled call; it must return :func:`project_to_step_set`'s points exactly (the
candidates are the planner's choices), in the area's interior, at its edges and corners, for
points already inside, and for a previous waypoint outside the area. The screening
(:func:`~uavloc.region.prediction.intersect_many`) computes what depends on a candidate's centre
once for all the rows that repeat it: a stack of repeated centres must give what each block gives
on its own, bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from test_kernels import IDS, SCENARIOS, scenario_of
from uavloc.planners.stepset import project_many, project_to_step_set
from uavloc.region import boundary_arcs
from uavloc.region.prediction import _period, intersect_many
from uavloc.sensing import expected_annulus_m
from uavloc.testing import random_region


@pytest.mark.parametrize("params", SCENARIOS[:3], ids=IDS[:3])
def test_projection_equals_the_reference_to_the_bit(params):
    sc = scenario_of(*params)
    lx, ly = sc.area_m
    rng = np.random.default_rng(12)
    for trial in range(200):
        if trial % 4 == 0:  # near an edge or a corner
            prev = np.array([rng.choice([0.0, lx]), rng.uniform(0, ly)])[:: 1 if trial % 8 else -1].copy()
        elif trial % 4 == 1:  # just outside the area
            prev = rng.uniform(-5.0, lx + 5.0, 2)
        else:
            prev = rng.uniform(0.0, lx, 2)
        pts = prev + rng.uniform(-3.0 * sc.step_m, 3.0 * sc.step_m, (24, 2))
        pts[:3] = prev  # hovering
        pts[3] = prev + np.array([sc.step_m, 0.0])  # exactly on the step circle
        if trial % 5 == 0:
            pts = np.round(pts)  # ties between candidates
        fast = project_many(pts, prev, sc, geometry="compiled")
        loop = np.array([project_to_step_set(p, prev, sc) for p in pts])
        np.testing.assert_array_equal(fast, loop)
        np.testing.assert_array_equal(project_many(pts, prev, sc, geometry="numpy"), loop)


def test_period_of_stacked_centres():
    a = np.arange(10.0).reshape(5, 2)
    assert _period(np.tile(a, (3, 1))) == 5
    assert _period(a) == 5
    assert _period(np.vstack([a, a[:3]])) == 8  # not a whole number of repeats
    assert _period(np.zeros((4, 2))) == 1


@pytest.mark.parametrize("params", SCENARIOS[:3], ids=IDS[:3])
def test_screening_of_repeated_centres_equals_each_block(params):
    sc = scenario_of(*params)
    rng = np.random.default_rng(31)
    compared = 0
    for _ in range(8):
        region, target = random_region(rng, sc, int(rng.integers(3, 18)))
        arcs = boundary_arcs(region, geometry="compiled")
        if arcs.count == 0 or float(np.min(arcs.radii_m)) <= region.tolerance_m:
            continue
        cand = region.centers_m[-1] + rng.uniform(-sc.step_m, sc.step_m, (11, 2))
        blocks = []
        for offset in (-1.5, 0.0, 1.5):
            hyp = target + rng.normal(0.0, 2.0, 2)
            blocks.append(expected_annulus_m(np.hypot(*(cand - hyp).T), sc, offset))
        stacked = intersect_many(
            arcs,
            np.tile(cand, (3, 1)),
            np.concatenate([b[0] for b in blocks]),
            np.concatenate([b[1] for b in blocks]),
            geometry="compiled",
        )
        for i, (inner, outer) in enumerate(blocks):
            alone = intersect_many(arcs, cand, inner, outer, geometry="compiled")
            np.testing.assert_array_equal(stacked.radius_m[i * 11 : (i + 1) * 11], alone.radius_m)
            np.testing.assert_array_equal(stacked.area_m2[i * 11 : (i + 1) * 11], alone.area_m2)
        compared += 1
    assert compared >= 4
