"""The embedded results store: one SQLite file per study.

Tables:

* ``runs``: one row per ``uavloc sweep`` invocation (time, package version, configuration);
* ``scenarios``: every scenario's parameters, by digest;
* ``configs``: every (mission + planner) settings block, by digest;
* ``episodes``: one row per finished episode, unique on its key
  ``(scenario, planner, config, root_seed, seed)``, with its final numbers;
* ``waypoints``: one row per waypoint of each episode.

An episode and its waypoints are written in **one transaction**, so a process killed at any moment
leaves either the whole episode or nothing of it. The database runs in WAL mode, so a report may
read it while a sweep writes. Writing an episode whose key is already present changes nothing
(no duplicate rows), which is what makes re-running a sweep resume it.
"""

from __future__ import annotations

import json
import sqlite3
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavloc.errors import ConfigError
from uavloc.experiments.columns import EPISODE_COLUMNS, STORE, WAYPOINT_COLUMNS, names, sql_columns

WAYPOINT_FIELDS: tuple[str, ...] = names(WAYPOINT_COLUMNS, STORE)
EPISODE_FIELDS: tuple[str, ...] = names(EPISODE_COLUMNS, STORE)

SCHEMA = f"""
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY, started_at TEXT NOT NULL, version TEXT NOT NULL, config TEXT NOT NULL,
    finished_at TEXT, wall_s REAL, written INTEGER, interrupted INTEGER);
CREATE TABLE IF NOT EXISTS scenarios (digest TEXT PRIMARY KEY, params TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS configs (digest TEXT PRIMARY KEY, planner TEXT NOT NULL, settings TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS episodes (
    id INTEGER PRIMARY KEY,
    {sql_columns(EPISODE_COLUMNS)},
    UNIQUE (scenario, planner, config, root_seed, seed));
CREATE TABLE IF NOT EXISTS waypoints (
    episode INTEGER NOT NULL REFERENCES episodes(id),
    {sql_columns(WAYPOINT_COLUMNS)},
    PRIMARY KEY (episode, n));
"""
EpisodeKey = tuple[str, str, str, int, int]  # scenario digest, planner, config digest, root seed, seed


@dataclass(frozen=True)
class EpisodeResult:
    """A finished episode, ready to store: its key, scenario, settings, summary and waypoint rows."""

    key: EpisodeKey
    scenario_params: dict[str, Any]
    settings: dict[str, Any]
    target: tuple[float, float]
    final: dict[str, Any]  # final_err, final_R_relaxed, final_R_exact, covered, fallbacks
    waypoints: list[tuple[Any, ...]]  # in WAYPOINT_FIELDS order
    wall_s: float


def _check_application_id(path: Path) -> None:
    """Raise unless ``path`` is a SQLite file marked as a uavloc study (reads the header only)."""
    with path.open("rb") as fh:
        header = fh.read(100)
    if len(header) < 100 or not header.startswith(b"SQLite format 3\x00"):
        raise ConfigError(
            f"{str(path)!r} is not a uavloc study database (not an SQLite file); it was left unchanged"
        )
    if int.from_bytes(header[68:72], "big") != APPLICATION_ID:
        raise ConfigError(f"{str(path)!r} is an SQLite database of another program; it was left unchanged")


def _null(x: Any) -> Any:
    """SQLite stores NaN as NULL; keep them apart from real numbers explicitly."""
    return None if isinstance(x, float) and x != x else x


#: SQLite ``application_id`` of a uavloc study ("UAVL"): a file without it is never touched.
APPLICATION_ID = 0x5541564C


class Store:
    """A study's SQLite file. Use as a context manager, or call :meth:`close`.

    A new (or empty) file becomes a study database; an existing file is opened only if its
    ``application_id`` says it is one, so another program's database is never modified.
    ``readonly=True`` (the report) never creates or changes anything.
    """

    def __init__(self, path: str | Path, readonly: bool = False) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise ConfigError(f"{str(self.path)!r} is a directory, not a study database")
        if readonly and not self.path.is_file():
            raise ConfigError(f"study database {str(self.path)!r} does not exist")
        if not self.path.parent.exists():
            raise ConfigError(f"the directory of the database {str(self.path)!r} does not exist")
        fresh = not self.path.exists() or self.path.stat().st_size == 0
        if fresh and readonly:
            raise ConfigError(f"{str(self.path)!r} is empty, not a study database")
        try:
            if not fresh:
                _check_application_id(self.path)
            uri = f"file:{self.path.resolve()}?mode={'ro' if readonly else 'rwc'}"
            self.conn = sqlite3.connect(uri, uri=True, timeout=30.0)
            if not readonly:
                if fresh:
                    self.conn.execute(f"PRAGMA application_id = {APPLICATION_ID}")
                self.conn.execute("PRAGMA journal_mode=WAL")
                self.conn.execute("PRAGMA synchronous=NORMAL")
                self.conn.execute("PRAGMA foreign_keys=ON")
                self.conn.executescript(SCHEMA)
        except sqlite3.DatabaseError as exc:
            raise ConfigError(f"{str(self.path)!r} is not a uavloc study database: {exc}") from None

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection."""
        self.conn.close()

    # ------------------------------------------------------------------ writing
    def start_run(self, version: str, config: dict[str, Any]) -> int:
        """Record that a sweep started, with its configuration and package version; return the run id."""
        with self.conn:
            cur = self.conn.execute(
                "INSERT INTO runs (started_at, version, config) VALUES (?, ?, ?)",
                (time.strftime("%Y-%m-%dT%H:%M:%S%z"), version, json.dumps(config, sort_keys=True)),
            )
        return int(cur.lastrowid)

    def finish_run(self, run: int, wall_s: float, written: int, interrupted: bool) -> None:
        """Record how a sweep run ended."""
        with self.conn:
            self.conn.execute(
                "UPDATE runs SET finished_at = ?, wall_s = ?, written = ?, interrupted = ? WHERE id = ?",
                (time.strftime("%Y-%m-%dT%H:%M:%S%z"), wall_s, written, int(interrupted), run),
            )

    def finished_keys(self) -> set[EpisodeKey]:
        """Keys of every episode already stored."""
        rows = self.conn.execute("SELECT scenario, planner, config, root_seed, seed FROM episodes")
        return {(s, p, c, int(r), int(e)) for s, p, c, r, e in rows}

    def write(self, result: EpisodeResult, version: str) -> bool:
        """Store one finished episode in one transaction; return False if its key was already there."""
        scenario, planner, config, root_seed, seed = result.key
        row = {
            "scenario": scenario,
            "planner": planner,
            "config": config,
            "root_seed": root_seed,
            "seed": seed,
            "target_x": result.target[0],
            "target_y": result.target[1],
            **result.final,
            "wall_s": result.wall_s,
            "version": version,
            "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }
        values = tuple(_null(row[name]) for name in EPISODE_FIELDS)
        try:
            with self.conn:
                self.conn.execute(
                    "INSERT OR IGNORE INTO scenarios VALUES (?, ?)",
                    (scenario, json.dumps(result.scenario_params, sort_keys=True)),
                )
                self.conn.execute(
                    "INSERT OR IGNORE INTO configs VALUES (?, ?, ?)",
                    (config, planner, json.dumps(result.settings, sort_keys=True)),
                )
                marks = ", ".join("?" * len(values))
                cur = self.conn.execute(
                    f"INSERT INTO episodes ({', '.join(EPISODE_FIELDS)}) VALUES ({marks})", values
                )
                episode = cur.lastrowid
                self.conn.executemany(
                    f"INSERT INTO waypoints (episode, {', '.join(WAYPOINT_FIELDS)}) VALUES "
                    f"({', '.join('?' * (len(WAYPOINT_FIELDS) + 1))})",
                    [(episode, *(_null(v) for v in row)) for row in result.waypoints],
                )
        except sqlite3.IntegrityError:
            return False  # the same episode finished twice (e.g. a resubmitted task): keep the first
        return True

    # ------------------------------------------------------------------ reading
    def query(self, sql: str, params: Sequence[Any] | None = None) -> list[tuple[Any, ...]]:
        """Run a read-only query and return its rows."""
        return list(self.conn.execute(sql, params or ()))

    def episodes(self) -> list[dict[str, Any]]:
        """Every episode with its scenario parameters, sorted by planner, target and seed."""
        keys = ("id", *EPISODE_FIELDS, "params")
        cols = ", ".join(f"s.{k}" if k == "params" else f"e.{k}" for k in keys)
        rows = self.conn.execute(
            f"SELECT {cols} FROM episodes e JOIN scenarios s ON s.digest = e.scenario"
            " ORDER BY e.planner, e.target_x, e.target_y, e.root_seed, e.seed, e.scenario"
        )
        out = []
        for row in rows:
            item = dict(zip(keys, row, strict=True))
            item["params"] = json.loads(item["params"])
            out.append(item)
        return out

    def waypoint_rows(self, columns: Iterable[str] = WAYPOINT_FIELDS) -> list[tuple[Any, ...]]:
        """``(episode, planner, *columns)`` of every waypoint, sorted by episode and n."""
        cols = ", ".join(f"w.{c}" for c in columns)
        return list(
            self.conn.execute(
                f"SELECT w.episode, e.planner, {cols} FROM waypoints w JOIN episodes e ON e.id = w.episode"
                " ORDER BY w.episode, w.n"
            )
        )
