"""What the commands share: ending with a status, writing results, checking common flags."""

from __future__ import annotations

import io
import os
import sys
from collections.abc import Callable, Sequence
from importlib import import_module
from pathlib import Path
from typing import IO, TYPE_CHECKING

from typer.core import TyperCommand

from uavloc.errors import InputError, StorageError, os_reason

if TYPE_CHECKING:
    import click


class CommandExit(BaseException):
    """End a command with this exit status after it printed its own message.

    Not typer's Exit: typer also turns a Ctrl-C it catches into an exit status 130 and says
    nothing, and :func:`~uavloc.interfaces.cli.entry.main` must tell that one apart to print it.
    """

    def __init__(self, status: int) -> None:
        super().__init__(status)
        self.status = status


def emit(text: str) -> None:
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
        raise StorageError(f"cannot write the answers to stdout: {os_reason(exc)}") from None


def stdin_bytes() -> IO[bytes]:
    """The bytes of stdin (a text stream without a buffer, as tests substitute, is encoded as UTF-8)."""
    buffer = getattr(sys.stdin, "buffer", None)
    if buffer is not None:
        return buffer
    return io.BytesIO(sys.stdin.read().encode("utf-8", "surrogateescape"))


def out_dir(text: str) -> Path:
    """An output directory from the command line: not empty, not an existing file."""
    if not text.strip():
        raise InputError("--out must name a directory")
    if "\0" in text:
        raise InputError(f"--out {text!r} contains a NUL byte")
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise InputError(f"--out {text!r} exists and is not a directory")
    return path


def refuse_overwrite(flag: str, path: Path, force: bool, outputs: Sequence[str] | None = None) -> None:
    """Refuse to replace a user's earlier output without ``--force``: the one rule of every command.

    Parameters
    ----------
    flag : str
        The flag that named ``path`` (``--out``), for the message.
    path : Path
        A file the command writes, or (with ``outputs``) the directory it writes them into.
    force : bool
        The user's ``--force``: replace what is there.
    outputs : sequence of str, optional
        The file names the command writes into the directory ``path``; any of them already there
        is an earlier run's output.

    Raises
    ------
    InputError
        If something there would be overwritten or removed and ``force`` is false (exit status 2).
    """
    if force:
        return
    if outputs is None:
        if os.path.lexists(path) and not path.is_dir():  # a dangling link too
            raise InputError(f"{flag} {str(path)!r} exists; add --force to overwrite it")
        return
    earlier = [name for name in outputs if os.path.lexists(path / name)]
    if earlier:
        shown = ", ".join(earlier[:3]) + (f" and {len(earlier) - 3} more" if len(earlier) > 3 else "")
        raise InputError(
            f"{flag} {str(path)!r} holds the outputs of an earlier run ({shown}); add --force to "
            f"replace them, or give another {flag}"
        )


def wrote(text: str) -> None:
    """Say on stderr what a command wrote where (stdout carries only results)."""
    print(f"wrote {text}", file=sys.stderr, flush=True)


def note_first_compilation() -> None:
    """Say on stderr when this run compiles the geometry kernels first (a new install or upgrade).

    Compiling them takes a while, once per set of kernel sources (BENCHMARKS.md, "Commands", row
    ``reproduce-cold``); without a word, a progress bar's first step (and its estimate of the
    time left) would look stuck.
    """
    from uavloc.kernels import compiled

    if not compiled():
        return
    from uavloc.kernels import _jit

    if _jit.CACHE_DIR is None or any(_jit.CACHE_DIR.glob("*.nbi")):
        return  # no cache (then every process compiles, and says nothing) or one already filled
    print(
        "note: compiling uavloc's geometry kernels first, once for this installation (tens of "
        "seconds; later runs load them; `python -m uavloc.region.warm` compiles them ahead of time)",
        file=sys.stderr,
        flush=True,
    )


def check_seed(flag: str, seed: int) -> None:
    """Refuse a seed outside ``[0, 2^63)`` (what SQLite and numpy's seeds hold)."""
    if not 0 <= seed < 2**63:
        raise InputError(f"{flag} must be in [0, 2^63), got {seed}")


def _planner_names() -> tuple[str, ...]:
    from uavloc.planners.registry import planner_names

    return planner_names()


def _names_in(module: str, name: str) -> Callable[[], Sequence[str]]:
    return lambda: getattr(import_module(module), name)


#: What a flag's help or metavar may name in braces: each a fixed set of values, looked up only
#: when ``--help`` shows it (the planners' registry imports every planner and plugin).
HELP_LISTS: dict[str, Callable[[], Sequence[str]]] = {
    "planners": _planner_names,
    "solver_paths": _names_in("uavloc.validation", "SOLVER_PATHS"),
    "methods": _names_in("uavloc.interfaces.formats.chebyshev_io", "METHODS"),
    "formats": _names_in("uavloc.interfaces.formats.export", "FORMATS"),
}


class Command(TyperCommand):
    """A command whose flags' help lists their values: ``{planners}``, ``[{formats}]``, ...

    In a help text ``{NAME}`` becomes the values of :data:`HELP_LISTS` joined by commas; in a
    metavar ``[{NAME}]`` becomes ``[a|b|c]``, as click shows a choice. The values are looked up
    only when the help is shown, and the command checks a given value itself, with its own
    one-line error (exit status 2).
    """

    def format_help(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """Fill in the lists of values, then format the help as usual."""
        for param in self.params:
            for attr, sep in (("help", ", "), ("metavar", "|")):
                text = getattr(param, attr, None)
                if not text or "{" not in text:
                    continue
                for key, load in HELP_LISTS.items():
                    if "{" + key + "}" in text:
                        text = text.replace("{" + key + "}", sep.join(load()))
                setattr(param, attr, text)
        super().format_help(ctx, formatter)


def fmt_m(x: float | None) -> str:
    """A length in metres for the console, right-aligned (``n/a`` if there is none)."""
    return "     n/a" if x is None else f"{x:8.3f}"
