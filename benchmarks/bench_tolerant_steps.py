"""The ``exact`` planner's scored step on tolerant regions, side by side with another version.

Run: ``python benchmarks/bench_tolerant_steps.py --targets 4 [--baseline-src DIR]``. Writes the
"tolerant-steps" section of BENCHMARKS.md. It flies the ``exact`` planner on cells of the
robustness study (``python -m uavloc.experiments.robustness``: Table I and the held-out
scenario, NLoS rate 0.1 with 50 m mean bias, ``tolerate`` 1, 2 and 3) for the first ``--targets``
targets, and times every scored (greedy) step: CPU time of ``plan`` (``time.process_time``, so
other jobs on a shared machine inflate it less than the wall time) and the wall time the mission
records. With ``--baseline-src DIR`` (the ``src`` directory of another checkout, e.g. a
``git worktree`` of an earlier commit) the same missions are flown by that code in a subprocess,
and the chosen waypoints of both are compared exactly.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

#: The cells flown: tolerant regions, or (``--paper``) the paper's region without NLoS.
CELLS = {
    "tolerant": [(s, "NLoS 0.1 / 50 m", f"tolerate {q}") for s in ("table1", "heldout") for q in (1, 2, 3)],
    "paper": [(s, "LoS", "paper") for s in ("table1", "heldout")],
}


def fly(targets: int, kind: str) -> dict[str, list]:
    """CPU ms per scored step, wall ms per scored step, and every waypoint flown (in order)."""
    from uavloc.experiments.robustness import Cell
    from uavloc.experiments.store import WAYPOINT_FIELDS
    from uavloc.experiments.sweep import SweepSpec, episodes, run_episode
    from uavloc.planners import exact

    cpu: list[float] = []
    original = exact.ExactPlanner.plan

    def timed(self, obs):  # type: ignore[no-untyped-def]
        t0 = time.process_time()
        plan = original(self, obs)
        if plan.status == "greedy":
            cpu.append((time.process_time() - t0) * 1e3)
        return plan

    exact.ExactPlanner.plan = timed
    wall: list[float] = []
    waypoints: list[list[float]] = []
    first = True
    for scenario, errors, option in CELLS[kind]:
        cell = Cell(scenario, errors, option, "exact")
        spec = SweepSpec(planners=("exact",), targets=targets, seeds=1, seed=1)
        for episode in episodes(cell.config(), spec):
            if first:  # load the kernels before timing
                run_episode(episode)
                cpu.clear()
                first = False
            result = run_episode(episode)
            rows = [dict(zip(WAYPOINT_FIELDS, r, strict=True)) for r in result.waypoints]
            wall += [r["solve_ms"] for r in rows if r["status"] == "greedy"]
            waypoints += [[r["x"], r["y"]] for r in rows]
    return {"cpu": cpu, "wall": wall, "waypoints": waypoints}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--targets", type=int, default=4)
    parser.add_argument("--baseline-src", default=None)
    parser.add_argument("--paper", action="store_true", help="the paper's region (LoS) instead")
    parser.add_argument("--emit-json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    kind = "paper" if args.paper else "tolerant"
    if args.emit_json:
        print(json.dumps(fly(args.targets, kind)))
        return
    sys.path.insert(0, os.path.dirname(__file__))
    from _report import machine, write_section

    load = os.getloadavg()[0]
    ours = fly(args.targets, kind)
    rows = [("this version", ours)]
    same = ""
    if args.baseline_src:
        env = {**os.environ, "PYTHONPATH": args.baseline_src}
        out = subprocess.run(
            [sys.executable, __file__, "--targets", str(args.targets), "--emit-json"]
            + (["--paper"] if args.paper else []),
            env=env,
            capture_output=True,
            text=True,
            check=True,
        )
        theirs = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(("baseline (`--baseline-src`)", theirs))
        equal = theirs["waypoints"] == ours["waypoints"]
        same = (
            f"\nThe baseline flew the same {len(ours['waypoints'])} waypoints exactly: {equal}. "
            f"Median CPU ratio baseline / this version: "
            f"{np.median(theirs['cpu']) / np.median(ours['cpu']):.1f}x."
        )
    table = "\n".join(
        f"| {name} | {len(r['cpu'])} | {np.median(r['cpu']):.1f} | {np.percentile(r['cpu'], 25):.1f} | "
        f"{np.percentile(r['cpu'], 75):.1f} | {np.percentile(r['cpu'], 95):.1f} | "
        f"{np.median(r['wall']):.1f} |"
        for name, r in rows
    )
    command = (
        f"python benchmarks/bench_tolerant_steps.py --targets {args.targets}"
        + (" --paper" if args.paper else "")
        + (" --baseline-src DIR" if args.baseline_src else "")
    )
    cells = (
        "the paper's region without NLoS (Table I and the held-out scenario of the robustness study)"
        if args.paper
        else "tolerant regions: cells of the robustness study (Table I and its held-out scenario, "
        "NLoS rate 0.1 with 50 m mean bias, `tolerate` 1, 2, 3)"
    )
    title = "the paper's region" if args.paper else "tolerant regions"
    body = f"""## The `exact` planner's scored step on {title}

`{command}` on {machine()}; load average {load:.1f} when it started (other jobs shared the
machine; three long studies ran at nice 19). The `exact` planner on {cells}, the first
{args.targets} targets each; CPU ms of `plan` per scored step (`time.process_time`), and the
median wall time the missions record for those steps.

| code | scored steps | CPU median | p25 | p75 | p95 | wall median |
|---|---|---|---|---|---|---|
{table}
{same}
"""
    write_section("paper-steps" if args.paper else "tolerant-steps", body)
    print(body)


if __name__ == "__main__":
    main()
