"""uavloc: robust trajectory planning for UAV-aided radar localization of a ground target.

The pipeline, one subpackage or module per role, data flowing one way:
scenario -> sensing -> region -> planners -> mission -> experiments -> report.
"""

from importlib.metadata import PackageNotFoundError, version

from uavloc.region import ConfidenceRegion
from uavloc.scenario import Scenario

try:
    __version__ = version("uavloc")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0"

__all__ = ["ConfidenceRegion", "Scenario", "__version__"]
