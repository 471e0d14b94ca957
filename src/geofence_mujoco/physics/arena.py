"""The per-scenario MuJoCo arena: floor, geofence and orbit markings, cameras and the robot.

An :class:`ArenaSpec` holds everything the arena depends on; :func:`build_arena` turns it into a
dm_control MJCF tree with the Khepera IV attached at its start pose, and :func:`compile_physics`
compiles that tree. The geofence (red) and desired orbit (green) are rings of thin boxes lying on
the floor with collisions disabled, so they show in every camera but never touch the dynamics;
the optional wall is the only marking that collides.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import NamedTuple

from dm_control import mjcf

from geofence_mujoco.physics.robot import (
    BODY_RADIUS_M,
    DEFAULT_WHEEL_SPEED_LIMIT_MPS,
    MODEL_NAME,
    Khepera4,
)

RING_SEGMENTS = 120
"""Boxes per ring. Chosen: the chord deviates from the circle by 0.034 % of the radius."""

RING_HEIGHT_M = 0.002
"""Thickness of the ring boxes [m]; thin, so they read as lines painted on the floor."""

RING_WIDTH_FRACTION = 0.01
"""Ring line width as a fraction of the fence radius; about 3 px in the 720 px ``top`` view."""

RING_MIN_WIDTH_M = 0.008
"""Lower bound of the ring line width [m], so small arenas still show a visible line."""

WALL_HEIGHT_M = 0.03
"""Height of the optional wall [m]: under the robot's top (0.0577 m), over its shell's underside."""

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
    fence_ring_prefix: str
    orbit_ring_prefix: str
    wall_prefix: str


_P = MODEL_NAME + "/"

ARENA_NAMES = ArenaNames(
    root_joint=_P + "root/",
    robot_body=_P + MODEL_NAME,
    left_actuator=_P + "left_wheel",
    right_actuator=_P + "right_wheel",
    left_wheel_joint=_P + "left_wheel_joint",
    right_wheel_joint=_P + "right_wheel_joint",
    pose_site=_P + "pose",
    left_wheel_vel_sensor=_P + "left_wheel_vel",
    right_wheel_vel_sensor=_P + "right_wheel_vel",
    pose_pos_sensor=_P + "pose_pos",
    pose_quat_sensor=_P + "pose_quat",
    top_camera="top",
    track_camera=_P + "track",
    floor_geom="floor",
    fence_ring_prefix="fence_ring_",
    orbit_ring_prefix="orbit_ring_",
    wall_prefix="fence_wall_",
)
"""Names in a compiled arena. Ring geoms are ``<prefix>000`` .. ``<prefix>119``."""


def _real(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    result = float(value)
    if not math.isfinite(result):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return result


def _positive(name: str, value: object) -> float:
    result = _real(name, value)
    if result <= 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return result


def _xy(name: str, value: object) -> tuple[float, float]:
    if isinstance(value, str) or not hasattr(value, "__len__") or len(value) != 2:
        raise ValueError(f"{name} must be a pair (x, y) of numbers in metres, got {value!r}")
    return (_real(f"{name}[0]", value[0]), _real(f"{name}[1]", value[1]))


def _pixels(name: str, value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or not 16 <= value <= 8192:
        raise ValueError(f"{name} must be an integer number of pixels in [16, 8192], got {value!r}")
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
        wheel_speed_limit_mps: Per-wheel speed limit [m/s] enforced by the actuators' ctrlrange.
        timestep_s: Physics time step [s], in (0, 0.01].
        offscreen_width_px: Offscreen render buffer width [px].
        offscreen_height_px: Offscreen render buffer height [px].
        wall: Add a low physical wall just outside the fence (the only marking that collides).
        draw_orbit: Draw the desired orbit ring.

    Raises:
        ValueError: Naming the offending field, if a value is of the wrong type or out of range.
    """

    fence_center_xy_m: tuple[float, float]
    fence_radius_m: float
    orbit_center_xy_m: tuple[float, float]
    orbit_radius_m: float
    start_x_m: float
    start_y_m: float
    start_heading_rad: float
    wheel_speed_limit_mps: float = DEFAULT_WHEEL_SPEED_LIMIT_MPS
    timestep_s: float = 0.002
    offscreen_width_px: int = 1280
    offscreen_height_px: int = 720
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
            "wheel_speed_limit_mps": _positive("wheel_speed_limit_mps", self.wheel_speed_limit_mps),
            "timestep_s": _positive("timestep_s", self.timestep_s),
            "offscreen_width_px": _pixels("offscreen_width_px", self.offscreen_width_px),
            "offscreen_height_px": _pixels("offscreen_height_px", self.offscreen_height_px),
        }
        if checked["timestep_s"] > 0.01:
            raise ValueError(f"timestep_s must be in (0, 0.01] s, got {self.timestep_s!r}")
        for name in ("wall", "draw_orbit"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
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
    start_offset_m = math.hypot(spec.start_x_m - cx, spec.start_y_m - cy) + BODY_RADIUS_M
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


def _add_ring(
    body: mjcf.Element,
    prefix: str,
    center_xy_m: tuple[float, float],
    radius_m: float,
    width_m: float,
    height_m: float,
    dclass: mjcf.Element,
    material: str,
) -> None:
    """Lay ``RING_SEGMENTS`` boxes tangentially around a circle, centred on it radially."""
    step = 2.0 * math.pi / RING_SEGMENTS
    half_length_m = (radius_m + width_m / 2.0) * math.tan(step / 2.0)
    for i in range(RING_SEGMENTS):
        angle = i * step
        body.add(
            "geom",
            name=f"{prefix}{i:03d}",
            dclass=dclass,
            type="box",
            size=[width_m / 2.0, half_length_m, height_m / 2.0],
            pos=[
                center_xy_m[0] + radius_m * math.cos(angle),
                center_xy_m[1] + radius_m * math.sin(angle),
                height_m / 2.0,
            ],
            quat=[math.cos(angle / 2.0), 0.0, 0.0, math.sin(angle / 2.0)],
            material=material,
        )


def build_arena(spec: ArenaSpec) -> mjcf.RootElement:
    """Build the arena MJCF for one scenario, with the Khepera IV at its start pose.

    The robot is attached through an attachment frame (body ``khepera4/``) placed at
    ``(start_x_m, start_y_m, 0)`` with yaw ``start_heading_rad``, wheels and casters resting on
    the floor, and given a free joint (``ARENA_NAMES.root_joint``) so ``qpos0`` is the start pose.

    Args:
        spec: The arena specification.

    Returns:
        The arena's root MJCF element (model name ``geofence_arena``); compile it with
        :func:`compile_physics` or ``mjcf.Physics.from_mjcf_model``.
    """
    view = top_view(spec)
    cx, cy = view.center_xy_m
    arena = mjcf.RootElement(model="geofence_arena")
    arena.compiler.angle = "radian"
    arena.option.timestep = spec.timestep_s
    arena.option.integrator = "implicitfast"
    arena.statistic.center = [cx, cy, 0.03]
    arena.statistic.extent = view.floor_half_size_m

    visual = arena.visual
    visual.get_children("global").offwidth = spec.offscreen_width_px
    visual.get_children("global").offheight = spec.offscreen_height_px
    visual.quality.shadowsize = 0
    visual.headlight.diffuse = [0.6, 0.6, 0.6]
    visual.headlight.ambient = [0.3, 0.3, 0.3]
    visual.headlight.specular = [0.0, 0.0, 0.0]

    arena.asset.add(
        "texture",
        name="skybox",
        type="skybox",
        builtin="gradient",
        rgb1=[0.3, 0.5, 0.7],
        rgb2=[0.0, 0.0, 0.0],
        width=512,
        height=3072,
    )
    arena.asset.add(
        "texture",
        name="grid",
        type="2d",
        builtin="checker",
        mark="edge",
        rgb1=[0.82, 0.82, 0.80],
        rgb2=[0.74, 0.74, 0.72],
        markrgb=[0.55, 0.55, 0.55],
        width=300,
        height=300,
    )
    arena.asset.add("material", name="grid", texture="grid", texuniform=True, texrepeat=[2, 2], reflectance=0)
    arena.asset.add("material", name="fence", rgba=FENCE_RGBA)
    arena.asset.add("material", name="orbit", rgba=ORBIT_RGBA)
    arena.asset.add("material", name="wall", rgba=WALL_RGBA)

    marking = arena.default.add("default", dclass="marking")
    marking.geom.set_attributes(contype=0, conaffinity=0, group=2, density=0)
    wall_class = arena.default.add("default", dclass="wall")
    wall_class.geom.set_attributes(contype=1, conaffinity=1, group=1, condim=3)

    world = arena.worldbody
    world.add(
        "light",
        name="top_light",
        pos=[cx, cy, view.height_m],
        dir=[0.0, 0.0, -1.0],
        directional=True,
        castshadow=False,
    )
    world.add(
        "geom",
        name=ARENA_NAMES.floor_geom,
        type="plane",
        pos=[cx, cy, 0.0],
        size=[view.floor_half_size_m, view.floor_half_size_m, 0.05],
        material="grid",
        condim=3,
    )
    world.add(
        "camera",
        name=ARENA_NAMES.top_camera,
        mode="fixed",
        pos=[cx, cy, view.height_m],
        xyaxes=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0],
        fovy=view.fovy_deg,
    )

    width_m = ring_width_m(spec)
    _add_ring(
        world,
        ARENA_NAMES.fence_ring_prefix,
        spec.fence_center_xy_m,
        spec.fence_radius_m,
        width_m,
        RING_HEIGHT_M,
        marking,
        "fence",
    )
    if spec.draw_orbit:
        _add_ring(
            world,
            ARENA_NAMES.orbit_ring_prefix,
            spec.orbit_center_xy_m,
            spec.orbit_radius_m,
            width_m,
            RING_HEIGHT_M,
            marking,
            "orbit",
        )
    if spec.wall:
        _add_ring(
            world,
            ARENA_NAMES.wall_prefix,
            spec.fence_center_xy_m,
            spec.fence_radius_m + width_m / 2.0 + WALL_GAP_M + WALL_THICKNESS_M / 2.0,
            WALL_THICKNESS_M,
            WALL_HEIGHT_M,
            wall_class,
            "wall",
        )

    robot = Khepera4(wheel_speed_limit_mps=spec.wheel_speed_limit_mps)
    frame = arena.attach(robot.mjcf_model)
    half_yaw = spec.start_heading_rad / 2.0
    frame.pos = [spec.start_x_m, spec.start_y_m, 0.0]
    frame.quat = [math.cos(half_yaw), 0.0, 0.0, math.sin(half_yaw)]
    frame.add("freejoint", name="root")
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
