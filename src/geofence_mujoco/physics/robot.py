"""Khepera IV as a dm_control-style MJCF entity built from ``models/khepera4/khepera4.xml``.

The entity owns the robot's MJCF tree and hands out its named elements, so the arena and the
simulation loop refer to actuators, joints, sites and sensors by name rather than by index. The
physical numbers below mirror the XML (``models/khepera4/README.md`` lists every one with its
source); they are repeated here so code that needs them (wheel mapping, body-disc containment)
does not have to parse the model.
"""

from __future__ import annotations

import math
from pathlib import Path

from dm_control import mjcf

from geofence_mujoco.paths import models_dir

WHEEL_RADIUS_M = 0.021
"""Wheel radius [m]. Webots ``Khepera4.proto`` and ARGoS ``KHEPERAIV_WHEEL_RADIUS``."""

WHEEL_SEPARATION_M = 0.1054
"""Distance between the wheels' contact lines [m]. ``KH4_WHEELS_DISTANCE`` in ``kb_khepera4.h``."""

BODY_RADIUS_M = 0.0704
"""Radius of the body disc [m] (diameter 140.8 mm). ARGoS ``KHEPERAIV_BASE_RADIUS``."""

BODY_ELEVATION_M = 0.0047
"""Height of the shell's underside above the floor [m]. ARGoS ``KHEPERAIV_BASE_ELEVATION``."""

SHELL_HEIGHT_M = 0.053
"""Height of the cylindrical shell [m]. ARGoS ``KHEPERAIV_BASE_HEIGHT``."""

BODY_HEIGHT_M = BODY_ELEVATION_M + SHELL_HEIGHT_M
"""Height of the robot's top above the floor [m]: 0.0577 (K-Team spec: 57.7 mm)."""

MASS_KG = 0.54
"""Total mass [kg]: K-Team quotes about 540 g; Webots uses 0.596 kg, with battery up to ~0.61 kg."""

DEFAULT_WHEEL_SPEED_LIMIT_MPS = 0.814
"""Per-wheel speed limit [m/s] used by the paper's experiments (Webots allows 1.0 m/s)."""

MODEL_NAME = "khepera4"
"""MJCF model name; also the namescope prefix (``khepera4/``) of every element once attached."""

ROOT_JOINT_NAME = "root"
"""Name of the free joint in the stand-alone model (removed when the robot is to be attached)."""


def khepera4_xml_path() -> Path:
    """Return the path of the robot-only MJCF file ``khepera4/khepera4.xml``."""
    return models_dir() / "khepera4" / "khepera4.xml"


def wheel_speed_to_ctrl(speed_mps: float) -> float:
    """Convert a wheel's ground speed [m/s] to its velocity-actuator command [rad/s].

    Args:
        speed_mps: Linear speed of the wheel rim over the floor [m/s]; positive drives forward.

    Returns:
        Wheel angular speed [rad/s], the unit of the ``left_wheel``/``right_wheel`` actuators.
    """
    return speed_mps / WHEEL_RADIUS_M


def _check_speed_limit(wheel_speed_limit_mps: float) -> float:
    value = float(wheel_speed_limit_mps)
    if not math.isfinite(value) or value <= 0.0:
        raise ValueError(
            f"wheel_speed_limit_mps must be a finite number > 0 m/s, got {wheel_speed_limit_mps!r}"
        )
    return value


class Khepera4:
    """The Khepera IV robot entity: the MJCF tree plus accessors for its named elements.

    By default the stand-alone model's free joint ``root`` is removed, because MuJoCo only
    allows free joints on top-level bodies and an attached robot sits under an attachment frame;
    the arena gives that frame its own free joint (the dm_control convention).

    Args:
        wheel_speed_limit_mps: Per-wheel speed limit [m/s]; sets both actuators' ``ctrlrange``
            to ``±limit / WHEEL_RADIUS_M`` rad/s so MuJoCo clamps any command beyond it.
        keep_freejoint: Keep the ``root`` free joint, for compiling the robot on its own.

    Raises:
        ValueError: If ``wheel_speed_limit_mps`` is not a finite positive number.
    """

    def __init__(
        self,
        wheel_speed_limit_mps: float = DEFAULT_WHEEL_SPEED_LIMIT_MPS,
        *,
        keep_freejoint: bool = False,
    ) -> None:
        self._mjcf_model = mjcf.from_path(str(khepera4_xml_path()))
        if not keep_freejoint:
            self._mjcf_model.find("joint", ROOT_JOINT_NAME).remove()
        self._wheel_speed_limit_mps = DEFAULT_WHEEL_SPEED_LIMIT_MPS
        self.set_wheel_speed_limit(wheel_speed_limit_mps)

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        """The robot's MJCF root (model name ``khepera4``), ready to attach."""
        return self._mjcf_model

    @property
    def root_body(self) -> mjcf.Element:
        """The chassis body ``khepera4``."""
        return self._mjcf_model.find("body", MODEL_NAME)

    @property
    def left_wheel_joint(self) -> mjcf.Element:
        """Hinge ``left_wheel_joint`` (+y side); positive velocity drives the robot forward."""
        return self._mjcf_model.find("joint", "left_wheel_joint")

    @property
    def right_wheel_joint(self) -> mjcf.Element:
        """Hinge ``right_wheel_joint`` (-y side); positive velocity drives the robot forward."""
        return self._mjcf_model.find("joint", "right_wheel_joint")

    @property
    def left_actuator(self) -> mjcf.Element:
        """Velocity actuator ``left_wheel``, command in rad/s."""
        return self._mjcf_model.find("actuator", "left_wheel")

    @property
    def right_actuator(self) -> mjcf.Element:
        """Velocity actuator ``right_wheel``, command in rad/s."""
        return self._mjcf_model.find("actuator", "right_wheel")

    @property
    def actuators(self) -> tuple[mjcf.Element, mjcf.Element]:
        """``(left_actuator, right_actuator)``, the order of ``data.ctrl`` in the arena."""
        return (self.left_actuator, self.right_actuator)

    @property
    def pose_site(self) -> mjcf.Element:
        """Site ``pose`` at the chassis centre: the motion-capture-like pose reference."""
        return self._mjcf_model.find("site", "pose")

    @property
    def left_wheel_vel_sensor(self) -> mjcf.Element:
        """Joint-velocity sensor ``left_wheel_vel`` [rad/s]."""
        return self._mjcf_model.find("sensor", "left_wheel_vel")

    @property
    def right_wheel_vel_sensor(self) -> mjcf.Element:
        """Joint-velocity sensor ``right_wheel_vel`` [rad/s]."""
        return self._mjcf_model.find("sensor", "right_wheel_vel")

    @property
    def pose_pos_sensor(self) -> mjcf.Element:
        """``framepos`` sensor ``pose_pos`` of the pose site, world frame [m]."""
        return self._mjcf_model.find("sensor", "pose_pos")

    @property
    def pose_quat_sensor(self) -> mjcf.Element:
        """``framequat`` sensor ``pose_quat`` of the pose site, world frame (w, x, y, z)."""
        return self._mjcf_model.find("sensor", "pose_quat")

    @property
    def track_camera(self) -> mjcf.Element:
        """Camera ``track``: follows the robot's centre of mass from behind and above."""
        return self._mjcf_model.find("camera", "track")

    @property
    def wheel_speed_limit_mps(self) -> float:
        """Current per-wheel speed limit [m/s]."""
        return self._wheel_speed_limit_mps

    @property
    def ctrl_limit_rad_s(self) -> float:
        """Current actuator command limit [rad/s] (``wheel_speed_limit_mps / WHEEL_RADIUS_M``)."""
        return wheel_speed_to_ctrl(self._wheel_speed_limit_mps)

    def set_wheel_speed_limit(self, wheel_speed_limit_mps: float) -> None:
        """Rewrite both actuators' ``ctrlrange`` for a new per-wheel speed limit.

        Must be called before the model is compiled; a compiled ``Physics`` keeps its range.

        Args:
            wheel_speed_limit_mps: Per-wheel speed limit [m/s], finite and > 0.

        Raises:
            ValueError: If the limit is not a finite positive number.
        """
        limit_mps = _check_speed_limit(wheel_speed_limit_mps)
        limit_rad_s = wheel_speed_to_ctrl(limit_mps)
        for actuator in self.actuators:
            actuator.ctrllimited = True
            actuator.ctrlrange = [-limit_rad_s, limit_rad_s]
        self._wheel_speed_limit_mps = limit_mps
