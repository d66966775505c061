"""Monte-Carlo sweeps: a grid of scenarios x planners x seeds, resumable, on processes or dask.

A sweep is described by the ``[sweep]`` table of a config TOML (beside ``[scenario]``,
``[mission]`` and ``[planners.NAME]``) or by command-line flags::

    [sweep]
    planners = ["alg1", "alg2", "crb"]   # default: every registered planner
    targets = 50                         # random targets, uniform in the area, drawn from `seed`;
                                         # or a list of [x, y] points
    seeds = 4                            # episode seeds 0..seeds-1 for every scenario and planner
    seed = 1                             # the root seed
    [sweep.grid]                         # optional axes over Scenario fields (Cartesian product)
    confidence = [0.9, 0.99]
    samples_per_waypoint = [21, 41]

**Episodes and their randomness.** Every episode has a key: the scenario's digest, the planner,
the digest of its settings, the root seed and its seed. Its random streams are spawned from
``SeedSequence([root seed, scenario digest, seed])``. So results depend neither on the number of
workers nor on their order. The planner is deliberately left out of the stream: all planners of
a scenario and seed see the same standardized measurement noise, a paired comparison. Finished
episodes are skipped when the same sweep runs again, so an interrupted sweep resumes.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import json
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavloc.errors import ConfigError, ScenarioError
from uavloc.experiments.config import RunConfig, parse_config
from uavloc.experiments.parallel import imap_unordered
from uavloc.experiments.store import WAYPOINT_FIELDS, EpisodeKey, EpisodeResult, Store
from uavloc.mission import MissionSettings, fly
from uavloc.planners import BUILTIN_PLANNERS, make_planner, planner_class
from uavloc.runtime import single_threaded_blas
from uavloc.scenario import Scenario


@dataclass(frozen=True)
class SweepSpec:
    """What to sweep: planners, targets, seeds and scenario axes.

    Attributes
    ----------
    planners : tuple of str
        Planner names (built-ins or plugins); every built-in planner by default.
    targets : int or tuple of (float, float)
        Number of random targets (uniform in the area, from the root seed) or explicit targets.
    seeds : int
        Episode seeds ``0..seeds-1`` per scenario and planner.
    seed : int
        Root seed.
    grid : dict
        Scenario field -> list of values; every combination is a scenario (times every target).
    """

    planners: tuple[str, ...] = tuple(BUILTIN_PLANNERS)
    targets: int | tuple[tuple[float, float], ...] = 50
    seeds: int = 4
    seed: int = 1
    grid: dict[str, tuple[Any, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in self.planners:
            planner_class(name)  # a one-line ConfigError for an unknown planner or a broken plugin
        if not self.planners:
            raise ConfigError("a sweep needs at least one planner")
        if isinstance(self.targets, int) and self.targets < 1:
            raise ConfigError(f"targets = {self.targets} must be >= 1 (or a list of [x, y] points)")
        if self.seeds < 1:
            raise ConfigError(f"seeds = {self.seeds} must be >= 1")
        if not 0 <= self.seed < 2**63:
            raise ConfigError(f"seed = {self.seed} must be in [0, 2^63)")
        fields = {f.name for f in dataclasses.fields(Scenario)} - {"target_m"}
        for axis, values in self.grid.items():
            if axis not in fields:
                raise ConfigError(
                    f"[sweep.grid] {axis!r} is not a scenario field; choose from {', '.join(sorted(fields))}"
                )
            if not values:
                raise ConfigError(f"[sweep.grid] {axis} needs at least one value")


@dataclass(frozen=True)
class Episode:
    """One mission to fly: a scenario, a planner with its settings, and the seeds."""

    scenario: Scenario
    planner: str
    settings: dict[str, Any]
    mission: MissionSettings
    root_seed: int
    seed: int

    @property
    def config_digest(self) -> str:
        """Digest of the planner's and the mission's settings."""
        blob = json.dumps(
            {"planner": self.planner, "settings": self.settings, "mission": dataclasses.asdict(self.mission)},
            sort_keys=True,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    @property
    def key(self) -> EpisodeKey:
        """``(scenario digest, planner, config digest, root seed, seed)``."""
        return (self.scenario.digest(), self.planner, self.config_digest, self.root_seed, self.seed)

    def seed_sequence(self) -> np.random.SeedSequence:
        """The episode's random root: from the root seed, the scenario and the seed (not the planner)."""
        return np.random.SeedSequence([self.root_seed, int(self.scenario.digest(), 16), self.seed])


def parse_spec(table: dict[str, Any]) -> SweepSpec:
    """Build a :class:`SweepSpec` from a decoded ``[sweep]`` table."""
    known = {"planners", "targets", "seeds", "seed", "grid"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ConfigError(f"[sweep] unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(known))}")
    kwargs: dict[str, Any] = {}
    if "planners" in table:
        names = table["planners"]
        if not isinstance(names, list) or not all(isinstance(p, str) for p in names):
            raise ConfigError(f"[sweep] planners must be a list of planner names, got {names!r}")
        kwargs["planners"] = tuple(names)
    if "targets" in table:
        t = table["targets"]
        if isinstance(t, int) and not isinstance(t, bool):
            kwargs["targets"] = t
        else:
            ok = (
                isinstance(t, list)
                and t
                and all(
                    isinstance(p, list)
                    and len(p) == 2
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in p)
                    for p in t
                )
            )
            if not ok:
                raise ConfigError("[sweep] targets must be a count or a non-empty list of [x, y] points")
            kwargs["targets"] = tuple((float(x), float(y)) for x, y in t)
    for key in ("seeds", "seed"):
        if key in table:
            if not isinstance(table[key], int) or isinstance(table[key], bool):
                raise ConfigError(f"[sweep] {key} must be an integer, got {table[key]!r}")
            kwargs[key] = table[key]
    grid = table.get("grid", {})
    if not isinstance(grid, dict):
        raise ConfigError("[sweep.grid] must be a table of scenario field = [values]")
    kwargs["grid"] = {k: tuple(v) if isinstance(v, list) else (v,) for k, v in grid.items()}
    return SweepSpec(**kwargs)


def load_sweep(data: dict[str, Any], source: str, overrides: dict[str, Any]) -> tuple[RunConfig, SweepSpec]:
    """Parse a whole sweep config (decoded TOML) and apply command-line overrides."""
    config = parse_config(data, source)
    try:
        spec = parse_spec(data.get("sweep", {}))
        return config, dataclasses.replace(spec, **{k: v for k, v in overrides.items() if v is not None})
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None


def episodes(config: RunConfig, spec: SweepSpec) -> list[Episode]:
    """Enumerate the sweep's episodes in a fixed order (grid, target, planner, seed)."""
    base = config.scenario
    axes = list(spec.grid.items())
    out: list[Episode] = []
    for combo in itertools.product(*(values for _, values in axes)) if axes else [()]:
        changes = {name: value for (name, _), value in zip(axes, combo, strict=True)}
        try:
            scenario = base.replace(**changes)
        except ScenarioError as exc:
            raise ConfigError(f"[sweep.grid] {exc}") from None
        if isinstance(spec.targets, int):
            rng = np.random.default_rng(np.random.SeedSequence([spec.seed, int(scenario.digest(), 16)]))
            targets = [
                tuple(v) for v in rng.uniform(0.0, 1.0, (spec.targets, 2)) * np.asarray(scenario.area_m)
            ]
        else:
            targets = list(spec.targets)
        for target in targets:
            try:
                sc = scenario.replace(target_m=tuple(float(v) for v in target))
            except ScenarioError as exc:
                raise ConfigError(f"[sweep] targets: {exc}") from None
            for planner in spec.planners:
                settings = config.planner_settings.get(planner, {})
                for seed in range(spec.seeds):
                    out.append(Episode(sc, planner, settings, config.mission, spec.seed, seed))
    return out


@dataclass(frozen=True)
class EpisodeFailure:
    """An episode that raised (a bug, not a solver failure: those fall back inside the mission)."""

    key: EpisodeKey
    message: str


def run_episode_safely(episode: Episode) -> EpisodeResult | EpisodeFailure:
    """:func:`run_episode`, returning a failure instead of raising, so one bad episode cannot stop a sweep."""
    single_threaded_blas()
    try:
        return run_episode(episode)
    except Exception as exc:  # reported per episode; the sweep goes on
        return EpisodeFailure(episode.key, f"{type(exc).__name__}: {exc}".splitlines()[0])


def run_episode(episode: Episode) -> EpisodeResult:
    """Fly one episode (in whatever process) and package its result for the store."""
    t0 = time.perf_counter()
    planner = make_planner(episode.planner, solver_path=episode.mission.solver_path, **episode.settings)
    res = fly(episode.scenario, planner, episode.seed_sequence(), episode.mission, scheme=episode.planner)
    # Booleans are stored as SQLite integers; every column is a field of the record.
    rows = [tuple(getattr(r, c) for c in WAYPOINT_FIELDS) for r in res.records]
    last = res.final
    final = {
        "final_err": last.err,
        "final_R_relaxed": last.R_relaxed,
        "final_R_exact": last.R_exact,
        "covered": last.covered,
        "fallbacks": sum(r.status.startswith("fallback") for r in res.records),
    }
    return EpisodeResult(
        episode.key,
        episode.scenario.to_dict(),
        {"planner": episode.settings, "mission": dataclasses.asdict(episode.mission)},
        episode.scenario.target_m,
        final,
        rows,
        time.perf_counter() - t0,
    )


# --------------------------------------------------------------------------- executors
def _local(tasks: Sequence[Episode], workers: int) -> Iterator[EpisodeResult | EpisodeFailure]:
    """Run tasks here (1 worker) or on spawned worker processes, yielding as they finish."""
    return imap_unordered(run_episode_safely, tasks, workers)


def connect(address: str) -> Any:
    """Connect to a dask.distributed scheduler, or raise a one-line :class:`ConfigError`."""
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - dask is a dev/optional dependency
        raise ConfigError("--scheduler needs dask.distributed: pip install 'uavloc[distributed]'") from None
    try:
        return Client(address, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(f"cannot reach the dask scheduler at {address}: {exc}".splitlines()[0]) from None


def _dask(tasks: Sequence[Episode], client: Any) -> Iterator[EpisodeResult | EpisodeFailure]:
    """Run tasks on a dask.distributed cluster, yielding as they finish."""
    from distributed import as_completed

    futures: list[Any] = []
    try:
        futures = client.map(run_episode_safely, list(tasks), pure=False)
        for fut in as_completed(futures):
            yield fut.result()
    finally:
        client.cancel(futures)
        client.close()


@dataclass
class SweepReport:
    """What a sweep run did."""

    total: int
    skipped: int
    written: int
    duplicates: int
    wall_s: float
    interrupted: bool = False
    failures: list[EpisodeFailure] = field(default_factory=list)


def run_sweep(
    store: Store,
    config: RunConfig,
    spec: SweepSpec,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepReport:
    """Run the sweep's unfinished episodes and store each as it finishes.

    ``progress(done, total)`` is called after each stored episode (``total`` counts only the
    episodes this run has to fly). Ctrl-C stops the run: finished episodes are kept, and the
    returned report says ``interrupted``.
    """
    from uavloc import __version__

    t0 = time.perf_counter()
    all_eps = episodes(config, spec)
    client = connect(scheduler) if scheduler else None  # fail before touching the store
    done = store.finished_keys()
    todo = [e for e in all_eps if e.key not in done]
    run = store.start_run(
        __version__,
        {**config.to_dict(), "sweep": _spec_dict(spec), "workers": workers, "scheduler": scheduler},
    )
    report = SweepReport(
        total=len(all_eps), skipped=len(all_eps) - len(todo), written=0, duplicates=0, wall_s=0.0
    )
    stream = _dask(todo, client) if client is not None else _local(todo, workers)
    try:
        for result in stream:
            if isinstance(result, EpisodeFailure):
                report.failures.append(result)
            elif store.write(result, __version__):
                report.written += 1
            else:
                report.duplicates += 1
            if progress:
                progress(report.written + report.duplicates + len(report.failures), len(todo))
    except KeyboardInterrupt:
        report.interrupted = True
    finally:
        stream.close()
        report.wall_s = time.perf_counter() - t0
        store.finish_run(run, report.wall_s, report.written, report.interrupted)
    return report


def _spec_dict(spec: SweepSpec) -> dict[str, Any]:
    d = dataclasses.asdict(spec)
    d["grid"] = {k: list(v) for k, v in spec.grid.items()}
    return d


def episodes_per_second(report: SweepReport) -> float:
    """Throughput of a run (nan if it flew nothing)."""
    return report.written / report.wall_s if report.written and report.wall_s > 0 else math.nan
