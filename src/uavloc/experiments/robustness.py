"""The robustness study (``ROBUSTNESS.md``): the guarantee under NLoS bias and heavy-tailed noise.

Every cell is one scenario (Table I, or the held-out scenario below) with one error model, one
region option and one planner, flown on the same random targets through the sweep machinery
(:func:`uavloc.experiments.sweep.run_sweep`, one SQLite store, resumable). Run it with::

    python -m uavloc.experiments.robustness run --db robustness.db --targets 200
    python -m uavloc.experiments.robustness render --db robustness.db --out . --force

``run`` flies the cells in stages of targets (3, 10, 25, 50, 100, ... up to ``--targets``): a sweep
of ``T`` random targets draws the first targets of a larger one, so each stage resumes the last
and a study stopped early is complete for the targets it reached. ``render`` writes
``robustness_episodes.csv`` (one row per episode), ``robustness.csv`` (one row per cell) and
``ROBUSTNESS.md`` (from ``robustness.csv`` alone: :func:`render_markdown`).
"""

from __future__ import annotations

import argparse
import csv
import io
import math
import sys
from collections import defaultdict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uavloc.experiments.config import RunConfig
from uavloc.experiments.statistics import wilson
from uavloc.experiments.store import Store
from uavloc.experiments.sweep import SweepSpec, run_sweep
from uavloc.scenario import Scenario
from uavloc.session.settings import MissionSettings

#: The two scenarios: Table I, and one the methods were not developed on (another altitude,
#: sample count and level).
SCENARIOS: dict[str, dict[str, Any]] = {
    "table1": {},
    "heldout": {"altitude_m": 150.0, "samples_per_waypoint": 21, "confidence": 0.95},
}

#: The error models: name -> scenario fields.
ERROR_MODELS: dict[str, dict[str, Any]] = {
    "LoS": {},
    "t3": {"noise_dof": 3.0},
    **{
        f"NLoS {p:g} / {b:g} m": {"nlos_probability": p, "nlos_bias_mean_m": b}
        for p in (0.05, 0.1, 0.2, 0.3)
        for b in (10.0, 50.0)
    },
}

PLANNERS = ("orbit", "exact")
ROOT_SEED = 1
STAGES = (3, 10, 25, 50, 100, 200)


def options(nlos_probability: float) -> dict[str, dict[str, Any]]:
    """The region options of one error model: name -> ``[mission]`` settings.

    ``miss_rate_bound`` is set to the true NLoS rate and to twice it; with no NLoS both are 0,
    the paper's region with the robust estimate, so they are left out there.
    """
    out: dict[str, dict[str, Any]] = {
        "paper": {},
        "median": {"interval": "median"},
        "tolerate 1": {"tolerate": 1},
        "tolerate 2": {"tolerate": 2},
        "tolerate 3": {"tolerate": 3},
    }
    if nlos_probability > 0:
        out["bound = rate"] = {"miss_rate_bound": nlos_probability}
        out["bound = 2 rate"] = {"miss_rate_bound": min(2 * nlos_probability, 0.99)}
    return out


@dataclass(frozen=True)
class Cell:
    """One cell of the study: scenario, error model, region option, planner."""

    scenario: str
    errors: str
    option: str
    planner: str

    def config(self) -> RunConfig:
        """The run configuration of the cell (its planner is the sweep's)."""
        fields = {**SCENARIOS[self.scenario], **ERROR_MODELS[self.errors]}
        return RunConfig(Scenario.paper().replace(**fields), MissionSettings(**self.mission))

    @property
    def mission(self) -> dict[str, Any]:
        """The cell's ``[mission]`` settings."""
        p = ERROR_MODELS[self.errors].get("nlos_probability", 0.0)
        return options(p)[self.option]


def cells(planners: Sequence[str] = PLANNERS) -> Iterator[Cell]:
    """Every cell, planners innermost."""
    for scenario in SCENARIOS:
        for errors, fields in ERROR_MODELS.items():
            for option in options(fields.get("nlos_probability", 0.0)):
                for planner in planners:
                    yield Cell(scenario, errors, option, planner)


def run(db: Path, targets: int, planners: Sequence[str] = PLANNERS, workers: int = 1) -> None:
    """Fly every cell on ``targets`` random targets, in stages (resumes what is stored)."""
    stages = [t for t in STAGES if t < targets] + [targets]
    with Store(db) as store:
        for stage in stages:
            for planner in planners:  # the fast planner first: every cell has data early
                for cell in cells((planner,)):
                    spec = SweepSpec(planners=(planner,), targets=stage, seeds=1, seed=ROOT_SEED)
                    report = run_sweep(store, cell.config(), spec, workers=workers)
                    if report.written:
                        print(f"{stage:4d} targets  {cell}: +{report.written}", flush=True)
                    if report.interrupted:
                        return


# --------------------------------------------------------------------------- aggregation
EPISODE_HEADER = ("scenario", "errors", "option", "planner", "target_x", "target_y", "covered", "empty",
                  "R_exact", "err", "misses")  # fmt: skip
CELL_HEADER = ("scenario", "errors", "option", "planner", "episodes", "coverage", "ci_low", "ci_high",
               "stated", "assumption_holds", "median_R_exact", "median_err", "empty",
               "median_misses")  # fmt: skip


def _cell_of(scenario: Scenario, mission: dict[str, Any], planner: str) -> Cell | None:
    """The study cell an episode belongs to (None if it is not one of the study's)."""
    for cell in cells((planner,)):
        if cell.mission == mission and cell.config().scenario.replace(target_m=scenario.target_m) == scenario:
            return cell
    return None


def episode_rows(db: Path) -> list[list[Any]]:
    """One row per stored episode of the study (``EPISODE_HEADER``), in cell order."""
    with Store(db, readonly=True) as store, store.snapshot() as snap:
        episodes = snap.episodes()
    lookup: dict[tuple[str, str, str], Cell | None] = {}
    rows = []
    for e in episodes:
        mission = e.settings.get("mission", {})
        key = (e.scenario, repr(sorted(mission.items())), e.planner)
        sc = Scenario.from_dict(e.params)
        if key not in lookup:
            lookup[key] = _cell_of(sc, {k: v for k, v in mission.items() if k in _ROBUST_KEYS}, e.planner)
        cell = lookup[key]
        if cell is None:
            continue
        q = MissionSettings(**mission).misses_for(sc, sc.num_annuli)
        r = math.nan if e.final_R_exact is None else e.final_R_exact
        err = math.nan if e.final_err is None else e.final_err
        rows.append([cell.scenario, cell.errors, cell.option, cell.planner, e.target_x, e.target_y,
                     int(e.covered), int(not math.isfinite(r)), r, err, q])  # fmt: skip
    order = {c: i for i, c in enumerate(cells())}
    rows.sort(key=lambda row: (order[Cell(*row[:4])], row[4], row[5]))
    return rows


_ROBUST_KEYS = ("interval", "tolerate", "miss_rate_bound")


def assumption_holds(cell: Cell) -> bool:
    """Whether the cell's coverage statement is claimed: its assumptions hold in its error model.

    The statement assumes a per-interval miss probability of at most ``(1 - level) + e``: the
    NLoS rate must be at most ``e`` (0 unless ``miss_rate_bound`` is set), and the t interval
    needs Gaussian noise (the median interval holds for any noise of median zero).
    """
    model = ERROR_MODELS[cell.errors]
    e = cell.mission.get("miss_rate_bound", 0.0)
    gaussian = "noise_dof" not in model
    return model.get("nlos_probability", 0.0) <= e and (gaussian or cell.mission.get("interval") == "median")


def cell_rows(episodes: Sequence[Sequence[Any]]) -> list[list[Any]]:
    """One row per cell (``CELL_HEADER``) from the episode rows."""
    groups: dict[Cell, list[Sequence[Any]]] = defaultdict(list)
    for row in episodes:
        groups[Cell(*row[:4])].append(row)
    out = []
    for cell, rows in groups.items():
        covered = sum(int(r[6]) for r in rows)
        low, high = wilson(covered, len(rows))
        config = cell.config()
        sc = config.scenario
        stated = config.mission.coverage(sc, sc.num_annuli)
        radii = [float(r[8]) for r in rows if not int(r[7])]
        out.append([
            cell.scenario, cell.errors, cell.option, cell.planner, len(rows), covered / len(rows), low, high,
            stated, int(assumption_holds(cell)), float(np.median(radii)) if radii else math.nan,
            float(np.median([float(r[9]) for r in rows])), sum(int(r[7]) for r in rows),
            float(np.median([int(r[10]) for r in rows])),
        ])  # fmt: skip
    return out


def _csv_text(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in rows:
        writer.writerow([repr(v) if isinstance(v, float) else v for v in row])
    return buf.getvalue()


def read_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a CSV file as dictionaries."""
    with path.open(newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


# --------------------------------------------------------------------------- rendering
def _f(value: str, digits: int = 3) -> str:
    x = float(value)
    return "-" if not math.isfinite(x) else f"{x:.{digits}f}"


def restoring_option(group: Sequence[dict[str, str]]) -> dict[str, str] | None:
    """The option that restores the paper's promise in one scenario, error model and planner.

    ``group`` holds that cell's rows (one per option, ``"paper"`` among them). An option restores
    the promise when its own coverage statement is claimed (:func:`assumption_holds`) and not
    refuted (the Wilson interval reaches it), and its measured coverage reaches the coverage the
    paper's region states (``level^K``, within the Wilson interval); of those, the one with the
    smallest median final radius. None if no option does, or if there is no paper row.
    """
    paper = next((r for r in group if r["option"] == "paper"), None)
    if paper is None:
        return None
    nominal = float(paper["stated"])
    ok = [
        r
        for r in group
        if r["option"] != "paper"
        and r["assumption_holds"] == "1"
        and float(r["ci_high"]) >= float(r["stated"])
        and float(r["ci_high"]) >= nominal
        and math.isfinite(float(r["median_R_exact"]))
    ]
    return min(ok, key=lambda r: float(r["median_R_exact"]), default=None)


def _findings(rows: Sequence[dict[str, str]]) -> list[str]:
    """The table of where the paper's guarantee fails, which option restores it, at what radius."""
    lines = [
        "",
        "## Where the paper's guarantee fails, and what restores it",
        "",
        "Per scenario, planner and error model: the paper's region (`paper`) with its measured coverage",
        "beside the coverage it states; *fails* when the Wilson interval lies below the statement. The",
        "option shown restores it: its own statement's assumptions hold and the measurement does not",
        "refute it, and its measured coverage reaches the paper's stated one; of those, the smallest",
        "median final radius (`restoring_option`). *Radius cost*: that median over the paper's (- when",
        "every final region of the paper's was empty).",
        "",
        "| scenario | planner | errors | n | paper: coverage [95% CI] | stated | paper | restored by "
        "| its coverage [95% CI] | its stated | radius cost |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str, str], list[dict[str, str]]] = defaultdict(list)
    for r in rows:
        groups[(r["scenario"], r["planner"], r["errors"])].append(r)
    for (scenario, planner, errors), group in groups.items():
        paper = next((r for r in group if r["option"] == "paper"), None)
        if paper is None:
            continue
        fails = float(paper["ci_high"]) < float(paper["stated"])
        best = restoring_option(group) if fails else None
        cost = (
            float(best["median_R_exact"]) / float(paper["median_R_exact"])
            if best is not None and float(paper["median_R_exact"]) > 0
            else math.nan
        )
        lines.append(
            f"| {scenario} | `{planner}` | {errors} | {paper['episodes']} | {_f(paper['coverage'])} "
            f"[{_f(paper['ci_low'])}, {_f(paper['ci_high'])}] | {_f(paper['stated'])} | "
            f"{'fails' if fails else 'holds'} | "
            + (
                f"{best['option']} | {_f(best['coverage'])} [{_f(best['ci_low'])}, {_f(best['ci_high'])}] | "
                f"{_f(best['stated'])} | {_f(str(cost), 2) + 'x' if math.isfinite(cost) else '-'} |"
                if best is not None
                else ("none | - | - | - |" if fails else "- | - | - | - |")
            )
        )
    return lines


def render_markdown(rows: Sequence[dict[str, str]], targets_planned: int = 200) -> str:
    """``ROBUSTNESS.md`` from the rows of ``robustness.csv`` (a pure function of them)."""
    counts = sorted({int(r["episodes"]) for r in rows})
    by_planner = {p: sorted({int(r["episodes"]) for r in rows if r["planner"] == p}) for p in PLANNERS}
    held = [r for r in rows if r["assumption_holds"] == "1"]
    fails = [r for r in held if float(r["ci_high"]) < float(r["stated"])]
    lines = [
        "# Robustness: the guarantee under NLoS bias and heavy-tailed noise",
        "",
        "Generated by `python -m uavloc.experiments.robustness run --db robustness.db --targets 200`",
        "(resumable) then `python -m uavloc.experiments.robustness render --db robustness.db --out .",
        "--force`, which writes `robustness_episodes.csv`, `robustness.csv` and this file (rendered from",
        "`robustness.csv` alone; `tests/test_robustness_study.py` re-renders it and re-flies episodes).",
        "",
        f"**Targets.** The study is planned for {targets_planned} random targets in each of "
        f"{sum(1 for _ in cells((PLANNERS[0],)))} cells per planner. What was flown: "
        + "; ".join(
            f"`{p}`: {sum(1 for r in rows if r['planner'] == p)} cells, with "
            f"{'/'.join(str(c) for c in by_planner[p]) or 'no'} target(s) each"
            for p in PLANNERS
        )
        + (
            f". The run was stopped before every cell reached {targets_planned} targets (the CPU time "
            "available): each table gives its cells' n, and the Wilson intervals of the smaller cells "
            "are correspondingly wider."
            if counts and min(counts) < targets_planned
            else "."
        ),
        "",
        "Each cell flies one planner on the same random targets (root seed 1, one seed each) of one",
        "scenario: `table1` is Table I (h = 100 m, M = 41, alpha = 0.99, K = 18 intervals), `heldout`",
        "has h = 150 m, M = 21, alpha = 0.95. Error models: `LoS` is the paper's (Gaussian, unbiased);",
        "`t3` is Student-t noise with 3 degrees of freedom at the paper's variance; `NLoS p / b m` makes",
        "each waypoint NLoS with probability p, adding to all its samples one exponential bias of mean b.",
        "Options: `paper` is S_N of the t intervals; `median` the distribution-free median interval;",
        "`tolerate q` the region of points inside at least K - q of the K annuli; `bound = rate` and",
        "`bound = 2 rate` set `miss_rate_bound` to the true NLoS rate and twice it (uavloc picks q). The",
        "robust options estimate with the soft-L1 ML estimate.",
        "",
        "Columns: measured coverage of the final region (share of targets inside it) with its 95%",
        "Wilson interval; the stated coverage (`level^K`, or `Pr(Binomial(K, b) <= q)` with",
        "`b = (1 - alpha) + e`); whether the statement's assumptions hold in that error model (NLoS",
        "rate <= e, and Gaussian noise for the t interval); the median final exact Chebyshev radius",
        "(over non-empty regions), the median error of the estimate, the empty final regions, and the",
        "median q.",
        "",
        "## Verdict",
        "",
        f"- Cells whose assumptions hold: {len(held)}; of them, measured coverage below the stated one",
        f"  beyond the Wilson interval: {len(fails)}"
        + (
            " ("
            + "; ".join(f"{r['scenario']} {r['errors']} {r['option']} {r['planner']}" for r in fails)
            + ")"
            if fails
            else ""
        )
        + ".",
    ]
    lines += _findings(rows)
    for scenario in SCENARIOS:
        for planner in PLANNERS:
            part = [r for r in rows if r["scenario"] == scenario and r["planner"] == planner]
            if not part:
                continue
            lines += [
                "",
                f"## {scenario}, `{planner}`",
                "",
                "| errors | option | n | coverage | 95% CI | stated | holds | median R_exact (m) "
                "| median err (m) | empty | q |",
                "|---|---|---|---|---|---|---|---|---|---|---|",
            ]
            for r in part:
                lines.append(
                    f"| {r['errors']} | {r['option']} | {r['episodes']} | {_f(r['coverage'])} | "
                    f"[{_f(r['ci_low'])}, {_f(r['ci_high'])}] | {_f(r['stated'])} | "
                    f"{'yes' if r['assumption_holds'] == '1' else 'no'} | {_f(r['median_R_exact'], 2)} | "
                    f"{_f(r['median_err'], 2)} | {r['empty']} | {_f(r['median_misses'], 1)} |"
                )
    return "\n".join(lines) + "\n"


OUTPUT_FILES = ("robustness_episodes.csv", "robustness.csv", "ROBUSTNESS.md")


def render(db: Path, out: Path, targets_planned: int = 200, force: bool = False) -> None:
    """Write ``robustness_episodes.csv``, ``robustness.csv`` and ``ROBUSTNESS.md`` into ``out``.

    Refuses, before reading anything, to replace an existing one of them unless ``force``.
    """
    from uavloc.errors import InputError
    from uavloc.files import write_text_atomically

    existing = [name for name in OUTPUT_FILES if (out / name).exists()]
    if existing and not force:
        raise InputError(f"{out / existing[0]} exists; pass --force to overwrite it")
    episodes = episode_rows(db)
    write_text_atomically(out / OUTPUT_FILES[0], _csv_text(EPISODE_HEADER, episodes), "--out")
    cell_text = _csv_text(CELL_HEADER, cell_rows(episodes))
    write_text_atomically(out / OUTPUT_FILES[1], cell_text, "--out")
    rows = list(csv.DictReader(io.StringIO(cell_text)))
    write_text_atomically(out / OUTPUT_FILES[2], render_markdown(rows, targets_planned), "--out")
    print(f"wrote {', '.join(OUTPUT_FILES)} in {out}/ from {len(episodes)} episodes", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m uavloc.experiments.robustness run|render``."""
    parser = argparse.ArgumentParser(prog="python -m uavloc.experiments.robustness")
    sub = parser.add_subparsers(dest="what", required=True)
    r = sub.add_parser("run", help="fly the study's cells into a study database (resumes)")
    r.add_argument("--db", type=Path, default=Path("robustness.db"))
    r.add_argument("--targets", type=int, default=200)
    r.add_argument("--planners", default=",".join(PLANNERS))
    r.add_argument("--workers", type=int, default=1)
    w = sub.add_parser("render", help="write the CSV files and ROBUSTNESS.md from the database")
    w.add_argument("--db", type=Path, default=Path("robustness.db"))
    w.add_argument("--out", type=Path, default=Path())
    w.add_argument("--targets", type=int, default=200, help="the targets the study was planned for")
    w.add_argument("--force", action="store_true", help="overwrite the outputs of an earlier render")
    args = parser.parse_args(argv)
    from uavloc.errors import UavlocError

    try:
        if args.what == "run":
            unknown = [p for p in args.planners.split(",") if p not in PLANNERS]
            if unknown:
                choices = ", ".join(PLANNERS)
                raise UavlocError(f"--planners: {unknown[0]!r} is not one of the study's ({choices})")
            run(args.db, args.targets, tuple(args.planners.split(",")), args.workers)
        else:
            render(args.db, args.out, args.targets, args.force)
    except UavlocError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
