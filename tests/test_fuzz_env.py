"""The Gymnasium environment, the shield and the Python API hold to their contracts.

Episodes end where the scenario says (not at a registry cap), a step after the end or before
the first reset raises Gymnasium's ``ResetNeeded`` before the plant moves, the shield replaces
a NaN or infinite proposal by the controller's command and counts it, and every API argument
of the wrong type is a :class:`~geofence_mujoco.errors.GeofenceError` that names it. The
environments use the kinematic backend and episodes of a few steps.
"""

from __future__ import annotations

import dataclasses
import math
import re
import subprocess
import sys
import types

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeLimit

import geofence_mujoco as gm
from conftest import REPO, SCENARIOS
from geofence_mujoco.config.loading import read_yaml
from geofence_mujoco.envs import ENV_ID, GeofenceEnv, GeofenceShield
from geofence_mujoco.envs.geofence_env import default_scenario_path
from geofence_mujoco.errors import ConfigError, GeofenceError, OutputError

EXPERIMENT = SCENARIOS / "khepera_experiment.yaml"
STEPS_5 = ("duration=0.05", "backend=kinematic")


def gym_scenario(*overrides: str) -> gm.Scenario:
    return gm.load_scenario(default_scenario_path(), list(overrides))


def run_out(env) -> tuple[bool, bool]:
    """Step ``env`` straight ahead until the episode ends; (terminated, truncated)."""
    terminated = truncated = False
    while not (terminated or truncated):
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape, np.float32))
    return terminated, truncated


# --- row 16: truncation from the scenario, ResetNeeded past the end ------------------------


def test_the_registry_sets_no_fixed_episode_cap():
    code = f"import geofence_mujoco, gymnasium as gym; assert gym.spec({ENV_ID!r}).max_episode_steps is None"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)


def test_make_truncates_at_the_scenarios_duration_not_at_3000_steps():
    scenario = gym_scenario("duration=31", "backend=kinematic")
    env = gym.make(ENV_ID, scenario=scenario, terminate_on_exit=False)
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step([0.0])
        steps += 1
        assert not terminated
    assert steps == scenario.n_control_steps == 3100
    short = gym.make(ENV_ID, scenario=gym_scenario(*STEPS_5))
    short.reset(seed=0)
    assert run_out(short) == (False, True) and short.unwrapped.max_episode_steps == 5


def test_make_still_takes_an_explicit_cap():
    env = gym.make(ENV_ID, scenario=gym_scenario("duration=1", "backend=kinematic"), max_episode_steps=3)
    assert env.spec.max_episode_steps == 3
    wrapper = env
    while not isinstance(wrapper, TimeLimit):
        wrapper = wrapper.env
    env.reset(seed=0)
    assert [env.step([0.0])[3] for _ in range(3)] == [False, False, True]


@pytest.mark.parametrize("how", ["truncated", "terminated"])
def test_a_step_after_the_episode_ended_raises_reset_needed_before_the_plant_moves(how):
    if how == "truncated":
        env = GeofenceEnv(gym_scenario(*STEPS_5))
    else:
        env = GeofenceEnv(gym_scenario("duration=8", "backend=kinematic"))
    env.reset(seed=1)
    ended = run_out(env)
    assert ended == ((False, True) if how == "truncated" else (True, False))
    pose, steps = env._plant.pose(), env._steps
    with pytest.raises(ResetNeeded):
        env.step([0.0])
    assert env._plant.pose() == pose and env._steps == steps
    env.reset(seed=1)
    env.step([0.0])


# --- row 17: the shield's NaN actions and ResetNeeded -------------------------------------


@pytest.mark.parametrize("mode", ["omega", "wheels"])
def test_the_shield_replaces_a_nonfinite_action_by_the_law_and_counts_it(mode):
    shield = GeofenceShield(GeofenceEnv(gym_scenario("duration=0.1", "backend=kinematic"), action=mode))
    base = shield.unwrapped
    _, info = shield.reset(seed=0)
    assert info["nonfinite_actions"] == 0 and not info["nonfinite_action"]
    width = base.action_space.shape[0]
    for count, bad in enumerate((math.nan, math.inf, -math.inf), start=1):
        law = base.law_action()
        action = np.full(width, 0.0, np.float32)
        action[0] = bad
        *_, info = shield.step(action)
        assert info["nonfinite_action"] and info["shield_active"]
        assert info["nonfinite_actions"] == shield.nonfinite_actions == count
        assert base.sent_twist == pytest.approx(base.twist_of(base.command_for(law)))
    *_, info = shield.step(np.zeros(width, np.float32))
    assert not info["nonfinite_action"] and info["nonfinite_actions"] == 3
    _, info = shield.reset(seed=0)
    assert shield.nonfinite_actions == 0 == info["nonfinite_actions"]


@pytest.mark.parametrize("mode", ["omega", "wheels"])
def test_gymnasium_check_env_passes_for_the_shield(mode):
    shield = GeofenceShield(GeofenceEnv(gym_scenario("duration=0.5"), render_mode="rgb_array", action=mode))
    try:
        check_env(shield, skip_render_check=False)
    finally:
        shield.close()


def test_the_shield_still_refuses_an_action_of_the_wrong_size():
    shield = GeofenceShield(GeofenceEnv(gym_scenario(*STEPS_5)))
    shield.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        shield.step([0.0, math.nan])
    for wrong in (None, [[0.1]], "x"):
        with pytest.raises(ConfigError, match="action"):
            shield.step(wrong)
    assert shield.nonfinite_actions == 0
    shield.step(0.1)  # a bare number is the one-element omega action


def test_the_bare_env_still_refuses_a_nonfinite_action_before_the_plant_moves():
    env = GeofenceEnv(gym_scenario(*STEPS_5))
    env.reset(seed=0)
    pose = env._plant.pose()
    with pytest.raises(ConfigError, match="finite"):
        env.step([math.nan])
    assert env._plant.pose() == pose and env._steps == 0


def test_step_before_reset_raises_reset_needed_for_the_env_and_the_shield():
    env = GeofenceEnv(gym_scenario(*STEPS_5))
    with pytest.raises(ResetNeeded):
        env.step([0.0])
    shield = GeofenceShield(GeofenceEnv(gym_scenario(*STEPS_5)))
    with pytest.raises(ResetNeeded):
        shield.step([0.0])
    with pytest.raises(ResetNeeded):
        shield.predicted_error_ratio([0.0])


def test_the_shield_raises_reset_needed_after_truncation():
    shield = GeofenceShield(GeofenceEnv(gym_scenario(*STEPS_5)))
    shield.reset(seed=0)
    assert run_out(shield) == (False, True)
    steps = shield.unwrapped._steps
    with pytest.raises(ResetNeeded):
        shield.step([0.0])
    assert shield.unwrapped._steps == steps


# --- row 18: API arguments ------------------------------------------------------------------


@pytest.mark.parametrize("source", [None, 5, 1.5, b"scenarios/khepera_experiment.yaml", ["a"], object()])
def test_load_scenario_refuses_a_source_of_the_wrong_type_naming_path(source):
    with pytest.raises(ConfigError, match=r"^path = .*scenario YAML file or a scenario mapping"):
        gm.load_scenario(source)


def test_load_scenario_refuses_an_empty_path():
    with pytest.raises(ConfigError, match=r"^path = '': .*empty"):
        gm.load_scenario("")


def test_load_scenario_takes_a_mapping_and_leaves_it_unchanged():
    data = read_yaml(EXPERIMENT)
    snapshot = repr(data)
    from_file = gm.load_scenario(EXPERIMENT, ["robot.start.x=0.1"])
    from_mapping = gm.load_scenario(data, ["robot.start.x=0.1"])
    assert from_mapping == from_file and repr(data) == snapshot
    unnamed = {key: value for key, value in data.items() if key != "name"}
    assert gm.load_scenario(unnamed) == dataclasses.replace(gm.load_scenario(data), name="scenario")
    with pytest.raises(ConfigError, match=r"robot\.speed"):
        gm.load_scenario(data, ["robot.speed=-1"])


def test_a_read_only_or_self_containing_mapping_is_handled():
    data = read_yaml(EXPERIMENT)
    frozen = types.MappingProxyType({**data, "robot": types.MappingProxyType(data["robot"])})
    assert gm.load_scenario(frozen, ["robot.speed=0.2"]).robot.speed == 0.2
    looped: dict = {}
    looped["robot"] = looped
    with pytest.raises(ConfigError, match=r"^path = .*contains itself"):
        gm.load_scenario(looped)


@pytest.mark.parametrize("overrides", ["duration=1", b"duration=1", {"duration": 1}, 5])
def test_overrides_must_be_a_list_of_strings(overrides):
    with pytest.raises(ConfigError, match=r"^overrides = .*list of 'key=value' strings"):
        gm.load_scenario(EXPERIMENT, overrides)


def test_each_override_is_named_by_its_index():
    with pytest.raises(ConfigError, match=r"^overrides\[1\] = 5: must be a 'key=value' string"):
        gm.load_scenario(EXPERIMENT, ["duration=1", 5])
    with pytest.raises(ConfigError, match=r"^overrides\[0\] = 'duration': must look like key=value"):
        gm.load_scenario(EXPERIMENT, ["duration"])
    assert gm.load_scenario(EXPERIMENT, None) == gm.load_scenario(EXPERIMENT)
    assert gm.load_scenario(EXPERIMENT, (f"duration={d}" for d in (1, 2))).duration == 2


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"out": ""}, r"^out = '': must be a non-empty path .*; it is empty"),
        ({"out": 5}, r"^out = 5: must be a non-empty path"),
        ({"out": b"runs/x"}, r"^out = b'runs/x'"),
        ({"video": "yes"}, r"^video = 'yes': must be True or False"),
        ({"progress": 1}, r"^progress = 1: must be True or False"),
    ],
)
def test_run_refuses_bad_arguments_naming_them_and_writes_nothing(kwargs, pattern, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    scenario = gm.load_scenario(EXPERIMENT, ["duration=0.1", "backend=kinematic"])
    with pytest.raises(ConfigError, match=pattern) as raised:
        gm.run(scenario, **kwargs)
    assert list(tmp_path.iterdir()) == []
    assert isinstance(raised.value, OutputError) == (kwargs.get("out") == "")


@pytest.mark.parametrize("function", [gm.run, gm.check])
@pytest.mark.parametrize("scenario", [None, 5, b"x", ""])
def test_run_and_check_refuse_a_bad_scenario_naming_it(function, scenario):
    with pytest.raises(GeofenceError, match=rf"^scenario = {re.escape(repr(scenario))}: "):
        function(scenario)


def test_run_check_and_the_env_take_a_scenario_mapping():
    data = read_yaml(EXPERIMENT)
    data.update(duration=0.1, backend="kinematic")
    assert gm.check(data).delta_T == gm.check(EXPERIMENT).delta_T
    assert gm.run(data).summary.contained
    env_data = read_yaml(default_scenario_path())
    env_data.update(duration=0.05, backend="kinematic")
    assert GeofenceEnv(env_data).max_episode_steps == 5
    with pytest.raises(ConfigError, match=r"^scenario = 5"):
        GeofenceEnv(5)


def test_a_summary_is_rebuilt_only_from_a_mapping_with_its_keys():
    summary = gm.run(gm.load_scenario(str(SCENARIOS / "paper_example1_small_root.yaml"), ["duration=1"]))
    data = summary.summary.to_dict()
    assert gm.RunSummary.from_dict(data).to_dict() == data
    with pytest.raises(gm.ConfigError, match="must be a mapping"):
        gm.RunSummary.from_dict(5)
    partial = {k: v for k, v in data.items() if k != "contained"}
    with pytest.raises(gm.ConfigError, match="lacks the RunSummary keys contained"):
        gm.RunSummary.from_dict(partial)
