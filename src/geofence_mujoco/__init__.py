"""Möbius-transformation geofence control (Singh & Jain) on a simulated Khepera IV.

The maths (:mod:`geometry`, :mod:`control`, :mod:`feasibility`, :mod:`bounds`,
:mod:`wheels`, :mod:`sensing`, :mod:`kinematic`, :mod:`robust`) imports numpy only; MuJoCo,
dm_control, rendering and the CLI sit on top of it.

The public API (docs/python-api.md)::

    import geofence_mujoco as gm
    result = gm.run(gm.load_scenario("scenarios/khepera_experiment.yaml"))
"""

import os as _os

__version__ = "0.3.0"

_os.environ.setdefault("MUJOCO_GL", "egl")  # headless rendering unless the user chose otherwise

from geofence_mujoco.api import check, load_scenario, run
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import (
    ConfigError,
    GeofenceError,
    InfeasibleStartError,
    ModelError,
    RenderError,
    SimulationError,
)
from geofence_mujoco.registration import GYM_ENV_ID, register_gym_env
from geofence_mujoco.runs.results import CheckResult, RunResult, RunSummary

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

register_gym_env()
