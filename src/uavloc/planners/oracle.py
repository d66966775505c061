"""``oracle-ring``: the reference of what knowing the target buys, travel included.

Like Baseline 1, it reads the true target. It flies full steps straight to the ring of the
scenario's best ground distance around the target (:func:`~uavloc.sensing.best_ground_distance_m`,
where the annulus is thinnest), then moves around the ring by the golden angle of a half turn,
``180 (1 - 1/phi) = 68.75`` degrees, per waypoint: an annulus measured from bearing ``b`` cuts the
region along ``b`` and ``b + 180`` alike, and golden-angle bearings keep every prefix of them spread
over the half turn. The same ring flown with no step limit is the ``teleport`` bound of the study
reports (:func:`uavloc.experiments.limits.teleport_scenario`).
"""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from uavloc.planners.base import Observation, Plan, Planner
from uavloc.planners.stepset import project_to_step_set, toward
from uavloc.scenario import Scenario
from uavloc.sensing import best_ground_distance_m

#: Bearing step around the ring, radians: the golden angle of a half turn.
GOLDEN_HALF_TURN_RAD = math.pi * (1.0 - 2.0 / (1.0 + math.sqrt(5.0)))


class OracleRingPlanner(Planner):
    """Straight to the best ring around the true target, then golden-angle steps around it."""

    name: ClassVar[str] = "oracle-ring"
    knows_target: ClassVar[bool] = True

    _ring_m: float = 0.0

    def reset(self, scenario: Scenario, rng: np.random.Generator) -> None:
        """Start a mission: derive the ring's radius from the scenario."""
        super().reset(scenario, rng)
        self._ring_m = best_ground_distance_m(scenario)

    def plan(self, obs: Observation) -> Plan:
        """Choose ``u_n`` (see the module docstring)."""
        sc = obs.scenario
        target = np.asarray(sc.target_m, dtype=float)
        previous = obs.previous_m
        offset = previous - target
        dist = float(np.hypot(*offset))
        if abs(dist - self._ring_m) > 1e-6 * max(self._ring_m, 1.0):
            direction = offset / dist if dist > 0.0 else np.array([1.0, 0.0])
            return Plan(toward(target + self._ring_m * direction, previous, sc), "approach")
        bearing = math.atan2(offset[1], offset[0]) + GOLDEN_HALF_TURN_RAD
        goal = target + self._ring_m * np.array([math.cos(bearing), math.sin(bearing)])
        return Plan(project_to_step_set(goal, previous, sc), "ring")
