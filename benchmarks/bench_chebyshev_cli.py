"""What a caller of ``uavloc chebyshev --batch`` sees, beside the in-process timings.

Run: ``python benchmarks/bench_chebyshev_cli.py [--regions 200]``. Writes the "chebyshev-cli"
section of BENCHMARKS.md. The regions are those of the held-out scenarios of
``bench_chebyshev.py``; each is timed three ways on the same regions:

* ``--batch``: the ``solve_us`` the command reports, one call per region in a fresh process (what
  a caller sees);
* cold, in process: the first call on a freshly built region;
* warm, in process: the best of 5 calls, as the "chebyshev" section states it.

Cold and warm in one process tell a cache or setup step (which would make the first call slower)
from the machine's noise and the process's warm-up, which the best of 5 hides.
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

from _report import best_of, machine, write_section
from bench_chebyshev import HELD_OUT
from uavloc.interfaces.formats.chebyshev_io import solve_request
from uavloc.region import ConfidenceRegion, relaxed_fast
from uavloc.testing import random_region


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--regions", type=int, default=200, help="regions per held-out scenario")
    parser.add_argument("--seed", type=int, default=2027)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    regions = []
    for sc in HELD_OUT:
        for _ in range(args.regions):
            reg = random_region(rng, sc, num_annuli=int(rng.integers(4, 30)))[0]
            if relaxed_fast(reg).ok:  # an empty region is answered without a solve
                regions.append(reg)
    cold, warm = [], []
    # As the command does, in process: each region's relaxed circle right after the previous
    # region's exact circle.
    interleaved = [
        solve_request(ConfidenceRegion(r.centers_m, r.inner_m, r.outer_m))["solve_us"]["relaxed"] * 1e-6
        for r in regions
    ]
    for reg in regions:
        fresh = ConfidenceRegion(reg.centers_m, reg.inner_m, reg.outer_m)
        t0 = time.perf_counter()
        relaxed_fast(fresh)
        cold.append(time.perf_counter() - t0)
        warm.append(best_of(lambda fresh=fresh: relaxed_fast(fresh), 5))
    with tempfile.TemporaryDirectory() as tmp:
        batch = Path(tmp) / "regions.jsonl"
        batch.write_text(
            "".join(
                json.dumps(
                    {
                        "waypoints": r.centers_m.tolist(),
                        "inner": r.inner_m.tolist(),
                        "outer": r.outer_m.tolist(),
                    }
                )
                + "\n"
                for r in regions
            )
        )
        done = subprocess.run(
            [sys.executable, "-m", "uavloc", "chebyshev", "--batch", str(batch)],
            capture_output=True,
            text=True,
            check=True,
        )
    answers = [json.loads(line) for line in done.stdout.splitlines()]
    cli = [a["solve_us"]["relaxed"] * 1e-6 for a in answers]
    cli_exact = [a["solve_us"]["exact"] * 1e-6 for a in answers]

    def us(x: list[float]) -> str:
        return f"{np.median(x) * 1e6:.1f}"

    body = "\n".join(
        [
            "## `uavloc chebyshev --batch`: what a caller sees",
            "",
            f"`python benchmarks/bench_chebyshev_cli.py --regions {args.regions} --seed {args.seed}` on "
            f"{machine()}. {len(regions)} non-empty regions of the held-out scenarios (4 to 29 annuli); "
            "median relaxed (fast QP) solve time in microseconds:",
            "",
            "| how | median (us) |",
            "|---|---|",
            f"| `--batch`, `solve_us.relaxed` (one call per region, as a caller sees it) | {us(cli)} |",
            f"| in process, as the command calls it (after an exact circle) | {us(interleaved)} |",
            f"| in process, cold: the first call on a fresh region, relaxed calls only | {us(cold)} |",
            f'| in process, warm: best of 5 calls (the "chebyshev" section\'s way) | {us(warm)} |',
            "",
            f"The first call on a fresh region costs {np.median(cold) / np.median(warm):.2f}x a warm one "
            "(the region's arrays and the solver's code not yet in the CPU's caches; the one-time load of "
            "the compiled kernels is done before the first request is timed). Called as the command calls "
            "it, after the previous region's exact "
            f"circle, it costs {np.median(interleaved) / np.median(warm):.2f}x, and in `--batch` "
            f"{np.median(cli) / np.median(warm):.2f}x: the exact circle between two relaxed ones and a fresh "
            "process are what a caller pays on top. The exact circle's `solve_us.exact` median is "
            f"{us(cli_exact)} us.",
        ]
    )
    write_section("chebyshev-cli", body)
    print(body)


if __name__ == "__main__":
    main()
