"""Write a command's output directory all at once, keeping every output that could be produced.

Files are written into a hidden temporary directory next to the target and moved into place
when the command ends. Ctrl-C (or a failure before any output) leaves the previous outputs as
they were. Each output is made by :meth:`Outputs.make`: if one fails (a bug, a figure that
cannot be drawn), the others are still written, and the command then raises one
:class:`~uavloc.errors.IncompleteOutputError` naming what could not be produced. The outputs
of ``managed`` that this run did not write are removed, so no stale file of an earlier run
stands beside the new ones as if it were theirs.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TypeVar

from uavloc.errors import IncompleteOutputError, InputError, StorageError, exception_line, os_reason

T = TypeVar("T")


def reason(exc: BaseException) -> str:
    """One line saying why ``exc`` happened: the OS's words for OS errors, else type and message."""
    return os_reason(exc) if isinstance(exc, OSError) and exc.strerror else exception_line(exc)


class Outputs:
    """The scratch directory of one run, and what could not be produced in it."""

    def __init__(self, directory: Path) -> None:
        self.dir = directory
        self.failed: dict[str, str] = {}

    def make(self, names: Iterable[str], write: Callable[[Path], T], label: str | None = None) -> T | None:
        """Run ``write(dir)``, which writes the files ``names``; on failure drop them and go on.

        Returns what ``write`` returns, or None if it failed: the failure is recorded under
        ``label`` (default: the file names). Ctrl-C is not caught.
        """
        names = tuple(names)
        try:
            return write(self.dir)
        except Exception as exc:
            for name in names:
                (self.dir / name).unlink(missing_ok=True)
            self.failed[label or ", ".join(names)] = reason(exc)
            return None


@contextmanager
def output_dir(path: Path, managed: Iterable[str]) -> Iterator[Outputs]:
    """Yield an :class:`Outputs` whose files replace ``path``'s when the block ends.

    Parameters
    ----------
    path : Path
        The output directory (created if needed; an existing file there is an error).
    managed : iterable of str
        File names this command owns in ``path``: those it does not write this time are removed.

    Raises
    ------
    StorageError
        If no output could be written (``path`` is then unchanged), or moving them failed.
    IncompleteOutputError
        After moving the outputs that were produced, if some could not be.
    """
    if path.exists() and not path.is_dir():
        raise InputError(f"output directory {str(path)!r} exists and is not a directory")
    parent = path.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=f".{path.name or 'out'}.", dir=parent))
    except OSError as exc:
        raise StorageError(
            f"cannot write the output directory {str(path)!r}: {reason(exc)}; nothing was written"
        ) from None
    try:
        outputs = Outputs(scratch)
        yield outputs
        written = sorted(f.name for f in scratch.iterdir())
        if not written:
            first = next(iter(outputs.failed.values()), "nothing was produced")
            raise StorageError(
                f"could not write any output to {str(path)!r} ({first}); what it held is unchanged"
            )
        moved: list[str] = []
        try:
            path.mkdir(exist_ok=True)
            for name in written:
                os.replace(scratch / name, path / name)
                moved.append(name)
            for name in managed:  # only once every new file is in: a failure above loses no old one
                if name not in written and (path / name).is_file():
                    (path / name).unlink()
        except OSError as exc:
            kept = (
                f"{len(moved)} of the {len(written)} new file(s) were moved in"
                if moved
                else "it is unchanged"
            )
            raise StorageError(
                f"cannot write the output directory {str(path)!r}: {reason(exc)}; {kept}"
            ) from None
        if outputs.failed:
            raise IncompleteOutputError(path, written, outputs.failed)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
