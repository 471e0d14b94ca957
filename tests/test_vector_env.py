"""The vector environment: N geofence environments on one physics batch, equal to N single ones.

The reference is Gymnasium's own ``SyncVectorEnv`` over N :class:`GeofenceEnv` (same seeds,
same actions, the same NEXT_STEP autoreset): every observation, reward, flag and info array
must be equal bit for bit, through autoresets, with random actions, the Möbius policy and
the shield. Episodes are cut to fractions of a second so that several autoresets happen.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import geofence_mujoco  # noqa: F401  (registers the environment)
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.envs import (
    ENV_ID,
    GeofenceEnv,
    GeofenceShield,
    GeofenceVectorEnv,
    GeofenceVectorShield,
    MobiusPolicy,
    TowardFencePolicy,
)
from geofence_mujoco.envs.geofence_env import default_scenario_path
from geofence_mujoco.errors import ConfigError

N_ENVS = 3


def short(seconds: float, *overrides: str):
    """The default environment scenario cut to ``seconds``."""
    return load_scenario(default_scenario_path(), [f"duration={seconds}", *overrides])


def reference(scenario, n: int = N_ENVS, shield: bool = False, **kwargs) -> SyncVectorEnv:
    """N single environments in Gymnasium's SyncVectorEnv (the NEXT_STEP autoreset)."""

    def make():
        env = GeofenceEnv(scenario, **kwargs)
        return GeofenceShield(env) if shield else env

    return SyncVectorEnv([make for _ in range(n)])


def assert_same(ours, theirs) -> None:
    """Equal bit for bit, with equal dtypes; tuples item by item, dicts (infos) key by key."""
    if isinstance(theirs, tuple):
        assert len(ours) == len(theirs)
        for a, b in zip(ours, theirs, strict=True):
            assert_same(a, b)
        return
    if isinstance(theirs, dict):
        assert ours.keys() == theirs.keys()
        for key in theirs:
            assert_same(ours[key], theirs[key])
        return
    ours, theirs = np.asarray(ours), np.asarray(theirs)
    assert ours.dtype == theirs.dtype and ours.shape == theirs.shape
    assert np.array_equal(ours, theirs), (ours, theirs)


def run_both(ours, theirs, actions_of, steps: int, seed: int = 11) -> dict[str, int]:
    """Step both vector environments with the same actions; assert each result equal; count
    the ends of episodes."""
    obs, infos = ours.reset(seed=seed)
    ref_obs, ref_infos = theirs.reset(seed=seed)
    assert_same(obs, ref_obs)
    assert_same(infos, ref_infos)
    ends = {"terminated": 0, "truncated": 0}
    for k in range(steps):
        actions = actions_of(k, obs)
        result = ours.step(actions)
        assert_same(result, theirs.step(actions))
        obs = result[0]
        ends["terminated"] += int(result[2].sum())
        ends["truncated"] += int(result[3].sum())
    return ends


def test_make_vec_gives_the_batch_vector_env_with_next_step_autoreset():
    envs = gym.make_vec(ENV_ID, num_envs=N_ENVS, scenario=short(0.2))
    base = envs.unwrapped
    assert isinstance(base, GeofenceVectorEnv) and base.physics.n_runs == N_ENVS
    assert base.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    assert gym.spec(ENV_ID).vector_entry_point == "geofence_mujoco.envs:GeofenceVectorEnv"
    envs.close()


def test_random_actions_equal_n_single_envs_through_autoresets():
    scenario = short(0.3)
    rng = np.random.default_rng(3)
    ours = GeofenceVectorEnv(N_ENVS, scenario)
    bound = float(ours.single_action_space.high[0])
    ends = run_both(
        ours,
        reference(scenario),
        lambda k, obs: rng.uniform(-1.5 * bound, 1.5 * bound, (N_ENVS, 1)).astype(np.float32),
        steps=75,
    )
    assert ends["truncated"] == 2 * N_ENVS


def test_wheels_mode_equals_n_single_envs():
    scenario = short(0.2)
    rng = np.random.default_rng(4)
    ours = GeofenceVectorEnv(N_ENVS, scenario, action="wheels")
    ends = run_both(
        ours, reference(scenario, action="wheels"), lambda k, obs: rng.uniform(-1, 1, (N_ENVS, 2)), steps=45
    )
    assert ends["truncated"] == 2 * N_ENVS


def test_terminations_at_different_steps_leave_the_other_envs_undisturbed():
    """Straight ahead: the envs leave the fence (terminate) at different steps and restart in
    their own rows while the others drive on."""
    scenario = short(4.0)
    ours = GeofenceVectorEnv(N_ENVS, scenario)
    ends = run_both(ours, reference(scenario), lambda k, obs: np.zeros((N_ENVS, 1), np.float32), steps=400)
    assert ends["terminated"] >= N_ENVS


def _policy_actions(venv, policies):
    """Per-environment policies, each reset when its environment has just been reset."""
    just_reset = np.ones(len(policies), dtype=bool)

    def actions_of(k, obs):
        nonlocal just_reset
        rows = []
        for i, policy in enumerate(policies):
            if just_reset[i]:
                policy.reset()
            rows.append(policy(obs[i]))
        just_reset = venv.autoreset_pending.copy()  # the coming step resets these
        return np.stack(rows)

    return actions_of


def test_the_mobius_policy_equals_n_single_envs():
    scenario = short(0.4)
    ours = GeofenceVectorEnv(N_ENVS, scenario)
    policies = [MobiusPolicy(env) for env in ours.envs]
    ends = run_both(ours, reference(scenario), _policy_actions(ours, policies), steps=90)
    assert ends["truncated"] == 2 * N_ENVS and ends["terminated"] == 0


def test_autoreset_returns_the_reset_step_and_ignores_its_action():
    scenario = short(0.05)
    envs = GeofenceVectorEnv(2, scenario)
    envs.reset(seed=1)
    zero = np.zeros((2, 1), np.float32)
    for _ in range(5):
        obs, rewards, terminated, truncated, infos = envs.step(zero)
    assert truncated.all() and envs.autoreset_pending.all()
    assert infos["t_s"] == pytest.approx([0.05, 0.05])
    obs, rewards, terminated, truncated, infos = envs.step(np.full((2, 1), np.nan, np.float32))
    assert not terminated.any() and not truncated.any() and np.all(rewards == 0.0)
    assert np.all(infos["t_s"] == 0.0) and not envs.autoreset_pending.any()
    single = GeofenceEnv(scenario)
    single.reset(seed=1)
    for _ in range(5):
        single.step([0.0])
    first_obs, _ = single.reset()
    assert np.array_equal(obs[0], first_obs)


def test_the_shield_on_the_vector_env_equals_shielded_single_envs():
    """The fence-seeking adversary with the shield: every decision and result as in N
    ``GeofenceShield(GeofenceEnv)``, a non-finite row replaced, nobody leaving the fence."""
    scenario = short(0.6)
    ours = GeofenceVectorShield(GeofenceVectorEnv(N_ENVS, scenario))
    adversaries = [TowardFencePolicy(env) for env in ours.unwrapped.envs]

    def actions_of(k, obs):
        actions = np.stack([policy(obs[i]) for i, policy in enumerate(adversaries)])
        if k % 17 == 5:
            actions[1, 0] = np.nan
        return actions

    ends = run_both(ours, reference(scenario, shield=True), actions_of, steps=130)
    assert ends["truncated"] == 2 * N_ENVS and ends["terminated"] == 0
    assert sum(shield.nonfinite_actions for shield in ours.shields) > 0


def test_the_shield_engages_and_keeps_the_adversary_inside():
    scenario = short(6.0)
    envs = GeofenceVectorShield(gym.make_vec(ENV_ID, num_envs=2, scenario=scenario))
    adversaries = [TowardFencePolicy(env) for env in envs.unwrapped.envs]
    obs, _ = envs.reset(seed=2)
    engaged = 0
    for _ in range(250):
        actions = np.stack([policy(obs[i]) for i, policy in enumerate(adversaries)])
        obs, _, terminated, _, infos = envs.step(actions)
        engaged += int(infos["shield_active"].sum())
        assert not terminated.any() and np.all(infos["cost"] == 0.0)
    assert engaged > 0


def test_the_vector_api_contract():
    """What Gymnasium's vector API promises (Gymnasium 1.4 has no vector env checker)."""
    envs = gym.make_vec(ENV_ID, num_envs=N_ENVS, scenario=short(0.1))
    single = GeofenceEnv(short(0.1))
    assert envs.num_envs == N_ENVS
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space == gym.vector.utils.batch_space(single.observation_space, N_ENVS)
    assert envs.action_space == gym.vector.utils.batch_space(single.action_space, N_ENVS)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(envs.action_space.sample())
    obs, infos = envs.reset(seed=[4, 5, 6])
    assert obs in envs.observation_space and obs.dtype == np.float32
    again, _ = envs.reset(seed=4)
    assert np.array_equal(obs, again)
    envs.action_space.seed(0)
    obs, rewards, terminated, truncated, infos = envs.step(envs.action_space.sample())
    assert obs.shape == (N_ENVS, 9) and obs in envs.observation_space
    assert rewards.dtype == np.float64 and rewards.shape == (N_ENVS,)
    assert terminated.dtype == truncated.dtype == np.bool_ and terminated.shape == (N_ENVS,)
    for key in ("cost", "fence_margin_m", "E_over_delta_T", "saturated", "t_s"):
        assert infos[key].shape == (N_ENVS,) and infos[f"_{key}"].all()
    other, _ = envs.reset(seed=7)
    assert not np.array_equal(other, again)
    envs.close()


def test_a_masked_reset_restarts_only_those_envs():
    scenario = short(0.2)
    ours, ref = GeofenceVectorEnv(N_ENVS, scenario), reference(scenario)
    rng = np.random.default_rng(8)
    run_both(ours, ref, lambda k, obs: rng.uniform(-2, 2, (N_ENVS, 1)).astype(np.float32), steps=7)
    mask = np.array([False, True, False])
    assert_same(
        ours.reset(options={"reset_mask": mask.copy()}), ref.reset(options={"reset_mask": mask.copy()})
    )
    for _ in range(8):
        actions = rng.uniform(-2, 2, (N_ENVS, 1)).astype(np.float32)
        assert_same(ours.step(actions), ref.step(actions))


def test_a_bad_action_row_raises_before_anything_moves():
    envs = GeofenceVectorEnv(2, short(0.2))
    envs.reset(seed=0)
    before = envs.physics.batch.state.copy()
    with pytest.raises(ConfigError, match="action"):
        envs.step(np.array([[0.1], [np.inf]], np.float32))
    assert np.array_equal(envs.physics.batch.state, before)
    with pytest.raises(ConfigError, match="actions"):
        envs.step(np.zeros((3, 1), np.float32))


def test_construction_refuses_what_it_cannot_batch():
    with pytest.raises(ConfigError, match="backend"):
        GeofenceVectorEnv(2, short(0.2, "backend=kinematic"))
    with pytest.raises(ConfigError, match="num_envs"):
        GeofenceVectorEnv(0, short(0.2))
    with pytest.raises(ConfigError, match="render_mode"):
        GeofenceVectorEnv(2, short(0.2), render_mode="rgb_array")
    with pytest.raises(TypeError, match="GeofenceVectorEnv"):
        GeofenceVectorShield(reference(short(0.2)))
