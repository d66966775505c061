"""Type checks for settings read from files: each value must fit its dataclass field.

TOML has integers, floats, booleans and strings; a setting's dataclass field says which it needs.
A mismatch (``max_iter = 2.5``, ``score_ml = "no"``) is a one-line :class:`ConfigError` naming
the table and key, instead of a failure deep inside a solver.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from uavloc.errors import ConfigError, UavlocError

#: How every per-waypoint computation is solved: ``"fast"`` (dedicated exact solvers, the default)
#: or ``"reference"`` (the straightforward cvxpy formulation of each step, as the paper states it).
#: The two make the same decisions; the tests check it step by step.
SolverPath = Literal["fast", "reference"]
SOLVER_PATHS: tuple[str, ...] = ("fast", "reference")


def check_solver_path(value: object) -> str:
    """Return ``value`` if it names a solver path, else raise a one-line :class:`ConfigError`."""
    if value not in SOLVER_PATHS:
        raise ConfigError(f"solver path {value!r} must be one of {', '.join(SOLVER_PATHS)}")
    return str(value)


def _fits(value: Any, hint: Any) -> str:
    """Return why ``value`` does not fit ``hint`` ('' if it does)."""
    origin = typing.get_origin(hint)
    if origin is Literal:
        allowed = typing.get_args(hint)
        return (
            ""
            if value in allowed and type(value) is type(allowed[0])
            else f"must be one of {', '.join(repr(a) for a in allowed)}"
        )
    if hint is bool:
        return "" if isinstance(value, bool) else "must be true or false"
    if hint is int:
        return "" if isinstance(value, int) and not isinstance(value, bool) else "must be an integer"
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return "must be a number"
        return "" if math.isfinite(value) else "must be finite"
    if hint is str:
        return "" if isinstance(value, str) else "must be a string"
    return ""  # other field types are checked by the class itself


def check_fields(cls: type, values: Mapping[str, Any], where: str) -> None:
    """Raise :class:`ConfigError` unless every key is a field of ``cls`` and every value fits it."""
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where} must be a table of settings, got {type(values).__name__}")
    hints = typing.get_type_hints(cls)
    fields = [f.name for f in dataclasses.fields(cls)]
    for key, value in values.items():
        if key not in fields:
            raise ConfigError(f"{where}: unknown setting {key!r}; valid: {', '.join(sorted(fields))}")
        why = _fits(value, hints[key])
        if why:
            raise ConfigError(f"{where}: {key} = {value!r} {why}")


def read_text(path: str | Path, what: str = "file", error: type[UavlocError] = ConfigError) -> str:
    """Read a UTF-8 text file, or raise ``error`` with one line saying what is wrong with it."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{what} {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise error(f"{what} {str(path)!r} is a directory") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc}") from None


def read_toml(
    path: str | Path, what: str = "config file", error: type[UavlocError] = ConfigError
) -> dict[str, Any]:
    """Read a TOML file, or raise ``error`` with one line saying what is wrong with it."""
    text = read_text(path, what, error)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not valid TOML: {exc}") from None
