"""The MuJoCo backend: the arena of a scenario, with its robot, as a :class:`closed_loop.Plant`.

The robot is generated from the scenario's dimensions (``scenario.robot.dimensions``: the
preset with the explicit ``robot.*`` values put in), so the wheel radius that converts wheel
speeds to the velocity actuators' angular speeds (v / wheel radius) is the model's. MuJoCo
integrates the contact dynamics at ``physics.timestep`` for ``1 / controller.rate_hz`` per
control step. The true pose is read from the ``pose``
site (the motion-capture marker) after refreshing kinematics, so it is the pose at the end
of the step, not one physics step old.

After every control step the plant checks that the run can still be trusted, and ends it with
a :class:`~geofence_mujoco.errors.SimulationError` naming the time of that step (from its own
step counter: MuJoCo's ``data.time`` restarts when it resets a diverged state) when MuJoCo
warned (a diverged or non-finite state, which MuJoCo resets), the chassis tipped over
(:data:`MAX_TILT_DEG`) or a wheel left the floor (:data:`WHEEL_LIFT_SHARE`). The step's
state is never logged, so the run's log and summary hold only the steps before it.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import mujoco
import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.wheels import WheelCommand
from geofence_mujoco.errors import SimulationError
from geofence_mujoco.loop.assembly import start_pose
from geofence_mujoco.physics.arena import ArenaNames, ArenaSpec, arena_names, compile_physics

MODEL_CACHE_SIZE = 8
"""Compiled arenas kept per process (one per distinct geometry) [-]."""

MAX_TILT_DEG = 30.0
"""Largest lean of the chassis from upright [deg] before the run counts it as tipped over.

Half the static tip-over angle of the Khepera IV model (58 deg over a caster, 60 deg over a
wheel, :func:`~geofence_mujoco.robots.layout.tip_angles_rad`) and under the TurtleBot3
Burger's 37 deg: a robot leaning this far rests on one wheel or a caster edge, no longer on
both wheels. An upright robot leans far less: 0.04 deg at most in ``khepera_saturation_stress``
(Khepera, e-puck, TurtleBot3, with the wall), 0.5 deg for the least stable dimensions
validation accepts; a 1 mm body turned over to 135 deg within 5 s."""

WHEEL_LIFT_SHARE = 0.5
"""Highest a wheel's lowest point may rise above the floor, as a share of the wheel radius [-]
(10.5 mm for the Khepera IV), checked at each control step's end.

Higher than that the robot is bouncing or flying, no longer driving. Measured: in
``khepera_saturation_stress`` (also with the least stable accepted dimensions, 0.02 m body and
0.03 m wheel separation) no wheel ever rose above the floor; the viewer's 15 N push (2.8 g
sideways on the Khepera) hops it 5.7 mm and it recovers; a 1 cm body rocked its wheels 8 mm
up before validation refused it. A contact flag is no test: under the push a wheel loses
contact for 50 ms while the robot stays upright."""

WARNING_NAMES = {
    int(value): name for name, value in mujoco.mjtWarning.__members__.items() if name != "mjNWARNING"
}


def arena_spec(scenario: Scenario, start: tuple[float, float, float] | None = None) -> ArenaSpec:
    """The arena of a scenario: its fence, orbit, start pose (or ``start``: x [m], y [m],
    heading [rad]), robot and video size."""
    geo, robot = scenario.geometry, scenario.robot
    x, y, heading = start_pose(scenario) if start is None else start
    return ArenaSpec(
        fence_center_xy_m=geo.fence.center,
        fence_radius_m=geo.fence.radius,
        orbit_center_xy_m=geo.orbit.center,
        orbit_radius_m=geo.orbit.radius,
        start_x_m=x,
        start_y_m=y,
        start_heading_rad=heading,
        robot=robot.dimensions,
        preset=robot.preset,
        timestep_s=scenario.physics.timestep,
        offscreen_width_px=scenario.video.width,
        offscreen_height_px=scenario.video.height,
        wall=scenario.physics.wall,
    )


def model_spec(scenario: Scenario) -> ArenaSpec:
    """The arena a scenario's model is compiled from: :func:`arena_spec` with the start at the
    origin (runs place the robot themselves), so runs that differ in start share one model."""
    return arena_spec(scenario, start=(0.0, 0.0, 0.0))


def substeps(scenario: Scenario) -> int:
    """Physics steps per control period [-]."""
    return round(scenario.control_period_s / scenario.physics.timestep)


@dataclasses.dataclass(frozen=True)
class ArenaIndices:
    """Where a plant reads and writes the robot in the compiled arena's arrays."""

    chassis_body: int
    left_wheel_body: int
    right_wheel_body: int
    left_actuator: int
    right_actuator: int
    pose_site: int
    left_wheel_dof: int
    right_wheel_dof: int
    root_dof: int
    """First velocity of the free root joint (x, y, z, then the angular rates)."""


def arena_indices(model: mujoco.MjModel, names: ArenaNames) -> ArenaIndices:
    """The :class:`ArenaIndices` of a compiled arena with element names ``names``."""
    return ArenaIndices(
        chassis_body=model.body(names.robot_body).id,
        left_wheel_body=int(model.geom(names.left_wheel_geom).bodyid[0]),
        right_wheel_body=int(model.geom(names.right_wheel_geom).bodyid[0]),
        left_actuator=model.actuator(names.left_actuator).id,
        right_actuator=model.actuator(names.right_actuator).id,
        pose_site=model.site(names.pose_site).id,
        left_wheel_dof=int(model.joint(names.left_wheel_joint).dofadr[0]),
        right_wheel_dof=int(model.joint(names.right_wheel_joint).dofadr[0]),
        root_dof=int(model.joint(names.root_joint).dofadr[0]),
    )


@functools.lru_cache(maxsize=MODEL_CACHE_SIZE)
def _compiled_arena(spec: ArenaSpec) -> mujoco.MjModel:
    """The compiled arena of ``spec`` (whose start pose is the origin), shared by runs."""
    return compile_physics(spec).model.ptr


def compiled_model(scenario: Scenario) -> mujoco.MjModel:
    """The compiled arena runs of ``scenario`` share (:func:`model_spec`; cached per process)."""
    return _compiled_arena(model_spec(scenario))


def _place(
    model: mujoco.MjModel, data: mujoco.MjData, root_joint: str, x_m: float, y_m: float, heading_rad: float
) -> None:
    """Put the robot's free joint ``root_joint`` at (x, y, heading), at its resting height."""
    adr = int(model.joint(root_joint).qposadr[0])
    data.qpos[adr : adr + 2] = x_m, y_m
    data.qpos[adr + 3 : adr + 7] = math.cos(heading_rad / 2.0), 0.0, 0.0, math.sin(heading_rad / 2.0)


def site_pose(xpos: np.ndarray, xmat: np.ndarray) -> tuple[float, float, float]:
    """(x, y, heading) of a site from its computed position and flattened rotation matrix
    (one ``MjData``'s ``site_xpos[site]`` and ``site_xmat[site]``, or a batch row's) [m, m, rad]."""
    return float(xpos[0]), float(xpos[1]), math.atan2(xmat[3], xmat[0])


def set_start_state(
    model: mujoco.MjModel, data: mujoco.MjData, names: ArenaNames, ix: ArenaIndices, scenario: Scenario
) -> None:
    """Put ``data`` in the state a run of ``scenario`` starts from: reset, the robot placed at
    its start pose, kinematics computed, settled on its contacts for ``physics.settle``, and
    with ``physics.start_at_speed`` rolling at the robot's speed (body velocity along the
    heading, wheels spinning at their command).

    ``data`` may be used: the reset makes the state what a fresh ``MjData`` gets, so one
    ``MjData`` serves many starts (:class:`~.batch_plant.BatchPhysicsPlant`).
    """
    mujoco.mj_resetData(model, data)
    x_m, y_m, heading_rad = start_pose(scenario)
    _place(model, data, names.root_joint, x_m, y_m, heading_rad)
    mujoco.mj_forward(model, data)
    settle_steps = math.ceil(scenario.physics.settle / model.opt.timestep - 1e-9)
    if settle_steps > 0:
        # Placed exactly touching the floor, the robot sinks a fraction of a millimetre onto its
        # contacts in its first steps, and meanwhile its answer to a turn depends on the start
        # heading. The wheels hold still (ctrl 0), so x, y and the heading stay (to 1e-9 m and
        # 1e-7 rad at the timesteps the tests probe).
        for _ in range(settle_steps):
            mujoco.mj_step(model, data)
        if data.warning.number.any():
            raise SimulationError(
                f"the physics diverged while the robot settled (physics.settle = "
                f"{scenario.physics.settle:g} s): MuJoCo warned and reset the state; lower "
                "physics.timestep or physics.settle"
            )
        data.time = 0.0
        mujoco.mj_forward(model, data)
    if not scenario.physics.start_at_speed:
        return
    speed_mps = scenario.robot.speed
    _, _, heading = site_pose(data.site_xpos[ix.pose_site], data.site_xmat[ix.pose_site])
    data.qvel[ix.root_dof : ix.root_dof + 2] = speed_mps * math.cos(heading), speed_mps * math.sin(heading)
    spin = speed_mps / scenario.robot.dimensions.wheel_radius_m
    data.qvel[ix.left_wheel_dof] = data.qvel[ix.right_wheel_dof] = spin
    data.ctrl[ix.left_actuator] = data.ctrl[ix.right_actuator] = spin
    mujoco.mj_forward(model, data)


class PhysicsPlant:
    """A compiled arena driven through its wheel actuators.

    The compiled model depends only on the robot, the wall, timestep and buffer size,
    so it is built once per geometry (:func:`_compiled_arena`, a per-process cache that
    makes sweeps cheaper) and each plant gets fresh ``MjData`` with the robot placed at
    the scenario's start pose.

    Attributes:
        model: the compiled ``MjModel`` (shared; do not modify).
        data: this run's ``MjData``.
        names: the arena's element names for the scenario's robot preset.
        indices: where the robot's elements are in the model's arrays.
        warnings: MuJoCo warnings seen, as ``"NAME (count)"`` strings.
    """

    def __init__(self, scenario: Scenario) -> None:
        self.model = compiled_model(scenario)
        self.data = mujoco.MjData(self.model)
        self.names = n = arena_names(scenario.robot.preset)
        self.indices = ix = arena_indices(self.model, n)
        set_start_state(self.model, self.data, n, ix, scenario)
        self.warnings: list[str] = []
        self._radius_m = scenario.robot.dimensions.wheel_radius_m
        self._substeps = substeps(scenario)
        self._period_s = self._substeps * scenario.physics.timestep
        self._steps = 0
        self._chassis = ix.chassis_body
        self._wheels = {"left": ix.left_wheel_body, "right": ix.right_wheel_body}
        self._lift_limit_m = WHEEL_LIFT_SHARE * self._radius_m
        self._act_left, self._act_right = ix.left_actuator, ix.right_actuator
        self._site = ix.pose_site
        self._dof_left, self._dof_right = ix.left_wheel_dof, ix.right_wheel_dof
        self._separation_m = scenario.robot.dimensions.wheel_separation_m
        self._turn_at_first_command = scenario.physics.start_at_speed

    def pose(self) -> tuple[float, float, float]:
        """(x, y, heading) of the pose site [m, m, rad]."""
        return site_pose(self.data.site_xpos[self._site], self.data.site_xmat[self._site])

    def wheel_speeds(self) -> tuple[float, float]:
        """Wheel surface speeds omega_wheel * radius [m/s]."""
        qvel = self.data.qvel
        return float(qvel[self._dof_left]) * self._radius_m, float(qvel[self._dof_right]) * self._radius_m

    def apply(self, command: WheelCommand) -> None:
        """Set the velocity actuators' targets [rad/s].

        A plant started at speed (``physics.start_at_speed``, the paper's unicycle) takes its
        first command as the turn it was already making: the wheels spin at the command and the
        body turns at its rate, so the loop does not start with a turn-rate step the drive needs
        its lag to follow (which the paper's unicycle never sees).
        """
        self.data.ctrl[self._act_left] = command.v_left_mps / self._radius_m
        self.data.ctrl[self._act_right] = command.v_right_mps / self._radius_m
        if self._turn_at_first_command:
            self._turn_at_first_command = False
            turn_radps = (command.v_right_mps - command.v_left_mps) / self._separation_m
            self.data.qvel[self.indices.root_dof + 5] = turn_radps
            self.data.qvel[self._dof_left] = self.data.ctrl[self._act_left]
            self.data.qvel[self._dof_right] = self.data.ctrl[self._act_right]
            mujoco.mj_forward(self.model, self.data)

    def advance(self, duration_s: float) -> None:
        """Step the physics for one control period and check its health."""
        mujoco.mj_step(self.model, self.data, nstep=self._substeps)
        mujoco.mj_kinematics(self.model, self.data)
        self._steps += 1
        self._check_health()

    def tilt_deg(self) -> float:
        """Lean of the chassis from upright [deg]: the angle of its up axis from +z."""
        up_z = float(self.data.xmat[self._chassis][8])
        return math.degrees(math.acos(max(-1.0, min(1.0, up_z))))

    def qpos(self) -> np.ndarray:
        """A copy of the generalised positions (for video frames)."""
        return self.data.qpos.copy()

    def _check_health(self) -> None:
        """End the run at the first step MuJoCo warned about, tipped the robot or lifted a wheel."""
        t_s = self._steps * self._period_s
        counts = self.data.warning.number
        if counts.any():
            self.warnings = [f"{WARNING_NAMES.get(i, str(i))} ({int(c)})" for i, c in enumerate(counts) if c]
            raise SimulationError(
                f"the physics diverged in the control step ending at t = {t_s:.3f} s (MuJoCo warned "
                f"{', '.join(self.warnings)} and reset the state); the log ends before that step"
            )
        tilt = self.tilt_deg()
        if tilt > MAX_TILT_DEG:
            raise SimulationError(
                f"the robot tipped over at t = {t_s:.3f} s: its chassis leans {tilt:.0f} deg "
                f"(more than {MAX_TILT_DEG:g} deg); the log ends before that step"
            )
        self._check_wheels_down(t_s)

    def wheel_lift_m(self) -> dict[str, float]:
        """Height of each wheel's lowest point above the floor (z = 0) [m]; about 0 when down."""
        return {side: float(self.data.xpos[body][2]) - self._radius_m for side, body in self._wheels.items()}

    def _check_wheels_down(self, t_s: float) -> None:
        """End the run when a wheel has risen more than :data:`WHEEL_LIFT_SHARE` of its radius."""
        for side, lift_m in self.wheel_lift_m().items():
            if lift_m > self._lift_limit_m:
                raise SimulationError(
                    f"the {side} wheel left the floor: {lift_m * 1000:.1f} mm up at t = {t_s:.3f} s "
                    f"(at most {self._lift_limit_m * 1000:.1f} mm); the log ends before that step"
                )
