"""The embedded results store: one SQLite file per study.

Tables:

* ``runs``: one row per ``uavloc sweep`` invocation (time, package version, configuration);
* ``scenarios``: every scenario's parameters, by digest;
* ``configs``: every (mission + planner) settings block, by digest;
* ``episodes``: one row per finished episode, unique on its key
  ``(scenario, planner, config, root_seed, seed)``, with its final numbers;
* ``waypoints``: one row per waypoint of each episode;
* ``claims``: the episodes a running sweep is flying: key, run, process id, host, process start
  and claim time. A claim is committed before the episode is handed to a worker, so two sweeps
  on one database fly disjoint episodes. Claims of a process that is no longer alive are stale
  and are taken over.

An episode and its waypoints are written in **one transaction** (which also drops its claim), so a
process killed at any moment leaves either the whole episode or nothing of it. The database runs
in WAL mode, so a report may read it while a sweep writes; :meth:`Store.snapshot` gives the
report one read transaction, so all its queries see the same commit; it reads the rows as typed
records (:mod:`uavloc.experiments.records`). Writing an episode whose key is already present
changes nothing (no duplicate rows), which is what makes re-running a sweep resume it.

Every failure of the file or the machine (disk full, read-only or immutable file, damaged
database) is a one-line :class:`~uavloc.errors.StorageError` naming the file and what was kept.
"""

from __future__ import annotations

import json
import os
import socket
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uavloc.errors import ConfigError, StorageError, os_reason
from uavloc.experiments.columns import EPISODE_COLUMNS, STORE, WAYPOINT_COLUMNS, names, sql_columns
from uavloc.experiments.records import EpisodeRow, WaypointRow

WAYPOINT_FIELDS: tuple[str, ...] = names(WAYPOINT_COLUMNS, STORE)
#: Longest text uavloc writes into a study database, characters, by column (others: 512), and the
#: longest JSON of a scenario's parameters or settings: a report refuses longer ones.
MAX_TEXT_CHARS: dict[str, int] = {"planner": 64, "scheme": 64}
MAX_JSON_CHARS = 65_536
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
CREATE TABLE IF NOT EXISTS claims (
    scenario TEXT NOT NULL, planner TEXT NOT NULL, config TEXT NOT NULL, root_seed INTEGER NOT NULL,
    seed INTEGER NOT NULL, run INTEGER NOT NULL, pid INTEGER NOT NULL, host TEXT NOT NULL,
    process_start TEXT NOT NULL, claimed_at REAL NOT NULL,
    PRIMARY KEY (scenario, planner, config, root_seed, seed));
"""
EpisodeKey = tuple[str, str, str, int, int]  # scenario digest, planner, config digest, root seed, seed

#: A claim from another host (whose process cannot be checked from here) is taken over after this
#: many seconds. SQLite's WAL needs every writer on one host, so this is only a last resort.
CLAIM_TTL_S = 6 * 3600.0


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


@dataclass(frozen=True)
class Owner:
    """The process that claims episodes: its run, pid, host and start time (pids are reused)."""

    run: int
    pid: int
    host: str
    process_start: str

    @classmethod
    def this_process(cls, run: int) -> Owner:
        """The owner record of the calling process."""
        return cls(run, os.getpid(), socket.gethostname(), _process_start(os.getpid()))


def _process_start(pid: int) -> str:
    """A token that tells this process from a later one with the same pid ('' where unknown)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            stat = fh.read().decode("ascii", "replace")
        return stat[stat.rindex(")") + 2 :].split()[19]  # field 22: start time in clock ticks
    except (OSError, ValueError, IndexError):
        return ""


def _alive(pid: int, process_start: str) -> bool:
    """True if process ``pid`` (started at ``process_start``) still runs on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # it exists, under another user
    except OSError:
        return False
    return not process_start or _process_start(pid) in ("", process_start)


def _check_application_id(path: Path) -> None:
    """Raise unless ``path`` is a SQLite file marked as a uavloc study (reads the header only)."""
    try:
        with path.open("rb") as fh:
            header = fh.read(100)
    except OSError as exc:
        raise StorageError(f"cannot read the study database {str(path)!r}: {os_reason(exc)}") from None
    if len(header) < 100 or not header.startswith(b"SQLite format 3\x00"):
        raise ConfigError(
            f"{str(path)!r} is not a uavloc study database (not an SQLite file); it was left unchanged"
        )
    if int.from_bytes(header[68:72], "big") != APPLICATION_ID:
        raise ConfigError(f"{str(path)!r} is an SQLite database of another program; it was left unchanged")


def _null(x: Any) -> Any:
    """SQLite stores NaN as NULL; keep them apart from real numbers explicitly."""
    return None if isinstance(x, float) and x != x else x


def _writable(path: Path) -> bool:
    return os.access(path, os.W_OK)


#: SQLite ``application_id`` of a uavloc study ("UAVL"): a file without it is never touched.
APPLICATION_ID = 0x5541564C


class Store:
    """A study's SQLite file. Use as a context manager, or call :meth:`close`.

    A new (or empty) file becomes a study database; an existing file is opened only if its
    ``application_id`` says it is one, so another program's database is never modified.
    ``readonly=True`` (the report) never creates or changes anything; it also reads a database
    on a read-only filesystem.
    """

    def __init__(self, path: str | Path, readonly: bool = False) -> None:
        self.path = Path(path)
        name = str(self.path)
        if "\0" in name:
            raise ConfigError(f"the database path {name!r} contains a NUL byte")
        if self.path.is_dir():
            raise ConfigError(f"{name!r} is a directory, not a study database")
        if readonly and not self.path.exists():
            raise ConfigError(f"study database {name!r} does not exist")
        if self.path.exists() and not self.path.is_file():
            raise ConfigError(f"{name!r} is not a regular file, so not a study database")
        if self.path.parent.exists() and not self.path.parent.is_dir():
            raise ConfigError(f"{str(self.path.parent)!r}, the directory of the database, is not a directory")
        if not self.path.parent.exists():
            if readonly:
                raise ConfigError(f"the directory of the database {name!r} does not exist")
            try:  # a new study in a new directory, as `--out` directories are made
                self.path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise StorageError(f"cannot create the directory of {name!r}: {os_reason(exc)}") from None
        fresh = not self.path.exists() or self.path.stat().st_size == 0
        if fresh and readonly:
            raise ConfigError(f"{name!r} is empty, not a study database")
        if not fresh:
            _check_application_id(self.path)
        self.readonly = readonly
        if readonly:
            self.conn = self._open_readonly()
        else:
            self._check_can_write(fresh)
            self.conn = self._open_writer(fresh)

    # ------------------------------------------------------------------ opening
    def _uri(self, **params: str) -> str:
        query = "&".join(f"{k}={v}" for k, v in params.items())
        return f"{self.path.resolve().as_uri()}?{query}"

    def _open_readonly(self) -> sqlite3.Connection:
        try:
            conn = sqlite3.connect(self._uri(mode="ro"), uri=True, timeout=30.0)
            conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
            return conn
        except sqlite3.OperationalError as first:
            # On a read-only filesystem SQLite cannot create the WAL index (-shm), so it cannot
            # open the file at all. No process can be writing it there, so it can be read as an
            # immutable file, unless a -wal file holds changes not yet in the main file.
            wal = Path(f"{self.path}-wal")
            if wal.exists() and wal.stat().st_size > 0:
                raise StorageError(
                    f"cannot read the study database {str(self.path)!r}: {os_reason(first)}; its -wal file "
                    "holds changes that cannot be merged here (copy the database and its -wal file to "
                    "a writable directory)"
                ) from None
            try:
                conn = sqlite3.connect(self._uri(mode="ro", immutable="1"), uri=True)
                conn.execute("SELECT COUNT(*) FROM sqlite_master").fetchone()
                return conn
            except sqlite3.DatabaseError as exc:
                raise self._error("read", exc) from None
        except sqlite3.DatabaseError as exc:
            raise self._error("read", exc) from None

    def _check_can_write(self, fresh: bool) -> None:
        """Refuse before SQLite creates anything if the file, its journals or directory are not writable.

        SQLite would otherwise open an immutable or read-only file read-only without a word, leave
        -wal and -shm files beside it, and fail only at the first write.
        """
        name = str(self.path)
        directory = self.path.resolve().parent
        if not _writable(directory):
            kept = "nothing was created" if fresh else "it was left unchanged"
            raise StorageError(
                f"cannot write the study database {name!r}: its directory is not writable "
                f"(read-only filesystem or permissions); {kept}"
            )
        for path in (self.path, Path(f"{self.path}-wal"), Path(f"{self.path}-shm")):
            if path.exists() and not _writable(path):
                raise StorageError(
                    f"cannot write the study database {name!r}: {str(path)!r} is read-only or immutable; "
                    "it was left unchanged"
                )

    def _open_writer(self, fresh: bool) -> sqlite3.Connection:
        conn = None
        try:
            conn = sqlite3.connect(self._uri(mode="rwc"), uri=True, timeout=30.0)
            if fresh:
                # The mark and the tables in one transaction: a reader of a study being created
                # sees an empty file or a complete study, never a uavloc file without its tables.
                conn.executescript(
                    f"BEGIN IMMEDIATE; PRAGMA application_id = {APPLICATION_ID}; {SCHEMA} COMMIT;"
                )
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            conn.execute("PRAGMA foreign_keys=ON")
            conn.executescript(SCHEMA)
            return conn
        except sqlite3.DatabaseError as exc:
            if conn is not None:
                conn.close()
            raise self._error("open", exc) from None

    def _error(self, doing: str, exc: sqlite3.Error, kept: str = "it was left unchanged") -> Exception:
        """The one-line error of a failed SQLite call on this database (``doing``: open, read, write)."""
        name, reason = str(self.path), os_reason(exc)
        if "malformed" in reason:
            return StorageError(f"the study database {name!r} is damaged ({reason}); {kept}")
        if isinstance(exc, sqlite3.OperationalError):
            return StorageError(f"cannot {doing} the study database {name!r}: {reason}; {kept}")
        return ConfigError(f"{name!r} is not a uavloc study database ({reason}); {kept}")

    @contextmanager
    def _guard(self, doing: str, kept: str = "it was left unchanged") -> Iterator[None]:
        try:
            yield
        except sqlite3.IntegrityError:
            raise
        except sqlite3.Error as exc:
            raise self._error(doing, exc, kept) from None

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the connection (a failure to checkpoint on a full disk loses nothing committed)."""
        with suppress(sqlite3.Error):
            self.conn.close()

    # ------------------------------------------------------------------ writing
    def start_run(self, version: str, config: dict[str, Any]) -> int:
        """Record that a sweep started, with its configuration and package version; return the run id."""
        with self._guard("write", "nothing was flown"), self.conn:
            cur = self.conn.execute(
                "INSERT INTO runs (started_at, version, config) VALUES (?, ?, ?)",
                (time.strftime("%Y-%m-%dT%H:%M:%S%z"), version, json.dumps(config, sort_keys=True)),
            )
        return int(cur.lastrowid)

    def finish_run(self, run: int, wall_s: float, written: int, interrupted: bool) -> None:
        """Record how a sweep run ended."""
        with self._guard("write", f"the {written} episode(s) it stored are kept"), self.conn:
            self.conn.execute(
                "UPDATE runs SET finished_at = ?, wall_s = ?, written = ?, interrupted = ? WHERE id = ?",
                (time.strftime("%Y-%m-%dT%H:%M:%S%z"), wall_s, written, int(interrupted), run),
            )

    def finished_seeds(
        self, scenario: str, planner: str, config: str, root_seed: int, seeds: range
    ) -> set[int]:
        """The seeds in ``seeds`` of one (scenario, planner, config, root seed) already stored."""
        with self._guard("read"):
            rows = self.conn.execute(
                "SELECT seed FROM episodes WHERE scenario = ? AND planner = ? AND config = ?"
                " AND root_seed = ?"
                " AND seed >= ? AND seed < ?",
                (scenario, planner, config, root_seed, seeds.start, seeds.stop),
            )
            return {int(s) for (s,) in rows}

    def finished_keys(self) -> set[EpisodeKey]:
        """Keys of every episode stored (for tests and small studies: it holds them all in memory)."""
        with self._guard("read"):
            rows = self.conn.execute("SELECT scenario, planner, config, root_seed, seed FROM episodes")
            return {(s, p, c, int(r), int(e)) for s, p, c, r, e in rows}

    def claim(self, keys: Sequence[EpisodeKey], owner: Owner) -> tuple[list[EpisodeKey], int, int]:
        """Claim episodes for ``owner`` in one transaction, committed before they are flown.

        Returns ``(claimed, finished, taken)``: the keys now claimed by ``owner``, and how many of
        the others were already stored or are being flown by another live process. Claims of
        processes that are gone are taken over.
        """
        claimed: list[EpisodeKey] = []
        finished = taken = 0
        now = time.time()
        live: dict[tuple[str, int, str], bool] = {}
        with self._guard("write", "the episodes already stored are kept"):
            self.conn.execute("BEGIN IMMEDIATE")
            try:
                for key in keys:
                    where = "scenario = ? AND planner = ? AND config = ? AND root_seed = ? AND seed = ?"
                    if self.conn.execute(f"SELECT 1 FROM episodes WHERE {where}", key).fetchone():
                        finished += 1
                        continue
                    row = self.conn.execute(
                        f"SELECT run, pid, host, process_start, claimed_at FROM claims WHERE {where}", key
                    ).fetchone()
                    if row is not None and row[0] != owner.run:
                        _, pid, host, start, at = row
                        if host == owner.host:
                            alive = live.setdefault((host, pid, start), _alive(pid, start))
                        else:
                            alive = now - at < CLAIM_TTL_S
                        if alive:
                            taken += 1
                            continue
                    self.conn.execute(
                        "INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                        (*key, owner.run, owner.pid, owner.host, owner.process_start, now),
                    )
                    claimed.append(key)
                self.conn.execute("COMMIT")
            except BaseException:
                self.conn.execute("ROLLBACK")
                raise
        return claimed, finished, taken

    def release(self, owner: Owner, keys: Iterable[EpisodeKey] | None = None) -> None:
        """Drop ``owner``'s claims (all of them, or those of ``keys``): they are not being flown any more."""
        with self._guard("write", "the episodes already stored are kept"), self.conn:
            if keys is None:
                self.conn.execute("DELETE FROM claims WHERE run = ?", (owner.run,))
            else:
                self.conn.executemany(
                    "DELETE FROM claims WHERE scenario = ? AND planner = ? AND config = ? AND root_seed = ?"
                    " AND seed = ? AND run = ?",
                    [(*k, owner.run) for k in keys],
                )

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
            with self._guard("write", "the episodes stored before it are kept"), self.conn:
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
                self.conn.execute(
                    "DELETE FROM claims WHERE scenario = ? AND planner = ? AND config = ? AND root_seed = ?"
                    " AND seed = ?",
                    result.key,
                )
        except sqlite3.IntegrityError as exc:
            if "UNIQUE" not in str(exc):  # a NOT NULL or CHECK failure is a bug, never a duplicate
                raise
            return False  # the same episode finished twice (e.g. a resubmitted task): keep the first
        return True

    # ------------------------------------------------------------------ reading
    @contextmanager
    def snapshot(self) -> Iterator[Store]:
        """One read transaction: every query inside it sees the same commit, even while a sweep writes."""
        with self._guard("read"):
            self.conn.execute("BEGIN")
        try:
            yield self
        finally:
            with suppress(sqlite3.Error):
                self.conn.execute("COMMIT")

    def query(self, sql: str, params: Sequence[Any] | None = None) -> list[tuple[Any, ...]]:
        """Run a read-only query and return its rows."""
        with self._guard("read"):
            return list(self.conn.execute(sql, params or ()))

    def episodes(self) -> list[EpisodeRow]:
        """Every episode with its scenario parameters and settings, sorted by planner, target and seed."""
        keys = ("id", *EPISODE_FIELDS, "params", "settings")
        cols = ", ".join(
            "s.params" if k == "params" else "c.settings" if k == "settings" else f"e.{k}" for k in keys
        )
        with self._guard("read"):
            rows = self.conn.execute(
                f"SELECT {cols} FROM episodes e JOIN scenarios s ON s.digest = e.scenario"
                " LEFT JOIN configs c ON c.digest = e.config"
                " ORDER BY e.planner, e.target_x, e.target_y, e.root_seed, e.seed, e.scenario"
            ).fetchall()
        out = []
        for row in rows:
            item = dict(zip(keys, row, strict=True))
            self._check_text(item)
            item["params"] = self._json(item, "params", "scenario parameters")
            item["settings"] = self._json(item, "settings", "settings") if item["settings"] else {}
            out.append(EpisodeRow(**item))
        return out

    def _bad_row(self, item: dict[str, Any], what: str) -> ConfigError:
        return ConfigError(
            f"the study database {str(self.path)!r} is damaged or not written by uavloc: episode "
            f"{item.get('id')} has {what} (docs/limits.md); it was left unchanged"
        )

    def _check_text(self, item: dict[str, Any]) -> None:
        """Refuse a text value longer than uavloc writes (a report's work grows with them)."""
        for key, value in item.items():
            limit = MAX_JSON_CHARS if key in ("params", "settings") else MAX_TEXT_CHARS.get(key, 512)
            if isinstance(value, (str, bytes)) and len(value) > limit:
                raise self._bad_row(item, f"a {key} of {len(value):,} characters; the limit is {limit:,}")

    def _json(self, item: dict[str, Any], key: str, what: str) -> Any:
        try:
            value = json.loads(item[key])
        except (TypeError, ValueError, RecursionError):
            raise self._bad_row(item, f"{what} that are not JSON") from None
        if not isinstance(value, dict):
            raise self._bad_row(item, f"{what} that are not a JSON object")
        return value

    def waypoint_rows(self) -> list[WaypointRow]:
        """Every waypoint, sorted by episode and n."""
        with self._guard("read"):
            rows = self.conn.execute(
                f"SELECT episode, {', '.join(WAYPOINT_FIELDS)} FROM waypoints ORDER BY episode, n"
            ).fetchall()
        # WaypointRow's fields are ("episode", *WAYPOINT_FIELDS) in this order (a test checks it).
        for row in rows:
            for key, value in zip(("episode", *WAYPOINT_FIELDS), row, strict=True):
                if isinstance(value, (str, bytes)) and len(value) > MAX_TEXT_CHARS.get(key, 512):
                    raise self._bad_row(
                        {"id": row[0]}, f"a waypoint's {key} of {len(value):,} characters; the limit is 512"
                    )
        return [WaypointRow(*row) for row in rows]
