"""The ``uavloc`` command line (typer). It only wires the library's parts together.

Errors a user can fix (bad files, bad values) print one line, ``error: ...``, on stderr and exit
with status 2; usage errors (unknown flags) do the same.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Annotated

import typer

from uavloc.errors import InputError, UavlocError

app = typer.Typer(
    name="uavloc",
    help="Robust UAV trajectory planning for radar localization of a ground target.",
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _read_text(path: Path) -> str:
    from uavloc.settings import read_text

    return sys.stdin.read() if str(path) == "-" else read_text(path, "file", InputError)


@app.command()
def chebyshev(
    file: Annotated[Path, typer.Argument(help="JSON request file ('-' for stdin); JSON lines with --batch.")],
    batch: Annotated[
        bool, typer.Option("--batch", help="Read one request per line; answer one line each.")
    ] = False,
    method: Annotated[
        str, typer.Option(help="Relaxed circle solver: 'fast' (exact QP) or 'sdp' (cvxpy).")
    ] = "fast",
) -> None:
    """Relaxed (SDP) and exact Chebyshev circles of a confidence region given as JSON."""
    from uavloc.interfaces.chebyshev_io import METHODS, parse_json, parse_request, solve_request

    if method not in METHODS:
        raise InputError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    text = _read_text(file)
    base_dir = None if str(file) == "-" else file.resolve().parent
    if not batch:
        region = parse_request(parse_json(text), base_dir)
        print(json.dumps(solve_request(region, method)))
        return
    failures: list[str] = []
    for number, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            result = solve_request(parse_request(parse_json(line), base_dir), method)
        except (
            UavlocError,
            ValueError,
            ArithmeticError,
            RecursionError,
        ) as exc:  # one bad line, not the batch
            failures.append(f"line {number}: {exc}")
            result = {"error": str(exc)}
        print(json.dumps({"line": number, **result}), flush=True)
    if failures:
        raise InputError(f"{len(failures)} request line(s) were invalid; first: {failures[0]}")


@app.command()
def reproduce(
    out: Annotated[str, typer.Option(help="Output directory.")] = "results/reproduce",
    seed: Annotated[int, typer.Option(help="Root seed of the missions (all schemes fly the same seed).")] = 1,
    config: Annotated[
        Path | None, typer.Option(help="TOML with [scenario], [mission], [planners.NAME].")
    ] = None,
    seeds: Annotated[int, typer.Option(help="Also fly seeds seed..seed+SEEDS-1 for medians and spread.")] = 1,
    workers: Annotated[int, typer.Option(help="Worker processes for --seeds (default: all cores).")] = 0,
    schemes: Annotated[
        str | None,
        typer.Option(help="Comma-separated planners to fly (default: the paper's four; plugins by name)."),
    ] = None,
    solver_path: Annotated[
        str | None, typer.Option(help="'fast' (default) or 'reference': the cvxpy formulation of every step.")
    ] = None,
) -> None:
    """The paper's Sec. V simulation: Baseline 1, Algorithm 1, Algorithm 2, Baseline 2 on one seed."""
    import os
    import time

    from uavloc.errors import ConfigError
    from uavloc.experiments.config import load_config
    from uavloc.experiments.reproduce import SCHEMES
    from uavloc.experiments.reproduce import reproduce as run
    from uavloc.planners import planner_class

    if seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {seeds}")
    if workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {workers}")
    _check_seed("--seed", seed)
    _check_seed("--seed + --seeds", seed + seeds - 1)
    names = SCHEMES if schemes is None else tuple(s.strip() for s in schemes.split(",") if s.strip())
    if not names:
        raise ConfigError("--schemes needs at least one planner name")
    for name in names:
        planner_class(name)
    cfg = load_config(config).with_solver_path(solver_path)
    out_dir = _out_dir(out)
    total = len(names) * cfg.scenario.num_annuli + (len(names) * seeds if seeds > 1 else 0)
    t0 = time.perf_counter()
    from uavloc.interfaces.progress import progress_bar

    try:
        with progress_bar("reproduce", "steps") as bar:
            task = bar.add_task("run", total=total)
            summary = run(
                cfg,
                out_dir,
                seed=seed,
                seeds=seeds,
                workers=workers or os.cpu_count() or 1,
                schemes=names,
                progress=lambda k: bar.advance(task, k),
            )
    except KeyboardInterrupt:
        print(f"interrupted: nothing written; what {out} held is unchanged", file=sys.stderr)
        raise typer.Exit(130) from None
    print(f"wrote {out}/waypoints.csv, summary.json and figures in {time.perf_counter() - t0:.1f} s")
    for name, fin in summary["schemes"].items():
        print(
            f"  {name:10s} R_relaxed = {_fmt(fin['R_relaxed'])} m   R_exact = {_fmt(fin['R_exact'])} m   "
            f"err = {_fmt(fin['err'])} m"
        )


def _fmt(x: float | None) -> str:
    return "   n/a" if x is None else f"{x:8.3f}"


def _out_dir(text: str) -> Path:
    """An output directory from the command line: not empty, not an existing file."""
    if not text.strip():
        raise InputError("--out must name a directory")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {text!r} exists and is not a directory")
    return path


def _check_seed(flag: str, seed: int) -> None:
    if not 0 <= seed < 2**63:
        raise InputError(f"{flag} must be in [0, 2^63), got {seed}")


@app.command()
def sweep(
    config: Annotated[
        Path | None, typer.Argument(help="Sweep TOML: [sweep], [scenario], [mission], [planners.NAME].")
    ] = None,
    db: Annotated[Path, typer.Option(help="SQLite file for the results (created or resumed).")] = Path(
        "study.db"
    ),
    workers: Annotated[int, typer.Option(help="Local worker processes (default: all cores).")] = 0,
    scheduler: Annotated[
        str | None, typer.Option(help="dask.distributed scheduler, e.g. tcp://HOST:PORT.")
    ] = None,
    planners: Annotated[str | None, typer.Option(help="Comma-separated planners (default: all).")] = None,
    targets: Annotated[int | None, typer.Option(help="Number of random targets in the area.")] = None,
    seeds: Annotated[int | None, typer.Option(help="Seeds per scenario and planner.")] = None,
    seed: Annotated[int | None, typer.Option(help="Root seed (targets and episode streams).")] = None,
    solver_path: Annotated[
        str | None, typer.Option(help="'fast' (default) or 'reference': the cvxpy formulation of every step.")
    ] = None,
) -> None:
    """Monte-Carlo sweep over scenarios x planners x seeds into an SQLite file; re-running resumes."""
    import os

    from uavloc.errors import ConfigError
    from uavloc.experiments.store import Store
    from uavloc.experiments.sweep import connect, episodes, episodes_per_second, load_sweep, run_sweep
    from uavloc.settings import read_toml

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
    cfg = cfg.with_solver_path(solver_path)
    n_workers = workers or os.cpu_count() or 1
    if scheduler is not None:
        if not scheduler.strip():
            raise ConfigError("--scheduler needs an address such as tcp://HOST:PORT")
        connect(scheduler).close()  # fail before creating the database
    episodes(cfg, spec)  # every scenario of the grid is valid before the database is touched
    from uavloc.interfaces.progress import progress_bar

    with Store(db) as store, progress_bar("sweep", "episodes") as bar:
        task = bar.add_task("sweep", total=None)

        def progress(done: int, total: int) -> None:
            bar.update(task, completed=done, total=total)

        report = run_sweep(store, cfg, spec, workers=n_workers, scheduler=scheduler, progress=progress)
    where = scheduler or f"{n_workers} local worker(s)"
    if report.written:
        rate = episodes_per_second(report)
        print(
            f"{report.written} episode(s) flown on {where} in {report.wall_s:.1f} s ({rate:.2f}/s); "
            f"{report.skipped} already in {db}; {report.total} in the sweep"
        )
    elif not report.interrupted and not report.failures:
        print(f"nothing to fly: all {report.total} episode(s) of the sweep are already in {db}")
    if report.failures:
        first = report.failures[0]
        print(
            f"error: {len(report.failures)} episode(s) failed and were not stored (a re-run retries them); "
            f"first: {first.key[1]} seed {first.key[4]}: {first.message}",
            file=sys.stderr,
        )
        raise typer.Exit(1)
    if report.interrupted:
        print(
            f"interrupted: kept the {report.written} finished episode(s); run the same command to resume",
            file=sys.stderr,
        )
        raise typer.Exit(130)


@app.command()
def report(
    db: Annotated[Path, typer.Argument(help="Study database written by `uavloc sweep`.")],
    out: Annotated[str, typer.Option(help="Output directory.")] = "results/report",
    accuracy: Annotated[float, typer.Option(help="Accuracy for 'waypoints needed', metres.")] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the bootstrap resampling.")] = 0,
) -> None:
    """Statistics of a study: report.md, CSVs (episodes.csv, ...) and figures."""
    from uavloc.experiments.report import build_report

    if not (0 < accuracy < math.inf):
        raise InputError(f"--accuracy must be a positive number of metres, got {accuracy}")
    _check_seed("--seed", seed)
    info = build_report(db, _out_dir(out), accuracy, seed)
    print(f"wrote {out}/report.md and {len(info['files']) - 1} more files from {info['episodes']} episodes")


@app.command()
def scenario(
    out: Annotated[Path | None, typer.Option(help="Write the TOML here instead of printing it.")] = None,
    config: Annotated[
        Path | None, typer.Option(help="Start from this scenario TOML instead of Table I.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --out file.")] = False,
) -> None:
    """Print (or write) a scenario as TOML, Table I of the paper by default, with derived values."""
    import tomli_w

    from uavloc.scenario import Scenario

    sc = Scenario.load_toml(config) if config else Scenario.paper()
    if out is not None:
        if out.is_dir():
            raise InputError(f"--out {str(out)!r} is a directory; give a file name")
        if out.exists() and not force:
            raise InputError(f"--out {str(out)!r} exists; add --force to overwrite it")
        try:
            sc.save_toml(out)
        except OSError as exc:
            raise InputError(f"cannot write {str(out)!r}: {exc.strerror or exc}") from None
        print(f"wrote {out}")
        return
    print(tomli_w.dumps(sc.to_dict()), end="")
    print(
        f"# derived: eta = {sc.eta_per_m:.6g} 1/m, step = {sc.step_m:g} m, K = {sc.num_annuli} intervals, "
        f"t = {sc.t_quantile:.4f}, Pr(p_s in S_N) = {sc.expected_coverage:.4f}"
    )


from uavloc.interfaces.field import register as _register_field_commands  # noqa: E402 - after app

_register_field_commands(app)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for any error the user can fix)."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        args = ["--help"]
    from uavloc.runtime import single_threaded_blas

    single_threaded_blas()
    try:
        rv = app(args=args, standalone_mode=False, prog_name="uavloc")
    except UavlocError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (typer.Abort, KeyboardInterrupt):
        print("error: interrupted", file=sys.stderr)
        return 130
    except typer.Exit as exc:
        return int(getattr(exc, "exit_code", 0) or 0)
    except Exception as exc:
        # Usage errors (unknown option, missing argument) come from typer's click layer, whose
        # classes moved between typer versions: recognize them by their interface.
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            print(f"error: {exc.format_message()}", file=sys.stderr)
            return int(exc.exit_code) if exc.exit_code else 2
        raise
    return rv if isinstance(rv, int) else 0


def entry_point() -> None:  # pragma: no cover - exercised through the console script
    """Console-script entry: exit with :func:`main`'s status."""
    sys.exit(main())
