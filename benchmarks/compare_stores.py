"""Compare two sweep databases episode by episode, exactly (bit for bit).

``python benchmarks/compare_stores.py A.db B.db`` matches episodes by (scenario, planner, config,
root seed, seed) and compares every stored result: the episode's final numbers and every
waypoint's row, except what measures time (``wall_s``, ``solve_ms``) or names the run
(``version``, ``finished_at``). Floats are compared by their bits (NaN equals NaN). Exit status 0
when every episode of A is in B with equal results, 1 otherwise (the first mismatches printed).
Both files are opened read-only.
"""

from __future__ import annotations

import argparse
import math
import sqlite3
import struct
import sys

KEY = ("scenario", "planner", "config", "root_seed", "seed")
SKIP = {"id", "wall_s", "version", "finished_at", "solve_ms", "episode"}


def _bits(value: object) -> object:
    if isinstance(value, float):
        return ("nan",) if math.isnan(value) else struct.pack("<d", value)
    return value


def _load(path: str) -> dict[tuple, tuple[tuple, list[tuple]]]:
    con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    ep_cols = [r[1] for r in con.execute("PRAGMA table_info(episodes)")]
    wp_cols = [r[1] for r in con.execute("PRAGMA table_info(waypoints)")]
    ep_keep = [c for c in ep_cols if c not in SKIP and c not in KEY]
    wp_keep = [c for c in wp_cols if c not in SKIP]
    waypoints: dict[int, list[tuple]] = {}
    for row in con.execute(f"SELECT episode, {', '.join(wp_keep)} FROM waypoints ORDER BY episode, n"):
        waypoints.setdefault(row[0], []).append(tuple(_bits(v) for v in row[1:]))
    out = {}
    for row in con.execute(f"SELECT id, {', '.join(KEY)}, {', '.join(ep_keep)} FROM episodes"):
        key = row[1 : 1 + len(KEY)]
        out[key] = (tuple(_bits(v) for v in row[1 + len(KEY) :]), waypoints.get(row[0], []))
    con.close()
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a")
    parser.add_argument("b")
    args = parser.parse_args()
    a, b = _load(args.a), _load(args.b)
    missing = [k for k in a if k not in b]
    differ = [k for k in a if k in b and a[k] != b[k]]
    for k in differ[:10]:
        wa, wb = a[k][1], b[k][1]
        pairs = zip(wa, wb, strict=False)  # lengths may differ: compare the common rows
        n = next((i for i, (x, y) in enumerate(pairs) if x != y), min(len(wa), len(wb)))
        print(f"differs: planner {k[1]} seed {k[4]} scenario {k[0][:10]}: first at waypoint row {n}")
    print(f"{len(a)} episodes in A, {len(b)} in B; {len(missing)} of A missing in B; {len(differ)} differ")
    return 0 if not missing and not differ else 1


if __name__ == "__main__":
    sys.exit(main())
