"""Synthetic confidence regions of the paper's model, for tests, benchmarks and examples.

A region is made the way a mission makes it: the scenario's initial waypoints, then steps of at
most ``V_max * Delta_f`` inside the area, each waypoint measured with the range model (3)-(4)
and turned into an annulus by the t interval (8).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from uavloc.region import ConfidenceRegion
from uavloc.scenario import Scenario
from uavloc.sensing import confidence_interval, sample_ranges


def measure_region(
    rng: np.random.Generator, waypoints_m: ArrayLike, target_m: ArrayLike, scenario: Scenario
) -> ConfidenceRegion:
    """Measure ``M`` ranges at each waypoint and return the region of their annuli."""
    w = np.asarray(waypoints_m, dtype=float).reshape(-1, 2)
    ci = confidence_interval(
        sample_ranges(rng, w, target_m, scenario), scenario.altitude_m, scenario.interval_level
    )
    return ConfidenceRegion(w, ci.inner_m, ci.outer_m)


def random_flight(
    rng: np.random.Generator, scenario: Scenario, num_waypoints: int, target_m: ArrayLike, toward: float = 0.5
) -> np.ndarray:
    """Return ``num_waypoints`` ground positions: the initial waypoints, then random feasible steps.

    Each step goes straight toward the target with probability ``toward`` (a full step, or onto
    it), else in a uniformly random direction with a uniformly random length; it is clipped to the
    area, so every step respects the step bound.
    """
    pts = [np.asarray(p, dtype=float) for p in scenario.initial_waypoints_m][:num_waypoints]
    target = np.asarray(target_m, dtype=float)
    hi = np.asarray(scenario.area_m)
    while len(pts) < num_waypoints:
        last = pts[-1]
        gap = target - last
        dist = float(np.hypot(*gap))
        if rng.random() < toward and dist > 0:
            nxt = last + gap * min(1.0, scenario.step_m / dist)
        else:
            ang = rng.uniform(0.0, 2.0 * np.pi)
            nxt = last + rng.uniform(0.0, scenario.step_m) * np.array([np.cos(ang), np.sin(ang)])
        pts.append(np.clip(nxt, 0.0, hi))
    return np.array(pts)


def random_region(
    rng: np.random.Generator,
    scenario: Scenario | None = None,
    num_annuli: int = 18,
    target_m: ArrayLike | None = None,
) -> tuple[ConfidenceRegion, np.ndarray]:
    """Return a region of ``num_annuli`` annuli from a random flight, and the target it localizes.

    The target is drawn uniformly in the area unless given.
    """
    sc = Scenario.paper() if scenario is None else scenario
    target = (
        rng.uniform(0.0, 1.0, 2) * np.asarray(sc.area_m) if target_m is None else np.asarray(target_m, float)
    )
    flight = random_flight(rng, sc, num_annuli, target)
    return measure_region(rng, flight, target, sc), target
