"""The per-scenario MuJoCo arena: the shared scene, the optional wall, cameras and the robot.

An :class:`ArenaSpec` holds everything the arena depends on; :func:`build_arena` loads the
robot-independent ``models/scene.xml``, frames its floor, light and ``top`` camera on the fence,
and generates into it the robot of the scenario's dimensions
(:mod:`geofence_mujoco.physics.robot`) at its start pose; :func:`compile_physics` compiles it.

The compiled model holds only what collides or carries mass: the geofence (red) and desired
orbit (green) are drawn by the renderers (:mod:`geofence_mujoco.video.render`, the ``view``
command) as scene geoms at render time, from :func:`ring_boxes`, so they cost the physics step
nothing. The optional wall is a real geom ring just outside the fence.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np
from dm_control import mjcf

from geofence_mujoco.errors import ModelError
from geofence_mujoco.physics.paths import SCENE_FILE, models_dir
from geofence_mujoco.physics.robot import ROOT_JOINT_NAME, add_robot
from geofence_mujoco.robots.presets import DEFAULT_PRESET, PRESET_NAMES, RobotDimensions

RING_SEGMENTS = 120
"""Boxes per drawn ring (and per wall). Chosen: the chord deviates from the circle by 0.034 % of
the radius."""

RING_HEIGHT_M = 0.002
"""Thickness of the drawn ring boxes in oblique views [m]; thin, so they read as painted lines."""

RING_WIDTH_FRACTION = 0.01
"""Ring line width as a fraction of the fence radius; about 3 px in the 720 px ``top`` view."""

RING_MIN_WIDTH_M = 0.008
"""Lower bound of the ring line width [m], so small arenas still show a visible line."""

WALL_HEIGHT_M = 0.03
"""Height of the optional wall [m]: under the Khepera's top (0.0577 m), over its shell's underside."""

WALL_THICKNESS_M = 0.02
"""Radial thickness of the optional wall [m]."""

WALL_GAP_M = 0.005
"""Clearance between the outer edge of the fence line and the wall's inner face [m]."""

TOP_CAMERA_FOVY_DEG = 45.0
"""Vertical field of view of the ``top`` camera [deg]; its height is derived from the fence size."""

TOP_VIEW_MARGIN = 0.12
"""Fractional margin around the fence (and start point) in the ``top`` view."""

FLOOR_MARGIN_M = 0.5
"""Extra floor beyond the ``top`` view on every side [m], so oblique cameras see floor, not sky."""

FENCE_RGBA = (0.85, 0.1, 0.1, 1.0)
ORBIT_RGBA = (0.1, 0.65, 0.2, 1.0)
WALL_RGBA = (0.45, 0.3, 0.3, 1.0)


class ArenaNames(NamedTuple):
    """Full names of the arena elements other code reads or drives, as compiled by MuJoCo."""

    root_joint: str
    robot_body: str
    left_actuator: str
    right_actuator: str
    left_wheel_joint: str
    right_wheel_joint: str
    pose_site: str
    left_wheel_vel_sensor: str
    right_wheel_vel_sensor: str
    pose_pos_sensor: str
    pose_quat_sensor: str
    top_camera: str
    track_camera: str
    floor_geom: str
    left_wheel_geom: str
    right_wheel_geom: str
    wall_prefix: str


def arena_names(preset: str = DEFAULT_PRESET) -> ArenaNames:
    """Names in a compiled arena of the robot ``preset``: the robot's own names (as in
    ``models/<preset>/scene.xml``), its chassis body named ``preset``; wall geoms are
    ``<wall_prefix>000`` .. ``119``."""
    return ArenaNames(
        root_joint=ROOT_JOINT_NAME,
        robot_body=preset,
        left_actuator="left_wheel",
        right_actuator="right_wheel",
        left_wheel_joint="left_wheel_joint",
        right_wheel_joint="right_wheel_joint",
        pose_site="pose",
        left_wheel_vel_sensor="left_wheel_vel",
        right_wheel_vel_sensor="right_wheel_vel",
        pose_pos_sensor="pose_pos",
        pose_quat_sensor="pose_quat",
        top_camera="top",
        track_camera="track",
        floor_geom="floor",
        left_wheel_geom="left_wheel",
        right_wheel_geom="right_wheel",
        wall_prefix="fence_wall_",
    )


ARENA_NAMES = arena_names(DEFAULT_PRESET)
"""Names in a compiled arena of the default robot (``left_wheel``, body ``khepera4``, ...)."""


def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ModelError(f"{name} must be a real number, got {value!r}")
    result = float(value)
    if not math.isfinite(result):
        raise ModelError(f"{name} must be finite, got {value!r}")
    return result


def _positive(name: str, value: object) -> float:
    result = _real(name, value)
    if result <= 0.0:
        raise ModelError(f"{name} must be > 0, got {value!r}")
    return result


def _xy(name: str, value: object) -> tuple[float, float]:
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ModelError(f"{name} must be a pair (x, y) of numbers in metres, got {value!r}")
    return (_real(f"{name}[0]", value[0]), _real(f"{name}[1]", value[1]))


def _pixels(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 16 <= value <= 8192:
        raise ModelError(f"{name} must be an integer number of pixels in [16, 8192], got {value!r}")
    return int(value)


@dataclass(frozen=True)
class ArenaSpec:
    """Everything the arena depends on; validated on construction.

    Geometric consistency (orbit inside the fence, feasible start) is the scenario's business:
    the arena draws whatever it is given, so an infeasible scenario can still be simulated.

    Attributes:
        fence_center_xy_m: Geofence centre (x, y) [m].
        fence_radius_m: Geofence radius [m], > 0.
        orbit_center_xy_m: Desired orbit centre (x, y) [m].
        orbit_radius_m: Desired orbit radius [m], > 0.
        start_x_m: Robot start position x [m].
        start_y_m: Robot start position y [m].
        start_heading_rad: Robot start heading [rad], counter-clockwise from +x.
        robot: The robot's dimensions (:class:`~geofence_mujoco.robots.presets.RobotDimensions`); its
            wheel-speed limit must be finite (it becomes the actuators' ``ctrlrange``).
        preset: The robot preset the dimensions start from; names the robot's chassis body.
        timestep_s: Physics time step [s], in (0, 0.01].
        offscreen_width_px: Offscreen render buffer width [px].
        offscreen_height_px: Offscreen render buffer height [px].
        wall: Add a low physical wall just outside the fence (the only marking that collides).
        draw_orbit: Whether the renderers draw the desired orbit ring (not part of the model).

    Raises:
        ModelError: Naming the offending field, if a value is of the wrong type or out of range.
    """

    fence_center_xy_m: tuple[float, float]
    fence_radius_m: float
    orbit_center_xy_m: tuple[float, float]
    orbit_radius_m: float
    start_x_m: float
    start_y_m: float
    start_heading_rad: float
    robot: RobotDimensions
    preset: str
    timestep_s: float
    offscreen_width_px: int
    offscreen_height_px: int
    wall: bool = False
    draw_orbit: bool = True

    def __post_init__(self) -> None:
        checked = {
            "fence_center_xy_m": _xy("fence_center_xy_m", self.fence_center_xy_m),
            "fence_radius_m": _positive("fence_radius_m", self.fence_radius_m),
            "orbit_center_xy_m": _xy("orbit_center_xy_m", self.orbit_center_xy_m),
            "orbit_radius_m": _positive("orbit_radius_m", self.orbit_radius_m),
            "start_x_m": _real("start_x_m", self.start_x_m),
            "start_y_m": _real("start_y_m", self.start_y_m),
            "start_heading_rad": _real("start_heading_rad", self.start_heading_rad),
            "timestep_s": _positive("timestep_s", self.timestep_s),
            "offscreen_width_px": _pixels("offscreen_width_px", self.offscreen_width_px),
            "offscreen_height_px": _pixels("offscreen_height_px", self.offscreen_height_px),
        }
        if checked["timestep_s"] > 0.01:
            raise ModelError(f"timestep_s must be in (0, 0.01] s, got {self.timestep_s!r}")
        if not isinstance(self.robot, RobotDimensions) or not math.isfinite(self.robot.wheel_speed_limit_mps):
            raise ModelError(
                f"robot must be RobotDimensions with a finite wheel-speed limit, got {self.robot!r}"
            )
        if self.preset not in PRESET_NAMES:
            raise ModelError(f"preset must be one of {', '.join(PRESET_NAMES)}, got {self.preset!r}")
        for name in ("wall", "draw_orbit"):
            if not isinstance(getattr(self, name), bool):
                raise ModelError(f"{name} must be true or false, got {getattr(self, name)!r}")
        for name, value in checked.items():
            object.__setattr__(self, name, value)

    @property
    def aspect(self) -> float:
        """Offscreen frame aspect ratio, width / height."""
        return self.offscreen_width_px / self.offscreen_height_px


class TopView(NamedTuple):
    """Placement of the ``top`` camera and the floor derived from an :class:`ArenaSpec`."""

    center_xy_m: tuple[float, float]
    height_m: float
    fovy_deg: float
    half_width_m: float
    half_height_m: float
    floor_half_size_m: float


def ring_width_m(spec: ArenaSpec) -> float:
    """Line width of the fence and orbit rings [m], scaled with the fence so it stays visible."""
    return max(RING_MIN_WIDTH_M, RING_WIDTH_FRACTION * spec.fence_radius_m)


def top_view(spec: ArenaSpec) -> TopView:
    """Place the straight-down ``top`` camera so the fence and start point fit with a margin.

    The field of view is fixed (``TOP_CAMERA_FOVY_DEG``) and the height chosen so that the
    needed half-extent fits the frame's shorter side: vertically for landscape frames such as
    16:9, horizontally for portrait ones. A fixed fovy keeps the perspective alike across fences.

    Args:
        spec: The arena specification.

    Returns:
        Camera centre and height [m], fovy [deg], visible half-width and half-height on the
        floor [m] and the floor half-size [m].
    """
    cx, cy = spec.fence_center_xy_m
    start_offset_m = math.hypot(spec.start_x_m - cx, spec.start_y_m - cy) + spec.robot.body_radius_m
    needed_m = (1.0 + TOP_VIEW_MARGIN) * max(spec.fence_radius_m + ring_width_m(spec), start_offset_m)
    tan_half = math.tan(math.radians(TOP_CAMERA_FOVY_DEG) / 2.0)
    height_m = needed_m / (tan_half * min(1.0, spec.aspect))
    half_height_m = height_m * tan_half
    half_width_m = half_height_m * spec.aspect
    return TopView(
        center_xy_m=(cx, cy),
        height_m=height_m,
        fovy_deg=TOP_CAMERA_FOVY_DEG,
        half_width_m=half_width_m,
        half_height_m=half_height_m,
        floor_half_size_m=max(half_width_m, half_height_m) + FLOOR_MARGIN_M,
    )


class Boxes(NamedTuple):
    """Flat, yawed boxes lying on the floor: ring segments or trail segments.

    Attributes:
        size: (n, 3) half-sizes: tangential half-length, radial half-width, half-height [m].
        pos: (n, 3) box centres [m].
        yaw_rad: (n,) rotation of each box about +z [rad].
    """

    size: np.ndarray
    pos: np.ndarray
    yaw_rad: np.ndarray


def ring_boxes(center_xy_m: tuple[float, float], radius_m: float, width_m: float, height_m: float) -> Boxes:
    """``RING_SEGMENTS`` boxes laid tangentially around a circle, centred on it radially.

    Their box axis x is radial (half-width ``width_m / 2``), y tangential (half-length chosen so
    neighbours meet at the outer edge), z up; they stand on the floor.
    """
    step = 2.0 * math.pi / RING_SEGMENTS
    half_length_m = (radius_m + width_m / 2.0) * math.tan(step / 2.0)
    angles = [i * step for i in range(RING_SEGMENTS)]
    pos = [
        [center_xy_m[0] + radius_m * math.cos(a), center_xy_m[1] + radius_m * math.sin(a), height_m / 2.0]
        for a in angles
    ]
    size = np.tile([width_m / 2.0, half_length_m, height_m / 2.0], (RING_SEGMENTS, 1))
    return Boxes(size, np.array(pos), np.array(angles))


def add_box_ring(
    body: mjcf.Element, prefix: str, boxes: Boxes, dclass: mjcf.Element, material: str | None = None
) -> None:
    """Add ``boxes`` as named box geoms ``<prefix>000``, ``<prefix>001``, ... to ``body``."""
    extra = {} if material is None else {"material": material}
    for i, (size, pos, yaw) in enumerate(zip(boxes.size, boxes.pos, boxes.yaw_rad, strict=True)):
        body.add(
            "geom",
            name=f"{prefix}{i:03d}",
            dclass=dclass,
            type="box",
            size=size.tolist(),
            pos=pos.tolist(),
            quat=[math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)],
            **extra,
        )


def scene_xml_path() -> Path:
    """The robot-independent scene ``models/scene.xml`` (floor, light, skybox, ``top`` camera)."""
    return models_dir() / SCENE_FILE


def wall_boxes(spec: ArenaSpec) -> Boxes:
    """The optional wall's segments: just outside the drawn fence line, ``WALL_GAP_M`` clear of it."""
    width_m = ring_width_m(spec)
    radius_m = spec.fence_radius_m + width_m / 2.0 + WALL_GAP_M + WALL_THICKNESS_M / 2.0
    return ring_boxes(spec.fence_center_xy_m, radius_m, WALL_THICKNESS_M, WALL_HEIGHT_M)


def build_arena(spec: ArenaSpec) -> mjcf.RootElement:
    """Build the arena MJCF for one scenario, with the robot at its start pose.

    Loads ``models/scene.xml`` and centres its floor, light and ``top`` camera on the fence
    (:func:`top_view`), sets the time step and offscreen size, adds the optional wall, and
    generates the robot of ``spec.robot`` into it (:func:`~geofence_mujoco.physics.robot.add_robot`)
    at ``(start_x_m, start_y_m, 0)`` with yaw ``start_heading_rad``, wheels and casters resting
    on the floor, so its free joint's ``qpos0`` is the start pose. The fence and orbit
    are not in the model: the renderers draw them (:mod:`geofence_mujoco.video.render`).

    Args:
        spec: The arena specification.

    Returns:
        The arena's root MJCF element (model name ``geofence_arena``); compile it with
        :func:`compile_physics` or ``mjcf.Physics.from_mjcf_model``.
    """
    view = top_view(spec)
    cx, cy = view.center_xy_m
    arena = mjcf.from_path(str(scene_xml_path()))
    arena.model = "geofence_arena"
    arena.option.timestep = spec.timestep_s
    arena.statistic.center = [cx, cy, 0.03]
    arena.statistic.extent = view.floor_half_size_m
    arena.visual.get_children("global").offwidth = spec.offscreen_width_px
    arena.visual.get_children("global").offheight = spec.offscreen_height_px
    arena.find("light", "top_light").pos = [cx, cy, view.height_m]
    floor = arena.find("geom", ARENA_NAMES.floor_geom)
    floor.pos = [cx, cy, 0.0]
    floor.size = [view.floor_half_size_m, view.floor_half_size_m, 0.05]
    arena.find("camera", ARENA_NAMES.top_camera).pos = [cx, cy, view.height_m]

    if spec.wall:
        arena.asset.add("material", name="wall", rgba=WALL_RGBA)
        wall_class = arena.default.add("default", dclass="wall")
        wall_class.geom.set_attributes(contype=1, conaffinity=1, group=1, condim=3)
        add_box_ring(arena.worldbody, ARENA_NAMES.wall_prefix, wall_boxes(spec), wall_class, "wall")

    half_yaw = spec.start_heading_rad / 2.0
    add_robot(
        arena,
        spec.robot,
        spec.preset,
        pos=(spec.start_x_m, spec.start_y_m, 0.0),
        quat=(math.cos(half_yaw), 0.0, 0.0, math.sin(half_yaw)),
    )
    return arena


def compile_physics(spec: ArenaSpec) -> mjcf.Physics:
    """Build the arena for ``spec`` and compile it into a dm_control ``Physics``.

    Args:
        spec: The arena specification.

    Returns:
        A ``Physics`` reset to the start pose (``qpos0``) with controls zero; dm_control has
        already run ``mj_forward``, so positions and sensors are valid before the first step.
    """
    return mjcf.Physics.from_mjcf_model(build_arena(spec))
