"""A random policy with and without the Möbius shield (docs/gym.md)."""

import gymnasium as gym

import geofence_mujoco  # noqa: F401  (registers geofence_mujoco/GeofenceKhepera-v0)
from geofence_mujoco.envs import GeofenceShield

for shielded in (False, True):
    env = gym.make("geofence_mujoco/GeofenceKhepera-v0")  # physics, 2 mm / 0.5 deg noise, 30 s
    env = GeofenceShield(env) if shielded else env
    obs, info = env.reset(seed=0)
    env.action_space.seed(0)
    cost, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        cost, done = cost + info["cost"], terminated or truncated
    margin = info["fence_margin_m"]
    print(f"shield={shielded}: cost {cost:.0f}, {info['t_s']:.2f} s, fence margin {margin:+.3f} m")
