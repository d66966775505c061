"""How long a sweep will take, before it flies (``uavloc sweep --dry-run``).

The estimate is the episodes left to fly, per planner, times the median wall time of that
planner's episodes already in the database, divided by the workers. A planner with no episode
stored is timed by :data:`REFERENCE_EPISODE_S`, its median in the default study, when it is a
built-in planner; any other has no estimate yet, and the dry run names it (a first short sweep,
``--targets 2``, gives one). Episodes of other scenarios count too; their length scales with the
number of waypoints, so each time is scaled to the sweep's waypoints.
"""

from __future__ import annotations

import json
import statistics
from collections import defaultdict
from dataclasses import dataclass

from uavloc.experiments.config import RunConfig
from uavloc.experiments.store import Store
from uavloc.experiments.sweep import SweepSpec, _blocks, grid_scenarios

#: Median wall time of one episode (15 planned waypoints, one core of a 2-core machine running the
#: sweep's 2 workers) of each built-in planner in the default study, ``uavloc sweep
#: examples/study.toml``; ``tests/test_sweep.py`` compares them to docs/study_numbers.json, which
#: ``scripts/study_numbers.py`` computes from that study's database.
REFERENCE_EPISODE_S = {
    "baseline1": 0.0531,
    "alg1": 0.0787,
    "alg2": 0.0864,
    "baseline2": 0.04,
    "crb": 0.0598,
    "orbit": 0.0353,
    "lawnmower": 0.0352,
    "exact": 0.118,
    "oracle-ring": 0.0337,
}
REFERENCE_WAYPOINTS = 15


@dataclass(frozen=True)
class Estimate:
    """A sweep's work left, and how long it should take.

    Attributes
    ----------
    to_fly : dict of str to int
        Episodes left to fly, per planner.
    seconds : float
        Estimated wall time of those whose planner has stored episodes, on the given workers.
    unknown : tuple of str
        Planners with episodes to fly and none stored or referenced to time them by.
    reference : tuple of str
        Planners with episodes to fly and none stored, timed by :data:`REFERENCE_EPISODE_S`.
    """

    to_fly: dict[str, int]
    seconds: float
    unknown: tuple[str, ...]
    reference: tuple[str, ...] = ()


def estimate(store: Store | None, config: RunConfig, spec: SweepSpec, workers: int) -> Estimate:
    """Estimate the wall time of the episodes of the sweep that ``store`` does not hold yet."""
    to_fly: dict[str, int] = defaultdict(int)
    waypoints: dict[str, int] = {}
    for block in _blocks(config, spec, grid_scenarios(config, spec)):
        done = (
            store.finished_seeds(block.digest, block.planner, block.config_digest, spec.seed, block.seeds)
            if store is not None
            else set()
        )
        to_fly[block.planner] += len(block.seeds) - len(done)
        waypoints[block.planner] = block.scenario.num_waypoints
    per_episode: dict[str, list[float]] = defaultdict(list)
    if store is not None:
        rows = store.query(
            "SELECT e.planner, e.wall_s, s.params FROM episodes e JOIN scenarios s ON s.digest = e.scenario"
        )
        for planner, wall_s, params in rows:
            if planner in to_fly:
                stored_n = max(1, int(json.loads(params).get("num_waypoints", 1)))
                per_episode[planner].append(float(wall_s) * waypoints[planner] / stored_n)
    reference = tuple(p for p, n in to_fly.items() if n and not per_episode[p] and p in REFERENCE_EPISODE_S)
    for p in reference:
        per_episode[p] = [REFERENCE_EPISODE_S[p] * waypoints[p] / REFERENCE_WAYPOINTS]
    seconds = sum(n * statistics.median(per_episode[p]) for p, n in to_fly.items() if n and per_episode[p])
    unknown = tuple(p for p, n in to_fly.items() if n and not per_episode[p])
    return Estimate(dict(to_fly), seconds / max(1, workers), unknown, reference)
