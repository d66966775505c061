"""docs/gym.md's "Speed" numbers against the "gym" section of BENCHMARKS.md, which measures them.

``python benchmarks/bench_gym.py`` rewrites that section; every number the docs quote there (a
time, a ratio, a rate, a percentage) must appear in it, so a re-run that moves one fails here
until the docs are updated.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"(?<![\w.])(\d+(?:\.\d+)?)(x| ms| s|%| transitions/s)")


def _section(text: str, begin: str, end: str) -> str:
    assert begin in text, begin
    return text.split(begin, 1)[1].split(end, 1)[0]


def test_every_speed_number_in_the_docs_is_the_measured_one():
    docs = _section((ROOT / "docs" / "gym.md").read_text(encoding="utf-8"), "## Speed", "\n## ")
    measured = _section((ROOT / "BENCHMARKS.md").read_text(encoding="utf-8"), "<!-- begin gym -->", "<!-- end gym -->")
    quoted = {m.group(0) for m in NUMBER.finditer(docs)} - {"5 ms", "1.7x", "2.0x", "2x"}  # the targets, 2 cores
    assert len(quoted) >= 8, quoted  # the section quotes the measurement, not only prose
    missing = sorted(q for q in quoted if q not in measured)
    assert not missing, f"docs/gym.md quotes numbers that BENCHMARKS.md's gym section does not measure: {missing}"
