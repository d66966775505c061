"""Baseline 1 (offline P3 with the target known) and Algorithm 1 (online P4), by ACO.

Both minimize the dual (17) of the relaxed problem over the dual weights and the waypoints. The
new waypoints' outer radii are predicted around a position ``p`` (the true target for P3, the
estimate ``p_proj`` for P4) by :class:`~uavloc.sensing.OuterRadiusModel`: (22),
``O = d + eta d^2`` with ``d`` the ground distance (``outer_model="paper"``), or the range
model's prediction (``"model"``). Both have the form ``O^2 = d^2 + a D^3 + b D^4``, which makes the
new annuli's term of the dual, ``phi (O^2 - |u|^2) = phi (|p|^2 - 2 u.p) + phi (a D^3 + b D^4)``,
convex in ``u``.

With ``z = phi u``, ACO alternates two convex blocks: the weights for fixed waypoints, then the
waypoints for fixed weights. Two formulations are offered:

* ``formulation="penalty"`` (the paper's P3 (19)-(21) and P4 (23)-(25)): the coupling
  ``z = phi u`` and ``sum phi - t = 0`` are penalized by ``c1`` and ``c2``. Block 1 is a conic
  program in ``(z, phi, omega, t)`` with power cones for the perspective terms
  ``|z - phi p|^3 / phi^2`` and ``|z - phi p|^4 / phi^3`` (0 at ``phi = 0``). Block 2 is
  ``min c1 sum |z_n - phi_n u_n|^2`` over ``U``: one waypoint moves to ``P_U(z_n / phi_n)``.
  Large penalties make block 2 move ``u`` by about ``gradient / (2 c1 phi)`` per iteration:
  the penalty method is badly conditioned (``docs/decisions.md``).
* ``formulation="direct"``: the limit ``c1, c2 -> inf``, with the coupling imposed exactly.
  Block 1 is the dual (17) of the predicted region, solved exactly by the fast path. Block 2
  minimizes ``|sum_k (phi_k - omega_k) u_k|^2 + sum_n phi_n f(u_n)`` over ``U``, plus a
  vanishing proximal term that keeps waypoints with ``phi_n = 0`` where they are.

Both blocks are exact minimizations, so the objective never increases (checked in the tests).
A waypoint whose predicted annulus is inactive (``phi_n = 0``) gets no gradient. Its initial
point then decides, and it is deliberately one full step toward ``p``: the noise variance falls
as ``d^4``. Baseline 1 starts from the straight line to the target, then hovers over it.
Algorithm 1 starts each step from one step toward the estimate.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from functools import partial
from typing import Literal

import numpy as np

from uavloc.arrays import FloatArray
from uavloc.errors import exception_line
from uavloc.planners.aco_blocks import (
    DirectWaypointStep,
    PenaltyWaypointStep,
    PenaltyWeightStep,
    direct_waypoints_fast,
    penalty_waypoints_fast,
    penalty_weights_fast,
)
from uavloc.planners.base import Observation, Plan, Planner
from uavloc.planners.stepset import project_to_step_set, toward
from uavloc.region import ConfidenceRegion, relaxed_dual, relaxed_fast
from uavloc.region.relaxed import scale_region
from uavloc.scenario import Scenario
from uavloc.sensing import OuterModelName, OuterRadiusModel
from uavloc.validation import MAX_ITERATIONS, setting, validate


@dataclass(frozen=True)
class ACOSettings:
    """Settings of the ACO planners (Baseline 1 and Algorithm 1).

    Attributes
    ----------
    formulation : {"penalty", "direct"}
        The paper's penalized P3/P4, or the exact-coupling limit (see the module docstring).
    c1, c2 : float
        Penalty factors of ``|z - phi u|^2`` and ``(sum phi - t)^2``, in the planner's scaled
        units (lengths divided by the step length ``V_max Delta_f``), where the objective is the
        relaxed ``R^2`` in step units squared.
    max_iter : int
        Cap on ACO iterations per planning call.
    rtol : float
        Stop when an iteration decreases the objective by less than this fraction.
    tol_m : float
        Stop when no waypoint moves more than this, metres.
    outer_model : {"paper", "model"}
        Prediction of the new outer radii: (22) or the range model's (see the module docstring).
    """

    formulation: Literal["penalty", "direct"] = "penalty"
    c1: float = setting(100.0, gt=0)
    c2: float = setting(100.0, gt=0)
    max_iter: int = setting(50, ge=1, le=MAX_ITERATIONS)
    rtol: float = setting(1e-6, ge=0)
    tol_m: float = setting(1e-2, gt=0, unit="m")
    outer_model: OuterModelName = "paper"

    def __post_init__(self) -> None:
        validate(self)


@dataclass(frozen=True)
class _Frame:
    """Coordinates centred on the prediction point ``p`` and scaled by the step length."""

    origin: FloatArray
    scale: float

    def to(self, x: FloatArray) -> FloatArray:
        return (np.asarray(x, dtype=float) - self.origin) / self.scale

    def back(self, x: FloatArray) -> FloatArray:
        return np.asarray(x, dtype=float) * self.scale + self.origin


def _known_terms(region: ConfidenceRegion, frame: _Frame, use_inner: bool) -> tuple[FloatArray, ...]:
    """The known annuli's scaled centres and constants ``b = O^2 - |u|^2``, ``a = I^2 - |u|^2``.

    In the frame's coordinates (:func:`~uavloc.region.relaxed.scale_region`); ``I = 0`` without
    ``use_inner``.
    """
    scaled = scale_region(region, frame.origin, frame.scale)
    d = np.hypot(scaled.u[:, 0], scaled.u[:, 1])
    a = scaled.a if use_inner else -d * d
    return scaled.u, scaled.b, a


# --------------------------------------------------------------------------- direct formulation
def _direct_weights(
    known: ConfidenceRegion,
    new_u: FloatArray,
    pred: OuterRadiusModel,
    frame: _Frame,
    use_inner: bool,
    reference: bool = False,
) -> tuple[FloatArray, FloatArray, float]:
    """Block 1 of the direct formulation: the exact dual (17) of the predicted region.

    Returns the weights ``phi`` (known then new), ``omega`` (known) and the optimal value ``R^2``
    (scaled; the dual's ``t`` is 1 at any optimum with ``R > 0``). The fast path solves it exactly
    (:func:`~uavloc.region.relaxed_fast`); the reference path solves the dual (17) in cvxpy.
    """
    dist = np.hypot(*frame.to(new_u).T)
    inner = known.inner_m if use_inner else np.zeros(len(known))
    predicted = ConfidenceRegion(
        np.vstack([known.centers_m, np.reshape(new_u, (-1, 2))]),
        np.concatenate([inner, np.zeros(len(new_u))]),
        np.concatenate([known.outer_m, pred.outer_m(np.atleast_1d(dist)) * frame.scale]),
    )
    sol = relaxed_dual(predicted) if reference else relaxed_fast(predicted)
    if not sol.ok:
        raise RuntimeError(f"predicted relaxed problem is {sol.status}")
    return sol.phi, sol.omega[: len(known)], (sol.radius_m / frame.scale) ** 2


# --------------------------------------------------------------------------- the ACO loop
def _aco(
    known: ConfidenceRegion,
    init_m: FloatArray,
    start_m: FloatArray,
    point_m: FloatArray,
    scenario: Scenario,
    settings: ACOSettings,
    use_inner: bool,
    solver_path: str = "fast",
) -> tuple[FloatArray, str, int, tuple[float, ...]]:
    """Run ACO for the waypoints ``init_m`` (shape (m, 2)) chained from ``start_m``.

    Returns the waypoints (metres), the status, the iterations and the objective after each. The
    blocks are solved by the fast path or by their cvxpy models (``solver_path="reference"``).
    """
    reference = solver_path == "reference"
    frame = _Frame(np.asarray(point_m, dtype=float), scenario.step_m)
    pred = OuterRadiusModel.of(scenario, settings.outer_model).in_units_of(scenario.step_m)
    m = len(init_m)
    u = frame.to(init_m)
    start = frame.to(start_m)
    lo, hi = frame.to(np.zeros(2)), frame.to(np.asarray(scenario.area_m))
    single = m == 1
    objective: list[float] = []
    status = "iteration_limit"
    if settings.formulation == "direct":
        waypoints = (
            DirectWaypointStep(m, pred).solve if reference else partial(direct_waypoints_fast, pred=pred)
        )
        u_known = frame.to(known.centers_m)
        k = len(known)
        phi, omega, value = _direct_weights(known, frame.back(u), pred, frame, use_inner, reference)
        objective.append(value)
        for _ in range(settings.max_iter):
            nxt = waypoints(u_known.T @ (phi[:k] - omega), phi[k:], u, start, lo, hi)
            phi_n, omega_n, value_n = _direct_weights(
                known, frame.back(nxt), pred, frame, use_inner, reference
            )
            if value_n > value:  # block 2 was solved only to the conic solver's tolerance: keep u
                status = "converged"
                break
            moved = float(np.abs(nxt - u).max()) * frame.scale
            u, phi, omega, value = nxt, phi_n, omega_n, value_n
            objective.append(value)
            if moved <= settings.tol_m or objective[-2] - value <= settings.rtol * abs(value):
                status = "converged"
                break
        return frame.back(u), status, len(objective) - 1, tuple(objective)

    u_known, b_known, a_known = _known_terms(known, frame, use_inner)
    if reference:
        weights = PenaltyWeightStep(
            u_known, b_known, a_known, m, pred, settings.c1, settings.c2, use_inner
        ).solve
        waypoint_step = None if single else PenaltyWaypointStep(m).solve
    else:
        weights = partial(
            penalty_weights_fast,
            u_known,
            b_known,
            a_known,
            pred=pred,
            c1=settings.c1,
            c2=settings.c2,
            use_inner=use_inner,
        )
        waypoint_step = None if single else penalty_waypoints_fast
    for _ in range(settings.max_iter):
        z, phi, value = weights(u)
        if single:
            # min c1 |z - phi u|^2 over U_n: the projection of z / phi (no move if phi = 0).
            nxt = (
                u
                if phi[0] <= 1e-9
                else frame.to(project_to_step_set(frame.back(z[0] / phi[0]), frame.back(start), scenario))[
                    None, :
                ]
            )
        else:
            assert waypoint_step is not None
            nxt = waypoint_step(z, phi, u, start, lo, hi)
        # The objective after block 2: block 1's value with the penalty term recomputed.
        value += settings.c1 * float(
            np.sum((z - phi[:, None] * nxt) ** 2) - np.sum((z - phi[:, None] * u) ** 2)
        )
        objective.append(value)
        moved = float(np.abs(nxt - u).max()) * frame.scale
        u = nxt
        if moved <= settings.tol_m or (
            len(objective) > 1 and objective[-2] - objective[-1] <= settings.rtol * abs(objective[-1])
        ):
            status = "converged"
            break
    return frame.back(u), status, len(objective), tuple(objective)


def _solve_failures() -> tuple[type[Exception], ...]:
    """The exceptions of a failed solve: RuntimeError and, once cvxpy is loaded, its SolverError.

    cvxpy is slow to import and only the cvxpy solver path uses it; before it is loaded, no
    SolverError can have been raised, so it is not imported to be caught.
    """
    errors = sys.modules.get("cvxpy.error")
    return (RuntimeError,) if errors is None else (RuntimeError, errors.SolverError)


class Algorithm1(Planner[ACOSettings]):
    """The paper's Algorithm 1: P4 by ACO online, around the estimate ``p_proj`` of ``S_{n-1}``."""

    name = "alg1"
    settings_class = ACOSettings
    monotone_objective = True
    label = "Algorithm 1 (online ACO)"
    color = "tab:blue"
    marker = "o"

    def plan(self, obs: Observation) -> Plan:
        """Choose ``u_n`` (see the class docstring)."""
        sc = obs.scenario
        estimate = obs.summary.estimate_m
        init = toward(estimate, obs.previous_m, sc)[None, :]
        if obs.summary.region.max_misses > 0:  # (16) of a repaired region is infeasible: no solve
            return Plan(init[0], "fallback: the region was repaired; one step toward the estimate")
        try:
            u, status, iterations, objective = _aco(
                obs.summary.region,
                init,
                obs.previous_m,
                estimate,
                sc,
                self.settings,
                use_inner=True,
                solver_path=self.solver_path,
            )
        except _solve_failures() as exc:
            # The predicted problem is infeasible (an empty region) or the conic solver failed:
            # keep closing in on the estimate rather than hover.
            return Plan(init[0], f"fallback: {exception_line(exc)}; one step toward the estimate")
        return Plan(project_to_step_set(u[0], obs.previous_m, sc), status, iterations, objective)


class Baseline1(Planner[ACOSettings]):
    """The paper's Baseline 1: P3 by ACO offline, with the target known.

    After ``S_0`` it plans all ``N`` waypoints at once (inner radii set to 0, as P3), then flies
    them; the planning time is charged to the first waypoint.
    """

    name = "baseline1"
    settings_class = ACOSettings
    knows_target = True
    monotone_objective = True
    label = "Baseline 1 (offline, target known)"
    color = "tab:green"
    marker = "s"

    _path: FloatArray | None = None  # the offline plan of the current mission

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        """Start a mission: forget any previous plan."""
        super().reset(scenario, rng)
        self._path = None

    def plan(self, obs: Observation) -> Plan:
        """Choose ``u_n`` (see the class docstring)."""
        sc = obs.scenario
        if self._path is None:
            target = np.asarray(sc.target_m, dtype=float)
            init = [obs.previous_m]
            for _ in range(sc.num_waypoints):
                init.append(toward(target, init[-1], sc))
            try:
                path, status, iterations, objective = _aco(
                    obs.summary.region,
                    np.array(init[1:]),
                    obs.previous_m,
                    target,
                    sc,
                    self.settings,
                    use_inner=False,
                    solver_path=self.solver_path,
                )
            except _solve_failures() as exc:
                path, status, iterations, objective = (
                    np.array(init[1:]),
                    f"fallback: {exception_line(exc)}; the straight path",
                    0,
                    (),
                )
            self._path = path
        else:
            status, iterations, objective = "offline plan", 0, ()
        u = project_to_step_set(self._path[obs.n - 1], obs.previous_m, sc)
        return Plan(u, status, iterations, objective)
