"""What a fresh process loads: the commands import only what they use, and the answers do not
depend on how the compiled kernels were loaded.

Each check runs in a new interpreter (``sys.modules`` of this one holds everything the other
tests imported). Timings are never asserted: ``benchmarks/bench_commands.py`` measures them.
"""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from uavloc.interfaces.formats.chebyshev_io import (
    parse_json,
    parse_request_with_coverage,
    prepare_solvers,
    solve_request,
)
from uavloc.scenario import Scenario
from uavloc.sensing import sample_ranges

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

#: Modules no request of `uavloc chebyshev` (radii, fast method) or `uavloc plan`'s first answer
#: needs; each is slow to import.
HEAVY = (
    "cvxpy",
    "scipy.optimize",
    "scipy.stats",
    "matplotlib",
    "rich",
    "dask",
    "pymavlink",
    "pymap3d",
    "gymnasium",
    "sqlite3.dump",
    "uavloc.experiments",
)

_PROBE = """
import json, sys
from uavloc.interfaces.cli import main
status = main(sys.argv[1:])
kernels = [m for name, m in sys.modules.items() if name.startswith("uavloc.kernels.")]
hits = misses = 0
for module in kernels:
    for value in vars(module).values():
        stats = getattr(value, "stats", None)
        if hasattr(stats, "cache_hits") and getattr(value, "py_func", None) is not None:
            hits += sum(stats.cache_hits.values())
            misses += sum(stats.cache_misses.values())
print(json.dumps({"status": status, "modules": sorted(sys.modules), "hits": hits, "misses": misses}),
      file=sys.stderr)
"""


def _probe(args, stdin=""):
    env = {k: v for k, v in os.environ.items() if k not in ("UAVLOC_GEOMETRY",)}
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, *args],
        input=stdin,
        capture_output=True,
        text=True,
        cwd=ROOT,
        env=env,
        timeout=600,
    )
    report = json.loads(done.stderr.strip().splitlines()[-1])
    assert report["status"] == 0, done.stderr
    return done.stdout, report


def _loaded(report, prefix):
    return [m for m in report["modules"] if m == prefix or m.startswith(prefix + ".")]


def test_chebyshev_command_imports_no_solver_it_does_not_use():
    out, report = _probe(["chebyshev", str(EXAMPLES / "region.json")])
    assert json.loads(out)["relaxed"]["status"] == "optimal"
    for heavy in HEAVY:
        assert not _loaded(report, heavy), f"uavloc chebyshev imported {heavy}"
    # Radii, not samples: no t quantile, so not scipy.special either; nor the planners.
    assert not _loaded(report, "scipy.special")
    assert not _loaded(report, "uavloc.planners")
    assert "numba" in report["modules"]  # the compiled path is the default
    if report["hits"] and not report["misses"]:
        # Kernels loaded from the cache skip numba's refresh of its compiler, which imports
        # numba's array and linear-algebra rules (and scipy.linalg); a compilation needs them.
        assert not _loaded(report, "numba.np.arraymath")
        assert not _loaded(report, "scipy.linalg")


def _start_and_next() -> str:
    sc = Scenario.paper()
    rng = np.random.default_rng(17)
    target = (640.0, 410.0)
    initial = [
        {"waypoint": [x, y], "ranges": sample_ranges(rng, np.array((x, y)), target, sc).tolist()}
        for x, y in sc.initial_waypoints_m
    ]
    lines = [{"op": "start", "planner": "exact", "initial": initial}, {"op": "next"}]
    return "".join(json.dumps(line) + "\n" for line in lines)


def test_plan_first_answer_imports_no_cvxpy_nor_scipy_optimize():
    out, report = _probe(["plan", "--stdio"], stdin=_start_and_next())
    answers = [json.loads(line) for line in out.splitlines()]
    assert [a["ok"] for a in answers] == [True, True] and answers[1]["op"] == "next"
    for heavy in HEAVY:
        assert not _loaded(report, heavy), f"uavloc plan's first answer imported {heavy}"


def test_help_imports_neither_numpy_nor_numba():
    out, report = _probe(["--help"])
    assert "chebyshev" in out
    for heavy in ("numpy", "numba", "scipy", "typer._adapters", "uavloc.region", *HEAVY):
        assert not _loaded(report, heavy), f"uavloc --help imported {heavy}"


def test_a_fresh_process_answers_as_this_one_to_the_bit():
    # The fresh process loads the kernels from the cache by the light path of kernels/_jit.py;
    # this one has run (and maybe compiled) them through numba's full path: the answers, every
    # float of them, must be the same.
    lines = (EXAMPLES / "regions.jsonl").read_text().splitlines()
    lines.append((EXAMPLES / "region.json").read_text().replace("\n", " "))
    sc, rng = Scenario.paper(), np.random.default_rng(29)
    for extra in ({}, {"tolerate": 1}, {"interval": "median", "miss_rate_bound": 0.01}):
        waypoints = rng.uniform(0.0, 1000.0, (6, 2))
        ranges = [sample_ranges(rng, u, (420.0, 730.0), sc).tolist() for u in waypoints]
        lines.append(json.dumps({"waypoints": waypoints.tolist(), "ranges": ranges, **extra}))
    done = subprocess.run(
        [sys.executable, "-m", "uavloc", "chebyshev", "--batch", "-"],
        input="\n".join(lines) + "\n",
        capture_output=True,
        text=True,
        cwd=EXAMPLES,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr
    fresh = [json.loads(line) for line in done.stdout.splitlines()]
    here = []
    for number, line in enumerate(lines, start=1):
        region, coverage = parse_request_with_coverage(parse_json(line), EXAMPLES)
        here.append({"line": number, **solve_request(region, "fast", coverage)})
    assert len(fresh) == len(here) == len(lines)
    for a, b in zip(fresh, here, strict=True):
        a.pop("solve_us"), b.pop("solve_us")
        assert a == b


def test_solve_us_leaves_the_setup_out_and_the_answer_alone():
    # prepare_solvers runs once per process and kind of request; a solve after it answers as
    # one without it (the setup region's answers are discarded).
    prepare_solvers("fast", False)
    assert prepare_solvers("fast", False) is False
    request = json.loads((EXAMPLES / "region.json").read_text())
    region, _ = parse_request_with_coverage(request)
    first, again = solve_request(region), solve_request(region)
    assert set(first["solve_us"]) == {"relaxed", "exact"}
    first.pop("solve_us"), again.pop("solve_us")
    assert first == again


def test_session_names_resolve_lazily():
    import uavloc.session as session

    for name in session.__all__:
        assert getattr(session, name) is not None
    assert set(session.__all__) <= set(dir(session))
    with pytest.raises(AttributeError):
        session.no_such_name  # noqa: B018


def test_a_run_says_when_it_compiles_the_kernels_first(tmp_path, monkeypatch, capsys):
    from uavloc.interfaces.cli.common import note_first_compilation
    from uavloc.kernels import _jit, using_geometry

    monkeypatch.setattr(_jit, "CACHE_DIR", tmp_path)  # an empty cache: a new install
    note_first_compilation()
    assert "compiling uavloc's geometry kernels first" in capsys.readouterr().err
    with using_geometry("numpy"):  # nothing to compile
        note_first_compilation()
    assert capsys.readouterr().err == ""
    (tmp_path / "arcs.boundary_arcs-1.py311.nbi").write_bytes(b"")  # a filled cache
    note_first_compilation()
    monkeypatch.setattr(_jit, "CACHE_DIR", None)  # no cache at all: every process compiles, quietly
    note_first_compilation()
    assert capsys.readouterr().err == ""
