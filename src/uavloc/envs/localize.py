"""``uavloc/Localize-v0``: the simulated mission as a Gymnasium environment.

One episode is one mission of :func:`uavloc.session.fly`, driven the same way: an
:class:`~uavloc.session.OnlinePlanner` session with the mission's seed, the simulator drawing each
waypoint's ``M`` range samples from the session's measurement stream only after the waypoint is
chosen. The difference is who chooses: here the session's planner flies the waypoint of the
action passed to :meth:`LocalizeEnv.step` (:mod:`uavloc.envs.actions`). So an episode flown with the
actions of a planner is that planner's mission, to the bit (``docs/gym.md``).

* **Reset.** ``reset(seed=s)`` seeds the environment's ``np_random`` (Gymnasium's rule); each reset
  then draws the mission's seed (an integer in ``[0, 2^63)``, first) and the target (from
  ``target``, second) from it, and flies the scenario's initial waypoints, which give ``S_0``.
  ``options={"mission_seed": k, "target_m": (x, y)}`` replaces the drawn values (they are drawn
  anyway, so later episodes do not depend on the options).
* **Step.** The action's waypoint is flown and measured; the observation is what a planner would
  be shown next (:mod:`uavloc.envs.features`), and the reward the drop in the log of the certified
  radius: ``ln R_{n-1} - ln R_n``, with ``R`` the exact Chebyshev radius clipped to
  ``[2 D 10^-7, 2 D]`` (``D`` the area's diagonal; :func:`~uavloc.envs.features.certified_radius_m`).
  An episode's return is ``ln(R_0 / R_N)``.
* **End.** The episode terminates after ``num_waypoints`` planned waypoints, or earlier when the
  certified radius reaches ``settings.stop_at_radius_m`` (the mission's accuracy stop, where
  ``fly`` stops too; a region already that small at reset ends the episode at the first step,
  one waypoint later than ``fly``, which then flies none), when ``stop(n, summary, scenario)``
  says so (any other rule), or when ``S_n`` becomes empty: an interval missed its range, and the
  paper's region stays empty whatever is flown after (with ``settings.repair_empty`` the region is repaired
  instead, and the episode goes on). The step that empties the region has reward 0. An
  unbounded region (confidence 1) has radius ``2 D``: its steps have reward 0 and the episode
  goes on. Episodes never truncate.
* **Info.** ``n``, the flown ``waypoint_m`` and its annulus (``inner_m``, ``outer_m``), the exact
  circle (``R_exact``: NaN when empty, inf when unbounded; ``center_m`` only when it is finite),
  the estimate ``p_proj`` (``estimate_m``), the episode's ``mission_seed``, and for analysis
  only, never in the observation, ``target_m``, ``err_m`` (the estimate's error) and ``covered``.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium import spaces

from uavloc.arrays import FloatArray
from uavloc.envs import ENV_ID
from uavloc.envs.actions import MAX_BEARINGS, MIN_BEARINGS, ActionKind, action_map
from uavloc.envs.features import MAX_ANNULI, Encoder, certified_radius_m
from uavloc.errors import ConfigError
from uavloc.planners.base import NoSettings, Observation, Plan, Planner
from uavloc.region import RegionSummary
from uavloc.scenario import Scenario
from uavloc.sensing import sample_ranges
from uavloc.session import MissionSettings, OnlinePlanner
from uavloc.validation import check_mapping, check_value, setting, validate

#: ``stop(n, summary, scenario) -> bool``: end the episode after planned waypoint ``n`` (1..N).
StopRule = Callable[[int, RegionSummary, Scenario], bool]
#: ``target(rng, scenario) -> (x, y)``: draw an episode's target from the environment's stream.
TargetDistribution = Callable[[np.random.Generator, Scenario], Any]


def uniform_target(rng: np.random.Generator, scenario: Scenario) -> FloatArray:
    """A target uniform in the area (as a sweep draws its random targets)."""
    return rng.uniform(0.0, 1.0, 2) * np.asarray(scenario.area_m, dtype=float)


def resolve_scenario(scenario: Scenario | str | os.PathLike[str] | Mapping[str, Any] | None) -> Scenario:
    """A :class:`Scenario`: given, read from a TOML file, Table I with field overrides, or Table I."""
    if scenario is None:
        return Scenario.paper()
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, Mapping):
        return Scenario.from_dict(scenario)
    if isinstance(scenario, (str, os.PathLike)):
        return Scenario.load_toml(scenario)
    raise ConfigError(
        f"scenario must be a Scenario, a TOML path or a mapping of fields, got {type(scenario).__name__}"
    )


def resolve_settings(settings: MissionSettings | Mapping[str, Any] | None) -> MissionSettings:
    """:class:`MissionSettings`: given, from a mapping of fields, or the defaults (those of ``fly``)."""
    if settings is None:
        return MissionSettings()
    if isinstance(settings, MissionSettings):
        return settings
    if isinstance(settings, Mapping):
        return MissionSettings(**check_mapping(MissionSettings, settings, "settings"))
    raise ConfigError(f"settings must be MissionSettings or a mapping, got {type(settings).__name__}")


@dataclass(frozen=True)
class EnvOptions:
    """How the environment shows a mission to a policy: its action map and its observation.

    Attributes
    ----------
    action : {"polar", "discrete", "waypoint"}
        The action map (:mod:`uavloc.envs.actions`).
    annuli : int
        How many of the latest annuli the observation shows.
    bearings : int
        Bearings of the ``"discrete"`` actions.
    """

    action: ActionKind = "polar"
    annuli: int = setting(4, ge=1, le=MAX_ANNULI)
    bearings: int = setting(16, ge=MIN_BEARINGS, le=MAX_BEARINGS)

    def __post_init__(self) -> None:
        validate(self, where=ENV_ID)


class CommandedPlanner(Planner[NoSettings]):
    """The session's planner in the environment: it flies the waypoint it was given.

    :meth:`LocalizeEnv.step` maps the action with the observation the session shows a planner
    (:meth:`~uavloc.session.OnlinePlanner.observation`, the same one :meth:`plan` receives), as
    :class:`~uavloc.envs.policy.PolicyPlanner` does inside a mission.
    """

    name = "action"
    label = "Action"

    def __init__(self) -> None:
        super().__init__()
        self.waypoint_m: FloatArray | None = None

    def plan(self, obs: Observation) -> Plan:
        """The commanded waypoint."""
        if self.waypoint_m is None:
            raise RuntimeError("no waypoint was commanded")
        return Plan(self.waypoint_m.copy(), "action")


class LocalizeEnv(gymnasium.Env[np.ndarray, Any]):
    """Fly a mission waypoint by waypoint (see the module docstring and ``docs/gym.md``).

    Parameters
    ----------
    scenario : Scenario, str, path or mapping, optional
        The scenario (:func:`resolve_scenario`); Table I by default. Its ``target_m`` is replaced
        each episode.
    settings : MissionSettings or mapping, optional
        How each region is analysed; ``fly``'s defaults.
    target : "uniform", (x, y) or callable, optional
        The target distribution: uniform in the area, one fixed point, or
        ``target(rng, scenario) -> (x, y)`` drawn from the environment's stream.
    action : {"polar", "discrete", "waypoint"}
        The action map (:mod:`uavloc.envs.actions`).
    annuli : int
        How many of the latest annuli the observation shows.
    bearings : int
        Bearings of the ``"discrete"`` actions.
    stop : callable, optional
        ``stop(n, summary, scenario) -> bool``, asked after each planned waypoint ``n``; the
        episode ends at ``num_waypoints`` in any case.
    render_mode : None
        Kept for the API; nothing is rendered (``gymnasium.make`` warns about any other mode).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        scenario: Scenario | str | os.PathLike[str] | Mapping[str, Any] | None = None,
        settings: MissionSettings | Mapping[str, Any] | None = None,
        target: str | Any = "uniform",
        action: str = "polar",
        annuli: int = 4,
        bearings: int = 16,
        stop: StopRule | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.scenario = resolve_scenario(scenario)
        self.settings = resolve_settings(settings)
        self.options = EnvOptions(action, annuli, bearings)  # type: ignore[arg-type]
        self._target = self._target_distribution(target)
        self.actions = action_map(self.options.action, self.scenario, self.options.bearings)
        self.encoder = Encoder(self.scenario, self.options.annuli)
        self.stop = stop
        self.render_mode = render_mode
        self.observation_space = spaces.Box(self.encoder.low, self.encoder.high, dtype=np.float32)
        spec = self.actions.space_spec()
        if spec["type"] == "discrete":
            self.action_space: spaces.Space[Any] = spaces.Discrete(spec["n"])
        else:
            dtype = spec["dtype"]
            self.action_space = spaces.Box(
                np.asarray(spec["low"], dtype=dtype), np.asarray(spec["high"], dtype=dtype), dtype=dtype
            )
        self._planner = CommandedPlanner()
        self.session: OnlinePlanner | None = None
        self._sensor: np.random.Generator | None = None
        self._obs: Observation | None = None
        self._radius_m = math.nan
        self._done = True
        self._mission_seed = 0
        self._episode = 0
        self._expert: tuple[int, int] | None = None
        warm_up(self)

    def _target_distribution(self, target: Any) -> TargetDistribution:
        if isinstance(target, str):
            if target != "uniform":
                raise ConfigError(f"target = {target!r}: give 'uniform', a point (x, y) or a callable")
            return uniform_target
        if callable(target):
            return target  # type: ignore[no-any-return]
        point = self.scenario.replace(target_m=check_value(tuple[float, float], target, "target")).target_m
        return lambda _rng, _sc: point

    # ----------------------------------------------------------------- the Gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new mission: draw its seed and target, fly the initial waypoints (``S_0``)."""
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - {"mission_seed", "target_m"})
        if unknown:
            raise ConfigError(f"unknown reset option {unknown[0]!r}; known: mission_seed, target_m")
        drawn_seed = int(self.np_random.integers(2**63))
        drawn_target = self._target(self.np_random, self.scenario)
        seed_value = check_value(int, options.get("mission_seed", drawn_seed), "mission_seed", ge=0)
        point = check_value(tuple[float, float], options.get("target_m", drawn_target), "target_m")
        scenario = self.scenario.replace(target_m=point)
        self._mission_seed = seed_value
        self.session = OnlinePlanner(scenario, self._planner, settings=self.settings, seed=self._mission_seed)
        self._sensor = np.random.default_rng(self.session.measurement_seed)
        for u in scenario.initial_waypoints_m:
            self._measure(np.asarray(u, dtype=float), 0)
        # An empty S_0 is no terminal state at reset: the first step (reward 0) ends the episode.
        self._radius_m = certified_radius_m(self._summary(), self.scenario)
        self._obs = self.session.observation()
        self._done = False
        self._episode += 1
        return self.encoder(self._obs), self._info(0)

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Fly the action's waypoint and measure there; see the module docstring."""
        if self.session is None or self._done or self._obs is None:
            raise RuntimeError("the episode is over (or was never started): call reset()")
        # A malformed action raises here: it is the caller's error, not a planner failure to hover on.
        self._planner.waypoint_m = self.actions.waypoint(action, self._obs)
        proposal = self.session.next_waypoint()
        if proposal.status.startswith("fallback"):
            raise RuntimeError(f"the action's waypoint was refused: {proposal.status}")
        n = proposal.n
        self._measure(proposal.waypoint_m, n)
        summary = self._summary()
        radius = certified_radius_m(summary, self.scenario)
        empty = math.isnan(radius)
        reward = 0.0 if empty or math.isnan(self._radius_m) else math.log(self._radius_m) - math.log(radius)
        self._radius_m = radius
        self._obs = self.session.observation()
        sc = self.session.scenario
        stop = self.stop is not None and bool(self.stop(n, summary, sc))
        reached = self.session.stop_reason == "reached"  # settings.stop_at_radius_m, as fly stops
        self._done = n >= sc.num_waypoints or (empty and not self.settings.repair_empty) or stop or reached
        return self.encoder(self._obs), float(reward), bool(self._done), False, self._info(n)

    # ----------------------------------------------------------------- replaying a planner
    def expert_action(self, planner: Planner) -> Any:
        """The action that flies the waypoint ``planner`` chooses now (behaviour cloning, replays).

        The first call in an episode resets ``planner`` with the stream ``fly`` would give it for
        this episode's seed, so that, with the ``"waypoint"`` actions, the episode is the planner's
        mission of ``fly(scenario, planner, mission_seed)`` to the bit. With the other maps the
        action is the nearest the map can express (:meth:`ActionMap.action_of`).
        """
        if self.session is None or self._obs is None:
            raise RuntimeError("call reset() before asking for an expert's action")
        if self._expert != (id(planner), self._episode):
            planner.reset(self.session.scenario, np.random.default_rng(self.session.planner_seed))
            self._expert = (id(planner), self._episode)
        plan = planner.choose(self._obs)
        return self.actions.action_of(plan.waypoint_m, self._obs)

    @property
    def planner_observation(self) -> Observation:
        """What a planner would be shown for the next waypoint (the observation's source)."""
        if self._obs is None:
            raise RuntimeError("call reset() first")
        return self._obs

    # ----------------------------------------------------------------- internals
    def _measure(self, u: FloatArray, n: int) -> None:
        assert self.session is not None and self._sensor is not None
        sc = self.session.scenario
        result = self.session.add_measurement(u, sample_ranges(self._sensor, u, sc.target_m, sc))
        if not result.accepted:  # as in fly: the model's samples always pass the screening
            raise RuntimeError(f"waypoint {n}: simulated measurement rejected: {'; '.join(result.warnings)}")

    def _summary(self) -> RegionSummary:
        assert self.session is not None and self.session.summary is not None
        return self.session.summary

    def _info(self, n: int) -> dict[str, Any]:
        assert self.session is not None
        sc, last = self.session.scenario, self.session.measurements[-1]
        summary = self._summary()
        exact = summary.exact
        target = np.asarray(sc.target_m, dtype=float)
        info = {
            "n": n,
            "mission_seed": self._mission_seed,
            "waypoint_m": last.waypoint_m.copy(),
            "inner_m": float(last.interval.inner_m),
            "outer_m": float(last.interval.outer_m),
            "R_exact": math.nan if exact is None else float(exact.radius_m),
            "estimate_m": summary.estimate_m.copy(),
            "target_m": target,
            "err_m": float(np.hypot(*(summary.estimate_m - target))),
            "covered": bool(summary.region.contains(target)),
            "empty": summary.empty,
        }
        if exact is not None and math.isfinite(exact.radius_m):
            info["center_m"] = np.array(exact.center_m, dtype=float)
        return info


#: Whether :func:`warm_up` has run in this process (a forked process inherits it with the code).
_warm = False


def warm_up(env: LocalizeEnv) -> bool:
    """Fly one throwaway step like ``env``'s, once per process; whether it ran now.

    The geometry kernels load their machine code at their first call in a process, and parts of
    the session are imported at their first use: about half a second of CPU, paid at the first
    reset otherwise. Paying it when the first environment is *made* matters for the asynchronous
    vector environment: Gymnasium makes one environment in the main process (for its spaces)
    before it forks the workers, which then inherit the loaded code instead of each loading it
    again (``docs/gym.md``, "Speed"). The step is flown by a second environment with its own
    streams, on ``env``'s scenario and settings with the target at the area's centre; nothing of
    ``env`` is drawn or changed, and the compiled code is deterministic, so episodes stay the
    same to the bit (``tests/test_gym.py``).
    """
    global _warm
    if _warm:
        return False
    _warm = True  # first: the probe below is an environment too
    centre = tuple(0.5 * float(v) for v in env.scenario.area_m)
    try:
        probe = LocalizeEnv(
            env.scenario,
            env.settings,
            target=centre,
            action=env.options.action,
            annuli=env.options.annuli,
            bearings=env.options.bearings,
        )
        probe.reset(seed=0)
        probe.action_space.seed(0)
        probe.step(probe.action_space.sample())
    except Exception:  # only a speed-up: the environment's own reset reports any problem
        pass
    return True
