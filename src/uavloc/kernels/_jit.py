"""numba's ``njit`` as the kernels use it: lazily compiled, cached on disk, never stale.

Each kernel compiles on its first call in a process, for the argument types of that call, and
numba saves the machine code; later processes load it instead (milliseconds instead of seconds).
Two things of numba's own cache are not good enough here, so the cache location is chosen here:

* numba checks only the source file of the function it caches, not the files of the functions
  it calls, so a kernel that calls one of another file would keep stale code after an upgrade.
  Here every kernel's cache is stamped with a hash of all the kernel sources and numba's
  version, and kept in a directory named by that stamp;
* numba raises at decoration time when no cache directory is writable (a read-only install and
  home directory). Here the first writable one of ``UAVLOC_KERNEL_CACHE`` (an empty value turns
  the cache off), the package's ``__pycache__``, ``$XDG_CACHE_HOME/uavloc/kernels`` (or
  ``~/.cache/...``) and the system's temporary directory is used; with none, the kernels still
  work, compiled afresh in each process.

And one cost of numba's is avoided: before it loads a cached kernel, numba "refreshes" its
compiler (imports and registers every typing and lowering rule it has, scipy.linalg among them),
a large share of a fresh process's start-up, although code loaded from the cache is never typed
nor lowered again (``tests/test_startup.py`` checks that it stays out). Here a
kernel's cache only starts numba's runtime (the memory allocator the loaded code links against)
before it loads; a cache miss compiles as numba always does, and the compiler refreshes itself
then. The loaded machine code is the same either way, so results do not depend on it.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba

_HERE = Path(__file__).resolve().parent


def _stamp() -> str:
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(_HERE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:20]


#: Hash of every kernel source and numba's version: the cache of one set of sources.
STAMP = _stamp()


def cache_candidates() -> list[Path]:
    """The directories tried for the cache, in order (see the module docstring)."""
    chosen = os.environ.get("UAVLOC_KERNEL_CACHE")
    if chosen is not None:
        return [Path(chosen).expanduser()] if chosen.strip() else []
    home_cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    user = getattr(os, "getuid", lambda: "user")()
    return [
        _HERE / "__pycache__",
        Path(home_cache) / "uavloc" / "kernels",
        Path(tempfile.gettempdir()) / f"uavloc-kernels-{user}",
    ]


def _writable(directory: Path) -> bool:
    try:
        directory.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=directory).close()
    except OSError:
        return False
    return True


def find_cache_dir() -> Path | None:
    """The cache directory of this set of kernel sources, or None if no candidate is writable."""
    for base in cache_candidates():
        if _writable(base / STAMP):
            return base / STAMP
    return None


CACHE_DIR = find_cache_dir()


def _register_locator() -> bool:
    """Put the kernels' cache in :data:`CACHE_DIR`; False if numba's cache internals differ."""
    try:
        from numba.core import caching

        base, impl = caching._CacheLocator, caching.CacheImpl
        impl._locator_classes  # noqa: B018 - present in the numba versions this supports
    except (ImportError, AttributeError):  # pragma: no cover - another numba layout
        return False

    class KernelLocator(base):  # type: ignore[misc, valid-type]
        """numba cache locator of uavloc's kernels: :data:`CACHE_DIR`, stamped by :data:`STAMP`."""

        def __init__(self, py_func: Any) -> None:
            self._lineno = py_func.__code__.co_firstlineno

        def ensure_cache_path(self) -> None:
            """Checked once, when :data:`CACHE_DIR` was chosen."""

        def get_cache_path(self) -> str:
            return str(CACHE_DIR)

        def get_source_stamp(self) -> str:
            return STAMP

        def get_disambiguator(self) -> str:
            return str(self._lineno)

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> KernelLocator | None:
            if CACHE_DIR is None or Path(py_file).resolve().parent != _HERE:
                return None  # not a kernel of this package: numba's own locators decide
            return cls(py_func)

    if not any(c.__name__ == "KernelLocator" for c in impl._locator_classes):
        impl._locator_classes.insert(0, KernelLocator)
    return True


_CACHED = CACHE_DIR is not None and _register_locator()


def _light_cache_class() -> type | None:
    """The per-function cache of numba, loading without its compiler's refresh (None: other internals)."""
    try:
        from numba.core.caching import FunctionCache
        from numba.core.runtime import rtsys

        FunctionCache._load_overload  # noqa: B018 - present in the numba versions this supports
        FunctionCache._guard_against_spurious_io_errors  # noqa: B018
    except (ImportError, AttributeError):  # pragma: no cover - another numba layout
        return None

    class KernelCache(FunctionCache):  # type: ignore[misc, valid-type]
        """Loads a cached kernel after starting numba's runtime only (see the module docstring)."""

        def load_overload(self, sig: Any, target_context: Any) -> Any:
            # The runtime's symbols (NRT_*) are what the loaded code links against; the helper
            # and math symbols are installed when the target context is created. numba's own
            # refresh is still what the compiler does on a cache miss.
            rtsys.initialize(target_context)
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)

    return KernelCache


_KERNEL_CACHE = _light_cache_class() if _CACHED else None


def njit(fn: Callable[..., Any]) -> Any:
    """Compile ``fn`` lazily with numba (cached when a cache directory is writable).

    ``error_model="numpy"``: a float division by zero gives inf or NaN, as in the numpy reference,
    instead of raising. No ``fastmath``: the kernels round as the reference does, operation by
    operation.
    """
    dispatcher = numba.njit(cache=_CACHED, error_model="numpy")(fn)
    if _KERNEL_CACHE is not None and isinstance(getattr(dispatcher, "_cache", None), _KERNEL_CACHE.__base__):
        dispatcher._cache = _KERNEL_CACHE(dispatcher.py_func)
    return dispatcher
