"""Run configuration files: a scenario, mission settings and per-planner settings, in TOML.

::

    [scenario]            # any Scenario field; Table I for the rest
    confidence = 0.95

    [mission]             # MissionSettings
    estimator = "exact"

    [planners.alg1]       # the settings class of each planner (ACOSettings, SCASettings, ...)
    formulation = "direct"

A bare scenario file (top-level keys, as ``uavloc scenario --out`` writes it) is a configuration
with that scenario and default settings. Unknown tables or keys are errors naming them
(:class:`~uavloc.errors.ConfigError`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from uavloc.errors import ConfigError, ScenarioError
from uavloc.files import read_toml
from uavloc.planners import Planner, make_planner, planner_class
from uavloc.scenario import Scenario
from uavloc.session import MissionSettings
from uavloc.validation import check_mapping, settings_dict


@dataclass(frozen=True)
class RunConfig:
    """A scenario, how missions analyse regions, and how each planner is set up."""

    scenario: Scenario = field(default_factory=Scenario.paper)
    mission: MissionSettings = field(default_factory=MissionSettings)
    planner_settings: dict[str, dict[str, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.mission.check_scenario(self.scenario)

    def planner(self, name: str) -> Planner:
        """Build the planner ``name`` with this configuration's settings for it."""
        return make_planner(name, solver_path=self.mission.solver_path, **self.planner_settings.get(name, {}))

    def with_solver_path(self, solver_path: str | None) -> RunConfig:
        """The same configuration with another solver path for the analysis and every planner."""
        if solver_path is None:
            return self
        try:
            mission = dataclasses.replace(self.mission, solver_path=solver_path)
        except ConfigError as exc:
            raise ConfigError(f"--solver-path: {exc}") from None
        return dataclasses.replace(self, mission=mission)

    def to_dict(self) -> dict[str, Any]:
        """Plain values for JSON (summaries, study metadata)."""
        return {
            "scenario": self.scenario.to_dict(),
            "mission": settings_dict(self.mission),
            "planners": self.planner_settings,
        }


def _settings_of(name: str, table: dict[str, Any]) -> dict[str, Any]:
    """Validate one ``[planners.NAME]`` table by building the planner with it."""
    try:
        planner_class(name)
    except ConfigError as exc:
        raise ConfigError(f"[planners.{name}]: {exc}") from None
    if not isinstance(table, dict):
        raise ConfigError(f"[planners.{name}] must be a table of settings")
    try:
        make_planner(name, **table)
    except (ConfigError, TypeError, ValueError) as exc:
        raise ConfigError(f"[planners.{name}]: {str(exc).removeprefix(f'planner {name!r}: ')}") from None
    return dict(table)


TABLES = ("mission", "planners", "scenario", "sweep")


def _bare_scenario(data: dict[str, Any]) -> dict[str, Any]:
    """A file whose top-level keys (not tables) are a scenario's: move them into ``[scenario]``.

    ``uavloc scenario --out`` writes a scenario with top-level keys; with no ``[scenario]``
    table, such keys are the scenario, checked (and a misspelt one named) as scenario keys.
    """
    loose = {k: v for k, v in data.items() if k not in TABLES and not isinstance(v, dict)}
    if not loose or "scenario" in data:
        return data
    return {**{k: v for k, v in data.items() if k not in loose}, "scenario": loose}


def parse_config(data: dict[str, Any], source: str = "config") -> RunConfig:
    """Build a :class:`RunConfig` from decoded TOML, with errors naming the table and key.

    A file of top-level scenario keys (:meth:`Scenario.to_dict`) is read as its ``[scenario]``.
    """
    given = data
    data = _bare_scenario(data)
    where = "[scenario]" if data is given else "scenario"
    known = set(TABLES)
    unknown = sorted(set(data) - known)
    for name in known & set(data):
        if not isinstance(data[name], dict):
            raise ConfigError(f"{source}: [{name}] must be a table, got {data[name]!r}")
    if unknown:
        what = f"table [{unknown[0]}]" if isinstance(data[unknown[0]], dict) else f"key {unknown[0]!r}"
        raise ConfigError(f"{source}: unknown {what}; expected some of the tables {', '.join(TABLES)}")
    try:
        scenario = Scenario.from_dict(data.get("scenario", {}))
    except ScenarioError as exc:
        raise ConfigError(f"{source}: {where} {exc}") from None
    try:
        check_mapping(MissionSettings, data.get("mission", {}), "[mission]")
        mission = MissionSettings(**data.get("mission", {}))
    except ConfigError as exc:
        msg = str(exc)
        raise ConfigError(f"{source}: {msg if msg.startswith('[mission]') else '[mission] ' + msg}") from None
    planners = data.get("planners", {})
    if not isinstance(planners, dict):
        raise ConfigError(f"{source}: [planners] must be a table of per-planner tables")
    try:
        settings = {name: _settings_of(name, table) for name, table in planners.items()}
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    return RunConfig(scenario, mission, settings)


def load_config(path: str | Path | None) -> RunConfig:
    """Read a run configuration TOML file (None gives the paper's defaults)."""
    if path is None:
        return RunConfig()
    data = read_toml(path)
    return parse_config(data, str(path))


def with_scenario_file(config: RunConfig, path: str | Path | None) -> RunConfig:
    """``config`` flying the scenario of the file ``path`` (``--scenario``; None keeps it).

    The file is a scenario (top-level keys) or a configuration with a ``[scenario]`` table; a
    ``--config`` whose own ``[scenario]`` differs from Table I would be silently replaced, so the
    two together are refused unless the configuration leaves the scenario at its default.
    """
    if path is None:
        return config
    if config.scenario != Scenario.paper():
        raise ConfigError("--scenario and a --config with a [scenario] table: give the scenario once")
    try:
        scenario = Scenario.load_toml(path)
    except ScenarioError as exc:
        raise ConfigError(f"--scenario {exc}") from None
    return dataclasses.replace(config, scenario=scenario)
