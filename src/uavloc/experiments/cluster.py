"""Running sweep episodes on a dask.distributed cluster (``uavloc sweep --scheduler``).

Before a sweep touches its database, :func:`probe_scheduler` asks the address who it is, all
within :data:`CONNECT_TIMEOUT_S`: a refused port, a listener that never answers, an HTTP
server or a dask worker instead of a scheduler each fail in one line. (dask's own connect
timeout covers only the TCP connection; its handshake then waits for ever.) Tasks are submitted
a few per worker thread at a time, so a long sweep is never held in the scheduler's memory.
"""

from __future__ import annotations

import asyncio
import socket
import threading
from collections.abc import Callable, Iterator
from typing import Any

from uavloc.errors import ConfigError, exception_line

#: Seconds within which the scheduler must accept the connection and say it is a scheduler.
CONNECT_TIMEOUT_S = 10.0


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:  # pragma: no cover - dask is a dev/optional dependency
        raise ConfigError("--scheduler needs dask.distributed: pip install 'uavloc[distributed]'") from None
    return distributed


def _tcp_reachable(address: str, timeout_s: float) -> None:
    """Fail fast on a refused or unreachable TCP address (dask would retry until its timeout)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    try:
        scheme, location = parse_address(address)
        if scheme != "tcp":
            return
        host, port = parse_host_port(location)
    except (ValueError, TypeError) as exc:
        raise ConfigError(
            f"--scheduler {address!r} is not an address such as tcp://HOST:8786 ({exc})"
        ) from None
    try:
        socket.create_connection((host, port), timeout=timeout_s).close()
    except OSError as exc:
        reason = exc.strerror or str(exc) or type(exc).__name__
        raise ConfigError(f"cannot reach the dask scheduler at {address}: {reason}") from None


def probe_scheduler(address: str, timeout_s: float | None = None) -> None:
    """Raise a one-line :class:`ConfigError` unless a dask scheduler answers at ``address`` in time.

    ``timeout_s`` defaults to :data:`CONNECT_TIMEOUT_S` (read at each call).
    """
    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
    _import_distributed()
    if not address.strip():
        raise ConfigError("--scheduler needs an address such as tcp://HOST:PORT")
    _tcp_reachable(address, timeout_s)
    from distributed.core import rpc

    outcome: dict[str, Any] = {}

    async def ask() -> Any:
        async with rpc(address, timeout=timeout_s) as remote:
            return await remote.identity()

    def run() -> None:
        try:
            outcome["identity"] = asyncio.run(asyncio.wait_for(ask(), timeout_s))
        except BaseException as exc:  # reported below, in the calling thread
            outcome["error"] = exc

    # A thread of its own: asyncio.run needs a thread without an event loop (the caller may
    # have one), and the join bounds the wait whatever the event loop does.
    thread = threading.Thread(target=run, name="uavloc-scheduler-probe", daemon=True)
    thread.start()
    thread.join(timeout_s + 5.0)
    error = outcome.get("error")
    if thread.is_alive() or isinstance(error, TimeoutError):
        raise ConfigError(
            f"no dask scheduler answered at {address} within {timeout_s:g} s "
            "(whatever listens there does not speak dask's protocol)"
        )
    if isinstance(error, ValueError):
        raise ConfigError(f"--scheduler {address!r}: {str(error).splitlines()[0]}") from None
    if isinstance(error, OSError):
        raise ConfigError(f"cannot reach the dask scheduler at {address}: {str(error).splitlines()[0]}")
    if error is not None:
        raise ConfigError(f"{address} did not answer as a dask scheduler ({type(error).__name__})")
    identity = outcome.get("identity")
    kind = identity.get("type") if isinstance(identity, dict) else None
    if kind != "Scheduler":
        raise ConfigError(
            f"{address} answered as a dask {kind or 'peer'}, not a scheduler; give the scheduler's address"
        )


def connect(address: str, timeout_s: float | None = None) -> Any:
    """A dask ``Client`` of the scheduler at ``address``, or a one-line :class:`ConfigError`."""
    timeout_s = CONNECT_TIMEOUT_S if timeout_s is None else timeout_s
    distributed = _import_distributed()
    probe_scheduler(address, timeout_s)
    try:
        return distributed.Client(address, timeout=f"{timeout_s}s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"cannot reach the dask scheduler at {address}: {exc}".splitlines()[0]) from None


def threads(client: Any) -> int:
    """Worker threads of the cluster (at least 1)."""
    try:
        return max(sum(client.nthreads().values()), 1)
    except Exception:  # a cluster without workers yet: it may gain some
        return 1


def map_on_cluster(
    fn: Callable[[Any], Any],
    tasks: Iterator[Any],
    client: Any,
    key_of: Callable[[Any], Any],
    failure: Callable[[Any, str], Any],
    in_flight: int,
) -> Iterator[Any]:
    """Yield ``fn(task)`` as the cluster finishes them, with at most ``in_flight`` tasks submitted.

    A task whose future fails (a worker died, the connection dropped) yields
    ``failure(key_of(task), message)`` instead of raising, so the sweep goes on. The client is
    closed at the end.
    """
    from distributed import as_completed

    pending: dict[Any, tuple[Any, Any]] = {}
    finished = as_completed()

    def submit() -> bool:
        try:
            task = next(tasks)
        except StopIteration:
            return False
        future = client.submit(fn, task, pure=False)
        pending[future.key] = (future, key_of(task))
        finished.add(future)
        return True

    try:
        for _ in range(max(in_flight, 1)):
            if not submit():
                break
        for future in finished:
            _, key = pending.pop(future.key)
            try:
                result = future.result()
            except Exception as exc:
                result = failure(key, exception_line(exc, limit=1000))
            future.release()
            yield result
            submit()
    finally:
        if pending:
            client.cancel([f for f, _ in pending.values()])
        client.close()
