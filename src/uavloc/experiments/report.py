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

Episodes of different root seeds or settings are never pooled: a row is one planner, one scenario
family, one root seed and one set of settings. Empty regions and targets outside the region are
counted per row; an empty region has no radius and is left out of the radius statistics.

It opens with the leaderboard (:mod:`uavloc.experiments.leaderboard`): every planner on the
final exact radius, its distance to the ``teleport`` bound flown here for each episode, and
paired win rates.

Files: ``report.md``, ``episodes.csv`` (one row per episode, sorted by planner, target and seed;
columns ``planner,seed,target_x,target_y,final_err,final_R_relaxed,final_R_exact,covered``),
``waypoint_stats.csv``, ``coverage.csv``, ``accuracy.csv``, ``leaderboard.csv``, and the figures
``fig_errors.png``, ``fig_final_boxplots.png``, ``fig_coverage.png`` and ``fig_trajectories.png``
(a typical episode of the best online planner beside the orbit's on the same target and noise).
"""

from __future__ import annotations

import csv
import json
import math
import zlib
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from uavloc.errors import InputError
from uavloc.experiments import leaderboard
from uavloc.experiments.columns import EPISODE_COLUMNS, EPISODES_CSV, names
from uavloc.experiments.outdir import output_dir
from uavloc.experiments.store import Store
from uavloc.planners import planner_class
from uavloc.region import ConfidenceRegion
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


def _family(episode: dict[str, Any]) -> str:
    """What an episode's statistics may be pooled over: everything but its target and seed.

    The scenario apart from its target, the root seed and the planner's and mission's settings:
    episodes of runs with another root seed or other settings land in other rows, never pooled.
    """
    params = {k: v for k, v in episode["params"].items() if k != "target_m"}
    return json.dumps(
        {"scenario": params, "root_seed": episode["root_seed"], "settings": episode.get("settings") or {}},
        sort_keys=True,
    )


def _flat(family: str) -> dict[str, Any]:
    d = json.loads(family)
    out = {k: v for k, v in d["scenario"].items()}
    out["root_seed"] = d["root_seed"]
    for part in ("mission", "planner"):
        for k, v in (d["settings"].get(part) or {}).items():
            out[f"{part}.{k}"] = v
    return out


def _family_labels(groups: Sequence[tuple[str, str]]) -> dict[tuple[str, str], str]:
    """Short labels of (planner, family) groups: only what differs ('' if nothing does).

    Scenario fields and the root seed are compared over all groups (so planners flown on the
    same scenarios share labels); settings over the groups of the same planner.
    """
    flat = {g: _flat(g[1]) for g in groups}

    def differing(keys_of: Sequence[tuple[str, str]], wanted: Callable[[str], bool]) -> list[str]:
        keys = sorted({k for g in keys_of for k in flat[g] if wanted(k)})
        return [k for k in keys if len({json.dumps(flat[g].get(k), sort_keys=True) for g in keys_of}) > 1]

    shared = differing(groups, lambda k: not k.startswith(("mission.", "planner.")))
    by_planner: dict[str, list[tuple[str, str]]] = defaultdict(list)
    for g in groups:
        by_planner[g[0]].append(g)
    own_of = {
        planner: differing(mine, lambda k: k.startswith(("mission.", "planner.")))
        for planner, mine in by_planner.items()
    }
    labels = {}
    for g in groups:
        own = own_of[g[0]]
        # A setting missing from a group's settings is the planner's or the mission's default.
        labels[g] = ", ".join(
            f"{k.removeprefix('planner.')}={flat[g].get(k, 'default')}" for k in (*shared, *own)
        )
    return labels


OUTPUTS = (
    "report.md",
    "episodes.csv",
    "waypoint_stats.csv",
    "coverage.csv",
    "accuracy.csv",
    "leaderboard.csv",
    "fig_errors.png",
    "fig_final_boxplots.png",
    "fig_coverage.png",
    "fig_trajectories.png",
)

#: Waypoint columns the report reads, after ``(episode, planner)``.
_WAYPOINT_READ = ("n", *METRICS, "covered", "solve_ms", "empty", "x", "y", "inner", "outer")


def build_report(
    db: Path, out: Path, accuracy_m: float = 1.0, seed: int = 0, teleport: bool = True
) -> dict[str, Any]:
    """Compute every statistic of the study in ``db`` and write the report into ``out`` (all at once).

    The database is read in one transaction, so a sweep writing it meanwhile cannot make the
    episodes and their waypoints disagree. If one output cannot be produced, the others are
    still written and :class:`~uavloc.errors.IncompleteOutputError` says which is missing. With
    ``teleport``, the teleport bound is flown for every episode key (about 20 ms each).
    """
    with Store(db, readonly=True) as store, store.snapshot():
        eps = store.episodes()
        wrows = store.waypoint_rows(_WAYPOINT_READ)
    if not eps:
        raise InputError(f"{db} holds no finished episodes")
    with output_dir(out, OUTPUTS) as outputs:
        bounds = leaderboard.teleport_bounds(eps) if teleport else {}
        info = _write_report(db, outputs, eps, wrows, accuracy_m, seed, bounds)
    return info


@dataclass
class _Group:
    """The episodes of one planner and family, and their counts of empty regions and misses."""

    episodes: int = 0
    fallbacks: int = 0
    empty_some: int = 0
    empty_final: int = 0
    outside_final: int = 0
    empty_waypoints: int = 0
    waypoints: int = 0


def _write_report(
    db: Path,
    outputs: Any,
    eps: list[dict[str, Any]],
    wrows: list[tuple[Any, ...]],
    accuracy_m: float,
    seed: int,
    teleport: dict[leaderboard.PairKey, float],
) -> dict[str, Any]:
    from uavloc.experiments.plots import report_figures, typical_tracks_figure

    fam_of = {e["id"]: _family(e) for e in eps}
    groups_all = sorted({(e["planner"], fam_of[e["id"]]) for e in eps})
    labels = _family_labels(groups_all)
    params_of_family = {fam_of[e["id"]]: e["params"] for e in eps}

    outputs.make(["episodes.csv"], lambda d: _episodes_csv(eps, d / "episodes.csv"))

    # Gather per (planner, family, n); waypoints of episodes outside the snapshot cannot occur
    # (one read transaction), but are skipped rather than trusted if they ever do.
    col = {name: i + 3 for i, name in enumerate(METRICS)}
    i_cov, i_ms, i_empty = 3 + len(METRICS), 4 + len(METRICS), 5 + len(METRICS)
    values: dict[tuple[str, str, int], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    per_episode: dict[int, list[tuple[Any, ...]]] = defaultdict(list)
    for row in wrows:
        episode, planner, n = row[0], row[1], int(row[2])
        if episode not in fam_of:
            continue
        key = (planner, fam_of[episode], n)
        for m in METRICS:
            values[key][m].append(math.nan if row[col[m]] is None else float(row[col[m]]))
        values[key]["covered"].append(float(row[i_cov]))
        values[key]["solve_ms"].append(float(row[i_ms]))
        per_episode[episode].append(row)
    counts: dict[tuple[str, str], _Group] = defaultdict(_Group)
    for e in eps:
        g = counts[(e["planner"], fam_of[e["id"]])]
        rows = per_episode[e["id"]]
        empties = sum(bool(r[i_empty]) for r in rows)
        g.episodes += 1
        g.fallbacks += int(e["fallbacks"])
        g.empty_some += empties > 0
        g.empty_final += e["final_R_exact"] is None
        g.outside_final += not bool(e["covered"])
        g.empty_waypoints += empties
        g.waypoints += len(rows)
    groups = sorted({(p, f) for p, f, _ in values})
    ns_of: dict[tuple[str, str], list[int]] = defaultdict(list)  # each group's waypoints, once
    for p, f, n in sorted(values):
        ns_of[(p, f)].append(n)

    stat_rows = []
    stat_table: dict[tuple[str, str, str], dict[int, Summary]] = defaultdict(dict)
    coverage_rows = []
    coverage_of: dict[tuple[str, str], list[list[Any]]] = defaultdict(list)
    for planner, fam in groups:
        # A stream per group: its intervals do not change when other planners join the study.
        rng = np.random.default_rng([seed, zlib.crc32(f"{planner}\n{fam}".encode())])
        ns = ns_of[(planner, fam)]
        sc = Scenario.from_dict(params_of_family[fam])
        label = labels[(planner, fam)]
        for n in ns:
            bucket = values[(planner, fam, n)]
            for m in METRICS:
                s = summarize(bucket[m], rng)
                stat_table[(planner, fam, m)][n] = s
                stat_rows.append(
                    [planner, label, n, m, s.count, s.median, s.mean, s.q25, s.q75, s.ci_low, s.ci_high]
                )
            cov = bucket["covered"]
            k = int(sum(cov))
            low, high = wilson(k, len(cov))
            expected = sc.interval_level ** (n + sc.num_initial)
            row = [planner, label, n, len(cov), k / len(cov), low, high, expected]
            coverage_rows.append(row)
            coverage_of[(planner, fam)].append(row)

    def write_csv(name: str, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        with (outputs.dir / name).open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(rows)

    stat_header = [
        "planner",
        "family",
        "n",
        "metric",
        "count",
        "median",
        "mean",
        "q25",
        "q75",
        "ci_low",
        "ci_high",
    ]
    outputs.make(["waypoint_stats.csv"], lambda _d: write_csv("waypoint_stats.csv", stat_header, stat_rows))
    cov_header = ["planner", "family", "n", "episodes", "coverage", "ci_low", "ci_high", "expected"]
    outputs.make(["coverage.csv"], lambda _d: write_csv("coverage.csv", cov_header, coverage_rows))

    # Waypoints needed to reach the accuracy, per episode and metric
    acc_rows = []
    acc_of: dict[tuple[str, str, str], list[Any]] = {}
    needed: dict[tuple[str, str, str], list[float]] = defaultdict(list)
    first_hit: dict[int, float] = {}
    for e in eps:
        rows = sorted(per_episode[e["id"]], key=lambda r: r[2])
        for m in ("err", "R_exact", "R_relaxed"):
            hit = [
                int(r[2])
                for r in rows
                if int(r[2]) >= 1 and r[col[m]] is not None and r[col[m]] <= accuracy_m
            ]
            needed[(e["planner"], fam_of[e["id"]], m)].append(float(hit[0]) if hit else math.inf)
            if m == "R_exact":
                first_hit[e["id"]] = float(hit[0]) if hit else math.inf
    for (planner, fam, m), v in sorted(needed.items()):
        arr = np.asarray(v)
        reached = np.isfinite(arr)
        med = float(np.median(arr)) if reached.mean() >= 0.5 else math.inf
        row = [planner, labels[(planner, fam)], m, accuracy_m, len(arr), float(reached.mean()), med]
        acc_rows.append(row)
        acc_of[(planner, fam, m)] = row
    acc_header = [
        "planner",
        "family",
        "metric",
        "accuracy_m",
        "episodes",
        "fraction_reached",
        "median_waypoints",
    ]
    outputs.make(["accuracy.csv"], lambda _d: write_csv("accuracy.csv", acc_header, acc_rows))

    # Planning time per waypoint (n >= 1)
    timing = {}
    for planner, fam in groups:
        ms = [t for n in ns_of[(planner, fam)] if n >= 1 for t in values[(planner, fam, n)]["solve_ms"]]
        timing[(planner, fam)] = (
            (float(np.median(ms)), float(np.percentile(ms, 95))) if ms else (math.nan, math.nan)
        )

    finals = {}
    for planner, fam in groups:
        last = ns_of[(planner, fam)][-1]
        finals[(planner, fam)] = values[(planner, fam, last)]
    figures = outputs.make(
        ["fig_errors.png", "fig_final_boxplots.png", "fig_coverage.png"],
        lambda d: report_figures(d, groups, labels, stat_table, coverage_of, finals),
        "the figures",
    )
    board = leaderboard.standings(
        eps,
        fam_of,
        teleport,
        {g: stat_table[(*g, "R_exact")][max(stat_table[(*g, "R_exact")])] for g in groups},
        {g: (acc_of[(*g, "R_exact")][6], acc_of[(*g, "R_exact")][5]) for g in groups},
        first_hit,
        timing,
    )
    outputs.make(
        ["leaderboard.csv"],
        lambda _d: write_csv("leaderboard.csv", leaderboard.CSV_HEADER, leaderboard.csv_rows(board, labels)),
    )
    shown = _typical_tracks(eps, fam_of, per_episode, board)
    tracks = outputs.make(
        ["fig_trajectories.png"],
        lambda d: [typical_tracks_figure(d / "fig_trajectories.png", *shown).name] if shown else [],
        "the trajectory figure",
    )
    md = _markdown(
        db,
        eps,
        groups,
        labels,
        stat_table,
        coverage_of,
        acc_of,
        timing,
        accuracy_m,
        [*(figures or []), *(tracks or [])],
        counts,
        leaderboard.markdown(board, lambda g: _name(labels, g), teleport, accuracy_m) if teleport else [],
    )
    outputs.make(["report.md"], lambda d: (d / "report.md").write_text(md, encoding="utf-8"))
    return {
        "episodes": len(eps),
        "groups": len(groups),
        "files": sorted(p.name for p in outputs.dir.iterdir()),
        "empty_final": sum(g.empty_final for g in counts.values()),
        "outside_final": sum(g.outside_final for g in counts.values()),
    }


def _typical_tracks(eps, fam_of, per_episode, board) -> tuple[Any, ...] | None:
    """The trajectory figure's arguments, or None if no online planner has a final region.

    The best online planner of the first scenario (the leaderboard's order), on its episode
    nearest its median final radius, beside the orbit's (or the next online planner's) on the
    same target and noise.
    """

    def online(planner: str) -> bool:
        try:
            return not planner_class(planner).knows_target
        except Exception:
            return False

    rows = [r for r in board if online(r.group[0]) and r.finite]
    if not rows:
        return None
    best = rows[0].group
    same = [r.group for r in rows[1:] if leaderboard.same_scenario(r.group, best)]
    other = next((g for g in same if g[0] == "orbit"), same[0] if same else None)
    by_key = {(e["planner"], fam_of[e["id"]], leaderboard.pair_key(e)): e for e in eps}
    keys = [
        k
        for (p, f, k), e in by_key.items()
        if (p, f) == best and e["final_R_exact"] is not None and (other is None or (*other, k) in by_key)
    ]
    if not keys:
        return None
    median = rows[0].median_m
    key = min(keys, key=lambda k: (abs(by_key[(*best, k)]["final_R_exact"] - median), k))
    at = {name: 2 + i for i, name in enumerate(_WAYPOINT_READ)}  # rows: (episode, planner, *read)
    tracks = []
    for group in (best, other) if other else (best,):
        e = by_key[(*group, key)]
        rows_n = sorted(per_episode[e["id"]], key=lambda r: r[at["n"]])
        w = np.array([[r[at["x"]], r[at["y"]]] for r in rows_n], dtype=float)
        inner = np.array([0.0 if r[at["inner"]] is None else r[at["inner"]] for r in rows_n], dtype=float)
        outer = np.array(
            [math.inf if r[at["outer"]] is None else r[at["outer"]] for r in rows_n], dtype=float
        )
        final = e["final_R_exact"]
        title = f"{group[0]}: final R_exact = {final:.3g} m" if final is not None else f"{group[0]}: empty"
        tracks.append((group[0], title, w, ConfidenceRegion(w, inner, outer)))
    e = by_key[(*best, key)]
    target = np.array([e["target_x"], e["target_y"]], dtype=float)
    return tracks, target, tuple(e["params"]["area_m"])


def _name(labels: dict[tuple[str, str], str], group: tuple[str, str]) -> str:
    return f"{group[0]} ({labels[group]})" if labels[group] else group[0]


def _episodes_csv(eps: list[dict[str, Any]], path: Path) -> None:
    """``episodes.csv``: the contract's columns, sorted by planner, target, seed."""
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for e in sorted(eps, key=lambda e: (e["planner"], e["target_x"], e["target_y"], e["seed"])):
            w.writerow([_cell(e[c]) for c in CSV_COLUMNS])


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
    db, eps, groups, labels, stat_table, coverage_of, acc_of, timing, accuracy_m, figures, counts, board
) -> str:
    name = lambda p, f: _name(labels, (p, f))  # noqa: E731
    seeds = sorted({e["root_seed"] for e in eps})
    lines = [
        f"# Study report: `{db}`",
        "",
        f"{len(eps)} episodes. Medians with [25th, 75th percentile] and the 95% bootstrap interval of the "
        "median (percentile method, 2,000 resamples). Errors are true errors against the simulated target.",
        "",
        "Each row is one planner on one scenario family with one root seed and one set of settings; episodes "
        "that differ in any of these are never pooled, and the label in brackets says what differs. "
        f"Root seeds in the study: {', '.join(str(s) for s in seeds)}.",
        "",
        *board,
        *([""] if board else []),
        "## Empty regions and misses",
        "",
        "An empty region (intervals that do not intersect) has no radius: it is left out of the radius "
        "statistics, which then say over how many episodes they are. A region can also hold points and "
        "miss the target.",
        "",
        "| planner | episodes | S_n empty at some waypoint | S_N empty at the end | target outside S_N | "
        "empty waypoints |",
        "|---|---|---|---|---|---|",
    ]
    for p, f in groups:
        c = counts[(p, f)]
        lines.append(
            f"| {name(p, f)} | {c.episodes} | {c.empty_some} | {c.empty_final} | {c.outside_final} | "
            f"{c.empty_waypoints} of {c.waypoints} |"
        )
    lines += [
        "",
        "## Final waypoint",
        "",
        "| planner | episodes | error of p_proj (m) | 95% CI | exact R (m) | relaxed R (m) | ML error (m) | "
        "exact-centre error (m) | fallback waypoints |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def over(s: Summary, total: int) -> str:
        return "" if s.count >= total else f" (over {s.count})"

    for p, f in groups:
        last = max(stat_table[(p, f, "err")])
        total = counts[(p, f)].episodes
        e, rx, rr = (stat_table[(p, f, m)][last] for m in ("err", "R_exact", "R_relaxed"))
        ml, ec = stat_table[(p, f, "err_ml")][last], stat_table[(p, f, "err_exact")][last]
        lines.append(
            f"| {name(p, f)} | {total} | {_fmt(e.median)} [{_fmt(e.q25)}, {_fmt(e.q75)}]{over(e, total)} | "
            f"[{_fmt(e.ci_low)}, {_fmt(e.ci_high)}] | {_fmt(rx.median)} [{_fmt(rx.q25)}, {_fmt(rx.q75)}]"
            f"{over(rx, total)} | {_fmt(rr.median)} [{_fmt(rr.q25)}, {_fmt(rr.q75)}]{over(rr, total)} | "
            f"{_fmt(ml.median)}{over(ml, total)} | {_fmt(ec.median)}{over(ec, total)} | "
            f"{counts[(p, f)].fallbacks} |"
        )
    lines += [
        "",
        f"## Waypoints needed to reach {accuracy_m:g} m",
        "",
        "Median first waypoint n >= 1 at which the quantity is at most the accuracy ('never' unless more "
        "than half the episodes reach it), and the fraction of episodes that reach it. An empty region never "
        "reaches it.",
        "",
        "| planner | error of p_proj | exact R | relaxed R |",
        "|---|---|---|---|",
    ]
    for p, f in groups:
        cells = []
        for m in ("err", "R_exact", "R_relaxed"):
            r = acc_of[(p, f, m)]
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
    for p, f in groups:
        rows = coverage_of[(p, f)]
        last = max(r[2] for r in rows)
        for r in rows:
            if r[2] in (0, last):
                lines.append(
                    f"| {name(p, f)} | {r[2]} | {r[4]:.3f} | [{r[5]:.3f}, {r[6]:.3f}] | {r[7]:.3f} |"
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
    lines += [f"![{fig}]({fig})" for fig in figures] or ["(the figures could not be drawn)"]
    return "\n".join(lines) + "\n"
