"""What a caller of ``uavloc chebyshev --batch`` sees, beside the in-process timings.

Run: ``python benchmarks/bench_chebyshev_cli.py [--regions 200]``. Writes the "chebyshev-cli"
section of BENCHMARKS.md. The regions are those of the held-out scenarios of
``bench_chebyshev.py``; each is timed three ways on the same regions:

* ``--batch``: the ``solve_us`` the command reports, one call per region in a fresh process (what
  a caller sees);
* cold, in process: the first call on a freshly built region;
* warm, in process: the best of 5 calls, as the "chebyshev" section states it;
* the compiled kernel alone (best of 5), without the Python around it that ``solve_us`` also
  times (the trivial-region checks, the dispatch to the kernel, the result object).

Cold and warm in one process tell a cache or setup step (which would make the first call slower)
from the machine's noise and the process's warm-up, which the best of 5 hides. The process's
own setup (loading the kernels from their disk cache) is done before the first ``solve_us``
clock starts; its cost is in the first line's wall time, reported beside.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _report import best_of, machine, niced_jobs, user_environment, write_section
from bench_chebyshev import HELD_OUT
from uavloc.interfaces.cli import main as cli_main
from uavloc.interfaces.formats.chebyshev_io import solve_request
from uavloc.kernels import compiled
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
    background = niced_jobs()
    load = os.getloadavg()[0]
    cold, warm, kernel = [], [], []
    if compiled():
        from uavloc.kernels import lifted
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
        if compiled():
            kernel.append(
                best_of(lambda f=fresh: lifted.relaxed_circle(f.centers_m, f.inner_m, f.outer_m, 1e-12), 5)
            )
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
        # The first line's wall time: from starting the process to reading its first answer.
        t0 = time.perf_counter()
        proc = subprocess.Popen(
            [sys.executable, "-m", "uavloc", "chebyshev", "--batch", str(batch)],
            stdout=subprocess.PIPE,
            text=True,
            env=user_environment(),
        )
        assert proc.stdout is not None
        first_line = proc.stdout.readline()
        first_wall = time.perf_counter() - t0
        rest, _ = proc.communicate()
        if proc.returncode != 0:
            raise SystemExit("uavloc chebyshev --batch failed")
        # The same batch loop in this process, its answers into memory: no pipe, no flush per line.
        buffer = io.StringIO()
        with contextlib.redirect_stdout(buffer):
            cli_main(["chebyshev", "--batch", str(batch)])
        in_loop = [json.loads(line)["solve_us"]["relaxed"] * 1e-6 for line in buffer.getvalue().splitlines()]
    answers = [json.loads(line) for line in [first_line, *rest.splitlines()]]
    first = answers[0]["solve_us"]
    answers = answers[1:]  # the medians are of the other lines; the first is reported alone
    cli = [a["solve_us"]["relaxed"] * 1e-6 for a in answers]
    cli_exact = [a["solve_us"]["exact"] * 1e-6 for a in answers]

    def us(x: list[float]) -> str:
        return f"{np.median(x) * 1e6:.1f}"

    body = "\n".join(
        [
            "## `uavloc chebyshev --batch`: what a caller sees",
            "",
            f"`python benchmarks/bench_chebyshev_cli.py --regions {args.regions} --seed {args.seed}` on "
            f"{machine()}; load average {load:.1f} when it started. "
            f"{len(regions)} non-empty regions of the held-out scenarios (4 to 29 annuli); "
            "median relaxed (fast QP) solve time in microseconds:",
            "",
            "| how | median (us) |",
            "|---|---|",
            f"| `--batch`, `solve_us.relaxed` (one call per region, as a caller sees it) | {us(cli)} |",
            f"| in process, the command's batch loop, answers into memory (no pipe) | {us(in_loop[1:])} |",
            f"| in process, as the command calls it (after an exact circle) | {us(interleaved)} |",
            f"| in process, cold: the first call on a fresh region, relaxed calls only | {us(cold)} |",
            f'| in process, warm: best of 5 calls (the "chebyshev" section\'s way) | {us(warm)} |',
            *(
                [f"| in process, warm: the compiled kernel alone, best of 5 | {us(kernel)} |"]
                if kernel
                else []
            ),
            "",
            f"The first call on a fresh region costs {np.median(cold) / np.median(warm):.2f}x a warm one "
            "(the region's arrays and the solver's code not yet in the CPU's caches). Called as the "
            "command calls it, after the previous region's exact circle, it costs "
            f"{np.median(interleaved) / np.median(warm):.2f}x, and in `--batch` "
            f"{np.median(cli) / np.median(warm):.2f}x: the exact circle between two relaxed ones, the "
            "parsing of each line, and in a process of its own the answer written to a pipe line by "
            "line (a system call that lets the other jobs of a loaded machine in), are what a caller "
            "pays on top (the median is of single calls, not of a best of 5). What `solve_us.relaxed` "
            "times beyond the "
            "kernel is the Python around it: the checks for trivial regions, the call into the kernel "
            "and the result object. The exact circle's `solve_us.exact` median is "
            f"{us(cli_exact)} us.",
            "",
            f"The first line: `solve_us` {first['relaxed']:.1f} us relaxed, {first['exact']:.1f} us exact; "
            f"{first_wall:.2f} s from starting the process to reading it. Before its first solve the "
            "process loads the compiled kernels from their disk cache, untimed by `solve_us` "
            "(`uavloc.interfaces.formats.chebyshev_io.prepare_solvers`); that load, Python's start-up "
            'and the imports are in this wall time (BENCHMARKS.md, "Commands", row `chebyshev`, '
            "has the CPU time)." + background,
        ]
    )
    write_section("chebyshev-cli", body)
    print(body)


if __name__ == "__main__":
    main()
