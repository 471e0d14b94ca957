"""Möbius-transformation geofence control (Singh & Jain) on a simulated Khepera IV.

The maths (:mod:`geometry`, :mod:`control`, :mod:`feasibility`, :mod:`bounds`,
:mod:`wheels`, :mod:`sensing`, :mod:`kinematic`, :mod:`robust`) imports numpy only; MuJoCo,
dm_control, rendering and the CLI sit on top of it.

The public API (README "Python API")::

    import geofence_mujoco as gm
    result = gm.run(gm.load_scenario("scenarios/khepera_experiment.yaml"))
"""

import os

__version__ = "0.3.0"

os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering unless the user chose otherwise

from geofence_mujoco.api import check, load_scenario, run
from geofence_mujoco.errors import (
    ConfigError,
    GeofenceError,
    InfeasibleStartError,
    ModelError,
    RenderError,
    SimulationError,
)
from geofence_mujoco.results import CheckResult, RunResult, RunSummary
from geofence_mujoco.scenario import Scenario

__all__ = [
    "GYM_ENV_ID",
    "CheckResult",
    "ConfigError",
    "GeofenceError",
    "InfeasibleStartError",
    "ModelError",
    "RenderError",
    "RunResult",
    "RunSummary",
    "Scenario",
    "SimulationError",
    "__version__",
    "check",
    "load_scenario",
    "run",
]

GYM_ENV_ID = "geofence_mujoco/GeofenceKhepera-v0"
"""The Gymnasium id of :class:`geofence_mujoco.envs.GeofenceEnv`."""


def _register_gym_env() -> None:
    """Register :data:`GYM_ENV_ID` with a string entry point (the env module is not imported).

    No ``max_episode_steps``: the environment truncates at its scenario's duration, which a
    fixed cap here would override (``gymnasium.make(..., max_episode_steps=N)`` still adds one).
    """
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:
        return
    if GYM_ENV_ID not in registry:
        register(id=GYM_ENV_ID, entry_point="geofence_mujoco.envs:GeofenceEnv")


_register_gym_env()
