"""Per-step planning time of each planner over seeded paper missions (the `solve_ms` of waypoints.csv).

Run: ``python benchmarks/bench_planners.py [--seeds 10]``. Writes the "planners" section of
BENCHMARKS.md. All planners fly the same seeds in one process, one after another per seed, so
they share the machine's state. Baseline 1 plans offline: its one planning call (all N waypoints)
is reported apart from the per-step times.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from _report import machine, write_section
from uavloc.mission import MissionSettings, fly
from uavloc.planners import ACOSettings, Algorithm1, Baseline1, make_planner
from uavloc.scenario import Scenario

FACTORIES = {
    "baseline1": lambda: make_planner("baseline1"),
    "baseline1 (direct)": lambda: Baseline1(ACOSettings(formulation="direct")),
    "alg1": lambda: make_planner("alg1"),
    "alg1 (direct)": lambda: Algorithm1(ACOSettings(formulation="direct")),
    "alg2": lambda: make_planner("alg2"),
    "baseline2": lambda: make_planner("baseline2"),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    sc = Scenario.paper()
    steps: dict[str, list[float]] = {k: [] for k in FACTORIES}
    missions: dict[str, list[float]] = {k: [] for k in FACTORIES}
    iters: dict[str, list[int]] = {k: [] for k in FACTORIES}
    for seed in range(args.seeds):
        for name, factory in FACTORIES.items():
            t0 = time.perf_counter()
            res = fly(sc, factory(), seed, MissionSettings())
            missions[name].append(time.perf_counter() - t0)
            planned = [r for r in res.records if r.n >= 1]
            steps[name] += [r.solve_ms for r in planned]
            iters[name] += [r.iterations for r in planned if r.iterations]
    rows = []
    for name in FACTORIES:
        ms = np.asarray(steps[name])
        if name.startswith("baseline1"):
            offline = ms[:: sc.num_waypoints]  # the first waypoint carries the whole offline plan
            rows.append(
                f"| {name} | offline plan of all {sc.num_waypoints} waypoints: {np.median(offline):.1f} | "
                f"{np.percentile(offline, 95):.1f} | {np.median(iters[name]) if iters[name] else 0:.0f} | "
                f"{np.median(missions[name]):.2f} |"
            )
        else:
            rows.append(
                f"| {name} | {np.median(ms):.1f} | {np.percentile(ms, 95):.1f} | "
                f"{np.median(iters[name]) if iters[name] else 0:.0f} | {np.median(missions[name]):.2f} |"
            )
    body = f"""## Planning time per waypoint

`python benchmarks/bench_planners.py --seeds {args.seeds}` on {machine()}.
The paper's scenario (Table I, N = 15), seeds 0..{args.seeds - 1}, default mission settings (the paper's
sampling estimator, fast relaxed path). Per-step times are the planner's wall time for one waypoint
(`solve_ms` in `waypoints.csv`), over all {args.seeds * sc.num_waypoints} planned waypoints of each planner.

| planner | per-step median (ms) | per-step p95 (ms) | median iterations | mission wall time, median (s) |
|---|---|---|---|---|
{chr(10).join(rows)}

Mission wall time includes the mission's own analysis of every region (relaxed and exact circles and
the sampling estimate, about 10 ms per waypoint). The cvxpy subproblems dominate the planners' time;
compiled once per mission with Parameters where the problem's shape allows.
"""
    write_section("planners", body)
    print(body)


if __name__ == "__main__":
    main()
