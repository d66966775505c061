"""The one planner interface, the step set U_n, and the conformance check every planner passes.

A planner sees what has arrived up to waypoint ``n - 1`` (an :class:`Observation`) and returns the
next waypoint ``u_n`` in ``U_n(u_{n-1}) = {u in [0, L_x] x [0, L_y] : |u - u_{n-1}| <= V_max Delta_f}``.
The mission measures at ``u_n`` only after the choice. Only planners with ``knows_target = True``
(the paper's Baseline 1) may read ``scenario.target_m``; the conformance check
(:func:`uavloc.conformance.check_planner`) verifies the others do not depend on it.
"""

from __future__ import annotations

import math
import time
import warnings
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uavloc.estimation import RangeStats
from uavloc.region import ConfidenceRegion, RelaxedCircle
from uavloc.region.exact import Circle
from uavloc.scenario import Scenario

FloatArray = NDArray[np.float64]

#: Slack allowed on the step bound and the area when checking a waypoint, metres.
FEASIBILITY_TOL_M = 1e-6


@dataclass(frozen=True)
class RegionSummary:
    """What the mission knows about ``S_n`` after waypoint ``n``.

    Attributes
    ----------
    region : ConfidenceRegion
        The region of all annuli so far.
    relaxed : RelaxedCircle
        Its relaxed Chebyshev circle (16).
    exact : Circle or None
        Its exact Chebyshev circle (None if the region is empty).
    estimate_m : numpy.ndarray, shape (2,)
        The position estimate ``p_proj``: the relaxed centre projected onto the region (by the
        mission's estimator), or a documented fallback when the region is empty.
    estimate_status : str
        How the estimate was obtained (``"projection"``, ``"sampling"``, ``"fallback: ..."``).
    """

    region: ConfidenceRegion
    relaxed: RelaxedCircle
    exact: Circle | None
    estimate_m: FloatArray
    estimate_status: str

    @property
    def empty(self) -> bool:
        """True if the region holds no point."""
        return self.exact is None


@dataclass(frozen=True)
class Observation:
    """Everything a planner may use to choose ``u_n``: the past, never the future.

    Attributes
    ----------
    n : int
        Index of the waypoint to choose (1..N).
    waypoints_m : numpy.ndarray, shape (K, 2)
        All waypoints flown so far (initial ones first); the last is ``u_{n-1}``.
    summary : RegionSummary
        The region ``S_{n-1}`` and its circles and estimate.
    history : tuple of RegionSummary
        Summaries of every earlier region ``S_k`` in flight order (``history[-1] is summary``).
    scenario : Scenario
        The mission's parameters. ``target_m`` is for planners that know the target only.
    ranges : RangeStats
        Sample mean, standard deviation and count of the ranges of every waypoint so far.
    """

    n: int
    waypoints_m: FloatArray
    summary: RegionSummary
    history: tuple[RegionSummary, ...]
    scenario: Scenario
    ranges: RangeStats

    @property
    def previous_m(self) -> FloatArray:
        """The last waypoint ``u_{n-1}``."""
        return self.waypoints_m[-1]

    @property
    def remaining(self) -> int:
        """Waypoints still to choose after this one."""
        return self.scenario.num_waypoints - self.n


@dataclass(frozen=True)
class Plan:
    """A planner's choice of ``u_n`` and how it was reached.

    Attributes
    ----------
    waypoint_m : numpy.ndarray, shape (2,)
        The chosen waypoint, metres.
    status : str
        ``"optimal"``, ``"converged"``, ``"iteration_limit"``, ``"fallback: <why>"``, ...
    iterations : int
        Iterations of the planner's method (ACO or SCA steps; 0 for closed-form choices).
    objective : tuple of float
        The planner's objective after each iteration (for the monotonicity checks); may be empty.
    solve_s : float
        Wall time of the choice, seconds (filled in by :meth:`Planner.choose`).
    """

    waypoint_m: FloatArray
    status: str
    iterations: int = 0
    objective: tuple[float, ...] = field(default_factory=tuple)
    solve_s: float = 0.0


class Planner(ABC):
    """Base class of all planners: one :meth:`plan` method, optional :meth:`reset`.

    Subclasses set ``name`` and, if they read the true target, ``knows_target = True``. A planner
    holds its settings and, during a mission, its own state (an offline plan, a random stream).
    """

    name: ClassVar[str] = "planner"
    knows_target: ClassVar[bool] = False
    #: True if ``Plan.objective`` is guaranteed non-increasing (checked by the conformance test).
    monotone_objective: ClassVar[bool] = False

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        """Start a new mission (called once, before the first :meth:`plan`)."""
        self._rng = rng

    @property
    def rng(self) -> np.random.Generator:
        """The planner's random stream for this mission (set by :meth:`reset`)."""
        return self._rng

    @abstractmethod
    def plan(self, obs: Observation) -> Plan:
        """Return the next waypoint ``u_n`` for the observation."""

    def choose(self, obs: Observation) -> Plan:
        """Plan, time it, and fall back to a feasible waypoint if the plan fails or is infeasible.

        A solver failure never ends a mission: an exception or an infeasible waypoint becomes a
        hover at ``u_{n-1}`` with ``status = "fallback: <why>"``.
        """
        t0 = time.perf_counter()
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                plan = self.plan(obs)
                problem = infeasibility(plan.waypoint_m, obs.previous_m, obs.scenario)
                if problem:
                    plan = Plan(
                        obs.previous_m.copy(),
                        f"fallback: planned waypoint {problem}",
                        plan.iterations,
                        plan.objective,
                    )
            except Exception as exc:
                reason = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
                plan = Plan(obs.previous_m.copy(), f"fallback: {reason}")
        status = plan.status
        if any("inaccurate" in str(w.message) for w in caught):
            status += " (a subproblem was solved inaccurately)"
        return Plan(
            np.asarray(plan.waypoint_m, dtype=float).copy(),
            status,
            plan.iterations,
            plan.objective,
            time.perf_counter() - t0,
        )


# --------------------------------------------------------------------------- the step set U_n
def infeasibility(waypoint_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario) -> str:
    """Return why ``waypoint_m`` is not in ``U_n(previous_m)``, or ``""`` if it is."""
    u = np.asarray(waypoint_m, dtype=float)
    if u.shape != (2,) or not np.all(np.isfinite(u)):
        return f"is not a finite point: {u!r}"
    lx, ly = scenario.area_m
    tol = FEASIBILITY_TOL_M
    if not (-tol <= u[0] <= lx + tol and -tol <= u[1] <= ly + tol):
        return f"({u[0]:.3f}, {u[1]:.3f}) is outside the area"
    step = float(np.hypot(*(u - np.asarray(previous_m, dtype=float))))
    if step > scenario.step_m + tol:
        return f"is {step:.3f} m from the previous one, more than the step bound {scenario.step_m:g} m"
    return ""


def project_to_step_set(point_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario) -> FloatArray:
    """Return the point of ``U_n(previous_m)`` nearest to ``point_m``, exactly.

    ``U_n`` is the disk of the step radius intersected with the area. The nearest point of this
    convex set lies in its interior (the point itself), on the disk's arc, on a box edge, or at
    a corner where they meet; the candidates of each kind are checked and the nearest feasible
    one is returned.
    """
    p = np.asarray(point_m, dtype=float)
    c = np.asarray(previous_m, dtype=float)
    r = scenario.step_m
    lx, ly = scenario.area_m
    lo, hi = np.zeros(2), np.array([lx, ly])

    def ok(q: FloatArray) -> bool:
        return bool(np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9) and np.hypot(*(q - c)) <= r + 1e-9)

    cands = [np.clip(p, lo, hi)]
    d = p - c
    dn = float(np.hypot(*d))
    cands.append(c + d * (r / dn) if dn > r else p.copy())
    for axis, value in ((0, 0.0), (0, lx), (1, 0.0), (1, ly)):
        other = 1 - axis
        off = value - c[axis]
        if abs(off) > r:
            continue
        half = math.sqrt(r * r - off * off)
        lo_o, hi_o = max(c[other] - half, lo[other]), min(c[other] + half, hi[other])
        if lo_o > hi_o:
            continue
        for t in (np.clip(p[other], lo_o, hi_o), lo_o, hi_o):
            q = np.empty(2)
            q[axis], q[other] = value, t
            cands.append(q)
    feasible = [q for q in cands if ok(q)]
    if not feasible:  # c itself is feasible whenever the mission is; keep it as the last resort
        return np.clip(c, lo, hi)
    best = min(feasible, key=lambda q: float(np.hypot(*(q - p))))
    # Clip the rounding of the arc candidates back into the set.
    best = np.clip(best, lo, hi)
    dist = float(np.hypot(*(best - c)))
    return best if dist <= r else c + (best - c) * (r / dist)


def toward(target_m: ArrayLike, previous_m: ArrayLike, scenario: Scenario) -> FloatArray:
    """The point of ``U_n(previous_m)`` nearest to ``target_m``: one full step toward it, or onto it."""
    return project_to_step_set(target_m, previous_m, scenario)
