"""Worker processes for sweeps and multi-seed reproductions.

A spawned ``multiprocessing`` pool whose workers ignore SIGINT and use one BLAS thread. Ctrl-C
therefore reaches only the parent, which stops taking results and terminates the workers at
once. ``concurrent.futures`` would first finish the tasks already queued to its workers.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterable, Iterator
from multiprocessing import get_context
from typing import TypeVar

from uavloc.runtime import single_threaded_blas

T = TypeVar("T")
R = TypeVar("R")


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    single_threaded_blas()


def imap_unordered(fn: Callable[[T], R], items: Iterable[T], workers: int) -> Iterator[R]:
    """Yield ``fn(item)`` for every item as workers finish them (in this process if ``workers <= 1``).

    ``fn`` must be importable by name (a module-level function) for spawned workers.
    """
    if workers <= 1:
        single_threaded_blas()
        for item in items:
            yield fn(item)
        return
    pool = get_context("spawn").Pool(processes=workers, initializer=_init_worker)
    try:
        yield from pool.imap_unordered(fn, items, chunksize=1)
        pool.close()
    finally:
        pool.terminate()
        pool.join()
