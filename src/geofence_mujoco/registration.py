"""The Gymnasium registration of the environment, without importing it (or MuJoCo)."""

from __future__ import annotations

GYM_ENV_ID = "geofence_mujoco/GeofenceKhepera-v0"
"""The Gymnasium id of :class:`geofence_mujoco.envs.GeofenceEnv`."""


def register_gym_env() -> None:
    """Register :data:`GYM_ENV_ID` with string entry points (the env modules are not imported):
    ``GeofenceEnv`` for ``gymnasium.make`` and ``GeofenceVectorEnv`` (N environments on one
    physics batch) for ``gymnasium.make_vec``.

    No ``max_episode_steps``: the environment truncates at its scenario's duration, which a
    fixed cap here would override (``gymnasium.make(..., max_episode_steps=N)`` still adds one).
    """
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:
        return
    if GYM_ENV_ID not in registry:
        register(
            id=GYM_ENV_ID,
            entry_point="geofence_mujoco.envs:GeofenceEnv",
            vector_entry_point="geofence_mujoco.envs:GeofenceVectorEnv",
        )
