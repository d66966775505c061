"""docs/gym.md's "Speed" numbers against the "gym" section of BENCHMARKS.md, which measures them.

``python benchmarks/bench_gym.py`` rewrites that section; every number the docs quote there (a
time, a ratio, a percentage) must appear in it, so a re-run that moves one fails here until the
docs are updated.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NUMBER = re.compile(r"(?<![\w.])(\d+(?:\.\d+)?)(x| ms| s|%)(?!\w)")
TARGETS = {"5 ms", "1.7x", "2.0x"}  # the targets, and what 2 idle cores give


def _section(path: Path, begin: str, end: str) -> str:
    text = path.read_text(encoding="utf-8")
    assert begin in text, (path, begin)
    return text.split(begin, 1)[1].split(end, 1)[0]


def test_every_speed_number_in_the_docs_is_the_measured_one():
    docs = _section(ROOT / "docs" / "gym.md", "## Speed", "\n## ")
    measured = _section(ROOT / "BENCHMARKS.md", "<!-- begin gym -->", "<!-- end gym -->")
    quoted = {m.group(0) for m in NUMBER.finditer(docs)} - TARGETS
    assert len(quoted) >= 8, quoted  # the section quotes the measurement, not only prose
    missing = sorted(q for q in quoted if q not in measured)
    assert not missing, f"docs/gym.md's Speed quotes numbers the gym section does not measure: {missing}"
