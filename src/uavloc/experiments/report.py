"""``uavloc report``: statistics of a study database, as Markdown, CSV and figures.

Per planner (and per scenario family, when a sweep varies more than the target) and per
waypoint ``n``:

* the median, mean, interquartile range and a 95% bootstrap interval of the median
  (``scipy.stats.bootstrap``, percentile method, seeded) of the true error of every estimator
  (``err``: the projection ``p_proj``; ``err_relaxed``, ``err_exact``, ``err_ml``: the relaxed
  centre, the exact Chebyshev centre, the ML estimate) and of the relaxed and exact radii;
* the empirical coverage of ``S_n`` with a 95% Wilson interval, against ``level^K`` for the
  ``K = N_init + n`` intervals so far;
* the waypoints needed to reach a given accuracy, and the planning time per waypoint.

Files: ``report.md``, ``episodes.csv`` (one row per episode, sorted by planner, target and seed;
columns ``planner,seed,target_x,target_y,final_err,final_R_relaxed,final_R_exact,covered``),
``waypoint_stats.csv``, ``coverage.csv``, ``accuracy.csv``, and the figures ``fig_errors.png``,
``fig_final_boxplots.png``, ``fig_coverage.png``.
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from uavloc.experiments.columns import EPISODE_COLUMNS, EPISODES_CSV, names
from uavloc.experiments.store import Store
from uavloc.scenario import Scenario

CSV_COLUMNS: tuple[str, ...] = names(EPISODE_COLUMNS, EPISODES_CSV)
METRICS = ("err", "err_relaxed", "err_exact", "err_ml", "R_relaxed", "R_exact")
METRIC_LABELS = {
    "err": "error of p_proj (m)",
    "err_relaxed": "error of the relaxed centre (m)",
    "err_exact": "error of the exact Chebyshev centre (m)",
    "err_ml": "error of the ML estimate (m)",
    "R_relaxed": "relaxed radius (m)",
    "R_exact": "exact radius (m)",
}


@dataclass(frozen=True)
class Summary:
    """Statistics of one sample."""

    count: int
    median: float
    mean: float
    q25: float
    q75: float
    ci_low: float
    ci_high: float


def summarize(values: Sequence[float], rng: np.random.Generator, resamples: int = 2000) -> Summary:
    """Median, mean, quartiles and the 95% percentile-bootstrap interval of the median (NaNs dropped)."""
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if v.size == 0:
        return Summary(0, *([math.nan] * 6))
    q25, med, q75 = np.percentile(v, [25, 50, 75])
    if v.size > 1 and np.ptp(v) > 0:
        boot = stats.bootstrap(
            (v,),
            np.median,
            confidence_level=0.95,
            method="percentile",
            n_resamples=resamples,
            random_state=rng,
            vectorized=True,
        )
        low, high = float(boot.confidence_interval.low), float(boot.confidence_interval.high)
    else:
        low = high = float(med)
    return Summary(int(v.size), float(med), float(v.mean()), float(q25), float(q75), low, high)


def wilson(successes: int, trials: int) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (scipy's ``binomtest``)."""
    if trials == 0:
        return (math.nan, math.nan)
    ci = stats.binomtest(successes, trials).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def _family(params: dict[str, Any]) -> str:
    """A label of the scenario apart from its target."""
    return json.dumps({k: v for k, v in params.items() if k != "target_m"}, sort_keys=True)


def _family_labels(families: Sequence[str]) -> dict[str, str]:
    """Short labels: only the parameters that differ between families ('' if there is one)."""
    if len(families) <= 1:
        return {f: "" for f in families}
    decoded = {f: json.loads(f) for f in families}
    keys = sorted(
        {k for d in decoded.values() for k in d if len({json.dumps(x.get(k)) for x in decoded.values()}) > 1}
    )
    return {f: ", ".join(f"{k}={decoded[f][k]}" for k in keys) for f in families}


OUTPUTS = (
    "report.md",
    "episodes.csv",
    "waypoint_stats.csv",
    "coverage.csv",
    "accuracy.csv",
    "fig_errors.png",
    "fig_final_boxplots.png",
    "fig_coverage.png",
)


def build_report(db: Path, out: Path, accuracy_m: float = 1.0, seed: int = 0) -> dict[str, Any]:
    """Compute every statistic of the study in ``db`` and write the report into ``out`` (all at once)."""
    from uavloc.experiments.outdir import output_dir

    with Store(db, readonly=True) as store:
        eps = store.episodes()
        wrows = store.waypoint_rows(("n", *METRICS, "covered", "solve_ms"))
    if not eps:
        from uavloc.errors import InputError

        raise InputError(f"{db} holds no finished episodes")
    with output_dir(out, OUTPUTS) as work:
        info = _write_report(db, work, eps, wrows, accuracy_m, seed)
    return info


def _write_report(
    db: Path, out: Path, eps: list[dict[str, Any]], wrows: list[tuple[Any, ...]], accuracy_m: float, seed: int
) -> dict[str, Any]:
    from uavloc.experiments.plots import report_figures

    rng = np.random.default_rng(seed)
    fam_of = {e["id"]: _family(e["params"]) for e in eps}
    labels = _family_labels(sorted(set(fam_of.values())))
    params_of_family = {fam_of[e["id"]]: e["params"] for e in eps}

    # episodes.csv: the contract's columns, sorted by planner, target, seed
    with (out / "episodes.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for e in sorted(eps, key=lambda e: (e["planner"], e["target_x"], e["target_y"], e["seed"])):
            w.writerow([_cell(e[c]) for c in CSV_COLUMNS])

    # Gather per (planner, family, n)
    col = {name: i + 3 for i, name in enumerate(METRICS)}
    i_cov, i_ms = 3 + len(METRICS), 4 + len(METRICS)
    values: dict[tuple[str, str, int], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    per_episode: dict[int, list[tuple[Any, ...]]] = defaultdict(list)
    for row in wrows:
        episode, planner, n = row[0], row[1], int(row[2])
        key = (planner, fam_of[episode], n)
        for m in METRICS:
            values[key][m].append(math.nan if row[col[m]] is None else float(row[col[m]]))
        values[key]["covered"].append(float(row[i_cov]))
        values[key]["solve_ms"].append(float(row[i_ms]))
        per_episode[episode].append(row)
    groups = sorted({(p, f) for p, f, _ in values})

    stat_rows = []
    stat_table: dict[tuple[str, str, str], dict[int, Summary]] = defaultdict(dict)
    coverage_rows = []
    for planner, fam in groups:
        ns = sorted(n for p, f, n in values if (p, f) == (planner, fam))
        sc = Scenario.from_dict(params_of_family[fam])
        for n in ns:
            bucket = values[(planner, fam, n)]
            for m in METRICS:
                s = summarize(bucket[m], rng)
                stat_table[(planner, fam, m)][n] = s
                stat_rows.append(
                    [planner, labels[fam], n, m, s.count, s.median, s.mean, s.q25, s.q75, s.ci_low, s.ci_high]
                )
            cov = bucket["covered"]
            k = int(sum(cov))
            low, high = wilson(k, len(cov))
            expected = sc.interval_level ** (n + sc.num_initial)
            coverage_rows.append([planner, labels[fam], n, len(cov), k / len(cov), low, high, expected])
    with (out / "waypoint_stats.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["planner", "family", "n", "metric", "count", "median", "mean", "q25", "q75", "ci_low", "ci_high"]
        )
        w.writerows(stat_rows)
    with (out / "coverage.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["planner", "family", "n", "episodes", "coverage", "ci_low", "ci_high", "expected"])
        w.writerows(coverage_rows)

    # Waypoints needed to reach the accuracy, per episode and metric
    acc_rows = []
    needed: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    for e in eps:
        rows = sorted(per_episode[e["id"]], key=lambda r: r[2])
        for m in ("err", "R_exact", "R_relaxed"):
            hit = [
                int(r[2])
                for r in rows
                if int(r[2]) >= 1 and r[col[m]] is not None and r[col[m]] <= accuracy_m
            ]
            needed[(e["planner"], fam_of[e["id"]], m)].append(float(hit[0]) if hit else math.inf)
    for (planner, fam, m), v in sorted(needed.items()):
        arr = np.asarray(v)
        reached = np.isfinite(arr)
        med = float(np.median(arr)) if reached.mean() >= 0.5 else math.inf
        acc_rows.append([planner, labels[fam], m, accuracy_m, len(arr), float(reached.mean()), med])
    with (out / "accuracy.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(
            ["planner", "family", "metric", "accuracy_m", "episodes", "fraction_reached", "median_waypoints"]
        )
        w.writerows(acc_rows)

    # Planning time per waypoint (n >= 1)
    timing = {}
    for planner, fam in groups:
        ms = [
            t for (p, f, n), b in values.items() if (p, f) == (planner, fam) and n >= 1 for t in b["solve_ms"]
        ]
        timing[(planner, fam)] = (
            (float(np.median(ms)), float(np.percentile(ms, 95))) if ms else (math.nan, math.nan)
        )

    finals = {}
    for planner, fam in groups:
        last = max(n for p, f, n in values if (p, f) == (planner, fam))
        finals[(planner, fam)] = values[(planner, fam, last)]
    figures = report_figures(out, groups, labels, stat_table, coverage_rows, finals)
    md = _markdown(db, eps, groups, labels, stat_table, coverage_rows, acc_rows, timing, accuracy_m, figures)
    (out / "report.md").write_text(md, encoding="utf-8")
    return {"episodes": len(eps), "groups": len(groups), "files": sorted(p.name for p in out.iterdir())}


def _cell(value: Any) -> Any:
    """An ``episodes.csv`` cell: floats round-trip exactly, a missing number (NULL) is ``nan``."""
    if value is None:
        return "nan"
    return repr(value) if isinstance(value, float) else value


def _fmt(x: float) -> str:
    if x is None or not np.isfinite(x):
        return "n/a" if x is None or np.isnan(x) else "never"
    return f"{x:.3g}"


def _markdown(
    db, eps, groups, labels, stat_table, coverage_rows, acc_rows, timing, accuracy_m, figures
) -> str:
    name = lambda p, f: f"{p} ({labels[f]})" if labels[f] else p  # noqa: E731
    counts: dict[tuple[str, str], int] = defaultdict(int)
    fallbacks: dict[tuple[str, str], int] = defaultdict(int)
    for e in eps:
        counts[(e["planner"], _family(e["params"]))] += 1
        fallbacks[(e["planner"], _family(e["params"]))] += int(e["fallbacks"])
    lines = [
        f"# Study report: `{db}`",
        "",
        f"{len(eps)} episodes. Medians with [25th, 75th percentile] and the 95% bootstrap interval of the "
        "median (percentile method, 2,000 resamples). Errors are true errors against the simulated target.",
        "",
        "## Final waypoint",
        "",
        "| planner | episodes | error of p_proj (m) | 95% CI | exact R (m) | relaxed R (m) | ML error (m) | "
        "exact-centre error (m) | fallback waypoints |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for p, f in groups:
        last = max(stat_table[(p, f, "err")])
        e, rx, rr = (stat_table[(p, f, m)][last] for m in ("err", "R_exact", "R_relaxed"))
        ml, ec = stat_table[(p, f, "err_ml")][last], stat_table[(p, f, "err_exact")][last]
        lines.append(
            f"| {name(p, f)} | {counts[(p, f)]} | {_fmt(e.median)} [{_fmt(e.q25)}, {_fmt(e.q75)}] | "
            f"[{_fmt(e.ci_low)}, {_fmt(e.ci_high)}] | {_fmt(rx.median)} [{_fmt(rx.q25)}, {_fmt(rx.q75)}] | "
            f"{_fmt(rr.median)} [{_fmt(rr.q25)}, {_fmt(rr.q75)}] | {_fmt(ml.median)} | {_fmt(ec.median)} | "
            f"{fallbacks[(p, f)]} |"
        )
    lines += [
        "",
        f"## Waypoints needed to reach {accuracy_m:g} m",
        "",
        "Median first waypoint n >= 1 at which the quantity is at most the accuracy ('never' if fewer than "
        "half the episodes reach it), and the fraction of episodes that reach it.",
        "",
        "| planner | error of p_proj | exact R | relaxed R |",
        "|---|---|---|---|",
    ]
    acc = {(r[0], r[1], r[2]): r for r in acc_rows}
    for p, f in groups:
        cells = []
        for m in ("err", "R_exact", "R_relaxed"):
            r = acc[(p, labels[f], m)]
            cells.append(f"{_fmt(r[6])} ({r[5]:.0%})")
        lines.append(f"| {name(p, f)} | {' | '.join(cells)} |")
    lines += [
        "",
        "## Coverage of S_n",
        "",
        "Fraction of episodes whose region contains the target, with its 95% Wilson interval, against the "
        "model's level^K.",
        "",
        "| planner | n | coverage | 95% CI | expected |",
        "|---|---|---|---|---|",
    ]
    for r in coverage_rows:
        if r[2] in (0, max(c[2] for c in coverage_rows if c[0] == r[0] and c[1] == r[1])):
            lines.append(
                f"| {name(r[0], next(f for p, f in groups if labels[f] == r[1]))} | {r[2]} | {r[4]:.3f} | "
                f"[{r[5]:.3f}, {r[6]:.3f}] | {r[7]:.3f} |"
            )
    lines += [
        "",
        "## Planning time per waypoint",
        "",
        "| planner | median (ms) | p95 (ms) |",
        "|---|---|---|",
    ]
    for p, f in groups:
        med, p95 = timing[(p, f)]
        lines.append(f"| {name(p, f)} | {_fmt(med)} | {_fmt(p95)} |")
    lines += ["", "Baseline 1 plans offline: its whole plan is charged to waypoint 1.", "", "## Figures", ""]
    lines += [f"![{fig}]({fig})" for fig in figures]
    return "\n".join(lines) + "\n"
