"""The compiled kernels against the numpy reference and the peers, as a caller sees them.

Run: ``python benchmarks/bench_kernels.py [--regions 300] [--cold] [--study results/study.db]``.
Writes the "kernels" section of BENCHMARKS.md. Every region comes from held-out scenarios (not
Table I): altitude 50-150 m, confidence 0.9-0.99, 11-41 samples, range noise 0.5-2x the paper's,
18 annuli of a random approach path. Reported, each beside its bar of issue "geometry at the
speed of compiled code":

* the relaxed and the exact circle per region (warm: best of 5 and 3 calls), compiled, numpy,
  cvxpy's SDP (16) for the relaxed one and shapely (polygons of the annuli, then
  ``minimum_bounding_radius``) for the exact one, with the peers' errors;
* the same two as ``uavloc chebyshev --batch`` reports them (``solve_us``, median over lines);
* a fresh ``uavloc chebyshev region.json`` (wall time of the process, warm cache; ``--cold`` also
  times one with an empty cache, i.e. the compilation);
* the ``exact`` planner's scored (greedy) steps on missions of held-out scenarios;
* the default study's wall time, read from a study database (``--study``) if given.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sqlite3
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from _report import ROOT, best_of, machine, niced_jobs, stats_row, user_environment, write_section
from uavloc.kernels import using_geometry
from uavloc.planners.registry import make_planner
from uavloc.region import ConfidenceRegion, chebyshev_circle, relaxed_fast, relaxed_sdp
from uavloc.scenario import Scenario
from uavloc.session.mission import fly
from uavloc.session.settings import MissionSettings
from uavloc.testing import random_region


def held_out_scenario(rng: np.random.Generator) -> Scenario:
    paper = Scenario.paper()
    noise = float(rng.uniform(0.5, 2.0))
    return paper.replace(
        altitude_m=float(rng.uniform(50.0, 150.0)),
        confidence=float(rng.uniform(0.9, 0.99)),
        samples_per_waypoint=int(rng.integers(11, 42)),
        transmit_power_w=paper.transmit_power_w / noise**2,  # the noise std scales as 1 / sqrt(P)
    )


def held_out_regions(count: int, seed: int) -> list[ConfidenceRegion]:
    """Non-empty regions of 18 annuli (an empty one is answered without a solve)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        region = random_region(rng, held_out_scenario(rng), 18)[0]
        if (
            relaxed_fast(region, geometry="numpy").ok
            and chebyshev_circle(region, geometry="numpy") is not None
        ):
            out.append(ConfidenceRegion(region.centers_m, region.inner_m, region.outer_m))
    return out


def shapely_radius(region: ConfidenceRegion, segments: int) -> float:
    """The peer: the annuli as polygons (``segments`` per quarter circle), intersected, enclosed."""
    import shapely

    shape = None
    for (x, y), i, o in zip(region.centers_m, region.inner_m, region.outer_m, strict=True):
        ring = shapely.Point(x, y).buffer(o, quad_segs=segments)
        if i > 0:
            ring = ring.difference(shapely.Point(x, y).buffer(i, quad_segs=segments))
        shape = ring if shape is None else shape.intersection(ring)
    return float(shapely.minimum_bounding_radius(shape))


def per_region(regions: list[ConfidenceRegion], sdp_count: int) -> tuple[str, dict[str, float]]:
    times: dict[str, list[float]] = {k: [] for k in ("rc", "rn", "sdp", "ec", "en", "sh")}
    err_sdp, err_sh = [], []
    for reg in regions:
        for path, key in (("compiled", "c"), ("numpy", "n")):
            with using_geometry(path):
                times["r" + key].append(best_of(lambda reg=reg: relaxed_fast(reg), 5))
                # a fresh region each call: the time includes finding its boundary arcs
                fresh = [ConfidenceRegion(reg.centers_m, reg.inner_m, reg.outer_m) for _ in range(3)]
                times["e" + key].append(best_of(lambda f=fresh: chebyshev_circle(f.pop()), 3))
    exact = [chebyshev_circle(reg).radius_m for reg in regions]
    relaxed = [relaxed_fast(reg).radius_m for reg in regions]
    for reg, r_exact, r_relaxed in list(zip(regions, exact, relaxed, strict=True))[:sdp_count]:
        sdp = relaxed_sdp(reg, refine=False)
        times["sdp"].append(sdp.solve_s)
        if sdp.ok:
            err_sdp.append(abs(sdp.radius_m - r_relaxed) / r_relaxed)
        t0 = time.perf_counter()
        radius = shapely_radius(reg, 16)
        times["sh"].append(time.perf_counter() - t0)
        err_sh.append(abs(radius - r_exact) / r_exact)
    med = {k: float(np.median(v)) for k, v in times.items()}
    table = f"""| path | median | p25 | p75 | p95 |
|---|---|---|---|---|
{stats_row("relaxed circle, compiled (`relaxed_fast`)", times["rc"])}
{stats_row("relaxed circle, numpy reference (`UAVLOC_GEOMETRY=numpy`)", times["rn"])}
{stats_row(f"relaxed circle, cvxpy SDP (16), one solve ({sdp_count} regions)", times["sdp"])}
{stats_row("exact circle incl. boundary arcs, compiled (`chebyshev_circle`)", times["ec"])}
{stats_row("exact circle incl. boundary arcs, numpy reference", times["en"])}
{stats_row(f"exact circle, shapely polygons (16 segments a quarter) ({sdp_count} regions)", times["sh"])}

- Compiled vs numpy: relaxed **{med["rn"] / med["rc"]:.1f}x**, exact **{med["en"] / med["ec"]:.1f}x**
  (median over median); compiled relaxed vs one SDP solve: {med["sdp"] / med["rc"]:.0f}x; compiled
  exact vs shapely: {med["sh"] / med["ec"]:.0f}x.
- The peers' answers: SDP radius within {max(err_sdp):.1e} (relative, largest) of the exact QP's;
  shapely's circle of the polygons off the exact radius by {np.median(err_sh):.1e} relative (median),
  {max(err_sh):.1e} (largest): polygons inscribed in the outer circles cut the region's corners."""
    return table, med


def cli_batch(regions: list[ConfidenceRegion], tmp: Path) -> tuple[float, float, float, float]:
    """Medians of ``solve_us`` over ``uavloc chebyshev --batch``, and the first line's values."""
    path = tmp / "regions.jsonl"
    with path.open("w") as fh:
        for reg in regions:
            request = {
                "waypoints": reg.centers_m.tolist(),
                "inner": reg.inner_m.tolist(),
                "outer": reg.outer_m.tolist(),
            }
            fh.write(json.dumps(request) + "\n")
    out = subprocess.run(
        [sys.executable, "-m", "uavloc", "chebyshev", "--batch", str(path)],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.splitlines()
    rows = [json.loads(line)["solve_us"] for line in out]
    relaxed = [r["relaxed"] for r in rows[1:]]
    exact = [r["exact"] for r in rows[1:]]
    return statistics.median(relaxed), statistics.median(exact), rows[0]["relaxed"], rows[0]["exact"]


def fresh_process(repeats: int, env: dict[str, str]) -> tuple[float, float]:
    """Wall and CPU seconds of ``uavloc chebyshev examples/region.json`` in a new process (median)."""
    wall, cpu = [], []
    for _ in range(repeats):
        before = os.times()
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "uavloc", "chebyshev", str(ROOT / "examples" / "region.json")],
            check=True,
            capture_output=True,
            env=user_environment(**env),
        )
        wall.append(time.perf_counter() - t0)
        after = os.times()
        cpu.append(
            after.children_user - before.children_user + after.children_system - before.children_system
        )
    return statistics.median(wall), statistics.median(cpu)


def exact_steps(missions: int, seed: int) -> tuple[list[float], list[float]]:
    """Scored (greedy) step times of the ``exact`` planner, ms: compiled, then numpy, same missions."""
    out: dict[str, list[float]] = {"compiled": [], "numpy": []}
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(missions):
        sc = held_out_scenario(rng)
        target = rng.uniform(0.0, 1.0, 2) * np.asarray(sc.area_m)
        cases.append(sc.replace(target_m=(float(target[0]), float(target[1]))))
    for path in out:
        with using_geometry(path), warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fly(cases[0], make_planner("exact"), 0, MissionSettings(score_ml=False))  # load the kernels
            for j, sc in enumerate(cases):
                res = fly(
                    sc,
                    make_planner("exact"),
                    np.random.SeedSequence([seed, j]),
                    MissionSettings(score_ml=False),
                )
                out[path].extend(r.solve_ms for r in res.records if r.status == "greedy")
    return out["compiled"], out["numpy"]


def study_line(db: Path | None) -> tuple[str, float]:
    if db is None or not db.exists():
        return (
            "not measured here (pass `--study DB` of a finished `uavloc sweep examples/study.toml`)",
            math.nan,
        )
    conn = sqlite3.connect(db)
    runs = conn.execute("SELECT wall_s, written FROM runs WHERE written > 0 ORDER BY id").fetchall()
    total = conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    wall = sum(r[0] for r in runs)
    return f"{total} episodes in {wall:.0f} s over {len(runs)} run(s) on 2 local workers", wall


def verdict(value: float, bar: float) -> str:
    return "yes" if value <= bar else "**no**"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--regions", type=int, default=300)
    parser.add_argument("--sdp-regions", type=int, default=40)
    parser.add_argument("--missions", type=int, default=8)
    parser.add_argument("--seed", type=int, default=4242)
    parser.add_argument("--cold", action="store_true", help="also time one process with an empty cache")
    parser.add_argument("--study", type=Path, default=None)
    args = parser.parse_args()
    load = os.getloadavg()[0]
    regions = held_out_regions(args.regions, args.seed)
    relaxed_fast(regions[0])
    chebyshev_circle(regions[0])  # the kernels loaded: the table is of warm calls
    table, med = per_region(regions, args.sdp_regions)
    with tempfile.TemporaryDirectory() as tmp:
        b_relaxed, b_exact, first_relaxed, first_exact = cli_batch(regions, Path(tmp))
        warm_wall, warm_cpu = fresh_process(5, {})
        numpy_wall, numpy_cpu = fresh_process(5, {"UAVLOC_GEOMETRY": "numpy"})
        cold = ""
        if args.cold:
            cold_wall, cold_cpu = fresh_process(1, {"UAVLOC_KERNEL_CACHE": str(Path(tmp) / "cold")})
            cold = (
                f"\n- With an empty cache (the first run after installing or upgrading): {cold_wall:.1f} s "
                f"wall, {cold_cpu:.1f} s CPU: numba compiles the kernels the command uses and saves them."
            )
    steps_c, steps_n = exact_steps(args.missions, args.seed + 1)
    study, study_s = study_line(args.study)
    step_med = float(np.median(steps_c)) if steps_c else math.nan
    rows = [
        (
            "relaxed circle <= 30 us as `uavloc chebyshev --batch` reports it",
            f"{b_relaxed:.1f} us (in-process warm: {med['rc'] * 1e6:.1f} us)",
            verdict(b_relaxed, 30),
        ),
        (
            "exact circle of 18 annuli <= 150 us",
            f"{b_exact:.1f} us reported; {med['ec'] * 1e6:.1f} us incl. building the region",
            verdict(b_exact, 150),
        ),
        (
            "`exact` planner's scored step <= 3 ms",
            f"{step_med:.1f} ms (numpy reference {np.median(steps_n):.1f} ms)"
            if steps_c
            else "no scored step",
            verdict(step_med, 3) if steps_c else "not measured",
        ),
        (
            "default study (1,800 episodes, 2 workers) <= 30 s",
            study,
            verdict(study_s, 30) if math.isfinite(study_s) else "not measured",
        ),
        (
            "fresh `uavloc chebyshev region.json` < 1 s (cached kernels)",
            f"{warm_wall:.2f} s wall, {warm_cpu:.2f} s CPU "
            f"(numpy path: {numpy_wall:.2f} s, {numpy_cpu:.2f} s CPU)"
            + ("" if load <= (os.cpu_count() or 1) else "; the load made the wall time the other jobs'"),
            verdict(warm_wall if load <= (os.cpu_count() or 1) else warm_cpu, 1.0),
        ),
    ]
    summary = "| bar | measured | reached |\n|---|---|---|\n" + "\n".join(
        f"| {a} | {b} | {c} |" for a, b, c in rows
    )
    p95 = (
        f"p95 {np.percentile(steps_c, 95):.1f} ms compiled, {np.percentile(steps_n, 95):.1f} ms numpy"
        if steps_c
        else "none"
    )
    command = (
        f"python benchmarks/bench_kernels.py --regions {args.regions} --seed {args.seed}"
        + (" --cold" if args.cold else "")
        + (f" --study {args.study}" if args.study else "")
    )
    body = f"""## Compiled kernels against the numpy reference and the peers

`{command}` on {machine()}; load average {load:.1f} when it started (the machine is shared: every
number here is slower than on an idle one, and the ratios are the robust part).{niced_jobs()}
{args.regions} non-empty regions of 18 annuli from held-out scenarios (altitude 50-150 m,
alpha 0.9-0.99, M 11-41, noise 0.5-2x the paper's); microseconds, warm calls.

{table}

What a caller sees (with a load above the cores, a fresh process's bar is read off its CPU time,
which is what it waits on an idle machine):

{summary}

- `uavloc chebyshev --batch` over the same regions: the medians above are of the lines after the
  first; the first line's `solve_us` is {first_relaxed:.0f} us relaxed, {first_exact:.0f} us exact (the
  process loads the kernels from their cache before its first solve, untimed: see "chebyshev-cli").
- A fresh process pays for importing numba and loading its kernels once (the kernels it uses,
  each on its first call, without numba's compiler: `kernels/_jit.py`); the numpy path
  (`UAVLOC_GEOMETRY=numpy`) does not.{cold}
- `exact` scored steps: {len(steps_c)} greedy steps of {args.missions} missions of held-out
  scenarios ({p95}).
"""
    write_section("kernels", body)
    print(body)


if __name__ == "__main__":
    main()
