"""Planners: the paper's four schemes and peers, behind one interface (:class:`Planner`).

``PLANNERS`` maps each scheme's name to its class; :func:`make_planner` builds one by name.
"""

from __future__ import annotations

from uavloc.errors import ConfigError
from uavloc.planners.aco import ACOSettings, Algorithm1, Baseline1
from uavloc.planners.base import Observation, Plan, Planner, RegionSummary, infeasibility, project_to_step_set
from uavloc.planners.peers import (
    CRBPlanner,
    CRBSettings,
    LawnmowerPlanner,
    LawnmowerSettings,
    OrbitPlanner,
    OrbitSettings,
)
from uavloc.planners.sca import Algorithm2, Baseline2, SCASettings
from uavloc.settings import check_fields

PLANNERS: dict[str, type[Planner]] = {
    "baseline1": Baseline1,
    "alg1": Algorithm1,
    "alg2": Algorithm2,
    "baseline2": Baseline2,
    "crb": CRBPlanner,
    "orbit": OrbitPlanner,
    "lawnmower": LawnmowerPlanner,
}


def make_planner(name: str, **settings: object) -> Planner:
    """Build the planner called ``name``; ``settings`` are fields of its settings class.

    Raises :class:`ConfigError` naming an unknown planner or setting.
    """
    try:
        cls = PLANNERS[name]
    except KeyError:
        raise ConfigError(f"unknown planner {name!r}; choose from {', '.join(PLANNERS)}") from None
    settings_class = getattr(cls, "settings_class", None)
    if settings_class is None:
        if settings:
            raise ConfigError(f"planner {name!r} has no settings, got {', '.join(settings)}")
        return cls()
    check_fields(settings_class, settings, f"planner {name!r}")
    return cls(settings_class(**settings))


__all__ = [
    "PLANNERS",
    "ACOSettings",
    "Algorithm1",
    "Algorithm2",
    "Baseline1",
    "Baseline2",
    "CRBPlanner",
    "CRBSettings",
    "LawnmowerPlanner",
    "LawnmowerSettings",
    "Observation",
    "OrbitPlanner",
    "OrbitSettings",
    "Plan",
    "Planner",
    "RegionSummary",
    "SCASettings",
    "infeasibility",
    "make_planner",
    "project_to_step_set",
]
