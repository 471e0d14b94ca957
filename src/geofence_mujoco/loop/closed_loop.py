"""The closed loop shared by every backend: measure -> controller -> wheels -> plant.

One control step (zero-order hold over the control period):

1. read the true pose from the plant and turn it into a measured pose (the sensor: noise,
   latency);
2. in the pre-alignment phase, turn in place towards the feasible heading that minimises
   |E| (:mod:`geofence_mujoco.loop.prealign`); afterwards ask the controller
   (:mod:`geofence_mujoco.loop.controller`) for its saturated wheel command;
3. hand the wheel command to the plant, log the step and advance the plant by one period.

The loop takes its parts ready-made; :mod:`geofence_mujoco.loop.assembly` builds them from a
scenario. The plant is the only part that differs between the kinematic and physics backends.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.core.wheels import WheelCommand
from geofence_mujoco.errors import SimulationError
from geofence_mujoco.loop.controller import Command, Controller
from geofence_mujoco.loop.prealign import PrealignLaw, PrealignTimeoutError
from geofence_mujoco.loop.sensing import PoseSensor

PHASE_PREALIGN = 0
PHASE_LAW = 1


class LoopRow(NamedTuple):
    """One control step as the loop logs it (columns described in :data:`LOOP_COLUMN_DOCS`);
    :mod:`geofence_mujoco.runs.runlog` derives the rest."""

    t: float
    phase: int
    x: float
    y: float
    heading_rad: float
    x_meas: float
    y_meas: float
    heading_meas_rad: float
    omega_cmd: float
    v_left_mps: float
    v_right_mps: float
    v_left_meas_mps: float
    v_right_meas_mps: float
    saturated: bool
    clamped: bool


LOOP_COLUMN_DOCS: dict[str, str] = {
    "t": "time at the start of the step [s]",
    "phase": "0: pre-alignment, 1: the law",
    "x": "true x of the robot centre [m]",
    "y": "true y [m]",
    "heading_rad": "true heading, wrapped to (-pi, pi] [rad]",
    "x_meas": "measured x (noise, latency) [m]",
    "y_meas": "measured y [m]",
    "heading_meas_rad": "measured heading [rad]",
    "omega_cmd": "turn rate asked by the law (or the pre-alignment) [rad/s]",
    "v_left_mps": "left wheel command after saturation [m/s]",
    "v_right_mps": "right wheel command after saturation [m/s]",
    "v_left_meas_mps": "left wheel speed the plant realised [m/s]",
    "v_right_meas_mps": "right wheel speed the plant realised [m/s]",
    "saturated": "the command was cut to the wheel-speed limit",
    "clamped": "|E| >= delta at the measured pose (barrier floor in use)",
}
"""What each :class:`LoopRow` column holds (the README's ``log.csv`` table)."""

LOG_COLUMNS = LoopRow._fields
"""Columns filled during the loop, in order."""


class LoopRecorder:
    """Collects :class:`LoopRow` s and turns them into one array per column."""

    def __init__(self) -> None:
        self._rows: list[LoopRow] = []

    def __len__(self) -> int:
        return len(self._rows)

    def append(self, row: LoopRow) -> None:
        """Log one control step."""
        self._rows.append(row)

    def columns(self) -> dict[str, np.ndarray]:
        """Each column of :data:`LOG_COLUMNS` as a float array (one entry per step)."""
        table = np.array(self._rows, dtype=float).reshape(-1, len(LOG_COLUMNS))
        return {name: table[:, i].copy() for i, name in enumerate(LOG_COLUMNS)}


class Plant(Protocol):
    """What the loop needs from a backend."""

    def pose(self) -> tuple[float, float, float]:
        """True (x [m], y [m], heading [rad]) of the robot centre."""

    def wheel_speeds(self) -> tuple[float, float]:
        """Realised (left, right) wheel surface speeds [m/s]."""

    def apply(self, command: WheelCommand) -> None:
        """Set the wheel-speed targets held until the next call."""

    def advance(self, duration_s: float) -> None:
        """Integrate the plant forward; raise SimulationError if it diverges."""


@dataclass
class LoopResult:
    """Arrays of :data:`LOG_COLUMNS` (one row per control step) and loop facts."""

    columns: dict[str, np.ndarray]
    prealign_time_s: float
    wall_time_s: float
    course_tau_slip_s: float | None = None
    """The robust layer's final slip estimate (None without course compensation) [s]."""


class ClosedLoop:
    """The closed loop on ready-made parts, one control step at a time (``run``, the viewer and
    the tests all drive it, so they run exactly the same loop).

    Args:
        plant: the backend, already at the start pose.
        sensor: the pose sensor, with noise drawn for at least ``n_steps`` steps.
        controller: what drives the robot once any pre-alignment is over.
        n_steps: control steps to run (:attr:`done` after them).
        dt_s: control period [s].
        recorder: where the rows go (a fresh :class:`LoopRecorder` by default).
        prealign: the in-place turn to run first, or None to start with the controller.
        on_step: called once per step with (step index, simulated time [s]) after the
            step's row is logged and before the plant advances, so the plant still holds
            the logged state; used for progress, video recording and the viewer's pushes.
    """

    def __init__(
        self,
        plant: Plant,
        sensor: PoseSensor,
        controller: Controller,
        *,
        n_steps: int,
        dt_s: float,
        recorder: LoopRecorder | None = None,
        prealign: PrealignLaw | None = None,
        on_step: Callable[[int, float], None] | None = None,
    ) -> None:
        self.plant = plant
        self.sensor = sensor
        self.controller = controller
        self.n_steps = n_steps
        self.dt_s = dt_s
        self._recorder = LoopRecorder() if recorder is None else recorder
        self._prealign = prealign
        self._aligning = prealign is not None
        self._on_step = on_step
        self._wall_start = time.perf_counter()

    @property
    def step_index(self) -> int:
        """Control steps taken so far (the index of the next one)."""
        return len(self._recorder)

    @property
    def done(self) -> bool:
        """Whether all ``n_steps`` have been taken."""
        return self.step_index >= self.n_steps

    def result(self) -> LoopResult:
        """The rows logged so far as a :class:`LoopResult`."""
        return LoopResult(
            self._recorder.columns(),
            self._prealign.time_s if self._prealign is not None else 0.0,
            time.perf_counter() - self._wall_start,
            self.controller.course_tau_slip_s,
        )

    def run(self) -> LoopResult:
        """Step until :attr:`done`; the :meth:`result`.

        Raises:
            SimulationError: as :meth:`step`.
        """
        while not self.done:
            self.step()
        return self.result()

    def step(self) -> LoopRow:
        """Measure, command, log and advance the plant by one control period.

        Raises:
            SimulationError: non-finite state, pre-alignment that does not finish, or a
                plant that diverges; ``partial`` holds every row logged so far.
        """
        k, dt, plant = self.step_index, self.dt_s, self.plant
        x, y, heading = plant.pose()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(heading)):
            raise SimulationError(f"non-finite robot pose at t = {k * dt:.3f} s", self.result())
        heading = wrap_angle(heading)
        xm, ym, hm = self.sensor.measure(k, x, y, heading)
        phase, command = self._command((xm, ym, hm))
        plant.apply(command.wheels)
        wl, wr = plant.wheel_speeds()
        wheels = command.wheels
        row = LoopRow(
            k * dt, phase, x, y, heading, xm, ym, hm, command.omega_radps,
            wheels.v_left_mps, wheels.v_right_mps, wl, wr,
            wheels.saturated, command.clamped,
        )  # fmt: skip
        self._recorder.append(row)
        if self._on_step is not None:
            self._on_step(k, k * dt)
        try:
            plant.advance(dt)
        except SimulationError as err:
            raise SimulationError(str(err), self.result()) from None
        return row

    def _command(self, measured_pose: tuple[float, float, float]) -> tuple[int, Command]:
        """(phase, command) for this step: the in-place turn while it lasts, then the controller."""
        if self._aligning:
            try:
                turn = self._prealign.command(*measured_pose)
            except PrealignTimeoutError as err:
                raise SimulationError(str(err), self.result()) from None
            self._aligning = turn is not None
            if turn is not None:
                return PHASE_PREALIGN, turn
        command = self.controller.command(measured_pose, self.plant.wheel_speeds())
        self.controller.sent(command.wheels)
        return PHASE_LAW, command
