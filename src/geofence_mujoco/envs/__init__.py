"""The geofence as a Gymnasium environment, the Möbius shield, and policies.

``import geofence_mujoco`` registers :data:`ENV_ID` (string entry points; this package is
only imported by ``gymnasium.make`` and ``gymnasium.make_vec``).
"""

from geofence_mujoco.envs.geofence_env import OBSERVATION_NAMES, GeofenceEnv
from geofence_mujoco.envs.policies import (
    POLICIES,
    MobiusPolicy,
    RandomPolicy,
    SpinPolicy,
    StraightPolicy,
    TowardFencePolicy,
)
from geofence_mujoco.envs.shield import GeofenceShield
from geofence_mujoco.envs.vector_env import GeofenceVectorEnv
from geofence_mujoco.envs.vector_shield import GeofenceVectorShield
from geofence_mujoco.registration import GYM_ENV_ID

ENV_ID = GYM_ENV_ID
"""The Gymnasium id of :class:`GeofenceEnv`."""

__all__ = [
    "ENV_ID",
    "OBSERVATION_NAMES",
    "POLICIES",
    "GeofenceEnv",
    "GeofenceShield",
    "GeofenceVectorEnv",
    "GeofenceVectorShield",
    "MobiusPolicy",
    "RandomPolicy",
    "SpinPolicy",
    "StraightPolicy",
    "TowardFencePolicy",
]
