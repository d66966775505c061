"""The committed robustness study: ROBUSTNESS.md re-rendered from its CSV, two episodes re-flown."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from uavloc.experiments.robustness import (
    CELL_HEADER,
    ROOT_SEED,
    Cell,
    cell_rows,
    read_csv,
    render_markdown,
    restoring_option,
)
from uavloc.experiments.robustness import main as robustness_main
from uavloc.experiments.sweep import Episode, run_episode

ROOT = Path(__file__).resolve().parents[1]
CELLS, EPISODES, MD = ROOT / "robustness.csv", ROOT / "robustness_episodes.csv", ROOT / "ROBUSTNESS.md"


def test_markdown_is_rendered_from_the_committed_csv():
    assert render_markdown(read_csv(CELLS)) == MD.read_text(encoding="utf-8")


def test_cells_aggregate_the_committed_episodes():
    episodes = read_csv(EPISODES)
    rows = [
        [e["scenario"], e["errors"], e["option"], e["planner"], float(e["target_x"]), float(e["target_y"]),
         int(e["covered"]), int(e["empty"]), float(e["R_exact"]), float(e["err"]), int(e["misses"])]
        for e in episodes
    ]  # fmt: skip
    expected = read_csv(CELLS)
    got = cell_rows(rows)
    assert len(got) == len(expected)
    for row, want in zip(got, expected, strict=True):
        for name, value in zip(CELL_HEADER, row, strict=True):
            if isinstance(value, float):
                assert value == pytest.approx(float(want[name]), nan_ok=True, rel=1e-12), name
            else:
                assert str(value) == want[name], name


@pytest.mark.parametrize("which", [0, -1])
def test_two_episodes_fly_again_as_committed(which):
    orbit = [e for e in read_csv(EPISODES) if e["planner"] == "orbit"]
    e = orbit[which]
    cell = Cell(e["scenario"], e["errors"], e["option"], e["planner"])
    config = cell.config()
    scenario = config.scenario.replace(target_m=(float(e["target_x"]), float(e["target_y"])))
    result = run_episode(Episode(scenario, cell.planner, {}, config.mission, ROOT_SEED, 0))
    radius = result.final["final_R_exact"]
    assert int(result.final["covered"]) == int(e["covered"])
    stored = float(e["R_exact"])
    assert (math.isnan(radius) and math.isnan(stored)) or radius == stored
    assert result.final["final_err"] == float(e["err"])


def _row(option, coverage, low, high, stated, holds, radius):
    values = (option, coverage, low, high, stated, int(holds), radius)
    names = ("option", "coverage", "ci_low", "ci_high", "stated", "assumption_holds", "median_R_exact")
    return {name: str(value) for name, value in zip(names, values, strict=True)}


def test_the_restoring_option_is_the_smallest_radius_whose_statement_holds_and_reaches_the_papers():
    group = [
        _row("paper", 0.2, 0.1, 0.3, 0.835, False, 1.0),
        _row("tolerate 3", 0.99, 0.97, 1.0, 0.999, False, 2.0),  # its assumptions fail: not claimed
        _row("bound = rate", 0.80, 0.74, 0.85, 0.90, True, 3.0),  # refuted: below its own statement
        _row("bound = 2 rate", 0.95, 0.91, 0.97, 0.86, True, 5.0),
        _row("median", 0.90, 0.85, 0.93, 0.835, True, 4.0),  # the smallest radius that qualifies
        _row("tolerate 1", 0.70, 0.60, 0.80, 0.60, True, 1.5),  # holds, but below the paper's 0.835
    ]
    assert restoring_option(group)["option"] == "median"
    assert restoring_option([r for r in group if r["option"] != "median"])["option"] == "bound = 2 rate"
    assert restoring_option(group[:1]) is None and restoring_option(group[1:]) is None


def test_render_refuses_to_overwrite_without_force(tmp_path, capsys):
    (tmp_path / "ROBUSTNESS.md").write_text("earlier\n")
    assert robustness_main(["render", "--db", str(tmp_path / "none.db"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "exists; pass --force" in err[0]
    assert (tmp_path / "ROBUSTNESS.md").read_text() == "earlier\n"
    assert robustness_main(["run", "--planners", "lawnmower", "--db", str(tmp_path / "x.db")]) == 2
    assert "'lawnmower' is not one of the study's" in capsys.readouterr().err
    assert not (tmp_path / "x.db").exists()
