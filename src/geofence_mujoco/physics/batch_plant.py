"""Many runs of one compiled arena stepped at once on ``mujoco.batch``: the physics backend in arrays.

:class:`BatchPhysicsPlant` is :class:`~geofence_mujoco.physics.backend.PhysicsPlant` for N runs
that share a model (robot, wall, timestep; :func:`~.backend.model_spec`) and differ in start
pose and start speed. Each run starts from the state ``PhysicsPlant`` is built in
(:func:`~.backend.set_start_state`: the robot placed, rolling with ``physics.start_at_speed``),
made on one reused ``MjData`` and copied into its row of the batch, so its start is the scalar
plant's bit for bit. Every control period the batch steps the
physics ``substeps`` times on C threads and computes the kinematics at the new state (what
``PhysicsPlant.advance`` gets from ``mj_kinematics``); ``mujoco.batch`` gives the results of a
loop over one ``MjData`` per run bit for bit, so each run follows the scalar plant's path
exactly for the same commands.

Health is judged per run, as ``PhysicsPlant`` judges it after each control step (a MuJoCo
warning, the chassis tipped past :data:`~.backend.MAX_TILT_DEG`, a wheel lifted past
:data:`~.backend.WHEEL_LIFT_SHARE` of its radius, or an error MuJoCo raised for that run): a run
that fails is no longer stepped, and the others go on. Its caller redoes it with the scalar
plant, which gives the message and the partial log.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.physics.arena import arena_names
from geofence_mujoco.physics.backend import (
    MAX_TILT_DEG,
    WHEEL_LIFT_SHARE,
    PhysicsPlant,
    arena_indices,
    compiled_model,
    model_spec,
    set_start_state,
    site_pose,
    substeps,
)

BATCH_THREADS = 1
"""C threads of a batch in a worker process [-]: a pool runs one batch per worker, one per core."""

ALL_CPUS = 0
"""C threads of a batch that runs in this process alone (``map``, a one-worker batch sweep):
``mujoco.batch`` takes 0 as all CPUs. The threads step separate simulations, so the results do
not depend on their number (``test_the_batch_threads_do_not_change_a_run``)."""

KINEMATICS_STAGE = mujoco.mjtStage.mjSTAGE_POS
"""The forward stages computed after each control period: positions (site poses, body frames)."""

STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
"""The part of an ``MjData`` a batch row holds: everything a step integrates from."""


class BatchPhysicsPlant:
    """N runs of one arena on a ``mujoco.batch.Batch`` (see the module docstring).

    Args:
        scenarios: the runs, all with one :func:`~.backend.model_spec`, timestep, control
            period and ``physics.start_at_speed``.
        nthread: the batch's C threads (0: all CPUs).

    Raises:
        ValueError: the scenarios do not share a model, a period or the start at speed.
    """

    def __init__(self, scenarios: Sequence[Scenario], nthread: int = BATCH_THREADS) -> None:
        first = scenarios[0]
        key = _shared(first)
        if any(_shared(s) != key for s in scenarios[1:]):
            raise ValueError("a physics batch needs runs of one model, period and start at speed")
        self.model = compiled_model(first)
        self.n_runs = len(scenarios)
        self.batch = mujoco.batch.Batch(self.model, self.n_runs, nthread)
        self._row = np.empty(mujoco.mj_stateSize(self.model, STATE_SPEC))
        names = arena_names(first.robot.preset)
        self._ix = arena_indices(self.model, names)
        self._start = np.empty((3, self.n_runs))
        scratch = mujoco.MjData(self.model)
        site = self._ix.pose_site
        for i, scenario in enumerate(scenarios):
            set_start_state(self.model, scratch, names, self._ix, scenario)
            self._copy_state(i, scratch)
            self._start[:, i] = site_pose(scratch.site_xpos[site], scratch.site_xmat[site])
        dims = first.robot.dimensions
        self._radius_m = dims.wheel_radius_m
        self._separation_m = dims.wheel_separation_m
        self._lift_limit_m = WHEEL_LIFT_SHARE * self._radius_m
        self._substeps = substeps(first)
        self._start_at_speed = first.physics.start_at_speed
        self._turn_pending = np.full(self.n_runs, self._start_at_speed)
        """Runs whose next command is their first (taken as the turn they were making)."""
        b = self.batch
        self._qvel, self._ctrl = b.bind("qvel"), b.bind("ctrl")
        self._site_xpos, self._site_xmat = b.bind("site_xpos"), b.bind("site_xmat")
        self._xpos, self._xmat = b.bind("xpos"), b.bind("xmat")
        self.failed = np.zeros(self.n_runs, dtype=bool)
        """Runs the plant stopped: warned, tipped, lifted a wheel or raised in MuJoCo."""
        self.warned = np.zeros(self.n_runs, dtype=bool)
        """Runs MuJoCo warned about (a diverged or non-finite state, which it reset)."""

    def start_pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per run: (x, y, heading) of the pose site at the start [m, m, rad]."""
        x, y, h = self._start
        return x.copy(), y.copy(), h.copy()

    def pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per run: (x, y, heading) of the pose site after the last step (``PhysicsPlant.pose``)."""
        site = self._ix.pose_site
        pos, rot = self._site_xpos[:, site], self._site_xmat[:, site]
        return pos[:, 0].copy(), pos[:, 1].copy(), np.arctan2(rot[:, 3], rot[:, 0])

    def wheel_speeds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per run: wheel surface speeds omega_wheel * radius [m/s] (``PhysicsPlant.wheel_speeds``)."""
        ix, qvel = self._ix, self._qvel
        return qvel[:, ix.left_wheel_dof] * self._radius_m, qvel[:, ix.right_wheel_dof] * self._radius_m

    def apply(self, v_left_mps: np.ndarray, v_right_mps: np.ndarray, runs: np.ndarray | None = None) -> None:
        """Set the velocity actuators' targets [rad/s] (``PhysicsPlant.apply``, the turn at
        the first command included) of ``runs`` (a boolean mask; None: all runs).

        The wheel speeds are per run (arrays of ``n_runs``, or numbers for all); the runs
        outside ``runs`` keep their targets and their pending first command.
        """
        ix, ctrl = self._ix, self._ctrl
        shape = (self.n_runs,)
        v_left_mps = np.broadcast_to(np.asarray(v_left_mps, dtype=float), shape)
        v_right_mps = np.broadcast_to(np.asarray(v_right_mps, dtype=float), shape)
        runs = np.ones(shape, dtype=bool) if runs is None else np.asarray(runs, dtype=bool)
        ctrl[runs, ix.left_actuator] = v_left_mps[runs] / self._radius_m
        ctrl[runs, ix.right_actuator] = v_right_mps[runs] / self._radius_m
        turn = runs & self._turn_pending
        if turn.any():
            self._turn_pending &= ~runs
            qvel = self._qvel
            qvel[turn, ix.root_dof + 5] = (v_right_mps[turn] - v_left_mps[turn]) / self._separation_m
            qvel[turn, ix.left_wheel_dof] = ctrl[turn, ix.left_actuator]
            qvel[turn, ix.right_wheel_dof] = ctrl[turn, ix.right_actuator]

    def advance(self, runs: np.ndarray | None = None) -> np.ndarray:
        """Step the healthy ``runs`` (a boolean mask; None: all runs) by one control period;
        return the runs that failed in it."""
        before = self.failed.copy()
        alive = ~self.failed if runs is None else ~self.failed & np.asarray(runs, dtype=bool)
        if alive.any():
            try:
                self.batch.step(alive, nstep=self._substeps, stage=KINEMATICS_STAGE)
            except mujoco.batch.SimulationError as err:
                self.failed[err.ids] = True
        self._check_health(alive)
        return self.failed & ~before

    def restart_run(self, run: int, plant: PhysicsPlant) -> None:
        """Start run ``run`` again from ``plant``'s state (a fresh scalar plant of a scenario
        this batch accepts, at its new start), leaving the other runs as they are.

        The row gets the scalar plant's integration state, as at construction, so the run
        follows that plant's path bit for bit; its failure flags are cleared and its first
        command is again taken as the turn it was making (``physics.start_at_speed``).

        Raises:
            ValueError: ``plant`` is not of this batch's model.
        """
        if plant.model is not self.model:
            raise ValueError("a run restarts from a plant of the batch's compiled model")
        self._copy_state(run, plant.data)
        self._start[:, run] = plant.pose()
        self.failed[run] = self.warned[run] = False
        self._turn_pending[run] = self._start_at_speed

    def run_pose(self, run: int) -> tuple[float, float, float]:
        """(x, y, heading) of one run's pose site, as ``PhysicsPlant.pose`` computes it [m, m, rad].

        Valid after the run's first step (before it, the row's outputs are not computed)."""
        site = self._ix.pose_site
        return site_pose(self._site_xpos[run, site], self._site_xmat[run, site])

    def run_wheel_speeds(self, run: int) -> tuple[float, float]:
        """One run's wheel surface speeds [m/s], as ``PhysicsPlant.wheel_speeds`` computes them."""
        ix, row, radius = self._ix, self._qvel[run], self._radius_m
        return float(row[ix.left_wheel_dof]) * radius, float(row[ix.right_wheel_dof]) * radius

    def _copy_state(self, run: int, data: mujoco.MjData) -> None:
        """Put the integration state of ``data`` into row ``run`` of the batch."""
        mujoco.mj_getState(self.model, data, self._row, STATE_SPEC)
        self.batch.state[run] = self._row

    def _check_health(self, alive: np.ndarray) -> None:
        """Mark the stepped runs that MuJoCo warned about, that tipped over or lifted a wheel."""
        ix = self._ix
        warned = alive & self.batch.warning[:, :, 1].any(axis=1)
        self.warned |= warned
        up_z = np.clip(self._xmat[:, ix.chassis_body, 8], -1.0, 1.0)
        tipped = np.degrees(np.arccos(up_z)) > MAX_TILT_DEG
        lift = np.maximum(self._xpos[:, ix.left_wheel_body, 2], self._xpos[:, ix.right_wheel_body, 2])
        lifted = lift - self._radius_m > self._lift_limit_m
        self.failed |= alive & (warned | tipped | lifted | ~np.isfinite(up_z))


def _shared(scenario: Scenario) -> tuple:
    """What runs of one batch must share."""
    physics = scenario.physics
    return model_spec(scenario), substeps(scenario), scenario.control_period_s, physics.start_at_speed
