"""Worker processes for sweeps and multi-seed reproductions.

A spawned ``multiprocessing`` pool whose workers ignore SIGINT and use one BLAS thread. Ctrl-C
therefore reaches only the parent, which stops taking results and terminates the workers at
once. ``concurrent.futures`` would first finish the tasks already queued to its workers.

The workers are started with SIGINT ignored from their first instruction (an ignored signal
stays ignored across ``exec``, and Python then installs no handler of its own), so a Ctrl-C
while they are still importing prints no traceback from them. Tasks are handed out lazily,
at most a few per worker at a time, so a stream of a million tasks is never held in memory,
and no more workers start than there are tasks or cores.
"""

from __future__ import annotations

import os
import queue
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from multiprocessing import get_context
from typing import TypeVar

from uavloc.runtime import single_threaded_blas

T = TypeVar("T")
R = TypeVar("R")


def available_cores() -> int:
    """The number of cores this process may run on."""
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def worker_count(requested: int, tasks: int | None = None) -> int:
    """Workers worth starting: ``requested`` (0: all cores), at most the cores and the tasks."""
    n = min(requested or available_cores(), available_cores())
    if tasks is not None:
        n = min(n, tasks)
    return max(n, 1)


def _init_worker() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    single_threaded_blas()


class _Raised:
    def __init__(self, exc: BaseException) -> None:
        self.exc = exc


def _start_pool(workers: int):  # multiprocessing's Pool class is private
    """A spawned pool whose workers start with SIGINT ignored."""
    in_main = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if in_main else None
    try:
        return get_context("spawn").Pool(processes=workers, initializer=_init_worker)
    finally:
        if in_main:
            signal.signal(signal.SIGINT, previous)


def imap_unordered(
    fn: Callable[[T], R], items: Iterable[T], workers: int, in_flight: int | None = None
) -> Iterator[R]:
    """Yield ``fn(item)`` for every item as workers finish them (in this process if ``workers <= 1``).

    ``items`` is consumed lazily, at most ``in_flight`` (default: twice the workers) ahead of the
    results, in the calling thread. ``fn`` must be importable by name (a module-level function)
    for spawned workers. An exception raised by ``fn`` is raised here.
    """
    if workers <= 1:
        single_threaded_blas()
        for item in items:
            yield fn(item)
        return
    limit = max(in_flight or 2 * workers, 1)
    done: queue.SimpleQueue = queue.SimpleQueue()
    pool = _start_pool(workers)
    try:
        source = iter(items)
        pending, exhausted = 0, False
        while True:
            while not exhausted and pending < limit:
                try:
                    item = next(source)
                except StopIteration:
                    exhausted = True
                    break
                pool.apply_async(
                    fn, (item,), callback=done.put, error_callback=lambda e: done.put(_Raised(e))
                )
                pending += 1
            if pending == 0:
                break
            while True:
                try:  # a timeout keeps the wait interruptible by Ctrl-C
                    result = done.get(timeout=0.25)
                    break
                except queue.Empty:
                    continue
            pending -= 1
            if isinstance(result, _Raised):
                raise result.exc
            yield result
        pool.close()
    finally:
        pool.terminate()
        pool.join()
