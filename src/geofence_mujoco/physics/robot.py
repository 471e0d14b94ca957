"""A two-wheeled differential-drive robot, generated as a dm_control MJCF entity from its numbers.

:func:`add_robot` builds the MJCF robot from a :class:`~geofence_mujoco.robots.presets.RobotDimensions`
(wheel radius and separation, body radius and height, mass, wheel-speed limit): the scenario's
``robot.preset`` with its explicit ``robot.*`` values put in. It is the one source of the robot
model: ``models/<preset>/<preset>.xml`` are its output for the presets' own numbers (written by
``python -m geofence_mujoco.physics.robot``; ``tests/test_presets.py`` fails when a file is
stale).

Everything that is not one of those numbers (wheel mass and width, casters, shell clearance,
servo gain, torque limit) is derived by :func:`~geofence_mujoco.robots.layout.layout`, which
scales the Khepera IV's detail to the robot; this module adds the decoration and writes the MJCF.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from dm_control import mjcf

from geofence_mujoco.physics.paths import robot_xml_path
from geofence_mujoco.robots.layout import WHEEL_FRICTION, RobotLayout, layout
from geofence_mujoco.robots.presets import DEFAULT_PRESET, PRESETS, RobotDimensions

SKIRT_OVERHANG_M = 0.0002
SKIRT_HALF_HEIGHT_M = 0.0055
SKIRT_CENTER_Z_M = 0.0102
TOP_PLATE_RADIUS_M = 0.066
TOP_PLATE_HALF_HEIGHT_M = 0.0006
MARKER_HALF_SIZE_M = (0.024, 0.007, 0.0008)
MARKER_X_M = 0.020
MARKER_TIP_HALF_SIZE_M = (0.0125, 0.0125, 0.0008)
MARKER_TIP_X_M = 0.044
MARKER_LIFT_M = 0.0015
"""Decoration of the Khepera (visual only, no mass, no contact) [m]: the blue skirt above the
floor, the grey top plate and the yellow heading arrow on it."""

TRACK_CAMERA_POS_M = (-0.5, 0.0, 0.4)
TRACK_CAMERA_XYAXES = (0.0, -1.0, 0.0, 0.5948, 0.0, 0.8038)
TRACK_CAMERA_FOVY_DEG = 45.0
"""The ``track`` camera: follows the robot's centre of mass from 0.5 m behind, 0.4 m above."""

MATERIALS = {
    "shell": (0.16, 0.17, 0.19, 1.0),
    "top_plate": (0.30, 0.31, 0.33, 1.0),
    "skirt": (0.20, 0.25, 0.75, 1.0),
    "heading_marker": (1.0, 0.78, 0.05, 1.0),
    "wheel": (0.20, 0.20, 0.80, 1.0),
    "caster": (0.90, 0.90, 0.90, 1.0),
}
"""Robot materials (RGBA)."""

XML_PRECISION = 12
"""Significant digits of the numbers in the written ``models/<preset>/<preset>.xml`` [-]."""

ROOT_JOINT_NAME = "root"
"""Name of the chassis's free joint."""


def _defaults(root: mjcf.RootElement, preset: str, lay: RobotLayout, dims: RobotDimensions) -> None:
    top = root.default.add("default", dclass=preset)
    top.joint.set_attributes(damping=0, armature=0)
    top.add("default", dclass="visual").geom.set_attributes(contype=0, conaffinity=0, group=2, density=0)
    top.add("default", dclass="collision").geom.set_attributes(group=3, density=0)
    top.add("default", dclass="wheel").geom.set_attributes(
        type="cylinder",
        size=[dims.wheel_radius_m, lay.wheel_collision_half_width_m],
        zaxis=[0, 1, 0],
        condim=3,
        friction=list(WHEEL_FRICTION),
        group=3,
        density=0,
        material="wheel",
    )
    top.add("default", dclass="caster").geom.set_attributes(
        type="sphere",
        size=[lay.caster_radius_m],
        condim=1,
        priority=1,
        friction=[0, 0, 0],
        group=3,
        density=0,
        material="caster",
    )
    top.add("default", dclass="wheel_hinge").joint.set_attributes(type="hinge", axis=[0, 1, 0])
    top.add("default", dclass="wheel_drive").velocity.set_attributes(
        kv=lay.velocity_gain,
        ctrllimited=True,
        ctrlrange=[-lay.ctrl_limit_rad_s, lay.ctrl_limit_rad_s],
        forcelimited=True,
        forcerange=[-lay.torque_limit_nm, lay.torque_limit_nm],
    )


def _chassis(chassis: mjcf.Element, lay: RobotLayout, dims: RobotDimensions) -> None:
    b, h = lay.body_scale, lay.height_scale
    top_z = dims.body_height_m
    marker_z = top_z + MARKER_LIFT_M * h
    chassis.add(
        "inertial",
        pos=[0, 0, lay.shell_center_z_m],
        mass=lay.chassis_mass_kg,
        diaginertia=list(lay.chassis_inertia),
    )
    chassis.add(
        "camera",
        name="track",
        mode="trackcom",
        pos=list(TRACK_CAMERA_POS_M),
        xyaxes=list(TRACK_CAMERA_XYAXES),
        fovy=TRACK_CAMERA_FOVY_DEG,
    )
    chassis.add(
        "site", name="pose", pos=[0, 0, lay.shell_center_z_m], size=[0.005], group=5, rgba=[1, 0, 1, 1]
    )
    visual = {"dclass": "visual"}
    chassis.add(
        "geom",
        name="shell_visual",
        type="cylinder",
        size=[dims.body_radius_m, lay.shell_half_height_m],
        pos=[0, 0, lay.shell_center_z_m],
        material="shell",
        **visual,
    )
    chassis.add(
        "geom",
        name="skirt_visual",
        type="cylinder",
        size=[dims.body_radius_m + SKIRT_OVERHANG_M * b, SKIRT_HALF_HEIGHT_M * h],
        pos=[0, 0, SKIRT_CENTER_Z_M * h],
        material="skirt",
        **visual,
    )
    chassis.add(
        "geom",
        name="top_plate_visual",
        type="cylinder",
        size=[TOP_PLATE_RADIUS_M * b, TOP_PLATE_HALF_HEIGHT_M * h],
        pos=[0, 0, top_z + TOP_PLATE_HALF_HEIGHT_M * h],
        material="top_plate",
        **visual,
    )
    mx, my, mz = MARKER_HALF_SIZE_M
    chassis.add(
        "geom",
        name="heading_marker_visual",
        type="box",
        size=[mx * b, my * b, mz * h],
        pos=[MARKER_X_M * b, 0, marker_z],
        material="heading_marker",
        **visual,
    )
    tx, ty, tz = MARKER_TIP_HALF_SIZE_M
    chassis.add(
        "geom",
        name="heading_tip_visual",
        type="box",
        size=[tx * b, ty * b, tz * h],
        pos=[MARKER_TIP_X_M * b, 0, marker_z],
        quat=[math.cos(math.pi / 8.0), 0, 0, math.sin(math.pi / 8.0)],
        material="heading_marker",
        **visual,
    )
    chassis.add(
        "geom",
        name="shell_collision",
        dclass="collision",
        type="cylinder",
        size=[dims.body_radius_m, lay.collision_half_height_m],
        pos=[0, 0, lay.collision_center_z_m],
    )
    for name, x in (("front_caster", lay.caster_offset_m), ("back_caster", -lay.caster_offset_m)):
        chassis.add("geom", name=name, dclass="caster", pos=[x, 0, lay.caster_radius_m])


def _wheel(chassis: mjcf.Element, side: str, y_m: float, lay: RobotLayout, dims: RobotDimensions) -> None:
    body = chassis.add("body", name=f"{side}_wheel", pos=[0, y_m, dims.wheel_radius_m])
    body.add("inertial", pos=[0, 0, 0], mass=lay.wheel_mass_kg, diaginertia=list(lay.wheel_inertia))
    body.add("joint", name=f"{side}_wheel_joint", dclass="wheel_hinge")
    body.add("geom", name=f"{side}_wheel", dclass="wheel")
    body.add(
        "geom",
        name=f"{side}_wheel_visual",
        dclass="visual",
        type="cylinder",
        size=[dims.wheel_radius_m, lay.wheel_visual_half_width_m],
        zaxis=[0, 1, 0],
        material="wheel",
    )


def add_robot(
    root: mjcf.RootElement,
    dims: RobotDimensions,
    preset: str = DEFAULT_PRESET,
    *,
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0),
) -> mjcf.Element:
    """Generate the robot of ``dims`` into ``root`` (a robot-only model or a scene); return its chassis.

    Frame: origin on the floor under the midpoint of the wheel axle, +x forward, +y left, +z up;
    the ``pose`` site at the centre of the shell. Elements: bodies ``<preset>`` (chassis, with
    the free joint ``root``), ``left_wheel`` (+y), ``right_wheel``; hinges ``left_wheel_joint``,
    ``right_wheel_joint`` (positive velocity drives forward); velocity actuators ``left_wheel``,
    ``right_wheel`` [rad/s]; sensors ``left_wheel_vel``, ``right_wheel_vel``, ``pose_pos``,
    ``pose_quat``; camera ``track``; default class ``<preset>`` and its children; materials.
    The robot goes straight into ``root``'s world body (no attachment frame, so no extra body
    and the same element names as in ``models/<preset>/scene.xml``).

    Args:
        root: The model to add the robot to.
        dims: The robot's numbers.
        preset: The chassis body's and default class's name.
        pos: Chassis position, the free joint's initial position [m].
        quat: Chassis orientation (w, x, y, z), the free joint's initial orientation.
    """
    lay = layout(dims)
    _defaults(root, preset, lay, dims)
    for name, rgba in MATERIALS.items():
        root.asset.add("material", name=name, rgba=list(rgba))
    chassis = root.worldbody.add("body", name=preset, childclass=preset, pos=list(pos), quat=list(quat))
    chassis.add("freejoint", name=ROOT_JOINT_NAME)
    _chassis(chassis, lay, dims)
    half = dims.wheel_separation_m / 2.0
    _wheel(chassis, "left", half, lay, dims)
    _wheel(chassis, "right", -half, lay, dims)
    for side in ("left", "right"):
        root.actuator.add("velocity", name=f"{side}_wheel", dclass="wheel_drive", joint=f"{side}_wheel_joint")
    for side in ("left", "right"):
        root.sensor.add("jointvel", name=f"{side}_wheel_vel", joint=f"{side}_wheel_joint")
    root.sensor.add("framepos", name="pose_pos", objtype="site", objname="pose")
    root.sensor.add("framequat", name="pose_quat", objtype="site", objname="pose")
    return chassis


def build_robot(dims: RobotDimensions, preset: str = DEFAULT_PRESET) -> mjcf.RootElement:
    """The robot-only MJCF model (model name ``preset``) of ``dims``: :func:`add_robot` into an
    empty model, as ``models/<preset>/<preset>.xml`` holds it for the preset's own numbers."""
    root = mjcf.RootElement(model=preset)
    root.compiler.angle = "radian"
    root.compiler.autolimits = True
    add_robot(root, dims, preset)
    return root


def robot_xml(preset: str) -> str:
    """The stand-alone MJCF text of ``preset``'s own numbers, as ``models/<preset>/<preset>.xml``."""
    root = build_robot(PRESETS[preset], preset)
    body = root.to_xml_string(precision=XML_PRECISION)
    return (
        f"<!-- Generated from geofence_mujoco.robots.presets.PRESETS[{preset!r}]"
        " by geofence_mujoco.physics.robot;"
        " do not edit: change the numbers and run python -m geofence_mujoco.physics.robot."
        f" Numbers and sources: README.md. -->\n{body}"
    )


def write_model_files() -> list[Path]:
    """(Re)write ``models/<preset>/<preset>.xml`` for every preset; returns the paths written."""
    written = []
    for preset in PRESETS:
        path = robot_xml_path(preset)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(robot_xml(preset), encoding="utf-8")
        written.append(path)
    return written


if __name__ == "__main__":
    for written_path in write_model_files():
        print(written_path)
    sys.exit(0)
