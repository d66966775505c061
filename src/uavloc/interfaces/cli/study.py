"""``uavloc sweep`` and ``uavloc report``: Monte-Carlo studies into SQLite, and their statistics."""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from uavloc.errors import ConfigError, InputError
from uavloc.interfaces.cli.common import (
    CommandExit,
    check_seed,
    note_first_compilation,
    out_dir,
    refuse_overwrite,
    wrote,
)


def sweep(
    config: Annotated[
        Path | None,
        typer.Argument(
            metavar="[CONFIG]", help="Sweep TOML: [sweep], [scenario], [mission], [planners.NAME]."
        ),
    ] = None,
    db: Annotated[Path, typer.Option(help="SQLite file for the results (created or resumed).")] = Path(
        "study.db"
    ),
    workers: Annotated[int, typer.Option(help="Local worker processes; 0 means one per core.")] = 0,
    scheduler: Annotated[
        str | None, typer.Option(help="dask.distributed scheduler, e.g. tcp://HOST:PORT.")
    ] = None,
    planners: Annotated[
        str | None,
        typer.Option(
            metavar="NAME,...",
            help="Comma-separated planners, of {planners} (default: all but policy, which needs a model).",
        ),
    ] = None,
    targets: Annotated[int | None, typer.Option(help="Number of random targets in the area.")] = None,
    seeds: Annotated[int | None, typer.Option(help="Seeds per scenario and planner.")] = None,
    seed: Annotated[int | None, typer.Option(help="Root seed (targets and episode streams).")] = None,
    solver_path: Annotated[
        str | None,
        typer.Option(
            metavar="[{solver_paths}]",
            help="'fast' (default) or 'reference': the cvxpy formulation of every step.",
        ),
    ] = None,
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run",
            help="Check the sweep, count its episodes (stored, to fly) and estimate its time; fly nothing.",
        ),
    ] = False,
    scenario_file: Annotated[
        Path | None,
        typer.Option(
            "--scenario", help="Scenario TOML (as `uavloc scenario --out` writes) instead of Table I."
        ),
    ] = None,
) -> None:
    """Monte-Carlo sweeps into SQLite; re-running resumes.

    A grid of scenarios x planners x seeds. Each finished episode is stored in one transaction,
    so a sweep killed at any moment resumes
    where it stopped. Two sweeps on one database fly disjoint episodes.
    """
    from uavloc.experiments.config import with_scenario_file
    from uavloc.experiments.parallel import worker_count
    from uavloc.experiments.store import Store
    from uavloc.experiments.sweep import (
        count_finished,
        episodes_per_second,
        grid_scenarios,
        load_sweep,
        run_sweep,
    )
    from uavloc.files import read_toml

    data: dict = {}
    source = "command line"
    if config is not None:
        data = read_toml(config)
        source = str(config)
    if workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {workers}")
    if planners is not None and not [p for p in planners.split(",") if p.strip()]:
        raise ConfigError("--planners needs at least one planner name")
    overrides = {
        "planners": tuple(p.strip() for p in planners.split(",") if p.strip()) if planners else None,
        "targets": targets,
        "seeds": seeds,
        "seed": seed,
    }
    cfg, spec = load_sweep(data, source, overrides)
    cfg = with_scenario_file(cfg, scenario_file).with_solver_path(solver_path)
    grid_scenarios(cfg, spec)  # every scenario of the grid is valid before the database is touched
    if scheduler is not None:
        from uavloc.experiments.cluster import probe_scheduler

        probe_scheduler(scheduler)  # fails in one line, in bounded time, before the database exists
    if dry_run:
        from uavloc.experiments.estimate import estimate

        stored = 0
        if db.exists():
            with Store(db, readonly=True) as store:
                stored = count_finished(store, cfg, spec)
                guess = estimate(store, cfg, spec, worker_count(workers, spec.size))
        else:
            guess = estimate(None, cfg, spec, worker_count(workers, spec.size))
        to_fly = spec.size - stored
        n_workers = worker_count(workers, to_fly)
        where = scheduler or f"{n_workers} local worker(s)"
        print(f"{spec.size} episode(s) in the sweep; {stored} already in {db}; {to_fly} to fly on {where}")
        if to_fly and not scheduler:
            known = f"about {_duration(guess.seconds)}" if guess.seconds else ""
            if guess.unknown:
                missing = f"no stored episode of {', '.join(guess.unknown)} to time it by"
                known = f"{known} for the others; {missing}" if known else missing
            source = f"medians of the episodes in {db}"
            if guess.reference:
                names = ", ".join(guess.reference)
                table1 = "the default study's medians, Table I on a 2-core machine"
                source = (
                    f"{source}; for {names}: {table1}"
                    if len(guess.reference) < sum(1 for n in guess.to_fly.values() if n)
                    else f"no episode in {db} yet: {table1}"
                )
            print(f"estimated time: {known} ({source})")
        return
    from uavloc.interfaces.cli.progress import progress_bar

    if not scheduler:  # a cluster's workers have their own caches
        note_first_compilation()
    with Store(db) as store, progress_bar("sweep", "episodes") as bar:
        task = bar.add_task("sweep", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        report = run_sweep(store, cfg, spec, workers=workers, scheduler=scheduler, progress=progress)
    where = scheduler or f"{report.workers} local worker(s)"
    others = f"; {report.taken} being flown by another sweep on {db}" if report.taken else ""
    if report.written:
        rate = episodes_per_second(report)
        print(
            f"{report.written} episode(s) flown on {where} in {report.wall_s:.1f} s ({rate:.2f}/s); "
            f"{report.skipped} already in {db}{others}; {report.total} in the sweep"
        )
    elif not report.interrupted and not report.failures:
        if report.taken:
            print(
                f"nothing flown here: {report.skipped} episode(s) already in {db}{others}; "
                f"{report.total} in the sweep"
            )
        else:
            print(f"nothing to fly: all {report.total} episode(s) of the sweep are already in {db}")
    if report.failures:
        first = report.failures[0]
        print(
            f"error: {len(report.failures)} episode(s) failed and were not stored (a re-run retries them); "
            f"first: {first.key[1]} seed {first.key[4]}: {first.message}",
            file=sys.stderr,
        )
        raise CommandExit(1)
    if report.interrupted:
        print(
            f"interrupted: kept the {report.written} finished episode(s); run the same command to resume",
            file=sys.stderr,
        )
        raise CommandExit(130)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    return f"{seconds / 60:.1f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


# --------------------------------------------------------------------------- report
def report(
    db: Annotated[Path, typer.Argument(metavar="DB", help="Study database written by `uavloc sweep`.")],
    out: Annotated[str, typer.Option(help="Output directory.")] = "results/report",
    accuracy: Annotated[float, typer.Option(help="Accuracy for 'waypoints needed', metres.")] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the bootstrap resampling.")] = 0,
    teleport: Annotated[
        bool,
        typer.Option(
            "--teleport/--no-teleport",
            help="Fly the teleport bound of every episode for the leaderboard's 'x teleport' column "
            "(about 20 ms each); --no-teleport leaves that column empty.",
        ),
    ] = True,
    force: Annotated[
        bool, typer.Option("--force", help="Replace the outputs of an earlier report in --out.")
    ] = False,
) -> None:
    """Statistics of a study database: report.md, CSVs and figures.

    Reads the database in one transaction (a consistent snapshot, also while a sweep writes it),
    and writes report.md (opening with the leaderboard), episodes.csv, waypoint_stats.csv,
    coverage.csv, accuracy.csv, leaderboard.csv and four figures.
    """
    from uavloc.experiments.report import OUTPUTS, build_report

    if not (0 < accuracy < math.inf):
        raise InputError(f"--accuracy must be a positive number of metres, got {accuracy}")
    check_seed("--seed", seed)
    directory = out_dir(out)
    refuse_overwrite("--out", directory, force, OUTPUTS)
    info = build_report(db, directory, accuracy, seed, teleport)
    wrote(f"{out}/report.md and {len(info['files']) - 1} more files from {info['episodes']} episodes")
    for warning in info.get("warnings", []):
        print(f"warning: {warning}", file=sys.stderr)
