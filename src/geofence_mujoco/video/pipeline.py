"""A run's MP4: frame plan from the log, parallel rendering, in-order H.264 encoding.

The simulation runs first and records what each frame needs (the log columns, and for the
physics backend the MuJoCo ``qpos`` at each frame's row). :func:`plan_frames` turns that
into a small, picklable :class:`FramePlan`; :func:`iter_frames` renders it, in this process
(``workers=1``) or in worker processes started with ``spawn`` (never ``fork``: an EGL
context does not survive it), each with its own arena and GL context, rendering contiguous
blocks of frames into shared memory; the main process encodes the frames in order into one
file (:func:`render_video`).
"""

from __future__ import annotations

import ctypes
import math
import multiprocessing
import os
import queue
import time
import traceback
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import RenderError
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.video.frames import frame_rows
from geofence_mujoco.video.hud import (
    HUD_COLUMNS,
    HudPainter,
    TransformedInset,
    fence_warn_threshold_m,
    format_hud,
    hud_title,
    hud_values,
)
from geofence_mujoco.video.trail import simplify_trail

BLOCK_FRAMES = 8
"""Most frames in one worker block (a contiguous run of frames rendered by one worker) [-]."""

SLOTS_PER_WORKER = 2
"""Blocks a worker may have rendered ahead of the encoder [-]."""

WORKER_BUFFER_BYTES = 64 * 2**20
"""Shared-memory budget per worker [bytes]; large frames get smaller blocks."""

MIN_FRAMES_PER_WORKER = 60
"""Below this many frames per worker, the default uses fewer workers [-]: starting one
(Python, MuJoCo, arena, GL context) costs about 1 s, some 40 frames of 720p rendering."""

TRAIL_MAX_POINTS = 20_000
"""Most path points fed to the trail simplification [-]; longer logs are subsampled evenly."""

RHO_TRAIL_MAX_POINTS = 4000
"""Most points of the transformed-plane trail [-] (an OpenCV polyline, cheap to draw)."""

POLL_S = 0.5
"""How often a waiting process checks that its peers are still alive [s]."""

START_METHOD = "spawn"
"""Worker start method: ``spawn`` (or ``forkserver``); ``fork`` would copy GL state."""


LP_THREADS_ENV = "LP_NUM_THREADS"
"""Mesa llvmpipe's rasterizer thread count; read when a process creates its first GL context."""


@dataclass(frozen=True)
class FramePlan:
    """Everything needed to draw every frame of one video, computed once from the run's log.

    Attributes:
        scenario: The run's scenario (arena, video settings, name).
        rows: (n,) log row of each frame [-].
        qpos: (n, nq) MuJoCo state of each frame (physics runs), or None (kinematic runs:
            the robot is placed from ``pose``).
        pose: (n, 3) true x [m], y [m], heading [rad] of each frame.
        hud: :data:`~geofence_mujoco.video.hud.HUD_COLUMNS` at the frame rows, so that
            ``hud_lines(hud, i, scenario) == hud_lines(cols, rows[i], scenario)``.
        trail_xy: (m, 2) vertices of the simplified trail (:mod:`~geofence_mujoco.video.trail`),
            oldest first [m].
        trail_counts: (n,) trail vertices each frame draws (then one chord to the robot) [-].
        rho_trail: (k, 2) transformed-plane positions, subsampled evenly in log rows [-].
        rho_counts: (n,) ``rho_trail`` points each frame draws [-].
        rho: (n, 2) transformed-plane position of each frame [-].
        gamma_rad: (n,) transformed-plane heading of each frame [rad].
        orbit_image_radius: |alpha| [-].
        fence_image_radius: Radius of the fence's image [-].
        rho_max: Largest finite |rho| of the run [-].
        fence_warn_m: HUD warning threshold of the fence margin [m].
        wheel_scale_mps: Full scale of the HUD wheel bars when the limit is infinite [m/s].
        cache_background: Let renderers cache the static ``top`` background.
    """

    scenario: Scenario
    rows: np.ndarray
    qpos: np.ndarray | None
    pose: np.ndarray
    hud: dict[str, np.ndarray]
    trail_xy: np.ndarray
    trail_counts: np.ndarray
    rho_trail: np.ndarray
    rho_counts: np.ndarray
    rho: np.ndarray
    gamma_rad: np.ndarray
    orbit_image_radius: float
    fence_image_radius: float
    rho_max: float
    fence_warn_m: float
    wheel_scale_mps: float
    cache_background: bool = True

    @property
    def n_frames(self) -> int:
        """Number of frames [-]."""
        return len(self.rows)


def plan_frames(
    scenario: Scenario,
    cols: dict[str, np.ndarray],
    qpos_frames: np.ndarray | None,
    *,
    cache_background: bool = True,
) -> FramePlan:
    """The :class:`FramePlan` of a finished run.

    Args:
        scenario: The run's scenario.
        cols: The run's log columns (``runlog.CSV_COLUMNS``), one row per control step.
        qpos_frames: (n_frames, nq) recorded MuJoCo states (physics), or None (kinematic).
        cache_background: See :class:`~geofence_mujoco.video.render.SceneRenderer`.

    Raises:
        ValueError: An empty log.
    """
    from geofence_mujoco.loop.assembly import make_law

    n_rows = len(cols["t"])
    if n_rows == 0:
        raise ValueError("cannot render a video of a run with no logged steps")
    rows = frame_rows(n_rows, scenario.controller.rate_hz, scenario.video.fps)
    if qpos_frames is not None:
        qpos_frames = np.asarray(qpos_frames, float)
        rows = rows[: len(qpos_frames)]
        qpos_frames = qpos_frames[: len(rows)]
    pose = np.column_stack([cols["x"][rows], cols["y"][rows], cols["heading_rad"][rows]])
    path_rows = np.arange(0, n_rows, max(1, math.ceil(n_rows / TRAIL_MAX_POINTS)))
    path_xy = np.column_stack([cols["x"][path_rows], cols["y"][path_rows]])
    simplified = simplify_trail(path_xy)
    reached = np.searchsorted(path_rows, rows, side="right") - 1
    rho_rows = np.arange(0, n_rows, max(1, math.ceil(n_rows / RHO_TRAIL_MAX_POINTS)))
    rho_all = np.column_stack([cols["rho_x"], cols["rho_y"]])
    finite = np.isfinite(rho_all).all(axis=1)
    law = make_law(scenario)
    wheels = np.abs(np.concatenate([cols["v_left_mps"], cols["v_right_mps"]]))
    return FramePlan(
        scenario=scenario,
        rows=rows,
        qpos=qpos_frames,
        pose=pose,
        hud={name: np.asarray(cols[name])[rows] for name in HUD_COLUMNS},
        trail_xy=path_xy[simplified.index],
        trail_counts=np.searchsorted(simplified.decided, reached, side="right"),
        rho_trail=rho_all[rho_rows],
        rho_counts=np.searchsorted(rho_rows, rows, side="right"),
        rho=rho_all[rows],
        gamma_rad=np.asarray(cols["gamma_rad"])[rows],
        orbit_image_radius=float(law.geometry.orbit_image_radius),
        fence_image_radius=float(law.geometry.fence_image_radius),
        rho_max=float(np.max(np.hypot(*rho_all[finite].T))) if finite.any() else 0.0,
        fence_warn_m=fence_warn_threshold_m(float(cols["fence_margin_m"][0])),
        wheel_scale_mps=float(np.max(wheels[np.isfinite(wheels)], initial=scenario.robot.speed)),
        cache_background=cache_background,
    )


class FrameComposer:
    """Draws complete frames of a plan: the 3D views, the HUD and the transformed inset.

    Args:
        plan: The video's frame plan.
    """

    def __init__(self, plan: FramePlan) -> None:
        from geofence_mujoco.video.render import SceneRenderer

        self.plan = plan
        video = plan.scenario.video
        self.renderer = SceneRenderer(plan.scenario, plan.trail_xy, cache_background=plan.cache_background)
        self.title = hud_title(plan.scenario)
        views = self.renderer.views
        self.hud = HudPainter(
            video.height,
            plan.fence_warn_m,
            plan.scenario.robot.dimensions.wheel_speed_limit_mps,
            plan.wheel_scale_mps,
            origin_x_px=views[-1].x if video.layout == "side_by_side" else 0,
        )
        self.inset = None
        if video.transformed_inset:
            self.inset = TransformedInset(
                video.height, plan.orbit_image_radius, plan.fence_image_radius, plan.rho_max
            )

    def frame(self, i: int, out: np.ndarray) -> np.ndarray:
        """Draw frame ``i`` into ``out`` ((height, width, 3) RGB uint8) and return it."""
        plan = self.plan
        if plan.qpos is not None:
            self.renderer.set_qpos(plan.qpos[i])
        else:
            self.renderer.set_pose(*plan.pose[i])
        count = int(plan.trail_counts[i])
        self.renderer.render(count, tuple(plan.pose[i, :2]), out)
        values = hud_values(plan.hud, i)
        self.hud.draw(out, format_hud(self.title, values), values)
        if self.inset is not None:
            rho_trail = plan.rho_trail[: plan.rho_counts[i]]
            self.inset.draw(out, rho_trail, tuple(plan.rho[i]), float(plan.gamma_rad[i]))
        return out

    def close(self) -> None:
        """Free the renderer's GL resources."""
        self.renderer.close()


def available_cores() -> int:
    """CPU cores this process may run on [-]."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def resolve_workers(n_frames: int, workers: int | None) -> int:
    """Render processes to use: ``workers`` if given, else every core, but never more than
    one per ``MIN_FRAMES_PER_WORKER`` frames (by default) or one per frame."""
    if workers is not None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        return max(1, min(workers, n_frames))
    return max(1, min(available_cores(), n_frames // MIN_FRAMES_PER_WORKER))


def effective_workers(plan: FramePlan, workers: int) -> int:
    """Processes that :func:`iter_frames` runs for ``workers``: at most one per block."""
    video = plan.scenario.video
    n_blocks = len(_blocks(plan.n_frames, _block_frames(video.width, video.height)))
    return max(1, min(workers, n_blocks))


def _block_frames(width: int, height: int) -> int:
    frame_bytes = width * height * 3
    return max(1, min(BLOCK_FRAMES, WORKER_BUFFER_BYTES // (SLOTS_PER_WORKER * frame_bytes)))


def _blocks(n_frames: int, block: int) -> list[range]:
    return [range(s, min(s + block, n_frames)) for s in range(0, n_frames, block)]


def _worker_main(plan, worker_id, n_workers, block, buffer, free, done, parent_pid, raster_threads) -> None:
    """Body of a render process: render its blocks (every ``n_workers``-th) into ``buffer``.

    ``raster_threads`` becomes llvmpipe's ``LP_NUM_THREADS`` unless the user set it: with one
    worker per core, more rasterizer threads per worker only contend for the same cores.
    """
    os.environ.setdefault(LP_THREADS_ENV, str(raster_threads))
    try:
        video = plan.scenario.video
        slots = np.frombuffer(buffer, np.uint8).reshape(SLOTS_PER_WORKER, block, video.height, video.width, 3)
        composer = FrameComposer(plan)
        blocks = _blocks(plan.n_frames, block)
        for k, b in enumerate(range(worker_id, len(blocks), n_workers)):
            while not free.acquire(timeout=POLL_S):
                if os.getppid() != parent_pid:
                    return
            slot = k % SLOTS_PER_WORKER
            for j, i in enumerate(blocks[b]):
                composer.frame(i, slots[slot, j])
            done.put(("block", b, slot))
        composer.close()
    except BaseException:
        done.put(("error", worker_id, traceback.format_exc()))


def _iter_in_process(plan: FramePlan) -> Iterator[np.ndarray]:
    composer = FrameComposer(plan)
    video = plan.scenario.video
    out = np.empty((video.height, video.width, 3), np.uint8)
    try:
        for i in range(plan.n_frames):
            yield composer.frame(i, out)
    finally:
        composer.close()


def _iter_parallel(plan: FramePlan, n_workers: int) -> Iterator[np.ndarray]:
    video = plan.scenario.video
    block = _block_frames(video.width, video.height)
    blocks = _blocks(plan.n_frames, block)
    ctx = multiprocessing.get_context(START_METHOD)
    frame_bytes = video.width * video.height * 3
    buffers = [ctx.RawArray(ctypes.c_uint8, SLOTS_PER_WORKER * block * frame_bytes) for _ in range(n_workers)]
    free = [ctx.Semaphore(SLOTS_PER_WORKER) for _ in range(n_workers)]
    done = ctx.Queue()
    raster_threads = max(1, available_cores() // n_workers)
    procs = [
        ctx.Process(
            target=_worker_main,
            args=(plan, w, n_workers, block, buffers[w], free[w], done, os.getpid(), raster_threads),
            name=f"geofence-render-{w}",
            daemon=True,
        )
        for w in range(n_workers)
    ]
    for p in procs:
        p.start()
    views = [
        np.frombuffer(buf, np.uint8).reshape(SLOTS_PER_WORKER, block, video.height, video.width, 3)
        for buf in buffers
    ]
    ready: dict[int, int] = {}
    finished = False
    try:
        for b, frames in enumerate(blocks):
            while b not in ready:
                try:
                    message = done.get(timeout=POLL_S)
                except queue.Empty:
                    for w, p in enumerate(procs):
                        if p.exitcode not in (None, 0):
                            raise RenderError(f"render worker {w} exited with code {p.exitcode}") from None
                    continue
                if message[0] == "error":
                    raise RenderError(f"render worker {message[1]} failed:\n{message[2]}")
                ready[message[1]] = message[2]
            w = b % n_workers
            slot = ready.pop(b)
            for j in range(len(frames)):
                yield views[w][slot, j]
            free[w].release()
        finished = True
    finally:
        for p in procs:
            if finished:
                p.join(timeout=10 * POLL_S)
            if p.is_alive():
                p.terminate()
                p.join()
        done.close()
        done.join_thread()


def iter_frames(plan: FramePlan, workers: int = 1) -> Iterator[np.ndarray]:
    """Yield every frame of ``plan`` in order, as RGB (height, width, 3) uint8 arrays.

    A yielded array is reused for a later frame: copy it to keep it.

    Args:
        plan: The video's frame plan.
        workers: Render processes; 1 renders in this process.
    """
    workers = effective_workers(plan, workers)
    if workers == 1:
        return _iter_in_process(plan)
    return _iter_parallel(plan, workers)


def render_video(
    scenario: Scenario,
    cols: dict[str, np.ndarray],
    qpos_frames: np.ndarray | None,
    out_path: str | Path,
    *,
    workers: int | None = None,
    progress: bool | None = None,
    cache_background: bool = True,
) -> dict[str, Any]:
    """Render a run's video to ``out_path`` (an MP4, written atomically).

    Frame i shows log row ``frame_rows(len(cols["t"]), rate_hz, fps)[i]``: the robot at the
    recorded state (``qpos_frames[i]``, or placed from the logged pose for the kinematic
    backend), its trail so far, and a HUD with that row's values.

    Args:
        scenario: The run's scenario (its ``video`` section sets size, fps, layout, quality).
        cols: The run's log columns, one row per control step.
        qpos_frames: (n_frames, nq) recorded MuJoCo states, or None (kinematic backend).
        out_path: Destination ``.mp4``; its folder is created if missing.
        workers: Render processes (default: every core, fewer for short videos); 1 renders
            in this process.
        progress: Show a progress bar over frames (default: when stderr is a terminal).
        cache_background: Render the ``top`` view's static background once per worker.

    Returns:
        ``path``, ``frames``, ``fps``, ``width``, ``height``, ``codec``, ``pix_fmt``,
        ``render_s`` (wall time [s]), ``workers``, ``layout``, ``camera``, ``quality``,
        ``size_bytes``.

    Raises:
        RenderError: A render worker failed.
    """
    from geofence_mujoco.video.encode import VideoWriter

    start = time.perf_counter()
    video = scenario.video
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    plan = plan_frames(scenario, cols, qpos_frames, cache_background=cache_background)
    n_workers = effective_workers(plan, resolve_workers(plan.n_frames, workers))
    bar = progress_bar(plan.n_frames, f"video {scenario.name}", "frame", enabled=wants_progress(progress))
    frames = iter_frames(plan, n_workers)
    try:
        with VideoWriter(out_path, video.width, video.height, video.fps, video.quality) as writer:
            for frame in frames:
                writer.write(frame)
                if bar is not None:
                    bar.update(1)
    finally:
        frames.close()
        if bar is not None:
            bar.close()
    return {
        "path": str(out_path),
        "frames": writer.frames,
        "fps": video.fps,
        "width": video.width,
        "height": video.height,
        "codec": writer.codec,
        "pix_fmt": writer.pix_fmt,
        "render_s": time.perf_counter() - start,
        "workers": n_workers,
        "layout": video.layout,
        "camera": video.camera,
        "quality": video.quality,
        "size_bytes": out_path.stat().st_size,
    }
