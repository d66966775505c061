"""uavloc: robust trajectory planning for UAV-aided radar localization of a ground target.

The pipeline, one subpackage or module per role, data flowing one way:
scenario -> sensing -> region -> planners -> mission -> experiments -> report.

The names below, ``__version__`` too, are looked up on first use, so that ``import uavloc`` (and
so the command line's start, before it can handle Ctrl-C) takes milliseconds: it loads neither
numpy, scipy and cvxpy nor the package metadata (40 ms).
"""

from __future__ import annotations

from importlib import import_module

_LAZY = {"ConfidenceRegion": "uavloc.region", "Scenario": "uavloc.scenario"}

__all__ = ["ConfidenceRegion", "Scenario", "__version__"]


def __getattr__(name: str) -> object:
    if name == "__version__":
        from importlib.metadata import PackageNotFoundError, version

        try:
            value: object = version("uavloc")
        except PackageNotFoundError:  # pragma: no cover - a source tree without install
            value = "0.0.0"
    elif name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
    else:
        raise AttributeError(f"module 'uavloc' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
