"""Two variants of one scenario from the same start, with one side-by-side video.

The default pits the scenario (normally the Möbius law) against ``controller.law=baseline``:
``geofence-mujoco compare SCENARIO.yaml``; ``--against cbf`` against the CBF-QP law. Each
variant gets its own run folder inside the comparison folder; ``compare.json`` puts their key
figures next to each other and
``compare.mp4`` shows them left and right, each half rendered with the variant's own HUD;
``overlay.png`` draws both paths in one plane.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, NamedTuple

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.errors import Judged
from geofence_mujoco.progress import progress_bar, wants_progress
from geofence_mujoco.runs.output import (
    atomic_directory,
    place_file,
    plan_output,
)
from geofence_mujoco.runs.plots import plot_overlay
from geofence_mujoco.runs.results import RunSummary
from geofence_mujoco.runs.runlog import write_json
from geofence_mujoco.runs.runner import RUN_PRODUCTS, Simulation, simulate, write_run_folder

DEFAULT_AGAINST = ("controller.law=baseline",)
AGAINST_WORDS = {
    "baseline": "controller.law=baseline",
    "cbf": "controller.law=cbf",
    "mobius": "controller.law=mobius",
}
"""``compare --against WORD``: each word's KEY=VALUE (``--against cbf``)."""
COMPARE_FILE = "compare.json"
OVERLAY_FILE = "overlay.png"
"""Both variants' paths in one actual plane (:func:`~geofence_mujoco.runs.plots.overlay_figure`)."""
DEFAULT_VIDEO = "compare.mp4"
COMPARED_KEYS = (
    "contained", "body_contained", "min_fence_margin_m", "final_orbit_error_m", "converged",
    "convergence_time_s", "max_E_over_delta_T", "saturated_fraction", "max_wheel_speed_mps",
)  # fmt: skip
CBF_COMPARED_KEYS = ("cbf_active_fraction", "cbf_conflict_steps", "cbf_min_h_m2")
"""Added to a CBF-law variant's figures in ``compare.json``."""


def expand_against(items: list[str]) -> list[str]:
    """``--against`` items as KEY=VALUE overrides: a word of :data:`AGAINST_WORDS` becomes its
    override, anything else is passed on as given (the loader checks it)."""
    return [AGAINST_WORDS.get(item.strip().lower(), item) if "=" not in item else item for item in items]


def _figures(summary: RunSummary) -> dict[str, Any]:
    """A variant's figures in ``compare.json``: :data:`COMPARED_KEYS`, and the CBF filter's."""
    figures = {k: getattr(summary, k) for k in COMPARED_KEYS}
    if summary.cbf_conflict_steps is not None or summary.cbf_min_h_m2 is not None:
        figures.update({k: getattr(summary, k) for k in CBF_COMPARED_KEYS})
    return figures


class Comparison(NamedTuple):
    """A finished comparison: the ``compare.json`` mapping and each variant's summary."""

    report: dict[str, Any]
    summaries: tuple[RunSummary, ...]

    def judged(self) -> Judged:
        """Every variant is judged: one that breached or stopped early decides the exit code."""
        return Judged(
            len(self.summaries),
            n_breached=sum(not s.contained for s in self.summaries),
            n_failed=sum(s.status != "ok" for s in self.summaries),
        )


def variant_label(scenario: Scenario) -> str:
    """Folder name of a variant: its law, and root for the Möbius law."""
    ctrl = scenario.controller
    return f"mobius_{ctrl.root}" if ctrl.law == "mobius" else ctrl.law


def run_comparison(
    first: Scenario,
    second: Scenario,
    out_dir: Path,
    *,
    video: bool = True,
    video_path: Path | None = None,
    progress: bool | None = None,
) -> Comparison:
    """Simulate both scenarios, write both run folders, ``compare.json`` and the video.

    ``out_dir`` is checked before anything is simulated and written atomically (see
    :mod:`geofence_mujoco.runs.output`); ``video_path`` (``--video``) may point anywhere, the
    scenario's ``video.path`` is relative to ``out_dir``.

    Returns:
        The ``compare.json`` mapping (per variant label, the :data:`COMPARED_KEYS`) and the
        variants' summaries.
    """
    show = wants_progress(progress)
    want_video = video and first.video.enabled
    labels = variant_labels(first, second)
    plan = plan_output(
        out_dir, video_path, first.video.path, DEFAULT_VIDEO, compare_products(labels), video=want_video
    )
    with atomic_directory(plan.out_dir) as staging:
        sims = [simulate(s, record_frames=want_video, progress=show) for s in (first, second)]
        report = {
            "scenario": first.name,
            "variants": {label: _figures(s.summary) for label, s in zip(labels, sims, strict=True)},
        }
        for label, sim in zip(labels, sims, strict=True):
            (staging / label).mkdir()
            write_run_folder(sim, staging / label)
        plot_overlay(first, labels, [sim.cols for sim in sims], staging / OVERLAY_FILE)
        if want_video:
            staged = staging / plan.rel_video
            staged.parent.mkdir(parents=True, exist_ok=True)
            report["video"] = render_side_by_side(sims, staged, progress=show)
            report["video"]["path"] = plan.video_shown
        write_json(staging / COMPARE_FILE, report)
        if want_video and plan.external_video is not None:
            place_file(staged, plan.external_video)
    return Comparison(report, tuple(sim.summary for sim in sims))


def variant_labels(first: Scenario, second: Scenario) -> list[str]:
    """The two variants' folder names (``_a`` and ``_b`` appended where they would clash)."""
    labels = [variant_label(first), variant_label(second)]
    return [f"{labels[0]}_a", f"{labels[1]}_b"] if labels[0] == labels[1] else labels


def compare_products(labels: list[str]) -> list[str]:
    """Every file a comparison folder holds besides its video and marker (posix paths)."""
    return [COMPARE_FILE, OVERLAY_FILE, *(f"{label}/{name}" for label in labels for name in RUN_PRODUCTS)]


def render_side_by_side(sims: list[Simulation], out_path: Path, *, progress: bool = False) -> dict[str, Any]:
    """Render each simulation at half the width and put the halves side by side."""
    import numpy as np

    from geofence_mujoco.video.encode import VideoWriter
    from geofence_mujoco.video.pipeline import iter_frames, plan_frames

    video = sims[0].scenario.video
    half = (video.width // 2) // 2 * 2
    plans = []
    for sim in sims:
        halved = dataclasses.replace(sim.scenario.video, width=half, layout="single", camera="top")
        plans.append(plan_frames(dataclasses.replace(sim.scenario, video=halved), sim.cols, sim.qpos_frames))
    n_frames = min(p.n_frames for p in plans)
    bar = progress_bar(n_frames, "compare video", "frame", enabled=progress)
    streams = [iter_frames(p, workers=1) for p in plans]
    canvas = np.zeros((video.height, 2 * half, 3), np.uint8)
    try:
        with VideoWriter(out_path, 2 * half, video.height, video.fps, video.quality) as writer:
            for _, left, right in zip(range(n_frames), *streams, strict=False):
                canvas[:, :half] = left
                canvas[:, half:] = right
                writer.write(canvas)
                if bar is not None:
                    bar.update(1)
    finally:
        for stream in streams:
            stream.close()
        if bar is not None:
            bar.close()
    return {
        "frames": writer.frames,
        "width": 2 * half,
        "height": video.height,
        "fps": video.fps,
        "codec": writer.codec,
    }
