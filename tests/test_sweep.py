"""Sweeps: episodes and keys, determinism across workers, resume, SIGKILL, Ctrl-C, and dask."""

import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import sweep_args
from uavloc.errors import ConfigError
from uavloc.experiments.config import RunConfig, parse_config
from uavloc.experiments.store import Store
from uavloc.experiments.sweep import SweepSpec, episodes, load_sweep, run_episode, run_sweep
from uavloc.interfaces.cli import main

TINY = """
[sweep]
planners = ["orbit", "lawnmower", "baseline2"]
targets = 2
seeds = 2
seed = 5

[scenario]
num_waypoints = 3

[mission]
estimator = "exact"
"""


def _tiny():
    import tomllib

    return load_sweep(tomllib.loads(TINY), "tiny", {})


def _content(path):
    """Everything a sweep stores that does not depend on timing or insertion order."""
    conn = sqlite3.connect(path)
    eps = conn.execute(
        "SELECT e.id, e.scenario, e.planner, e.config, e.root_seed, e.seed, e.target_x, e.target_y,"
        " e.final_err, e.final_R_relaxed, e.final_R_exact, e.covered, e.fallbacks FROM episodes e"
    ).fetchall()
    by_id = {row[0]: row[1:] for row in eps}
    wps = conn.execute(
        "SELECT episode, n, x, y, inner, outer, R_relaxed, R_exact, est_x, est_y, err, err_relaxed,"
        " err_exact, err_ml, covered, empty, status, iterations FROM waypoints"
    ).fetchall()
    conn.close()
    return sorted(by_id.values()), sorted((by_id[w[0]], *w[1:]) for w in wps)


def test_episode_enumeration_keys_and_targets():
    config, spec = _tiny()
    eps = list(episodes(config, spec))
    assert len(eps) == 2 * 3 * 2 == spec.size
    assert len({e.key for e in eps}) == len(eps)
    targets = {e.scenario.target_m for e in eps}
    assert len(targets) == 2 and all(0 <= x <= 1000 and 0 <= y <= 1000 for x, y in targets)
    assert {e.scenario.target_m for e in episodes(config, spec)} == targets  # seeded
    other = episodes(config, SweepSpec(planners=spec.planners, targets=2, seeds=2, seed=6))
    assert {e.scenario.target_m for e in other} != targets
    # planners of one scenario and seed share the measurement stream (paired comparison)
    a, b = (
        e
        for e in eps
        if e.seed == 0 and e.scenario == eps[0].scenario and e.planner in ("orbit", "lawnmower")
    )
    assert a.seed_sequence().entropy == b.seed_sequence().entropy and a.key != b.key
    grid = SweepSpec(
        planners=("orbit",),
        targets=((100.0, 200.0), (300.0, 400.0)),
        seeds=1,
        grid={"confidence": (0.9, 0.99), "samples_per_waypoint": (21,)},
    )
    assert len(list(episodes(RunConfig(), grid))) == 2 * 2 == grid.size


@pytest.mark.parametrize(
    ("table", "fragment"),
    [
        ({"sweep": {"planners": ["nope"]}}, "unknown planner 'nope'"),
        ({"sweep": {"bogus": 1}}, "[sweep] unknown key 'bogus'"),
        ({"sweep": {"grid": {"colour": [1]}}}, "'colour' is not a scenario field"),
        ({"sweep": {"targets": 0}}, "targets = 0 must be >= 1"),
        ({"sweep": {"targets": [[5000.0, 1.0]]}}, "is outside the area"),
        ({"sweep": {"grid": {"confidence": [2.0]}}}, "confidence (alpha) = 2.0 is outside"),
    ],
)
def test_bad_sweep_configs(table, fragment):
    with pytest.raises(ConfigError) as info:
        config, spec = load_sweep(table, "cfg", {})
        list(episodes(config, spec))
    assert fragment in str(info.value) and "\n" not in str(info.value)


@pytest.mark.slow
def test_results_do_not_depend_on_worker_count_and_resume_skips(tmp_path):
    config, spec = _tiny()
    with Store(tmp_path / "one.db") as store:
        first = run_sweep(store, config, spec, workers=1)
    assert first.written == 12 and first.skipped == 0
    with Store(tmp_path / "two.db") as store:
        half = SweepSpec(planners=spec.planners[:2], targets=spec.targets, seeds=spec.seeds, seed=spec.seed)
        run_sweep(store, config, half, workers=2)
        resumed = run_sweep(store, config, spec, workers=2)
    assert resumed.skipped == 8 and resumed.written == 4
    assert _content(tmp_path / "one.db") == _content(tmp_path / "two.db")


def test_writing_an_episode_twice_adds_nothing(tmp_path):
    config, spec = _tiny()
    result = run_episode(next(episodes(config, spec)))
    with Store(tmp_path / "s.db") as store:
        assert store.write(result, "test") is True
        assert store.write(result, "test") is False
        assert store.query("SELECT COUNT(*) FROM episodes")[0][0] == 1
        assert store.query("SELECT COUNT(*) FROM waypoints")[0][0] == len(result.waypoints) == 3 + 3
        # Any other constraint that fails is an error, never a silent "duplicate"
        store.conn.execute(
            "CREATE TRIGGER refuse BEFORE INSERT ON waypoints "
            "BEGIN SELECT RAISE(ABORT, 'a check failed'); END"
        )
        fresh = run_episode(list(episodes(config, spec))[1])
        with pytest.raises(sqlite3.IntegrityError, match="a check failed"):
            store.write(fresh, "test")
        assert store.query("SELECT COUNT(*) FROM episodes")[0][0] == 1  # rolled back whole


def test_ctrl_c_keeps_finished_episodes(tmp_path):
    config, spec = _tiny()

    def interrupt_after_two(done, total):
        if done == 2:
            raise KeyboardInterrupt

    with Store(tmp_path / "c.db") as store:
        report = run_sweep(store, config, spec, workers=1, progress=interrupt_after_two)
        assert report.interrupted and report.written == 2
        assert store.query("SELECT COUNT(*) FROM episodes")[0][0] == 2
        again = run_sweep(store, config, spec, workers=1)
        assert again.skipped == 2 and again.written == 10


@pytest.mark.slow
def test_sigkill_loses_only_episodes_in_flight(tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(TINY.replace("targets = 2", "targets = 4"))
    db = tmp_path / "killed.db"
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavloc", "sweep", str(cfg), "--db", str(db), "--workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.time() + 120
    count = 0
    while time.time() < deadline and count < 3:
        time.sleep(0.05)  # episodes take tens of milliseconds: look often
        if db.exists():
            try:
                count = sqlite3.connect(db).execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
            except sqlite3.OperationalError:
                count = 0
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 3 <= count < 24, "the sweep should have been killed mid-way"
    conn = sqlite3.connect(db)
    # no partial episode: every stored episode has all its waypoints
    per = conn.execute(
        "SELECT e.id, COUNT(w.n) FROM episodes e LEFT JOIN waypoints w ON w.episode = e.id GROUP BY e.id"
    ).fetchall()
    assert per and all(n == 6 for _, n in per)
    kept = len(per)
    conn.close()
    assert main(["sweep", str(cfg), "--db", str(db), "--workers", "2"]) == 0
    assert main(["sweep", str(cfg), "--db", str(tmp_path / "clean.db"), "--workers", "1"]) == 0
    assert _content(db) == _content(tmp_path / "clean.db")
    assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == 24 >= kept


@pytest.mark.slow
def test_dask_cluster_on_loopback_gives_the_local_numbers(tmp_path):
    distributed = pytest.importorskip("distributed")
    config, spec = _tiny()
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        with Store(tmp_path / "dask.db") as store:
            report = run_sweep(store, config, spec, scheduler=cluster.scheduler_address)
    assert report.written == 12
    with Store(tmp_path / "local.db") as store:
        run_sweep(store, config, spec, workers=1)
    assert _content(tmp_path / "dask.db") == _content(tmp_path / "local.db")


def test_cli_sweep_flags_and_errors(tmp_path, capsys):
    db = tmp_path / "cli.db"
    args = sweep_args(db, workers=1)
    # the paper's N = 15; one cheap planner
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "1 episode(s) flown" in out
    assert main(args) == 0 and "all 1 episode(s) of the sweep are already in" in capsys.readouterr().out
    for bad, fragment in (
        (["--planners", "nope"], "unknown planner 'nope'"),
        (["--seeds", "0"], "seeds = 0 must be >= 1"),
        (["--scheduler", "tcp://127.0.0.1:1"], "cannot reach the dask scheduler"),
    ):
        code = main(["sweep", "--db", str(tmp_path / "x.db"), *bad])
        err = capsys.readouterr().err
        assert code == 2 and err.count("\n") == 1 and fragment in err, err
    fresh = tmp_path / "new" / "dir" / "x.db"  # a new study in a new directory, as --out does
    assert main(["sweep", "--db", str(fresh), *args[3:]]) == 0 and fresh.is_file()
    capsys.readouterr()
    (tmp_path / "afile").write_text("")
    code = main(["sweep", "--db", str(tmp_path / "afile" / "x.db"), *args[3:]])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "is not a directory" in err, err
    not_db = tmp_path / "text.db"
    not_db.write_text("this is not sqlite" * 100)
    code = main(["sweep", "--db", str(not_db), "--planners", "orbit", "--targets", "1", "--seeds", "1"])
    assert code == 2 and "not a uavloc study database" in capsys.readouterr().err
    assert not_db.read_text().startswith("this is not sqlite")  # nothing lost


def test_config_tables_are_validated():
    with pytest.raises(ConfigError, match=r"\[planners.orbit\]"):
        parse_config({"planners": {"orbit": {"radius_m": -1}}})
    # TOML integers have any number of digits: beyond the float range is refused, not an overflow
    with pytest.raises(ConfigError, match=r"radius_m = 1000.*\.\.\. is too large a number$"):
        parse_config({"planners": {"orbit": {"radius_m": 10**400}}})
    # Settings whose work grows with them have limits (docs/limits.md), so a step stays bounded.
    for table, fragment in (
        ({"mission": {"projection_samples": 10**11}}, "projection_samples = 100000000000 must be in [1, "),
        ({"planners": {"alg2": {"samples": 10**9}}}, "samples = 1000000000 must be in [1, 100,000]"),
        ({"planners": {"alg1": {"max_iter": 10**9}}}, "max_iter = 1000000000 must be in [1, 10,000]"),
        ({"planners": {"crb": {"grid_step_m": 0.01}}}, "grid_step_m = 0.01 must be >= 5 m"),
        ({"planners": {"lawnmower": {"lane_spacing_m": 1e-9}}}, "lane_spacing_m = 1e-09 must be >= 1 m"),
        ({"planners": {"exact": {"ring_factors": [10**400]}}}, "which is too large a number"),
    ):
        with pytest.raises(ConfigError) as info:
            parse_config(table)
        assert fragment in str(info.value), info.value
    assert np.isclose(
        parse_config({"planners": {"orbit": {"radius_m": 50.0}}}).planner("orbit").settings.radius_m, 50.0
    )


def test_foreign_and_old_databases_are_never_modified(tmp_path, capsys):
    other = tmp_path / "other.db"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE episodes (x INTEGER)")
    conn.execute("INSERT INTO episodes VALUES (1)")
    conn.commit()
    conn.close()
    before = other.read_bytes()
    assert main(["sweep", "--db", str(other), "--planners", "orbit", "--targets", "1", "--seeds", "1"]) == 2
    assert main(["report", str(other), "--out", str(tmp_path / "r")]) == 2
    assert "another program" in capsys.readouterr().err
    assert other.read_bytes() == before and not (tmp_path / "other.db-wal").exists()
    empty = tmp_path / "empty.db"
    empty.write_bytes(b"")
    assert main(["report", str(empty), "--out", str(tmp_path / "r")]) == 2
    assert empty.read_bytes() == b"" and not (tmp_path / "r").exists()


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--seed", "-1"], "seed = -1 must be in [0, 2^63)"),
        (["--planners", " , "], "--planners needs at least one planner name"),
        (["--targets", "0"], "targets = 0 must be >= 1"),
    ],
)
def test_bad_flags_leave_no_database_behind(tmp_path, capsys, args, fragment):
    db = tmp_path / "never.db"
    assert main(["sweep", "--db", str(db), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    assert not db.exists()


@pytest.mark.parametrize(
    ("toml", "fragment"),
    [
        ("[sweep]\nplanners = 5\n", "[sweep] planners = 5 must be a list"),
        ("[sweep]\ntargets = true\n", "targets = True must be an integer or a list of [x, y] points"),
        ("[sweep]\ntargets = []\n", "targets = [] must hold at least one point"),
        ("mission = 5\n", "[mission] must be a table"),
        ("[mission]\nprojection_samples = 2.5\n", "projection_samples = 2.5 must be an integer"),
        ("[mission]\nscore_ml = 'no'\n", "score_ml = 'no' must be true or false"),
        ("[planners.alg1]\nmax_iter = 2.5\n", "[planners.alg1]: max_iter = 2.5 must be an integer"),
        ("[scenario]\ntarget_m = '95'\n", "target_m (p_s) = '95' must be a pair of finite numbers"),
    ],
)
def test_config_values_of_the_wrong_type(tmp_path, capsys, toml, fragment):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(toml)
    # Flags keep the sweep tiny should the check ever fail to stop it (but not the flag under test).
    args = ["sweep", str(cfg), "--db", str(tmp_path / "x.db"), "--seeds", "1"]
    if "planners" not in toml:
        args += ["--planners", "orbit"]
    if "targets" not in toml:
        args += ["--targets", "1"]
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err


def test_random_targets_drawn_in_blocks_equal_one_draw():
    from uavloc.experiments import sweep as sweep_mod

    spec = SweepSpec(planners=("orbit",), targets=10_000, seeds=1, seed=9)
    base = RunConfig().scenario
    drawn = list(sweep_mod._targets(base, spec))
    rng = np.random.default_rng(np.random.SeedSequence([9, int(base.digest(), 16)]))
    once = rng.uniform(0.0, 1.0, (10_000, 2)) * np.asarray(base.area_m)
    assert len(drawn) == 10_000 > sweep_mod._BLOCK
    assert drawn == [tuple(float(v) for v in row) for row in once]  # the same targets as one draw


def test_enumeration_streams_and_memory_does_not_grow_with_the_sweep(tmp_path):
    import itertools
    import tracemalloc

    from uavloc.experiments.sweep import MAX_EPISODES, count_finished

    huge = SweepSpec(planners=("orbit", "lawnmower"), targets=100_000, seeds=50, seed=1)
    assert huge.size == MAX_EPISODES
    t0 = time.perf_counter()
    first = list(itertools.islice(episodes(RunConfig(), huge), 5))
    assert len(first) == 5 and time.perf_counter() - t0 < 5  # no grid built first
    spec = SweepSpec(planners=("orbit",), targets=2_000, seeds=20, seed=1)
    with Store(tmp_path / "m.db") as store:
        tracemalloc.start()
        count = sum(1 for _ in episodes(RunConfig(), spec))
        finished = count_finished(store, RunConfig(), spec)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    assert count == spec.size == 40_000 and finished == 0
    assert peak < 8 * 2**20, f"{peak / 2**20:.1f} MiB for 40,000 episodes"


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--targets", "100000000"], "targets = 100000000 is above the limit of 100,000"),
        (["--seeds", "1000000"], "seeds = 1000000 is above the limit of 100,000"),
        (
            ["--planners", "orbit,lawnmower", "--targets", "100000", "--seeds", "200"],
            "the sweep has 40,000,000 episodes; the limit is 10,000,000",
        ),
        (["--planners", "orbit,orbit"], "--planners: planners lists 'orbit' more than once"),
        # the flag whose value is wrong is named, not the others given with it
        (["--seeds", "0", "--targets", "3", "--planners", "orbit"], "error: --seeds: seeds = 0 must be >= 1"),
        # a limit that only the flags together exceed names them all
        (
            ["--planners", "orbit,lawnmower", "--targets", "100000", "--seeds", "200"],
            "error: --planners, --targets, --seeds: the sweep has 40,000,000 episodes",
        ),
    ],
)
def test_sweep_limits_are_refused_at_once(tmp_path, capsys, args, fragment):
    t0 = time.perf_counter()
    assert main(["sweep", "--db", str(tmp_path / "never.db"), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err
    assert time.perf_counter() - t0 < 5 and not (tmp_path / "never.db").exists()


@pytest.mark.parametrize(
    ("toml", "fragment"),
    [
        ("[sweep.grid]\nconfidence = [0.9, 0.9]\n", "confidence lists a value more than once"),
        ("[sweep.grid]\nnum_waypoints = [5, 5.0]\n", "and {'num_waypoints': 5} are the same scenario"),
        (
            "[sweep.grid]\n"
            + "\n".join(
                f"{k} = [{', '.join(str(v) for v in vals)}]"
                for k, vals in (
                    ("confidence", [0.5 + i / 100 for i in range(40)]),
                    ("samples_per_waypoint", list(range(2, 42))),
                    ("num_waypoints", list(range(1, 11))),
                )
            )
            + "\n",
            "[sweep.grid] makes 16,000 scenarios; the limit is 10,000",
        ),
        (
            "[sweep]\ntargets = [[1.0, 2.0], [1.0, 2.0]]\n",
            "targets lists the same [x, y] point more than once",
        ),
    ],
)
def test_grid_limits(tmp_path, capsys, toml, fragment):
    cfg = tmp_path / "g.toml"
    cfg.write_text(toml)
    assert (
        main(["sweep", str(cfg), "--db", str(tmp_path / "never.db"), "--planners", "orbit", "--seeds", "1"])
        == 2
    )
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err, err


def test_dry_run_counts_without_flying_or_creating(tmp_path, capsys):
    cfg = tmp_path / "t.toml"
    cfg.write_text(TINY)
    db = tmp_path / "d.db"
    assert main(["sweep", str(cfg), "--db", str(db), "--dry-run", "--workers", "1"]) == 0
    first, estimate = capsys.readouterr().out.splitlines()
    assert first == f"12 episode(s) in the sweep; 0 already in {db}; 12 to fly on 1 local worker(s)"
    # Nothing stored yet: the built-in planners are timed by the default study's medians.
    assert estimate.startswith("estimated time: about ") and "the default study's medians" in estimate
    assert not db.exists()
    assert main(["sweep", str(cfg), "--db", str(db), "--workers", "1", "--seeds", "1"]) == 0
    capsys.readouterr()
    assert main(["sweep", str(cfg), "--db", str(db), "--dry-run", "--workers", "1"]) == 0
    first, estimate = capsys.readouterr().out.splitlines()
    assert "12 episode(s) in the sweep; 6 already in" in first
    # Per planner: the episodes left times the median wall time of its stored ones, on 1 worker.
    import sqlite3
    import statistics

    walls: dict[str, list[float]] = {}
    for planner, wall in sqlite3.connect(db).execute("SELECT planner, wall_s FROM episodes"):
        walls.setdefault(planner, []).append(wall)
    from uavloc.experiments.estimate import estimate as guess
    from uavloc.experiments.store import Store
    from uavloc.experiments.sweep import load_sweep
    from uavloc.files import read_toml

    config, spec = load_sweep(read_toml(cfg), str(cfg), {})
    with Store(db, readonly=True) as store:
        got = guess(store, config, spec, 1)
    assert got.to_fly == dict.fromkeys(walls, 2) and not got.unknown  # 2 targets x 1 seed left each
    assert got.seconds == pytest.approx(sum(2 * statistics.median(w) for w in walls.values()))
    assert estimate.startswith("estimated time: about ")


def test_progress_goes_to_stderr_and_stdout_holds_only_results(tmp_path):
    cfg = tmp_path / "t.toml"
    cfg.write_text(TINY)
    done = subprocess.run(
        [sys.executable, "-m", "uavloc", "sweep", str(cfg), "--db", str(tmp_path / "p.db"), "--workers", "1"],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 0 and done.stderr == ""  # no terminal: no bar at all
    assert done.stdout.count("\n") == 1 and done.stdout.startswith("12 episode(s) flown on 1 local worker(s)")


def test_plain_progress_lines_where_nobody_watches_a_terminal(monkeypatch):
    import io

    from uavloc.interfaces.cli import progress

    stream = io.StringIO()
    now = [0.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: now[0])
    with progress.PlainProgress("sweep", "episodes", 30.0, stream) as bar:
        task = bar.add_task("sweep", total=None)
        now[0] = 10.0
        bar.update(task, completed=2, total=10)  # inside the interval: quiet
        now[0] = 20.0
        bar.update(task, completed=4, total=10)
        now[0] = 45.0
        bar.advance(task, 2)  # 30 s since the start: a line
    lines = stream.getvalue().splitlines()
    assert lines[0] == "sweep: 6/10 episodes (60%), 0.13 episodes/s, 45 s elapsed, eta 30 s"
    assert lines[-1].startswith("sweep: 6/10 episodes (60%)") and len(lines) == 2  # and one at the end
    quiet = io.StringIO()
    now[0] = 0.0
    with progress.PlainProgress("reproduce", "steps", 30.0, quiet) as bar:  # a short run says nothing
        bar.advance(bar.add_task("run", total=3), 3)
    assert quiet.getvalue() == ""


def test_dry_run_reference_times_are_the_default_study_s():
    # The reference medians are those scripts/study_numbers.py computed from the committed study.
    import json
    from pathlib import Path

    from uavloc.experiments.estimate import REFERENCE_EPISODE_S
    from uavloc.planners import BUILTIN_PLANNERS

    numbers = json.loads((Path(__file__).parents[1] / "docs" / "study_numbers.json").read_text())
    assert set(REFERENCE_EPISODE_S) == set(BUILTIN_PLANNERS)
    for planner, seconds in REFERENCE_EPISODE_S.items():
        assert f"{seconds:.3g}" == numbers[f"episode_s_{planner}"]["value"], planner


def test_dry_run_without_stored_episodes_uses_the_reference_scaled_to_the_waypoints():
    from uavloc.experiments.estimate import REFERENCE_EPISODE_S, estimate
    from uavloc.experiments.sweep import load_sweep

    config, spec = load_sweep(
        {
            "sweep": {"planners": ["orbit", "exact"], "targets": 3, "seeds": 2, "seed": 1},
            "scenario": {"num_waypoints": 5},
        },
        "t.toml",
        {},
    )
    got = estimate(None, config, spec, 2)
    assert got.to_fly == {"orbit": 6, "exact": 6} and not got.unknown
    assert set(got.reference) == {"orbit", "exact"}
    expected = 6 * (REFERENCE_EPISODE_S["orbit"] + REFERENCE_EPISODE_S["exact"]) * 5 / 15 / 2
    assert got.seconds == pytest.approx(expected, rel=1e-12)
