"""The area grid's likelihood terms kept between a mission's estimates give the same bits.

:func:`uavloc.estimation.ml_estimate` keeps, on the compiled path, the terms of earlier waypoints
on its area grid (``_AreaTerms``) and computes only the new waypoint's. The values must be those
of one full evaluation to the bit (the estimate's grid starts, and every stored result, depend on
them), for a growing mission, a hover (the same waypoint twice), a mission restarted with other
measurements, and another altitude.
"""

from __future__ import annotations

import numpy as np

from uavloc import estimation as est
from uavloc.estimation import RangeStats, ml_estimate, negative_log_likelihood
from uavloc.scenario import Scenario


def growing_missions(seed: int, count: int):
    """``(scenario, stats)`` of every prefix of ``count`` random missions, in flight order."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        sc = Scenario.paper().replace(altitude_m=float(rng.uniform(50, 150)))
        target = rng.uniform(0, 1000, 2)
        rows: list[tuple[np.ndarray, float, float, int]] = []
        for k in range(int(rng.integers(2, 20))):
            hover = k > 0 and rng.random() < 0.15
            u = rows[-1][0].copy() if hover else rng.uniform(0, 1000, 2)
            d = float(np.sqrt(sc.altitude_m**2 + np.sum((u - target) ** 2)))
            s = d + rng.normal(0.0, 1e-6 * d * d, 11)
            rows.append((u, float(s.mean()), float(s.std(ddof=1)), 11))
            u_all, mean, std, m = zip(*rows, strict=True)
            yield sc, RangeStats(np.array(u_all), np.array(mean), np.array(std), np.array(m))


def test_kept_terms_give_the_full_evaluation_bit_for_bit():
    compared = 0
    for sc, stats in growing_missions(seed=8, count=12):
        lx, ly = sc.area_m
        area = est._area_grid(lx, ly, 25.0)
        kept = est._area_values(area, (lx, ly, 25.0), stats, sc)
        full = negative_log_likelihood(area, stats, sc, geometry="compiled")
        np.testing.assert_array_equal(kept, full)
        compared += 1
    assert compared > 30


def test_estimates_do_not_depend_on_what_was_kept():
    """The same statistics estimated after another mission, or afresh, give the same point."""
    missions = list(growing_missions(seed=9, count=3))
    first = [ml_estimate(stats, sc, geometry="compiled") for sc, stats in missions]
    est._AREA_TERMS.key = None  # forget what was kept
    again = [ml_estimate(stats, sc, geometry="compiled") for sc, stats in reversed(missions)]
    for a, b in zip(first, reversed(again), strict=True):
        np.testing.assert_array_equal(a, b)
    reference = [ml_estimate(stats, sc, geometry="numpy") for sc, stats in missions[-3:]]
    for a, b in zip(first[-3:], reference, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-6)  # Newton's stopping tolerance
