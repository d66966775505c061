"""Field latency: time from sending ``measure`` to receiving the ``next`` answer over ``uavloc plan --stdio``.

Run: ``python benchmarks/bench_latency.py [--missions 5]``. Writes the "latency" section of
BENCHMARKS.md. For each planner, whole simulated missions (Table I, N = 15, a hidden target in the
area) are flown through one ``uavloc plan --stdio`` process with a journal, the way a flight script
on the UAV would: after each waypoint's samples it writes ``measure`` and ``next`` and waits for both
answers. The latency of a waypoint is from writing ``measure`` to reading the ``next`` answer: the
journal's fsyncs, the region update, the planner and the pipes, everything the UAV waits for while
it hovers. It must leave most of ``Delta_f`` (4 s) for the flight. Each mission's journal is then
replayed by a new process, timed to its first answer (a restart after a crash).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _report import machine, write_section
from uavloc.scenario import Scenario
from uavloc.sensing import sample_ranges

PLANNERS = ("exact", "alg1", "alg2", "baseline2", "crb", "orbit", "lawnmower")


class Planner:
    """One `uavloc plan --stdio --journal FILE` process."""

    def __init__(self, journal: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "uavloc", "plan", "--stdio", "--journal", str(journal)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def send(self, obj: dict) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write(json.dumps(obj) + "\n")
        self.proc.stdin.flush()

    def answer(self) -> dict:
        assert self.proc.stdout is not None
        reply = json.loads(self.proc.stdout.readline())
        if not reply["ok"]:
            raise RuntimeError(reply["error"])
        return reply

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.close()
        self.proc.wait(timeout=60)


def fly(planner: str, seed: int, journal: Path) -> tuple[list[float], float]:
    """One mission through the protocol: the measure-to-next latencies, and the restart time (s)."""
    rng = np.random.default_rng(seed)
    target = tuple(rng.uniform(100.0, 900.0, 2))
    sc = Scenario.paper().replace(target_m=target)
    proc = Planner(journal)
    send, answer = proc.send, proc.answer

    def radar(u: list[float]) -> list[float]:
        return sample_ranges(rng, np.asarray(u), target, sc).tolist()

    initial = [{"waypoint": list(u), "ranges": radar(list(u))} for u in sc.initial_waypoints_m]
    send({"op": "start", "planner": planner, "seed": seed, "initial": initial})
    answer()
    send({"op": "next"})
    u = answer()["waypoint"]
    latencies = []
    for n in range(1, sc.num_waypoints):
        z = radar(u)
        t0 = time.perf_counter()
        send({"op": "measure", "seq": n, "waypoint": u, "ranges": z})
        send({"op": "next"})
        answer()
        u = answer()["waypoint"]
        latencies.append(time.perf_counter() - t0)
    proc.close()  # the session stays active in the journal, as after a crash
    t0 = time.perf_counter()
    again = Planner(journal)  # a new process: start-up, imports and the replay of the journal
    again.send({"op": "next"})
    again.answer()
    restart = time.perf_counter() - t0
    again.send({"op": "stop"})
    again.answer()
    again.close()
    return latencies, restart


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--missions", type=int, default=5)
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for planner in PLANNERS:
            lat, restarts = [], []
            for seed in range(args.missions):
                steps, restart = fly(planner, seed, Path(tmp) / f"{planner}-{seed}.jsonl")
                lat += steps
                restarts.append(restart)
            ms = np.asarray(lat) * 1e3
            rows.append(
                f"| {planner} | {len(ms)} | {np.median(ms):.1f} | {np.percentile(ms, 99):.1f} | "
                f"{ms.max():.1f} | {100 * np.percentile(ms, 99) / 4000:.1f} % | {np.median(restarts):.2f} |"
            )
            print(rows[-1], flush=True)
    body = f"""## Field latency: measure to next over `uavloc plan --stdio`

`python benchmarks/bench_latency.py --missions {args.missions}` on {machine()}.
Per planner, {args.missions} whole missions of the paper's scenario (Table I, N = 15, a random hidden
target per mission) through one `uavloc plan --stdio --journal FILE` process each, with the field
defaults (`repair_empty`). The latency of a waypoint runs from writing `measure`
to reading the `next` answer: two journal fsyncs, the region update and analysis, the planner and the
pipes. Every waypoint after the first planned one counts (the first `next` follows `start`).

| planner | waypoints | median (ms) | p99 (ms) | max (ms) | p99 / Delta_f | restart, median (s) |
|---|---|---|---|---|---|---|
{chr(10).join(rows)}

`Delta_f` is 4 s; the 99th percentile leaves the rest of it for the flight. `orbit` and `lawnmower`
plan in microseconds, so theirs is the floor: the pipes, two journal fsyncs and the analysis of the
region (relaxed and exact circles, the sampling estimate). Above it is the planner's own time (SCA
iterations for `alg2`, the ACO subproblems for `alg1`). "Restart" is the time from starting a new
process on the journal of a finished 15-waypoint mission to its first `next` answer: Python's
start-up and imports, then the replay, which calls the planner again for every journaled `next`.
"""
    write_section("latency", body)
    print(body)


if __name__ == "__main__":
    main()
