"""Sweep throughput: episodes per second of each planner, 1 vs 2 workers, and the default study.

Run: ``python benchmarks/bench_sweep.py [--targets 20] [--study results/study.db]``. Writes the
"sweep" section of BENCHMARKS.md. Each planner flies the paper's scenario on ``--targets`` random
targets (one seed each) through the real sweep path (spawned worker processes, SQLite store).
It also flies the seven-planner study of earlier releases (the paper's four and the three peers,
200 targets, root seed 2026: 1,400 episodes) on 2 workers, the yardstick of the speed work. The
default study's wall time is read from its database's ``runs`` table, if the study has run.
"""

from __future__ import annotations

import argparse
import sqlite3
import tempfile
from pathlib import Path

from _report import ROOT, machine, write_section
from uavloc.experiments.config import RunConfig
from uavloc.experiments.store import Store
from uavloc.experiments.sweep import SweepSpec, run_sweep
from uavloc.planners import BUILTIN_PLANNERS as PLANNERS

#: The default study's planners before `exact` and `oracle-ring` joined it.
SEVEN = ("baseline1", "alg1", "alg2", "baseline2", "crb", "orbit", "lawnmower")


def _rate(planners: tuple[str, ...], targets: int, workers: int, db: Path) -> tuple[float, int, float]:
    with Store(db) as store:
        rep = run_sweep(
            store,
            RunConfig(),
            SweepSpec(planners=planners, targets=targets, seeds=1, seed=7),
            workers=workers,
        )
    return rep.written / rep.wall_s, rep.written, rep.wall_s


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--targets", type=int, default=20)
    parser.add_argument("--study", type=Path, default=ROOT / "results" / "study.db")
    args = parser.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in PLANNERS:
            r2, n, wall = _rate((name,), args.targets, 2, Path(tmp) / f"{name}.db")
            rows.append(f"| {name} | {n} | {wall:.1f} | {r2:.2f} |")
        all_p = tuple(PLANNERS)
        r1, n1, w1 = _rate(all_p, max(args.targets // 4, 2), 1, Path(tmp) / "one.db")
        r2, _, w2 = _rate(all_p, max(args.targets // 4, 2), 2, Path(tmp) / "two.db")
        with Store(Path(tmp) / "seven.db") as store:
            seven = run_sweep(
                store, RunConfig(), SweepSpec(planners=SEVEN, targets=200, seeds=1, seed=2026), workers=2
            )
    study = "not run yet: `uavloc sweep examples/study.toml --db results/study.db`"
    if args.study.exists():
        conn = sqlite3.connect(args.study)
        runs = conn.execute("SELECT wall_s, written FROM runs WHERE written > 0 ORDER BY id").fetchall()
        total = conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
        if runs:
            wall = sum(r[0] for r in runs)
            rate = sum(r[1] for r in runs) / wall
            study = (
                f"{total} episodes in {wall:.0f} s ({wall / 60:.1f} min, {rate:.2f} episodes/s) "
                f"over {len(runs)} run(s) on 2 local workers"
            )
    body = f"""## Sweep throughput

`python benchmarks/bench_sweep.py --targets {args.targets}` on {machine()}.
The paper's scenario (Table I, N = 15), default mission settings (sampling estimator, ML scoring),
through the sweep path: spawned worker processes, one SQLite transaction per episode. Per planner,
{args.targets} random targets on 2 workers (the time includes starting the workers, about 2 s):

| planner | episodes | wall time (s) | episodes/s |
|---|---|---|---|
{chr(10).join(rows)}

All planners together, {n1} episodes: {r1:.2f} episodes/s on 1 worker ({w1:.1f} s), {r2:.2f} on 2 workers
({w2:.1f} s): {r2 / r1:.2f}x.

The seven-planner study of earlier releases (the paper's four and the three peers, 200 targets,
root seed 2026, {seven.written} episodes) on 2 workers: {seven.wall_s:.1f} s
({seven.written / seven.wall_s:.2f} episodes/s; it took 307 s before the fast paths, target 60 s).

The default study (`uavloc sweep examples/study.toml --db results/study.db`, 200 targets x 9
planners): {study}.
"""
    write_section("sweep", body)
    print(body)


if __name__ == "__main__":
    main()
