"""``uavloc reproduce`` and ``uavloc scenario``: the paper's simulation and its scenario file."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from uavloc.errors import ConfigError
from uavloc.interfaces.cli.common import (
    CommandExit,
    check_seed,
    fmt_m,
    note_first_compilation,
    out_dir,
    refuse_overwrite,
    wrote,
)


def reproduce(
    out: Annotated[str, typer.Option(help="Output directory.")] = "results/reproduce",
    seed: Annotated[int, typer.Option(help="Root seed of the missions (all schemes fly the same seed).")] = 1,
    config: Annotated[
        Path | None, typer.Option(help="TOML with [scenario], [mission], [planners.NAME].")
    ] = None,
    seeds: Annotated[int, typer.Option(help="Also fly seeds seed..seed+SEEDS-1 for medians and spread.")] = 1,
    workers: Annotated[int, typer.Option(help="Worker processes for --seeds; 0 means one per core.")] = 0,
    schemes: Annotated[
        str | None,
        typer.Option(
            metavar="NAME,...",
            help="Comma-separated planners to fly, of {planners} (default: the paper's four and the "
            "recommended 'exact').",
        ),
    ] = None,
    solver_path: Annotated[
        str | None,
        typer.Option(
            metavar="[{solver_paths}]",
            help="'fast' (default) or 'reference': the cvxpy formulation of every step.",
        ),
    ] = None,
    scenario_file: Annotated[
        Path | None,
        typer.Option(
            "--scenario", help="Scenario TOML (as `uavloc scenario --out` writes) instead of Table I."
        ),
    ] = None,
    force: Annotated[
        bool, typer.Option("--force", help="Replace the outputs of an earlier run in --out.")
    ] = False,
) -> None:
    """The main job: the paper's Sec. V simulation, figures and claims.

    Flies Baseline 1, Algorithm 1, Algorithm 2 and Baseline 2, and the recommended online planner
    'exact' beside them, in the scenario of Table I on one seed, and writes waypoints.csv,
    summary.json and the paper's Fig. 2-4; with --seeds, also seeds.csv, fig5_seeds.png and
    claims.md over many seeds.
    """
    import time

    from uavloc.experiments.config import load_config, with_scenario_file
    from uavloc.experiments.reproduce import MAX_SEEDS, OUTPUTS, SCHEMES, progress_total
    from uavloc.experiments.reproduce import reproduce as run
    from uavloc.planners import planner_class

    if seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {seeds}")
    if seeds > MAX_SEEDS:
        raise ConfigError(f"--seeds {seeds:,} is above the limit of {MAX_SEEDS:,} (docs/limits.md)")
    if workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {workers}")
    check_seed("--seed", seed)
    check_seed("--seed + --seeds", seed + seeds - 1)
    names = SCHEMES if schemes is None else tuple(s.strip() for s in schemes.split(",") if s.strip())
    if not names:
        raise ConfigError("--schemes needs at least one planner name")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"--schemes lists {twice[0]!r} more than once")
    for name in names:
        planner_class(name)
    cfg = with_scenario_file(load_config(config), scenario_file).with_solver_path(solver_path)
    directory = out_dir(out)
    refuse_overwrite("--out", directory, force, OUTPUTS)
    total = progress_total(len(names), cfg.scenario.num_annuli, seeds)
    t0 = time.perf_counter()
    from uavloc.interfaces.cli.progress import progress_bar

    note_first_compilation()
    try:
        with progress_bar("reproduce", "steps") as bar:
            task = bar.add_task("run", total=total)
            summary = run(
                cfg,
                directory,
                seed=seed,
                seeds=seeds,
                workers=workers,
                schemes=names,
                progress=lambda k: bar.advance(task, k),
            )
    except KeyboardInterrupt:
        print(f"interrupted: nothing written; what {out} held is unchanged", file=sys.stderr)
        raise CommandExit(130) from None
    files = ["waypoints.csv", "summary.json", "fig2_region.png", "fig3_trajectories.png", "fig4_errors.png"]
    if seeds > 1:
        files += ["seeds.csv", "fig5_seeds.png", "claims.md"]
    wrote(f"{', '.join(files)} in {out}/ in {time.perf_counter() - t0:.1f} s")
    print(f"seed {seed}, final waypoint:")
    width = max(10, *(len(name) for name in summary["schemes"]))  # the columns line up
    for name, fin in summary["schemes"].items():
        print(
            f"  {name:{width}s} R_relaxed = {fmt_m(fin['R_relaxed'])} m   "
            f"R_exact = {fmt_m(fin['R_exact'])} m   err = {fmt_m(fin['err'])} m"
            + ("   (empty region)" if fin.get("empty") else "")
        )
    final = (summary.get("seeds") or {}).get("final")
    if final:
        print(f"medians over seeds {seed}..{seed + seeds - 1}, final waypoint (empty regions left out):")
        for name, fin in final.items():
            empty = f"   ({fin['empty']} empty)" if fin.get("empty") else ""
            print(
                f"  {name:{width}s} R_relaxed = {fmt_m(fin['R_relaxed']['median'])} m   "
                f"R_exact = {fmt_m(fin['R_exact']['median'])} m   err = {fmt_m(fin['err']['median'])} m"
                + empty
            )


def scenario(
    out: Annotated[Path | None, typer.Option(help="Write the TOML here instead of printing it.")] = None,
    config: Annotated[
        Path | None, typer.Option(help="Start from this scenario TOML instead of Table I.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --out file.")] = False,
) -> None:
    """Print or write a scenario as TOML, Table I by default."""
    import tomli_w

    from uavloc.files import write_text_atomically
    from uavloc.scenario import Scenario

    sc = Scenario.load_toml(config) if config else Scenario.paper()
    if out is not None:
        refuse_overwrite("--out", out, force)
        write_text_atomically(out, tomli_w.dumps(sc.to_dict()), "--out")
        wrote(f"{out}")
        return
    print(tomli_w.dumps(sc.to_dict()), end="")
    print(
        f"# derived: eta = {sc.eta_per_m:.6g} 1/m, step = {sc.step_m:g} m, K = {sc.num_annuli} intervals, "
        f"t = {sc.t_quantile:.4f}, Pr(p_s in S_N) = {sc.expected_coverage:.4f}"
    )
