"""A run's, a sweep plan's and a map's memory and time, estimated before they start, and the
limits they must keep.

The loop keeps every control step in memory (the log columns, the derived columns and the
CSV block), so memory grows with duration x rate; MuJoCo's cost grows with the number of
physics steps, duration / physics.timestep; the video with frames x pixels. The constants
were measured on the 2-core development machine (a 20 s, 5 kHz kinematic run; 10 s and 2 s
physics runs of ``khepera_experiment``; the video benchmark; planning the shipped 6,000-run
sweeps; a 41 x 41 x 16 map of ``khepera_experiment``) and err on the safe side.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import ConfigError

BYTES_PER_CONTROL_STEP = 1000
"""Peak memory per logged control step [bytes] (measured 815: ~100 float64 values)."""
BYTES_PER_VIDEO_FRAME_STATE = 256
"""Recorded MuJoCo state per video frame [bytes] (qpos of the arena, float64)."""
SECONDS_PER_CONTROL_STEP = 1e-4
"""Wall time of one control step of loop, law and logging [s] (measured 0.5-1.4e-4)."""
SECONDS_PER_PHYSICS_STEP = 4e-5
"""Wall time of one MuJoCo step of the Khepera arena [s] (measured 3.6e-5)."""
SECONDS_PER_VIDEO_PIXEL = 2.5e-8
"""Render plus encode time per output pixel, default worker count [s] (measured 2.2e-8)."""
MAX_RUN_MEMORY_BYTES = 2e9
"""Largest estimated memory of one run [bytes]."""
MAX_RUN_TIME_S = 3600.0
"""Largest estimated wall time of one run [s]."""
ANNOUNCE_TIME_S = 60.0
"""Runs estimated to take longer than this are announced before they start [s]."""
SECONDS_PER_PLANNED_RUN = 2.5e-3
"""Wall time to build, validate and digest one sweep run's scenario [s] (measured 0.8-2.4e-3)."""
BYTES_PER_PLANNED_RUN = 6000
"""Memory a planned sweep run holds until the sweep ends [bytes] (measured 4.1-5.7 kB)."""
PLAN_ANNOUNCE_S = 5.0
"""Sweep plans estimated to take longer than this are announced before planning [s]."""
SECONDS_PER_MAP_RUN_STEP = 6e-7
"""Wall time of one control step of one map run in the batch engine [s] (measured 4.4e-7)."""
SECONDS_PER_MAP_START = 2e-5
"""Wall time of the pole check and the two heading windows of one map start [s] (measured 1.2e-5)."""
BYTES_PER_MAP_RUN = 48
"""Memory of one map run's results (outcome, convergence time and their reshaped copies) [bytes]."""
BYTES_PER_MAP_POINT = 96
"""Memory of one grid point of the map (coordinates, masks, the four maps) [bytes]."""
WORKERS_PER_CORE = 4
"""Most worker processes per CPU core that ``--workers`` may ask for [-]. Each render or sweep
worker is a whole process (a MuJoCo model, for render workers an EGL context, about 180 MB);
past a few per core they only add memory and start-up time."""


@dataclass(frozen=True)
class RunEstimate:
    """What one run will roughly need.

    Attributes:
        control_steps: logged control steps [-].
        physics_steps: MuJoCo steps, 0 on the kinematic backend [-].
        video_frames: frames to render, 0 without video [-].
        memory_bytes: peak memory of the run [bytes].
        time_s: wall time [s].
    """

    control_steps: int
    physics_steps: int
    video_frames: int
    memory_bytes: float
    time_s: float

    def describe(self) -> str:
        """``about 12 s and 35 MB`` for messages."""
        return describe_need(self.time_s, self.memory_bytes)


def describe_need(time_s: float, memory_bytes: float) -> str:
    """``about 12 s and 35 MB``."""
    return f"about {time_s:.3g} s and {memory_bytes / 1e6:.3g} MB"


def estimate_run(scenario: Scenario, *, video: bool) -> RunEstimate:
    """Steps, frames, memory and time of ``scenario`` (``video``: the MP4 is rendered)."""
    steps = scenario.n_control_steps
    physics = round(scenario.duration / scenario.physics.timestep) if scenario.backend == "physics" else 0
    v = scenario.video
    frames = round(scenario.duration * v.fps) + 1 if video and v.enabled else 0
    memory = steps * BYTES_PER_CONTROL_STEP + frames * BYTES_PER_VIDEO_FRAME_STATE
    time_s = (
        steps * SECONDS_PER_CONTROL_STEP
        + physics * SECONDS_PER_PHYSICS_STEP
        + frames * v.width * v.height * SECONDS_PER_VIDEO_PIXEL
    )
    return RunEstimate(steps, physics, frames, float(memory), time_s)


def check_run_budget(scenario: Scenario, *, video: bool) -> RunEstimate:
    """The estimate of ``scenario``, or a ConfigError if it is past a limit.

    Raises:
        ConfigError: estimated memory above :data:`MAX_RUN_MEMORY_BYTES` or time above
            :data:`MAX_RUN_TIME_S`; the message names the fields that drive it.
    """
    est = estimate_run(scenario, video=video)
    if est.memory_bytes > MAX_RUN_MEMORY_BYTES:
        raise ConfigError(
            "duration",
            scenario.duration,
            f"at controller.rate_hz = {scenario.controller.rate_hz:g} gives {est.control_steps} logged "
            f"steps, about {est.memory_bytes / 1e9:.3g} GB (limit {MAX_RUN_MEMORY_BYTES / 1e9:.3g} GB); "
            "shorten duration or lower controller.rate_hz",
        )
    if est.time_s > MAX_RUN_TIME_S:
        drivers = "duration, controller.rate_hz"
        if est.physics_steps:
            drivers += ", physics.timestep (raise it)"
        if est.video_frames:
            drivers += ", video size and fps (or --no-video)"
        raise ConfigError(
            "duration",
            scenario.duration,
            f"gives a run of about {est.time_s / 3600:.3g} h (limit {MAX_RUN_TIME_S / 3600:g} h: "
            f"{est.control_steps} control steps, {est.physics_steps} physics steps, "
            f"{est.video_frames} frames); reduce {drivers}",
        )
    return est


def check_plan_budget(n_runs: int, samples: int) -> tuple[float, float]:
    """(time [s], memory [bytes]) of planning a sweep of ``n_runs`` runs, or a ConfigError past a limit.

    A plan builds and keeps every run's scenario before the first run starts, so its cost is
    known from the run count alone (cells x samples), before any scenario is built.

    Raises:
        ConfigError: the plan's memory above :data:`MAX_RUN_MEMORY_BYTES` or its time above
            :data:`MAX_RUN_TIME_S`; the message names ``samples`` and the grid.
    """
    time_s = n_runs * SECONDS_PER_PLANNED_RUN
    memory = float(n_runs * BYTES_PER_PLANNED_RUN)
    if memory > MAX_RUN_MEMORY_BYTES or time_s > MAX_RUN_TIME_S:
        most = int(
            min(MAX_RUN_MEMORY_BYTES / BYTES_PER_PLANNED_RUN, MAX_RUN_TIME_S / SECONDS_PER_PLANNED_RUN)
        )
        raise ConfigError(
            "samples",
            samples,
            f"gives {n_runs} runs, whose plan needs {describe_need(time_s, memory)} (limits "
            f"{MAX_RUN_TIME_S / 3600:g} h, {MAX_RUN_MEMORY_BYTES / 1e9:.3g} GB: at most about {most} runs); "
            "lower samples or the levels of the grid axes",
        )
    return time_s, memory


@dataclass(frozen=True)
class MapEstimate:
    """What a map will roughly need, from its flags and scenario alone (before any allocation).

    Attributes:
        starts: start positions inside the fence, about pi/4 of the grid [-].
        runs: starts x headings x seeds [-].
        memory_bytes: results and grids [bytes].
        time_s: simulation and heading windows in this process [s].
    """

    starts: int
    runs: int
    memory_bytes: float
    time_s: float


def estimate_map(resolution: int, headings: int, seeds: int, steps: int) -> MapEstimate:
    """The :class:`MapEstimate` of a ``resolution``-square grid with ``steps`` control steps per run."""
    starts = math.ceil(math.pi / 4.0 * resolution * resolution)
    runs = starts * headings * seeds
    memory = runs * BYTES_PER_MAP_RUN + resolution * resolution * BYTES_PER_MAP_POINT
    time_s = runs * steps * SECONDS_PER_MAP_RUN_STEP + starts * SECONDS_PER_MAP_START
    return MapEstimate(starts, runs, float(memory), time_s)


def check_map_budget(
    resolution: int, headings: int, seeds: int, steps: int, *, remote: bool = False
) -> MapEstimate:
    """The :func:`estimate_map`, or a ConfigError if it is past a limit.

    Args:
        remote: the runs go to a Dask cluster (``--scheduler``): only the memory of this
            process is limited.

    Raises:
        ConfigError: memory above :data:`MAX_RUN_MEMORY_BYTES`, or (not ``remote``) time above
            :data:`MAX_RUN_TIME_S`; the message names the flags and keys that drive it.
    """
    est = estimate_map(resolution, headings, seeds, steps)
    shown = f"with --headings {headings} and --seeds {seeds} gives about {est.runs} runs of {steps} steps"
    if est.memory_bytes > MAX_RUN_MEMORY_BYTES:
        raise ConfigError(
            "--resolution",
            resolution,
            f"{shown}, whose results need about {est.memory_bytes / 1e9:.3g} GB (limit "
            f"{MAX_RUN_MEMORY_BYTES / 1e9:.3g} GB); lower --resolution, --headings or --seeds",
        )
    if not remote and est.time_s > MAX_RUN_TIME_S:
        raise ConfigError(
            "--resolution",
            resolution,
            f"{shown}, about {est.time_s / 3600:.3g} h in this process (limit {MAX_RUN_TIME_S / 3600:g} h); "
            "lower --resolution, --headings, --seeds, duration or controller.rate_hz, or run the chunks "
            "on a Dask cluster with --scheduler",
        )
    return est


def max_workers() -> int:
    """The largest ``--workers`` accepted on this machine: :data:`WORKERS_PER_CORE` per core."""
    return WORKERS_PER_CORE * (os.cpu_count() or 1)


def check_workers(workers: int | None, flag: str = "--workers") -> int | None:
    """``workers`` if it is None (the command's default) or an integer in [1, :func:`max_workers`].

    Raises:
        ConfigError: not an integer, below 1, or above the cap; the message names the cap.
    """
    if workers is None:
        return None
    top = max_workers()
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= top:
        raise ConfigError(
            flag,
            workers,
            f"must be an integer from 1 to {top} ({WORKERS_PER_CORE} per CPU core on this machine)",
        )
    return workers
