"""Figures of a sweep (matplotlib, Agg backend): margin histogram and start-position map.

* ``margin_hist.png``: histogram of each run's minimum fence margin, one outline per level
  of the first report group (if it has few levels), with the fence at 0;
* ``start_map.png``: every start position over the fence and orbit of the base scenario,
  coloured by outcome; breaches are big red markers drawn last, so they stand out.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco.sweep.grid import cells
from geofence_mujoco.sweep.plan import SweepPlan

DPI = 110
HIST_BINS = 40
MAX_HIST_SERIES = 8
"""Levels of the first group drawn as separate outlines, at most [-]."""
FENCE_COLOR = "#d62728"
ORBIT_COLOR = "#2ca02c"
OUTCOME_STYLE = {
    "contained": {"color": "#1f77b4", "s": 6, "marker": "o", "alpha": 0.35, "zorder": 2},
    "infeasible": {"color": "#7f7f7f", "s": 10, "marker": "x", "alpha": 0.6, "zorder": 3},
    "simulation_error": {"color": "black", "s": 40, "marker": "s", "alpha": 1.0, "zorder": 4},
    "error": {"color": "black", "s": 40, "marker": "D", "alpha": 1.0, "zorder": 4},
    "breach": {"color": "red", "s": 90, "marker": "o", "alpha": 1.0, "zorder": 5, "edgecolors": "black"},
}


def plot_sweep(plan: SweepPlan, rows: Sequence[dict[str, Any]], out_dir: Path) -> list[Path]:
    """Write both figures into ``out_dir``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written = [_margin_histogram(plt, plan, rows, out_dir / "margin_hist.png")]
    written.append(_start_map(plt, plan, rows, out_dir / "start_map.png"))
    return written


def _margin_histogram(plt, plan: SweepPlan, rows: Sequence[dict[str, Any]], path: Path) -> Path:
    ran = [
        r for r in rows if r.get("min_fence_margin_m") is not None and r["outcome"] in ("contained", "breach")
    ]
    fig, ax = plt.subplots(figsize=(7, 4.5))
    margins = np.array([r["min_fence_margin_m"] for r in ran], dtype=float)
    ax.axvline(0.0, color=FENCE_COLOR, lw=1.2, ls="--", label="fence")
    if margins.size:
        bins = np.histogram_bin_edges(np.append(margins, 0.0), bins=HIST_BINS)
        series = _series(plan, ran)
        if series:
            for label, values in series:
                ax.hist(values, bins=bins, histtype="step", lw=1.4, label=label)
        else:
            ax.hist(margins, bins=bins, color="#1f77b4", alpha=0.8, label="runs")
    ax.legend(fontsize=8)
    ax.set_xlabel("minimum fence margin over the run [m]  (< 0: breach)")
    ax.set_ylabel("runs")
    ax.set_title(f"{plan.spec.name}: minimum fence margin ({margins.size} runs)")
    return _save(plt, fig, path)


def _series(plan: SweepPlan, ran: Sequence[dict[str, Any]]) -> list[tuple[str, np.ndarray]]:
    spec = plan.spec
    if not spec.groups or len(spec.groups[0]) != 1:
        return []
    axis_index = [a.name for a in spec.axes].index(spec.groups[0][0])
    axis = spec.axes[axis_index]
    if not 1 < len(axis.labels) <= MAX_HIST_SERIES:
        return []
    cell_levels = list(cells(spec.axes))
    out = []
    for level, label in enumerate(axis.labels):
        values = [r["min_fence_margin_m"] for r in ran if cell_levels[r["cell"]][axis_index] == level]
        if values:
            out.append((f"{axis.name} = {label}", np.array(values, dtype=float)))
    return out


def _start_map(plt, plan: SweepPlan, rows: Sequence[dict[str, Any]], path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    scenario = plan.runs[0].scenario
    angle = np.linspace(0.0, 2.0 * np.pi, 361)
    geo = scenario.geometry
    for circle, color, label in ((geo.fence, FENCE_COLOR, "geofence"), (geo.orbit, ORBIT_COLOR, "orbit")):
        ax.plot(
            circle.center[0] + circle.radius * np.cos(angle),
            circle.center[1] + circle.radius * np.sin(angle),
            color=color,
            lw=1.6,
            label=label,
        )
    for outcome, style in OUTCOME_STYLE.items():
        chosen = [r for r in rows if r["outcome"] == outcome]
        if chosen:
            ax.scatter(
                [r["robot.start.x"] for r in chosen],
                [r["robot.start.y"] for r in chosen],
                label=f"{outcome} ({len(chosen)})",
                **style,
            )
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(start_map_title(plan.spec.paired, rows), fontsize=10)
    ax.legend(loc="upper right", fontsize=8)
    return _save(plt, fig, path)


def start_map_title(paired: bool, rows: Sequence[dict[str, Any]]) -> str:
    """The start map's title: how many runs from how many distinct starts, and why they repeat.

    In a paired sweep sample j of every grid cell has the same start, so the map shows each
    start once for all the cells that ran it.
    """
    starts = len({(r["robot.start.x"], r["robot.start.y"]) for r in rows})
    title = f"start positions by outcome: {len(rows)} runs from {starts} distinct starts"
    if paired and starts < len(rows):
        title += "\n(paired sweep: every grid cell runs the same starts; markers overlap)"
    return title


def _save(plt, fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
