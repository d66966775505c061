"""``uavloc fly`` against a real MAVLink vehicle on loopback: whole missions, replay, logs, restarts."""

import math
import signal
import subprocess

import geojson
import pytest
import tomli_w

from flight_support import (
    HOME,
    PROGRAM,
    answer,
    config,
    fly_args,
    mavlogdump,
    measures,
    offline_radius,
    run,
    vehicle,
    wait_for_measures,
)
from uavloc.interfaces.service.journal import read_journal
from uavloc.session import OnlinePlanner

SCALE = 20.0


@pytest.mark.slow
def test_a_full_mission_ends_with_the_radius_an_offline_replay_of_its_journal_gives(tmp_path, capsys):
    journal = tmp_path / "flight.jsonl"
    cfg = config(tmp_path, scenario={"num_waypoints": 15}, link_timeout_s=6.0)
    with vehicle(SCALE) as url:
        out = answer(run(fly_args(url, journal, cfg, SCALE, "--seed", "3"), capsys))
    # 3 initial waypoints then 15 planned ones, every one measured
    assert out["measurements"] == len(measures(journal)) == 18 and out["skipped"] == 0
    assert [e["seq"] for e in measures(journal)] == list(range(18))
    assert not out["empty"] and out["misses_tolerated"] == 0
    radius = out["exact"]["radius"]
    assert radius < 5.0  # a 15-waypoint mission localizes the target to metres
    # the journal replayed offline: the same session, the same certified radius
    contents = read_journal(journal)
    assert not contents.active  # the mission closed its session
    replayed = OnlinePlanner.replay(contents.header, contents.events)
    assert replayed.estimate().exact.radius_m == radius
    assert offline_radius(journal) == pytest.approx(radius, rel=1e-9, abs=1e-9)
    # measured where the vehicle reported it was, not where it was sent
    for w in out["waypoints"]:
        off = math.dist(w["commanded"], w["measured"])
        assert off < 2.5 and off != 0.0
    # the origin is the vehicle's home
    assert contents.header["origin"] == dict(zip(("lat", "lon", "alt"), HOME, strict=True))
    # the GeoJSON is valid RFC 7946 and holds the certified circle around the estimate
    fc = geojson.loads((tmp_path / "flight.geojson").read_text())
    assert fc.is_valid, fc.errors()
    kinds = [f["properties"]["kind"] for f in fc["features"]]
    assert kinds.count("measurement") == 18 and {"path", "estimate", "chebyshev_circle", "home"} <= set(kinds)
    circle = next(f for f in fc["features"] if f["properties"]["kind"] == "chebyshev_circle")
    assert circle["properties"]["radius_m"] == radius
    # the telemetry log is read by pymavlink's mavlogdump.py: both directions are in it
    dump = mavlogdump(tmp_path / "flight.tlog", "HEARTBEAT,COMMAND_INT,COMMAND_ACK,GLOBAL_POSITION_INT")
    commands = [line for line in dump.splitlines() if "COMMAND_INT" in line and "command : 192" in line]
    assert len(commands) >= 18  # one reposition per waypoint (more after a retry)
    assert "GLOBAL_POSITION_INT" in dump and "COMMAND_ACK" in dump
    assert "type : 18" in dump and "type : 2" in dump  # uavloc's heartbeat and the quadrotor's


@pytest.mark.slow
def test_ctrl_c_holds_and_keeps_the_journal_and_a_crash_resumes_the_same_mission(tmp_path, capsys):
    journal = tmp_path / "flight.jsonl"
    planned = 12  # long enough that the flight is still on when the signal lands on a loaded machine
    cfg = config(tmp_path, scenario={"num_waypoints": planned}, link_timeout_s=6.0)
    with vehicle(SCALE) as url:
        args = fly_args(url, journal, cfg, SCALE)
        # A shell runs a background job with SIGINT ignored, and a child inherits that: a test run
        # started so must still give the flight the Ctrl-C a pilot's terminal gives it.
        first = subprocess.Popen(
            [*PROGRAM, *args],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
        )
        wait_for_measures(journal, 3, first)
        first.send_signal(signal.SIGINT)  # Ctrl-C
        _, err = first.communicate(timeout=60)
        assert first.returncode == 130, err
        last = err.strip().splitlines()[-1]
        assert last.startswith("error: interrupted; the vehicle was told to hold at (")
        assert "keeps" in last and "run the same command to resume" in last
        kept = len(measures(journal))
        assert kept >= 3 and read_journal(journal).active
        second = subprocess.Popen(
            [*PROGRAM, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        wait_for_measures(journal, kept + 2, second)
        second.kill()  # a crash: SIGKILL, nothing cleaned up
        second.wait(timeout=30)
        out = answer(run(args, capsys))
    rows = measures(journal)
    assert [e["seq"] for e in rows] == list(range(3 + planned))  # every step once, none lost, none twice
    assert out["measurements"] == 3 + planned
    contents = read_journal(journal)
    replayed = OnlinePlanner.replay(contents.header, contents.events)
    assert replayed.estimate().exact.radius_m == out["exact"]["radius"]
    assert offline_radius(journal) == pytest.approx(out["exact"]["radius"], rel=1e-9, abs=1e-9)


@pytest.mark.slow
def test_takeoff_and_land_only_when_asked(tmp_path, capsys):
    cfg = config(tmp_path, scenario={"num_waypoints": 1}, start_timeout_s=2.0)
    with vehicle(SCALE, "--ground") as url:
        refused = run(fly_args(url, tmp_path / "a.jsonl", cfg, SCALE), capsys)
        assert refused.returncode == 1 and refused.stdout == ""
        last = refused.stderr.splitlines()[-1]
        assert last.startswith("error: the vehicle was not armed, airborne and in GUIDED within 2 s")
        assert "give --takeoff" in last and "keeps 0 measurement(s)" in last
        cfg = config(tmp_path, "b.toml", {"num_waypoints": 1})
        out = answer(run(fly_args(url, tmp_path / "b.jsonl", cfg, SCALE, "--takeoff", "--land"), capsys))
    assert out["measurements"] == 4 and out["end"] == "land"
    dump = mavlogdump(tmp_path / "b.tlog", "COMMAND_LONG")
    for command in (176, 400, 22, 21):  # set GUIDED, arm, take off, land: each asked for
        assert f"command : {command}," in dump
    before = mavlogdump(tmp_path / "a.tlog", "COMMAND_LONG")
    assert "command : 400," not in before and "command : 22," not in before  # never armed unasked


@pytest.mark.slow
def test_a_mission_with_a_stop_at_radius_ends_at_the_first_certified_waypoint(tmp_path, capsys):
    # stop_at_radius_m: the flight ends at the first measurement whose certified exact radius is
    # at most e, not at num_waypoints; the journal replayed gives the same stop.
    journal = tmp_path / "flight.jsonl"
    path = tmp_path / "fly.toml"
    path.write_text(
        tomli_w.dumps(
            {
                "scenario": {"num_waypoints": 15},
                "mission": {"stop_at_radius_m": 3.0},
                "fly": {"link_timeout_s": 6.0},
            }
        )
    )
    with vehicle(SCALE) as url:
        out = answer(run(fly_args(url, journal, path, SCALE, "--seed", "3"), capsys))
    assert out["stop"] == "reached" and out["exact"]["radius"] <= 3.0
    assert 3 < out["measurements"] < 18 == 3 + 15
    assert any("stop_at_radius_m = 3 m" in e for e in out["events"])
    contents = read_journal(journal)
    replayed = OnlinePlanner.replay(contents.header, contents.events)
    assert replayed.stop_reason == "reached"
    by_count = {}  # measurements -> the certified radius after them, replaying ever longer prefixes
    for n in range(1, len(contents.events) + 1):
        partial = OnlinePlanner.replay(contents.header, contents.events[:n])
        if len(partial.measurements) >= 3:
            by_count[len(partial.measurements)] = partial.estimate().exact.radius_m
    assert max(by_count) == out["measurements"] and by_count[out["measurements"]] <= 3.0
    assert all(r > 3.0 for count, r in by_count.items() if count < out["measurements"])
