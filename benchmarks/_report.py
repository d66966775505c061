"""Shared by the benchmark scripts: timing helpers and BENCHMARKS.md section writing."""

from __future__ import annotations

import os
import platform
import re
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS_MD = ROOT / "BENCHMARKS.md"
HEADER = """# Benchmarks

Measured by the scripts in `benchmarks/`, each writing its own section below. Medians over many
cases, all paths of a comparison run side by side in one process on the same inputs, so machine
noise hits them alike. The machine is shared and noisy; timings are never asserted in tests.
"""


def machine() -> str:
    import numpy
    import scipy

    cpu = platform.processor() or platform.machine()
    versions = f"Python {platform.python_version()}, numpy {numpy.__version__}, scipy {scipy.__version__}"
    return f"{cpu}, {os.cpu_count()} cores, {versions}; {time.strftime('%Y-%m-%d')}"


def best_of(fn, repeats: int) -> float:
    """Smallest wall time of ``repeats`` calls of ``fn()``, seconds."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def stats_row(name: str, seconds, unit: str = "us") -> str:
    scale = {"us": 1e6, "ms": 1e3, "s": 1.0}[unit]
    s = np.asarray(seconds) * scale
    return (
        f"| {name} | {np.median(s):.1f} | {np.percentile(s, 25):.1f} | {np.percentile(s, 75):.1f} "
        f"| {np.percentile(s, 95):.1f} |"
    )


def write_section(name: str, body: str) -> None:
    """Replace (or append) the section ``name`` of BENCHMARKS.md."""
    text = BENCHMARKS_MD.read_text() if BENCHMARKS_MD.exists() else HEADER
    begin, end = f"<!-- begin {name} -->", f"<!-- end {name} -->"
    block = f"{begin}\n{body.strip()}\n{end}"
    if begin in text:
        text = re.sub(re.escape(begin) + r".*?" + re.escape(end), lambda _: block, text, flags=re.S)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    BENCHMARKS_MD.write_text(text)


def user_environment(**extra: str) -> dict[str, str]:
    """The environment of a command timed as a user runs it: bytecode caching on.

    A job runner may set PYTHONDONTWRITEBYTECODE, which makes every fresh process compile
    uavloc's sources again; a user's Python writes the bytecode once and loads it after.
    """
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.update(extra)
    return env


def niced_jobs() -> str:
    """A sentence on the processes running at a nice level of 19 (background jobs), if any."""
    count = 0
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except (OSError, IndexError):
            continue
        # After the command name: state is field 3 of stat(5), nice field 19.
        if len(fields) > 16 and int(fields[16]) >= 19 and fields[0] in "RD":
            count += 1
    if not count:
        return ""
    return (
        f" {count} background process(es) computed at nice 19 meanwhile (they yield the CPU to a"
        " normal-priority job, but share caches and memory bandwidth)."
    )
