"""Offscreen MuJoCo rendering of a run's arena: quality presets, camera views, trail, compositing.

One :class:`SceneRenderer` per process owns a compiled arena, one EGL (or other
``MUJOCO_GL``) context with MuJoCo's offscreen buffer, and one ``MjvScene`` per camera view
of the video's layout. It renders the 3D part of a frame (every view, the robot's trail);
the HUD is drawn afterwards (:mod:`geofence_mujoco.video.hud`).

Fence and orbit. They are not part of the compiled model (it holds only what collides or
carries mass, so the physics step does not pay for them): every view adds them to its scene as
flat boxes (:func:`ring_pictures`) after ``mjv_updateScene``, like the trail.

Static background. The ``top`` camera is fixed and the floor, fence and orbit never move,
so on the CPU renderer (Mesa llvmpipe, where filling the textured floor costs most of a
frame) the background is rendered once with its depth, and each frame renders only the
robot and its trail and keeps, per pixel, whichever is nearer. With opaque geoms, no
multisampling, no shadows and no reflections this is exactly the full render (pixel for
pixel, checked in the tests); otherwise every frame is a full render.

``MUJOCO_GL`` defaults to ``egl`` (headless; set once, in the package ``__init__``); a user's
other choice is kept.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from typing import NamedTuple

import cv2
import mujoco
import numpy as np

from geofence_mujoco.config.schema import Scenario, VideoSpec
from geofence_mujoco.physics.arena import (
    FENCE_RGBA,
    ORBIT_RGBA,
    RING_HEIGHT_M,
    ArenaNames,
    ArenaSpec,
    Boxes,
    arena_names,
    ring_boxes,
    ring_width_m,
    top_view,
)
from geofence_mujoco.physics.backend import arena_spec
from geofence_mujoco.robots.presets import PRESETS


def camera_name(names: ArenaNames, camera: str) -> str:
    """The compiled name of the scenario camera ``camera`` (``top`` or ``track``)."""
    return {"top": names.top_camera, "track": names.track_camera}[camera]


MAX_SCENE_GEOMS = 4000
"""Capacity of each view's scene [geoms]: the arena (~20), both rings (240) plus the trail."""

TRAIL_WIDTH_FACTOR = 1.8
"""Trail ribbon width as a multiple of the drawn fence line width [-]: wider than the orbit line,
so a converged trail shows as a halo around it rather than disappearing under it."""

MIN_LINE_PX = 2.5
"""Narrowest fence and orbit line in a ``top`` view [px]. The arena's lines are 1 % of the
fence radius, about 3 px at 720 px but one aliased, chroma-blurred pixel in a 240 px video;
the renderer widens them (in the picture only) to stay solid lines."""

RING_PICTURE_THICKNESS_M = 0.1 * RING_HEIGHT_M
"""Thickness of the fence and orbit boxes in the ``top`` picture [m]. At the arena's 2 mm their
dark side faces, seen obliquely away from the image centre, speckle the lines with black
pixels; a tenth of it leaves them sub-pixel."""

RING_PICTURE_OVERLAP = 1.05
"""Factor on the ring boxes' tangential length in the picture [-]: neighbours overlap rather
than touch at one corner, where a dark pixel of an end face could show."""

TRAIL_HEIGHT_M = 0.5 * RING_PICTURE_THICKNESS_M
"""Thickness of the trail ribbon [m]: below the ring tops, so the rings stay on top."""

TRAIL_RGBA = (0.1, 0.45, 0.95, 1.0)
"""Trail colour (RGBA, opaque): blue, distinct from the red fence and green orbit."""

PIP_FRACTION = 0.24
"""Side of the picture-in-picture view as a fraction of the frame's [-]: in a 16:9 frame it
fits beside the fence of the ``top`` view."""

PIP_MARGIN_PX = 12
"""Gap between the picture-in-picture view and the frame's top-right corner [px]."""

PIP_BORDER_RGB = (240, 240, 240)

XRAY_GEOMS = ("shell_visual", "skirt_visual", "top_plate_visual")
"""The robot's body shell geoms, drawn see-through in the close-up
(``track``) view: the real Khepera IV hides its wheels under the shell, and the video should
show both of them turning."""

XRAY_ALPHA = 0.25
"""Opacity of the shell in the ``track`` view [-]."""

STATIC_GROUP = 5
"""Geom group the renderer moves the world's own geoms (floor, wall) into [-]."""

_VISIBLE_GROUPS = (0, 1, 2)
"""Geom groups MuJoCo shows by default; the arena puts every visible geom in one of them."""


class RenderQuality(NamedTuple):
    """Render settings of one ``video.quality`` preset.

    Attributes:
        offsamples: Multisamples of the offscreen buffer [-] (0: none).
        shadows: Shadow mapping (for the model's lights with ``castshadow``).
        shadowsize: Shadow-map side [px] (only with shadows).
        reflection: Floor reflections (the arena floor has reflectance 0, so moot today).
        skybox: Draw the skybox (never seen in the ``top`` view; behind the ``track`` one).
    """

    offsamples: int
    shadows: bool
    shadowsize: int
    reflection: bool
    skybox: bool


QUALITY = {
    "fast": RenderQuality(offsamples=0, shadows=False, shadowsize=0, reflection=False, skybox=True),
    "high": RenderQuality(offsamples=4, shadows=True, shadowsize=4096, reflection=True, skybox=True),
}
"""``fast``: what llvmpipe renders quickly (on Mesa's CPU renderer shadows and multisampling
dominate a frame's cost; docs/video.md). ``high``: 4x multisampling (smooth edges) and
shadow mapping for lights that cast shadows; several times slower on a CPU. The arena's one
light, straight down, casts none: forcing it to gave a washed-out floor and shadow acne on the
thin trail."""


def apply_quality(model: mujoco.MjModel, quality: RenderQuality) -> None:
    """Set the model-level render settings of ``quality`` (before any MjrContext is made)."""
    model.vis.quality.offsamples = quality.offsamples
    model.vis.quality.shadowsize = quality.shadowsize if quality.shadows else 0


def configure_scene(scene: mujoco.MjvScene, quality: RenderQuality) -> None:
    """Set the scene-level render flags of ``quality``."""
    flags = mujoco.mjtRndFlag
    scene.flags[flags.mjRND_SHADOW] = quality.shadows
    scene.flags[flags.mjRND_REFLECTION] = quality.reflection
    scene.flags[flags.mjRND_SKYBOX] = quality.skybox


def render_arena_spec(scenario: Scenario) -> ArenaSpec:
    """The arena of ``scenario`` for rendering: a kinematic robot without a speed limit gets its
    preset's actuator range (the actuators never run; the arena needs a finite one)."""
    robot = scenario.robot
    if not math.isfinite(robot.dimensions.wheel_speed_limit_mps):
        limit = max(PRESETS[robot.preset].wheel_speed_limit_mps, 2.0 * robot.speed)
        robot = dataclasses.replace(robot, wheel_speed_limit=limit)
        scenario = dataclasses.replace(scenario, robot=robot)
    return arena_spec(scenario)


class View(NamedTuple):
    """One camera view of a layout: which camera, where in the frame, how large [px]."""

    camera: str
    x: int
    y: int
    width: int
    height: int


def _even(value: float) -> int:
    return max(2, 2 * round(value / 2))


def layout_views(video: VideoSpec) -> list[View]:
    """The camera views of ``video.layout``, in drawing order.

    ``single``: ``video.camera`` over the whole frame. ``side_by_side``: ``top`` on the left
    half, ``track`` on the right. ``pip``: ``video.camera`` over the whole frame and the other
    camera as an inset at the top right, ``PIP_FRACTION`` of the frame's size.
    """
    w, h = video.width, video.height
    if video.layout == "side_by_side":
        half = w // 2
        return [View("top", 0, 0, half, h), View("track", half, 0, w - half, h)]
    main = View(video.camera, 0, 0, w, h)
    if video.layout == "single":
        return [main]
    other = "track" if video.camera == "top" else "top"
    pw, ph = _even(PIP_FRACTION * w), _even(PIP_FRACTION * h)
    return [main, View(other, w - pw - PIP_MARGIN_PX, PIP_MARGIN_PX, pw, ph)]


def top_camera_height_m(spec: ArenaSpec, aspect: float) -> float:
    """Height of the ``top`` camera that frames the fence in a view of ``aspect`` = w / h [m].

    The arena places it for the whole frame's aspect; a half-width (portrait) view needs it
    higher so the fence still fits horizontally.
    """
    view = top_view(spec)
    tan_half = math.tan(math.radians(view.fovy_deg) / 2.0)
    needed_m = view.height_m * tan_half * min(1.0, spec.aspect)
    return needed_m / (tan_half * min(1.0, aspect))


def trail_geometry(xy: np.ndarray, width_m: float, thickness_m: float) -> Boxes:
    """Boxes joining consecutive points of ``xy`` ((n, 2) [m]), lying on the floor.

    Each box's half-length is half its segment plus half the width, so bends show no gaps.
    """
    xy = np.asarray(xy, float).reshape(-1, 2)
    a, b = xy[:-1], xy[1:]
    delta = b - a
    length = np.hypot(delta[:, 0], delta[:, 1])
    n = len(length)
    size = np.empty((n, 3))
    size[:, 0] = 0.5 * length + 0.5 * width_m
    size[:, 1] = 0.5 * width_m
    size[:, 2] = 0.5 * thickness_m
    pos = np.empty((n, 3))
    pos[:, :2] = 0.5 * (a + b)
    pos[:, 2] = 0.5 * thickness_m
    return Boxes(size, pos, np.arctan2(delta[:, 1], delta[:, 0]))


def add_boxes(scene: mujoco.MjvScene, boxes: Boxes, count: int, rgba: np.ndarray) -> int:
    """Append the first ``count`` of ``boxes`` to ``scene`` after ``mjv_updateScene``.

    Keeps the newest boxes if the scene is nearly full (``scene.maxgeom`` is a hard limit:
    writing past it corrupts memory). Returns the number added.
    """
    room = scene.maxgeom - scene.ngeom
    start = max(0, count - room)
    box = mujoco.mjtGeom.mjGEOM_BOX
    c, s = np.cos(boxes.yaw_rad), np.sin(boxes.yaw_rad)
    mat = np.zeros((len(c), 9))
    mat[:, 0], mat[:, 1], mat[:, 3], mat[:, 4], mat[:, 8] = c, -s, s, c, 1.0
    for k in range(start, count):
        geom = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(geom, box, boxes.size[k], boxes.pos[k], mat[k], rgba)
        scene.ngeom += 1
    return count - start


def ring_pictures(
    spec: ArenaSpec, *, flat_half_width_m: float | None = None
) -> list[tuple[Boxes, np.ndarray]]:
    """The fence ring (and the orbit ring, unless ``spec.draw_orbit`` is false) as boxes to draw,
    each with its RGBA.

    Args:
        spec: The arena.
        flat_half_width_m: For the ``top`` picture: lines ``RING_PICTURE_THICKNESS_M`` thick, at
            least this radial half-width [m] and ``RING_PICTURE_OVERLAP`` longer. None: the
            arena's line (``ring_width_m``, ``RING_HEIGHT_M`` thick), for oblique views.
    """
    width_m = ring_width_m(spec)
    rings = [(spec.fence_center_xy_m, spec.fence_radius_m, FENCE_RGBA)]
    if spec.draw_orbit:
        rings.append((spec.orbit_center_xy_m, spec.orbit_radius_m, ORBIT_RGBA))
    pictures = []
    for center, radius, rgba in rings:
        boxes = ring_boxes(center, radius, width_m, RING_HEIGHT_M)
        if flat_half_width_m is not None:
            boxes.size[:, 0] = np.maximum(boxes.size[:, 0], flat_half_width_m)
            boxes.size[:, 1] *= RING_PICTURE_OVERLAP
            boxes.size[:, 2] = boxes.pos[:, 2] = 0.5 * RING_PICTURE_THICKNESS_M
        pictures.append((boxes, np.array(rgba, np.float32)))
    return pictures


def add_rings(scene: mujoco.MjvScene, pictures: list[tuple[Boxes, np.ndarray]]) -> None:
    """Append the :func:`ring_pictures` to ``scene`` (after ``mjv_updateScene``)."""
    for boxes, rgba in pictures:
        add_boxes(scene, boxes, len(boxes.yaw_rad), rgba)


def _geom_ids(model: mujoco.MjModel, names: tuple[str, ...]) -> frozenset[int]:
    ids = set()
    for name in names:
        with contextlib.suppress(KeyError):
            ids.add(model.geom(name).id)
    return frozenset(ids)


def _see_through(scene: mujoco.MjvScene, geom_ids: frozenset[int], alpha: float) -> None:
    """Make the scene's copies of the model geoms ``geom_ids`` translucent (this view only)."""
    geom_type = mujoco.mjtObj.mjOBJ_GEOM
    for k in range(scene.ngeom):
        geom = scene.geoms[k]
        if geom.objtype == geom_type and geom.objid in geom_ids:
            geom.rgba[3] = alpha


class _ViewTarget:
    """A view's scene, camera and (for the fixed ``top`` camera) its cached background."""

    def __init__(self, model: mujoco.MjModel, names: ArenaNames, view: View, quality: RenderQuality) -> None:
        self.view = view
        self.scene = mujoco.MjvScene(model, maxgeom=MAX_SCENE_GEOMS)
        configure_scene(self.scene, quality)
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.camera.fixedcamid = model.camera(camera_name(names, view.camera)).id
        self.rect = mujoco.MjrRect(0, 0, view.width, view.height)
        self.rgb = np.empty((view.height, view.width, 3), np.uint8)
        self.depth = np.empty((view.height, view.width), np.float32)
        self.background_rgb: np.ndarray | None = None
        self.background_depth: np.ndarray | None = None


class SceneRenderer:
    """Renders the 3D views of one scenario's video frames (one instance per process).

    Builds its own arena (``compile_physics(render_arena_spec(scenario))``) and GL context,
    so each worker process has its own; never share one across processes or threads.

    Args:
        scenario: The run's scenario (arena, ``video`` size, layout, quality).
        trail_xy: (n, 2) trail points of the whole run, oldest first [m].
        cache_background: Render the ``top`` view's static background once (see module
            docstring); ignored where it would change pixels.
    """

    def __init__(self, scenario: Scenario, trail_xy: np.ndarray, *, cache_background: bool = True) -> None:
        from geofence_mujoco.physics.arena import compile_physics

        video = scenario.video
        self.width, self.height = video.width, video.height
        self.quality = QUALITY[video.quality]
        spec = render_arena_spec(scenario)
        self._physics = compile_physics(spec)
        self.model = self._physics.model.ptr
        self.data = self._physics.data.ptr
        model = self.model
        apply_quality(model, self.quality)
        static = (model.geom_bodyid == 0) & np.isin(model.geom_group, _VISIBLE_GROUPS)
        model.geom_group[static] = STATIC_GROUP
        self.views = layout_views(video)
        self._names = names = arena_names(spec.preset)
        top_id = model.camera(names.top_camera).id
        self._line_m = ring_width_m(spec)
        for view in self.views:
            if view.camera == "top":
                height_m = top_camera_height_m(spec, view.width / view.height)
                model.cam_pos[top_id, 2] = height_m
                tan_half = math.tan(math.radians(model.cam_fovy[top_id]) / 2.0)
                m_per_px = 2.0 * height_m * tan_half / view.height
                self._line_m = max(self._line_m, MIN_LINE_PX * m_per_px)
        self._top_rings = ring_pictures(spec, flat_half_width_m=self._line_m / 2.0)
        self._oblique_rings = ring_pictures(spec)
        self._root_qpos = int(model.jnt_qposadr[model.joint(names.root_joint).id])
        self._qpos0 = model.qpos0.copy()
        self._full = mujoco.MjvOption()
        self._full.geomgroup[STATIC_GROUP] = 1
        self._static = mujoco.MjvOption()
        self._static.geomgroup[:] = 0
        self._static.geomgroup[STATIC_GROUP] = 1
        self._dynamic = mujoco.MjvOption()
        self._trail_width_m = TRAIL_WIDTH_FACTOR * self._line_m
        self.set_trail(trail_xy)
        self._trail_rgba = np.array(TRAIL_RGBA, np.float32)
        self._xray_ids = _geom_ids(model, XRAY_GEOMS)
        self.cache_background = cache_background and self._composite_exact()
        self._gl = mujoco.GLContext(model.vis.global_.offwidth, model.vis.global_.offheight)
        self._gl.make_current()
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._context)
        self._context.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._targets = [_ViewTarget(model, names, view, self.quality) for view in self.views]
        mujoco.mj_forward(model, self.data)
        if self.cache_background:
            for target in self._targets:
                if target.view.camera == "top":
                    self._render_background(target)

    def _composite_exact(self) -> bool:
        """Whether background + foreground compositing equals a full render here."""
        q = self.quality
        if q.offsamples or q.shadows or q.reflection:
            return False
        model = self.model
        moving = model.geom_bodyid != 0
        rgba = model.geom_rgba[moving].copy()
        matid = model.geom_matid[moving]
        rgba[matid >= 0] = model.mat_rgba[matid[matid >= 0]]
        return bool(np.all(rgba[:, 3] == 1.0)) and TRAIL_RGBA[3] == 1.0

    def set_trail(self, trail_xy: np.ndarray) -> None:
        """Use ``trail_xy`` ((n, 2) [m], oldest first) as the trail (an episode's path grows)."""
        self._trail_xy = np.asarray(trail_xy, float).reshape(-1, 2)
        self._trail = trail_geometry(self._trail_xy, self._trail_width_m, TRAIL_HEIGHT_M)

    def set_qpos(self, qpos: np.ndarray) -> None:
        """Place the arena at ``qpos`` (a physics run's recorded state) and run ``mj_forward``."""
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.data)

    def set_pose(self, x_m: float, y_m: float, heading_rad: float) -> None:
        """Place the robot at a planar pose (kinematic runs) and run ``mj_forward``.

        The free joint gets (x, y, its start height) and a yaw-only quaternion; wheels keep
        their initial angles.
        """
        q = self._qpos0.copy()
        a = self._root_qpos
        q[a : a + 2] = (x_m, y_m)
        q[a + 3 : a + 7] = (math.cos(heading_rad / 2.0), 0.0, 0.0, math.sin(heading_rad / 2.0))
        self.set_qpos(q)

    def render(self, trail_count: int, position_xy: tuple[float, float], out: np.ndarray) -> np.ndarray:
        """Render every view into ``out`` ((height, width, 3) RGB uint8) and return it.

        Args:
            trail_count: Trail points reached so far (a prefix of the run's ``trail_xy``).
            position_xy: The robot's current position [m]; the trail is drawn up to it.
            out: Destination frame; fully overwritten.
        """
        count = max(0, min(trail_count, len(self._trail_xy)) - 1)
        link = None
        if trail_count >= 1:
            ends = np.array([self._trail_xy[count], position_xy], float)
            link = trail_geometry(ends, self._trail_width_m, TRAIL_HEIGHT_M)
        self._gl.make_current()
        for target in self._targets:
            view = target.view
            cached = target.background_rgb is not None
            option = self._dynamic if cached else self._full
            mujoco.mjv_updateScene(
                self.model, self.data, option, None, target.camera, mujoco.mjtCatBit.mjCAT_ALL, target.scene
            )
            if view.camera != "top":
                _see_through(target.scene, self._xray_ids, XRAY_ALPHA)
                add_rings(target.scene, self._oblique_rings)
            elif not cached:
                add_rings(target.scene, self._top_rings)
            add_boxes(target.scene, self._trail, count, self._trail_rgba)
            if link is not None:
                add_boxes(target.scene, link, 1, self._trail_rgba)
            dest = out[view.y : view.y + view.height, view.x : view.x + view.width]
            if cached:
                self._render_foreground(target, dest)
            else:
                mujoco.mjr_render(target.rect, target.scene, self._context)
                mujoco.mjr_readPixels(target.rgb, None, target.rect, self._context)
                np.copyto(dest, target.rgb[::-1])
            if view.width < self.width and view.x > 0 and view.height < self.height:
                cv2.rectangle(
                    out,
                    (view.x - 1, view.y - 1),
                    (view.x + view.width, view.y + view.height),
                    PIP_BORDER_RGB,
                    1,
                )
        return out

    def _render_background(self, target: _ViewTarget) -> None:
        mujoco.mjv_updateScene(
            self.model, self.data, self._static, None, target.camera, mujoco.mjtCatBit.mjCAT_ALL, target.scene
        )
        add_rings(target.scene, self._top_rings)
        mujoco.mjr_render(target.rect, target.scene, self._context)
        mujoco.mjr_readPixels(target.rgb, target.depth, target.rect, self._context)
        target.background_rgb = target.rgb.copy()
        target.background_depth = target.depth.copy()

    def _render_foreground(self, target: _ViewTarget, dest: np.ndarray) -> None:
        flags = target.scene.flags
        skybox = flags[mujoco.mjtRndFlag.mjRND_SKYBOX]
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = 0
        mujoco.mjr_render(target.rect, target.scene, self._context)
        flags[mujoco.mjtRndFlag.mjRND_SKYBOX] = skybox
        mujoco.mjr_readPixels(target.rgb, target.depth, target.rect, self._context)
        nearer = np.greater(target.depth, target.background_depth).view(np.uint8)
        work = target.background_rgb.copy()
        cv2.copyTo(target.rgb, nearer, work)
        np.copyto(dest, work[::-1])

    def close(self) -> None:
        """Free the GL resources (also done when the object is collected)."""
        if self._context is not None:
            self._gl.make_current()
            self._context.free()
            self._context = None
        if self._gl is not None:
            self._gl.free()
            self._gl = None

    def __del__(self) -> None:
        # Runs late, maybe during interpreter shutdown when module globals are already None:
        # a closed renderer touches nothing, and an open one is freed with builtins only.
        if getattr(self, "_context", None) is None and getattr(self, "_gl", None) is None:
            return
        try:  # noqa: SIM105 (contextlib may be gone at shutdown)
            self.close()
        except Exception:
            pass
