"""The relaxed Chebyshev circle of S_n: the SDP (16), its dual (17) and a fast exact path.

The relaxation replaces ``s s^T`` by ``W >= s s^T`` in (13). Because ``W`` enters (13) and (16)
only through ``w = Tr(W)``, problem (16) is the 3-variable concave QP

    maximize  w - |s|^2
    s.t.      I_k^2 <= |u_k|^2 - 2 u_k.s + w <= O_k^2,   w >= |s|^2,

whose value is ``R^2`` and whose maximizer ``s`` is the relaxed centre. Three solvers live here:

* :func:`relaxed_sdp`: the paper-faithful SDP with the 3x3 PSD block ``[[W, s], [s^T, 1]] >= 0``
  in cvxpy/Clarabel, on centred and scaled data (on the raw numbers Clarabel has declared a
  feasible instance infeasible);
* :func:`relaxed_dual`: the dual (17), returning the weights ``phi``, ``omega`` and ``t``; the
  centre is ``sum_k (phi_k - omega_k) u_k / t`` and ``t = 1`` whenever ``R > 0``;
* :func:`relaxed_fast`: an exact active-set method for the QP. Each step solves the problem on
  the constraints active so far plus the most violated one in closed form (the optimum of a
  strictly concave objective on one, two or three planes is a projection of a point onto a line
  or a point), so it ends in a handful of steps with the exact optimum and its dual weights.

All three agree to solver precision; tests check it on random regions of the paper's model.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from itertools import combinations
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from uavloc.region.region import ConfidenceRegion

FloatArray = NDArray[np.float64]
Plane = tuple[float, float, float, float]  # u_x, u_y, k, sigma (scaled coordinates)

OPTIMAL, INFEASIBLE, UNBOUNDED, UNDEFINED = "optimal", "infeasible", "unbounded", "undefined"


@dataclass(frozen=True)
class RelaxedCircle:
    """Solution of the relaxed problem (16) (or its dual (17)).

    Attributes
    ----------
    center_m : tuple of float or None
        Relaxed Chebyshev centre ``s`` (the estimate of (15)), metres; None unless optimal.
    radius_m : float
        Relaxed radius ``sqrt(Tr(W) - |s|^2)``, metres: an upper bound on the exact radius.
        ``nan`` if infeasible, ``inf`` if unbounded.
    status : str
        ``"optimal"``, ``"infeasible"`` (the relaxed set is empty), ``"unbounded"`` (no finite outer
        radius), ``"undefined"`` (a region that tolerates misses, which (13) does not enclose), or
        a solver's own status string for other failures.
    trace_w : float
        ``w = Tr(W)`` at the optimum, m^2 (``nan`` unless optimal).
    phi, omega : numpy.ndarray
        Dual weights of the outer and inner constraints, one per annulus (zeros where inactive).
    t : float
        The dual's auxiliary variable (1 at any optimum with ``R > 0``).
    cov_m2 : numpy.ndarray or None
        ``W - s s^T`` (2x2, m^2) as returned by the SDP solver; the fast path returns the isotropic
        choice ``(R^2 / 2) I``. Only its trace is determined by (16): it is what Gaussian
        sampling draws from.
    method : str
        ``"fast"``, ``"sdp"`` or ``"dual"``.
    solve_s : float
        Wall time of the solve, seconds.
    """

    center_m: tuple[float, float] | None
    radius_m: float
    status: str
    trace_w: float = math.nan
    phi: FloatArray = field(default_factory=lambda: np.zeros(0))
    omega: FloatArray = field(default_factory=lambda: np.zeros(0))
    t: float = math.nan
    cov_m2: FloatArray | None = None
    method: str = "fast"
    solve_s: float = 0.0

    @property
    def ok(self) -> bool:
        """True if an optimal solution was found."""
        return self.status == OPTIMAL

    @classmethod
    def optimal(
        cls,
        center_m: FloatArray,
        radius_m: float,
        method: str,
        phi: FloatArray,
        omega: FloatArray,
        t: float = 1.0,
        cov_m2: FloatArray | None = None,
        solve_s: float = 0.0,
    ) -> RelaxedCircle:
        """An optimal solution, from its centre (metres) and radius; ``Tr(W) = R^2 + |s|^2``."""
        cx, cy = float(center_m[0]), float(center_m[1])
        return cls(
            (cx, cy),
            radius_m,
            OPTIMAL,
            radius_m * radius_m + cx * cx + cy * cy,
            phi,
            omega,
            t,
            cov_m2,
            method,
            solve_s,
        )


@dataclass(frozen=True)
class ScaledRegion:
    """Region data in shifted, scaled coordinates ``(x - origin) / scale``.

    ``b = O'^2 - |u'|^2`` and ``a = I'^2 - |u'|^2`` are the constants of the constraints
    ``a <= -2 u'.s' + w' <= b``, formed in float64 before any solver sees them: near the optimum
    they are small differences of large squares, which a conic solver would otherwise resolve
    only to its relative tolerance of the squares.
    """

    origin: FloatArray
    scale: float
    u: FloatArray
    inner: FloatArray
    outer: FloatArray
    a: FloatArray
    b: FloatArray


def scale_region(
    region: ConfidenceRegion, origin: FloatArray | None = None, scale: float | None = None
) -> ScaledRegion:
    """Return the region in coordinates ``(x - origin) / scale`` for a conic solver.

    By default it is centred on the smallest outer disk (the region lies in it) and scaled by
    its radius, so that the binding constraints are O(1).
    """
    outer_or_inf = np.where(np.isfinite(region.outer_m), region.outer_m, np.inf)
    tightest = int(np.argmin(outer_or_inf))
    if origin is None:
        # The region lies in its smallest outer disk: centre and scale on it (as the fast path).
        origin = (
            region.centers_m[tightest]
            if np.isfinite(outer_or_inf[tightest])
            else region.centers_m.mean(axis=0)
        )
    if scale is None:
        finite = region.outer_m[np.isfinite(region.outer_m)]
        largest = float(finite.max()) if finite.size else 1.0
        smallest = float(outer_or_inf[tightest]) if finite.size else 1.0
        scale = max(smallest, 1e-6 * largest, 1e-12)
    u = (region.centers_m - origin) / scale
    dist = np.hypot(u[:, 0], u[:, 1])
    inner, outer = region.inner_m / scale, region.outer_m / scale
    with np.errstate(invalid="ignore"):
        b = (outer - dist) * (outer + dist)
    return ScaledRegion(origin, scale, u, inner, outer, (inner - dist) * (inner + dist), b)


def _trivial(region: ConfidenceRegion, method: str) -> RelaxedCircle | None:
    """Answer regions with no annulus or no finite outer radius without a solver.

    The relaxation (13) encloses the intersection of all annuli only: for a region that tolerates
    misses (``max_misses > 0``) it is ``"undefined"``.
    """
    k = len(region)
    if region.max_misses > 0:
        return RelaxedCircle(None, math.nan, UNDEFINED, phi=np.zeros(k), omega=np.zeros(k), method=method)
    if k == 0 or not region.is_bounded:
        return RelaxedCircle(None, math.inf, UNBOUNDED, phi=np.zeros(k), omega=np.zeros(k), method=method)
    return None


# --------------------------------------------------------------------------- fast exact path
def relaxed_fast(region: ConfidenceRegion, tol: float = 1e-12) -> RelaxedCircle:
    """Solve (16) exactly by a small active-set method (no conic solver).

    Every constraint has the form ``sigma_i (w - 2 u_i.s - k_i) <= 0`` (``sigma = +1`` and
    ``k = O^2 - |u|^2`` for an outer bound, ``sigma = -1`` and ``k = I^2 - |u|^2`` for an inner
    one), in scaled coordinates. Starting from the tightest outer bound alone, each step adds the
    most violated constraint; the new optimum lies on it (the old optimum violates it and the
    objective is strictly concave in ``s`` and increasing in ``w``), so it is the best feasible
    candidate among the closed-form optima on that plane and at most two active planes.
    The optimum strictly decreases at each step, so the method terminates.

    Parameters
    ----------
    region : ConfidenceRegion
        The region ``S_n``.
    tol : float
        Feasibility tolerance on the scaled constraints (squared radii divided by the scale^2).
    """
    t0 = time.perf_counter()
    centers, inner_m, outer_m = region.centers_m, region.inner_m, region.outer_m
    k = len(inner_m)
    finite = np.isfinite(outer_m)
    trivial = _trivial(region, "fast")
    if trivial is not None:
        return trivial
    # Centre on the smallest outer disk and scale by its radius: the region lies in that disk,
    # so R <= 1 in these units and the binding constraints are O(1) however far other waypoints
    # are (a constraint of a far, huge annulus is then a large number that is far from binding).
    tightest = int(np.argmin(np.where(finite, outer_m, np.inf)))
    origin = centers[tightest]
    scale = max(float(outer_m[tightest]), 1e-6 * float(outer_m[finite].max()), 1e-12)
    u = (centers - origin) / scale
    uu = u[:, 0] * u[:, 0] + u[:, 1] * u[:, 1]
    # Rows 0..K-1 are the outer bounds, K..2K-1 the inner ones: sigma (w - 2 u.s) <= sigma k.
    # A missing outer bound has k = inf and an inner radius 0 only restates w >= |s|^2 - |s - u|^2
    # (slack whenever R^2 >= 0), so every annulus keeps both rows and no index bookkeeping is needed.
    kk = np.concatenate([(outer_m / scale) ** 2 - uu, (inner_m / scale) ** 2 - uu])
    g = np.empty((2 * k, 3))
    g[:k, :2] = -2.0 * u
    g[k:, :2] = 2.0 * u
    g[:k, 2] = 1.0
    g[k:, 2] = -1.0
    h = np.concatenate([kk[:k], -kk[k:]])
    ux, uy, kl = u[:, 0].tolist() * 2, u[:, 1].tolist() * 2, kk.tolist()
    planes = [(ux[i], uy[i], kl[i], 1.0 if i < k else -1.0) for i in range(2 * k)]

    active = [int(np.argmin(outer_m))]
    x = _plane_optimum([planes[active[0]]])
    assert x is not None
    status = OPTIMAL
    for _ in range(8 * k + 10):
        viol = g @ x - h
        worst = int(viol.argmax())
        if viol[worst] <= tol:
            break
        x_new, active_new = _add_constraint(active, worst, planes, tol)
        if x_new is None:
            status = INFEASIBLE
            break
        x, active = x_new, active_new
    else:  # pragma: no cover - the strict decrease bounds the loop far below this cap
        status = "iteration_limit"

    r2 = x[2] - x[0] * x[0] - x[1] * x[1]
    if status == OPTIMAL and r2 < -tol:
        status = INFEASIBLE  # the polyhedron is not empty, but w >= |s|^2 cannot hold
    if status != OPTIMAL:
        return RelaxedCircle(
            None,
            math.nan,
            status,
            phi=np.zeros(k),
            omega=np.zeros(k),
            method="fast",
            solve_s=time.perf_counter() - t0,
        )
    radius = math.sqrt(max(r2, 0.0)) * scale
    weights = np.zeros(2 * k)
    weights[active] = _active_weights(active, planes, x, g)
    phi, omega = weights[:k], weights[k:]
    center = np.array([x[0] * scale + float(origin[0]), x[1] * scale + float(origin[1])])
    iso = np.array([[0.5 * radius * radius, 0.0], [0.0, 0.5 * radius * radius]])  # docs/decisions.md
    return RelaxedCircle.optimal(center, radius, "fast", phi, omega, 1.0, iso, time.perf_counter() - t0)


def _active_weights(
    active: list[int], planes: list[Plane], x: tuple[float, float, float], g: FloatArray
) -> list[float]:
    """Dual weights of the active constraints from stationarity ``(-2 s, 1) = sum_i lambda_i g_i``.

    With ``w`` eliminated this is ``sum_i sigma_i lambda_i = 1`` and ``sum_i sigma_i lambda_i u_i = s``:
    ``s`` as an affine combination of the active centres. Solved in closed form for one or two
    active constraints and for three independent ones; degenerate cases go to NNLS.
    """
    if len(active) == 1:
        return [1.0]
    sx, sy = x[0], x[1]
    if len(active) == 2:
        (ux, uy, _, s1), (vx, vy, _, s2) = planes[active[0]], planes[active[1]]
        dx, dy = ux - vx, uy - vy
        n2 = dx * dx + dy * dy
        if n2 > 1e-24:
            a = ((sx - vx) * dx + (sy - vy) * dy) / n2  # s = a u + (1 - a) v
            lam = [a * s1, (1.0 - a) * s2]
            if min(lam) >= -1e-9:
                return [max(v, 0.0) for v in lam]
    elif len(active) == 3:
        (ax_, ay_, _, s1), (bx, by, _, s2), (cx, cy, _, s3) = (planes[i] for i in active)
        det = (bx - ax_) * (cy - ay_) - (by - ay_) * (cx - ax_)
        if abs(det) > 1e-14:
            # barycentric coordinates of s in the triangle of the three centres
            lb = ((sx - ax_) * (cy - ay_) - (sy - ay_) * (cx - ax_)) / det
            lc = ((bx - ax_) * (sy - ay_) - (by - ay_) * (sx - ax_)) / det
            lam = [(1.0 - lb - lc) * s1, lb * s2, lc * s3]
            if min(lam) >= -1e-9:
                return [max(v, 0.0) for v in lam]
    lam, _ = nnls(g[active].T, np.array([-2.0 * sx, -2.0 * sy, 1.0]))
    return lam.tolist()


def _plane_optimum(planes: list[Plane]) -> tuple[float, float, float] | None:
    """Maximize ``w - |s|^2`` with every given constraint tight: ``w = k_i + 2 u_i.s``.

    On the first plane the objective is ``k_1 + |u_1|^2 - |s - u_1|^2``; the other planes add the
    linear equations ``2 (u_1 - u_j).s = k_j - k_1``, so the optimum projects ``u_1`` onto their
    solution set. Returns None if the equations are inconsistent or degenerate.
    """
    ux, uy, k1 = planes[0][:3]
    if len(planes) == 1:
        sx, sy = ux, uy
    elif len(planes) == 2:
        vx, vy, kj = planes[1][:3]
        ax, ay, b = 2.0 * (ux - vx), 2.0 * (uy - vy), kj - k1
        n2 = ax * ax + ay * ay
        if n2 <= 1e-24:
            return None
        f = (b - ax * ux - ay * uy) / n2
        sx, sy = ux + f * ax, uy + f * ay
    else:
        (vx, vy, kj), (zx, zy, kl) = planes[1][:3], planes[2][:3]
        a11, a12, b1 = 2.0 * (ux - vx), 2.0 * (uy - vy), kj - k1
        a21, a22, b2 = 2.0 * (ux - zx), 2.0 * (uy - zy), kl - k1
        det = a11 * a22 - a12 * a21
        if abs(det) <= 1e-14 * (a11 * a11 + a12 * a12 + a21 * a21 + a22 * a22 + 1e-300):
            return None
        sx = (b1 * a22 - a12 * b2) / det
        sy = (a11 * b2 - a21 * b1) / det
    return sx, sy, k1 + 2.0 * (ux * sx + uy * sy)


def _add_constraint(
    active: list[int], new: int, planes: list[Plane], tol: float
) -> tuple[tuple[float, float, float] | None, list[int]]:
    """Optimum over ``active + [new]`` with ``new`` tight, and the constraints tight there.

    Every feasible candidate's value is at most the optimum and the optimum is a candidate, so the
    candidates are tried in decreasing value and the first feasible one wins. Only a degenerate
    (over-determined) optimum needs the fallback over all subsets of the pool.
    """
    pool = [*active, new]
    pool_planes = [planes[i] for i in pool]
    first = ((new, *rest) for size in (0, 1, 2) for rest in combinations(active, size))
    fallback = (c for size in (1, 2, 3) for c in combinations(pool, size))
    for attempt in (first, fallback):
        cands = []
        for subset in attempt:
            x = _plane_optimum([planes[i] for i in subset])
            if x is not None:
                cands.append((x[2] - x[0] * x[0] - x[1] * x[1], x))
        cands.sort(key=lambda c: -c[0])
        for _, (sx, sy, w) in cands:
            slack = [sig * (w - 2.0 * (ux * sx + uy * sy) - kk) for ux, uy, kk, sig in pool_planes]
            if max(slack) <= tol:
                return (sx, sy, w), [i for i, v in zip(pool, slack, strict=True) if v >= -1e3 * tol]
    return None, active


# --------------------------------------------------------------------------- cvxpy reference paths
def relaxed_sdp(region: ConfidenceRegion, solver: str = "CLARABEL", refine: bool = True) -> RelaxedCircle:
    """Solve the paper's SDP (16) with the 3x3 PSD block ``[[W, s], [s^T, 1]] >= 0`` in cvxpy.

    The data are centred on the smallest outer disk and divided by its radius (the region lies in it).
    With ``refine`` (default) the SDP is solved a second time in coordinates centred on the first
    solution and scaled by its radius: the same problem, but the solver then resolves ``R^2``
    instead of the squared radii (~1e6 m^2) that it is a small difference of. ``cov_m2`` is the
    solver's ``W - s s^T``; the dual weights are the multipliers of the range constraints.
    """
    return _reference(region, "sdp", _solve_sdp, solver, refine)


def relaxed_dual(region: ConfidenceRegion, solver: str = "CLARABEL", refine: bool = True) -> RelaxedCircle:
    """Solve the dual (17) in cvxpy and recover the centre ``sum (phi - omega) u / t``.

    The dual minimizes ``sum_k [(omega_k - phi_k)|u_k|^2 + phi_k O_k^2 - omega_k I_k^2]`` plus
    ``|sum_k (phi_k - omega_k) u_k|^2 / t`` over ``phi, omega >= 0`` and ``t >= 1`` with
    ``sum_k (phi_k - omega_k) = t``; its optimal value is ``R^2``. Annuli without a finite outer
    radius get ``phi_k = 0``. Centred, scaled and (with ``refine``) solved again about its own first
    centre, as :func:`relaxed_sdp`.
    """
    return _reference(region, "dual", _solve_dual, solver, refine)


def _reference(
    region: ConfidenceRegion,
    method: str,
    solve: Callable[[ScaledRegion, str], RelaxedCircle],
    solver: str,
    refine: bool,
) -> RelaxedCircle:
    """A cvxpy path: trivial regions answered directly, then one solve, then the refined one."""
    t0 = time.perf_counter()
    trivial = _trivial(region, method)
    if trivial is not None:
        return trivial
    sol = solve(scale_region(region), solver)
    if refine and sol.ok and sol.radius_m > 0:
        second = solve(scale_region(region, np.asarray(sol.center_m), sol.radius_m), solver)
        sol = second if second.ok else sol
    return dataclasses.replace(sol, solve_s=time.perf_counter() - t0)


def _failed(status: str, k: int, method: str) -> RelaxedCircle:
    return RelaxedCircle(None, math.nan, status, phi=np.zeros(k), omega=np.zeros(k), method=method)


#: Clarabel's stopping tolerances for the reference solves (its defaults are 1e-8): the refined
#: problems are well scaled, and 1e-10 lets the SDP resolve the centre to ~1e-7 of the radius.
SOLVER_OPTIONS: dict[str, dict[str, float]] = {
    "CLARABEL": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10, "tol_ktratio": 1e-8},
}


def sdp_range_constraints(sc: ScaledRegion) -> tuple[Any, Any, list[Any]]:
    """The SDP form of the set (13) in scaled coordinates: variables ``(W, s)`` and constraints.

    ``[[W, s], [s^T, 1]] >= 0`` and ``a_k <= Tr(W) - 2 u_k.s <= b_k`` (``b_k`` only for finite
    outer radii). Shared by the relaxed circle (16) and the projection SDP of the estimate.
    Returns ``(W, s, constraints)``; ``constraints[2]`` are the inner and ``constraints[3]`` (if
    present) the outer bounds, whose multipliers are the dual weights ``omega`` and ``phi``.
    """
    import cvxpy as cp

    big = cp.Variable((3, 3), symmetric=True)
    w_mat, s = big[:2, :2], big[:2, 2]
    lin = cp.trace(w_mat) - 2.0 * (sc.u @ s)
    finite = np.isfinite(sc.outer)
    cons = [big >> 0, big[2, 2] == 1, lin >= sc.a]
    if np.any(finite):
        cons.append(lin[np.flatnonzero(finite)] <= sc.b[finite])
    return w_mat, s, cons


def solve_conic(problem: Any, solver: str) -> str:
    """Solve a cvxpy problem; return ``"optimal"`` (accurate or not) or why not, in one line."""
    import cvxpy as cp

    try:
        problem.solve(solver=solver, **SOLVER_OPTIONS.get(solver, {}))
    except cp.error.SolverError as exc:
        return f"solver_error: {exc}".splitlines()[0]
    if problem.status in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE):
        return OPTIMAL
    if problem.status in (cp.INFEASIBLE, cp.INFEASIBLE_INACCURATE):
        return INFEASIBLE
    if problem.status in (cp.UNBOUNDED, cp.UNBOUNDED_INACCURATE):
        return UNBOUNDED
    return str(problem.status)


def _solve_sdp(sc: ScaledRegion, solver: str) -> RelaxedCircle:
    import cvxpy as cp

    k = len(sc.u)
    w_mat, s, cons = sdp_range_constraints(sc)
    prob = cp.Problem(cp.Maximize(cp.trace(w_mat) - cp.sum_squares(s)), cons)
    status = solve_conic(prob, solver)
    if status != OPTIMAL:
        return _failed(status, k, "sdp")
    s_val = np.asarray(s.value, dtype=float)
    w_val = np.asarray(w_mat.value, dtype=float)
    r2 = max(float(np.trace(w_val) - s_val @ s_val), 0.0)
    finite = np.isfinite(sc.outer)
    phi = np.zeros(k)
    omega = np.maximum(np.asarray(cons[2].dual_value, dtype=float).reshape(-1), 0.0)
    if np.any(finite):
        phi[finite] = np.maximum(np.asarray(cons[3].dual_value, dtype=float).reshape(-1), 0.0)
    cov = (w_val - np.outer(s_val, s_val)) * sc.scale**2
    center, radius = s_val * sc.scale + sc.origin, math.sqrt(r2) * sc.scale
    return RelaxedCircle.optimal(center, radius, "sdp", phi, omega, float(phi.sum() - omega.sum()), cov)


def _solve_dual(sc: ScaledRegion, solver: str) -> RelaxedCircle:
    import cvxpy as cp

    k = len(sc.u)
    finite = np.isfinite(sc.outer)
    phi = cp.Variable(k, nonneg=True)
    omega = cp.Variable(k, nonneg=True)
    t = cp.Variable()
    net = phi - omega
    # sum (omega - phi)|u|^2 + phi O^2 - omega I^2 = sum phi b - omega a  (shifted, scaled data)
    objective = np.where(finite, sc.b, 0.0) @ phi - sc.a @ omega + cp.quad_over_lin(sc.u.T @ net, t)
    cons = [cp.sum(net) == t, t >= 1]
    if not np.all(finite):
        cons.append(phi[np.flatnonzero(~finite)] == 0)
    prob = cp.Problem(cp.Minimize(objective), cons)
    status = solve_conic(prob, solver)
    if status != OPTIMAL:
        # An unbounded dual certifies an empty (infeasible) primal.
        return _failed(INFEASIBLE if status == UNBOUNDED else status, k, "dual")
    phi_v, omega_v, t_v = np.maximum(phi.value, 0.0), np.maximum(omega.value, 0.0), float(t.value)
    center = sc.u.T @ (phi_v - omega_v) / t_v * sc.scale + sc.origin
    radius = math.sqrt(max(float(prob.value), 0.0)) * sc.scale
    return RelaxedCircle.optimal(center, radius, "dual", phi_v, omega_v, t_v)


def dual_objective(region: ConfidenceRegion, phi: FloatArray, omega: FloatArray, t: float) -> float:
    """Evaluate the dual objective (17) at given weights, in m^2 (no scaling).

    Any feasible ``(phi, omega, t)`` gives an upper bound on the relaxed ``R^2`` (weak duality).
    """
    u = region.centers_m
    uu = np.einsum("ij,ij->i", u, u)
    net = np.asarray(phi) - np.asarray(omega)
    outer2 = np.where(np.isfinite(region.outer_m), region.outer_m, 0.0) ** 2
    v = u.T @ net
    return float(-(uu @ net) + outer2 @ phi - (region.inner_m**2) @ omega + (v @ v) / t)


def relaxed_circle(region: ConfidenceRegion, method: str = "fast") -> RelaxedCircle:
    """Return the relaxed Chebyshev circle by ``method``: ``"fast"``, ``"sdp"`` or ``"dual"``."""
    solvers = {"fast": relaxed_fast, "sdp": relaxed_sdp, "dual": relaxed_dual}
    try:
        return solvers[method](region)
    except KeyError:
        raise ValueError(f"unknown relaxed method {method!r}; choose one of {', '.join(solvers)}") from None
