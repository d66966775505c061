"""Relaxed circle (fast path vs the cvxpy SDP) and exact circle on 1,000 regions of 18 annuli.

Run: ``python benchmarks/bench_chebyshev.py [--regions 1000]``. Writes the "chebyshev" section
of BENCHMARKS.md. Every region comes from the paper's model (random flight from the initial
waypoints, random target), so the numbers are those a mission sees: Table I's, then those of
five held-out scenarios (other altitudes, confidence levels and sample counts) with 4 to 29
annuli, where the empty regions (answered without a solve) are counted apart.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from _report import best_of, machine, stats_row, write_section
from uavloc.region import ConfidenceRegion, chebyshev_circle, relaxed_fast, relaxed_sdp
from uavloc.scenario import Scenario
from uavloc.testing import random_region

#: Scenarios other than Table I: altitude, confidence level and samples per waypoint.
HELD_OUT = tuple(
    Scenario.paper().replace(altitude_m=h, confidence=a, samples_per_waypoint=m)
    for h, a, m in ((50.0, 0.9, 11), (50.0, 0.99, 41), (150.0, 0.9, 41), (150.0, 0.99, 11), (80.0, 0.95, 21))
)


def held_out(count: int, seed: int) -> str:
    """Fast relaxed and exact circle times on regions of the held-out scenarios, one row each."""
    rng = np.random.default_rng(seed)
    rows, medians = [], []
    for sc in HELD_OUT:
        drawn = [random_region(rng, sc, num_annuli=int(rng.integers(4, 30)))[0] for _ in range(count)]
        regions = [reg for reg in drawn if relaxed_fast(reg).ok]  # an empty one costs no solve
        t_fast = [best_of(lambda reg=reg: relaxed_fast(reg), 5) for reg in regions]
        t_exact = [
            best_of(
                lambda reg=reg: chebyshev_circle(ConfidenceRegion(reg.centers_m, reg.inner_m, reg.outer_m)), 3
            )
            for reg in regions
        ]
        medians.append((float(np.median(t_fast)), float(np.median(t_exact))))
        rows.append(
            f"| h = {sc.altitude_m:g} m, alpha = {sc.confidence:g}, M = {sc.samples_per_waypoint} "
            f"| {len(regions)} of {count} | {np.median(t_fast) * 1e6:.1f} "
            f"| {np.percentile(t_fast, 95) * 1e6:.1f} "
            f"| {np.median(t_exact) * 1e6:.0f} | {np.percentile(t_exact, 95) * 1e6:.0f} |"
        )
    relaxed_ok = all(m[0] <= 50e-6 for m in medians)
    exact_ok = all(m[1] <= 1e-3 for m in medians)
    verdict = (
        f"Relaxed median <= 50 us in every scenario: {'met' if relaxed_ok else 'NOT met'}; "
        f"exact median <= 1,000 us: {'met' if exact_ok else 'NOT met'}."
    )
    return "\n".join(rows) + "\n\n" + verdict


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--regions", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=2026)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    regions = [random_region(rng, num_annuli=18)[0] for _ in range(args.regions)]

    t_fast, t_sdp1, t_sdp2, t_exact = [], [], [], []
    dr, dc, da, empty, tiny = 0.0, 0.0, 0.0, 0, 0
    for reg in regions:
        fast = relaxed_fast(reg)
        t_fast.append(best_of(lambda reg=reg: relaxed_fast(reg), 5))
        sdp1 = relaxed_sdp(reg, refine=False)
        t_sdp1.append(sdp1.solve_s)
        sdp2 = relaxed_sdp(reg)
        t_sdp2.append(sdp2.solve_s)
        # a fresh region each time, so the exact time includes finding the boundary arcs
        t_exact.append(
            best_of(
                lambda reg=reg: chebyshev_circle(ConfidenceRegion(reg.centers_m, reg.inner_m, reg.outer_m)), 3
            )
        )
        if chebyshev_circle(reg) is None:
            empty += 1
        if fast.ok and sdp2.ok:
            da = max(da, abs(fast.radius_m - sdp2.radius_m))
            if sdp2.radius_m < 0.01:  # point regions (an outer bound clamped at h): no relative scale
                tiny += 1
                continue
            dr = max(dr, abs(fast.radius_m - sdp2.radius_m) / sdp2.radius_m)
            dc = max(dc, math.dist(fast.center_m, sdp2.center_m) / sdp2.radius_m)

    held = held_out(args.regions // 5, args.seed + 1)
    med = {
        k: float(np.median(v))
        for k, v in {"fast": t_fast, "sdp1": t_sdp1, "sdp2": t_sdp2, "exact": t_exact}.items()
    }
    body = f"""## Chebyshev circles of one region

`python benchmarks/bench_chebyshev.py --regions {args.regions} --seed {args.seed}` on {machine()}.
{args.regions} regions of 18 annuli from the paper's model ({empty} of them empty); times in microseconds
(fast and exact: best of 5 and 3 calls per region; SDP: one call).

| path | median | p25 | p75 | p95 |
|---|---|---|---|---|
{stats_row("relaxed, fast exact QP (`relaxed_fast`)", t_fast)}
{stats_row("relaxed, cvxpy SDP (16), one solve (`relaxed_sdp(refine=False)`)", t_sdp1)}
{stats_row("relaxed, cvxpy SDP (16), refined reference (`relaxed_sdp`)", t_sdp2)}
{stats_row("exact Chebyshev circle incl. boundary arcs (`chebyshev_circle`)", t_exact)}

- Fast path vs one SDP solve: **{med["sdp1"] / med["fast"]:.0f}x** faster (median over median);
  vs the refined reference: {med["sdp2"] / med["fast"]:.0f}x. Target: >= 100x and <= 100 us median:
  {"met" if med["sdp1"] / med["fast"] >= 100 and med["fast"] <= 100e-6 else "NOT met"}.
- Exact circle median {med["exact"] * 1e3:.2f} ms
  (target <= 2 ms: {"met" if med["exact"] <= 2e-3 else "NOT met"}).
- Agreement fast vs refined SDP: radius {dr:.1e} relative, centre {dc:.1e} of the radius (regions with
  R >= 1 cm); largest absolute radius difference over all regions {da:.1e} m ({tiny} regions have R < 1 cm:
  an outer bound clamped at h collapses them to a point, so they are compared in metres).

Held-out scenarios: {args.regions // 5} regions each, of 4 to 29 annuli (random flights, targets
uniform in the area), timed on the non-empty ones; microseconds, best of 5 (relaxed) and 3
(exact) calls per region.

| scenario | non-empty regions | relaxed median | relaxed p95 | exact median | exact p95 |
|---|---|---|---|---|---|
{held}
"""
    write_section("chebyshev", body)
    print(body)


if __name__ == "__main__":
    main()
