"""Concurrent use of one study database: a report while a sweep writes, two sweeps at once, stale claims."""

import csv
import os
import re
import sqlite3
import subprocess
import sys
import time

import pytest

from conftest import sweep_args
from uavloc.experiments.config import parse_config
from uavloc.experiments.store import Owner, Store
from uavloc.experiments.sweep import SweepSpec, episodes, run_sweep
from uavloc.interfaces.cli import main

CONFIG = "[scenario]\nnum_waypoints = 3\n\n[mission]\nestimator = 'exact'\nscore_ml = false\n"


def _sweep_cmd(cfg, db, targets, workers=1, planners="orbit,lawnmower"):
    args = sweep_args(db, cfg, planners=planners, targets=targets, seeds=2, workers=workers)
    return [sys.executable, "-m", "uavloc", *args]


def _wait_until_open(pids, path, timeout_s):
    """Wait until every process in ``pids`` holds ``path`` open (read from ``/proc``)."""
    target = os.path.realpath(path)
    deadline = time.time() + timeout_s
    waiting = set(pids)
    while waiting and time.time() < deadline:
        for pid in list(waiting):
            try:
                fds = os.listdir(f"/proc/{pid}/fd")
            except FileNotFoundError:
                raise AssertionError(f"process {pid} ended before it opened {path}") from None
            for fd in fds:
                try:
                    if os.readlink(f"/proc/{pid}/fd/{fd}") == target:
                        waiting.discard(pid)
                        break
                except OSError:
                    continue
        time.sleep(0.02)
    assert not waiting, f"processes {sorted(waiting)} did not open {path} within {timeout_s} s"


@pytest.mark.slow
def test_report_in_a_loop_against_a_live_sweep(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    # Long enough (alg1's ACO, N = 10: several seconds) for reports to run while it writes.
    cfg.write_text(CONFIG.replace("num_waypoints = 3", "num_waypoints = 10"))
    db = tmp_path / "live.db"
    cmd = _sweep_cmd(cfg, db, 120, workers=2, planners="orbit,alg1")
    sweep = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    reports = 0
    deadline = time.time() + 240
    try:
        while sweep.poll() is None and time.time() < deadline:
            if not db.exists():
                time.sleep(0.05)
                continue
            out = tmp_path / f"rep{reports % 2}"
            code = main(["report", str(db), "--out", str(out), "--no-teleport", "--force"])
            _, err = capsys.readouterr()
            if code == 2 and ("holds no finished episodes" in err or "is empty, not a study database" in err):
                continue  # the sweep has just created its file, or has not finished an episode
            assert code == 0, err
            stated = int(re.search(r"from (\d+) episodes", err).group(1))
            rows = list(csv.DictReader((out / "episodes.csv").open()))
            assert len(rows) == stated  # one snapshot: the CSV and the statistics agree
            counts = {r["planner"]: 0 for r in rows}
            for r in rows:
                counts[r["planner"]] += 1
            stats = list(csv.DictReader((out / "waypoint_stats.csv").open()))
            for r in stats:
                if r["metric"] == "err":
                    assert int(r["count"]) == counts[r["planner"]], r  # every episode has all its waypoints
            reports += 1
    finally:
        if sweep.poll() is None:
            sweep.kill()
        sweep.wait()
    assert sweep.returncode == 0, sweep.stderr.read().decode()
    assert reports >= 2, "the report should have run while the sweep was writing"


@pytest.mark.slow
def test_two_sweeps_on_one_database_fly_disjoint_episodes(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG.replace("num_waypoints = 3", "num_waypoints = 6"))
    db = tmp_path / "two.db"
    assert (
        main(["sweep", str(cfg), "--db", str(db), "--planners", "orbit", "--targets", "1", "--seeds", "1"])
        == 0
    )
    total = 20 * 2 * 2
    cmd = _sweep_cmd(cfg, db, 20, planners="orbit,baseline2")
    # A write lock holds both sweeps at the door until both have the database open, so neither
    # can fly the whole sweep before the other starts (episodes take milliseconds).
    gate = sqlite3.connect(db, isolation_level=None)
    gate.execute("BEGIN EXCLUSIVE")
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    second = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        _wait_until_open((first.pid, second.pid), db, timeout_s=20)  # within SQLite's 30 s busy wait
    finally:
        gate.execute("ROLLBACK")
        gate.close()
    outs = []
    for proc in (first, second):
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err.decode()
        outs.append(out.decode())
    flown = [int(m.group(1)) if (m := re.search(r"^(\d+) episode\(s\) flown", o, re.M)) else 0 for o in outs]
    conn = sqlite3.connect(db)
    stored = conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0]
    assert stored == total  # the orbit episode of the first sweep is one of them (same key)
    assert sum(flown) == total - 1, outs  # each episode flown once, by one of them
    assert min(flown) > 0, outs  # both did work
    assert conn.execute("SELECT COUNT(*) FROM claims").fetchone()[0] == 0  # no claim outlives its run


def test_claims_of_a_dead_process_are_taken_over_and_live_ones_left(tmp_path):
    config = parse_config(
        {"scenario": {"num_waypoints": 2}, "mission": {"estimator": "exact", "score_ml": False}}
    )
    spec = SweepSpec(planners=("orbit",), targets=2, seeds=2, seed=3)
    keys = [e.key for e in episodes(config, spec)]
    dead = subprocess.run(
        [sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True
    )
    dead_pid = int(dead.stdout)
    with Store(tmp_path / "c.db") as store:
        gone = Owner(run=90, pid=dead_pid, host=Owner.this_process(0).host, process_start="1")
        alive = Owner(
            run=91, pid=os.getpid(), host=gone.host, process_start=Owner.this_process(0).process_start
        )
        assert store.claim(keys[:2], gone) == (keys[:2], 0, 0)
        assert store.claim(keys[2:3], alive) == (keys[2:3], 0, 0)
        report = run_sweep(store, config, spec, workers=1)
        assert (report.written, report.taken, report.skipped) == (3, 1, 0)  # the dead run's two retaken
        left = store.query("SELECT run, seed FROM claims")
        assert left == [(91, keys[2][4])]  # the live claim is untouched
        store.release(alive)
        again = run_sweep(store, config, spec, workers=1)
        assert (again.written, again.skipped, again.taken) == (1, 3, 0)
        assert store.query("SELECT COUNT(*) FROM claims") == [(0,)]


def test_cli_says_what_another_sweep_is_flying(tmp_path, capsys):
    config = parse_config(
        {"scenario": {"num_waypoints": 2}, "mission": {"estimator": "exact", "score_ml": False}}
    )
    spec = SweepSpec(planners=("orbit",), targets=1, seeds=2, seed=4)
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scenario]\nnum_waypoints = 2\n[mission]\nestimator = 'exact'\nscore_ml = false\n")
    db = tmp_path / "c.db"
    with Store(db) as store:
        me = Owner.this_process(77)
        store.claim([e.key for e in episodes(config, spec)], me)
    args = sweep_args(db, cfg, seeds=2, seed=4)
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "nothing flown here: 0 episode(s) already in" in out and "2 being flown by another sweep" in out


def test_workers_are_capped_by_episodes_and_cores(tmp_path, capsys):
    from uavloc.experiments.parallel import available_cores, worker_count

    assert worker_count(100, 4) == min(4, available_cores())
    assert worker_count(0, None) == available_cores() and worker_count(3, 0) == 1
    cfg = tmp_path / "c.toml"
    cfg.write_text(CONFIG)
    t0 = time.perf_counter()
    args = ["sweep", str(cfg), "--db", str(tmp_path / "w.db"), "--planners", "orbit", "--targets", "1"]
    assert main([*args, "--seeds", "1", "--workers", "100"]) == 0
    assert "on 1 local worker(s)" in capsys.readouterr().out  # one episode: no pool at all
    assert time.perf_counter() - t0 < 30
    assert main([*args, "--seeds", "3", "--workers", "100", "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert (
        f"3 episode(s) in the sweep; 1 already in {tmp_path / 'w.db'}; "
        f"2 to fly on {min(2, available_cores())}" in out
    )
