"""Planners: the paper's four schemes and peers, behind one contract (:class:`Planner`).

:func:`make_planner` builds one by name, from the built-ins (:data:`BUILTIN_PLANNERS`) or from a
plugin registered under the entry-point group ``uavloc.planners``.
"""

from __future__ import annotations

from uavloc.planners.aco import ACOSettings, Algorithm1, Baseline1
from uavloc.planners.base import NoSettings, Observation, Plan, Planner
from uavloc.planners.peers import (
    CRBPlanner,
    CRBSettings,
    LawnmowerPlanner,
    LawnmowerSettings,
    OrbitPlanner,
    OrbitSettings,
)
from uavloc.planners.registry import BUILTIN_PLANNERS, make_planner, planner_class, planner_names
from uavloc.planners.sca import Algorithm2, Baseline2, SCASettings
from uavloc.planners.stepset import infeasibility, project_to_step_set, toward

__all__ = [
    "BUILTIN_PLANNERS",
    "ACOSettings",
    "Algorithm1",
    "Algorithm2",
    "Baseline1",
    "Baseline2",
    "CRBPlanner",
    "CRBSettings",
    "LawnmowerPlanner",
    "LawnmowerSettings",
    "NoSettings",
    "Observation",
    "OrbitPlanner",
    "OrbitSettings",
    "Plan",
    "Planner",
    "SCASettings",
    "infeasibility",
    "make_planner",
    "planner_class",
    "planner_names",
    "project_to_step_set",
    "toward",
]
