"""`uavloc chebyshev`: the JSON contract, batch mode and one-line errors with exit status 2."""

import io
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uavloc.interfaces.cli import main
from uavloc.interfaces.formats.chebyshev_io import MAX_ABS_M, parse_request, solve_request
from uavloc.region import ConfidenceRegion, chebyshev_circle, relaxed_fast
from uavloc.scenario import Scenario
from uavloc.sensing import confidence_interval, sample_ranges

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(args, capsys):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_example_region_contract(capsys):
    code, out, err = run(["chebyshev", EXAMPLES / "region.json"], capsys)
    assert code == 0 and err == ""
    res = json.loads(out)
    assert set(res) >= {"empty", "relaxed", "exact", "solve_us"}
    assert set(res["relaxed"]) >= {"center", "radius", "status"} and set(res["exact"]) >= {"center", "radius"}
    assert set(res["solve_us"]) == {"relaxed", "exact"}
    req = json.loads((EXAMPLES / "region.json").read_text())
    region = ConfidenceRegion.from_annuli(req["waypoints"], req["inner"], req["outer"])
    assert res["empty"] is False and res["relaxed"]["status"] == "optimal"
    assert res["exact"]["radius"] == pytest.approx(chebyshev_circle(region).radius_m, rel=1e-12)
    assert res["relaxed"]["radius"] == pytest.approx(relaxed_fast(region).radius_m, rel=1e-12)
    assert res["relaxed"]["radius"] >= res["exact"]["radius"]


def test_method_sdp_agrees_with_fast(capsys):
    fast = json.loads(run(["chebyshev", EXAMPLES / "region.json"], capsys)[1])
    code, out, _ = run(["chebyshev", EXAMPLES / "region.json", "--method", "sdp"], capsys)
    sdp = json.loads(out)
    assert code == 0 and sdp["relaxed"]["method"] == "sdp"
    assert sdp["relaxed"]["radius"] == pytest.approx(fast["relaxed"]["radius"], rel=1e-6)
    assert math.dist(sdp["relaxed"]["center"], fast["relaxed"]["center"]) <= 1e-6 * fast["relaxed"]["radius"]


def test_ranges_request_with_relative_scenario(tmp_path, capsys):
    sc = Scenario.paper().replace(confidence=0.9, altitude_m=80.0)
    (tmp_path / "sub").mkdir()
    sc.save_toml(tmp_path / "sub" / "s.toml")
    waypoints = [[0, 0], [300, 0], [0, 300]]
    ranges = sample_ranges(np.random.default_rng(0), waypoints, [150.0, 120.0], sc).tolist()
    ranges[2] = ranges[2][:10]  # rows may differ in length
    req = {"waypoints": waypoints, "ranges": ranges, "scenario": "sub/s.toml"}
    path = tmp_path / "req.json"
    path.write_text(json.dumps(req))
    code, out, err = run(["chebyshev", path], capsys)
    assert code == 0, err
    res = json.loads(out)
    assert res["empty"] is False
    inner, outer = [], []
    for row in ranges:
        ci = confidence_interval(np.array(row), 80.0, 0.9)
        inner.append(float(ci.inner_m))
        outer.append(float(ci.outer_m))
    region = ConfidenceRegion.from_annuli(req["waypoints"], inner, outer)
    assert res["exact"]["radius"] == pytest.approx(chebyshev_circle(region).radius_m, rel=1e-12)
    # The scenario file is read once per version of it: an edited file is read again.
    sc.replace(confidence=0.99).save_toml(tmp_path / "sub" / "s.toml")
    os.utime(tmp_path / "sub" / "s.toml", ns=(1, 1))  # a new version even on a coarse clock
    code, out, err = run(["chebyshev", path], capsys)
    assert code == 0 and json.loads(out)["exact"]["radius"] > res["exact"]["radius"], err


def test_empty_region_is_a_result_and_stdin_works(capsys, monkeypatch):
    req = {"waypoints": [[0, 0], [10, 0]], "inner": [0, 0], "outer": [3, 3]}
    monkeypatch.setattr(sys, "stdin", io.StringIO(json.dumps(req)))
    code, out, _err = run(["chebyshev", "-"], capsys)
    res = json.loads(out)
    assert code == 0 and res["empty"] is True
    assert res["exact"]["radius"] is None and res["relaxed"]["status"] == "infeasible"


BAD = [
    ("{not json", "invalid JSON"),
    ('{"waypoints": [[0, 0]], "inner": [NaN], "outer": [1]}', "NaN"),
    ('{"waypoints": [[0, 0]], "inner": [0], "outer": [Infinity]}', "Infinity"),
    (
        '{"waypoints": [[0, 0], [1, 1]], "inner": [0], "outer": [1, 1]}',
        '"inner" has 1 entries but "waypoints" has 2',
    ),
    ('{"waypoints": [[0, 0]], "inner": [-1], "outer": [1]}', "negative"),
    ('{"waypoints": [[0, 0]], "inner": [2], "outer": [1]}', 'annulus 0: "inner" 2 exceeds "outer" 1'),
    ('{"waypoints": [[0, "a"]], "inner": [0], "outer": [1]}', '"waypoints"[0] must be a number'),
    ('{"waypoints": [[0, 1, 2]], "inner": [0], "outer": [1]}', '"waypoints"[0] must be a pair of numbers'),
    ('{"waypoints": [[0, 0]], "inner": [0], "outer": [1e12]}', "beyond the supported"),
    ('{"waypoints": [[1.5e6, 0]], "inner": [0], "outer": [1]}', "beyond the supported +-1e+06 m"),
    ('{"waypoints": [[0, 0]], "inner": [0], "outer": [' + "9" * 400 + "]}", "too large a number"),
    ("[" * 100000 + "]" * 100000, "nested too deeply"),
    ('{"waypoints": [[0, 0]]}', 'needs "inner" and "outer"'),
    ("[1, 2]", "must be a JSON object"),
    ('{"waypoints": [[0, 0]], "ranges": [[100]]}', "at least 2 are needed"),
    ('{"waypoints": [[0, 0]], "ranges": [[100, 101]], "scenario": "missing.toml"}', "does not exist"),
    ('{"waypoints": [[0, 0]], "inner": [0], "outer": [1], "extra": 1}', "unknown request key 'extra'"),
]


@pytest.mark.parametrize(("text", "fragment"), BAD)
def test_malformed_input_exits_2_with_one_line(tmp_path, capsys, text, fragment):
    path = tmp_path / "bad.json"
    path.write_text(text)
    code, out, err = run(["chebyshev", path], capsys)
    assert code == 2 and out == ""
    assert err.startswith("error: ") and err.count("\n") == 1 and fragment in err, err


def test_batch_answers_every_line_and_flags_bad_ones(tmp_path, capsys):
    good = json.loads((EXAMPLES / "region.json").read_text())
    lines = [
        json.dumps(good),
        BAD[3][0],
        "",
        json.dumps({**good, "inner": [0] * len(good["inner"])}),
        "{oops",
    ]
    path = tmp_path / "b.jsonl"
    path.write_text("\n".join(lines) + "\n")
    code, out, err = run(["chebyshev", "--batch", path], capsys)
    rows = [json.loads(line) for line in out.splitlines()]
    assert [r["line"] for r in rows] == [1, 2, 4, 5]
    assert "error" not in rows[0] and "error" not in rows[2]
    assert '"inner" has 1 entries' in rows[1]["error"] and "invalid JSON" in rows[3]["error"]
    assert rows[2]["relaxed"]["radius"] >= rows[0]["relaxed"]["radius"]  # dropping inner bounds relaxes
    assert code == 2 and err.count("\n") == 1 and "2 request line(s) were invalid" in err


def test_missing_file_bad_method_and_unknown_option(capsys):
    for args, fragment in (
        (["chebyshev", "nope.json"], "does not exist"),
        (["chebyshev", EXAMPLES / "region.json", "--method", "newton"], "--method must be one of fast, sdp"),
        (["chebyshev", "--bogus"], "No such option"),
        (["chebyshev"], "Missing argument"),
    ):
        code, _out, err = run(args, capsys)
        assert code == 2 and err.startswith("error: ") and err.count("\n") == 1 and fragment in err, err


@pytest.mark.skipif(shutil.which("uavloc") is None, reason="console script not installed")
def test_console_script_end_to_end():
    ok = subprocess.run(
        ["uavloc", "chebyshev", str(EXAMPLES / "regions.jsonl"), "--batch"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert ok.returncode == 0 and len(ok.stdout.splitlines()) == 5
    bad = subprocess.run(
        [sys.executable, "-m", "uavloc", "chebyshev", "missing.json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "Traceback" not in bad.stderr


def _region_line(**changes):
    return json.dumps({**json.loads((EXAMPLES / "region.json").read_text()), **changes})


def test_batch_splits_on_newline_bytes_only_and_decodes_each_line(tmp_path, capsys):
    good = _region_line()
    # a U+2028 (a line separator for str.splitlines) inside a string, a raw CR, a Latin-1 byte
    sep = json.dumps({"waypoints": [[0, 0]], "inner": [0], "outer": [1], "x\u2028y": 1}, ensure_ascii=False)
    path = tmp_path / "b.jsonl"
    path.write_bytes(
        good.encode() + b"\n" + sep.encode() + b"\n" + b'{"caf\xe9": 1}\n' + good.encode() + b"\r\n" + b"  \n"
    )
    code, out, err = run(["chebyshev", "--batch", path], capsys)
    rows = [json.loads(line) for line in out.splitlines()]
    assert [r["line"] for r in rows] == [1, 2, 3, 4]  # nothing shifted
    assert "error" not in rows[0] and "error" not in rows[3]
    assert "unknown request key 'x\\u2028y'" in rows[1]["error"]  # repr() shows it escaped
    assert rows[2]["error"] == "the line is not UTF-8 text: bad byte 0xe9 at byte 6"
    assert code == 2 and "2 request line(s) were invalid; first: line 2" in err
    assert all(ord(c) < 128 for c in out)  # answers are ASCII JSON whatever the locale


def test_batch_in_a_pipe_is_answered_line_by_line_under_any_locale():
    env = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("LC_", "LANG", "PYTHONIOENCODING", "PYTHONUTF8"))
    }
    env.update(LANG="C", LC_ALL="C", PYTHONUTF8="0")
    proc = subprocess.Popen(
        [sys.executable, "-m", "uavloc", "chebyshev", "--batch", "-"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
    )
    try:
        for i, line in enumerate([_region_line().encode(), b'{"\xff": 1}', _region_line().encode()], start=1):
            proc.stdin.write(line + b"\n")
            proc.stdin.flush()
            answer = json.loads(proc.stdout.readline())  # arrives before the next request is written
            assert answer["line"] == i and (("error" in answer) == (i == 2)), answer
        proc.stdin.close()
        assert proc.wait(timeout=60) == 2
        err = proc.stderr.read().decode()
        assert err.count("\n") == 1 and "1 request line(s) were invalid" in err and "Traceback" not in err
    finally:
        proc.kill()


def test_request_limits(tmp_path, capsys):
    from uavloc.files import MAX_FILE_BYTES
    from uavloc.interfaces.formats.chebyshev_io import MAX_ANNULI

    many = {
        "waypoints": [[0, 0]] * (MAX_ANNULI + 1),
        "inner": [0] * (MAX_ANNULI + 1),
        "outer": [1] * (MAX_ANNULI + 1),
    }
    path = tmp_path / "many.json"
    path.write_text(json.dumps(many))
    code, _, err = run(["chebyshev", path], capsys)
    assert (
        code == 2 and f"holds {MAX_ANNULI + 1:,} waypoints; a request may hold at most {MAX_ANNULI:,}" in err
    )
    big = tmp_path / "big.json"
    big.write_bytes(b" " * (MAX_FILE_BYTES + 1))
    code, _, err = run(["chebyshev", big], capsys)
    assert code == 2 and err.count("\n") == 1 and "the limit is 16,777,216" in err
    lines = tmp_path / "long.jsonl"
    lines.write_bytes(b"[" + b" " * (MAX_FILE_BYTES + 10) + b"]\n" + _region_line().encode() + b"\n")
    code, out, err = run(["chebyshev", "--batch", lines], capsys)
    rows = [json.loads(line) for line in out.splitlines()]
    assert (
        [r["line"] for r in rows] == [1, 2]
        and "over the limit" in rows[0]["error"]
        and "error" not in rows[1]
    )


def test_version_and_whole_summaries(capsys):
    from uavloc import __version__
    from uavloc.interfaces.cli import app

    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out == f"uavloc {__version__}\n"
    code, out, _ = run(["--help"], capsys)
    assert code == 0
    listing = " ".join(out.split("Commands:")[1].split())
    for info in app.registered_commands:
        name = info.name or info.callback.__name__
        first = " ".join(info.callback.__doc__.strip().split("\n\n")[0].split())
        assert f"{name} {first}" in listing, (name, first, listing)  # the whole first paragraph
        assert not first.endswith("...")


#: Bearings of the five annuli of the certification regions, degrees.
_BEARINGS_DEG = (0.0, 90.0, 45.0, 135.0, 200.0)


def _strip_polygon_radius(width_m):
    """Chebyshev radius of five straight strips ``|x . n_k| <= w / 2``: their polygon's vertices' circle."""
    from itertools import combinations

    from uavloc.region.enclosing import minimum_enclosing_circle

    n = np.array([[math.cos(math.radians(b)), math.sin(math.radians(b))] for b in _BEARINGS_DEG])
    half = width_m / 2
    vertices = []
    for i, j in combinations(range(len(n)), 2):
        for a in (-half, half):
            for b in (-half, half):
                v = np.linalg.solve(np.array([n[i], n[j]]), [a, b])
                if np.all(np.abs(n @ v) <= half + 1e-12):
                    vertices.append(tuple(v))
    return minimum_enclosing_circle(vertices)[2]


@pytest.mark.parametrize("radius_m", [1e4, 1e5, 5e5, 9.9e5])
def test_certified_near_the_coordinate_limit(radius_m):
    """Five 1 m annuli of radius D whose centres reach the +-1e6 m limit: the exact radius and its
    lower bound equal those of the same region at the origin to 1e-9 m, and both equal the straight
    strips' polygon (an independent computation) to within the annuli's curvature, 0.01 / D m."""
    target = np.array([MAX_ABS_M - radius_m, -(MAX_ABS_M - radius_m)])
    bearings = np.radians(_BEARINGS_DEG)
    offsets = radius_m * np.stack([np.cos(bearings), np.sin(bearings)], axis=1)
    request = {
        "waypoints": (target + offsets).tolist(),
        "inner": [radius_m - 0.5] * 5,
        "outer": [radius_m + 0.5] * 5,
    }
    far = solve_request(parse_request(json.loads(json.dumps(request))))["exact"]
    assert max(abs(v) for p in request["waypoints"] for v in p) <= MAX_ABS_M  # accepted, near the limit
    near = chebyshev_circle(ConfidenceRegion(offsets, np.full(5, radius_m - 0.5), np.full(5, radius_m + 0.5)))
    assert far["radius"] == pytest.approx(near.radius_m, abs=1e-9)
    assert far["lower_bound"] == pytest.approx(near.lower_bound_m, abs=1e-9)
    assert far["lower_bound"] <= far["radius"]
    strips = _strip_polygon_radius(1.0)
    for value in (far["radius"], far["lower_bound"]):
        assert value == pytest.approx(strips, abs=0.01 / radius_m + 1e-9)
    assert math.dist(far["center"], target) <= strips + 1e-6  # the circle sits on the target's region


def test_the_one_time_setup_is_not_charged_to_the_first_request():
    # solve_request warms the compiled kernels (and the solver) on a fixed region of its own
    # before it times a request; the answer must be the one a direct computation gives.
    from uavloc.interfaces.formats import chebyshev_io

    region = ConfidenceRegion(
        np.array([[0.0, 0.0], [300.0, 0.0], [0.0, 300.0]]), np.full(3, 180.0), np.full(3, 260.0)
    )
    chebyshev_io._PREPARED.clear()
    answer = solve_request(region)
    assert len(chebyshev_io._PREPARED) == 1  # done once, before the request
    assert answer["exact"]["radius"] == chebyshev_circle(region).radius_m
    assert answer["relaxed"]["radius"] == relaxed_fast(region).radius_m
    again = solve_request(region)
    assert len(chebyshev_io._PREPARED) == 1 and not chebyshev_io.prepare_solvers()  # not again
    assert {k: v for k, v in again.items() if k != "solve_us"} == {
        k: v for k, v in answer.items() if k != "solve_us"
    }
