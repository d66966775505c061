"""The claims of the paper's Sec. V, measured over many seeds (``claims.md`` of ``reproduce --seeds``).

Each function takes the per-waypoint rows of :func:`uavloc.experiments.reproduce.run_seeds`
(``seeds.csv`` column -> value) and returns numbers;
:func:`claims_markdown` sets them beside the paper's words, for the relaxed radius (the paper's
metric) and the exact radius.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from uavloc.scenario import Scenario

SeedRow = dict[str, Any]  # one row of seeds.csv: column -> value


def _series(rows: Sequence[SeedRow], scheme: str, col: str) -> dict[int, dict[int, float]]:
    """``out[seed][n]`` of one column for one scheme."""
    out: dict[int, dict[int, float]] = {}
    for r in rows:
        if r["scheme"] == scheme:
            out.setdefault(int(r["seed"]), {})[int(r["n"])] = float(r[col])
    return out


def _q(values: Sequence[float]) -> str:
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if v.size == 0:
        return "n/a"
    q25, q50, q75 = np.percentile(v, [25, 50, 75])
    return f"{q50:.3g} [{q25:.3g}, {q75:.3g}]"


def straight_then_circle(
    rows: Sequence[SeedRow], scenario: Scenario, scheme: str = "baseline1"
) -> dict[str, list[float]]:
    """Measure, per seed, how a scheme approaches the target and what it does there.

    Returns when it first comes within half a step of the target, how far it strays from the
    straight take-off-to-target line before that, and how it moves after: mean step length,
    angle swept around the target, and distance from it.
    """
    target = np.asarray(scenario.target_m)
    start = np.asarray(scenario.takeoff_m)
    line = (target - start) / np.hypot(*(target - start))
    xs, ys = _series(rows, scheme, "x"), _series(rows, scheme, "y")
    out: dict[str, list[float]] = {
        "arrival": [],
        "deviation": [],
        "step_after": [],
        "spread_deg": [],
        "radius_after": [],
    }
    for seed in sorted(xs):
        ns = [n for n in sorted(xs[seed]) if n >= 0]
        pts = np.array([[xs[seed][n], ys[seed][n]] for n in ns])
        dist = np.hypot(*(pts - target).T)
        near = np.flatnonzero(dist <= 0.5 * scenario.step_m)
        arrival = int(ns[near[0]]) if near.size else ns[-1] + 1
        before = pts[: (near[0] + 1) if near.size else len(pts)]
        rel = before - start
        out["arrival"].append(float(arrival))
        out["deviation"].append(float(np.abs(rel[:, 0] * line[1] - rel[:, 1] * line[0]).max()))
        after = pts[near[0] :] if near.size else pts[-1:]
        if len(after) > 1:
            out["step_after"].append(float(np.hypot(*np.diff(after, axis=0).T).mean()))
            ang = np.unwrap(np.arctan2(*(after - target).T[::-1]))
            out["spread_deg"].append(float(np.degrees(ang.max() - ang.min())))
            out["radius_after"].append(float(np.median(np.hypot(*(after - target).T))))
    return out


def final_values(rows: Sequence[SeedRow], scheme: str, col: str) -> list[float]:
    """The value of a column at the last waypoint, per seed."""
    series = _series(rows, scheme, col)
    return [s[max(s)] for _, s in sorted(series.items())]


def stall_and_decay(
    rows: Sequence[SeedRow], scheme: str, col: str, stall: tuple[int, int], fall: tuple[int, int]
) -> dict[str, list[float]]:
    """Per seed: the ratio ``R_stall1 / R_stall0`` and the per-waypoint decay factor over ``fall``.

    Seeds whose missions are too short for the windows are left out.
    """
    series = _series(rows, scheme, col)
    out: dict[str, list[float]] = {"stall_ratio": [], "decay_per_wp": []}
    for s in series.values():
        if not all(n in s for n in (*stall, *fall)):
            continue
        out["stall_ratio"].append(s[stall[1]] / s[stall[0]])
        out["decay_per_wp"].append((s[fall[1]] / s[fall[0]]) ** (1.0 / (fall[1] - fall[0])))
    return out


def steepest_drop(rows: Sequence[SeedRow], scheme: str, col: str, width: int = 4) -> dict[str, list[float]]:
    """Per seed: where the ``width``-waypoint window of fastest decay starts, and its factor per waypoint."""
    out: dict[str, list[float]] = {"start": [], "decay_per_wp": []}
    for s in _series(rows, scheme, col).values():
        ns = [n for n in sorted(s) if n >= 0 and n + width in s]
        factors = [(s[n + width] / s[n]) ** (1.0 / width) for n in ns]
        if not factors:
            continue
        best = int(np.argmin(factors))
        out["start"].append(float(ns[best]))
        out["decay_per_wp"].append(factors[best])
    return out


def error_vs_radius(rows: Sequence[SeedRow], scheme: str, n_from: int) -> dict[str, list[float]]:
    """Per seed and waypoint ``n >= n_from``: the estimate error, and its ratio to both radii."""
    out: dict[str, list[float]] = {"err": [], "err_over_relaxed": [], "err_over_exact": []}
    for r in rows:
        if r["scheme"] == scheme and r["n"] >= n_from:
            out["err"].append(float(r["err"]))
            out["err_over_relaxed"].append(float(r["err"]) / float(r["R_relaxed"]))
            if np.isfinite(r["R_exact"]) and r["R_exact"] > 0:
                out["err_over_exact"].append(float(r["err"]) / float(r["R_exact"]))
    return out


def claims_markdown(rows: Sequence[SeedRow], scenario: Scenario, seeds: Sequence[int]) -> str:
    """The four claims of Sec. V against the measurements, as Markdown (medians and [q25, q75])."""
    schemes = list(dict.fromkeys(r["scheme"] for r in rows))
    lines = [
        f"# Sec. V claims over {len(seeds)} seeds ({seeds[0]}..{seeds[-1]})",
        "",
        "Medians with [25th, 75th percentile] over seeds. 'relaxed' is the paper's metric (the SDP "
        "bound (16)); 'exact' is the exact Chebyshev radius of the same region.",
        "",
    ]
    if "baseline1" in schemes:
        st = straight_then_circle(rows, scenario)
        lines += [
            "## 1. Baseline 1 flies nearly straight to the target up to n ~ 7, then circles",
            "",
            "| measure | value |",
            "|---|---|",
            f"| waypoint where it first comes within half a step of the target | {_q(st['arrival'])} |",
            f"| largest distance from the straight take-off-to-target line before that (m) | "
            f"{_q(st['deviation'])} |",
            f"| mean step length after arriving (m; hovering = 0, circling = up to 120) | "
            f"{_q(st['step_after'])} |",
            f"| angle its waypoints sweep around the target after arriving (deg) | {_q(st['spread_deg'])} |",
            f"| median distance of those waypoints from the target (m) | {_q(st['radius_after'])} |",
            "",
        ]
    lines += [
        "## 2. Algorithm 1 ends closest to Baseline 1 and best among the online schemes",
        "",
        "| scheme | final relaxed R (m) | final exact R (m) | final error (m) | target in S_N |",
        "|---|---|---|---|---|",
    ]
    finals = {}
    for s in schemes:
        rel, ex, err = (final_values(rows, s, c) for c in ("R_relaxed", "R_exact", "err"))
        cov = final_values(rows, s, "covered")
        finals[s] = (rel, ex)
        lines.append(f"| {s} | {_q(rel)} | {_q(ex)} | {_q(err)} | {np.mean(cov):.2f} |")
    online = [s for s in ("alg1", "alg2", "baseline2") if s in schemes]
    if "alg1" in online and len(online) > 1:
        for label, k in (("relaxed", 0), ("exact", 1)):
            mat = np.array([finals[s][k] for s in online])
            best = np.mean(np.nanargmin(mat, axis=0) == online.index("alg1"))
            lines.append(
                f"\nAlgorithm 1 has the smallest final {label} radius among {', '.join(online)} "
                f"in {best:.0%} of the seeds."
            )
    lines.append(f"\nExpected coverage of S_N: alpha^K = {scenario.expected_coverage:.3f}.")
    if "alg2" in schemes and "alg1" in schemes:
        lines += [
            "",
            "## 3. Algorithm 2's error stalls for n <= 4, then falls faster than Algorithm 1's",
            "",
            "| scheme | metric | R_4 / R_0 | decay factor per waypoint |",
            "|---|---|---|---|",
        ]
        for s, fall in (("alg2", (4, 12)), ("alg1", (0, 10))):
            for label, col in (("relaxed", "R_relaxed"), ("exact", "R_exact")):
                m = stall_and_decay(rows, s, col, (0, 4), fall)
                lines.append(
                    f"| {s} (decay over n = {fall[0]}..{fall[1]}) | {label} | {_q(m['stall_ratio'])} | "
                    f"{_q(m['decay_per_wp'])} |"
                )
        lines.append("\nA decay factor below 1 means the radius shrinks; smaller is faster.")
        lines += [
            "",
            "Where each scheme's radius falls fastest (the 4-waypoint window of steepest decay):",
            "",
            "| scheme | metric | window starts at n | decay factor per waypoint |",
            "|---|---|---|---|",
        ]
        for s in schemes:
            for label, col in (("relaxed", "R_relaxed"), ("exact", "R_exact")):
                m = steepest_drop(rows, s, col)
                lines.append(f"| {s} | {label} | {_q(m['start'])} | {_q(m['decay_per_wp'])} |")
    lines += [
        "",
        "## 4. |p_proj - p_s| is far below the worst-case error and negligible after ~7 waypoints",
        "",
        "| scheme | error for n >= 7 (m) | error / relaxed R (n >= 7) | error / exact R (n >= 7) |",
        "|---|---|---|---|",
    ]
    for s in schemes:
        m = error_vs_radius(rows, s, 7)
        lines.append(f"| {s} | {_q(m['err'])} | {_q(m['err_over_relaxed'])} | {_q(m['err_over_exact'])} |")
    return "\n".join(lines) + "\n"
