"""The JSON request and response of ``uavloc chebyshev``.

A request is one JSON object, either with ground radii::

    {"waypoints": [[x, y], ...], "inner": [I, ...], "outer": [O, ...]}

or with raw slant-range samples, turned into annuli by the t interval (8) with the altitude,
confidence and coverage mode of an optional scenario TOML file (Table I if absent)::

    {"waypoints": [[x, y], ...], "ranges": [[d_1, ..., d_M], ...], "scenario": "paper.toml"}

A relative ``scenario`` path is resolved against the directory of the request file. Each row of
``ranges`` may hold its own number of samples (at least 2); the t quantile uses that number.

The response::

    {"empty": bool,
     "relaxed": {"center": [x, y], "radius": r, "status": "optimal", "method": "fast"},
     "exact": {"center": [x, y], "radius": r, "lower_bound": r_lb},
     "solve_us": {"relaxed": t, "exact": t},
     "num_annuli": K}

``center`` and ``radius`` are null when there is nothing to report (empty or unbounded regions).

The region may tolerate outliers: ``"tolerate": q`` keeps the points inside at least ``K - q``
of the ``K`` annuli (``q < K``); ``"miss_rate_bound": e`` (a ``ranges`` request only: the level
comes from its scenario) picks the smallest ``q`` whose coverage statement reaches ``level^K``
(:mod:`uavloc.region.coverage`). ``"interval": "median"`` (``ranges`` only) uses the
distribution-free median interval instead of the t interval. A tolerant answer adds
``"misses_tolerated": q``, ``"outliers"`` (the annuli, from 0, that do not contain the exact
centre) and, for a ``ranges`` request, ``"coverage"``: ``Pr(Binomial(K, b) <= q)`` with
``b = (1 - level) + e``, the bound on the probability that the region holds the target.
"""

from __future__ import annotations

import json
import math
import os
import stat
import time
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from uavloc.errors import InputError
from uavloc.interfaces.service.paths import load_scenario_quietly
from uavloc.region import ConfidenceRegion, chebyshev_circle, relaxed_circle
from uavloc.scenario import Scenario
from uavloc.sensing import INTERVAL_RULES, interval
from uavloc.session.settings import MissionSettings
from uavloc.validation import number_problem

METHODS = ("fast", "sdp")


def _reject_constant(name: str) -> float:
    raise InputError(f"{name} is not a number JSON allows (NaN and infinities are rejected)")


#: Largest coordinate or radius accepted, metres: a thousand kilometres, far beyond any flight.
#: The geometry's tolerance is 1e-9 of the region's size (its largest radius or spread), at most
#: 2e-3 m here, and the certified gap 1e-12 of it; regions of metres near this limit agree with
#: the same regions at the origin to 1e-9 m (tests/test_cli_chebyshev.py). At radii of 1e8 m the
#: tolerance alone would be 0.1 m, and the answers were off by 0.03 m.
MAX_ABS_M = 1e6

#: Most annuli in one request: the exact circle's work grows as K^2 (docs/limits.md states the
#: time at the limit).
MAX_ANNULI = 5_000


def parse_json(text: str) -> Any:
    """Parse JSON text, rejecting NaN and infinities, with a one-line error."""
    try:
        return json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except RecursionError:
        raise InputError("invalid JSON: nested too deeply") from None
    except ValueError as exc:  # e.g. an integer with more digits than Python converts
        raise InputError(f"invalid JSON: {exc}".splitlines()[0]) from None


def _number(value: Any, where: str) -> float:
    """A finite JSON number within +-MAX_ABS_M, as float, or a one-line error naming ``where``."""
    why = number_problem(value)
    if why:
        raise InputError(f"{where} {why}, got {json.dumps(value)[:40]}")
    x = float(value)
    if abs(x) > MAX_ABS_M:
        raise InputError(f"{where} = {x:.3g} m is beyond the supported +-{MAX_ABS_M:.0e} m")
    return x


def _number_list(obj: dict[str, Any], key: str, count: int | None = None) -> np.ndarray:
    value = obj[key]
    if not isinstance(value, list):
        raise InputError(f'"{key}" must be a list of numbers')
    arr = np.asarray([_number(v, f'"{key}"[{i}]') for i, v in enumerate(value)], dtype=float)
    if count is not None and len(arr) != count:
        raise InputError(f'"{key}" has {len(arr)} entries but "waypoints" has {count}')
    return arr


def _waypoints(obj: dict[str, Any]) -> np.ndarray:
    value = obj["waypoints"]
    if not isinstance(value, list) or not value:
        raise InputError('"waypoints" must be a non-empty list of [x, y] pairs')
    if len(value) > MAX_ANNULI:
        raise InputError(
            f'"waypoints" holds {len(value):,} waypoints; a request may hold at most {MAX_ANNULI:,} '
            "(docs/limits.md)"
        )
    rows = []
    for i, p in enumerate(value):
        if not isinstance(p, list) or len(p) != 2:
            raise InputError(f'"waypoints"[{i}] must be a pair of numbers [x, y], got {json.dumps(p)[:60]}')
        rows.append([_number(v, f'"waypoints"[{i}]') for v in p])
    return np.asarray(rows, dtype=float)


def parse_request(obj: Any, base_dir: Path | None = None) -> ConfidenceRegion:
    """Turn a decoded request object into a region, or raise :class:`InputError` naming the problem."""
    return parse_request_with_coverage(obj, base_dir)[0]


def parse_request_with_coverage(
    obj: Any, base_dir: Path | None = None
) -> tuple[ConfidenceRegion, float | None]:
    """The request's region (tolerant if asked) and its coverage statement (None if not stated)."""
    if not isinstance(obj, dict):
        raise InputError(f"a request must be a JSON object, got {type(obj).__name__}")
    if "waypoints" not in obj:
        raise InputError('the request has no "waypoints"')
    known = {"waypoints", "inner", "outer", "ranges", "scenario", "tolerate", "miss_rate_bound", "interval"}
    unknown = sorted(set(obj) - known)
    if unknown:
        raise InputError(f"unknown request key {unknown[0]!r}; expected some of {', '.join(sorted(known))}")
    mission = _mission(obj)
    waypoints = _waypoints(obj)
    k = len(waypoints)
    if "ranges" in obj:
        if "inner" in obj or "outer" in obj:
            raise InputError('give either "ranges" or "inner" and "outer", not both')
        region, level = _region_from_ranges(obj, waypoints, base_dir, mission.interval)
        return _tolerant(region, mission, level)
    if "inner" not in obj or "outer" not in obj:
        raise InputError('the request needs "inner" and "outer" radii (or "ranges")')
    for key in ("scenario", "interval", "miss_rate_bound"):
        if key in obj:
            why = " (the level comes from its scenario)" if key == "miss_rate_bound" else ""
            raise InputError(f'"{key}" applies only to "ranges" requests{why}')
    inner = _number_list(obj, "inner", k)
    outer = _number_list(obj, "outer", k)
    for name, arr in (("inner", inner), ("outer", outer)):
        bad = np.flatnonzero(arr < 0)
        if bad.size:
            raise InputError(f'"{name}"[{bad[0]}] = {arr[bad[0]]:g} is negative')
    bad = np.flatnonzero(inner > outer)
    if bad.size:
        i = int(bad[0])
        raise InputError(f'annulus {i}: "inner" {inner[i]:g} exceeds "outer" {outer[i]:g}')
    return _tolerant(ConfidenceRegion(waypoints, inner, outer), mission, None)


def _mission(obj: dict[str, Any]) -> MissionSettings:
    """The request's robust choices, checked by the ``[mission]`` table's own declarations."""
    given = {key: obj[key] for key in ("tolerate", "miss_rate_bound", "interval") if key in obj}
    if "interval" in given and given["interval"] not in INTERVAL_RULES:
        raise InputError(
            f'"interval" = {json.dumps(given["interval"])[:40]} is not an interval rule; choose one of '
            f"{', '.join(INTERVAL_RULES)}"
        )
    try:
        return MissionSettings(**given)
    except ValueError as exc:  # ConfigError: one line naming the key
        raise InputError(f"request: {exc}") from None


def _tolerant(
    region: ConfidenceRegion, mission: MissionSettings, level: float | None
) -> tuple[ConfidenceRegion, float | None]:
    """The region with the misses the request tolerates, and the coverage statement if known."""
    if not mission.tolerant:
        return region, None
    k = len(region)
    if mission.tolerate is not None and mission.tolerate >= k:
        raise InputError(
            f'"tolerate" = {mission.tolerate} with {k} annuli: every point lies in at least {k} - '
            f"{mission.tolerate} <= 0 of them, so the region would be the whole plane; give tolerate < {k}"
        )
    if level is None:
        return region.tolerating(mission.tolerate or 0), None
    # The statement needs only each interval's level: a scenario whose intervals have it.
    levels = Scenario.paper().replace(confidence=level, coverage="per_interval")
    q = mission.misses_for(levels, k)
    return region.tolerating(q), mission.coverage(levels, k)


def _region_from_ranges(
    obj: dict[str, Any], waypoints: np.ndarray, base_dir: Path | None, rule: str = "t"
) -> tuple[ConfidenceRegion, float]:
    scenario = Scenario.paper()
    if "scenario" in obj:
        ref = obj["scenario"]
        if not isinstance(ref, str):
            raise InputError('"scenario" must be the path of a scenario TOML file')
        path = Path(ref)
        if not path.is_absolute() and base_dir is not None:
            path = base_dir / path
        scenario = _load_scenario(path)
    rows = obj["ranges"]
    if not isinstance(rows, list) or len(rows) != len(waypoints):
        got = len(rows) if isinstance(rows, list) else type(rows).__name__
        raise InputError(
            f'"ranges" must hold one list of samples per waypoint: {len(waypoints)} expected, got {got}'
        )
    inner, outer = np.empty(len(rows)), np.empty(len(rows))
    level = scenario.confidence ** (1.0 / len(rows)) if scenario.coverage == "joint" else scenario.confidence
    for i, row in enumerate(rows):
        samples = _number_list({f"ranges[{i}]": row}, f"ranges[{i}]")
        if len(samples) < 2:
            raise InputError(f'"ranges"[{i}] has {len(samples)} sample(s); at least 2 are needed')
        if np.any(samples <= 0):
            raise InputError(f'"ranges"[{i}] holds a non-positive range; slant ranges are > 0 metres')
        ci = interval(samples, scenario.altitude_m, level, rule)
        inner[i], outer[i] = float(ci.inner_m), float(ci.outer_m)
    return ConfidenceRegion(waypoints, inner, outer), level


def _load_scenario(path: Path) -> Scenario:
    """The scenario file at ``path``, read once per version of the file (a batch names it often)."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return load_scenario_quietly(path, '"scenario"')  # its one-line error
    if not stat.S_ISREG(st.st_mode):
        return load_scenario_quietly(path, '"scenario"')
    return _scenario_of_version(str(path), st.st_mtime_ns, st.st_size)


@lru_cache(maxsize=16)
def _scenario_of_version(path: str, mtime_ns: int, size: int) -> Scenario:
    # A request may name any file: its errors never show a value read from it.
    return load_scenario_quietly(path, '"scenario"')


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


#: A small region (three annuli about the point (60, 60) m) that the process's first solve of
#: each kind runs untimed, to load what the solvers need (see :func:`prepare_solvers`).
_SETUP_REGION = ConfidenceRegion(
    np.array([[0.0, 0.0], [100.0, 0.0], [0.0, 100.0]]),
    np.array([82.0, 70.0, 70.0]),
    np.array([88.0, 75.0, 75.0]),
)
_PREPARED: set[tuple[str, bool, str]] = set()

#: How often :func:`prepare_solvers` runs its region: CPython specializes a function's bytecode
#: only after its first few calls (8 in CPython 3.11), so that the first request's solve runs the
#: same specialized code as the later ones.
_SETUP_RUNS = 16


def prepare_solvers(method: str = "fast", tolerant: bool = False) -> bool:
    """Load what a solve by ``method`` needs, once per process; True if this call did it.

    The first call of a compiled kernel in a process loads its machine code from the disk cache
    (after an install or upgrade, compiles it), the ``sdp`` method imports cvxpy, and CPython
    runs a function's first calls unspecialized, slower. These are costs of the process, not of a region:
    :func:`solve_request` pays them here, before it starts its clocks, so that ``solve_us`` is
    the solve's time on every line, the first one of a batch too. What a fresh process waits for
    in all is its time to the first answer (BENCHMARKS.md, "Commands"). The region solved here
    is a fixed one (a fresh copy each run, so nothing cached on it is reused); its answers are
    discarded, and no answer depends on them.
    """
    from uavloc.kernels import geometry

    key = (method, tolerant, geometry())
    if key in _PREPARED:
        return False
    for run in range(_SETUP_RUNS):
        base = _SETUP_REGION
        region = ConfidenceRegion(base.centers_m, base.inner_m, base.outer_m)
        region = region.tolerating(1) if tolerant else region
        if run == 0 or method == "fast":  # one SDP solve imports cvxpy; more would be slow
            relaxed_circle(region, method)
        chebyshev_circle(region)
    _PREPARED.add(key)
    return True


def solve_request(
    region: ConfidenceRegion, method: str = "fast", coverage: float | None = None
) -> dict[str, Any]:
    """Compute the response object for one region (with ``coverage``, its stated coverage).

    ``solve_us`` times the two solves only: the process's one-time setup (loading the compiled
    kernels, importing cvxpy) is done first, untimed, by :func:`prepare_solvers`.
    """
    if method not in METHODS:
        raise InputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")
    prepare_solvers(method, region.max_misses > 0)
    t0 = time.perf_counter()
    relaxed = relaxed_circle(region, method)
    t1 = time.perf_counter()
    exact = chebyshev_circle(region)
    t2 = time.perf_counter()
    empty = exact is None
    center_ok = exact is not None and math.isfinite(exact.radius_m)
    answer = {
        "empty": empty,
        "relaxed": {
            "center": list(relaxed.center_m) if relaxed.center_m is not None and relaxed.ok else None,
            "radius": _finite_or_none(relaxed.radius_m) if relaxed.ok else None,
            "status": relaxed.status,
            "method": method,
        },
        "exact": {
            "center": list(exact.center_m) if center_ok else None,
            "radius": _finite_or_none(exact.radius_m) if exact is not None else None,
            "lower_bound": _finite_or_none(exact.lower_bound_m) if exact is not None else None,
        },
        "solve_us": {"relaxed": round((t1 - t0) * 1e6, 1), "exact": round((t2 - t1) * 1e6, 1)},
        "num_annuli": len(region),
    }
    if region.max_misses > 0:
        answer["misses_tolerated"] = region.max_misses
        answer["outliers"] = _outliers(region, exact.center_m) if center_ok else []  # type: ignore[union-attr]
        if coverage is not None:
            answer["coverage"] = coverage
    return answer


def _outliers(region: ConfidenceRegion, center: tuple[float, float]) -> list[int]:
    """The annuli that do not contain ``center`` (to the region's tolerance)."""
    dist = np.hypot(*(region.centers_m - np.asarray(center)).T)
    tol = region.tolerance_m
    return [int(k) for k in np.flatnonzero((dist < region.inner_m - tol) | (dist > region.outer_m + tol))]
