"""The closed loop shared by every backend: measure -> law -> wheels -> plant.

One control step (zero-order hold over ``1 / controller.rate_hz``):

1. read the true pose from the plant and turn it into a measured pose (noise, latency);
2. in the pre-alignment phase, turn in place towards the feasible heading that minimises
   |E|; afterwards evaluate the Möbius law omega(r, theta) on the measured pose;
3. map (v, omega) to wheel speeds (eq. ``khepera``) and saturate them;
4. hand the wheel speeds to the plant and advance it by one control period.

The plant is the only thing that differs between the kinematic and physics backends.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from geofence_mujoco.baseline import BaselineLaw
from geofence_mujoco.control import LawOutput, MobiusLaw
from geofence_mujoco.errors import GeometryError, InfeasibleStartError, SimulationError
from geofence_mujoco.feasibility import heading_window, wrap_angle
from geofence_mujoco.geometry import Circle, GeofenceGeometry
from geofence_mujoco.scenario import Scenario
from geofence_mujoco.sensing import PoseSensor, SensorModel
from geofence_mujoco.wheels import WheelCommand, saturate

PREALIGN_TOL_RAD = math.radians(1.0)
"""Pre-alignment ends when the measured heading is this close to the target [rad]."""
PREALIGN_GAIN_PER_S = 8.0
"""Proportional gain of the in-place turn: omega = gain * heading error [1/s]."""
PREALIGN_WHEEL_SHARE = 0.5
"""Share of the wheel-speed limit used while turning in place [-]."""
PREALIGN_TIMEOUT_S = 10.0
"""Longest allowed pre-alignment [s]."""

PHASE_PREALIGN = 0
PHASE_LAW = 1

LOG_COLUMNS = (
    "t",
    "phase",
    "x",
    "y",
    "heading_rad",
    "x_meas",
    "y_meas",
    "heading_meas_rad",
    "omega_cmd",
    "v_left_mps",
    "v_right_mps",
    "v_left_meas_mps",
    "v_right_meas_mps",
    "saturated",
    "clamped",
)
"""Columns filled during the loop; :mod:`geofence_mujoco.runlog` derives the rest."""


class TurnRateLaw(Protocol):
    """What the loop needs from a controller (:class:`MobiusLaw` or the baseline)."""

    def omega(self, x_m: float, y_m: float, heading_rad: float) -> LawOutput:
        """Turn rate for a measured pose."""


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


def make_law(scenario: Scenario) -> MobiusLaw:
    """The controller of a scenario: its geometry with the fence shrunk by the margin."""
    geo = scenario.geometry
    margin = scenario.controller.fence_margin
    orbit = Circle(geo.orbit.center, geo.orbit.radius)
    fence = Circle(geo.fence.center, geo.fence.radius - margin)
    try:
        geometry = GeofenceGeometry(orbit, fence, scenario.controller.root)
    except GeometryError as err:
        if margin == 0.0:
            raise
        raise GeometryError(
            "controller.fence_margin",
            margin,
            f"shrinks the fence to radius {fence.radius_m:g} m, which no longer fits around the "
            f"orbit ({err.allowed})",
        ) from None
    return MobiusLaw(
        geometry=geometry,
        speed_mps=scenario.robot.speed,
        kappa=scenario.controller.kappa,
        direction=geo.orbit.direction,
        barrier_floor=scenario.controller.barrier_floor,
    )


def make_controller(scenario: Scenario, law: MobiusLaw) -> TurnRateLaw:
    """The law that drives the robot: the Möbius ``law`` itself, or the barrier-free baseline.

    The Möbius law is built for every scenario (``law``): it defines delta_T and |E|, which
    are logged and judged for the baseline too.
    """
    if scenario.controller.law == "mobius":
        return law
    geo = scenario.geometry
    return BaselineLaw(
        orbit=Circle(geo.orbit.center, geo.orbit.radius),
        speed_mps=scenario.robot.speed,
        gain_per_m=scenario.controller.baseline_gain,
        direction=geo.orbit.direction,
    )


def make_sensor_model(scenario: Scenario) -> SensorModel:
    """The pose sensor of a scenario."""
    s = scenario.sensors
    return SensorModel(
        position_noise_std_m=s.position_noise_std,
        heading_noise_std_rad=math.radians(s.heading_noise_std_deg),
        latency_steps=s.latency_steps,
        seed=s.seed,
    )


def start_pose(scenario: Scenario) -> tuple[float, float, float]:
    """(x [m], y [m], heading [rad]) of the scenario's start."""
    start = scenario.robot.start
    return start.x, start.y, math.radians(start.heading_deg)


def check_start(scenario: Scenario, law: MobiusLaw) -> bool:
    """Whether the loop must pre-align; raises InfeasibleStartError if it cannot start.

    Returns:
        True if the start heading is infeasible and ``robot.prealign`` is on; always False
        for the baseline law, which has no feasible set.
    """
    if scenario.controller.law != "mobius":
        return False
    x, y, heading = start_pose(scenario)
    window = heading_window(law, x, y)
    if window.contains(heading):
        return False
    if not window.intervals_rad:
        raise InfeasibleStartError(
            f"robot.start ({x:g}, {y:g}) has no feasible heading: the smallest |E| there is "
            f"{window.min_error_abs:.4g} >= delta_T = {law.delta_T:.4g}; move the start "
            "towards the orbit"
        )
    if scenario.robot.prealign:
        return True
    intervals = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in window.intervals_deg())
    raise InfeasibleStartError(
        f"robot.start.heading_deg = {scenario.robot.start.heading_deg:g} is infeasible "
        f"(|E(0)| >= delta_T = {law.delta_T:.4g}); feasible headings at this position: "
        f"{intervals} deg (best {math.degrees(window.best_heading_rad):.2f}); pick one or set "
        "robot.prealign: true"
    )


@dataclass
class LoopResult:
    """Arrays of :data:`LOG_COLUMNS` (one row per control step) and loop facts."""

    columns: dict[str, np.ndarray]
    prealign_time_s: float
    wall_time_s: float


def run_loop(
    scenario: Scenario,
    law: MobiusLaw,
    plant: Plant,
    *,
    prealign: bool,
    on_step: Callable[[int, float], None] | None = None,
) -> LoopResult:
    """Run the closed loop for ``scenario.duration``.

    Args:
        scenario: validated scenario.
        law: the Möbius law (see :func:`make_law`), used for pre-alignment.
        plant: the backend, already at the start pose.
        prealign: turn in place to a feasible heading first (see :func:`check_start`).
        on_step: called once per step with (step index, simulated time [s]) after the
            step's row is logged and before the plant advances, so the plant still holds
            the logged state; used for progress and video recording.

    Raises:
        SimulationError: non-finite state, or pre-alignment that does not finish.
    """
    n = scenario.n_control_steps
    dt = scenario.control_period_s
    robot = scenario.robot
    sensor = PoseSensor(make_sensor_model(scenario), n)
    controller = make_controller(scenario, law)
    rows: list[tuple] = []
    phase = PHASE_PREALIGN if prealign else PHASE_LAW
    prealign_turn_max = 2.0 * PREALIGN_WHEEL_SHARE * robot.wheel_speed_limit / robot.wheel_separation
    prealign_steps = 0
    wall_start = time.perf_counter()
    k = 0

    def partial() -> LoopResult:
        table = np.array(rows[:k], dtype=float).reshape(-1, len(LOG_COLUMNS))
        return LoopResult(
            {name: table[:, i].copy() for i, name in enumerate(LOG_COLUMNS)},
            prealign_steps * dt,
            time.perf_counter() - wall_start,
        )

    for k in range(n):
        x, y, heading = plant.pose()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(heading)):
            raise SimulationError(f"non-finite robot pose at t = {k * dt:.3f} s", partial())
        heading = wrap_angle(heading)
        xm, ym, hm = sensor.measure(k, x, y, heading)
        clamped = False
        if phase == PHASE_PREALIGN:
            target = heading_window(law, xm, ym).best_heading_rad
            err = wrap_angle(target - hm)
            if abs(err) < PREALIGN_TOL_RAD:
                phase = PHASE_LAW
            else:
                prealign_steps += 1
                if prealign_steps * dt > PREALIGN_TIMEOUT_S:
                    raise SimulationError(
                        f"pre-alignment did not reach the feasible heading in {PREALIGN_TIMEOUT_S:g} s",
                        partial(),
                    )
                omega = max(-prealign_turn_max, min(prealign_turn_max, PREALIGN_GAIN_PER_S * err))
                command = saturate(0.0, omega, robot.wheel_separation, robot.wheel_speed_limit, "clip")
        if phase == PHASE_LAW:
            out = controller.omega(xm, ym, hm)
            omega, clamped = float(out.omega_radps), bool(out.clamped)
            command = saturate(
                robot.speed,
                omega,
                robot.wheel_separation,
                robot.wheel_speed_limit,
                robot.saturation,
            )
        plant.apply(command)
        wl, wr = plant.wheel_speeds()
        rows.append((
            k * dt, phase, x, y, heading, xm, ym, hm, omega,
            command.v_left_mps, command.v_right_mps, wl, wr,
            command.saturated, clamped,
        ))  # fmt: skip
        if on_step is not None:
            on_step(k, k * dt)
        try:
            plant.advance(dt)
        except SimulationError as err:
            k += 1
            raise SimulationError(str(err), partial()) from None
    k = n
    return partial()
