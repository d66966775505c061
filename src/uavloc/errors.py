"""Typed exceptions with one-line messages a user can act on.

Every error that bad input can cause is a subclass of :class:`UavlocError`, so the command line
can turn it into one line on stderr and exit status 2, while programming errors still show a
traceback.
"""

from __future__ import annotations


class UavlocError(Exception):
    """Base class of all errors caused by input the user can fix."""


class ScenarioError(UavlocError, ValueError):
    """A scenario parameter is outside its allowed range or malformed."""


class InputError(UavlocError, ValueError):
    """A region, measurement or request given to uavloc is malformed."""


class ConfigError(UavlocError, ValueError):
    """A study, sweep or planner configuration is malformed."""
