"""Test support for uavloc and for the packages that extend it (as ``numpy.testing``).

* :func:`check_planner`: the conformance check every planner passes, built-in or plugin;
* :mod:`.synthetic`: confidence regions of the paper's model from random flights.
"""

from uavloc.testing.conformance import check_planner
from uavloc.testing.synthetic import measure_region, random_flight, random_region

__all__ = ["check_planner", "measure_region", "random_flight", "random_region"]
