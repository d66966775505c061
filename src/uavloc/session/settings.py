"""How a session analyses each region: :class:`MissionSettings`, the ``[mission]`` table.

The simulated missions, the studies and ``uavloc plan`` all read their analysis choices from one
:class:`MissionSettings`; :data:`FIELD_SETTINGS` are the field path's defaults.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from uavloc.errors import ConfigError
from uavloc.region import spending
from uavloc.region.analysis import Estimator
from uavloc.region.coverage import interval_miss_bound, smallest_tolerance, tolerant_coverage
from uavloc.region.spending import Schedule
from uavloc.scenario import MAX_WAYPOINTS, Scenario
from uavloc.sensing import IntervalRule
from uavloc.validation import MAX_DRAWS, Rule, SolverPath, setting, settings_dict, validate

#: Most explicit spending weights (one per interval a mission can take).
MAX_SPENDING_WEIGHTS = 10_000

#: Most misses a region may tolerate by choice (the sessions' own limit on annuli).
MAX_TOLERATE = 1_000

#: Loss of the ML estimate: ``"auto"`` is the Gaussian likelihood, or ``"soft_l1"`` when the
#: region tolerates misses; the others force one.
MLLoss = Literal["auto", "gaussian", "soft_l1", "huber"]


@dataclass(frozen=True)
class MissionSettings:
    """How a session analyses each region (the ``[mission]`` table of a run configuration).

    Attributes
    ----------
    estimator : {"sampling", "exact"}
        How the position estimate ``p_proj`` (the relaxed centre projected onto ``S_n``) is found:
        the paper's SDP relaxation + Gaussian sampling, or the exact projection.
    projection_samples : int
        Gaussian samples for the ``"sampling"`` estimator.
    relaxed_method : {"fast", "sdp"}
        Solver of the relaxed circle (16) recorded and given to planners.
    score_ml : bool
        Also compute the maximum-likelihood estimate at every waypoint, to score every planner by
        the same estimators (``err_ml``).
    solver_path : {"fast", "reference"}
        Dedicated solvers for every per-waypoint computation, or the cvxpy formulation of each
        (the relaxed circle then comes from the SDP whatever ``relaxed_method`` says). The planners
        of a run get the same path.
    repair_empty : bool
        When ``S_n`` becomes empty (an interval missed its range), report the region of points
        that miss the fewest annuli instead (``docs/field.md``). Off by default, so that studies
        record the paper's ``S_n``; on by default in the field (:data:`FIELD_SETTINGS`).
    interval : {"t", "median"}
        The interval rule of each waypoint: the paper's t interval (5)-(8), or the
        distribution-free order-statistic interval of the samples' median
        (:func:`uavloc.sensing.median_interval`).
    tolerate : int or None
        ``q``: report the region of points inside at least ``K - q`` of the ``K`` annuli (at most
        ``K - 1`` while ``K <= q``). None (the default) reports ``S_n``.
    miss_rate_bound : float or None
        ``e`` in [0, 1), the user's bound on the share of NLoS waypoints: at each ``K`` the
        smallest ``q`` is tolerated whose coverage statement (:mod:`uavloc.region.coverage`, with
        per-interval miss bound ``(1 - level) + e``) reaches ``level ** K``. Exclusive with
        ``tolerate``.
    ml_loss : {"auto", "gaussian", "soft_l1", "huber"}
        Loss of the ML estimate's residuals: ``"auto"`` is the Gaussian likelihood, or the
        robust ``"soft_l1"`` when ``tolerate`` or ``miss_rate_bound`` is set.
    stop_at_radius_m : float, optional
        End the mission at the first waypoint whose certified exact Chebyshev radius is at most
        this (``"reached"``), or at ``num_waypoints`` (``"cap"``). Unset: fly all waypoints.
    joint_confidence : float, optional
        ``c`` in (0, 1): the ``k``-th interval gets level ``1 - (1 - c) w_k`` of the spending
        schedule, so that with probability at least ``c`` every interval ever taken holds its
        range, and the region holds the target at any stopping time (:mod:`uavloc.region.spending`).
        Unset: every interval has the scenario's level (``alpha``, or ``alpha^(1/K)`` in joint mode).
    spending : {"basel", "even", "plateau"}
        The spending schedule of ``joint_confidence``.
    spending_horizon : int, optional
        The horizon ``H`` of the ``"even"`` and ``"plateau"`` schedules, in intervals (initial
        ones included); unset, the scenario's ``K = N_init + N``.
    spending_weights : tuple of float, optional
        Explicit weights ``w_1, w_2, ...`` (each >= 0, summing to at most 1; 0 after the last),
        instead of ``spending``.
    hover_s : float
        The hover ``Delta_h`` at each waypoint, seconds, for the flight time to the stop (travel
        at ``V_max`` plus the hovers); the paper gives no value.
    """

    estimator: Estimator = "sampling"
    projection_samples: int = setting(200, ge=1, le=MAX_DRAWS)
    relaxed_method: Literal["fast", "sdp"] = "fast"
    score_ml: bool = True
    solver_path: SolverPath = "fast"
    repair_empty: bool = False
    interval: IntervalRule = setting("t", omit_default=True)
    tolerate: int | None = setting(None, ge=0, limit=MAX_TOLERATE, omit_default=True)
    miss_rate_bound: float | None = setting(None, ge=0, lt=1, omit_default=True)
    ml_loss: MLLoss = setting("auto", omit_default=True)
    stop_at_radius_m: float | None = setting(None, gt=0, limit=1e6, unit="m", omit_default=True)
    joint_confidence: float | None = setting(None, gt=0, lt=1, omit_default=True)
    spending: Schedule = setting("even", omit_default=True)
    spending_horizon: int | None = setting(None, ge=1, limit=MAX_WAYPOINTS + 20, omit_default=True)
    spending_weights: tuple[float, ...] | None = setting(
        None,
        min_len=1,
        max_len=MAX_SPENDING_WEIGHTS,
        each=Rule(ge=0.0, le=1.0),
        items="weight",
        omit_default=True,
    )
    hover_s: float = setting(1.0, ge=0, limit=3600.0, unit="s", omit_default=True)

    def __post_init__(self) -> None:
        validate(self)
        if self.tolerate is not None and self.miss_rate_bound is not None:
            raise ConfigError(
                f"tolerate = {self.tolerate} and miss_rate_bound = {self.miss_rate_bound} are both set; "
                "set one: a fixed number of misses, or the bound uavloc picks it from"
            )
        if self.miss_rate_bound is not None and self.joint_confidence is not None:
            # The chosen q then depends on K, and no single statement holds at a data-dependent stop.
            raise ConfigError(
                "miss_rate_bound and joint_confidence are both set; with a joint confidence, "
                "fix the misses in advance with tolerate"
            )
        if self.spending_weights is not None and not math.fsum(self.spending_weights) <= 1.0 + 1e-12:
            raise ConfigError(
                f"spending_weights sum to {math.fsum(self.spending_weights):.6g}, above 1: "
                "the joint confidence would not hold"
            )

    def to_dict(self) -> dict[str, Any]:
        """Plain values, the fields added to the paper's only where set: old digests stay."""
        return settings_dict(self)

    # ----------------------------------------------------------------- tolerant regions
    @property
    def tolerant(self) -> bool:
        """True if the reported region tolerates misses by choice (``tolerate`` or ``miss_rate_bound``)."""
        return self.tolerate is not None or self.miss_rate_bound is not None

    @property
    def robust_loss(self) -> str:
        """The ML estimate's loss in force (``"auto"`` resolved)."""
        if self.ml_loss == "auto":
            return "soft_l1" if self.tolerant else "gaussian"
        return self.ml_loss

    def check_scenario(self, scenario: Scenario) -> None:
        """Raise a one-line :class:`ConfigError` if the settings make no sense for ``scenario``.

        ``tolerate = q`` with ``q`` at least the mission's ``K`` intervals would make the final
        region the whole plane (every point lies in at least ``K - q <= 0`` annuli).
        """
        k = scenario.num_annuli
        if self.tolerate is not None and self.tolerate >= k:
            raise ConfigError(
                f"[mission] tolerate = {self.tolerate} with the mission's {k} intervals: every point lies in "
                f"at least {k} - {self.tolerate} <= 0 of them, so the region would be the whole plane; "
                f"give tolerate < {k}"
            )

    def misses_for(self, scenario: Scenario, count: int) -> int:
        """``q`` for a region of ``count`` annuli: 0 unless tolerant, and below ``count``.

        With ``miss_rate_bound``, the smallest ``q`` whose statement reaches the coverage the
        region would have with no NLoS (the product of the intervals' levels).
        """
        if count == 0 or not self.tolerant:
            return 0
        if self.tolerate is not None:
            return min(self.tolerate, count - 1)
        probs = self.miss_probabilities(scenario, count)
        target = math.prod(1.0 - p for p in self.miss_probabilities(scenario, count, nlos=False))
        return smallest_tolerance(probs, target)

    # ----------------------------------------------------------------- per-interval levels
    def horizon(self, scenario: Scenario) -> int:
        """The spending horizon ``H``: ``spending_horizon`` or the scenario's ``K``."""
        return self.spending_horizon if self.spending_horizon is not None else scenario.num_annuli

    def _schedule(self) -> spending.Schedule | tuple[float, ...]:
        return self.spending_weights if self.spending_weights is not None else self.spending

    def interval_level(self, scenario: Scenario, k: int) -> float:
        """The confidence level of the ``k``-th interval (``k >= 1``, the initial ones first)."""
        if self.joint_confidence is None:
            return scenario.interval_level
        return spending.interval_level(self.joint_confidence, self._schedule(), k, self.horizon(scenario))

    def planning_scenario(self, scenario: Scenario, k: int) -> Scenario:
        """The scenario a planner predicts the ``k``-th interval with: its level is that interval's.

        Without ``joint_confidence`` every interval has the scenario's level and the scenario is
        handed over as it is; with it, a copy whose per-interval level is the ``k``-th interval's.
        """
        if self.joint_confidence is None:
            return scenario
        return scenario.replace(confidence=self.interval_level(scenario, k), coverage="per_interval")

    def miss_probabilities(self, scenario: Scenario, count: int, *, nlos: bool = True) -> list[float]:
        """The bound on each of the first ``count`` intervals' miss probability.

        ``1 - level_k``, plus the NLoS bound ``e`` (``miss_rate_bound``) unless ``nlos`` is False:
        an interval misses, or its waypoint is NLoS (:func:`~uavloc.region.coverage.interval_miss_bound`).
        """
        e = (self.miss_rate_bound or 0.0) if nlos else 0.0
        if self.joint_confidence is None:
            return [interval_miss_bound(scenario.interval_level, e)] * count
        levels = spending.interval_levels(
            self.joint_confidence, self._schedule(), count, self.horizon(scenario)
        )
        return [interval_miss_bound(float(x), e) for x in levels]

    def coverage(self, scenario: Scenario, count: int) -> float:
        """The coverage reported with a region of ``count`` intervals.

        Unset ``joint_confidence``: ``level^K`` for ``S_n``, and for a tolerant region
        ``Pr(at most q of K intervals miss)`` with per-interval miss bound ``(1 - level) + e``
        (:func:`~uavloc.region.coverage.tolerant_coverage`); valid for a number of intervals fixed
        in advance. Set: the anytime bound over the whole schedule, valid at any stopping time:
        ``1 - (1 - c) sum_k w_k`` for ``S_n``, and with ``tolerate = q`` the probability that at
        most ``q`` of the horizon's ``H`` intervals miss (for ``K > q``: ``S^q_K`` then holds the
        target at every ``K`` of the mission up to ``H``).
        """
        q = self.misses_for(scenario, count)
        if self.joint_confidence is None:
            if not self.tolerant:
                return float(scenario.interval_level**count)
            return tolerant_coverage(self.miss_probabilities(scenario, count), q)
        if self.tolerant:
            horizon = max(self.horizon(scenario), count)
            return tolerant_coverage(self.miss_probabilities(scenario, horizon), q)
        total = 1.0 if self.spending_weights is None else math.fsum(self.spending_weights)
        return 1.0 - (1.0 - self.joint_confidence) * min(total, 1.0)

    def guarantee(self, scenario: Scenario) -> str:
        """One sentence stating what :meth:`coverage` means."""
        name = "explicit" if self.spending_weights is not None else self.spending
        text = spending.guarantee_text(self.joint_confidence, name, self.horizon(scenario))
        if self.tolerant:
            text += (
                "; the region tolerates misses, and the statement assumes each interval misses or is "
                "NLoS with probability at most the bound given, independently"
            )
        return text

    def reached(self, radius_m: float) -> bool:
        """Whether a certified radius ends the mission (never without ``stop_at_radius_m``, or if NaN)."""
        return self.stop_at_radius_m is not None and radius_m <= self.stop_at_radius_m


#: The settings of a field session unless told otherwise: the empty-region repair is on.
FIELD_SETTINGS = MissionSettings(repair_empty=True)
