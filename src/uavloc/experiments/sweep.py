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

**Bounded work.** The episodes are enumerated as a stream, never as a list: random targets are
drawn in blocks, finished seeds are looked up in blocks, and tasks are handed to the workers a
few at a time. So memory does not grow with the size of the sweep; the limits below bound
its length (``docs/limits.md``).

**Concurrent sweeps.** Each episode is claimed in the database (a committed claim naming the
process) before it is flown, so two sweeps on one database fly disjoint episodes; claims of a
process that died are taken over.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uavloc.errors import ConfigError, ScenarioError, StorageError, exception_line
from uavloc.experiments.config import RunConfig, parse_config
from uavloc.experiments.parallel import imap_unordered, worker_count
from uavloc.experiments.store import WAYPOINT_FIELDS, EpisodeKey, EpisodeResult, Owner, Store
from uavloc.planners import BUILTIN_PLANNERS, make_planner, planner_class
from uavloc.runtime import single_threaded_blas
from uavloc.scenario import Point, Scenario
from uavloc.session import MissionSettings, fly
from uavloc.validation import check_mapping, setting, settings_dict, validate

#: Limits of a sweep (docs/limits.md): random or listed targets, seeds per scenario and planner,
#: scenarios of the grid, and episodes in all. A sweep streams its episodes, so these bound its
#: length, not its memory.
MAX_TARGETS = 100_000
MAX_SEEDS = 100_000
MAX_GRID_SCENARIOS = 10_000
MAX_EPISODES = 10_000_000

#: Random targets are drawn, and finished seeds looked up, this many at a time.
_BLOCK = 4096


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=repr)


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

    planners: tuple[str, ...] = setting(tuple(BUILTIN_PLANNERS), min_len=1, items="planner")
    targets: int | tuple[Point, ...] = setting(
        50, ge=1, limit=MAX_TARGETS, min_len=1, max_len=MAX_TARGETS, items="point"
    )
    seeds: int = setting(4, ge=1, limit=MAX_SEEDS)
    seed: int = setting(1, ge=0, lt=2**63)
    grid: dict[str, tuple[Any, ...]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        validate(self)
        # What the declarations cannot say: names that exist, duplicates, the grid, the total.
        for name in self.planners:
            planner_class(name)  # a one-line ConfigError for an unknown planner or a broken plugin
        twice = sorted({p for p in self.planners if self.planners.count(p) > 1})
        if twice:
            raise ConfigError(f"planners lists {twice[0]!r} more than once")
        if not isinstance(self.targets, int) and len(set(self.targets)) < len(self.targets):
            raise ConfigError("targets lists the same [x, y] point more than once")
        fields = {f.name for f in dataclasses.fields(Scenario)} - {"target_m"}
        for axis, values in self.grid.items():
            if axis not in fields:
                raise ConfigError(
                    f"[sweep.grid] {axis!r} is not a scenario field; choose from {', '.join(sorted(fields))}"
                )
            if not values:
                raise ConfigError(f"[sweep.grid] {axis} needs at least one value")
            if len({_canonical(v) for v in values}) < len(values):
                raise ConfigError(f"[sweep.grid] {axis} lists a value more than once")
        if self.scenario_count > MAX_GRID_SCENARIOS:
            raise ConfigError(
                f"[sweep.grid] makes {self.scenario_count:,} scenarios; the limit is {MAX_GRID_SCENARIOS:,} "
                "(docs/limits.md)"
            )
        if self.size > MAX_EPISODES:
            raise ConfigError(
                f"the sweep has {self.size:,} episodes; the limit is {MAX_EPISODES:,} (docs/limits.md): "
                "split it into several sweeps on one database"
            )

    @property
    def scenario_count(self) -> int:
        """Scenarios of the grid (before the targets)."""
        return math.prod(len(v) for v in self.grid.values())

    @property
    def target_count(self) -> int:
        """Targets per grid scenario."""
        return self.targets if isinstance(self.targets, int) else len(self.targets)

    @property
    def size(self) -> int:
        """Episodes in the sweep: scenarios x targets x planners x seeds."""
        return self.scenario_count * self.target_count * len(self.planners) * self.seeds


def config_digest(planner: str, settings: dict[str, Any], mission: MissionSettings) -> str:
    """Digest of a planner's and the mission's settings (part of an episode's key)."""
    blob = json.dumps(
        {"planner": planner, "settings": settings, "mission": settings_dict(mission)}, sort_keys=True
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Episode:
    """One mission to fly: a scenario, a planner with its settings, and the seeds.

    The digests are computed once per scenario and planner by the enumeration (or here, if not
    given).
    """

    scenario: Scenario
    planner: str
    settings: dict[str, Any]
    mission: MissionSettings
    root_seed: int
    seed: int
    scenario_digest: str = ""
    config_digest: str = ""

    def __post_init__(self) -> None:
        if not self.scenario_digest:
            object.__setattr__(self, "scenario_digest", self.scenario.digest())
        if not self.config_digest:
            object.__setattr__(
                self, "config_digest", config_digest(self.planner, self.settings, self.mission)
            )

    @property
    def key(self) -> EpisodeKey:
        """``(scenario digest, planner, config digest, root seed, seed)``."""
        return (self.scenario_digest, self.planner, self.config_digest, self.root_seed, self.seed)

    def seed_sequence(self) -> np.random.SeedSequence:
        """The episode's random root: from the root seed, the scenario and the seed (not the planner)."""
        return np.random.SeedSequence([self.root_seed, int(self.scenario_digest, 16), self.seed])


def parse_spec(table: dict[str, Any]) -> SweepSpec:
    """Build a :class:`SweepSpec` from a decoded ``[sweep]`` table."""
    if not isinstance(table, dict):
        raise ConfigError("[sweep] must be a table")
    try:
        kwargs = check_mapping(SweepSpec, {k: v for k, v in table.items() if k != "grid"}, noun="key")
    except ConfigError as exc:
        raise ConfigError(f"[sweep] {exc}") from None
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
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    given = {k: v for k, v in overrides.items() if v is not None}
    try:
        return config, dataclasses.replace(spec, **given)
    except ConfigError as exc:  # a flag's value, not the file's: name the flags that fail alone
        alone = [k for k in given if not _replaces(spec, k, given[k])]
        raise ConfigError(f"{', '.join(f'--{k}' for k in alone or given)}: {exc}") from None


def _replaces(spec: SweepSpec, key: str, value: Any) -> bool:
    try:
        dataclasses.replace(spec, **{key: value})
    except ConfigError:
        return False
    return True


def grid_scenarios(config: RunConfig, spec: SweepSpec) -> list[Scenario]:
    """The grid's scenarios (with the base scenario's target), each validated; and the listed targets.

    Raises :class:`ConfigError` for a scenario of the grid that is invalid, or a listed target
    outside the area of some scenario, before anything runs.
    """
    import itertools

    base = config.scenario
    axes = list(spec.grid.items())
    out = []
    seen: dict[str, dict[str, Any]] = {}
    for combo in itertools.product(*(values for _, values in axes)):
        changes = {name: value for (name, _), value in zip(axes, combo, strict=True)}
        try:
            scenario = base.replace(**changes)
        except (ScenarioError, TypeError) as exc:
            raise ConfigError(f"[sweep.grid] {exc}") from None
        try:
            config.mission.check_scenario(scenario)
        except ConfigError as exc:
            raise ConfigError(f"[sweep.grid] {changes}: {exc}") from None
        digest = scenario.digest()
        if digest in seen:  # e.g. 5 and 5.0: different values, one scenario
            raise ConfigError(f"[sweep.grid] {changes} and {seen[digest]} are the same scenario")
        seen[digest] = changes
        out.append(scenario)
    if not isinstance(spec.targets, int):
        points = np.asarray(spec.targets, dtype=float)
        for scenario in out:
            lx, ly = scenario.area_m
            bad = np.flatnonzero(
                ~(np.isfinite(points).all(axis=1))
                | (points[:, 0] < 0)
                | (points[:, 0] > lx)
                | (points[:, 1] < 0)
                | (points[:, 1] > ly)
            )
            if bad.size:
                try:
                    scenario.replace(target_m=tuple(points[bad[0]]))
                except ScenarioError as exc:
                    raise ConfigError(f"[sweep] targets: {exc}") from None
    return out


def _targets(scenario: Scenario, spec: SweepSpec) -> Iterator[Point]:
    """The targets of one grid scenario: listed, or drawn from the root seed in blocks.

    Drawing in blocks gives the same numbers as one draw of them all (a Generator fills arrays
    from one stream in order), so a sweep's targets do not depend on the block size.
    """
    if not isinstance(spec.targets, int):
        yield from spec.targets
        return
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, int(scenario.digest(), 16)]))
    area = np.asarray(scenario.area_m)
    left = spec.targets
    while left:
        block = min(left, _BLOCK)
        for row in rng.uniform(0.0, 1.0, (block, 2)) * area:
            yield (float(row[0]), float(row[1]))
        left -= block


@dataclass(frozen=True)
class _Block:
    """Consecutive seeds of one scenario (with its target) and planner."""

    scenario: Scenario
    digest: str
    planner: str
    settings: dict[str, Any]
    config_digest: str
    seeds: range

    def episodes(self, mission: MissionSettings, root_seed: int, skip: set[int]) -> Iterator[Episode]:
        for seed in self.seeds:
            if seed not in skip:
                yield Episode(
                    self.scenario,
                    self.planner,
                    self.settings,
                    mission,
                    root_seed,
                    seed,
                    self.digest,
                    self.config_digest,
                )


def _blocks(config: RunConfig, spec: SweepSpec, scenarios: list[Scenario]) -> Iterator[_Block]:
    digests = {p: config_digest(p, config.planner_settings.get(p, {}), config.mission) for p in spec.planners}
    for base in scenarios:
        for target in _targets(base, spec):
            try:
                scenario = base.replace(target_m=target)
            except ScenarioError as exc:
                raise ConfigError(f"[sweep] targets: {exc}") from None
            digest = scenario.digest()
            for planner in spec.planners:
                for lo in range(0, spec.seeds, _BLOCK):
                    yield _Block(
                        scenario,
                        digest,
                        planner,
                        config.planner_settings.get(planner, {}),
                        digests[planner],
                        range(lo, min(lo + _BLOCK, spec.seeds)),
                    )


def episodes(config: RunConfig, spec: SweepSpec) -> Iterator[Episode]:
    """The sweep's episodes, streamed in a fixed order (grid, target, planner, seed).

    Validates the grid first (:func:`grid_scenarios`), so a bad scenario fails before the first
    episode.
    """
    scenarios = grid_scenarios(config, spec)
    for block in _blocks(config, spec, scenarios):
        yield from block.episodes(config.mission, spec.seed, set())


def count_finished(store: Store, config: RunConfig, spec: SweepSpec) -> int:
    """How many of the sweep's episodes ``store`` holds (streamed: memory does not grow with the sweep)."""
    scenarios = grid_scenarios(config, spec)
    return sum(
        len(store.finished_seeds(b.digest, b.planner, b.config_digest, spec.seed, b.seeds))
        for b in _blocks(config, spec, scenarios)
    )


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
        return EpisodeFailure(episode.key, exception_line(exc, limit=1000))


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
        {"planner": episode.settings, "mission": settings_dict(episode.mission)},
        episode.scenario.target_m,
        final,
        rows,
        time.perf_counter() - t0,
    )


@dataclass
class SweepReport:
    """What a sweep run did.

    ``skipped`` episodes were already stored; ``taken`` ones were being flown by another sweep
    on the same database (claimed by a live process), so this run left them to it; ``written``
    ones this run flew and stored; ``duplicates`` it flew but found stored by then.
    """

    total: int
    skipped: int
    written: int
    duplicates: int
    wall_s: float
    interrupted: bool = False
    failures: list[EpisodeFailure] = field(default_factory=list)
    taken: int = 0
    workers: int = 1
    to_fly: int = 0


def run_sweep(
    store: Store,
    config: RunConfig,
    spec: SweepSpec,
    workers: int = 1,
    scheduler: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepReport:
    """Run the sweep's unfinished episodes and store each as it finishes.

    ``progress(done, total)`` is called as episodes are stored or found taken (``total`` counts
    the episodes this run had to fly when it started). Ctrl-C stops the run: finished episodes
    are kept, and the returned report says ``interrupted``. ``workers`` (0: all cores) is capped
    at the cores and at the episodes to fly. A database that cannot be written (disk full,
    read-only) raises :class:`~uavloc.errors.StorageError` after keeping what was stored.
    """
    from uavloc import __version__
    from uavloc.experiments import cluster

    t0 = time.perf_counter()
    scenarios = grid_scenarios(config, spec)
    client = cluster.connect(scheduler) if scheduler else None  # fail before touching the store
    try:
        to_fly = spec.size - count_finished(store, config, spec)
        n_workers = cluster.threads(client) if client is not None else worker_count(workers, to_fly)
        run = store.start_run(
            __version__,
            {**config.to_dict(), "sweep": _spec_dict(spec), "workers": n_workers, "scheduler": scheduler},
        )
    except BaseException:
        if client is not None:
            client.close()
        raise
    owner = Owner.this_process(run)
    report = SweepReport(
        total=spec.size, skipped=0, written=0, duplicates=0, wall_s=0.0, workers=n_workers, to_fly=to_fly
    )
    late = [0]  # episodes found finished or taken at claim time: they count as done for the progress
    in_flight = 2 * n_workers

    def tell() -> None:
        if progress:
            done = report.written + report.duplicates + len(report.failures) + late[0]
            progress(min(done, to_fly), to_fly)

    def claimed(batch: list[Episode]) -> Iterator[Episode]:
        got, finished, taken = store.claim([e.key for e in batch], owner)
        report.skipped += finished
        report.taken += taken
        late[0] += finished + taken
        if finished or taken:
            tell()
        mine = set(got)
        yield from (e for e in batch if e.key in mine)

    def tasks() -> Iterator[Episode]:
        batch: list[Episode] = []
        for block in _blocks(config, spec, scenarios):
            done = store.finished_seeds(
                block.digest, block.planner, block.config_digest, spec.seed, block.seeds
            )
            report.skipped += len(done)
            for episode in block.episodes(config.mission, spec.seed, done):
                batch.append(episode)
                if len(batch) >= in_flight:
                    yield from claimed(batch)
                    batch = []
        if batch:
            yield from claimed(batch)

    if client is not None:
        stream = cluster.map_on_cluster(
            run_episode_safely, tasks(), client, lambda e: e.key, EpisodeFailure, in_flight
        )
    else:
        stream = imap_unordered(run_episode_safely, tasks(), n_workers, in_flight)
    failure: StorageError | None = None
    try:
        for result in stream:
            if isinstance(result, EpisodeFailure):
                report.failures.append(result)
                store.release(owner, [result.key])  # a re-run retries it
            elif store.write(result, __version__):
                report.written += 1
            else:
                report.duplicates += 1
            tell()
    except KeyboardInterrupt:
        report.interrupted = True
    except StorageError as exc:
        failure = exc
    finally:
        stream.close()
        report.wall_s = time.perf_counter() - t0
        try:
            store.release(owner)
            store.finish_run(run, report.wall_s, report.written, report.interrupted)
        except StorageError:
            if failure is None and not report.interrupted:
                raise
    if failure is not None:
        raise StorageError(f"{failure}; this run stored {report.written} episode(s) before it") from None
    return report


def _spec_dict(spec: SweepSpec) -> dict[str, Any]:
    d = dataclasses.asdict(spec)
    d["grid"] = {k: list(v) for k, v in spec.grid.items()}
    return d


def episodes_per_second(report: SweepReport) -> float:
    """Throughput of a run (nan if it flew nothing)."""
    return report.written / report.wall_s if report.written and report.wall_s > 0 else math.nan
