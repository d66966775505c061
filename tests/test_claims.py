"""Empty regions in the claims, the seed statistics and the report: counted, left out, and said.

Scenarios where empty regions are common (confidence 0.8, M = 5 samples) over several seed
windows; each test recomputes the counts from the CSV or the database and finds them in the text.
"""

import csv
import json
import math
import re
import sqlite3

import numpy as np
import pytest

from conftest import sweep_args
from uavloc.experiments.claims import (
    best_share,
    claims_markdown,
    empty_counts,
    error_vs_radius,
    stall_and_decay,
    steepest_drop,
)
from uavloc.experiments.config import parse_config
from uavloc.experiments.reproduce import final_statistics, seed_statistics
from uavloc.interfaces.cli import main
from uavloc.scenario import Scenario

LOW = """
[scenario]
num_waypoints = {n}
confidence = {alpha}
samples_per_waypoint = {m}

[mission]
estimator = "exact"
score_ml = false
"""
SCHEMES = ("baseline1", "alg1", "alg2", "baseline2")


def _rows(path):
    out = []
    for r in csv.DictReader(path.open()):
        out.append(
            {
                **r,
                "seed": int(r["seed"]),
                "n": int(r["n"]),
                **{k: float(r[k]) for k in ("x", "y", "R_relaxed", "R_exact", "err", "solve_ms")},
                "covered": int(r["covered"]),
            }
        )
    return out


def _table(md, heading):
    """The rows of the Markdown table under ``heading``: first cell -> the other cells."""
    part = md.split(heading, 1)[1]
    rows = {}
    header = True
    for line in part.splitlines():
        if line.startswith("|---"):
            header = False
        elif line.startswith("|") and not header:
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.setdefault(cells[0], cells[1:])
        elif rows and not line.startswith("|"):
            break
    return rows


def _synthetic_rows(values):
    """seeds.csv rows for one waypoint sequence per (scheme, seed): values[scheme][seed] = [R_exact...]."""
    rows = []
    for scheme, per_seed in values.items():
        for seed, radii in per_seed.items():
            for n, r in enumerate(radii):
                rows.append(
                    {
                        "scheme": scheme,
                        "seed": seed,
                        "n": n - 2,
                        "x": float(n),
                        "y": 0.0,
                        "R_relaxed": 2 * r,
                        "R_exact": r,
                        "err": 1.0,
                        "covered": int(not math.isnan(r)),
                        "solve_ms": 1.0,
                    }
                )
    return rows


def test_all_online_schemes_empty_at_the_end_is_counted_not_a_crash():
    nan = math.nan
    radii = [9.0, 8.0, 7.0, 6.0, 5.0, 4.0, 3.0, 2.5, 2.0, 1.9, 1.8, 1.7, 1.6, 1.5, 1.4, 1.3, 1.2, 1.1]
    gone = [*radii[:10], nan, nan, 1.0, nan, nan, nan, nan, nan]
    values = {s: {1: radii, 2: gone, 3: [nan] * len(radii)} for s in ("alg1", "alg2", "baseline2")}
    rows = _synthetic_rows(values)
    md = claims_markdown(rows, Scenario.paper(), [1, 2, 3])
    empty = _table(md, "## Empty regions and misses")
    for s in ("alg1", "alg2", "baseline2"):
        # seeds, empty at some waypoint, empty at the end, outside, empty waypoints
        assert empty[s] == ["3", "2", "2", "2", f"{7 + 18} of {3 * 18}"]
    # equal radii everywhere: a tie is no win
    assert "in 0% of the 1 seeds where each has one (2 of 3 left out: an empty final region)" in md
    finals = _table(md, "## 2.")
    assert finals["alg1"][1].endswith("(1 of 3 seeds)") and finals["alg1"][3] == "0.33 (1 of 3)"
    share, ranked, total = best_share({s: [1.0, nan, nan] for s in ("a", "b")}, ("a", "b"), "a")
    assert (share, ranked, total) == (0.0, 1, 3)  # a tie
    assert best_share({"a": [1.0, 2.0, 3.0], "b": [1.5, 2.0, 2.5]}, ("a", "b"), "a") == (1 / 3, 3, 3)
    assert best_share({"a": [nan], "b": [nan]}, ("a", "b"), "a")[1] == 0
    # every seed empty at the end: no ranking, and the text says why
    md = claims_markdown(
        _synthetic_rows({s: {1: gone, 2: gone} for s in ("alg1", "alg2")}), Scenario.paper(), [1, 2]
    )
    assert "No seed has a final exact radius for every one of alg1, alg2" in md
    # the per-seed measures skip undefined values instead of producing NaN or raising
    assert stall_and_decay(rows, "alg1", "R_exact", (0, 4), (4, 12))["decay_per_wp"] == pytest.approx(
        [(radii[14] / radii[6]) ** (1 / 8)]
    )
    assert all(np.isfinite(steepest_drop(rows, "alg1", "R_exact")["decay_per_wp"]))
    ratios = error_vs_radius(rows, "alg1", 7)
    # n >= 7 is 9 waypoints per seed; seed 1 has 9 radii there, seed 2 two, seed 3 none
    assert len(ratios["err"]) == 3 * 9 and len(ratios["err_over_exact"]) == 9 + 2
    stats = final_statistics(rows, ("alg1",))["alg1"]
    assert stats["R_exact"]["count"] == 1 and stats["R_exact"]["median"] == radii[-1]
    none = final_statistics(_synthetic_rows({"alg1": {1: [math.nan] * 3}}), ("alg1",))["alg1"]
    assert none["R_exact"] == {"q25": None, "median": None, "q75": None, "count": 0}
    assert stats["empty"] == 2 and stats["outside"] == 2
    n_values, q = seed_statistics(rows, ("alg1",))
    assert len(n_values) == 18 and q["alg1"]["R_exact"][1, -1] == radii[-1]  # the one seed with a value
    assert q["alg1"]["R_exact"][1, 0] == 9.0  # seeds 1 and 2 (seed 3 is empty throughout)
    _, q = seed_statistics(_synthetic_rows({"alg1": {1: [math.nan] * 3}}), ("alg1",))
    assert np.isnan(q["alg1"]["R_exact"]).all()


@pytest.mark.slow
@pytest.mark.parametrize(("alpha", "m", "first"), [(0.8, 5, 1), (0.8, 5, 40), (0.9, 5, 300), (0.8, 8, 77)])
def test_reproduce_seed_windows_with_many_empty_regions(tmp_path, capsys, alpha, m, first):
    cfg = tmp_path / "low.toml"
    cfg.write_text(LOW.format(n=5, alpha=alpha, m=m))
    out = tmp_path / "out"
    seeds = 6
    code = main(
        [
            "reproduce",
            "--config",
            str(cfg),
            "--seed",
            str(first),
            "--seeds",
            str(seeds),
            "--workers",
            "1",
            "--out",
            str(out),
        ]
    )
    assert code == 0, capsys.readouterr().err
    rows = _rows(out / "seeds.csv")
    md = (out / "claims.md").read_text()
    assert md.startswith(f"# Sec. V claims over {seeds} seeds ({first}..{first + seeds - 1})")
    empty = _table(md, "## Empty regions and misses")
    finals = _table(md, "## 2.")
    summary = json.loads((out / "summary.json").read_text())["seeds"]["final"]
    total_empty = 0
    for s in SCHEMES:
        mine = [r for r in rows if r["scheme"] == s]
        last = max(r["n"] for r in mine)
        by_seed = {}
        for r in mine:
            by_seed.setdefault(r["seed"], []).append(r)
        some = sum(any(math.isnan(r["R_exact"]) for r in rs) for rs in by_seed.values())
        final_empty = sum(math.isnan(r["R_exact"]) for r in mine if r["n"] == last)
        outside = sum(not r["covered"] for r in mine if r["n"] == last)
        waypoints_empty = sum(math.isnan(r["R_exact"]) for r in mine)
        total_empty += waypoints_empty
        assert empty[s] == [
            str(seeds),
            str(some),
            str(final_empty),
            str(outside),
            f"{waypoints_empty} of {len(mine)}",
        ]
        assert empty_counts(rows, s)["empty_final"] == final_empty
        # the final exact radius is a median over the non-empty final regions, and says so
        cell = finals[s][1]
        if final_empty:
            assert cell.endswith(f"({seeds - final_empty} of {seeds} seeds)"), cell
        else:
            assert "seeds)" not in cell
        inside = seeds - outside
        assert finals[s][3] == f"{inside / seeds:.2f} ({inside} of {seeds})"
        assert summary[s]["empty"] == final_empty and summary[s]["outside"] == outside
        assert summary[s]["R_exact"]["count"] == seeds - final_empty
        finite = [r["R_exact"] for r in mine if r["n"] == last and not math.isnan(r["R_exact"])]
        if finite:
            assert summary[s]["R_exact"]["median"] == pytest.approx(np.median(finite), abs=1e-4)
    assert total_empty > 0, "the scenario was chosen so that empty regions occur"
    # the online ranking counts only seeds where every online scheme has a final radius
    last = max(r["n"] for r in rows)
    defined = [
        sd
        for sd in range(first, first + seeds)
        if all(
            not math.isnan(r["R_exact"])
            for r in rows
            if r["seed"] == sd and r["n"] == last and r["scheme"] in ("alg1", "alg2", "baseline2")
        )
    ]
    if defined:
        assert f"of the {len(defined)} seeds where each has one" in md
    else:
        assert "No seed has a final exact radius" in md
    for name in ("waypoints.csv", "fig5_seeds.png", "fig2_region.png", "fig4_errors.png"):
        assert (out / name).stat().st_size > 500


@pytest.mark.slow
def test_report_counts_empty_regions_and_misses(tmp_path, capsys):
    cfg = tmp_path / "low.toml"
    cfg.write_text(
        LOW.format(n=3, alpha=0.8, m=5)
        + '\n[sweep]\nplanners = ["orbit", "baseline2"]\ntargets = 6\nseeds = 3\nseed = 11\n'
    )
    db = tmp_path / "low.db"
    assert main(["sweep", str(cfg), "--db", str(db), "--workers", "1"]) == 0
    out = tmp_path / "rep"
    assert main(["report", str(db), "--out", str(out)]) == 0, capsys.readouterr().err
    md = (out / "report.md").read_text()
    empty = _table(md, "## Empty regions and misses")
    final = _table(md, "## Final waypoint")
    conn = sqlite3.connect(db)
    seen_empty = 0
    for planner in ("orbit", "baseline2"):
        eps = conn.execute(
            "SELECT id, final_R_exact, covered FROM episodes WHERE planner = ?", (planner,)
        ).fetchall()
        some = sum(
            conn.execute("SELECT MAX(empty) FROM waypoints WHERE episode = ?", (e[0],)).fetchone()[0]
            for e in eps
        )
        wp_empty, wp_all = conn.execute(
            "SELECT SUM(w.empty), COUNT(*) FROM waypoints w JOIN episodes e ON e.id = w.episode"
            " WHERE e.planner = ?",
            (planner,),
        ).fetchone()
        final_empty = sum(e[1] is None for e in eps)
        outside = sum(not e[2] for e in eps)
        seen_empty += wp_empty
        assert empty[planner] == [
            str(len(eps)),
            str(some),
            str(final_empty),
            str(outside),
            f"{wp_empty} of {wp_all}",
        ]
        exact = final[planner][3]
        assert exact.endswith(f"(over {len(eps) - final_empty})") == (final_empty > 0), exact
        stats = {
            (r["metric"], int(r["n"])): r
            for r in csv.DictReader((out / "waypoint_stats.csv").open())
            if r["planner"] == planner
        }
        assert int(stats[("R_exact", 3)]["count"]) == len(eps) - final_empty
    assert seen_empty > 0
    assert (out / "fig_final_boxplots.png").stat().st_size > 500


def test_report_never_pools_root_seeds_or_settings(tmp_path, capsys):
    db = tmp_path / "mixed.db"
    base = sweep_args(db, seeds=2, workers=1)
    short = tmp_path / "short.toml"
    short.write_text("[scenario]\nnum_waypoints = 2\n[mission]\nscore_ml = false\n")
    other = tmp_path / "other.toml"
    other.write_text(
        "[scenario]\nnum_waypoints = 2\n[mission]\nscore_ml = false\n[planners.orbit]\nradius_m = 60.0\n"
    )
    assert main([*base, str(short), "--seed", "1"]) == 0
    assert main([*base, str(short), "--seed", "2"]) == 0
    assert main([*base, str(other), "--seed", "1"]) == 0
    out = tmp_path / "rep"
    assert main(["report", str(db), "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    rows = _table(md, "## Final waypoint")
    labels = sorted(rows)
    assert len(labels) == 3 and all(rows[k][0] == "2" for k in labels), rows
    assert any("root_seed=2" in k for k in labels) and any("radius_m=60.0" in k for k in labels)
    assert any("radius_m=default" in k for k in labels)
    assert "Root seeds in the study: 1, 2." in md
    coverage = list(csv.DictReader((out / "coverage.csv").open()))
    assert {r["episodes"] for r in coverage} == {"2"}
    assert len({r["family"] for r in coverage}) == 3


def test_config_of_low_confidence_is_valid():
    cfg = parse_config(
        {"scenario": {"num_waypoints": 5, "confidence": 0.8, "samples_per_waypoint": 5}, "mission": {}}
    )
    assert cfg.scenario.expected_coverage == pytest.approx(0.8**8)


def test_counts_text_uses_one_form():
    # The helper that every statistic uses states 'k of n' only when values were left out.
    from uavloc.experiments.claims import _q

    assert _q([1.0, 2.0, 3.0]) == "2 [1.5, 2.5]"
    assert _q([1.0, math.nan, 3.0], 3) == "2 [1.5, 2.5] (2 of 3 seeds)"
    assert _q([math.nan], 1) == "n/a (0 of 1 seeds)"
    assert re.fullmatch(r"n/a \(0 of 4 waypoints\)", _q([], 4, "waypoints"))
