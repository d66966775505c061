"""STUDY.md's numbers: copy a study's report into docs/, and check that STUDY.md says what it shows.

STUDY.md reads the default study (``uavloc sweep examples/study.toml``) and the held-out one
(``uavloc sweep examples/heldout.toml``). Its tables are generated between
``<!-- generated: NAME -->`` and ``<!-- end generated -->`` markers, and every number of its prose
must be one the committed copies show::

    uavloc sweep examples/study.toml --db results/study.db
    uavloc report results/study.db --out results/study
    uavloc sweep examples/heldout.toml --db results/heldout.db
    uavloc report results/heldout.db --out results/heldout
    python scripts/study_numbers.py --db results/study.db --report results/study --heldout results/heldout
    python scripts/study_numbers.py --check       # exit 1, naming what drifted

The first form copies ``report.md`` to ``docs/study_report.md`` (its figures to
``docs/figures/study_*.png``), the held-out ``leaderboard.csv`` to
``docs/study_heldout_leaderboard.csv``, writes ``docs/study_numbers.json`` (the numbers the prose
quotes that no table prints, each computed from the database or the report, with what it is),
and rewrites STUDY.md's generated tables. ``--check`` renders the tables again from the committed
copies, recomputes the numbers derived from the report, and fails on any table that differs or
any number of its prose, or of README.md's bullet on the study, that is in none of them
(``tests/test_docs_numbers.py`` runs it).
"""

from __future__ import annotations

import argparse
import csv
import difflib
import json
import math
import re
import shutil
import sys
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "STUDY.md"
REPORT = ROOT / "docs" / "study_report.md"
HELDOUT = ROOT / "docs" / "study_heldout_leaderboard.csv"
NUMBERS = ROOT / "docs" / "study_numbers.json"
FIGURES = ("fig_errors", "fig_final_boxplots", "fig_coverage", "fig_trajectories")
BLOCK = re.compile(r"(<!-- generated: (?P<name>[\w-]+) -->\n)(?P<body>.*?)(<!-- end generated -->)", re.S)
NUMBER = re.compile(r"(?<![\w.])\d[\d,]*(?:\.\d+)?%?")
#: Numbers the prose may state that are settings, not results: Table I (15 planned waypoints,
#: 18 regions, a 4 s hover, the orbit's 100 m radius), the study's size (200 targets, 9 planners,
#: 1,800 episodes, 3,000 planned waypoints of a planner), the held-out grid (h, alpha, M, 40
#: targets, root seed 77, 1,280 episodes), 95% intervals and 95th percentiles, and the 90 degrees
#: between the diagonals of a square.
SETTINGS = {
    "0.95", "0.999", "95", "95%", "100", "200", "1,800", "1,280", "3,000", "40", "60", "140", "11",
    "41", "77", "90",
}  # fmt: skip
SMALL = 20  # whole numbers up to this are counts of waypoints, steps, places or planners


def _g(x: float) -> str:
    return f"{x:.3g}"


def _pct(x: float) -> str:
    return f"{100 * x:.0f}%"


# ---- the report's tables ---------------------------------------------------------------------


def table(markdown: str, heading: str) -> list[list[str]]:
    """The rows (header first, separator dropped) of the first table under ``## heading``."""
    section = markdown.split(f"## {heading}\n", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in section.splitlines() if line.startswith("|")]
    return [[c.strip() for c in r.strip("|").split("|")] for r in rows if not set(r) <= set("|-")]


def leaderboard_block(report: str) -> str:
    """STUDY.md's leaderboard: the report's, the best planner in bold."""
    rows = table(report, "Leaderboard")
    lines = ["| " + " | ".join(rows[0]) + " |", "|" + "---|" * len(rows[0])]
    for i, r in enumerate(rows[1:]):
        cells = list(r)
        if i == 0:
            cells[0] = f"**{cells[0]}**"
            head, _, rest = cells[2].partition(" ")
            cells[2] = f"**{head}** {rest}".rstrip()
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ---- the held-out leaderboard ------------------------------------------------------------------

HELDOUT_PLANNERS = ("exact", "orbit", "crb", "oracle-ring")
ONLINE = ("exact", "orbit", "crb")


def _family(label: str) -> tuple[str, tuple[float, float, float]]:
    """``altitude_m=60.0, confidence=0.95, samples_per_waypoint=11`` -> a title and a sort key."""
    kv = dict(part.strip().split("=", 1) for part in label.split(","))
    h, a, m = float(kv["altitude_m"]), float(kv["confidence"]), float(kv["samples_per_waypoint"])
    return f"h = {h:g} m, alpha = {a:g}, M = {m:g}", (h, a, m)


def heldout_rows(path: Path) -> dict[str, dict[str, dict[str, str]]]:
    """The held-out leaderboard: scenario title -> planner -> its CSV row, in the grid's order."""
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    keyed: dict[tuple[float, float, float], tuple[str, dict[str, dict[str, str]]]] = {}
    for r in rows:
        title, key = _family(r["family"])
        keyed.setdefault(key, (title, {}))[1][r["planner"]] = r
    return {title: planners for _, (title, planners) in sorted(keyed.items())}


def heldout_block(path: Path) -> str:
    """STUDY.md's held-out table, from the held-out study's ``leaderboard.csv``."""
    head = [
        "scenario",
        *HELDOUT_PLANNERS,
        "exact x teleport",
        "exact wins vs orbit",
        "vs crb",
        "vs oracle-ring",
    ]
    head.append("exact step ms (p95)")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for title, by in heldout_rows(path).items():
        best = min(ONLINE, key=lambda p: float(by[p]["median_R_exact"]))
        cells = [title]
        for p in HELDOUT_PLANNERS:
            r = by[p]
            text = _g(float(r["median_R_exact"]))
            text = f"**{text}**" if p == best else text
            if int(r["finite"]) < int(r["episodes"]):
                text += f" ({r['finite']})"
            cells.append(text)
        e = by["exact"]
        cells.append(_g(float(e["ratio_to_teleport"])))
        cells += [_pct(float(e[f"wins_vs_{p}"])) for p in ("orbit", "crb", "oracle-ring")]
        cells.append(f"{_g(float(e['step_ms_median']))} ({_g(float(e['step_ms_p95']))})")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


# ---- numbers the prose quotes that no table prints --------------------------------------------


def report_numbers(report: str, heldout: Path) -> dict[str, dict[str, str]]:
    """Comparisons the prose draws from the tables, recomputed from the committed copies."""
    board = {r[0]: r for r in table(report, "Leaderboard")[1:]}
    final = {r[0]: r for r in table(report, "Final waypoint")[1:]}

    def median(p: str) -> float:
        return float(board[p][2].split()[0])

    def first(cell: str) -> float:
        return float(cell.split()[0])

    out = {
        "exact_below_orbit": (_pct(1 - median("exact") / median("orbit")), "exact's median below orbit's"),
        "exact_below_crb": (_pct(1 - median("exact") / median("crb")), "exact's median below crb's"),
        "exact_relaxed_over_exact": (
            f"{first(final['exact'][5]) / first(final['exact'][4]):.0f}",
            "exact's median relaxed radius over its median exact radius",
        ),
    }
    held = heldout_rows(heldout)
    for p in ("crb", "orbit", "oracle-ring"):
        wins = [float(by["exact"][f"wins_vs_{p}"]) for by in held.values()]
        out[f"heldout_wins_vs_{p}"] = (
            f"{100 * min(wins):.0f}-{100 * max(wins):.0f}%",
            f"the range over the held-out scenarios of exact's wins vs {p}",
        )
    for h in (60, 140):
        above = [
            float(by["orbit"]["median_R_exact"]) / float(by["exact"]["median_R_exact"]) - 1
            for title, by in held.items()
            if title.startswith(f"h = {h} m")
            and float(by["orbit"]["median_R_exact"]) > float(by["exact"]["median_R_exact"])
        ]
        out[f"heldout_orbit_above_h{h}"] = (
            f"{100 * min(above):.0f}-{100 * max(above):.0f}%",
            f"the range of the orbit's median above exact's at h = {h} m where it is above",
        )
    out.update(geometry_numbers())
    return {k: {"value": v, "what": w} for k, (v, w) in out.items()}


def geometry_numbers() -> dict[str, tuple[str, str]]:
    """What the scenarios imply: the best ground distances and the orbit's step around its circle."""
    import dataclasses

    from uavloc.planners.peers import OrbitSettings
    from uavloc.scenario import Scenario
    from uavloc.sensing import best_ground_distance_m

    paper = Scenario.paper()
    out = {"best_ring_table1": (f"{best_ground_distance_m(paper):.1f} m", "Table I's best ground distance")}
    for h in (60.0, 140.0):
        sc = dataclasses.replace(paper, altitude_m=h)
        out[f"best_ring_h{h:g}"] = (
            f"{best_ground_distance_m(sc):.0f} m",
            f"the best ground distance at h = {h:g} m",
        )
    r = OrbitSettings().radius_m
    step = math.degrees(2.0 * math.asin(min(1.0, paper.step_m / (2.0 * r))))
    out["orbit_step_deg"] = (f"{step:.0f} degree", "the orbit's angular step around its default circle")
    return out


def db_numbers(db: Path) -> dict[str, dict[str, str]]:
    """Numbers of the default study's database that the report does not print."""
    import numpy as np

    from uavloc.experiments.limits import first_ring_waypoint
    from uavloc.experiments.store import Store
    from uavloc.scenario import Scenario

    with Store(db, readonly=True) as store:
        episodes = store.episodes()
        waypoints = store.waypoint_rows()
        runs = store.query("SELECT written, wall_s FROM runs WHERE wall_s IS NOT NULL")
    by: dict[int, list] = {}
    for w in waypoints:
        by.setdefault(w.episode, []).append(w)
    for rows in by.values():
        rows.sort(key=lambda w: w.n)
    ring = {(e.target_x, e.target_y): first_ring_waypoint(Scenario.from_dict(e.params)) for e in episodes}

    def reached(e) -> int | None:
        return next((w.n for w in by[e.id] if w.n >= 1 and w.R_exact is not None and w.R_exact <= 1.0), None)

    exact = [e for e in episodes if e.planner == "exact"]
    after = np.array([reached(e) - ring[(e.target_x, e.target_y)] for e in exact if reached(e) is not None])
    out: dict[str, tuple[str, str]] = {
        "ring_steps_median": (
            f"{np.median(list(ring.values())):.0f}",
            "median over targets of the first waypoint that can lie on the best ring",
        ),
        "exact_one_after_ring": (
            f"{100 * np.mean(after <= 1):.1f}%",
            "share of exact's episodes reaching 1 m that do so at most one waypoint after the ring",
        ),
    }
    walls = {
        p: float(np.median([e.wall_s for e in episodes if e.planner == p]))
        for p in {e.planner for e in episodes}
    }
    for p, s in walls.items():
        out[f"episode_s_{p}"] = (f"{s:.3g}", f"{p}'s median episode time, s (sweep --dry-run's reference)")
    fast, slow = min(walls, key=walls.get), max(walls, key=walls.get)
    out["episode_s_fastest"] = (f"{walls[fast]:.2g} s ({fast})", "the smallest median episode time, one core")
    out["episode_s_slowest"] = (f"{walls[slow]:.2g} s ({slow})", "the largest median episode time, one core")
    written = sum(r[0] for r in runs)
    wall = sum(r[1] for r in runs)
    out["episodes_per_s"] = (f"{written / wall:.1f}", "episodes written per second of the sweep's wall time")
    out["sweep_wall_s"] = (f"{wall:.0f} s", "the sweep's wall time")
    for planner in ("alg1", "baseline1"):
        fell = after_empty = 0
        for e in episodes:
            if e.planner != planner:
                continue
            rows = by[e.id]
            for i, w in enumerate(rows):
                if str(w.status).startswith("fallback"):
                    fell += 1
                    after_empty += bool(rows[i - 1].empty)
        out[f"{planner}_fallbacks"] = (str(fell), f"{planner}'s fallback waypoints")
        out[f"{planner}_fallbacks_after_empty"] = (
            str(after_empty),
            f"{planner}'s fallback waypoints whose previous region was empty",
        )
    typical = _typical(episodes)
    if typical is not None:
        out["typical_orbit_R"] = (f"{typical:.3g} m", "the orbit's final radius on the typical exact episode")
    return {k: {"value": v, "what": w} for k, (v, w) in out.items()}


def _typical(episodes: Iterable) -> float | None:
    """The orbit's final radius on the exact episode nearest exact's median (the figure's choice)."""
    import numpy as np

    exact = [e for e in episodes if e.planner == "exact" and e.final_R_exact is not None]
    orbit = {(e.target_x, e.target_y): e for e in episodes if e.planner == "orbit"}
    if not exact:
        return None
    median = float(np.median([e.final_R_exact for e in exact]))
    paired = [e for e in exact if (e.target_x, e.target_y) in orbit]
    e = min(paired, key=lambda e: abs(e.final_R_exact - median))
    r = orbit[(e.target_x, e.target_y)].final_R_exact
    return None if r is None else float(r)


# ---- copy and check ----------------------------------------------------------------------------


def copy_report(report_dir: Path, heldout_dir: Path, name: str) -> None:
    """Copy the reports' files into docs/ (the figures renamed, the links pointing at them)."""
    text = (report_dir / "report.md").read_text(encoding="utf-8")
    text = re.sub(r"^# Study report: `[^`]*`", f"# Study report: `{name}`", text, count=1, flags=re.M)
    for fig in FIGURES:
        study = fig.replace("fig_", "study_")
        text = text.replace(f"]({fig}.png)", f"](figures/{study}.png)")
        shutil.copyfile(report_dir / f"{fig}.png", ROOT / "docs" / "figures" / f"{study}.png")
    REPORT.write_text(text, encoding="utf-8")
    shutil.copyfile(heldout_dir / "leaderboard.csv", HELDOUT)


def prose_numbers(text: str) -> list[str]:
    """The numbers of STUDY.md outside code, generated tables, links and markers."""
    text = BLOCK.sub("", text)
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`]*`", "", text)
    text = re.sub(r"!\[[^\]]*\]\([^)]*\)", "", text)
    text = re.sub(r"<!--.*?-->", "", text)
    return [m.group(0).rstrip(",") for m in NUMBER.finditer(text)]


def allowed(report: str, tables: Iterable[str], numbers: dict) -> set[str]:
    """Every number a committed copy shows, as its text and (for a % or an 'N s') its parts."""
    found = set(SETTINGS)
    for text in (report, *tables, *(v["value"] for v in numbers.values())):
        found.update(m.group(0) for m in NUMBER.finditer(text))
    return found


def check(numbers: dict) -> list[str]:
    """What drifted: tables that differ from a fresh rendering, numbers no copy shows."""
    report = REPORT.read_text(encoding="utf-8")
    study = STUDY.read_text(encoding="utf-8")
    blocks = {"leaderboard": leaderboard_block(report), "heldout": heldout_block(HELDOUT)}
    problems = []
    present = {m.group("name"): m.group("body") for m in BLOCK.finditer(study)}
    for name, body in blocks.items():
        if name not in present:
            problems.append(f"STUDY.md lacks the generated block {name!r}")
        elif present[name] != body:
            diff = difflib.unified_diff(
                present[name].splitlines(), body.splitlines(), name, "rendered", lineterm=""
            )
            problems.append(f"STUDY.md's {name} table differs from the committed copy:\n" + "\n".join(diff))
    fresh = report_numbers(report, HELDOUT)
    for key, item in fresh.items():
        if numbers.get(key, {}).get("value") != item["value"]:
            problems.append(f"docs/study_numbers.json's {key} is not {item['value']!r} ({item['what']})")
    ok = allowed(report, blocks.values(), numbers)
    for doc, text in (("STUDY.md", study), ("README.md", readme_claim())):
        for n in prose_numbers(text):
            if n not in ok and not (n.isdigit() and int(n) <= SMALL):
                problems.append(f"{doc} states {n}, which no committed copy of the study shows")
    return problems


def readme_claim() -> str:
    """README.md's summary of the default study: its bullet on the ``exact`` planner."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    start = text.index("- **`exact`, the recommended online planner**")
    return text[start : text.index("\n- ", start)]


def main(argv: list[str] | None = None) -> int:
    """Copy (with ``--report``) or check; return the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write; exit 1 on drift")
    parser.add_argument("--db", type=Path, help="the default study's database")
    parser.add_argument("--report", type=Path, help="its report directory (uavloc report --out)")
    parser.add_argument("--heldout", type=Path, help="the held-out study's report directory")
    parser.add_argument("--name", default="results/study.db", help="the database as the copy names it")
    args = parser.parse_args(argv)
    if args.check:
        numbers = json.loads(NUMBERS.read_text(encoding="utf-8"))
        if args.db is not None:
            numbers.update(db_numbers(args.db))
        problems = check(numbers)
        for p in problems:
            print(p, file=sys.stderr)
        if problems:
            print("STUDY.md drifted; see python scripts/study_numbers.py --help", file=sys.stderr)
            return 1
        print("STUDY.md's tables and numbers are the committed study's", file=sys.stderr)
        return 0
    if args.db is None or args.report is None or args.heldout is None:
        parser.error("give --db, --report and --heldout (or --check)")
    copy_report(args.report, args.heldout, args.name)
    report = REPORT.read_text(encoding="utf-8")
    numbers = {**db_numbers(args.db), **report_numbers(report, HELDOUT)}
    NUMBERS.write_text(json.dumps(numbers, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    blocks = {"leaderboard": leaderboard_block(report), "heldout": heldout_block(HELDOUT)}
    study = BLOCK.sub(
        lambda m: m.group(1) + blocks.get(m.group("name"), m.group("body")) + m.group(4),
        STUDY.read_text(encoding="utf-8"),
    )
    STUDY.write_text(study, encoding="utf-8")
    print(
        f"wrote {REPORT.relative_to(ROOT)}, docs/figures/study_*.png, {HELDOUT.relative_to(ROOT)}, "
        f"{NUMBERS.relative_to(ROOT)} and STUDY.md's tables",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
