"""The one declaration of the columns that missions are written with: CSV files and the SQLite store.

Each column is declared once, in output order, with its SQLite type, what it holds, and the outputs
it appears in. Every writer and the store's schema take their column lists from here:

* ``waypoints.csv`` of ``uavloc reproduce`` (a contract: exactly
  ``scheme,n,x,y,inner,outer,R_relaxed,R_exact,est_x,est_y,err,covered,status,solve_ms``);
* ``seeds.csv`` of ``uavloc reproduce --seeds``;
* the ``waypoints`` and ``episodes`` tables of a study database;
* ``episodes.csv`` of ``uavloc report`` (a contract: exactly
  ``planner,seed,target_x,target_y,final_err,final_R_relaxed,final_R_exact,covered``).

Waypoint columns are attributes of :class:`~uavloc.mission.WaypointRecord` of the same name, except
``seed`` (the mission's).
"""

from __future__ import annotations

from dataclasses import dataclass

WAYPOINTS_CSV, SEEDS_CSV, STORE, EPISODES_CSV = "waypoints.csv", "seeds.csv", "store", "episodes.csv"


@dataclass(frozen=True)
class Column:
    """One column: name, SQLite type, meaning (with units), and the outputs that carry it."""

    name: str
    sql: str
    doc: str
    outputs: frozenset[str]


def _col(name: str, sql: str, doc: str, *outputs: str) -> Column:
    return Column(name, sql, doc, frozenset(outputs))


_ALL = (WAYPOINTS_CSV, SEEDS_CSV, STORE)

WAYPOINT_COLUMNS: tuple[Column, ...] = (
    _col("scheme", "TEXT", "planner name", WAYPOINTS_CSV, SEEDS_CSV),
    _col("seed", "INTEGER", "root seed of the mission", SEEDS_CSV),
    _col("n", "INTEGER", "waypoint index; n <= 0 are the initial waypoints, n = 0 is u_0", *_ALL),
    _col("x", "REAL", "waypoint east, m", *_ALL),
    _col("y", "REAL", "waypoint north, m", *_ALL),
    _col("inner", "REAL", "inner radius I_n of the waypoint's annulus, m", WAYPOINTS_CSV, STORE),
    _col("outer", "REAL", "outer radius O_n of the waypoint's annulus, m", WAYPOINTS_CSV, STORE),
    _col("R_relaxed", "REAL", "relaxed Chebyshev radius (16) of S_n, m", *_ALL),
    _col("R_exact", "REAL", "exact Chebyshev radius of S_n, m (empty if S_n is empty)", *_ALL),
    _col("est_x", "REAL", "estimate p_proj east, m", WAYPOINTS_CSV, STORE),
    _col("est_y", "REAL", "estimate p_proj north, m", WAYPOINTS_CSV, STORE),
    _col("err", "REAL", "|p_proj - p_s|, m", *_ALL),
    _col("covered", "INTEGER", "1 if the target lies in S_n", *_ALL),
    _col("status", "TEXT", "the planner's status for the waypoint", WAYPOINTS_CSV, STORE),
    _col("solve_ms", "REAL", "the planner's wall time for the waypoint, ms", *_ALL),
    _col("err_relaxed", "REAL", "error of the relaxed centre, m", STORE),
    _col("err_exact", "REAL", "error of the exact Chebyshev centre, m", STORE),
    _col("err_ml", "REAL", "error of the maximum-likelihood estimate, m", STORE),
    _col("empty", "INTEGER", "1 if S_n is empty", STORE),
    _col("iterations", "INTEGER", "iterations of the planner's method", STORE),
)

EPISODE_COLUMNS: tuple[Column, ...] = (
    _col("scenario", "TEXT NOT NULL REFERENCES scenarios(digest)", "scenario digest", STORE),
    _col("planner", "TEXT NOT NULL", "planner name", STORE, EPISODES_CSV),
    _col("config", "TEXT NOT NULL REFERENCES configs(digest)", "digest of the settings", STORE),
    _col("root_seed", "INTEGER NOT NULL", "root seed of the sweep", STORE),
    _col("seed", "INTEGER NOT NULL", "episode seed", STORE, EPISODES_CSV),
    _col("target_x", "REAL NOT NULL", "target east, m", STORE, EPISODES_CSV),
    _col("target_y", "REAL NOT NULL", "target north, m", STORE, EPISODES_CSV),
    _col("final_err", "REAL", "final |p_proj - p_s|, m", STORE, EPISODES_CSV),
    _col("final_R_relaxed", "REAL", "final relaxed radius, m", STORE, EPISODES_CSV),
    _col("final_R_exact", "REAL", "final exact radius, m", STORE, EPISODES_CSV),
    _col("covered", "INTEGER NOT NULL", "1 if the target lies in S_N", STORE, EPISODES_CSV),
    _col("fallbacks", "INTEGER NOT NULL", "waypoints where the planner fell back", STORE),
    _col("wall_s", "REAL NOT NULL", "episode wall time, s", STORE),
    _col("version", "TEXT NOT NULL", "uavloc version that flew it", STORE),
    _col("finished_at", "TEXT NOT NULL", "time it was stored", STORE),
)


def names(columns: tuple[Column, ...], output: str) -> tuple[str, ...]:
    """The names of ``columns`` that ``output`` carries, in declared order."""
    return tuple(c.name for c in columns if output in c.outputs)


def sql_columns(columns: tuple[Column, ...]) -> str:
    """``name TYPE, ...`` of the store's columns, for ``CREATE TABLE``."""
    return ",\n    ".join(f"{c.name} {c.sql}" for c in columns if STORE in c.outputs)
