"""One scenario end to end: plant, loop, products in an atomically written run folder."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco.config import yamlio
from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.errors import SimulationError
from geofence_mujoco.loop.assembly import (
    RobustSetup,
    build_loop,
    cbf_setup,
    check_start,
    make_cbf_law,
    make_law,
    robust_setup,
    start_pose,
)
from geofence_mujoco.loop.cbf_controller import CbfController
from geofence_mujoco.loop.closed_loop import LoopResult, Plant
from geofence_mujoco.loop.controller import Controller
from geofence_mujoco.loop.kinematic import UnicyclePlant
from geofence_mujoco.progress import wants_progress
from geofence_mujoco.runs.output import (
    OutputPlan,
    atomic_directory,
    place_file,
    plan_output,
)
from geofence_mujoco.runs.plots import plot_run
from geofence_mujoco.runs.resources import check_workers
from geofence_mujoco.runs.results import RunResult, RunSummary
from geofence_mujoco.runs.runlog import (
    CSV_COLUMNS,
    cbf_keys,
    derive_columns,
    make_progress,
    summarize,
    write_csv,
    write_json,
)
from geofence_mujoco.video.frames import QposRecorder, frame_rows

LOG_FILE = "log.csv"
SUMMARY_FILE = "summary.json"
SCENARIO_FILE = "scenario.yaml"
PLOT_FILES = ("trajectory.png", "transformed.png", "errors.png", "commands.png")
"""The figures :func:`geofence_mujoco.runs.plots.plot_run` writes."""
RUN_PRODUCTS = (LOG_FILE, SUMMARY_FILE, SCENARIO_FILE, *PLOT_FILES)
"""Every file a run folder holds besides its video and marker."""
DEFAULT_VIDEO = "video.mp4"


def make_plant(scenario: Scenario) -> Plant:
    """The backend named by ``scenario.backend``, placed at the start pose."""
    x, y, heading = start_pose(scenario)
    if scenario.backend == "kinematic":
        return UnicyclePlant(x, y, heading, scenario.robot.dimensions.wheel_separation_m)
    from geofence_mujoco.physics.backend import PhysicsPlant

    return PhysicsPlant(scenario)


def _chain(*callbacks):
    active = [c for c in callbacks if c is not None]
    if not active:
        return None
    if len(active) == 1:
        return active[0]

    def call(step: int, t: float) -> None:
        for callback in active:
            callback(step, t)

    return call


@dataclass(frozen=True)
class Simulation:
    """A finished simulation, before anything is written."""

    scenario: Scenario
    law: MobiusLaw
    cols: dict[str, np.ndarray]
    summary: RunSummary
    qpos_frames: np.ndarray | None
    """MuJoCo state at each video frame's row (physics runs recorded for video), else None."""

    @property
    def exit_code(self) -> int:
        """The command's exit code for this run."""
        return self.summary.exit_code


def simulate(scenario: Scenario, *, record_frames: bool = False, progress: bool = False) -> Simulation:
    """Run ``scenario`` in memory: loop, derived columns and summary.

    Args:
        scenario: validated scenario.
        record_frames: keep the physics state at every video frame (for rendering later).
        progress: show a progress bar.

    Raises:
        ConfigError: invalid geometry for the controller.
        InfeasibleStartError: infeasible start without ``robot.prealign``.
    """
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    prealign = check_start(scenario, law)
    plant = make_plant(scenario)
    recorder = None
    if record_frames and hasattr(plant, "qpos"):
        rows = frame_rows(scenario.n_control_steps, scenario.controller.rate_hz, scenario.video.fps)
        recorder = QposRecorder(plant, rows)
    on_step = _chain(make_progress(scenario.n_control_steps, scenario.name, progress), recorder)
    message = None
    closed = build_loop(scenario, plant, law=law, setup=setup, prealign=prealign, on_step=on_step)
    try:
        loop = closed.run()
    except SimulationError as err:
        if err.partial is None or len(err.partial.columns["t"]) == 0:
            raise
        loop, message = err.partial, str(err)
    qpos = recorder.frames() if recorder is not None else None
    warnings = list(getattr(plant, "warnings", []))
    return finish_simulation(
        scenario, law, setup, loop, warnings, message, qpos_frames=qpos, controller=closed.controller
    )


def finish_simulation(
    scenario: Scenario,
    law: MobiusLaw,
    setup: RobustSetup,
    loop: LoopResult,
    warnings: list[str],
    error: str | None,
    *,
    qpos_frames: np.ndarray | None = None,
    view: dict[str, Any] | None = None,
    controller: Controller | None = None,
) -> Simulation:
    """Derived columns, summary and exit code of a finished (or failed) loop.

    Args:
        error: the simulation error that ended the loop early, or None.
        view: the viewer's session figures (``summary.view``).
        controller: the loop's controller; for the CBF law its filter record gives the
            ``cbf_*`` keys (without it they are null, except the true-pose ``cbf_min_h_m2``).
    """
    cols = derive_columns(scenario, law, loop)
    cbf = None
    if scenario.controller.law == "cbf":
        cbf_parts = cbf_setup(scenario)
        robust = {**cbf_parts.to_dict(), "course_tau_slip_s": loop.course_tau_slip_s}
        stats = controller.stats() if isinstance(controller, CbfController) else None
        cbf = cbf_keys(make_cbf_law(scenario, cbf_parts), cols, stats)
    else:
        robust = {**setup.to_dict(), "course_tau_slip_s": loop.course_tau_slip_s}
    summary = summarize(
        scenario, law, loop, cols, robust=robust, warnings=warnings, error=error, view=view, cbf=cbf
    )
    return Simulation(scenario, law, cols, summary, qpos_frames)


def write_run_folder(sim: Simulation, staging: Path, *, write_plots: bool = True) -> None:
    """The :data:`RUN_PRODUCTS` of a simulation (the plots only if ``write_plots``)."""
    write_csv(staging / LOG_FILE, sim.cols)
    write_json(staging / SUMMARY_FILE, sim.summary)
    (staging / SCENARIO_FILE).write_text(yamlio.dump(sim.scenario.to_dict()), encoding="utf-8")
    if write_plots:
        plot_run(sim.scenario, sim.law, sim.cols, staging)


def run_scenario(
    scenario: Scenario,
    out_dir: Path | str | None,
    *,
    video: bool = False,
    video_path: Path | None = None,
    workers: int | None = None,
    progress: bool | None = None,
    write_plots: bool = True,
) -> RunResult:
    """Simulate ``scenario`` and, if ``out_dir`` is given, write its products there.

    With ``out_dir``, the folder is checked, locked and staged before the simulation starts
    and stays locked until the finished folder is in place (see :mod:`geofence_mujoco.runs.output`).

    Args:
        scenario: validated scenario.
        out_dir: run folder (written atomically), or None to only return the summary.
        video: render the MP4 (only if ``scenario.video.enabled`` too).
        video_path: where the MP4 goes (``--video``; anywhere); default the scenario's
            ``video.path`` inside the run folder, else ``out_dir / "video.mp4"``.
        workers: render processes (default: every core; at most
            :func:`geofence_mujoco.runs.resources.max_workers`).
        progress: show progress bars (default: when stderr is a terminal).
        write_plots: write the PNG figures.

    Raises:
        ConfigError: invalid geometry for the controller, or ``workers`` out of range.
        OutputError: ``out_dir`` or ``video_path`` may not or cannot be written (checked
            before the simulation starts), or writing failed (a full disk).
        InfeasibleStartError: infeasible start without ``robot.prealign``.
    """
    workers = check_workers(workers, "workers")
    show = wants_progress(progress)
    if out_dir is None:
        sim = simulate(scenario, progress=show)
        return RunResult(sim.summary, {name: sim.cols[name] for name in CSV_COLUMNS}, None)
    want_video = video and scenario.video.enabled
    plan = plan_output(
        out_dir, video_path, scenario.video.path, DEFAULT_VIDEO, list(RUN_PRODUCTS), video=want_video
    )
    with atomic_directory(plan.out_dir) as staging:
        sim = simulate(scenario, record_frames=want_video, progress=show)
        write_run_folder(sim, staging, write_plots=write_plots)
        if want_video:
            sim = _render_into(sim, staging, plan, workers, show)
    return RunResult(sim.summary, {name: sim.cols[name] for name in CSV_COLUMNS}, plan.out_dir)


def _render_into(
    sim: Simulation, staging: Path, plan: OutputPlan, workers: int | None, show: bool
) -> Simulation:
    """Render the video into the staging folder (and move it to ``plan.external_video`` if set)."""
    from geofence_mujoco.video.pipeline import render_video

    staged = staging / plan.rel_video
    staged.parent.mkdir(parents=True, exist_ok=True)
    info = render_video(sim.scenario, sim.cols, sim.qpos_frames, staged, workers=workers, progress=show)
    video_info = {**info, "path": plan.video_shown}
    sim = dataclasses.replace(sim, summary=dataclasses.replace(sim.summary, video=video_info))
    write_json(staging / SUMMARY_FILE, sim.summary)
    if plan.external_video is not None:
        place_file(staged, plan.external_video)
    return sim
