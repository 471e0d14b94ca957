"""The numbers of a generated robot model, derived from its dimensions (no MuJoCo needed).

Everything that is not one of the :class:`~geofence_mujoco.robots.presets.RobotDimensions` numbers
(wheel mass and width, casters, shell clearance, servo gain, torque limit) is the Khepera IV's
detail (``models/khepera4/README.md``) scaled to the robot: lengths tied to the wheel by
``wheel_radius / 0.021``, lengths across the body by ``body_radius / 0.0704``, heights by
``body_height / 0.0577``, masses by ``mass / 0.54``. The servo gain scales with the wheel's
reflected inertia (mass x radius^2), so the velocity loop keeps the Khepera's 2.4 ms time
constant; the torque limit with mass x radius, so every robot has the Khepera's acceleration
limit (about 2.7 m/s^2, Webots ``Khepera4.proto``) well below traction and tipping. For the
Khepera's own numbers every scale is exactly 1.0.

:func:`require_buildable` refuses dimensions whose generated model cannot stand on its wheels;
:mod:`geofence_mujoco.physics.robot` writes the MJCF from :func:`layout`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from geofence_mujoco.errors import ModelError
from geofence_mujoco.robots.presets import PRESETS, RobotDimensions

REFERENCE = PRESETS["khepera4"]
"""The robot whose detail numbers every robot's are scaled from (scales 1.0 for it)."""

REF_WHEEL_MASS_KG = 0.01
"""Mass of one wheel [kg]: Webots ``Khepera4.proto``."""

REF_WHEEL_INERTIA_WIDTH_M = 0.008
"""Width of the solid disc a wheel's inertia is computed for [m]: the Khepera wheel's 8 mm."""

REF_WHEEL_COLLISION_HALF_WIDTH_M = 0.001
"""Half-width of the wheel's collision cylinder [m]. Chosen: a thin O-ring tyre; a wide cylinder
touches the floor at two rim edges that scrub like torsional friction (README of the model)."""

REF_WHEEL_VISUAL_HALF_WIDTH_M = 0.0035
"""Half-width of the drawn wheel [m] (7 mm wheel)."""

WHEEL_FRICTION = (1.0, 0.005, 0.0001)
"""Sliding, torsional, rolling friction of the wheels [-]: rubber on a lab floor (chosen)."""

REF_BODY_ELEVATION_M = 0.0047
"""Height of the shell's underside above the floor [m]: ARGoS ``KHEPERAIV_BASE_ELEVATION``."""

REF_COLLISION_RAISE_M = 0.001
"""The collision shell starts this far above the real underside [m], so only wheels and casters
ever touch the floor (chosen)."""

REF_CASTER_RADIUS_M = 0.005
"""Radius of the two spherical casters [m]: Webots ``Khepera4.proto``."""

REF_CASTER_OFFSET_M = 0.05
"""Distance of each caster ahead of / behind the axle [m]: Webots ``Khepera4.proto``."""

REF_VELOCITY_GAIN = 0.05
"""Velocity-servo gain kv of each wheel [N m s/rad]. Chosen: exact steady-state wheel speed and
a turn rate within 0.5 % of command (README of the model)."""

REF_TORQUE_LIMIT_NM = 0.0158
"""Wheel torque limit [N m]: the Webots motor acceleration (130.45 rad/s^2 = 2.74 m/s^2) for half
the robot's mass; without it a reversal's reaction torque flips the chassis."""


class RobotLayout(NamedTuple):
    """Every number of the generated model that is derived from the dimensions [m, kg, N m s]."""

    wheel_mass_kg: float
    chassis_mass_kg: float
    chassis_inertia: tuple[float, float, float]
    wheel_inertia: tuple[float, float, float]
    shell_center_z_m: float
    shell_half_height_m: float
    collision_center_z_m: float
    collision_half_height_m: float
    wheel_collision_half_width_m: float
    wheel_visual_half_width_m: float
    caster_radius_m: float
    caster_offset_m: float
    velocity_gain: float
    torque_limit_nm: float
    ctrl_limit_rad_s: float
    wheel_scale: float
    body_scale: float
    height_scale: float


def layout(dims: RobotDimensions) -> RobotLayout:
    """Derive the model's numbers from ``dims`` (module docstring: how each one scales)."""
    wheel = dims.wheel_radius_m / REFERENCE.wheel_radius_m
    body = dims.body_radius_m / REFERENCE.body_radius_m
    height = dims.body_height_m / REFERENCE.body_height_m
    mass = dims.mass_kg / REFERENCE.mass_kg
    wheel_mass = REF_WHEEL_MASS_KG * mass
    chassis_mass = dims.mass_kg - 2.0 * wheel_mass
    elevation = REF_BODY_ELEVATION_M * wheel
    shell_height = dims.body_height_m - elevation
    radius = dims.body_radius_m
    side = chassis_mass * (3.0 * radius**2 + shell_height**2) / 12.0
    r = dims.wheel_radius_m
    width = REF_WHEEL_INERTIA_WIDTH_M * wheel
    wheel_side = wheel_mass * (3.0 * r**2 + width**2) / 12.0
    collision_bottom = elevation + REF_COLLISION_RAISE_M * wheel
    return RobotLayout(
        wheel_mass_kg=wheel_mass,
        chassis_mass_kg=chassis_mass,
        chassis_inertia=(side, side, chassis_mass * radius**2 / 2.0),
        wheel_inertia=(wheel_side, wheel_mass * r**2 / 2.0, wheel_side),
        shell_center_z_m=elevation + shell_height / 2.0,
        shell_half_height_m=shell_height / 2.0,
        collision_center_z_m=collision_bottom + (dims.body_height_m - collision_bottom) / 2.0,
        collision_half_height_m=(dims.body_height_m - collision_bottom) / 2.0,
        wheel_collision_half_width_m=REF_WHEEL_COLLISION_HALF_WIDTH_M * wheel,
        wheel_visual_half_width_m=REF_WHEEL_VISUAL_HALF_WIDTH_M * wheel,
        caster_radius_m=REF_CASTER_RADIUS_M * wheel,
        caster_offset_m=REF_CASTER_OFFSET_M * body,
        velocity_gain=REF_VELOCITY_GAIN * mass * wheel * wheel,
        torque_limit_nm=REF_TORQUE_LIMIT_NM * mass * wheel,
        ctrl_limit_rad_s=dims.wheel_speed_limit_mps / r,
        wheel_scale=wheel,
        body_scale=body,
        height_scale=height,
    )


GRAVITY_MPS2 = 9.81
"""Gravity of the arena [m/s^2]: MuJoCo's default ``option.gravity``."""

REF_DRIVE_ACCEL_MPS2 = 2.74
"""The drive's acceleration limit [m/s^2]: Webots ``Khepera4.proto`` motor acceleration
130.45 rad/s^2 x 0.021 m, which :data:`REF_TORQUE_LIMIT_NM` gives every generated robot."""

MIN_STATIC_TIP_ANGLE_DEG = 20.0
"""Smallest static tip-over angle a generated robot may have [deg]: how far it can lean before
its centre of mass passes over a wheel's or a caster's contact point.

The drive's own acceleration (:data:`REF_DRIVE_ACCEL_MPS2`) tips a robot forward below
atan(2.74 / 9.81) = 15.6 deg. Measured (``khepera_saturation_stress`` on the physics backend,
5 s, robust layer off, Khepera numbers with one dimension changed): body radius 0.007 m
(9.2 deg) turned over (tilt 123 deg); 0.010 m (13 deg) and 0.015 m (19 deg) rocked with a
wheel off the floor for 29 and 12 control steps; 0.020 m (24.8 deg) and larger kept every
wheel down (tilt 0.5 deg at most). Wheel separation 0.010 m (9.2 deg) and 0.015 m (13.7 deg)
lifted a wheel for 74 and 3 steps; 0.020 m (18 deg) and 0.030 m (26 deg) none. Mass
0.001 to 1000 kg and wheel radius 0.001 to 0.057 m all kept every wheel down. The presets:
Khepera IV 58 deg, e-puck 47 deg, TurtleBot3 Burger 37 deg."""


def centre_of_mass_height_m(dims: RobotDimensions) -> float:
    """Height of the generated robot's centre of mass above the floor [m] (chassis and wheels)."""
    lay = layout(dims)
    chassis = lay.chassis_mass_kg * lay.shell_center_z_m
    return (chassis + 2.0 * lay.wheel_mass_kg * dims.wheel_radius_m) / dims.mass_kg


def tip_angles_rad(dims: RobotDimensions) -> tuple[float, float]:
    """(sideways, forward) static tip-over angles [rad]: over a wheel's contact line, or over
    a caster's contact point."""
    height = centre_of_mass_height_m(dims)
    sideways = math.atan2(dims.wheel_separation_m / 2.0, height)
    forward = math.atan2(layout(dims).caster_offset_m, height)
    return sideways, forward


def tip_accel_mps2(dims: RobotDimensions) -> float:
    """Sideways acceleration that tips the robot over a wheel [m/s^2]: g tan(sideways angle)."""
    return GRAVITY_MPS2 * math.tan(tip_angles_rad(dims)[0])


def slide_accel_mps2() -> float:
    """Sideways acceleration past which the wheels slide [m/s^2]: mu g."""
    return WHEEL_FRICTION[0] * GRAVITY_MPS2


def require_buildable(dims: RobotDimensions) -> None:
    """Refuse dimensions whose generated model cannot stand and drive on its wheels.

    Raises:
        ModelError: naming ``body_radius_m`` (the body must carry the wheels, and its casters,
            placed in proportion to it, must hold the robot upright) or ``wheel_separation_m``
            (the wheels must hold it upright sideways).
    """
    lay = layout(dims)
    carry_m = dims.wheel_separation_m / 2.0 + lay.wheel_visual_half_width_m
    if dims.body_radius_m < carry_m:
        raise ModelError(
            f"must be at least half the wheel separation plus the wheel's half width, {carry_m:.4g} m "
            "(the body carries the wheels)",
            quantity="body_radius_m",
            value=dims.body_radius_m,
        )
    sideways, forward = tip_angles_rad(dims)
    least = math.radians(MIN_STATIC_TIP_ANGLE_DEG)
    height_m = centre_of_mass_height_m(dims)
    reach_m = height_m * math.tan(least)
    if sideways < least:
        raise ModelError(
            f"tips sideways over a wheel at {math.degrees(sideways):.1f} deg < "
            f"{MIN_STATIC_TIP_ANGLE_DEG:g} deg (centre of mass {height_m:.4g} m high); "
            f"use at least {2.0 * reach_m:.4g} m",
            quantity="wheel_separation_m",
            value=dims.wheel_separation_m,
        )
    if forward < least:
        least_body_m = reach_m / (REF_CASTER_OFFSET_M / REFERENCE.body_radius_m)
        raise ModelError(
            f"puts the casters {lay.caster_offset_m:.4g} m from the axle, so the robot tips over them at "
            f"{math.degrees(forward):.1f} deg < {MIN_STATIC_TIP_ANGLE_DEG:g} deg; use at least "
            f"{least_body_m:.4g} m",
            quantity="body_radius_m",
            value=dims.body_radius_m,
        )
