"""Fly a few cells of the robustness study into a scratch database, to compare code versions.

Run it once with the code to compare against (``PYTHONPATH=OTHER/src``) and once with this one,
each into its own database, then compare the two with ``benchmarks/compare_stores.py``::

    PYTHONPATH=/path/to/base/src python benchmarks/fly_cells.py --db base.db --targets 5
    python benchmarks/fly_cells.py --db new.db --targets 5
    python benchmarks/compare_stores.py base.db new.db

The cells: both scenarios of the study, the error models named by ``--errors``, every tolerant
option (``tolerate`` 1, 2, 3 and the two ``miss_rate_bound`` settings), the ``exact`` planner.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from uavloc.experiments.robustness import ROOT_SEED, cells
from uavloc.experiments.store import Store
from uavloc.experiments.sweep import SweepSpec, run_sweep

TOLERANT = ("tolerate 1", "tolerate 2", "tolerate 3", "bound = rate", "bound = 2 rate")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", type=Path, required=True)
    parser.add_argument("--targets", type=int, default=5)
    parser.add_argument("--errors", default="NLoS 0.1 / 50 m,NLoS 0.3 / 10 m")
    parser.add_argument("--planner", default="exact")
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    errors = args.errors.split(",")
    t0 = time.perf_counter()
    with Store(args.db) as store:
        for cell in cells((args.planner,)):
            if cell.errors not in errors or cell.option not in TOLERANT:
                continue
            spec = SweepSpec(planners=(args.planner,), targets=args.targets, seeds=1, seed=ROOT_SEED)
            t = time.perf_counter()
            report = run_sweep(store, cell.config(), spec, workers=args.workers)
            print(f"{cell}: {report.written} episodes, {time.perf_counter() - t:.1f} s", flush=True)
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
