"""The conformance check every planner passes (run over all registered planners by the tests)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from uavloc.mission import MissionSettings, fly
from uavloc.planners.base import Planner, infeasibility
from uavloc.scenario import Scenario

PlannerFactory = Callable[[], Planner]

#: Slack on "the objective never increases": the conic subproblems are solved to ~1e-8 of
#: their scale, which near a zero objective needs an absolute floor (in the planner's units).
MONOTONE_RTOL = 1e-7
MONOTONE_ATOL = 1e-9


def increases(objective: tuple[float, ...]) -> bool:
    """True if the trace rises anywhere by more than the solvers' tolerance."""
    obj = np.asarray(objective, dtype=float)
    return bool(obj.size > 1 and np.any(np.diff(obj) > MONOTONE_RTOL * np.abs(obj[:-1]) + MONOTONE_ATOL))


def check_planner(factory: PlannerFactory, scenario: Scenario | None = None, seed: int = 7) -> list[str]:
    """Run the conformance check on a planner; return the problems found (empty if it conforms).

    On a short mission of the paper's scenario (4 planned waypoints):

    1. every waypoint is finite and in ``U_n(u_{n-1})``, and the record's status and iterations
       have the right types;
    2. the same seed gives the same waypoints, to the bit;
    3. a planner that does not know the target plans the same waypoints when only
       ``scenario.target_m`` changes and the measurements stay those of the true target: it
       cannot be reading the target;
    4. if it declares a monotone objective, the reported objective never increases (to
       :data:`MONOTONE_RTOL`).
    """
    sc = (scenario or Scenario.paper()).replace(num_waypoints=4)
    settings = MissionSettings(estimator="exact")
    problems: list[str] = []
    first = fly(sc, factory(), seed, settings)
    waypoints = first.waypoints_m
    for prev, rec in zip(first.records[:-1], first.records[1:], strict=True):
        if rec.n < 1:
            continue
        why = infeasibility([rec.x, rec.y], [prev.x, prev.y], sc)
        if why:
            problems.append(f"waypoint {rec.n} {why}")
        if not isinstance(rec.iterations, int) or not isinstance(rec.status, str):
            problems.append(f"waypoint {rec.n}: Plan.iterations must be int and Plan.status str")
        if rec.status.startswith("fallback"):
            problems.append(f"waypoint {rec.n}: the planner fell back ({rec.status})")
    if not np.array_equal(waypoints, fly(sc, factory(), seed, settings).waypoints_m):
        problems.append("the same seed gave different waypoints")
    planner = factory()
    if not planner.knows_target:
        moved = sc.replace(target_m=(sc.target_m[0] - 3.0, sc.target_m[1] + 2.0))
        other = fly(moved, planner, seed, settings, measurement_target_m=sc.target_m)
        if not np.array_equal(waypoints, other.waypoints_m):
            problems.append("waypoints depend on scenario.target_m although knows_target is False")
    if planner.monotone_objective:
        for rec in first.records:
            if increases(rec.objective):
                problems.append(f"waypoint {rec.n}: the objective increased: {list(rec.objective)}")
    return problems
