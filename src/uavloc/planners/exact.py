"""The ``exact`` planner: the waypoint whose predicted region has the smallest exact Chebyshev radius.

The paper's planners minimize the relaxed bound (16), which cannot tell a thin annulus from a disk
(its inner radii are set to 0), so they hover. This planner works on the exact region ``S_{n-1}``
(:mod:`uavloc.region.arcs`, :mod:`uavloc.region.chebyshev`) and never reads the target:

1. **Prediction.** A measurement at ``u`` with the target at ``p`` is expected to give the annulus
   of :func:`~uavloc.sensing.expected_annulus_m` around ``u``, at ground distance ``|u - p|``. The
   predicted region is ``S_{n-1}`` intersected with it (:func:`~uavloc.region.arcs.add_annulus`).
2. **Robustness.** The target may be anywhere in ``S_{n-1}``, so the prediction is made for
   several points of it (``hypotheses``): the Chebyshev centre projected onto the region, the two
   ends of its longest extent, and its extremes across that extent. A candidate scores the largest
   (``robust="max"``) or the mean predicted radius over them.
3. **Candidates.** The thinnest annulus is measured at the ground distance
   :func:`~uavloc.sensing.best_ground_distance_m` (about ``h / sqrt(2)``; it follows from ``h``,
   ``alpha`` and ``M``), so the candidates lie on rings of that radius (times ``ring_factors``)
   around the region's centre, at ``bearings`` bearings, where they are reachable; plus the full
   steps at those bearings and hovering. The bearing that thins the region most is the one across
   its longest extent, which the prediction finds by itself.
4. **Transit.** Far away every candidate would measure from afar, so the planner flies full
   steps instead of scoring them. By default (``transit="axis"``) it heads for the nearer of the
   two ring points on the region's longest extent until that point is within a step plus the
   region's radius: the annuli gathered on the way, all from about one bearing, leave the region
   long across that bearing, and the first measurement from the axis cuts that length.
   ``"dash"`` heads for the region's centre, stopping on the ring, while the UAV is farther from
   the centre than the ring, a step and the region's radius; ``"greedy"`` always scores.

Empty or unbounded regions give nothing to predict: the planner then approaches the estimate's
ring in the same way. A region that tolerates misses (``[mission] tolerate`` or
``miss_rate_bound``) is predicted and scored as it is reported: the points missing at most ``q``
of the annuli with the candidate's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from uavloc.arrays import FloatArray
from uavloc.planners.base import Observation, Plan, Planner
from uavloc.planners.stepset import project_many, toward
from uavloc.region import Arcs, farthest_point, project, support_point
from uavloc.region.prediction import Predicted, exact_predictions, intersect_many, tolerant_predictions
from uavloc.scenario import Scenario
from uavloc.sensing import best_ground_distance_m, expected_annulus_m
from uavloc.validation import Rule, setting, validate

#: Most ring factors of the ``exact`` planner: each multiplies the candidates a step evaluates.
MAX_RING_FACTORS = 16


@dataclass(frozen=True)
class ExactSettings:
    """Settings of the ``exact`` planner (what each costs is in ``docs/planners.md``).

    Attributes
    ----------
    bearings : int
        Candidate bearings around the region's centre, evenly spaced over 360 degrees.
    ring_factors : tuple of float
        Candidate ground distances from the region's centre, as multiples of the best ground
        distance of the scenario.
    hypotheses : int
        Points of ``S_{n-1}`` the prediction is made for (1: the centre only; up to 5).
    robust : {"max", "mean"}
        A candidate's score over the hypotheses: the largest or the mean predicted radius.
    transit : {"axis", "dash", "greedy"}
        Far from the region: head for the ring on its longest extent (``"axis"``), for its centre
        (``"dash"``), or score candidates anyway (``"greedy"``); see the module docstring.
    area_weight : float
        Weight of the predicted region's area-equivalent radius ``sqrt(area / pi)`` beside its
        Chebyshev radius in the score. One measurement cannot shrink the radius of a round region
        (it cuts only one direction), but it shrinks its area; without this term such steps tie.
    offsets : {1, 3}
        Where the predicted interval is centred: on the hypothesis' true range only, or also
        ``sqrt(3)`` standard errors on either side (the 3-point Gauss-Hermite rule for the sample
        mean's normal error, weights 1/6, 2/3, 1/6; at most 0.9 of the interval's half-width, so
        the interval still holds the hypothesis). A region already narrower than one annulus is
        cut only by the interval's random offset, which the centred prediction cannot see.
    objective : {"radius", "reach"}
        What a candidate is scored by when the mission stops at a radius ``e``
        (``[mission] stop_at_radius_m``): its predicted radius (and area), or first the probability
        that the next region is certified within ``e`` (the share of the weighted cases, offsets
        and hypotheses, whose predicted radius is at most ``e``), then the radius among equals.
        Without a stop radius both are the same.
    """

    bearings: int = setting(16, ge=3, le=360)
    ring_factors: tuple[float, ...] = setting(
        (1.0,), min_len=1, max_len=MAX_RING_FACTORS, each=Rule(gt=0.0, le=20.0), items="factor"
    )
    hypotheses: int = setting(5, ge=1, le=5)
    robust: Literal["max", "mean"] = "mean"
    transit: Literal["dash", "axis", "greedy"] = "axis"
    area_weight: float = setting(0.5, ge=0.0, le=10.0)
    offsets: Literal[1, 3] = 3
    objective: Literal["radius", "reach"] = setting("radius", omit_default=True)

    def __post_init__(self) -> None:
        validate(self)


class ExactPlanner(Planner[ExactSettings]):
    """Greedy on the predicted exact Chebyshev radius, robust over points of ``S_{n-1}``."""

    name = "exact"
    settings_class = ExactSettings
    label = "Exact (recommended online)"
    color = "tab:cyan"
    marker = "*"

    _ring_m: float = 0.0  # the best ground distance of the mission's scenario

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        """Start a mission: derive the best ground distance from the scenario."""
        super().reset(scenario, rng)
        self._ring_m = best_ground_distance_m(scenario)

    def plan(self, obs: Observation) -> Plan:
        """Choose ``u_n`` (see the module docstring)."""
        sc, st, summary = obs.scenario, self.settings, obs.summary
        previous = obs.previous_m
        exact = summary.exact
        if exact is None or not math.isfinite(exact.radius_m):
            return self._approach(summary.estimate_m, previous, sc, "approach (no region to predict)")
        center = np.asarray(exact.center_m, dtype=float)
        ends = _extent_ends(summary.arcs, center)
        ring = st.ring_factors[0] * self._ring_m
        far = exact.radius_m + max(st.ring_factors) * self._ring_m + sc.step_m
        if st.transit == "dash" and float(np.hypot(*(previous - center))) > far:
            return self._approach(center, previous, sc, "transit")
        if st.transit == "axis" and ends is not None:
            # Arrive where the bearing runs along the region's longest extent: the first measurement
            # on the ring then cuts it across (annuli gathered on the way cut only the other way).
            axis = ends[1] - ends[0]
            norm = float(np.hypot(*axis))
            if norm > 0.0:
                goal = min(
                    (center + sign * ring * axis / norm for sign in (1.0, -1.0)),
                    key=lambda g: float(np.hypot(*(g - previous))),
                )
                if float(np.hypot(*(goal - previous))) > sc.step_m + exact.radius_m:
                    return Plan(toward(goal, previous, sc), "transit")
        hypotheses = _hypotheses(summary.arcs, center, ends, st.hypotheses)
        candidates = self._candidates(center, previous, sc)
        goal = None
        if st.objective == "reach" and obs.stop_at_radius_m is not None:
            # A bonus above any spread of the radius scores (at most (1 + area_weight) R each) over
            # the smallest step of the probability (one offset weight of one hypothesis, 1/30):
            # the probability comes first.
            bonus = 100.0 * (1.0 + st.area_weight) * exact.radius_m + obs.stop_at_radius_m
            goal = (obs.stop_at_radius_m, bonus)
        scores = self._scores(summary.arcs, np.array(candidates), hypotheses, sc, goal)
        best = int(np.argmin(scores))
        predictions = len(candidates) * len(self._cases(hypotheses, sc))
        return Plan(candidates[best], "greedy", predictions, (float(scores[best]),))

    def _approach(self, center: FloatArray, previous: FloatArray, sc: Scenario, status: str) -> Plan:
        """A full step toward ``center``, stopping on the ring around it."""
        offset = previous - center
        dist = float(np.hypot(*offset))
        ring = self.settings.ring_factors[0] * self._ring_m
        if dist <= ring:
            return Plan(previous.copy(), status)
        goal = center + offset * (ring / dist)
        return Plan(toward(goal, previous, sc), status)

    def _candidates(self, center: FloatArray, previous: FloatArray, sc: Scenario) -> list[FloatArray]:
        """Hover, then the reachable points of the rings and the full steps, at every bearing."""
        st = self.settings
        angles = 2.0 * math.pi * np.arange(st.bearings) / st.bearings
        unit = np.stack([np.cos(angles), np.sin(angles)], axis=1)
        points = [center + factor * self._ring_m * unit for factor in st.ring_factors]
        points.append(previous + sc.step_m * unit)
        out = [previous.copy(), *project_many(np.vstack(points), previous, sc)]
        unique: dict[tuple[float, float], FloatArray] = {}
        for u in out:  # projections of unreachable points can coincide
            unique.setdefault((round(float(u[0]), 6), round(float(u[1]), 6)), u)
        return list(unique.values())

    def _scores(
        self,
        arcs: Arcs,
        candidates: FloatArray,
        hypotheses: list[FloatArray],
        sc: Scenario,
        goal: tuple[float, float] | None = None,
    ) -> FloatArray:
        """Each candidate's score: its predicted radius plus the area term, over the hypotheses.

        The reference path predicts each region exactly (:func:`~uavloc.region.arcs.add_annulus`
        and the exact Chebyshev circle). The fast path screens all candidates at once with
        :func:`~uavloc.region.prediction.intersect_many`, whose area is exact and whose radius is a
        lower bound on the exact one (a circle enclosing points of the boundary), so a screened
        score bounds the exact score from below. It then scores exactly in order of the screened
        score until the next screened score exceeds the best exact score found: no candidate left
        can win, so both paths choose the same waypoint. Unscored candidates keep their bound.

        A region that tolerates ``q`` misses is predicted as the points missing at most ``q`` of
        the ``K + 1`` annuli. It contains ``S^q ∩ A``, which :func:`intersect_many` screens (its
        geometry needs only the region's arcs and membership), so the screened score is a lower
        bound there too.

        ``goal = (e, bonus)`` subtracts ``bonus`` from each case whose predicted radius is at most
        ``e`` (the ``"reach"`` objective); that term does not decrease with the radius either, so a
        screened score still bounds the exact one from below.
        """
        region = arcs.region
        batch = self.solver_path == "fast" and float(np.min(arcs.radii_m)) > region.tolerance_m
        if not batch:
            return self._exact_scores(arcs, candidates, hypotheses, sc, goal)
        cases = self._cases(hypotheses, sc)
        count = len(candidates)
        inner, outer = _annuli(candidates, cases, sc)
        predicted = intersect_many(arcs, np.tile(candidates, (len(cases), 1)), inner.ravel(), outer.ravel())
        # The area is exact up to rounding, which sqrt magnifies near 0: shave it, to stay a bound.
        scale = region.length_scale_m
        area = np.maximum(predicted.area_m2 - 1e-12 * scale * scale, 0.0)
        per = _per_case(predicted.radius_m, area, self.settings.area_weight, goal)
        scores = self._combine(per.reshape(len(cases), count), len(hypotheses))
        slack = 1e-9 * scale  # rounding between the two computations
        best = math.inf
        for c in np.argsort(scores, kind="stable"):
            if scores[c] > best + slack:
                break
            scores[c] = self._exact_scores(arcs, candidates[c : c + 1], hypotheses, sc, goal)[0]
            best = min(best, float(scores[c]))
        return scores

    def _cases(self, hypotheses: list[FloatArray], sc: Scenario) -> list[tuple[FloatArray, float]]:
        """Every (hypothesis, offset of the interval's centre in standard errors) to predict.

        An offset is kept below the interval's half-width ``t`` (the interval then still holds the
        hypothesis, as the region it is intersected with does): with ``t < sqrt(3)`` (a low level
        and many samples) the Gauss-Hermite node would predict a miss, and an empty region.
        """
        cap = _MAX_OFFSET_OF_T * sc.t_quantile
        offsets = np.clip(_GAUSS_HERMITE[self.settings.offsets][0], -cap, cap)
        return [(p, float(o)) for p in hypotheses for o in offsets]

    def _combine(self, per_case: FloatArray, count: int) -> FloatArray:
        """Scores over the cases (rows): offsets averaged by their weights, then hypotheses combined."""
        weights = _GAUSS_HERMITE[self.settings.offsets][1]
        expected = (per_case.reshape(count, len(weights), -1) * weights[None, :, None]).sum(axis=1)
        return expected.max(axis=0) if self.settings.robust == "max" else expected.mean(axis=0)

    def _exact_scores(
        self,
        arcs: Arcs,
        candidates: FloatArray,
        hypotheses: list[FloatArray],
        sc: Scenario,
        goal: tuple[float, float] | None = None,
    ) -> FloatArray:
        cases = self._cases(hypotheses, sc)
        inner, outer = _annuli(candidates, cases, sc)
        count, stacked = len(candidates), np.tile(candidates, (len(cases), 1))
        if arcs.region.max_misses == 0 and arcs.count and float(np.min(arcs.radii_m)) > 0.0:
            if np.all(np.isfinite(outer)):  # every case in one call (each region is on its own)
                batch = exact_predictions(arcs, stacked, inner.ravel(), outer.ravel())
            else:  # as many calls as cases: exact_predictions chooses its path per call
                parts = [exact_predictions(arcs, candidates, i, o) for i, o in zip(inner, outer, strict=True)]
                radius = np.concatenate([p.radius_m for p in parts])
                batch = Predicted(radius, np.concatenate([p.area_m2 for p in parts]))
        else:  # tolerant or degenerate regions: every case's regions in one call
            batch = tolerant_predictions(arcs, stacked, inner.ravel(), outer.ravel())
        radii = [batch.radius_m[i * count : (i + 1) * count] for i in range(len(cases))]
        areas = [batch.area_m2[i * count : (i + 1) * count] for i in range(len(cases))]
        per = [_per_case(r, a, self.settings.area_weight, goal) for r, a in zip(radii, areas, strict=True)]
        return self._combine(np.array(per), len(hypotheses))


def _annuli(
    candidates: FloatArray, cases: list[tuple[FloatArray, float]], sc: Scenario
) -> tuple[FloatArray, FloatArray]:
    """Inner and outer radii (cases, candidates) of the annuli each case predicts at each candidate.

    One elementwise computation for all cases: the same numbers as one call per case.
    """
    dist = np.stack([np.hypot(*(candidates - p).T) for p, _ in cases])
    offsets = np.array([offset for _, offset in cases])[:, None]
    return expected_annulus_m(dist, sc, offsets)  # type: ignore[arg-type]


def _per_case(
    radius_m: ArrayLike, area_m2: ArrayLike, area_weight: float, goal: tuple[float, float] | None
) -> Any:
    """A predicted region's score: its radius plus the weighted area term, less the reach bonus."""
    radius = np.asarray(radius_m, dtype=float)
    per = radius + area_weight * np.sqrt(np.asarray(area_m2, dtype=float) / math.pi)
    if goal is not None:
        per = per - goal[1] * (radius <= goal[0])
    return per


#: Largest offset of a predicted interval's centre, as a fraction of its half-width ``t``.
_MAX_OFFSET_OF_T = 0.9

#: Gauss-Hermite rules for the expectation over a standard normal: nodes and weights.
_GAUSS_HERMITE = {
    1: (np.array([0.0]), np.array([1.0])),
    3: (np.array([-math.sqrt(3.0), 0.0, math.sqrt(3.0)]), np.array([1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0])),
}


def _extent_ends(arcs: Arcs, center: FloatArray) -> tuple[FloatArray, FloatArray] | None:
    """The ends of the region's longest extent: the farthest point from the centre, and from it."""
    far = farthest_point(arcs, center)
    if far is None:
        return None
    a = far[0]
    b = farthest_point(arcs, a)[0]  # type: ignore[index]
    return a, b


def _hypotheses(
    arcs: Arcs, center: FloatArray, ends: tuple[FloatArray, FloatArray] | None, count: int
) -> list[FloatArray]:
    """Up to five points of the region: its centre's projection, its longest extent's ends, its sides."""
    nearest = project(arcs, center)
    points = [nearest[0] if nearest is not None else center]
    if ends is not None and count > 1:
        a, b = ends
        points += [a, b]
        axis = b - a
        norm = float(np.hypot(*axis))
        if norm > 0.0 and count > 3:
            side = np.array([-axis[1], axis[0]]) / norm
            for sign in (1.0, -1.0):
                q = support_point(arcs, sign * side)
                if q is not None:
                    points.append(q)
    return points[:count]
