"""The Gymnasium environment, the Möbius shield and the policies (``geofence_mujoco.envs``)."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import geofence_mujoco
from conftest import REPO, SCENARIOS
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.feasibility import initial_error
from geofence_mujoco.envs import (
    ENV_ID,
    GeofenceEnv,
    GeofenceShield,
    MobiusPolicy,
    RandomPolicy,
    SpinPolicy,
    StraightPolicy,
    TowardFencePolicy,
)
from geofence_mujoco.envs.evaluate import run_episode
from geofence_mujoco.envs.geofence_env import ACTION_MODES, default_scenario_path, resolve_scenario
from geofence_mujoco.envs.shield import predict_turn
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.loop.kinematic import arc
from geofence_mujoco.runs.runner import simulate

ADVERSARIES = (RandomPolicy, StraightPolicy, TowardFencePolicy, SpinPolicy)


def short(seconds: float, *overrides: str, path=None):
    """The default environment scenario (or ``path``) cut to ``seconds``, with overrides."""
    return load_scenario(path or default_scenario_path(), [f"duration={seconds}", *overrides])


@pytest.fixture(scope="module")
def env():
    e = GeofenceEnv()
    yield e
    e.close()


@pytest.mark.slow
def test_import_registers_the_id_with_a_string_entry_point_and_imports_no_simulator():
    code = (
        "import sys, geofence_mujoco, gymnasium as gym; "
        f"spec = gym.spec({ENV_ID!r}); "
        "assert spec.entry_point == 'geofence_mujoco.envs:GeofenceEnv', spec.entry_point; "
        "assert spec.max_episode_steps is None; "
        "assert 'mujoco' not in sys.modules and 'geofence_mujoco.envs' not in sys.modules"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)
    # gymnasium 1.x has no plugin entry points; its "module:id" form imports the package itself
    code = (
        "import gymnasium as gym; "
        f"env = gym.make('geofence_mujoco:{ENV_ID}', scenario='scenarios/gym_khepera.yaml'); "
        "assert type(env.unwrapped).__name__ == 'GeofenceEnv'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)
    assert geofence_mujoco.GYM_ENV_ID == ENV_ID


def test_make_takes_a_scenario_path_and_truncates_at_its_duration():
    env = gym.make(ENV_ID, scenario=SCENARIOS / "gym_khepera.yaml", render_mode=None)
    try:
        assert isinstance(env.unwrapped, GeofenceEnv)
        assert env.unwrapped.scenario.name == "gym_khepera"
        assert env.spec.max_episode_steps is None and env.unwrapped.max_episode_steps == 3000
        obs, _ = env.reset(seed=0)
        assert env.observation_space.contains(obs)
    finally:
        env.close()


def test_the_default_scenario_is_the_noisy_physics_experiment(env):
    s = env.scenario
    assert s.backend == "physics" and s.controller.rate_hz == 100 and s.duration == 30
    assert s.sensors.position_noise_std == 0.002 and s.sensors.heading_noise_std_deg == 0.5
    assert s.geometry == load_scenario(SCENARIOS / "khepera_experiment.yaml").geometry


def test_gymnasium_check_env_passes():
    env = GeofenceEnv(short(1.0), render_mode="rgb_array")
    try:
        check_env(env, skip_render_check=False)
    finally:
        env.close()


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    def episode(seed):
        e = GeofenceEnv(short(1.0))
        obs, _ = e.reset(seed=seed)
        rows = [obs]
        rng = np.random.default_rng(5)
        for _ in range(50):
            obs, reward, *_, info = e.step(rng.uniform(-3, 3, 1).astype(np.float32))
            rows.append(np.append(obs, [reward, info["fence_margin_m"]]))
        return np.concatenate(rows), e.scenario.sensors.seed

    a, seed_a = episode(11)
    b, seed_b = episode(11)
    c, seed_c = episode(12)
    assert np.array_equal(a, b) and seed_a == seed_b
    assert not np.allclose(a[:9], c[:9]) and seed_a != seed_c


def test_drawn_starts_lie_inside_the_fence_with_a_feasible_heading(env):
    for seed in range(40):
        env.reset(seed=seed)
        start = env.scenario.robot.start
        assert env.fence.margin(complex(start.x, start.y)) > 0.0
        heading = math.radians(start.heading_deg)
        assert initial_error(env.law, start.x, start.y, heading) < env.law.barrier_delta


def test_options_fix_the_start_and_bad_options_name_the_field(env):
    env.reset(seed=0, options={"start": {"x": 0.2, "y": -1.0, "heading_deg": 10.0}})
    x, y, heading = env._plant.pose()
    assert (x, y, math.degrees(heading)) == pytest.approx((0.2, -1.0, 10.0), abs=1e-9)
    with pytest.raises(ConfigError, match=r"options\.start\.x"):
        env.reset(options={"start": {"x": "a", "y": 0.0, "heading_deg": 0.0}})
    with pytest.raises(ConfigError, match=r"options\.start.*inside the fence"):
        env.reset(options={"start": {"x": 5.0, "y": 0.0, "heading_deg": 0.0}})
    with pytest.raises(ConfigError, match=r"options\.strat.*did you mean 'start'"):
        env.reset(options={"strat": {}})


def test_observations_come_from_the_measured_pose_and_stay_in_their_box():
    noisy = GeofenceEnv(short(1.0))
    exact = GeofenceEnv(short(1.0, "sensors.position_noise_std=0", "sensors.heading_noise_std_deg=0",
                             "sensors.latency_steps=0"))  # fmt: skip
    for e in (noisy, exact):
        obs, _ = e.reset(seed=3)
        for _ in range(30):
            assert e.observation_space.contains(obs)
            x, y, heading = e._plant.pose()
            close = np.allclose(obs[:4], [x, y, math.cos(heading), math.sin(heading)], atol=1e-6)
            assert close == (e is exact)
            assert obs[8] == pytest.approx(abs(complex(obs[6], obs[7])) / e.delta_T, rel=1e-5)
            obs, *_ = e.step(e.action_space.sample())


def test_the_action_box_is_what_the_wheels_realise_at_the_forward_speed(env):
    dims, v = env.scenario.robot.dimensions, env.scenario.robot.speed
    bound = 2.0 * (dims.wheel_speed_limit_mps - v) / dims.wheel_separation_m
    assert env.action_space.high[0] == pytest.approx(bound, rel=1e-6)
    edge = env.command_for(env.action_space.high)
    assert (
        not edge.saturated and max(abs(edge.v_left_mps), abs(edge.v_right_mps)) < dims.wheel_speed_limit_mps
    )
    beyond = env.command_for([2.0 * bound])
    assert beyond.saturated and max(abs(beyond.v_left_mps), abs(beyond.v_right_mps)) == pytest.approx(
        dims.wheel_speed_limit_mps
    )
    wheels = GeofenceEnv(short(1.0), action="wheels")
    assert np.allclose(wheels.action_space.high, dims.wheel_speed_limit_mps)
    assert not wheels.command_for(wheels.action_space.low).saturated
    command = wheels.command_for([0.1, 0.3])
    assert (command.v_left_mps, command.v_right_mps, command.saturated) == pytest.approx((0.1, 0.3, False))
    env.reset(seed=0)
    _, _, _, _, info = env.step([2.0 * bound])
    assert info["saturated"]
    with pytest.raises(ConfigError, match="action"):
        env.step([math.nan])


def test_bad_arguments_name_the_parameter():
    with pytest.raises(ConfigError, match="action.*'omega', 'wheels'"):
        GeofenceEnv(short(1.0), action="speed")
    with pytest.raises(ConfigError, match="render_mode.*rgb_array"):
        GeofenceEnv(short(1.0), render_mode="human")
    with pytest.raises(ConfigError, match="controller.law"):
        GeofenceEnv(short(1.0, "controller.law=baseline"))
    with pytest.raises(ConfigError, match="scenario"):
        resolve_scenario(42)
    env = GeofenceEnv(short(1.0))
    bad = ({"engage": 1.5}, {"release": 0.9}, {"lookahead_steps": 0}, {"ceiling": 0.1})
    for kwargs in bad:
        (field,) = kwargs
        with pytest.raises(ConfigError, match=field):
            GeofenceShield(env, **kwargs)


def test_cost_agrees_with_the_runs_containment_judgement():
    """The baseline law's run breaches on compare_baseline; replaying its commands in the
    environment gives the same true path, and a cost exactly where the run's log is outside."""
    run_scenario = load_scenario(
        SCENARIOS / "compare_baseline.yaml", ["backend=kinematic", "controller.law=baseline", "duration=12"]
    )
    sim = simulate(run_scenario)
    assert not sim.summary.contained
    env = GeofenceEnv(dataclasses.replace(run_scenario, controller=load_scenario(
        SCENARIOS / "compare_baseline.yaml").controller), terminate_on_exit=False)  # fmt: skip
    start = run_scenario.robot.start
    env.reset(seed=0, options={"start": {"x": start.x, "y": start.y, "heading_deg": start.heading_deg}})
    cols = sim.cols
    costs, xs = [], []
    for k in range(len(cols["t"]) - 1):
        *_, info = env.step([cols["omega_cmd"][k]])
        costs.append(info["cost"])
        xs.append(env._plant.pose()[:2])
    assert np.allclose(xs, np.column_stack([cols["x"][1:], cols["y"][1:]]), atol=1e-9)
    assert np.array_equal(np.array(costs) > 0, cols["fence_margin_m"][1:] <= 0.0)
    assert sum(costs) > 0


def test_leaving_the_fence_terminates_unless_turned_off_and_time_truncates():
    scenario = short(8.0, "backend=kinematic")
    straight = StraightPolicy(None)
    on = run_episode(GeofenceEnv(scenario), straight, seed=1)
    assert on.terminated and on.cost > 0 and on.steps < 800
    assert on.min_fence_margin_m < -scenario.robot.dimensions.body_radius_m
    off = run_episode(GeofenceEnv(scenario, terminate_on_exit=False), straight, seed=1)
    assert not off.terminated and off.steps == 800 and off.cost > on.cost


@pytest.mark.slow
@pytest.mark.parametrize("policy", ADVERSARIES, ids=lambda p: p.__name__)
def test_the_shield_keeps_adversaries_inside_under_physics_noise_and_saturation(policy):
    env = GeofenceShield(GeofenceEnv(short(12.0)))
    bare = GeofenceEnv(short(12.0))
    for seed in (0, 1):
        stats = run_episode(env, policy(env), seed)
        assert stats.cost == 0 and stats.min_fence_margin_m > 0.0 and stats.steps == 1200, stats
        assert stats.shield_steps > 0
    if policy is not SpinPolicy:
        assert run_episode(bare, policy(bare), 0).cost > 0


def test_the_shield_keeps_random_wheel_speeds_inside():
    env = GeofenceShield(GeofenceEnv(short(8.0), action="wheels"))
    stats = run_episode(env, RandomPolicy(env), 4)
    assert stats.cost == 0 and stats.shield_steps > 0 and not stats.terminated


@pytest.mark.slow
def test_the_shield_rarely_acts_on_the_mobius_policy():
    env = GeofenceShield(GeofenceEnv())
    policy = MobiusPolicy(env)
    episodes = [run_episode(env, policy, seed) for seed in range(4)]
    assert all(e.cost == 0 for e in episodes)
    share = sum(e.shield_steps for e in episodes) / sum(e.steps for e in episodes)
    assert share < 0.05, share


def test_the_robust_law_keeps_the_barrier_from_the_worst_start_of_the_evidence():
    # Seed 52: a start 2.5 cm inside the fence at the edge of the robust window. Before the
    # course estimator started at the plant's identified slip time, the law alone carried the
    # true |E| to 1.006 delta_T here (margin 0.3 mm).
    env = GeofenceEnv()
    stats = run_episode(env, MobiusPolicy(env), 52)
    assert stats.cost == 0 and stats.max_E_over_delta_T < 1.0, stats


def _rewards_and_costs(env, policy, seed: int) -> tuple[np.ndarray, float]:
    """(every step's reward, the episode's summed cost) of ``policy`` from ``seed``."""
    obs, _ = env.reset(seed=seed)
    policy.reset(seed=seed)
    rewards, cost, done = [], 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(reward)
        cost += info["cost"]
        done = terminated or truncated
    return np.array(rewards), cost


def test_the_mobius_policy_keeps_the_fence_and_earns_the_orbit_reward_in_both_action_modes():
    """Once on the orbit the reward is about -(measured orbit error): about 1 cm of residual and
    noise. Driving straight out of the fence instead costs metres per step."""
    last_2_s = 200
    envs = {
        action: GeofenceEnv(short(10.0), action=action, terminate_on_exit=False) for action in ACTION_MODES
    }
    for env in envs.values():
        rewards, cost = _rewards_and_costs(env, MobiusPolicy(env), 2)
        assert cost == 0 and len(rewards) == 1000
        assert -0.02 < rewards[-last_2_s:].mean() < 0.0
    rewards, cost = _rewards_and_costs(envs["omega"], StraightPolicy(envs["omega"]), 2)
    assert cost > 0 and rewards[-last_2_s:].mean() < -1.0


def test_rgb_array_frames_show_the_growing_trail_and_the_hud():
    env = GeofenceEnv(short(1.0, "video.width=160", "video.height=96"), render_mode="rgb_array")
    plain = GeofenceEnv(short(1.0, "video.width=160", "video.height=96"), render_mode="rgb_array", hud=False)
    try:
        frames = []
        for e in (env, plain):
            e.reset(seed=2)
            first = e.render()
            for _ in range(60):
                e.step([0.0])
            frames.append((first, e.render()))
        (_, a1), (b0, b1) = frames
        assert a1.shape == (96, 160, 3) and a1.dtype == np.uint8
        assert not np.array_equal(b0, b1)
        assert not np.array_equal(a1, b1)
        assert GeofenceEnv(short(1.0)).render() is None
    finally:
        env.close()
        plain.close()


def test_the_prediction_ramps_the_turn_rate_from_the_encoders_and_brakes_it():
    ideal = predict_turn(0.0, 0.0, 0.0, 0.5, 0.0, 2.0, 0.01, 0.0, math.inf)
    assert ideal == arc(0.0, 0.0, 0.0, 0.5, 2.0, 0.01)
    # from rest towards 6 rad/s at 52 rad/s^2: 0.52 rad/s after the 10 ms hold, then 20 ms of
    # lag and 5 ms of braking at that rate's mean
    _, _, heading = predict_turn(0.0, 0.0, 0.0, 0.5, 0.0, 6.0, 0.01, 0.02, 52.0)
    assert heading == pytest.approx(0.5 * 0.52 * 0.01 + 0.52 * (0.02 + 0.5 * 0.52 / 52.0))
    # already turning at the command: no ramp
    _, _, heading = predict_turn(0.0, 0.0, 0.0, 0.5, 6.0, 6.0, 0.01, 0.02, 52.0)
    assert heading == pytest.approx(6.0 * (0.01 + 0.02 + 0.5 * 6.0 / 52.0))


def test_the_shield_predicts_with_the_presets_drive_and_validates_before_tracking():
    epuck = dataclasses.replace(
        short(2.0),
        robot=dataclasses.replace(short(2.0).robot, preset="epuck", wheel_speed_limit=None, speed=0.08),
    )
    shield = GeofenceShield(GeofenceEnv(epuck))
    assert shield._lag_s == pytest.approx(0.01)
    env = GeofenceEnv()
    with pytest.raises(ConfigError, match="engage"):
        GeofenceShield(env, engage=0.0)
    assert not env._tracking


@pytest.mark.parametrize("scenario", ["gym_khepera.yaml", "general_position_cw.yaml"])
def test_the_array_forms_equal_the_scalar_ones_on_general_geometry(scenario):
    """``observations``, ``step_infos``, ``exited`` and ``reward`` (what the vector env computes
    for all its environments at once) give each pose the bits ``step`` gives it alone."""
    env = GeofenceEnv(load_scenario(SCENARIOS / scenario))
    env.reset(seed=3)
    rng = np.random.default_rng(5)
    fence = env.fence
    radius = fence.radius_m * np.sqrt(rng.uniform(0.0, 1.3, 200))
    angle = rng.uniform(-math.pi, math.pi, 200)
    x = fence.center_xy_m[0] + radius * np.cos(angle)
    y = fence.center_xy_m[1] + radius * np.sin(angle)
    heading = rng.uniform(-math.pi, math.pi, 200)
    saturated = rng.uniform(size=200) < 0.5
    steps = rng.integers(0, env.max_episode_steps, 200)
    omega = rng.uniform(-env.omega_max_radps, env.omega_max_radps, 200)
    rows = env.observations(x, y, heading)
    infos = env.step_infos(x, y, heading, saturated, steps)
    exited = env.exited(infos["fence_margin_m"])
    rewards = env.reward(rows[:, 4].astype(np.float64), omega)
    assert exited.any() and not exited.all()
    for j in range(200):
        pose = (float(x[j]), float(y[j]), float(heading[j]))
        env.measured_pose = pose
        assert np.array_equal(rows[j], env._observation()), j
        env._steps = int(steps[j])
        info = env._info(*pose, saturated=bool(saturated[j]))
        assert {key: column[j] for key, column in infos.items()} == info, j
        assert exited[j] == env.exited(info["fence_margin_m"])
        assert rewards[j] == env.reward(float(rows[j, 4]), float(omega[j]))
