"""uavloc: robust trajectory planning for UAV-aided radar localization of a ground target.

The pipeline, one subpackage or module per role, data flowing one way:
scenario -> sensing -> region -> planners -> mission -> experiments -> report.

The names below are imported on first use, so that ``import uavloc`` (and so the command line's
start, where Ctrl-C must already be handled) does not first load numpy, scipy and cvxpy.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version
from typing import Any

try:
    __version__ = version("uavloc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0"

_LAZY = {"ConfidenceRegion": "uavloc.region", "Scenario": "uavloc.scenario"}

__all__ = ["ConfidenceRegion", "Scenario", "__version__"]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'uavloc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
