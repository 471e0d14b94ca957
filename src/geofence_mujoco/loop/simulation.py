"""The closed loop shared by every backend: measure -> law -> wheels -> plant.

One control step (zero-order hold over ``1 / controller.rate_hz``):

1. read the true pose from the plant and turn it into a measured pose (noise, latency);
2. in the pre-alignment phase, turn in place towards the feasible heading that minimises
   |E| (:mod:`geofence_mujoco.loop.prealign`); afterwards evaluate the law on the measured pose;
3. map (v, omega) to wheel speeds (eq. ``khepera``) and saturate them;
4. hand the wheel speeds to the plant and advance it by one control period.

The plant is the only thing that differs between the kinematic and physics backends.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from geofence_mujoco.config.fields import AUTO
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.baseline import BaselineLaw
from geofence_mujoco.core.control import LawOutput, MobiusLaw
from geofence_mujoco.core.feasibility import heading_window, wrap_angle
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.core.wheels import WheelCommand, body_twist, saturate
from geofence_mujoco.errors import ConfigError, InfeasibleStartError, SimulationError
from geofence_mujoco.loop.prealign import PrealignLaw, PrealignTimeoutError
from geofence_mujoco.loop.robust import (
    RAMP_ACCEL_SHARE,
    MarginTerms,
    RobustLaw,
    auto_kappa,
    hold_gain_limit,
    sampled_margin,
)
from geofence_mujoco.loop.sensing import PoseSensor, SensorModel
from geofence_mujoco.robots.plant_facts import PlantFacts, plant_facts

ROBUST_PARTS = (
    "gain_cap",
    "course_compensation",
    "speed_feedback",
    "speed_ramp",
    "latency_compensation",
    "sampled_margin",
)
"""The parts of the robust layer (module ``robust``), as named in the scenario and the summary."""

MIN_ROBUST_SHARE = 0.2
"""The robust barrier delta' must keep at least this share of delta_T [-]."""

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


class RobustSetup(NamedTuple):
    """What the robust layer of a scenario does, resolved to numbers (``summary.robust``)."""

    enabled: bool
    parts: dict[str, bool]
    """Each of :data:`ROBUST_PARTS`: on or off."""
    kappa: float
    kappa_auto: bool
    max_gain_per_s: float
    """The barrier gain cap in force [1/s] (inf when the cap is off)."""
    plant_gain_limit_per_s: float
    """The heading-loop gain the plant and the hold follow calmly [1/s]."""
    delta_T: float  # noqa: N815
    delta_robust: float
    """The barrier delta' = delta_T - margin.total the law and the feasible set use."""
    margin: MarginTerms | None

    def to_dict(self) -> dict:
        """Plain data for ``summary.json`` and ``check --json``."""
        return {
            "enabled": self.enabled,
            **self.parts,
            "kappa": self.kappa,
            "kappa_auto": self.kappa_auto,
            "max_gain_per_s": self.max_gain_per_s,
            "plant_gain_limit_per_s": self.plant_gain_limit_per_s,
            "delta_T": self.delta_T,
            "delta_robust": self.delta_robust,
            "margin": self.margin._asdict() if self.margin is not None else None,
        }


def scenario_plant_facts(scenario: Scenario) -> PlantFacts:
    """The plant facts of a scenario's backend and robot (:func:`plants.plant_facts`)."""
    robot = scenario.robot
    return plant_facts(scenario.backend, robot.dimensions.wheel_separation_m, preset=robot.preset)


def ramp_accel_mps2(facts: PlantFacts, parts: dict[str, bool]) -> float:
    """The speed ramp's acceleration [m/s^2]: half the drive's limit, inf without the ramp."""
    return RAMP_ACCEL_SHARE * facts.accel_max_mps2 if parts["speed_ramp"] else math.inf


def robust_parts(scenario: Scenario) -> dict[str, bool]:
    """Each of :data:`ROBUST_PARTS`: whether it runs in ``scenario`` (the layer on, the Möbius
    law, the part on).

    Course compensation runs only on a plant that slips (a non-zero identified slip time,
    :attr:`~geofence_mujoco.robots.plant_facts.PlantFacts.slip_time_s`). The ideal unicycle has none;
    there the estimator only fitted transients, and with the kinematic gain cap (40 1/s at
    100 Hz) its estimate made a start at 0.96 delta' chatter to |E| = 1.012 delta_T (0.92 with
    the estimator off; README "The robust layer").
    """
    spec = scenario.controller.robust
    enabled = spec.enabled and scenario.controller.law == "mobius"
    parts = {name: enabled and getattr(spec, name) for name in ROBUST_PARTS}
    if parts["course_compensation"]:
        parts["course_compensation"] = scenario_plant_facts(scenario).slip_time_s != 0.0
    return parts


def robust_setup(scenario: Scenario) -> RobustSetup:
    """Resolve ``controller.robust`` and ``controller.kappa`` of a scenario to numbers.

    Raises:
        ConfigError: the margin leaves no barrier (noise too large for this fence).
    """
    ctrl, robot = scenario.controller, scenario.robot
    spec = ctrl.robust
    law = _geometry_law(scenario, kappa=1.0)
    facts = scenario_plant_facts(scenario)
    hold_s = scenario.control_period_s
    plant_limit = min(facts.max_heading_gain_per_s, hold_gain_limit(hold_s, scenario.sensors.latency_steps))
    max_gain = plant_limit if spec.max_gain == AUTO else float(spec.max_gain)
    enabled = spec.enabled and ctrl.law == "mobius"
    parts = robust_parts(scenario)
    margin = None
    delta = law.delta_T
    if parts["sampled_margin"]:
        turn_max = (
            2.0
            * max(robot.dimensions.wheel_speed_limit_mps - robot.speed, 0.0)
            / robot.dimensions.wheel_separation_m
        )
        turn_accel = min(facts.turn_accel_max_radps2, plant_limit * turn_max)
        if not math.isfinite(turn_accel):
            turn_accel = plant_limit * 2.0 * robot.speed / scenario.geometry.orbit.radius
        margin = sampled_margin(
            law,
            position_noise_std_m=scenario.sensors.position_noise_std,
            heading_noise_std_rad=math.radians(scenario.sensors.heading_noise_std_deg),
            hold_s=hold_s,
            lag_s=facts.lag_s,
            turn_accel_max_radps2=turn_accel,
            latency_s=scenario.sensors.latency_steps * hold_s,
            latency_compensated=parts["latency_compensation"],
            turn_rate_max_radps=turn_max,
            max_gain_per_s=max_gain if parts["gain_cap"] else math.inf,
        )
        delta = law.delta_T - margin.total
        if delta <= MIN_ROBUST_SHARE * law.delta_T:
            raise ConfigError(
                "sensors",
                {"position_noise_std": scenario.sensors.position_noise_std,
                 "heading_noise_std_deg": scenario.sensors.heading_noise_std_deg},
                f"leave a barrier of {delta:.3g} < {MIN_ROBUST_SHARE:g} delta_T = "
                f"{MIN_ROBUST_SHARE * law.delta_T:.3g} after the sampled-data margin "
                f"({margin.total:.3g}); lower the noise or set controller.robust.sampled_margin: false",
            )  # fmt: skip
    kappa_auto = ctrl.kappa == AUTO
    # Without auto, the barrier gain at the orbit, kappa / delta^2, is the same with or without
    # the margin: the margin moves where the barrier blows up, not how stiff the loop is (or how
    # much noise it passes) near the orbit.
    kappa = auto_kappa(max_gain, delta) if kappa_auto else float(ctrl.kappa) * (delta / law.delta_T) ** 2
    return RobustSetup(
        enabled,
        parts,
        kappa,
        kappa_auto,
        max_gain if parts["gain_cap"] else math.inf,
        plant_limit,
        law.delta_T,
        delta,
        margin,
    )


def make_law(scenario: Scenario, setup: RobustSetup | None = None) -> MobiusLaw:
    """The Möbius law of a scenario: its geometry with the fence shrunk by ``fence_margin``,
    and, with the robust layer, the tightened barrier delta' and the gain cap."""
    setup = setup or robust_setup(scenario)
    return dataclasses.replace(
        _geometry_law(scenario, setup.kappa),
        barrier_radius=setup.delta_robust if setup.parts["sampled_margin"] else None,
        max_gain=setup.max_gain_per_s,
    )


def _geometry_law(scenario: Scenario, kappa: float) -> MobiusLaw:
    """The paper's law for the scenario's geometry, speed and direction."""
    geo = scenario.geometry
    geometry = scenario.law_geometry
    return MobiusLaw(
        geometry=geometry,
        speed_mps=scenario.robot.speed,
        kappa=kappa,
        direction=geo.orbit.direction,
        barrier_floor=scenario.controller.barrier_floor,
    )


def make_controller(scenario: Scenario, law: MobiusLaw, setup: RobustSetup | None = None) -> TurnRateLaw:
    """The law that drives the robot: the Möbius ``law`` itself, or the barrier-free baseline.

    The Möbius law is built for every scenario (``law``): it defines delta_T and |E|, which
    are logged and judged for the baseline too. With the robust layer on, the Möbius law runs
    behind :class:`~geofence_mujoco.loop.robust.RobustLaw` (course and latency compensation).
    """
    if scenario.controller.law == "mobius":
        setup = setup or robust_setup(scenario)
        if not setup.enabled:
            return law
        parts = setup.parts
        facts = scenario_plant_facts(scenario)
        return RobustLaw(
            law,
            scenario.control_period_s,
            scenario.sensors.latency_steps,
            course_compensation=parts["course_compensation"],
            latency_compensation=parts["latency_compensation"],
            speed_feedback=parts["speed_feedback"],
            ramp_accel_mps2=ramp_accel_mps2(facts, parts),
            prior_tau_slip_s=facts.slip_time_s,
        )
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
            f"{window.min_error_abs:.4g} >= {_delta_name(law)} = {law.barrier_delta:.4g}; move the "
            "start towards the orbit"
        )
    if scenario.robot.prealign:
        return True
    intervals = ", ".join(f"[{lo:.2f}, {hi:.2f}]" for lo, hi in window.intervals_deg())
    raise InfeasibleStartError(
        f"robot.start.heading_deg = {scenario.robot.start.heading_deg:g} is infeasible "
        f"(|E(0)| >= {_delta_name(law)} = {law.barrier_delta:.4g}); feasible headings at this position: "
        f"{intervals} deg (best {math.degrees(window.best_heading_rad):.2f}); pick one or set "
        "robot.prealign: true"
    )


def _delta_name(law: MobiusLaw) -> str:
    return "delta_T" if law.barrier_radius is None else "the robust barrier delta'"


@dataclass
class LoopResult:
    """Arrays of :data:`LOG_COLUMNS` (one row per control step) and loop facts."""

    columns: dict[str, np.ndarray]
    prealign_time_s: float
    wall_time_s: float
    course_tau_slip_s: float | None = None
    """The robust layer's final slip estimate (None without course compensation) [s]."""


class ClosedLoop:
    """The closed loop of a scenario, one control step at a time (used by :func:`run_loop`
    and by the interactive viewer, so both run exactly the same loop).

    Args:
        scenario: validated scenario.
        law: the Möbius law (see :func:`make_law`), used for pre-alignment.
        plant: the backend, already at the start pose.
        prealign: turn in place to a feasible heading first (see :func:`check_start`).
        on_step: called once per step with (step index, simulated time [s]) after the
            step's row is logged and before the plant advances, so the plant still holds
            the logged state; used for progress and video recording.
        setup: the scenario's :func:`robust_setup`, if the caller has it already.

    Attributes:
        controller: the law that drives the robot (:func:`make_controller`).
        n_steps: control steps of ``scenario.duration``.
        dt_s: control period [s].
    """

    def __init__(
        self,
        scenario: Scenario,
        law: MobiusLaw,
        plant: Plant,
        *,
        prealign: bool,
        on_step: Callable[[int, float], None] | None = None,
        setup: RobustSetup | None = None,
    ) -> None:
        self.n_steps = scenario.n_control_steps
        self.dt_s = scenario.control_period_s
        self.controller = make_controller(scenario, law, setup)
        robot = scenario.robot
        self._speed_mps = robot.speed
        self._saturation = robot.saturation
        dims = self._dims = robot.dimensions
        self._plant = plant
        self._on_step = on_step
        self._sensor = PoseSensor(make_sensor_model(scenario), self.n_steps)
        self._recorder = LoopRecorder()
        self._prealign = (
            PrealignLaw(
                law,
                dims.wheel_separation_m,
                dims.wheel_speed_limit_mps,
                self.dt_s,
                heading_window(law, *start_pose(scenario)[:2]).best_heading_rad,
            )
            if prealign
            else None
        )
        self._aligning = prealign
        self._robust = self.controller if isinstance(self.controller, RobustLaw) else None
        self._wall_start = time.perf_counter()

    @property
    def step_index(self) -> int:
        """Control steps taken so far (the index of the next one)."""
        return len(self._recorder)

    @property
    def done(self) -> bool:
        """Whether ``scenario.duration`` has been simulated."""
        return self.step_index >= self.n_steps

    def result(self) -> LoopResult:
        """The rows logged so far as a :class:`LoopResult`."""
        robust = self._robust
        return LoopResult(
            self._recorder.columns(),
            self._prealign.time_s if self._prealign is not None else 0.0,
            time.perf_counter() - self._wall_start,
            robust.course.tau_slip_s if robust is not None and robust.course_compensation else None,
        )

    def step(self) -> LoopRow:
        """Measure, command, log and advance the plant by one control period.

        Raises:
            SimulationError: non-finite state, pre-alignment that does not finish, or a
                plant that diverges; ``partial`` holds every row logged so far.
        """
        k, dt, plant = self.step_index, self.dt_s, self._plant
        x, y, heading = plant.pose()
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(heading)):
            raise SimulationError(f"non-finite robot pose at t = {k * dt:.3f} s", self.result())
        heading = wrap_angle(heading)
        xm, ym, hm = self._sensor.measure(k, x, y, heading)
        turn = None
        if self._aligning:
            try:
                turn = self._prealign.command(xm, ym, hm)
            except PrealignTimeoutError as err:
                raise SimulationError(str(err), self.result()) from None
            self._aligning = turn is not None
        if turn is not None:
            (command, omega), clamped, phase = turn, False, PHASE_PREALIGN
        else:
            command, omega, clamped = self._law_command(xm, ym, hm)
            phase = PHASE_LAW
        plant.apply(command)
        wl, wr = plant.wheel_speeds()
        row = LoopRow(
            k * dt, phase, x, y, heading, xm, ym, hm, omega,
            command.v_left_mps, command.v_right_mps, wl, wr,
            command.saturated, clamped,
        )  # fmt: skip
        self._recorder.append(row)
        if self._on_step is not None:
            self._on_step(k, k * dt)
        try:
            plant.advance(dt)
        except SimulationError as err:
            raise SimulationError(str(err), self.result()) from None
        return row

    def _law_command(self, xm: float, ym: float, hm: float) -> tuple[WheelCommand, float, bool]:
        """The controller's saturated wheel command, its turn rate and whether it clamped."""
        robust, dims = self._robust, self._dims
        if robust is not None:
            robust.wheel_speeds(0.5 * sum(self._plant.wheel_speeds()))
        out = self.controller.omega(xm, ym, hm)
        omega = float(out.omega_radps)
        command = saturate(
            robust.speed_command() if robust is not None else self._speed_mps,
            omega,
            dims.wheel_separation_m,
            dims.wheel_speed_limit_mps,
            self._saturation,
        )
        if robust is not None:
            robust.applied(*body_twist(command.v_left_mps, command.v_right_mps, dims.wheel_separation_m))
        return command, omega, bool(out.clamped)


def run_loop(
    scenario: Scenario,
    law: MobiusLaw,
    plant: Plant,
    *,
    prealign: bool,
    on_step: Callable[[int, float], None] | None = None,
    setup: RobustSetup | None = None,
) -> LoopResult:
    """Run the closed loop (:class:`ClosedLoop`) for ``scenario.duration``.

    Args:
        scenario: validated scenario.
        law: the Möbius law (see :func:`make_law`), used for pre-alignment.
        plant: the backend, already at the start pose.
        prealign: turn in place to a feasible heading first (see :func:`check_start`).
        on_step, setup: see :class:`ClosedLoop`.

    Raises:
        SimulationError: non-finite state, or pre-alignment that does not finish.
    """
    loop = ClosedLoop(scenario, law, plant, prealign=prealign, on_step=on_step, setup=setup)
    while not loop.done:
        loop.step()
    return loop.result()
