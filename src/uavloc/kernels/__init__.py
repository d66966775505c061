"""Compiled kernels of the region's geometry and the likelihood, and the switch that selects them.

The hot paths of uavloc (the relaxed circle's active-set QP, the boundary-arc sweep and its O(K)
update, the exact Chebyshev circle, the batched prediction of the ``exact`` planner, and the
ML estimate's likelihood) each have two implementations of the same mathematics:

* ``"compiled"`` (the default): loops compiled by numba (``uavloc.kernels._jit``), cached on
  disk after the first compilation;
* ``"numpy"``: the readable numpy and plain-Python code in :mod:`uavloc.region` and
  :mod:`uavloc.estimation`, the reference the compiled one is tested against.

The two agree to rounding, not to the bit, and rounding can tip the ``exact`` planner between
near-equal candidates: a mission's numbers are reproducible bit for bit on the path they were
computed on. Every committed result was computed on the compiled path.

The choice is process-wide: the environment variable ``UAVLOC_GEOMETRY`` (``compiled`` or
``numpy``, read once, inherited by worker processes), :func:`set_geometry`, or the context
manager :func:`using_geometry`; the public functions that have a compiled twin also take a
``geometry=`` argument that overrides it for one call. It is independent of the solver path
(``--solver-path``), which chooses between dedicated solvers and cvxpy formulations.

The kernel modules import numba; they are imported only when a compiled path is first used, so
the ``numpy`` path and commands without geometry never load numba. If numba cannot be imported
(a platform without its wheels), the compiled path falls back to numpy with one warning.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from collections.abc import Iterator
from typing import Literal

from uavloc.errors import ConfigError

GeometryPath = Literal["compiled", "numpy"]
GEOMETRY_PATHS: tuple[str, ...] = ("compiled", "numpy")

#: The environment variable that selects the geometry path of a process (and its workers).
ENV_VAR = "UAVLOC_GEOMETRY"

_chosen: str | None = None  # the process-wide choice, once read
_unavailable: bool | None = None  # True if numba could not be imported (then numpy answers)


def check_geometry(value: object) -> str:
    """Return ``value`` if it names a geometry path, else raise a one-line :class:`ConfigError`."""
    if value not in GEOMETRY_PATHS:
        raise ConfigError(f"geometry path {value!r} must be one of {', '.join(GEOMETRY_PATHS)}")
    return str(value)


def geometry() -> str:
    """The process-wide geometry path: ``"compiled"`` or ``"numpy"``."""
    global _chosen
    if _chosen is None:
        _chosen = check_geometry(os.environ.get(ENV_VAR, "compiled").strip().lower() or "compiled")
    return _chosen


def set_geometry(path: GeometryPath) -> None:
    """Choose the process-wide geometry path (as ``UAVLOC_GEOMETRY`` does at start-up)."""
    global _chosen
    _chosen = check_geometry(path)


@contextlib.contextmanager
def using_geometry(path: GeometryPath) -> Iterator[None]:
    """Run a block with another process-wide geometry path, restoring the previous one after."""
    before = geometry()
    set_geometry(path)
    try:
        yield
    finally:
        set_geometry(before)  # type: ignore[arg-type]


def compiled(path: str | None = None) -> bool:
    """True if a call with ``geometry=path`` (None: the process-wide path) runs the compiled kernels.

    The first compiled request imports numba; if that fails, the compiled path is marked
    unavailable (one warning) and every later request runs numpy.
    """
    chosen = geometry() if path is None else check_geometry(path)
    if chosen != "compiled":
        return False
    global _unavailable
    if _unavailable is None:
        try:
            import numba  # noqa: F401
        except ImportError as exc:  # pragma: no cover - numba is a dependency
            warnings.warn(
                f"numba is unavailable ({exc}); uavloc's geometry runs its numpy path", stacklevel=2
            )
            _unavailable = True
        else:
            _unavailable = False
    return not _unavailable


__all__ = [
    "ENV_VAR",
    "GEOMETRY_PATHS",
    "GeometryPath",
    "check_geometry",
    "compiled",
    "geometry",
    "set_geometry",
    "using_geometry",
]
