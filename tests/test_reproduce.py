"""`uavloc reproduce`: its files, their contract, and that the CSV is consistent with itself."""

import csv
import json
import math

import pytest

from uavloc.experiments.config import load_config
from uavloc.experiments.reproduce import CSV_COLUMNS, PAPER_SCHEMES, SCHEMES, reproduce
from uavloc.interfaces.cli import main
from uavloc.region import ConfidenceRegion, chebyshev_circle, relaxed_fast
from uavloc.scenario import Scenario

PAPER_COLUMNS = "scheme,n,x,y,inner,outer,R_relaxed,R_exact,est_x,est_y,err,covered,status,solve_ms"


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    code = main(["reproduce", "--out", str(out), "--seed", "3"])
    assert code == 0
    return out


def test_files_and_csv_contract(paper_run):
    for name in (
        "waypoints.csv",
        "summary.json",
        "fig2_region.png",
        "fig3_trajectories.png",
        "fig4_errors.png",
    ):
        path = paper_run / name
        assert path.exists() and path.stat().st_size > 1000, name
    assert (paper_run / "fig2_region.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = (paper_run / "waypoints.csv").read_text().splitlines()
    assert lines[0] == PAPER_COLUMNS == ",".join(CSV_COLUMNS)
    rows = list(csv.DictReader(lines))
    sc = Scenario.paper()
    assert list(dict.fromkeys(r["scheme"] for r in rows)) == [*PAPER_SCHEMES, "exact"]  # the default
    for scheme in SCHEMES:
        mine = [r for r in rows if r["scheme"] == scheme]
        assert [int(r["n"]) for r in mine] == list(range(-(sc.num_initial - 1), sc.num_waypoints + 1))
        assert all(r["covered"] in ("0", "1") for r in mine)
        assert [r["status"] for r in mine[: sc.num_initial]] == ["initial"] * sc.num_initial


def test_csv_radii_recompute_from_its_own_annuli(paper_run):
    rows = list(csv.DictReader((paper_run / "waypoints.csv").open()))
    for scheme in SCHEMES:
        mine = [r for r in rows if r["scheme"] == scheme]
        assert len(mine) == Scenario.paper().num_annuli
        for i, row in enumerate(mine):
            prefix = mine[: i + 1]
            region = ConfidenceRegion.from_annuli(
                [[float(r["x"]), float(r["y"])] for r in prefix],
                [float(r["inner"]) for r in prefix],
                [float(r["outer"]) for r in prefix],
            )
            assert float(row["R_relaxed"]) == pytest.approx(relaxed_fast(region).radius_m, rel=1e-12)
            exact = chebyshev_circle(region)
            if exact is None:
                assert math.isnan(float(row["R_exact"]))
            else:
                assert float(row["R_exact"]) == pytest.approx(exact.radius_m, rel=1e-12)
            assert float(row["R_exact"]) <= float(row["R_relaxed"]) * (1 + 1e-9) or exact is None


def test_summary_matches_csv(paper_run):
    summary = json.loads((paper_run / "summary.json").read_text())
    assert summary["seed"] == 3 and summary["config"]["scenario"] == Scenario.paper().to_dict()
    rows = list(csv.DictReader((paper_run / "waypoints.csv").open()))
    for scheme, fin in summary["schemes"].items():
        last = [r for r in rows if r["scheme"] == scheme][-1]
        assert fin["R_relaxed"] == pytest.approx(float(last["R_relaxed"]))
        assert fin["R_exact"] == pytest.approx(float(last["R_exact"]))
        assert fin["err"] == pytest.approx(float(last["err"]))


def test_multi_seed_run_with_config(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text(
        '[scenario]\nnum_waypoints = 3\n\n[mission]\nestimator = "exact"\n\n'
        '[planners.alg1]\nformulation = "direct"\n'
    )
    summary = reproduce(load_config(cfg), tmp_path / "out", seed=1, seeds=3, workers=1)
    seeds_csv = (tmp_path / "out" / "seeds.csv").read_text().splitlines()
    assert seeds_csv[0] == "scheme,seed,n,x,y,R_relaxed,R_exact,err,covered,solve_ms"
    assert len(seeds_csv) == 1 + len(SCHEMES) * 3 * (3 + 3)
    assert (tmp_path / "out" / "fig5_seeds.png").exists()
    assert set(summary["seeds"]["final"]) == set(SCHEMES)
    assert summary["config"]["planners"] == {"alg1": {"formulation": "direct"}}


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("[scenario]\nconfidence = 3\n", "[scenario] confidence (alpha) = 3.0 is outside"),
        ("[planners.alg9]\n", "[planners.alg9]: unknown planner"),
        ("[planners.alg1]\nc3 = 1\n", "[planners.alg1]: unknown setting 'c3'"),
        ("[mission]\nestimator = 'guess'\n", "[mission]: estimator = 'guess' must be one of"),
        ("[nonsense]\n", "unknown table [nonsense]"),
        ("not toml = = 1\n", "is not valid TOML"),
    ],
)
def test_bad_config_exits_2_with_one_line(tmp_path, capsys, text, fragment):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    code = main(["reproduce", "--config", str(cfg), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1 and fragment in err, err
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_a_scenario_file_uavloc_writes_is_a_config_and_a_scenario(tmp_path, capsys):
    sc = tmp_path / "sc.toml"
    assert main(["scenario", "--out", str(sc)]) == 0
    assert capsys.readouterr().err == f"wrote {sc}\n"
    text = sc.read_text().replace("num_waypoints = 15", "num_waypoints = 2")
    sc.write_text(text)
    base = ["reproduce", "--schemes", "orbit", "--workers", "1"]
    assert main([*base, "--config", str(sc), "--out", str(tmp_path / "a")]) == 0
    assert main([*base, "--scenario", str(sc), "--out", str(tmp_path / "b")]) == 0
    capsys.readouterr()
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in "ab")
    for summary in (a, b):
        for final in summary["schemes"].values():
            final.pop("wall_s")
    assert a["config"]["scenario"]["num_waypoints"] == 2 and a["schemes"] == b["schemes"]
    (tmp_path / "typo.toml").write_text(text.replace("altitude_m", "altitud_m"))
    assert main([*base, "--config", str(tmp_path / "typo.toml"), "--out", str(tmp_path / "c")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "scenario unknown scenario key 'altitud_m'" in err and "table" not in err
    (tmp_path / "key.toml").write_text("[sweep]\nplanners = ['orbit']\ntargets = 1\nseeds = 1\n")
    db = tmp_path / "s.db"
    assert (
        main(["sweep", str(tmp_path / "key.toml"), "--scenario", str(sc), "--db", str(db), "--dry-run"]) == 0
    )
    assert "1 episode(s) in the sweep" in capsys.readouterr().out
    (tmp_path / "both.toml").write_text("[scenario]\nconfidence = 0.9\n")
    assert main([*base, "--config", str(tmp_path / "both.toml"), "--scenario", str(sc)]) == 2
    assert "give the scenario once" in capsys.readouterr().err


def test_out_must_be_a_directory(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("keep me")
    assert main(["reproduce", "--out", str(f)]) == 2
    assert f.read_text() == "keep me"
    assert "is not a directory" in capsys.readouterr().err


def test_outputs_are_replaced_all_at_once(tmp_path):
    cfg = tmp_path / "short.toml"
    cfg.write_text('[scenario]\nnum_waypoints = 2\n\n[mission]\nestimator = "exact"\n')
    out = tmp_path / "out"
    reproduce(load_config(cfg), out, seed=1, seeds=2, workers=1)
    assert (out / "seeds.csv").exists() and (out / "claims.md").exists()
    (out / "notes.txt").write_text("mine")
    reproduce(load_config(cfg), out, seed=4, seeds=1, workers=1)
    assert not (out / "seeds.csv").exists() and not (out / "claims.md").exists()  # no stale files
    assert (out / "notes.txt").read_text() == "mine"  # files that are not ours are kept
    summary = (out / "summary.json").read_text()

    def boom(_k):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        reproduce(load_config(cfg), out, seed=9, seeds=1, workers=1, progress=boom)
    assert (out / "summary.json").read_text() == summary  # an interrupted run changes nothing
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.")]  # scratch removed


def test_no_earlier_output_is_lost_without_force(tmp_path, capsys):
    """The README's order: a --seeds run, then another run into the same --out directory."""
    cfg = tmp_path / "short.toml"
    cfg.write_text('[scenario]\nnum_waypoints = 2\n\n[mission]\nestimator = "exact"\nscore_ml = false\n')
    out = tmp_path / "out"
    base = ["reproduce", "--config", str(cfg), "--out", str(out), "--workers", "1", "--schemes", "orbit"]
    assert main([*base, "--seeds", "2"]) == 0
    err = capsys.readouterr().err
    assert "wrote waypoints.csv, summary.json" in err and f"in {out}/" in err and "claims.md" in err
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(base) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds the outputs of an earlier run (waypoints.csv" in err
    assert "add --force" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing removed, nothing changed
    assert main([*base, "--force"]) == 0
    assert not (out / "claims.md").exists()  # --force: the earlier run's outputs are replaced
    capsys.readouterr()


def test_bad_seeds_and_out(tmp_path, capsys):
    for args, fragment in (
        (["--seed", "-1"], "--seed must be in [0, 2^63)"),
        (["--out", ""], "--out must name a directory"),
        (["--seeds", "0"], "--seeds must be >= 1"),
    ):
        assert main(["reproduce", *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, err


def test_scenario_out_refuses_to_overwrite(tmp_path, capsys):
    out = tmp_path / "s.toml"
    out.write_text("precious")
    assert main(["scenario", "--out", str(out)]) == 2
    assert "add --force" in capsys.readouterr().err and out.read_text() == "precious"
    assert main(["scenario", "--out", str(out), "--force"]) == 0
    assert main(["scenario", "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_reproduce_limits_and_duplicate_schemes(capsys, tmp_path):
    from uavloc.experiments.reproduce import MAX_SEEDS

    for args, fragment in (
        (["--seeds", str(MAX_SEEDS + 1)], f"--seeds {MAX_SEEDS + 1:,} is above the limit of {MAX_SEEDS:,}"),
        (["--schemes", "alg1,alg2,alg1"], "--schemes lists 'alg1' more than once"),
    ):
        assert main(["reproduce", "--out", str(tmp_path / "o"), *args]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and fragment in err, err
    assert not (tmp_path / "o").exists()


def test_a_failing_output_keeps_the_others(tmp_path, capsys, monkeypatch):
    import uavloc.experiments.plots as plots

    cfg = tmp_path / "short.toml"
    cfg.write_text('[scenario]\nnum_waypoints = 2\n\n[mission]\nestimator = "exact"\nscore_ml = false\n')
    out = tmp_path / "out"
    out.mkdir()
    (out / "fig3_trajectories.png").write_text("an earlier run's figure")

    def broken(*args, **kwargs):
        raise ValueError("cannot draw this")

    monkeypatch.setattr(plots, "trajectories_figure", broken)
    args = ["reproduce", "--config", str(cfg), "--out", str(out), "--seeds", "2", "--workers", "1"]
    assert main(args) == 2  # an earlier run's figure is there: kept without --force
    assert "add --force" in capsys.readouterr().err
    assert (out / "fig3_trajectories.png").read_text() == "an earlier run's figure"
    code = main([*args, "--force"])
    err = capsys.readouterr().err
    assert code == 1 and err.count("\n") == 1
    assert "could not produce fig3_trajectories.png (ValueError: cannot draw this)" in err
    written = sorted(p.name for p in out.iterdir())
    assert written == sorted(
        [
            "waypoints.csv",
            "summary.json",
            "fig2_region.png",
            "fig4_errors.png",
            "seeds.csv",
            "fig5_seeds.png",
            "claims.md",
        ]
    )  # the stale figure of an earlier run is gone, not passed off as this run's
    summary = json.loads((out / "summary.json").read_text())
    assert summary["not_produced"] == {"fig3_trajectories.png": "ValueError: cannot draw this"}
    assert f"the {len(written)} other file(s) are in" in err


def test_fig2_says_beyond_the_view_only_when_no_arc_of_the_relaxed_circle_is_drawn():
    # Against dense sampling of the circle: some sampled point in the window iff the arc is in
    # view (up to the sampling's resolution, so circles that graze the window are skipped).
    import numpy as np

    from uavloc.experiments.plots import _arc_in_window

    rng = np.random.default_rng(11)
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    theta = np.linspace(0.0, 2.0 * np.pi, 20001)
    checked = 0
    for _ in range(400):
        c = rng.uniform(-4.0, 4.0, 2)
        r = float(rng.uniform(0.05, 8.0))
        pts = c + r * np.stack([np.cos(theta), np.sin(theta)], axis=1)
        margin = np.min(np.max(np.abs(pts) - 1.0, axis=1))  # < 0: some point strictly inside
        if abs(margin) < 1e-2:
            continue
        assert _arc_in_window(c, r, lo, hi) == (margin < 0), (c, r)
        checked += 1
    assert checked > 300


def test_the_console_columns_line_up_for_a_long_scheme_name(tmp_path, capsys):
    cfg = tmp_path / "short.toml"
    cfg.write_text('[scenario]\nnum_waypoints = 2\n\n[mission]\nestimator = "exact"\nscore_ml = false\n')
    args = ["--config", str(cfg), "--schemes", "orbit,oracle-ring", "--out", str(tmp_path / "o")]
    assert main(["reproduce", *args]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines() if "R_relaxed =" in line]
    assert [r.split()[0] for r in rows] == ["orbit", "oracle-ring"]
    assert len({r.index("R_relaxed =") for r in rows}) == 1  # one column, whatever the name
