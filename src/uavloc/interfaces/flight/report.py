"""What ``uavloc fly`` reports at the end: the estimate and the certified region, as JSON and GeoJSON.

The stdout answer is one JSON object (strict JSON: a non-finite number is ``null``)::

    {"ok": true, "op": "fly", "planner", "measurements", "steps", "skipped", "estimate", "ml",
     "exact", "relaxed", "relaxed_status", "coverage", "misses_tolerated", "empty", "events",
     "latency_ms", "waypoints", "journal", "tlog", "geojson", "end"}

``estimate``, ``ml``, ``exact`` and ``relaxed`` are ``{"center": [x, y], "radius", "lat", "lon"}``
(metres east and north of home; each radius is the farthest point of the reported region from that
centre, so the target is within it with probability at least ``coverage``).

The GeoJSON (RFC 7946, ``[lon, lat]``) holds the flown path (``LineString``), each measurement
(``Point``, with its annulus), the estimate (``Point``), the exact Chebyshev circle as a
``Polygon`` that contains it (a 72-gon whose edges touch the circle, so it holds the whole
region), the region's boundary arcs (``MultiLineString``) and home (``Point``).
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from uavloc.geodesy import GeoOrigin, to_geodetic
from uavloc.interfaces.flight.loop import StepRecord
from uavloc.interfaces.service import protocol as P
from uavloc.session import OnlinePlanner

#: Vertices of the polygon drawn around the Chebyshev circle.
CIRCLE_VERTICES = 72
#: Points drawn per boundary arc of the region.
ARC_POINTS = 24


def _circle(center: Any, radius: float, origin: GeoOrigin, altitude_m: float) -> dict[str, Any] | None:
    out = P.circle_json(center, radius)
    if out is None:
        return None
    lat, lon, _ = to_geodetic(np.asarray(center, dtype=float), 0.0, origin)
    out["lat"], out["lon"] = float(lat[0]), float(lon[0])
    return out


def _median(values: list[float]) -> float | None:
    return float(np.median(values)) if values else None


def flight_answer(
    session: OnlinePlanner,
    steps: list[StepRecord],
    events: list[str],
    origin: GeoOrigin,
    files: dict[str, str | None],
    end: str,
) -> dict[str, Any]:
    """The stdout object of a finished flight."""
    e = session.estimate()
    h = session.scenario.altitude_m
    own = [s.own_ms for s in steps if s.own_ms is not None]
    planner = [s.timing.get("next_plan_ms", 0.0) for s in steps if s.own_ms is not None]
    loop = [a - b for a, b in zip(own, planner, strict=True)]
    return {
        "ok": True,
        "op": "fly",
        "planner": session.planner.name,
        "measurements": len(session.measurements),
        "steps": len(steps),
        "skipped": sum(1 for s in steps if s.outcome == "skipped"),
        "estimate": _circle(e.estimate_m, e.estimate_radius_m, origin, h),
        "ml": _circle(e.ml_m, e.ml_radius_m, origin, h),
        "exact": None if e.exact is None else _circle(e.exact.center_m, e.exact.radius_m, origin, h),
        "relaxed": _circle(e.relaxed.center_m, e.relaxed.radius_m, origin, h) if e.relaxed.ok else None,
        "relaxed_status": e.relaxed.status,
        "coverage": e.coverage,
        "misses_tolerated": e.misses_tolerated,
        "empty": e.empty,
        "stop": session.stop_reason,
        "events": list(events),
        "latency_ms": {
            "own_median": _median(own),
            "own_max": max(own) if own else None,
            "planner_median": _median(planner),
            "loop_median": _median(loop),
        },
        "waypoints": [
            {
                "seq": s.seq,
                "n": s.n,
                "commanded": s.commanded_m,
                "measured": s.measured_m,
                "outcome": s.outcome,
                "samples": s.samples_used,
                "status": s.status,
                "plan_ms": s.plan_ms,
                "own_ms": s.own_ms,
                **{k: v for k, v in s.timing.items()},
            }
            for s in steps
        ],
        **files,
        "end": end,
    }


def _point(lon: float, lat: float, props: dict[str, Any]) -> dict[str, Any]:
    return {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lon, lat]}, "properties": props}


def _lonlat(points_m: np.ndarray, origin: GeoOrigin) -> list[list[float]]:
    lat, lon, _ = to_geodetic(points_m, 0.0, origin)
    return [[float(b), float(a)] for a, b in zip(lat, lon, strict=True)]


def flight_geojson(session: OnlinePlanner, origin: GeoOrigin) -> dict[str, Any]:
    """The FeatureCollection of a flight: path, measurements, estimate, circle, region, home."""
    e = session.estimate()
    flight = sorted(session.measurements, key=lambda m: m.order)
    features: list[dict[str, Any]] = []
    points = np.array([m.waypoint_m for m in flight]).reshape(-1, 2)
    if len(points) >= 2:
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": _lonlat(points, origin)},
                "properties": {"kind": "path", "altitude_m": session.scenario.altitude_m},
            }
        )
    for m, (lon, lat) in zip(flight, _lonlat(points, origin), strict=True):
        features.append(
            _point(
                lon,
                lat,
                {
                    "kind": "measurement",
                    "seq": m.seq,
                    "x_m": float(m.waypoint_m[0]),
                    "y_m": float(m.waypoint_m[1]),
                    "samples": len(m.samples_m),
                    "inner_m": float(m.interval.inner_m),
                    "outer_m": float(m.interval.outer_m),
                },
            )
        )
    ((lon, lat),) = _lonlat(e.estimate_m.reshape(1, 2), origin)
    features.append(
        _point(
            lon,
            lat,
            {
                "kind": "estimate",
                "x_m": float(e.estimate_m[0]),
                "y_m": float(e.estimate_m[1]),
                "radius_m": e.estimate_radius_m,
                "coverage": e.coverage,
            },
        )
    )
    if e.exact is not None and math.isfinite(e.exact.radius_m):
        c, r = np.asarray(e.exact.center_m, dtype=float), float(e.exact.radius_m)
        ang = np.linspace(0.0, 2 * np.pi, CIRCLE_VERTICES + 1)
        ang[-1] = 0.0  # the ring closes on its first position exactly
        reach = r / math.cos(math.pi / CIRCLE_VERTICES)  # edges tangent to the circle: it lies inside
        ring = c + reach * np.column_stack([np.cos(ang), np.sin(ang)])
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "Polygon", "coordinates": [_lonlat(ring, origin)]},
                "properties": {
                    "kind": "chebyshev_circle",
                    "x_m": float(c[0]),
                    "y_m": float(c[1]),
                    "radius_m": r,
                    "coverage": e.coverage,
                    "misses_tolerated": e.misses_tolerated,
                },
            }
        )
    summary = session.summary
    if summary is not None and summary.arcs.count:
        arcs = summary.arcs
        lines = [
            _lonlat(arcs.sample(ARC_POINTS)[i * ARC_POINTS : (i + 1) * ARC_POINTS], origin)
            for i in range(arcs.count)
        ]
        features.append(
            {
                "type": "Feature",
                "geometry": {"type": "MultiLineString", "coordinates": lines},
                "properties": {"kind": "region_boundary", "arcs": arcs.count, "coverage": e.coverage},
            }
        )
    features.append(_point(origin.lon_deg, origin.lat_deg, {"kind": "home", "alt_m": origin.alt_m}))
    return {"type": "FeatureCollection", "features": features}


def geojson_text(doc: dict[str, Any]) -> str:
    """Strict JSON text of a document (non-finite numbers as null), indented."""
    return json.dumps(json.loads(P.encode(doc)), indent=1) + "\n"
