"""What is physically possible: the ``teleport`` bound of a study's episodes.

``oracle-ring`` (:mod:`uavloc.planners.oracle`) knows the target and flies straight to the best
ring around it, then spreads its bearings. The ``teleport`` bound is the same ring with no step
limit: the oracle flown in a copy of the scenario whose step bound spans the whole area, so that it
is on the ring from its first planned waypoint. It sees the same measurement noise as the
episode (the same seed), so the comparison with every planner of that episode is paired.
"""

from __future__ import annotations

import math

import numpy as np

from uavloc.mission import MissionSettings, fly
from uavloc.planners.oracle import OracleRingPlanner
from uavloc.scenario import Scenario


def teleport_scenario(scenario: Scenario) -> Scenario:
    """The scenario with a step bound that reaches any point of the area from any other."""
    diagonal = math.hypot(*scenario.area_m)
    return scenario.replace(max_speed_mps=2.0 * diagonal / scenario.flight_time_s)


def teleport_radius_m(
    scenario: Scenario, seed: int | np.random.SeedSequence, settings: MissionSettings | None = None
) -> float:
    """Final exact Chebyshev radius of the teleported oracle on the episode ``(scenario, seed)``."""
    res = fly(teleport_scenario(scenario), OracleRingPlanner(), seed, settings or MissionSettings())
    return res.final.R_exact
