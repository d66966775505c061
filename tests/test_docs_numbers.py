"""Numbers the documentation states, against the committed outputs that measure them.

Times: README.md, REPRODUCTION.md and docs/tutorial.md quote a command's time after ``<!-- time: NAME -->``;
``benchmarks/bench_commands.py`` measures it into BENCHMARKS.md's "Commands" section (and
rewrites the quotes). A quote more than 20% from the measured time (the *idle* column: what a
user with the machine to themselves waits) fails here, as does a quote of a command that was
never measured.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ROW = re.compile(
    r"^\| (?P<name>[\w-]+) \| `.*` \| .* \| [\d.]+ \| [\d.]+ \| [\d.]+ \| (?P<wall>[\d.]+) \| \d+ \|$", re.M
)
QUOTE = re.compile(r"<!-- time: (?P<name>[\w-]+) -->about (?P<value>[\d.]+) (?P<unit>s|min)")


def measured() -> dict[str, float]:
    text = (ROOT / "BENCHMARKS.md").read_text(encoding="utf-8")
    section = text.split("<!-- begin commands -->")[1].split("<!-- end commands -->")[0]
    return {m.group("name"): float(m.group("wall")) for m in ROW.finditer(section)}


@pytest.mark.parametrize("doc", ["README.md", "REPRODUCTION.md", "docs/tutorial.md"])
def test_every_quoted_time_is_the_measured_one(doc):
    walls = measured()
    quotes = list(QUOTE.finditer((ROOT / doc).read_text(encoding="utf-8")))
    if doc == "README.md":
        assert {q.group("name") for q in quotes} >= {"reproduce", "tests"}
    for q in quotes:
        name = q.group("name")
        assert name in walls, f"{doc} quotes the time of {name!r}, which BENCHMARKS.md does not measure"
        seconds = float(q.group("value")) * (60 if q.group("unit") == "min" else 1)
        # 20%, and the rounding to whole seconds of a short command
        assert abs(seconds - walls[name]) <= 0.2 * walls[name] + 0.5, (doc, name, seconds, walls[name])


def _study_numbers():
    import importlib.util

    spec = importlib.util.spec_from_file_location("study_numbers", ROOT / "scripts" / "study_numbers.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_study_md_says_what_the_committed_study_report_shows():
    assert _study_numbers().main(["--check"]) == 0


@pytest.mark.parametrize(
    ("old", "new", "named"),
    [
        ("is 16% below the orbit", "is 15% below the orbit", "15%"),  # a derived comparison
        ("travel-limited oracle\n  (0.402 m)", "travel-limited oracle\n  (0.412 m)", "0.412"),  # a median
        ("| **exact** | 200 |", "| **exact** | 201 |", "leaderboard"),  # a generated table
        ("on 74-95% of the targets", "on 74-92% of the targets", "92%"),  # the held-out copy
    ],
)
def test_a_study_md_that_drifted_fails_the_check(tmp_path, monkeypatch, capsys, old, new, named):
    module = _study_numbers()
    text = (ROOT / "STUDY.md").read_text(encoding="utf-8")
    assert old in text
    tampered = tmp_path / "STUDY.md"
    tampered.write_text(text.replace(old, new, 1), encoding="utf-8")
    monkeypatch.setattr(module, "STUDY", tampered)
    assert module.main(["--check"]) == 1
    assert named in capsys.readouterr().err
