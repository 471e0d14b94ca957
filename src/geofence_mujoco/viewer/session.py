"""``geofence-mujoco view``: the closed loop live in MuJoCo's interactive (passive) viewer.

The viewer runs :class:`~geofence_mujoco.loop.closed_loop.ClosedLoop`, the loop of ``run``
(law, wheel mapping, saturation, noise, robust layer), one control period at a time on the
physics backend, paced to real time times the speed factor. The fence and the orbit (the
video's colours; not part of the physics model) and the trail go into the viewer's
``user_scn``, the trail in the video's trail colour; a text overlay shows the HUD quantities of the video plus
|E| / delta_T and the keys. The mouse works as in MuJoCo's own viewer (camera, double-click
to select and follow a body, Ctrl+drag to perturb).

Keys are handled by pure functions (:func:`handle_key`) on a frozen :class:`ViewState`, so
they are testable without a display; GLFW calls the key callback on the viewer's render
thread, which only queues the key for the loop thread.

Headless (``--screenshot PNG --duration S``): S seconds of simulated time as fast as the
machine allows, then the last frame. The passive viewer gives no access to its window's
pixels, so the frame is rendered offscreen after the window has closed, from the same
model, data, camera, trail and overlay text.

Teardown: an interpreter that exits while the passive viewer's thread is still tearing its
window down segfaults. :func:`run_viewer` joins that thread after closing the viewer, and
the command ends with :func:`exit_now` (``os._exit`` with the computed code) as well.
"""

from __future__ import annotations

import dataclasses
import math
import os
import queue
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import (
    ConfigError,
    InfeasibleStartError,
    OutputError,
    SimulationError,
    UsageError,
    one_line,
)
from geofence_mujoco.runs.output import check_creatable

LAWS = ("mobius", "baseline")
"""The laws B switches between."""

SPEED_MIN = 1.0 / 16.0
SPEED_MAX = 16.0
"""Range of the speed factor (simulated seconds per wall-clock second) [-]."""
SPEED_STEP = 2.0
"""Factor one press of + or - changes the speed by [-]."""

FRAME_RATE_HZ = 60.0
"""Viewer updates (``sync``) per wall-clock second [1/s]."""
MAX_FRAME_GAP_S = 0.1
"""Longest wall-clock gap one frame catches up on [s]: after a stall the loop slows down
instead of racing through the backlog."""
HEADLESS_FRAME_S = 0.5
"""Simulated time between viewer updates in headless mode [s]. Each update waits for the
viewer to draw a frame (``set_texts`` blocks until then: 0.11 s per call measured under Xvfb
with Mesa llvmpipe), so headless mode updates seldom."""

PUSH_FORCE_N = 15.0
"""Lateral force of a push (P) [N]. Measured on khepera_experiment, pushed outward at t = 20 s:
|E| / delta_T rises from 0.11 to 0.50 and the robot returns to the orbit inside the fence;
25 N for the same time breaches it, 40 N throws the robot off."""
PUSH_DURATION_S = 0.1
"""How long a push acts [s] (impulse 1.5 N s on the 0.54 kg robot)."""

TRAIL_SPACING_M = 0.01
"""A trail point is kept when the robot has moved this far from the last one [m]."""
CAMERA_ELEVATION_DEG = -65.0
"""Initial camera elevation: oblique, so the robot reads as a body, the fence as a ring."""
CAMERA_AZIMUTH_DEG = 90.0
"""Initial camera azimuth: +x to the right, +y away from the viewer, as in the video."""

KEYS_HELP = (
    ("space", "pause / resume"),
    ("R", "restart"),
    ("+ / -", "speed x2 / /2"),
    ("B", "switch law (restarts)"),
    ("P", "push the robot sideways"),
)
"""The keys as the overlay lists them."""


class Action(Enum):
    """What a key asks of the session beyond the state change."""

    NONE = "none"
    RESTART = "restart"
    PUSH = "push"


@dataclass(frozen=True)
class ViewState:
    """The user's choices: pause, speed factor and law.

    Raises:
        ConfigError: speed outside [SPEED_MIN, SPEED_MAX] or an unknown law.
    """

    law: str = "mobius"
    speed: float = 1.0
    paused: bool = False

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ConfigError("controller.law", self.law, f"must be one of {', '.join(LAWS)}")
        if not (isinstance(self.speed, int | float) and SPEED_MIN <= self.speed <= SPEED_MAX):
            raise ConfigError("--speed", self.speed, f"must be a number in [{SPEED_MIN:g}, {SPEED_MAX:g}]")


def _keys() -> dict[int, str]:
    import glfw

    return {
        glfw.KEY_SPACE: "pause",
        glfw.KEY_R: "restart",
        glfw.KEY_EQUAL: "faster",  # the + key of most layouts (GLFW reports the unshifted key)
        glfw.KEY_KP_ADD: "faster",
        glfw.KEY_MINUS: "slower",
        glfw.KEY_KP_SUBTRACT: "slower",
        glfw.KEY_B: "law",
        glfw.KEY_P: "push",
    }


def handle_key(state: ViewState, keycode: int) -> tuple[ViewState, Action]:
    """The new state and the action for a GLFW key code; unknown keys change nothing."""
    name = _keys().get(keycode)
    if name == "pause":
        return dataclasses.replace(state, paused=not state.paused), Action.NONE
    if name == "restart":
        return state, Action.RESTART
    if name in ("faster", "slower"):
        factor = SPEED_STEP if name == "faster" else 1.0 / SPEED_STEP
        speed = min(SPEED_MAX, max(SPEED_MIN, state.speed * factor))
        return dataclasses.replace(state, speed=speed), Action.NONE
    if name == "law":
        other = LAWS[(LAWS.index(state.law) + 1) % len(LAWS)]
        return dataclasses.replace(state, law=other), Action.RESTART
    if name == "push":
        return state, Action.PUSH
    return state, Action.NONE


def push_force(
    x_m: float, y_m: float, heading_rad: float, orbit_center_xy_m: tuple[float, float]
) -> tuple[float, float]:
    """World (fx, fy) of a push [N]: across the heading, on the side away from the orbit's
    centre, so it drives the robot towards the fence."""
    fx, fy = -math.sin(heading_rad), math.cos(heading_rad)
    if fx * (x_m - orbit_center_xy_m[0]) + fy * (y_m - orbit_center_xy_m[1]) < 0.0:
        fx, fy = -fx, -fy
    return PUSH_FORCE_N * fx, PUSH_FORCE_N * fy


def steps_due(budget_s: float, dt_s: float) -> tuple[int, float]:
    """Control steps of ``dt_s`` that fit into ``budget_s`` of simulated time, and the rest [s]."""
    steps = max(0, math.floor(budget_s / dt_s + 1e-9))
    return steps, budget_s - steps * dt_s


def overlay_lines(title: str, row: dict[str, float], state: ViewState, note: str = "") -> list[str]:
    """The overlay's status text: the video's HUD lines, |E| / delta_T, speed and pause.

    Args:
        title: first line (scenario and law).
        row: one derived log row (``runlog.CSV_COLUMNS`` as floats).
        state: pause and speed.
        note: an extra last line (end of the scenario, an error), if any.
    """
    from geofence_mujoco.video.hud import format_hud, hud_values

    lines = format_hud(title, hud_values({k: np.array([v]) for k, v in row.items()}, 0))
    lines.insert(4, f"|E| / delta_T = {row['E_abs'] / row['delta_T']:.3f}")
    lines.append(f"speed x{state.speed:g}" + ("  PAUSED" if state.paused else ""))
    if note:
        lines.append(note)
    return lines


class ViewSession:
    """One scenario's closed loop for the viewer: restartable, law-switchable, pushable.

    The viewer is bound to one ``MjData``; a restart builds a fresh plant and copies its
    state into that same ``MjData`` (``data``), which the new plant then drives.

    Args:
        path: the scenario file.
        overrides: ``--set`` values.

    Raises:
        ConfigError: invalid scenario, or a backend other than physics.
        InfeasibleStartError: the start is infeasible for the scenario's own law.
    """

    def __init__(self, path: Path, overrides: list[str]) -> None:
        self.scenarios = {law: load_scenario(path, [*overrides, f"controller.law={law}"]) for law in LAWS}
        base = load_scenario(path, overrides)
        if base.backend != "physics":
            raise ConfigError(
                "backend",
                base.backend,
                "view shows the MuJoCo arena: use backend: physics (--set backend=physics), or "
                "'geofence-mujoco run' for a video of the kinematic backend",
            )
        self.data = None
        self.restart(base.controller.law)

    @property
    def scenario(self) -> Scenario:
        """The scenario of the current law."""
        return self.scenarios[self.law_name]

    def restart(self, law: str) -> None:
        """Start the loop of ``law`` afresh from the scenario's start.

        Raises:
            InfeasibleStartError: the start is infeasible for ``law`` (nothing changes).
        """
        import mujoco

        from geofence_mujoco.loop.assembly import build_loop, check_start, make_law, robust_setup
        from geofence_mujoco.physics.backend import PhysicsPlant

        scenario = self.scenarios[law]
        setup = robust_setup(scenario)
        law_obj = make_law(scenario, setup)
        prealign = check_start(scenario, law_obj)
        plant = PhysicsPlant(scenario)
        if self.data is None:
            self.model, self.data = plant.model, plant.data
        else:
            mujoco.mj_copyData(self.data, self.model, plant.data)
            plant.data = self.data
        self.law_name, self.setup, self.law, self.plant = law, setup, law_obj, plant
        self._body = self.model.body(plant.names.robot_body).id
        self.loop = build_loop(
            scenario, plant, law=law_obj, setup=setup, prealign=prealign, on_step=self._apply_push
        )
        self.error: str | None = None
        """What stopped the loop (a simulation error), shown in the overlay."""
        self.notice = ""
        """A message that does not stop the loop (a refused law switch), shown in the overlay."""
        self.pushes_s: list[float] = []
        self._push_until_s = -math.inf
        self.last_row: dict[str, float] | None = None
        x, y, _ = plant.pose()
        self.trail_xy: list[tuple[float, float]] = [(x, y)]

    @property
    def t_s(self) -> float:
        """Simulated time of the next step [s]."""
        return self.loop.step_index * self.loop.dt_s

    @property
    def running(self) -> bool:
        """Whether the loop can step (not at the end, no error)."""
        return self.error is None and not self.loop.done

    def push(self) -> None:
        """Start a push of ``PUSH_DURATION_S`` at the current time."""
        self.pushes_s.append(self.t_s)
        self._push_until_s = self.t_s + PUSH_DURATION_S

    def _apply_push(self, _step: int, t_s: float) -> None:
        """``on_step`` of the loop: set or clear the push force before the plant advances.

        The viewer's ``sync`` clears ``xfrc_applied`` (and applies mouse perturbations), so
        the force is written before every step it acts on and cleared once after.
        """
        force = self.data.xfrc_applied[self._body]
        if t_s < self._push_until_s - 1e-9:
            x, y, heading = self.plant.pose()
            force[:2] = push_force(x, y, heading, self.scenario.geometry.orbit.center)
            force[2:] = 0.0
        elif t_s - self.loop.dt_s < self._push_until_s - 1e-9:
            force[:] = 0.0

    def step(self, count: int) -> None:
        """Advance up to ``count`` control steps; an error stops the loop and is kept."""
        from geofence_mujoco.loop.closed_loop import LoopResult
        from geofence_mujoco.runs.runlog import derive_columns

        row = None
        try:
            for _ in range(count):
                if not self.running:
                    break
                row = self.loop.step()
                x, y = row.x, row.y
                lx, ly = self.trail_xy[-1]
                if math.hypot(x - lx, y - ly) >= TRAIL_SPACING_M:
                    self.trail_xy.append((x, y))
        except SimulationError as err:
            self.error = str(err)
        if row is not None:
            one = LoopResult({name: np.array([v], float) for name, v in row._asdict().items()}, 0, 0)
            self.last_row = {k: float(v[0]) for k, v in derive_columns(self.scenario, self.law, one).items()}

    def title(self) -> str:
        """The overlay's first line."""
        from geofence_mujoco.video.hud import hud_title

        return hud_title(self.scenario)

    def status_note(self) -> str:
        """The overlay's last line: an error, the end of the scenario, a notice, or nothing."""
        if self.error:
            return one_line(f"simulation error: {self.error}", 120)
        if self.loop.done:
            return f"end of the scenario ({self.scenario.duration:g} s): R restarts"
        return self.notice

    def finish(self):
        """The current run as a :class:`~geofence_mujoco.runs.runner.Simulation` (log, summary, exit code)."""
        from geofence_mujoco.runs.runner import finish_simulation

        loop = self.loop.result()
        if len(loop.columns["t"]) == 0:
            raise SimulationError("the viewer closed before the first control step")
        view = {"pushes_s": self.pushes_s, "push_force_n": PUSH_FORCE_N, "push_duration_s": PUSH_DURATION_S}
        return finish_simulation(
            self.scenario,
            self.law,
            self.setup,
            loop,
            list(self.plant.warnings),
            self.error,
            view=view,
        )


def check_screenshot_path(path: Path) -> Path:
    """A ``--screenshot`` path that may be written: ends in .png, is a regular file or new.

    Raises:
        OutputError: another suffix, an existing folder or link, or an unwritable place.
    """
    text = os.fspath(path)
    path = Path(text)
    if path.suffix.lower() != ".png" or "\0" in text:
        raise OutputError("--screenshot", text, "must be a file path ending in .png")
    if path.is_symlink() or (path.exists() and not path.is_file()):
        raise OutputError("--screenshot", text, "exists and is not a regular file; give a file name")
    check_creatable(path.parent, "--screenshot", text)
    return path


def check_display() -> None:
    """Refuse (exit 2) when GLFW cannot open an OpenGL window here.

    The passive viewer would otherwise wait forever for a window its thread failed to make.

    Raises:
        UsageError: no display, or no OpenGL on it.
    """
    import warnings

    import glfw

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # GLFW's own warning says the same less clearly
        ok = bool(glfw.init())
        if ok:
            glfw.window_hint(glfw.VISIBLE, glfw.FALSE)
            window = glfw.create_window(16, 16, "probe", None, None)
            ok = bool(window)
            if window:
                glfw.destroy_window(window)
            glfw.default_window_hints()
    if not ok:
        shown = os.environ.get("DISPLAY") or "not set"
        raise UsageError(
            f"geofence-mujoco view: no display could be opened (DISPLAY {shown}); use "
            "'geofence-mujoco run SCENARIO.yaml' for an MP4, or run the viewer under "
            "'xvfb-run -a geofence-mujoco view ...'"
        )


VIEWER_OPENED = False
"""Set once the passive viewer has been launched in this process (see :func:`exit_now`)."""

VIEWER_JOIN_TIMEOUT_S = 10.0
"""Longest wait for the viewer's thread to finish after ``close`` [s]."""


def exit_now(code: int) -> None:
    """End the process with ``code`` after flushing, skipping the interpreter's teardown.

    Measured here (mujoco 4.0.1, Xvfb, Mesa llvmpipe): a script that exits right after
    ``viewer.close()`` ends with status 139 (segfault) instead of its code (2 runs of 2); with
    the viewer's thread joined first it returns its code (4 of 4), and so with ``os._exit``
    after flushing (2 of 2)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _draw_rings(scene, scenario: Scenario) -> None:
    """Append the fence and orbit rings (as the video's oblique views draw them) to ``scene``."""
    from geofence_mujoco.physics.backend import arena_spec
    from geofence_mujoco.video.render import add_rings, ring_pictures

    add_rings(scene, ring_pictures(arena_spec(scenario)))


def _draw_trail(scene, trail_xy: list[tuple[float, float]], width_m: float, start: int) -> int:
    """Append the trail segments from point ``start`` on to ``scene``; returns the points drawn."""
    from geofence_mujoco.physics.arena import RING_HEIGHT_M
    from geofence_mujoco.video.render import TRAIL_RGBA, add_boxes, trail_geometry

    points = np.asarray(trail_xy[max(start - 1, 0) :], float)
    if len(points) >= 2:
        # half the ring boxes' height: above the floor, under the fence and orbit tops
        geometry = trail_geometry(points, width_m, 0.5 * RING_HEIGHT_M)
        add_boxes(scene, geometry, len(points) - 1, np.array(TRAIL_RGBA, np.float32))
    return len(trail_xy)


def _texts(session: ViewSession, state: ViewState) -> list[tuple[str, str, str]]:
    """(grid position, left column, right column) of the overlay."""
    lines = [session.title(), f"t = {session.t_s:.2f} s"]
    if session.last_row is not None:
        lines = overlay_lines(session.title(), session.last_row, state, session.status_note())
    keys = "\n".join(k for k, _ in KEYS_HELP)
    meanings = "\n".join(m for _, m in KEYS_HELP)
    return [("top_left", "\n".join(lines), ""), ("bottom_left", keys, meanings)]


def _set_texts(viewer, texts: list[tuple[str, str, str]]) -> None:
    import mujoco

    grid = {"top_left": mujoco.mjtGridPos.mjGRID_TOPLEFT, "bottom_left": mujoco.mjtGridPos.mjGRID_BOTTOMLEFT}
    viewer.set_texts([(mujoco.mjtFont.mjFONT_NORMAL, grid[g], a, b) for g, a, b in texts])


def _place_camera(camera, scenario: Scenario) -> None:
    """Look at the fence from above, obliquely, far enough to see all of it."""
    import mujoco

    from geofence_mujoco.physics.arena import top_view
    from geofence_mujoco.physics.backend import arena_spec

    view = top_view(arena_spec(scenario))
    camera.type = mujoco.mjtCamera.mjCAMERA_FREE
    camera.lookat[:] = (*view.center_xy_m, 0.0)
    camera.distance = view.height_m
    camera.elevation = CAMERA_ELEVATION_DEG
    camera.azimuth = CAMERA_AZIMUTH_DEG


def _render_screenshot(session: ViewSession, camera, option, texts, path: Path) -> None:
    """Render the viewer's scene offscreen (same model, data, camera, trail, text) to ``path``."""
    import cv2
    import mujoco

    from geofence_mujoco.errors import RenderError

    model, data = session.model, session.data
    width, height = model.vis.global_.offwidth, model.vis.global_.offheight
    try:
        gl = mujoco.GLContext(width, height)
        gl.make_current()
        context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_150)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, context)
        scene = mujoco.MjvScene(model, maxgeom=10000 + len(session.trail_xy))
        mujoco.mjv_updateScene(
            model, data, option, mujoco.MjvPerturb(), camera, mujoco.mjtCatBit.mjCAT_ALL, scene
        )
        _draw_rings(scene, session.scenario)
        _draw_trail(scene, session.trail_xy, _trail_width_m(session.scenario), 0)
        rect = mujoco.MjrRect(0, 0, width, height)
        mujoco.mjr_render(rect, scene, context)
        grid = {
            "top_left": mujoco.mjtGridPos.mjGRID_TOPLEFT,
            "bottom_left": mujoco.mjtGridPos.mjGRID_BOTTOMLEFT,
        }
        for g, left, right in texts:
            mujoco.mjr_overlay(mujoco.mjtFont.mjFONT_NORMAL, grid[g], rect, left, right, context)
        rgb = np.empty((height, width, 3), np.uint8)
        mujoco.mjr_readPixels(rgb, None, rect, context)
        context.free()
        gl.free()
    except Exception as err:
        raise RenderError(f"the screenshot could not be rendered: {err}") from err
    ok, png = cv2.imencode(".png", cv2.cvtColor(rgb[::-1], cv2.COLOR_RGB2BGR))
    if not ok:
        raise RenderError("the screenshot could not be encoded as PNG")
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(png.tobytes())
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        from geofence_mujoco.runs.output import unwritable

        raise unwritable("--screenshot", path, err) from None


def _trail_width_m(scenario: Scenario) -> float:
    from geofence_mujoco.physics.arena import ring_width_m
    from geofence_mujoco.physics.backend import arena_spec
    from geofence_mujoco.video.render import TRAIL_WIDTH_FACTOR

    return TRAIL_WIDTH_FACTOR * ring_width_m(arena_spec(scenario))


def run_viewer(
    session: ViewSession,
    *,
    speed: float = 1.0,
    duration_s: float | None = None,
    screenshot: Path | None = None,
    clock: Callable[[], float] = time.perf_counter,
):
    """Show ``session`` in the passive viewer until the window closes (or ``duration_s``).

    Args:
        session: the loop to show.
        speed: initial speed factor (simulated s per wall-clock s).
        duration_s: stop after this much simulated time [s] (None: when the window closes).
        screenshot: with ``duration_s``: run unpaced, then save the last frame here.
        clock: wall clock [s].

    Returns:
        The final run (:meth:`ViewSession.finish`).
    """
    global VIEWER_OPENED
    import mujoco
    import mujoco.viewer

    check_display()
    state = ViewState(session.law_name, speed)
    keys: queue.SimpleQueue[int] = queue.SimpleQueue()
    VIEWER_OPENED = True
    before = set(threading.enumerate())
    viewer = mujoco.viewer.launch_passive(
        session.model, session.data, key_callback=keys.put, show_left_ui=False, show_right_ui=False
    )
    viewer_threads = set(threading.enumerate()) - before
    _place_camera(viewer.cam, session.scenario)
    width_m = _trail_width_m(session.scenario)
    with viewer.lock():
        _draw_rings(viewer.user_scn, session.scenario)
    drawn = 0
    budget_s = 0.0
    end_step = None if duration_s is None else round(duration_s / session.loop.dt_s)
    headless_steps = max(1, round(HEADLESS_FRAME_S / session.loop.dt_s))
    last = clock()
    texts = _texts(session, state)
    try:
        while viewer.is_running():
            while not keys.empty():
                state, action = handle_key(state, keys.get())
                if action is Action.PUSH and session.running:
                    session.push()
                elif action is Action.RESTART:
                    try:
                        with viewer.lock():
                            session.restart(state.law)
                            viewer.user_scn.ngeom = 0
                            _draw_rings(viewer.user_scn, session.scenario)
                        drawn, budget_s = 0, 0.0
                    except InfeasibleStartError as err:
                        state = dataclasses.replace(state, law=session.law_name)
                        session.notice = one_line(f"{session.law_name} law kept: {err}", 120)
            now = clock()
            if screenshot is not None:
                count = headless_steps
            else:
                if not state.paused:
                    budget_s += min(now - last, MAX_FRAME_GAP_S) * state.speed
                count, budget_s = steps_due(budget_s, session.loop.dt_s)
            last = now
            if end_step is not None:
                count = min(count, end_step - session.loop.step_index)
            with viewer.lock():
                session.step(count)
                drawn = _draw_trail(viewer.user_scn, session.trail_xy, width_m, drawn)
            texts = _texts(session, state)
            _set_texts(viewer, texts)
            viewer.sync()
            if end_step is not None and (session.loop.step_index >= end_step or not session.running):
                break
            if screenshot is None:
                time.sleep(max(0.0, last + 1.0 / FRAME_RATE_HZ - clock()))
        camera, option = _copy_camera(viewer.cam), _copy_option(viewer.opt)
    finally:
        viewer.close()
        for thread in viewer_threads:
            thread.join(VIEWER_JOIN_TIMEOUT_S)
    if screenshot is not None:
        _render_screenshot(session, camera, option, texts, screenshot)
    return session.finish()


def _copy_camera(camera):
    import mujoco

    copy = mujoco.MjvCamera()
    for name in ("type", "fixedcamid", "trackbodyid", "distance", "azimuth", "elevation", "orthographic"):
        setattr(copy, name, getattr(camera, name))
    copy.lookat[:] = camera.lookat
    return copy


def _copy_option(option):
    import mujoco

    copy = mujoco.MjvOption()
    for name in ("geomgroup", "sitegroup", "jointgroup", "tendongroup", "actuatorgroup", "flags"):
        getattr(copy, name)[:] = getattr(option, name)
    return copy
