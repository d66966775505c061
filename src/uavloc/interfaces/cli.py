"""The ``uavloc`` command line (typer). It only wires the library's parts together.

Errors a user can fix (bad files, bad values) print one line, ``error: ...``, on stderr and exit
with status 2; usage errors (unknown flags) do the same.
"""

from __future__ import annotations

import json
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
    if str(path) == "-":
        return sys.stdin.read()
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise InputError(f"{str(path)!r} is a directory, not a file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {str(path)!r}: {exc}") from None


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
        except UavlocError as exc:
            failures.append(f"line {number}: {exc}")
            result = {"error": str(exc)}
        print(json.dumps({"line": number, **result}), flush=True)
    if failures:
        raise InputError(f"{len(failures)} request line(s) were invalid; first: {failures[0]}")


@app.command()
def reproduce(
    out: Annotated[Path, typer.Option(help="Output directory.")] = Path("results/reproduce"),
    seed: Annotated[int, typer.Option(help="Root seed of the missions (all schemes fly the same seed).")] = 1,
    config: Annotated[
        Path | None, typer.Option(help="TOML with [scenario], [mission], [planners.NAME].")
    ] = None,
    seeds: Annotated[int, typer.Option(help="Also fly seeds seed..seed+SEEDS-1 for medians and spread.")] = 1,
    workers: Annotated[int, typer.Option(help="Worker processes for --seeds (default: all cores).")] = 0,
) -> None:
    """The paper's Sec. V simulation: Baseline 1, Algorithm 1, Algorithm 2, Baseline 2 on one seed."""
    import os
    import time

    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    from uavloc.errors import ConfigError
    from uavloc.experiments.config import load_config
    from uavloc.experiments.reproduce import SCHEMES
    from uavloc.experiments.reproduce import reproduce as run

    if seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {seeds}")
    if workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {workers}")
    cfg = load_config(config)
    _check_writable_dir(out)
    total = len(SCHEMES) * cfg.scenario.num_annuli + (len(SCHEMES) * seeds if seeds > 1 else 0)
    t0 = time.perf_counter()
    with Progress(
        TextColumn("[bold]reproduce"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("steps"),
        TimeElapsedColumn(),
        transient=False,
    ) as bar:
        task = bar.add_task("run", total=total)
        summary = run(
            cfg,
            out,
            seed=seed,
            seeds=seeds,
            workers=workers or os.cpu_count() or 1,
            progress=lambda k: bar.advance(task, k),
        )
    print(f"wrote {out}/waypoints.csv, summary.json and figures in {time.perf_counter() - t0:.1f} s")
    for name, fin in summary["schemes"].items():
        print(
            f"  {name:10s} R_relaxed = {_fmt(fin['R_relaxed'])} m   R_exact = {_fmt(fin['R_exact'])} m   "
            f"err = {_fmt(fin['err'])} m"
        )


def _fmt(x: float | None) -> str:
    return "   n/a" if x is None else f"{x:8.3f}"


def _check_writable_dir(path: Path) -> None:
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {str(path)!r} exists and is not a directory")


@app.command()
def scenario(
    out: Annotated[Path | None, typer.Option(help="Write the TOML here instead of printing it.")] = None,
    config: Annotated[
        Path | None, typer.Option(help="Start from this scenario TOML instead of Table I.")
    ] = None,
) -> None:
    """Print (or write) a scenario as TOML, Table I of the paper by default, with derived values."""
    import tomli_w

    from uavloc.scenario import Scenario

    sc = Scenario.load_toml(config) if config else Scenario.paper()
    if out is not None:
        sc.save_toml(out)
        print(f"wrote {out}")
        return
    print(tomli_w.dumps(sc.to_dict()), end="")
    print(
        f"# derived: eta = {sc.eta_per_m:.6g} 1/m, step = {sc.step_m:g} m, K = {sc.num_annuli} intervals, "
        f"t = {sc.t_quantile:.4f}, Pr(p_s in S_N) = {sc.expected_coverage:.4f}"
    )


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return the exit status (2 for any error the user can fix)."""
    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        args = ["--help"]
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
