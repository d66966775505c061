"""The command line of the field path: ``uavloc plan`` and ``uavloc export``.

Registered on the main typer app by :func:`register`, so that the field commands live apart from
the simulation commands of :mod:`uavloc.interfaces.cli`.
"""

from __future__ import annotations

import typer


def register(app: typer.Typer) -> None:
    """Add the field commands to ``app``."""
