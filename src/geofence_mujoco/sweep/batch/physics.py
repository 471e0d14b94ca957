"""The physics backend as the batch kernel's plant: MuJoCo for every run of a chunk at once.

:class:`PhysicsArcs` hands the kernel's commands to
:class:`~geofence_mujoco.physics.batch_plant.BatchPhysicsPlant` and reads back what
``ClosedLoop`` reads from ``PhysicsPlant``: the pose site's pose, its heading wrapped with
``feasibility.wrap_angle`` (the scalar loop's arithmetic), and the wheel encoders. Runs the
plant stopped (a MuJoCo warning, a tipped robot, a lifted wheel) are failed runs, which the
engine leaves to the scalar loop.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.physics.batch_plant import BATCH_THREADS, BatchPhysicsPlant
from geofence_mujoco.sweep.batch.kernel import Command, LoopState


class PhysicsArcs:
    """The :class:`~geofence_mujoco.sweep.batch.kernel.ChunkPlant` of physics runs (one model).

    Args:
        scenarios: the chunk's runs, in the kernel's order.
        nthread: the batch's C threads (``batch_plant.ALL_CPUS``: all CPUs; None: one, as in a
            worker process).
    """

    def __init__(self, scenarios: Sequence[Scenario], nthread: int | None = None) -> None:
        self.plant = BatchPhysicsPlant(scenarios, BATCH_THREADS if nthread is None else nthread)

    def start(self, state: LoopState) -> None:
        """The pose site's start poses (the robot as ``PhysicsPlant`` places it)."""
        _set_pose(state, self.plant.start_pose())

    def encoder_speed_mps(self, state: LoopState) -> np.ndarray:
        """Mean of the wheel encoders' speeds [m/s]."""
        left, right = self.plant.wheel_speeds()
        return 0.5 * (left + right)

    def advance(self, state: LoopState, cmd: Command, dt_s: float) -> None:
        """Hold the wheel command for one period (MuJoCo integrates it at its own timestep)."""
        del dt_s
        self.plant.apply(cmd.v_left_mps, cmd.v_right_mps)
        state.failed |= self.plant.advance()
        _set_pose(state, self.plant.pose())


def _set_pose(state: LoopState, pose: tuple[np.ndarray, np.ndarray, np.ndarray]) -> None:
    """The true poses as ``ClosedLoop`` takes them: the heading wrapped, with its sine and cosine."""
    x_m, y_m, heading_rad = pose
    heading_rad = wrap_angle(heading_rad)
    state.x_m, state.y_m, state.heading_rad = x_m, y_m, heading_rad
    state.sin_heading, state.cos_heading = np.sin(heading_rad), np.cos(heading_rad)
