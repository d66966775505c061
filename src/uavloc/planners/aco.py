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

import contextlib
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import numpy as np
from cvxpy.error import SolverError
from numpy.typing import NDArray

from uavloc.errors import ConfigError
from uavloc.planners.base import Observation, Plan, Planner
from uavloc.planners.stepset import project_to_step_set, toward
from uavloc.region import ConfidenceRegion, relaxed_fast
from uavloc.scenario import Scenario
from uavloc.sensing import OUTER_MODELS, OuterModelName, OuterRadiusModel

FloatArray = NDArray[np.float64]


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
    c1: float = 100.0
    c2: float = 100.0
    max_iter: int = 50
    rtol: float = 1e-6
    tol_m: float = 1e-2
    outer_model: OuterModelName = "paper"

    def __post_init__(self) -> None:
        if self.formulation not in ("penalty", "direct"):
            raise ConfigError(f"formulation = {self.formulation!r} must be 'penalty' or 'direct'")
        if self.outer_model not in OUTER_MODELS:
            raise ConfigError(f"outer_model = {self.outer_model!r} must be one of {', '.join(OUTER_MODELS)}")
        if not (self.c1 > 0 and self.c2 > 0):
            raise ConfigError(f"penalties c1 = {self.c1}, c2 = {self.c2} must be > 0")
        if self.max_iter < 1 or self.rtol < 0 or self.tol_m <= 0:
            raise ConfigError("max_iter must be >= 1, rtol >= 0 and tol_m > 0")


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
    """Scaled centres and the constants ``b = O^2 - |u|^2``, ``a = I^2 - |u|^2`` of the known annuli."""
    u = frame.to(region.centers_m)
    d = np.hypot(u[:, 0], u[:, 1])
    outer = region.outer_m / frame.scale
    inner = region.inner_m / frame.scale if use_inner else np.zeros(len(region))
    return u, (outer - d) * (outer + d), (inner - d) * (inner + d)


# --------------------------------------------------------------------------- direct formulation
def _direct_weights(
    known: ConfidenceRegion, new_u: FloatArray, pred: OuterRadiusModel, frame: _Frame, use_inner: bool
) -> tuple[FloatArray, FloatArray, float, float]:
    """Block 1 of the direct formulation: the exact dual (17) of the predicted region.

    Returns the weights ``phi`` (known then new), ``omega`` (known), the optimal value ``R^2``
    (scaled) and ``t`` (1 at any optimum with ``R > 0``).
    """
    dist = np.hypot(*frame.to(new_u).T)
    inner = known.inner_m if use_inner else np.zeros(len(known))
    predicted = known.with_annuli(
        new_u, np.zeros(len(new_u)), pred.outer_m(np.atleast_1d(dist)) * frame.scale
    )
    predicted = ConfidenceRegion(
        predicted.centers_m, np.concatenate([inner, np.zeros(len(new_u))]), predicted.outer_m
    )
    sol = relaxed_fast(predicted)
    if not sol.ok:
        raise RuntimeError(f"predicted relaxed problem is {sol.status}")
    return sol.phi, sol.omega[: len(known)], (sol.radius_m / frame.scale) ** 2, 1.0


def _chained_steps(u: Any, start: Any, lo: Any, hi: Any) -> list[Any]:
    """Constraints of ``u in U``: steps of at most one (step units) from ``start`` and in the area."""
    import cvxpy as cp

    m = u.shape[0]
    steps = [cp.norm(u[0] - start) <= 1.0]
    steps += [cp.norm(u[i] - u[i - 1]) <= 1.0 for i in range(1, m)]
    ones = np.ones((m, 1))
    return [
        *steps,
        u >= ones @ cp.reshape(lo, (1, 2), order="C"),
        u <= ones @ cp.reshape(hi, (1, 2), order="C"),
    ]


class _DirectWaypointStep:
    """Block 2 of the direct formulation for ``m`` waypoints chained from ``u_{n-1}``, in cvxpy.

    ``min |v + sum_n phi_n u_n|^2 + sum_n phi_n (a D_n^3 + b D_n^4) + eps |u - u_cur|^2`` over the
    chained step disks and the area. ``v`` collects the known annuli; compiled once per shape.
    """

    def __init__(self, m: int, pred: OuterRadiusModel) -> None:
        import cvxpy as cp

        self.u = cp.Variable((m, 2))
        self.v = cp.Parameter(2)
        self.phi = cp.Parameter(m, nonneg=True)
        self.cur = cp.Parameter((m, 2))
        self.start = cp.Parameter(2)
        self.lo = cp.Parameter(2)
        self.hi = cp.Parameter(2)
        self.eps = cp.Parameter(nonneg=True)
        big_d = (
            cp.norm(cp.hstack([self.u, np.full((m, 1), pred.height_m)]), 2, axis=1)
            if pred.height_m
            else cp.norm(self.u, 2, axis=1)
        )
        cost = cp.sum_squares(self.v + self.phi @ self.u)
        cost += self.phi @ (pred.a * cp.power(big_d, 3) + pred.b * cp.power(big_d, 4))
        cost += self.eps * cp.sum_squares(self.u - self.cur)
        self.problem = cp.Problem(cp.Minimize(cost), _chained_steps(self.u, self.start, self.lo, self.hi))

    def solve(
        self,
        v: FloatArray,
        phi: FloatArray,
        cur: FloatArray,
        start: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
    ) -> FloatArray:
        self.v.value, self.phi.value, self.cur.value = v, np.maximum(phi, 0.0), cur
        self.start.value, self.lo.value, self.hi.value = start, lo, hi
        # A proximal weight far below the objective's scale: it only breaks ties (phi_n = 0).
        self.eps.value = 1e-9
        self.problem.solve(solver="CLARABEL")
        if self.u.value is None:
            raise RuntimeError(f"waypoint step status {self.problem.status}")
        return np.asarray(self.u.value, dtype=float)


# --------------------------------------------------------------------------- penalty formulation
class _PenaltyWeightStep:
    """Block 1 of the paper's penalized P3/P4: weights and ``z`` for fixed waypoints, in cvxpy.

    Variables: ``phi_k, omega_k >= 0`` of the known annuli, ``z_n``, ``phi_n >= 0`` of the new
    ones, ``t >= 1``. Objective, with ``S = sum_k (phi_k - omega_k)``::

        sum_k (phi_k b_k - omega_k a_k) + |sum_k (phi_k - omega_k) u_k + sum_n z_n|^2 / t
        + c1 sum_n |z_n - phi_n u_n|^2 + c2 (S + sum_n phi_n - t)^2
        + sum_n [a r_n^3 / phi_n^2 + b r_n^4 / phi_n^3]   (r_n >= |(z_n, phi_n height)|)

    (the terms ``phi |p|^2 - 2 z.p`` of (21) vanish with ``p`` at the origin).
    """

    def __init__(
        self,
        u_known: FloatArray,
        b_known: FloatArray,
        a_known: FloatArray,
        m: int,
        pred: OuterRadiusModel,
        settings: ACOSettings,
        use_inner: bool,
    ) -> None:
        import cvxpy as cp

        k = len(u_known)
        self.u_new = cp.Parameter((m, 2))
        self.phi_k = cp.Variable(k, nonneg=True)
        self.omega_k = cp.Variable(k, nonneg=True)
        self.z = cp.Variable((m, 2))
        self.phi_n = cp.Variable(m, nonneg=True)
        self.t = cp.Variable()
        r = cp.Variable(m, nonneg=True)
        tau3 = cp.Variable(m, nonneg=True)
        tau4 = cp.Variable(m, nonneg=True)
        net = self.phi_k - self.omega_k
        finite = np.isfinite(b_known)
        b = np.where(finite, b_known, 0.0)
        objective = b @ self.phi_k - a_known @ self.omega_k
        objective += cp.quad_over_lin(u_known.T @ net + cp.sum(self.z, axis=0), self.t)
        phi_cols = cp.reshape(self.phi_n, (m, 1), order="C") @ np.ones((1, 2))
        objective += settings.c1 * cp.sum_squares(self.z - cp.multiply(phi_cols, self.u_new))
        objective += settings.c2 * cp.square(cp.sum(net) + cp.sum(self.phi_n) - self.t)
        objective += pred.a * cp.sum(tau3) + pred.b * cp.sum(tau4)
        cons = [self.t >= 1]
        if not np.all(finite):
            cons.append(self.phi_k[np.flatnonzero(~finite)] == 0)
        if not use_inner:
            cons.append(self.omega_k == 0)
        for i in range(m):
            lifted = cp.hstack([self.z[i], pred.height_m * self.phi_n[i]]) if pred.height_m else self.z[i]
            cons += [
                cp.norm(lifted) <= r[i],
                cp.PowCone3D(tau3[i], self.phi_n[i], r[i], 1.0 / 3.0),
                cp.PowCone3D(tau4[i], self.phi_n[i], r[i], 1.0 / 4.0),
            ]
        self.problem = cp.Problem(cp.Minimize(objective), cons)

    def solve(self, u_new: FloatArray) -> tuple[FloatArray, FloatArray, float]:
        import cvxpy as cp

        self.u_new.value = u_new
        with contextlib.suppress(cp.error.SolverError):
            self.problem.solve(solver="CLARABEL")
        if self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            # Clarabel stalls on a few penalty problems (conditioning, not infeasibility): try SCS.
            self.problem.solve(solver="SCS", eps_abs=1e-9, eps_rel=1e-9, max_iters=20_000)
        if self.z.value is None or self.problem.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
            raise RuntimeError(f"ACO weight step status {self.problem.status}")
        return (
            np.asarray(self.z.value, dtype=float),
            np.maximum(np.asarray(self.phi_n.value, dtype=float), 0.0),
            float(self.problem.value),
        )


class _PenaltyWaypointStep:
    """Block 2 of the penalized problem for ``m > 1`` chained waypoints: ``min sum_n |z_n - phi_n u_n|^2``.

    That is ``sum_n phi_n^2 |u_n - z_n / phi_n|^2`` over the chained step disks and the area.
    """

    def __init__(self, m: int) -> None:
        import cvxpy as cp

        self.u = cp.Variable((m, 2))
        # sum_n w_n |u_n - target_n|^2 written as |sqrt(w) u - sqrt(w) target|^2 keeps it DPP.
        self.root_w = cp.Parameter((m, 1), nonneg=True)
        self.scaled_target = cp.Parameter((m, 2))
        self.start, self.lo, self.hi = cp.Parameter(2), cp.Parameter(2), cp.Parameter(2)
        cost = cp.sum_squares(cp.multiply(self.root_w @ np.ones((1, 2)), self.u) - self.scaled_target)
        self.problem = cp.Problem(cp.Minimize(cost), _chained_steps(self.u, self.start, self.lo, self.hi))

    def solve(
        self,
        z: FloatArray,
        phi: FloatArray,
        cur: FloatArray,
        start: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
    ) -> FloatArray:
        active = phi > 1e-9
        target = np.where(active[:, None], z / np.where(active, phi, 1.0)[:, None], cur)  # z_n / phi_n
        root_w = np.where(active, phi, 1e-5)[:, None]  # weight phi_n^2 (a vanishing tie-breaker if 0)
        self.root_w.value = root_w
        self.scaled_target.value = root_w * target
        self.start.value, self.lo.value, self.hi.value = start, lo, hi
        self.problem.solve(solver="CLARABEL")
        if self.u.value is None:
            raise RuntimeError(f"ACO waypoint step status {self.problem.status}")
        return np.asarray(self.u.value, dtype=float)


# --------------------------------------------------------------------------- the ACO loop
def _aco(
    known: ConfidenceRegion,
    init_m: FloatArray,
    start_m: FloatArray,
    point_m: FloatArray,
    scenario: Scenario,
    settings: ACOSettings,
    use_inner: bool,
) -> tuple[FloatArray, str, int, tuple[float, ...]]:
    """Run ACO for the waypoints ``init_m`` (shape (m, 2)) chained from ``start_m``.

    Returns the waypoints (metres), the status, the iterations and the objective after each.
    """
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
        step = _DirectWaypointStep(m, pred)
        u_known = frame.to(known.centers_m)
        k = len(known)
        phi, omega, value, _t = _direct_weights(known, frame.back(u), pred, frame, use_inner)
        objective.append(value)
        for _ in range(settings.max_iter):
            nxt = step.solve(u_known.T @ (phi[:k] - omega), phi[k:], u, start, lo, hi)
            phi_n, omega_n, value_n, _t = _direct_weights(known, frame.back(nxt), pred, frame, use_inner)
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
    weights = _PenaltyWeightStep(u_known, b_known, a_known, m, pred, settings, use_inner)
    waypoint_step = None if single else _PenaltyWaypointStep(m)
    for _ in range(settings.max_iter):
        z, phi, value = weights.solve(u)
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
            nxt = waypoint_step.solve(z, phi, u, start, lo, hi)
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


def _reason(exc: Exception) -> str:
    return f"{type(exc).__name__}: {exc}".splitlines()[0][:160]


class Algorithm1(Planner):
    """The paper's Algorithm 1: P4 by ACO online, around the estimate ``p_proj`` of ``S_{n-1}``."""

    name: ClassVar[str] = "alg1"
    settings_class: ClassVar[type] = ACOSettings
    monotone_objective: ClassVar[bool] = True

    def plan(self, obs: Observation) -> Plan:
        """Choose ``u_n`` (see the class docstring)."""
        sc = obs.scenario
        estimate = obs.summary.estimate_m
        init = toward(estimate, obs.previous_m, sc)[None, :]
        try:
            u, status, iterations, objective = _aco(
                obs.summary.region, init, obs.previous_m, estimate, sc, self.settings, use_inner=True
            )
        except (RuntimeError, SolverError) as exc:
            # The predicted problem is infeasible (an empty region) or the conic solver failed:
            # keep closing in on the estimate rather than hover.
            return Plan(init[0], f"fallback: {_reason(exc)}; one step toward the estimate")
        return Plan(project_to_step_set(u[0], obs.previous_m, sc), status, iterations, objective)


class Baseline1(Planner):
    """The paper's Baseline 1: P3 by ACO offline, with the target known.

    After ``S_0`` it plans all ``N`` waypoints at once (inner radii set to 0, as P3), then flies
    them; the planning time is charged to the first waypoint.
    """

    name: ClassVar[str] = "baseline1"
    settings_class: ClassVar[type] = ACOSettings
    knows_target: ClassVar[bool] = True
    monotone_objective: ClassVar[bool] = True

    _path: FloatArray | None = None  # the offline plan of the current mission

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        """Start a mission: forget any previous plan or compiled subproblem."""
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
                )
            except (RuntimeError, SolverError) as exc:
                path, status, iterations, objective = (
                    np.array(init[1:]),
                    f"fallback: {_reason(exc)}; the straight path",
                    0,
                    (),
                )
            self._path = path
        else:
            status, iterations, objective = "offline plan", 0, ()
        u = project_to_step_set(self._path[obs.n - 1], obs.previous_m, sc)
        return Plan(u, status, iterations, objective)
