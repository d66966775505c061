"""uavloc/Localize-v0: Gymnasium's checks, seeding, the same missions as fly, bounds, vector envs."""

import itertools
import math
import os
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import uavloc.envs
from uavloc.envs.actions import DiscreteActions, PolarActions, WaypointActions
from uavloc.envs.localize import LocalizeEnv
from uavloc.envs.policy import load_policy
from uavloc.errors import ConfigError, UavlocError
from uavloc.planners import make_planner
from uavloc.planners.exact import ExactPlanner
from uavloc.planners.stepset import infeasibility
from uavloc.scenario import Scenario
from uavloc.session import MissionSettings, fly

DASH = str(Path(__file__).resolve().parents[1] / "examples" / "gym" / "policies.py") + ":dash"
SHORT = {"num_waypoints": 5}


def _episode(env, policy, seed, options=None):
    """(observations, rewards, infos) of one episode flown with ``policy(env, obs)``."""
    obs, info = env.reset(seed=seed, options=options)
    observations, rewards, infos, done = [obs], [], [info], False
    while not done:
        obs, reward, done, truncated, info = env.step(policy(env, obs))
        assert truncated is False
        observations.append(obs)
        rewards.append(reward)
        infos.append(info)
    return observations, rewards, infos


def _records_of(env):
    """Every waypoint, annulus and circle of the environment's last episode, as fly records them."""
    out = []
    for m, s in zip(env.session.measurements, env.session.summaries, strict=True):
        ex = s.exact
        out.append(
            (
                *m.waypoint_m,
                m.interval.inner_m,
                m.interval.outer_m,
                s.relaxed.radius_m,
                math.nan if ex is None else ex.radius_m,
                *((math.nan, math.nan) if ex is None else ex.center_m),
                *s.estimate_m,
                s.empty,
            )
        )
    return np.array(out, dtype=float)


def _records_of_fly(mission):
    return np.array(
        [
            (
                r.x,
                r.y,
                r.inner,
                r.outer,
                r.R_relaxed,
                r.R_exact,
                r.exact_x,
                r.exact_y,
                r.est_x,
                r.est_y,
                r.empty,
            )
            for r in mission.records
        ],
        dtype=float,
    )


@pytest.mark.parametrize(
    "kwargs",
    [{}, {"action": "discrete"}, {"action": "waypoint"}, {"scenario": {"confidence": 1.0}}],
    ids=["polar", "discrete", "waypoint", "unbounded"],
)
def test_check_env_passes_with_warnings_as_errors(kwargs):
    env = gym.make(uavloc.envs.ENV_ID, scenario={**SHORT, **kwargs.pop("scenario", {})}, **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


@pytest.mark.slow  # a new interpreter importing gymnasium and uavloc
def test_the_id_with_its_module_makes_the_env_in_a_fresh_process():
    code = (
        "import gymnasium as gym\n"
        "try:\n    gym.make('uavloc/Localize-v0')\nexcept gym.error.Error as e:\n    print('unregistered')\n"
        "env = gym.make('uavloc.envs:uavloc/Localize-v0')\n"
        "print(type(env.unwrapped).__name__, env.observation_space.shape, env.action_space.shape)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split("\n")[:2] == ["unregistered", "LocalizeEnv (37,) (2,)"]


def test_a_seeded_reset_reproduces_the_episode_and_another_seed_does_not():
    env = gym.make(uavloc.envs.ENV_ID, scenario=SHORT)

    def policy(env, obs):
        return env.action_space.sample()

    env.action_space.seed(5)
    first = _episode(env, policy, seed=11)
    env.action_space.seed(5)
    again = _episode(env, policy, seed=11)
    env.action_space.seed(5)
    other = _episode(env, policy, seed=12)
    for a, b in zip(first[0], again[0], strict=True):
        assert np.array_equal(a, b)
    assert first[1] == again[1]
    assert [i["R_exact"] for i in first[2]] == [i["R_exact"] for i in again[2]]
    assert first[2][0]["mission_seed"] != other[2][0]["mission_seed"]
    assert not np.array_equal(first[2][0]["target_m"], other[2][0]["target_m"])
    # an unseeded reset continues the stream: the next episode is new, not the first again
    env.reset(seed=11)
    _, info = env.reset()
    assert info["mission_seed"] != first[2][0]["mission_seed"]


@pytest.mark.parametrize("seed", [0, 1])
def test_exact_planner_through_the_env_is_fly_to_the_bit(seed):
    """The waypoint actions of `exact` fly fly's mission: every waypoint, annulus, radius, estimate."""
    env = LocalizeEnv(action="waypoint", scenario={"num_waypoints": 8})
    planner = ExactPlanner()
    _, rewards, infos = _episode(env, lambda e, _obs: e.expert_action(planner), seed)
    mission = fly(env.session.scenario, ExactPlanner(), seed=infos[0]["mission_seed"])
    assert len(mission.records) == len(env.session.measurements) == 11
    np.testing.assert_array_equal(_records_of(env), _records_of_fly(mission))
    finals = [r.R_exact for r in mission.records]
    assert sum(rewards) == pytest.approx(math.log(finals[2]) - math.log(finals[-1]), rel=1e-12)
    assert [i["waypoint_m"].tolist() for i in infos] == [[r.x, r.y] for r in mission.records[2:]]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["orbit", "crb", "alg2", "lawnmower"])
def test_every_planner_through_the_env_is_fly_to_the_bit(name):
    for seed in (3, 4):
        env = LocalizeEnv(action="waypoint", settings=MissionSettings(score_ml=False))
        planner = make_planner(name)
        _, _, infos = _episode(env, lambda e, _obs, p=planner: e.expert_action(p), seed)
        mission = fly(env.session.scenario, make_planner(name), infos[0]["mission_seed"], env.settings)
        np.testing.assert_array_equal(_records_of(env), _records_of_fly(mission))


def test_a_policy_in_the_env_and_as_a_planner_in_fly_flies_the_same_mission():
    """The policy planner encodes and maps exactly as the environment does (polar actions)."""
    dash = load_policy(DASH)
    env = LocalizeEnv(scenario={"num_waypoints": 6})
    observations, _, infos = _episode(env, lambda _e, obs: dash(obs), seed=21)
    planner = make_planner("policy", policy=DASH)
    mission = fly(env.session.scenario, planner, seed=infos[0]["mission_seed"])
    np.testing.assert_array_equal(_records_of(env), _records_of_fly(mission))
    assert [r.status for r in mission.records[3:]] == ["policy"] * 6
    assert len(observations) == 7


def test_observations_stay_in_bounds_for_unbounded_and_empty_regions():
    # confidence 1: every annulus is the plane, no radius, reward 0, the episode runs to N
    env = LocalizeEnv(scenario={"confidence": 1.0, "num_waypoints": 4})
    env.action_space.seed(0)
    observations, rewards, infos = _episode(env, lambda e, _o: e.action_space.sample(), seed=0)
    assert rewards == [0.0] * 4 and all(math.isinf(i["R_exact"]) for i in infos)
    assert all(o in env.observation_space and np.all(np.isfinite(o)) for o in observations)
    assert all(o[env.encoder.names.index("unbounded")] == 1.0 for o in observations)
    # a low confidence misses often: the first empty region ends the episode with reward 0
    env = LocalizeEnv(scenario={"confidence": 0.5, "samples_per_waypoint": 5})
    ends = []
    for seed in range(30):
        observations, rewards, infos = _episode(env, lambda e, _o: e.action_space.sample(), seed)
        assert all(o in env.observation_space and np.all(np.isfinite(o)) for o in observations)
        assert all(math.isfinite(r) for r in rewards)
        if infos[-1]["empty"]:
            assert rewards[-1] == 0.0 and math.isnan(infos[-1]["R_exact"])
            assert observations[-1][env.encoder.names.index("empty")] == 1.0
            assert not any(i["empty"] for i in infos[1:-1])
            ends.append(len(rewards))
    assert ends and min(ends) < env.scenario.num_waypoints  # some episodes ended early, on an empty region
    # with the repair, the region never stays empty and every episode runs to N
    env = LocalizeEnv(
        scenario={"confidence": 0.5, "samples_per_waypoint": 5}, settings={"repair_empty": True}
    )
    for seed in range(5):
        observations, rewards, infos = _episode(env, lambda e, _o: e.action_space.sample(), seed)
        assert len(rewards) == env.scenario.num_waypoints and not any(i["empty"] for i in infos)
        assert all(o in env.observation_space for o in observations)


def test_the_reward_is_the_drop_in_the_log_of_the_certified_radius():
    env = LocalizeEnv(scenario=SHORT)
    env.action_space.seed(1)
    _, rewards, infos = _episode(env, lambda e, _o: e.action_space.sample(), seed=3)
    radii = [i["R_exact"] for i in infos]
    assert all(math.isfinite(r) for r in radii)
    expected = [math.log(a) - math.log(b) for a, b in itertools.pairwise(radii)]
    assert rewards == pytest.approx(expected, rel=1e-12)
    assert "target_m" in infos[0] and env.encoder.names[: len(uavloc.envs.features.FEATURES)][0] == "x"


def test_stop_rule_options_and_misuse():
    env = LocalizeEnv(stop=lambda n, summary, sc: summary.exact.radius_m < 50.0 or n >= 2)
    _, rewards, _ = _episode(env, lambda e, _o: e.action_space.sample(), seed=0)
    assert 1 <= len(rewards) <= 2
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(env.action_space.sample())
    _, info = env.reset(seed=0, options={"mission_seed": 7, "target_m": (500.0, 400.0)})
    assert info["mission_seed"] == 7 and info["target_m"].tolist() == [500.0, 400.0]
    with pytest.raises(ConfigError, match="unknown reset option 'seed'"):
        env.reset(options={"seed": 1})
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ConfigError, match="action = 'joystick'"):
        LocalizeEnv(action="joystick")
    fixed = LocalizeEnv(target=(10.0, 20.0), scenario=SHORT)
    assert fixed.reset(seed=1)[1]["target_m"].tolist() == [10.0, 20.0]
    with pytest.raises(Exception, match="outside"):
        LocalizeEnv(target=(-5.0, 20.0))


def test_action_maps_land_in_the_step_set():
    env = LocalizeEnv(scenario=SHORT)
    env.reset(seed=2)
    obs = env.planner_observation
    sc, rng = env.scenario, np.random.default_rng(0)
    polar, discrete, waypoint = PolarActions(sc), DiscreteActions(sc), WaypointActions(sc)
    for amap in (polar, discrete, waypoint):
        for _ in range(60):
            u = amap.waypoint(amap.sample(rng), obs)
            assert infeasibility(u, obs.previous_m, sc) == ""
    # out-of-box polar actions are clipped; the polar inverse is float32-accurate
    assert np.array_equal(polar.waypoint([3.0, 9.0], obs), polar.waypoint([1.0, 1.0], obs))
    for _ in range(50):
        u = polar.waypoint(polar.sample(rng), obs)
        assert np.hypot(*(polar.waypoint(polar.action_of(u, obs), obs) - u)) < 1e-4
    # the waypoint map is exact both ways
    for _ in range(50):
        u = waypoint.waypoint(waypoint.sample(rng), obs)
        assert np.array_equal(waypoint.waypoint(waypoint.action_of(u, obs), obs), u)
    # the discrete actions are the exact planner's candidates, to the bit
    planner = ExactPlanner()
    planner.reset(sc, np.random.default_rng(0))
    center = np.asarray(obs.summary.exact.center_m)
    expected = planner._candidates(center, obs.previous_m, sc)
    got = {tuple(p) for p in discrete.candidates(obs)}
    assert {tuple(p) for p in expected} <= got  # the planner drops points within 1e-6 m of another
    assert {(round(x, 6), round(y, 6)) for x, y in got} == {(round(x, 6), round(y, 6)) for x, y in expected}
    with pytest.raises(ValueError, match="integer"):
        discrete.waypoint(33, obs)


def test_vector_envs_sync_and_async_give_the_same_episodes():
    results = {}
    for mode in ("sync", "async"):
        envs = gym.make_vec(uavloc.envs.ENV_ID, num_envs=2, vectorization_mode=mode, scenario=SHORT)
        obs, _ = envs.reset(seed=[4, 5])
        rows = [obs.copy()]
        for _ in range(7):  # past the end of the 5-waypoint episodes: the next step resets them
            obs, reward, term, _, _ = envs.step(np.zeros((2, 2), dtype=np.float32))
            rows.append(np.concatenate([obs.ravel(), reward, term]))
        envs.close()
        results[mode] = rows
    for a, b in zip(results["sync"], results["async"], strict=True):
        np.testing.assert_array_equal(a, b)


def test_the_scenario_from_a_toml_file(tmp_path):
    path = tmp_path / "sc.toml"
    Scenario.paper().replace(num_waypoints=3, altitude_m=80.0).save_toml(path)
    env = gym.make(uavloc.envs.ENV_ID, scenario=str(path))
    assert env.unwrapped.scenario.altitude_m == 80.0
    _, rewards, _ = _episode(env, lambda e, _o: e.action_space.sample(), seed=0)
    assert len(rewards) == 3


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (
            {"action": "joystick"},
            "Localize-v0: action = 'joystick' must be one of 'polar', 'discrete'",
        ),
        ({"annuli": 0}, "uavloc/Localize-v0: annuli = 0 must be in [1, 64]"),
        ({"annuli": True}, "uavloc/Localize-v0: annuli = True must be an integer"),
        ({"bearings": 361}, "uavloc/Localize-v0: bearings = 361 must be in [3, 360]"),
        ({"settings": {"estimator": "guess"}}, "settings: estimator = 'guess' must be one of 'sampling'"),
        ({"settings": {"repair": True}}, "settings: unknown setting 'repair'; valid settings: estimator"),
        ({"scenario": {"altitude": 80.0}}, "unknown scenario key 'altitude'"),
        ({"target": (1.0,)}, "target = [1.0] must be a pair of finite numbers [x, y] in metres"),
        ({"target": "gaussian"}, "target = 'gaussian': give 'uniform', a point (x, y) or a callable"),
    ],
)
def test_bad_arguments_are_one_line_errors(kwargs, message):
    with pytest.raises(UavlocError) as err:
        gym.make(uavloc.envs.ENV_ID, **kwargs)
    assert message in str(err.value) and "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"mission_seed": -1}, "mission_seed = -1 must be >= 0"),
        ({"mission_seed": 1.5}, "mission_seed = 1.5 must be an integer"),
        ({"target_m": "here"}, "target_m = 'here' must be a pair of finite numbers"),
        ({"target_m": (2000.0, 0.0)}, "is outside the area"),
    ],
)
def test_bad_reset_options_are_one_line_errors(options, message):
    env = LocalizeEnv(scenario=SHORT)
    with pytest.raises(UavlocError) as err:
        env.reset(seed=0, options=options)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_gymnasium_entry_point_names_the_registration():
    from importlib.metadata import entry_points

    (point,) = [p for p in entry_points(group="gymnasium.envs") if p.name == "uavloc"]
    assert point.load() is uavloc.envs.register
    uavloc.envs.register()  # again: a no-op
    assert gym.spec(uavloc.envs.ENV_ID).entry_point == "uavloc.envs.localize:LocalizeEnv"


def test_an_accuracy_stop_ends_the_episode_where_fly_stops():
    """With ``stop_at_radius_m`` the episode of `exact`'s actions is fly's shorter mission."""
    settings = MissionSettings(stop_at_radius_m=2.0, score_ml=False)
    env = LocalizeEnv(action="waypoint", settings=settings)
    planner = ExactPlanner()
    _, rewards, infos = _episode(env, lambda e, _obs: e.expert_action(planner), seed=5)
    mission = fly(env.session.scenario, ExactPlanner(), infos[0]["mission_seed"], settings)
    assert mission.stop == "reached" and len(rewards) < env.scenario.num_waypoints
    assert infos[-1]["R_exact"] <= 2.0 < infos[-2]["R_exact"]
    np.testing.assert_array_equal(_records_of(env), _records_of_fly(mission))


def test_the_warm_up_runs_once_per_process_and_changes_no_episode(monkeypatch):
    from uavloc.envs import localize

    def zeros(env, obs):
        return np.zeros(2, dtype=np.float32)

    monkeypatch.setattr(localize, "_warm", True)  # as if done: this environment flies no probe
    before = _episode(LocalizeEnv(scenario=SHORT), zeros, seed=3)
    monkeypatch.setattr(localize, "_warm", False)  # as in a new process
    env = LocalizeEnv(scenario=SHORT)  # its construction flies the throwaway step
    assert localize._warm is True
    assert localize.warm_up(env) is False  # once per process
    after = _episode(env, zeros, seed=3)
    for a, b in zip(before[0] + before[1], after[0] + after[1], strict=True):
        np.testing.assert_array_equal(a, b)
    assert [i["R_exact"] for i in before[2]] == [i["R_exact"] for i in after[2]]


@pytest.mark.slow  # a new interpreter importing gymnasium and uavloc
def test_making_the_env_loads_the_kernels_that_forked_workers_inherit():
    code = (
        "import gymnasium as gym\n"
        "import uavloc.envs\n"
        "from uavloc.kernels import arcs, enclosing\n"
        "before = len(arcs.add_annulus.signatures) + len(enclosing.chebyshev.signatures)\n"
        "env = gym.make('uavloc/Localize-v0')\n"
        "print(before, len(arcs.add_annulus.signatures) > 0, len(enclosing.chebyshev.signatures) > 0)\n"
    )
    env = {**os.environ, "UAVLOC_GEOMETRY": "compiled"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
    assert out.stdout.split() == ["0", "True", "True"]


def test_a_failing_warm_up_leaves_the_environment_to_report_its_own_errors(monkeypatch):
    from uavloc.envs import localize

    def refuse(self, action):
        raise RuntimeError("the probe's step failed")

    monkeypatch.setattr(localize, "_warm", False)
    monkeypatch.setattr(LocalizeEnv, "step", refuse)
    env = LocalizeEnv(scenario=SHORT)  # the probe's failure is no error of the construction
    assert localize._warm is True
    with pytest.raises(RuntimeError, match="probe's step failed"):
        env.reset(seed=0)
        env.step(np.zeros(2, dtype=np.float32))
