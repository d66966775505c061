"""The ``uavloc`` command line (typer). It only wires the library's parts together.

Every failure ends in one line on stderr and an exit status (``docs/limits.md`` lists them):
errors a user can fix (bad files, values, flags) print ``error: ...`` and exit 2; a failure of
the machine or a file's state (disk full, read-only, damaged) prints ``error: ...`` naming the
file and what was kept, and exits 1; anything unexpected prints ``internal error: ...`` and
exits 1. Ctrl-C exits 130. stdout carries only results; progress bars go to stderr.
"""

from __future__ import annotations

import os
import signal
import sys


def _interrupted_while_starting(signum: int, frame: object) -> None:  # pragma: no cover - timing
    os.write(2, b"error: interrupted\n")
    os._exit(130)


# Ctrl-C while this module (and typer) is still being imported, before main() can catch it:
# one line and exit status 130 instead of a traceback from the import machinery. The previous
# handler is restored at the end of the module.
try:
    _PREVIOUS_SIGINT = signal.signal(signal.SIGINT, _interrupted_while_starting)
except ValueError:  # imported from a thread other than the main one
    _PREVIOUS_SIGINT = None

import contextlib  # noqa: E402
import functools  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import IO, Annotated, Any  # noqa: E402

import typer  # noqa: E402

from uavloc.errors import ConfigError, InputError, UavlocError, os_reason  # noqa: E402

app = typer.Typer(
    name="uavloc",
    help="Robust UAV trajectory planning for radar localization of a ground target.",
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


def _print_version(value: bool) -> None:
    if value:
        from uavloc import __version__

        print(f"uavloc {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_print_version, is_eager=True, help="Print the version and exit."),
    ] = False,
) -> None:
    """Robust UAV trajectory planning for radar localization of a ground target."""


class _Exit(BaseException):
    """End a command with this exit status after it printed its own message.

    Not typer's Exit: typer also turns a Ctrl-C it catches into an exit status 130 and says
    nothing, and :func:`main` must tell that one apart to print it.
    """

    def __init__(self, status: int) -> None:
        super().__init__(status)
        self.status = status


def _emit(text: str) -> None:
    """Write one line of results to stdout now (a pipe reader sees each answer as it is computed).

    A closed pipe ends the command quietly (``main``); any other failure to write (a full disk) is
    the machine's, exit status 1, not a problem of the input being read.
    """
    try:
        sys.stdout.write(text + "\n")
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        from uavloc.errors import StorageError

        raise StorageError(f"cannot write the answers to stdout: {os_reason(exc)}") from None


# --------------------------------------------------------------------------- chebyshev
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
    """Chebyshev circles, relaxed and exact, of regions given as JSON.

    A request is read from a regular file of at most 16 MiB, or from stdin ('-'). With --batch,
    lines are split on newline bytes only, each line is decoded as UTF-8 on its own (a bad line
    gets an error object, the others are still answered), and each answer is written as soon as
    it is computed.
    """
    from uavloc.interfaces.chebyshev_io import METHODS, parse_json, parse_request, solve_request
    from uavloc.settings import MAX_FILE_BYTES, decode_utf8, read_bytes

    if method not in METHODS:
        raise InputError(f"--method must be one of {', '.join(METHODS)}, got {method!r}")
    stdin = str(file) == "-"
    base_dir = None if stdin else file.resolve().parent
    if batch:
        _batch(file, stdin, base_dir, method)
        return
    if stdin:
        data = _stdin_bytes().read(MAX_FILE_BYTES + 1)
        if len(data) > MAX_FILE_BYTES:
            raise InputError(
                f"the request on stdin is over the limit of {MAX_FILE_BYTES:,} bytes (docs/limits.md)"
            )
        text = decode_utf8(data, "the request on stdin", InputError)
    else:
        text = decode_utf8(
            read_bytes(file, "request file", InputError), f"request file {str(file)!r}", InputError
        )
    region = parse_request(parse_json(text), base_dir)
    _emit(json.dumps(solve_request(region, method)))


def _stdin_bytes() -> IO[bytes]:
    """The bytes of stdin (a text stream without a buffer, as tests substitute, is encoded as UTF-8)."""
    buffer = getattr(sys.stdin, "buffer", None)
    if buffer is not None:
        return buffer
    import io

    return io.BytesIO(sys.stdin.read().encode("utf-8", "surrogateescape"))


def _batch(file: Path, stdin: bool, base_dir: Path | None, method: str) -> None:
    from uavloc.interfaces.chebyshev_io import parse_json, parse_request, solve_request
    from uavloc.interfaces.lines import bounded_lines
    from uavloc.settings import MAX_FILE_BYTES, open_regular

    stream = _stdin_bytes() if stdin else open_regular(file, "request file", InputError)
    failures = 0
    first = ""
    try:
        for number, line in enumerate(bounded_lines(stream, MAX_FILE_BYTES), start=1):
            if line is not None and not line.strip():
                continue
            try:
                if line is None:
                    raise InputError(
                        f"the line is over the limit of {MAX_FILE_BYTES:,} bytes (docs/limits.md)"
                    )
                try:
                    text = line.decode("utf-8")
                except UnicodeDecodeError as exc:
                    raise InputError(
                        f"the line is not UTF-8 text: bad byte 0x{line[exc.start]:02x} "
                        f"at byte {exc.start + 1}"
                    ) from None
                result = solve_request(parse_request(parse_json(text), base_dir), method)
            except (
                UavlocError,
                ValueError,
                ArithmeticError,
                RecursionError,
            ) as exc:  # one line, not the batch
                message = " ".join(str(exc).split())
                failures += 1
                first = first or f"line {number}: {message}"
                result = {"error": message}
            _emit(json.dumps({"line": number, **result}))
    except BrokenPipeError:
        raise  # stdout closed by its reader: main() ends quietly
    except OSError as exc:
        raise InputError(f"cannot read the requests from {str(file)!r}: {os_reason(exc)}") from None
    finally:
        if not stdin:
            stream.close()
    if failures:
        raise InputError(f"{failures} request line(s) were invalid; first: {first}")


# --------------------------------------------------------------------------- reproduce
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
        typer.Option(
            help="Comma-separated planners to fly (default: the paper's four and the recommended 'exact'; "
            "plugins by name)."
        ),
    ] = None,
    solver_path: Annotated[
        str | None, typer.Option(help="'fast' (default) or 'reference': the cvxpy formulation of every step.")
    ] = None,
) -> None:
    """The main job: the paper's Sec. V simulation, figures and claims.

    Flies Baseline 1, Algorithm 1, Algorithm 2 and Baseline 2, and the recommended online planner
    'exact' beside them, in the scenario of Table I on one seed, and writes waypoints.csv,
    summary.json and the paper's Fig. 2-4; with --seeds, also seeds.csv, fig5_seeds.png and
    claims.md over many seeds.
    """
    import time

    from uavloc.experiments.config import load_config
    from uavloc.experiments.reproduce import MAX_SEEDS, SCHEMES
    from uavloc.experiments.reproduce import reproduce as run
    from uavloc.planners import planner_class

    if seeds < 1:
        raise ConfigError(f"--seeds must be >= 1, got {seeds}")
    if seeds > MAX_SEEDS:
        raise ConfigError(f"--seeds {seeds:,} is above the limit of {MAX_SEEDS:,} (docs/limits.md)")
    if workers < 0:
        raise ConfigError(f"--workers must be >= 0, got {workers}")
    _check_seed("--seed", seed)
    _check_seed("--seed + --seeds", seed + seeds - 1)
    names = SCHEMES if schemes is None else tuple(s.strip() for s in schemes.split(",") if s.strip())
    if not names:
        raise ConfigError("--schemes needs at least one planner name")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(f"--schemes lists {twice[0]!r} more than once")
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
                workers=workers,
                schemes=names,
                progress=lambda k: bar.advance(task, k),
            )
    except KeyboardInterrupt:
        print(f"interrupted: nothing written; what {out} held is unchanged", file=sys.stderr)
        raise _Exit(130) from None
    print(f"wrote {out}/waypoints.csv, summary.json and figures in {time.perf_counter() - t0:.1f} s")
    for name, fin in summary["schemes"].items():
        print(
            f"  {name:10s} R_relaxed = {_fmt(fin['R_relaxed'])} m   R_exact = {_fmt(fin['R_exact'])} m   "
            f"err = {_fmt(fin['err'])} m" + ("   (empty region)" if fin.get("empty") else "")
        )


def _fmt(x: float | None) -> str:
    return "     n/a" if x is None else f"{x:8.3f}"


def _out_dir(text: str) -> Path:
    """An output directory from the command line: not empty, not an existing file."""
    if not text.strip():
        raise InputError("--out must name a directory")
    if "\0" in text:
        raise InputError(f"--out {text!r} contains a NUL byte")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {text!r} exists and is not a directory")
    return path


def _check_seed(flag: str, seed: int) -> None:
    if not 0 <= seed < 2**63:
        raise InputError(f"{flag} must be in [0, 2^63), got {seed}")


# --------------------------------------------------------------------------- sweep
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
    dry_run: Annotated[
        bool,
        typer.Option(
            "--dry-run", help="Check the sweep and count its episodes (stored, to fly); fly nothing."
        ),
    ] = False,
) -> None:
    """Monte-Carlo sweeps into SQLite; re-running resumes.

    A grid of scenarios x planners x seeds. Each finished episode is stored in one transaction,
    so a sweep killed at any moment resumes
    where it stopped. Two sweeps on one database fly disjoint episodes.
    """
    from uavloc.experiments.parallel import worker_count
    from uavloc.experiments.store import Store
    from uavloc.experiments.sweep import (
        count_finished,
        episodes_per_second,
        grid_scenarios,
        load_sweep,
        run_sweep,
    )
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
    grid_scenarios(cfg, spec)  # every scenario of the grid is valid before the database is touched
    if scheduler is not None:
        from uavloc.experiments.cluster import probe_scheduler

        probe_scheduler(scheduler)  # fails in one line, in bounded time, before the database exists
    if dry_run:
        stored = 0
        if db.exists():
            with Store(db, readonly=True) as store:
                stored = count_finished(store, cfg, spec)
        to_fly = spec.size - stored
        where = scheduler or f"{worker_count(workers, to_fly)} local worker(s)"
        print(f"{spec.size} episode(s) in the sweep; {stored} already in {db}; {to_fly} to fly on {where}")
        return
    from uavloc.interfaces.progress import progress_bar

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
        raise _Exit(1)
    if report.interrupted:
        print(
            f"interrupted: kept the {report.written} finished episode(s); run the same command to resume",
            file=sys.stderr,
        )
        raise _Exit(130)


# --------------------------------------------------------------------------- report
@app.command()
def report(
    db: Annotated[Path, typer.Argument(help="Study database written by `uavloc sweep`.")],
    out: Annotated[str, typer.Option(help="Output directory.")] = "results/report",
    accuracy: Annotated[float, typer.Option(help="Accuracy for 'waypoints needed', metres.")] = 1.0,
    seed: Annotated[int, typer.Option(help="Seed of the bootstrap resampling.")] = 0,
    teleport: Annotated[
        bool,
        typer.Option(
            "--teleport/--no-teleport",
            help="Fly the teleport bound of every episode for the leaderboard (about 20 ms each).",
        ),
    ] = True,
) -> None:
    """Statistics of a study database: report.md, CSVs and figures.

    Reads the database in one transaction (a consistent snapshot, also while a sweep writes it),
    and writes report.md (opening with the leaderboard), episodes.csv, waypoint_stats.csv,
    coverage.csv, accuracy.csv, leaderboard.csv and four figures.
    """
    from uavloc.experiments.report import build_report

    if not (0 < accuracy < math.inf):
        raise InputError(f"--accuracy must be a positive number of metres, got {accuracy}")
    _check_seed("--seed", seed)
    info = build_report(db, _out_dir(out), accuracy, seed, teleport)
    print(f"wrote {out}/report.md and {len(info['files']) - 1} more files from {info['episodes']} episodes")


# --------------------------------------------------------------------------- scenario
@app.command()
def scenario(
    out: Annotated[Path | None, typer.Option(help="Write the TOML here instead of printing it.")] = None,
    config: Annotated[
        Path | None, typer.Option(help="Start from this scenario TOML instead of Table I.")
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite an existing --out file.")] = False,
) -> None:
    """Print or write a scenario as TOML, Table I by default."""
    import tomli_w

    from uavloc.scenario import Scenario
    from uavloc.settings import write_text_atomically

    sc = Scenario.load_toml(config) if config else Scenario.paper()
    if out is not None:
        if os.path.lexists(out) and not out.is_dir() and not force:  # a dangling link too
            raise InputError(f"--out {str(out)!r} exists; add --force to overwrite it")
        write_text_atomically(out, tomli_w.dumps(sc.to_dict()), "--out")
        print(f"wrote {out}")
        return
    print(tomli_w.dumps(sc.to_dict()), end="")
    print(
        f"# derived: eta = {sc.eta_per_m:.6g} 1/m, step = {sc.step_m:g} m, K = {sc.num_annuli} intervals, "
        f"t = {sc.t_quantile:.4f}, Pr(p_s in S_N) = {sc.expected_coverage:.4f}"
    )


from uavloc.interfaces.field import register as _register_field_commands  # noqa: E402 - after app

_register_field_commands(app)


class _Interrupted(BaseException):
    """Ctrl-C inside a command, carried past typer (which would turn it into a silent exit 130)."""


class _BrokenPipe(BaseException):
    """stdout closed by its reader, carried past typer (which would exit 1 and wrap sys.stdout)."""


def _guarded(callback: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(callback)
    def run(*args: Any, **kwargs: Any) -> Any:
        try:
            return callback(*args, **kwargs)
        except KeyboardInterrupt:
            raise _Interrupted from None
        except BrokenPipeError:
            raise _BrokenPipe from None

    return run


def _conventions(application: typer.Typer) -> None:
    """Apply the command-line conventions to every command, the field commands too.

    Each command's summary in ``uavloc --help`` is its docstring's first paragraph, whole (click
    would cut it at the first full stop, "The paper's Sec.", or at 45 characters). Ctrl-C and a
    closed stdout reach :func:`main`, which reports them in one line.
    """
    for info in application.registered_commands:
        if info.callback is not None and not getattr(info.callback, "_uavloc_guarded", False):
            info.callback = _guarded(info.callback)
            info.callback._uavloc_guarded = True  # type: ignore[attr-defined]
        if info.short_help:
            continue
        doc = info.help or (info.callback.__doc__ if info.callback else None) or ""
        first = " ".join(doc.strip().split("\n\n")[0].split())
        if first:
            info.short_help = first


_conventions(app)
if _PREVIOUS_SIGINT is not None:
    signal.signal(signal.SIGINT, _PREVIOUS_SIGINT)


# --------------------------------------------------------------------------- entry
def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _quiet_stdout() -> None:
    """After a broken pipe, point stdout at /dev/null so the interpreter's final flush is silent."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # stdout is not a real file (tests capture it)
        pass


def main(argv: list[str] | None = None) -> int:
    """Run the command line; return its exit status (``docs/limits.md`` lists them).

    0 success; 2 an error the user can fix; 1 a failure of the machine or a file's state, a
    failed episode or output, or an internal error; 130 Ctrl-C; 141 stdout closed (a broken pipe).
    Set ``UAVLOC_DEBUG=1`` to see the traceback of an internal error.
    """
    import sqlite3

    args = sys.argv[1:] if argv is None else list(argv)
    if not args:
        args = ["--help"]
    bad = next((a for a in args if "\0" in a), None)
    if bad is not None:  # only possible in-process: an OS argument cannot hold one
        _error_line(f"error: the argument {bad!r} contains a NUL byte")
        return 2
    try:
        from uavloc.runtime import single_threaded_blas

        single_threaded_blas()
        rv = app(args=args, standalone_mode=False, prog_name="uavloc")
    except UavlocError as exc:
        _error_line(f"error: {_one_line(exc)}")
        return exc.exit_status
    except (typer.Abort, KeyboardInterrupt, _Interrupted):
        _error_line("error: interrupted")
        return 130
    except _Exit as exc:
        return exc.status
    except typer.Exit as exc:
        return int(getattr(exc, "exit_code", 0) or 0)
    except (BrokenPipeError, _BrokenPipe):
        _quiet_stdout()
        return 141
    except Exception as exc:
        # Usage errors (unknown option, missing argument) come from typer's click layer, whose
        # classes moved between typer versions: recognize them by their interface.
        if hasattr(exc, "format_message") and hasattr(exc, "exit_code"):
            _error_line(f"error: {_one_line(exc.format_message())}")
            return int(exc.exit_code) if exc.exit_code else 2
        if os.environ.get("UAVLOC_DEBUG"):
            raise
        if isinstance(exc, OSError):  # the machine, not the input: a file the code did not expect to fail
            where = f" {exc.filename!r}:" if getattr(exc, "filename", None) else ""
            _error_line(f"error:{where} {os_reason(exc)}")
            return 1
        if isinstance(exc, sqlite3.Error):
            _error_line(f"error: database: {_one_line(exc)}")
            return 1
        _error_line(
            f"internal error: {type(exc).__name__}: {_one_line(exc)} (a bug in uavloc: please report it with "
            "the command that caused it; UAVLOC_DEBUG=1 shows the traceback)"
        )
        return 1
    if rv == 130:  # typer caught a Ctrl-C outside a command (while parsing) and said nothing
        _error_line("error: interrupted")
        return 130
    return rv if isinstance(rv, int) else 0


def _error_line(text: str) -> None:
    from contextlib import suppress

    with suppress(OSError, ValueError):  # stderr closed: the exit status still tells
        print(text, file=sys.stderr, flush=True)


def entry_point() -> None:  # pragma: no cover - exercised through the console script
    """Console-script entry: exit with :func:`main`'s status."""
    status = main()
    # The command is over: a Ctrl-C now (during the interpreter's shutdown) must not turn its
    # status into a death by SIGINT with no message.
    with contextlib.suppress(ValueError):  # not the main thread
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    if status == 130:
        # After a Ctrl-C that passed through some code on its way to main(), CPython may end the
        # process by SIGINT itself (status -2, not 130) although main() handled it. Run the exit
        # handlers, then leave with the status main() chose.
        import atexit

        with contextlib.suppress(Exception):
            atexit._run_exitfuncs()
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(status)
    sys.exit(status)
