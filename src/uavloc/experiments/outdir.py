"""Write a command's output directory all at once.

Files are written into a hidden temporary directory next to the target and moved into place only
when the command succeeds. A failure or Ctrl-C leaves the previous outputs as they were, and a
success never leaves a stale file of an earlier run (one of ``managed`` that this run did not
write) beside the new ones.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

from uavloc.errors import InputError


@contextmanager
def output_dir(path: Path, managed: Iterable[str]) -> Iterator[Path]:
    """Yield a scratch directory whose files replace ``path``'s on success.

    Parameters
    ----------
    path : Path
        The output directory (created if needed; an existing file there is an error).
    managed : iterable of str
        File names this command owns in ``path``: those it does not write this time are removed.
    """
    if path.exists() and not path.is_dir():
        raise InputError(f"output directory {str(path)!r} exists and is not a directory")
    parent = path.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        scratch = Path(tempfile.mkdtemp(prefix=f".{path.name or 'out'}.", dir=parent))
    except OSError as exc:
        raise InputError(f"cannot write the output directory {str(path)!r}: {exc.strerror or exc}") from None
    try:
        yield scratch
        try:
            path.mkdir(exist_ok=True)
            written = {f.name for f in scratch.iterdir()}
            for name in managed:
                if name not in written and (path / name).is_file():
                    (path / name).unlink()
            for f in scratch.iterdir():
                os.replace(f, path / f.name)
        except OSError as exc:
            raise InputError(
                f"cannot write the output directory {str(path)!r}: {exc.strerror or exc}"
            ) from None
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
