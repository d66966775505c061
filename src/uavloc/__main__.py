"""``python -m uavloc``: the same command line as the ``uavloc`` console script."""

from uavloc.interfaces.cli import entry_point

entry_point()
