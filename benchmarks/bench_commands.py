"""What a user waits for: the wall time of the commands whose duration README.md promises.

Each command runs as a user runs it, a fresh process in a scratch directory, ``--repeats`` times;
the section ``commands`` of BENCHMARKS.md gets the median wall time, the CPU time of the process
and its children (which machine load does not inflate), and the load average when it ran::

    python benchmarks/bench_commands.py                  # reproduce (and its first run), --seeds 30, tutorial
    python benchmarks/bench_commands.py --tests --study  # also the fast test tier and the default study

README.md quotes these rows after a ``<!-- time: NAME -->`` marker, and this script rewrites the
number after each marker; ``tests/test_docs_numbers.py`` fails when a quoted number and this
section disagree by more than 20%. Rows of commands not run this time are kept.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

from _report import ROOT, machine, write_section

#: name -> (command, what it is). ``{tmp}`` is a fresh scratch directory per run.
#: How many processes of each command compute at once (for the estimate on an idle machine).
PARALLEL = {
    "reproduce": 1,
    "reproduce-first": 1,
    "reproduce-30": 2,
    "tutorial-study": 2,
    "tests": 2,
    "study": 2,
}
COMMANDS: dict[str, tuple[list[str], str]] = {
    "reproduce": (
        ["uavloc", "reproduce", "--out", "{tmp}/r"],
        "one seed, the paper's four schemes and `exact`",
    ),
    "reproduce-first": (
        ["env", "UAVLOC_KERNEL_CACHE={tmp}/kernels", "uavloc", "reproduce", "--out", "{tmp}/r"],
        "the same, the first time after installing: the kernels compile into an empty cache",
    ),
    "reproduce-30": (
        ["uavloc", "reproduce", "--seeds", "30", "--out", "{tmp}/r"],
        "and 30 seeds on 2 workers, `claims.md`",
    ),
    "tutorial-study": (
        [
            "uavloc",
            "sweep",
            "--planners",
            "exact,orbit,crb",
            "--targets",
            "6",
            "--seeds",
            "1",
            "--seed",
            "1",
            "--db",
            "{tmp}/t.db",
        ],
        "the tutorial's study: 18 episodes on 2 workers",
    ),
}
OPTIONAL: dict[str, tuple[list[str], str]] = {
    # The check of the quoted times is left out: it reads the row this run is about to write.
    "tests": (
        [
            sys.executable,
            "-m",
            "pytest",
            "-q",
            "-p",
            "no:cacheprovider",
            "--deselect",
            "tests/test_docs_numbers.py",
        ],
        "`pytest`, the fast tier, 2 workers",
    ),
    "study": (
        ["uavloc", "sweep", str(ROOT / "examples" / "study.toml"), "--db", "{tmp}/study.db"],
        "the default study, 1800 episodes on 2 workers",
    ),
}


def run_once(command: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds (the process and its children) of one run in a scratch directory."""
    tmp = tempfile.mkdtemp(prefix="uavloc-bench-")
    try:
        args = [a.replace("{tmp}", tmp) for a in command]
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        done = subprocess.run(
            args, cwd=ROOT if args[0] == sys.executable else tmp, capture_output=True, text=True
        )
        if done.returncode != 0:  # a failing command has no time worth writing down
            raise SystemExit(f"{' '.join(args)} failed:\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}")
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        return wall, cpu
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


SECTION_ROW = re.compile(
    r"^\| (?P<name>[\w-]+) \| `.*` \| .* \| [\d.]+ \| [\d.]+ \| [\d.]+ \| (?P<wall>[\d.]+) \| \d+ \|$", re.M
)
MARKER = re.compile(r"<!-- time: (?P<name>[\w-]+) -->about (?P<value>[\d.]+) (?P<unit>s|min)")


def earlier_rows() -> dict[str, str]:
    """The rows of the section as committed, by name."""
    text = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8")
    section = text.split("<!-- begin commands -->")[-1].split("<!-- end commands -->")[0]
    return {m.group("name"): m.group(0) for m in SECTION_ROW.finditer(section)}


def spoken(seconds: float) -> tuple[str, str]:
    """A duration as README.md says it: whole seconds up to 2 minutes, then minutes."""
    return (
        (f"{seconds:.0f}", "s") if seconds < 120 else (f"{seconds / 60:.1f}".rstrip("0").rstrip("."), "min")
    )


def rewrite_quotes(walls: dict[str, float]) -> None:
    """Put each measured time after its marker in README.md and docs/tutorial.md."""
    for path in (ROOT / "README.md", ROOT / "REPRODUCTION.md", ROOT / "docs" / "tutorial.md"):
        text = path.read_text(encoding="utf-8")

        def replace(m: re.Match[str]) -> str:
            if m.group("name") not in walls:
                return m.group(0)
            value, unit = spoken(walls[m.group("name")])
            return f"<!-- time: {m.group('name')} -->about {value} {unit}"

        path.write_text(MARKER.sub(replace, text), encoding="utf-8")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--tests", action="store_true", help="also time the fast test tier (minutes)")
    parser.add_argument("--study", action="store_true", help="also time the default study (minutes)")
    parser.add_argument("--only", help="comma-separated names to measure (default: all but the optional)")
    args = parser.parse_args()
    chosen = dict(COMMANDS)
    if args.only:
        wanted = args.only.split(",")
        chosen = {k: v for k, v in {**COMMANDS, **OPTIONAL}.items() if k in wanted}
    for flag in ("tests", "study"):
        if getattr(args, flag):
            chosen[flag] = OPTIONAL[flag]
    kept = earlier_rows()
    rows = []
    for name, (command, what) in chosen.items():
        repeats = 1 if name in OPTIONAL else args.repeats
        load = os.getloadavg()[0]
        runs = [run_once(command) for _ in range(repeats)]
        wall, cpu = (float(np.median([r[i] for r in runs])) for i in (0, 1))
        shown = " ".join(a if "{tmp}" not in a else a.replace("{tmp}/", "") for a in command)
        shown = shown.replace(sys.executable, "python").replace(str(ROOT) + "/", "")
        # On an idle 2-core machine the wall time is the CPU time spread over the processes that
        # compute at once; under load the measured wall time says more about the other jobs.
        idle = wall if load <= (os.cpu_count() or 1) else max(cpu / PARALLEL.get(name, 1), 0.1)
        kept[name] = (
            f"| {name} | `{shown}` | {what} | {wall:.1f} | {cpu:.1f} | {load:.1f} | {idle:.1f} | {repeats} |"
        )
        print(kept[name], flush=True)
    order = [*COMMANDS, *OPTIONAL]
    rows = [kept[n] for n in sorted(kept, key=lambda n: order.index(n) if n in order else len(order))]
    body = "\n".join(
        [
            "## Commands: what a user waits for",
            "",
            f"`python benchmarks/bench_commands.py` on {machine()}. Each command in a fresh process and",
            "scratch directory; the median wall time, the CPU seconds of the process and its workers, and",
            "the 1-minute load average when it started. *Idle* is what a user with the machine to",
            "themselves waits: the wall time when the load was at most the cores, else the CPU time over",
            "the processes that compute at once (a shared machine's load makes the wall time longer, not",
            "the CPU time). README.md quotes *idle*.",
            "",
            "| name | command | what | wall (s) | CPU (s) | load | idle (s) | runs |",
            "|---|---|---|---|---|---|---|---|",
            *rows,
        ]
    )
    write_section("commands", body)
    rewrite_quotes({m.group("name"): float(m.group("wall")) for m in SECTION_ROW.finditer(body)})


if __name__ == "__main__":
    main()
