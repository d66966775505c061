"""The mission stage: one planning session, its log, and the simulated mission that drives it.

* :mod:`.settings`: :class:`MissionSettings`, how each region is analysed (``[mission]``);
* :mod:`.intake`: what a measurement must pass to enter a session;
* :mod:`.records`: what a session returns and keeps (measurements, proposals, estimates);
* :mod:`.online`: :class:`OnlinePlanner`, one session: measurements in, the next waypoint out;
* :mod:`.log`: the format of a session's log, which replays into the same session;
* :mod:`.mission`: :func:`fly`, the simulated mission (a simulated radar measuring for a session).

The names below are looked up on first use: importing :mod:`.settings` alone (as
``uavloc chebyshev`` does, for a request's robust choices) must not load the planners and,
through them, their solvers.
"""

from __future__ import annotations

from importlib import import_module

_LAZY = {
    "FIELD_SETTINGS": "uavloc.session.settings",
    "MAX_MEASUREMENTS": "uavloc.session.online",
    "Measurement": "uavloc.session.records",
    "MeasurementResult": "uavloc.session.records",
    "MissionResult": "uavloc.session.mission",
    "MissionSettings": "uavloc.session.settings",
    "OnlinePlanner": "uavloc.session.online",
    "Proposal": "uavloc.session.records",
    "SessionEstimate": "uavloc.session.records",
    "WaypointRecord": "uavloc.session.mission",
    "fly": "uavloc.session.mission",
    "parse_log": "uavloc.session.log",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> object:
    if name not in _LAZY:
        raise AttributeError(f"module 'uavloc.session' has no attribute {name!r}")
    value = getattr(import_module(_LAZY[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_LAZY})
