"""PNG figures of a run, after the paper's Figs. ``plot1`` and ``plot2``.

* ``trajectory.png``: actual plane, fence, controller fence (if shrunk), path, orbit on top.
* ``transformed.png``: transformed plane, the concentric images f(C), f(C') and rho(t).
* ``errors.png``: |e| (eq. ``error``) and |E| against time, with delta_T.
* ``commands.png``: omega and both wheel speeds against time, with the wheel limit.

``compare`` adds ``overlay.png`` (:func:`overlay_figure`): both variants' paths from the same
start in one actual plane.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.control import MobiusLaw, direction_sign
from geofence_mujoco.core.geometry import Circle

FENCE_COLOR = "#d62728"
ORBIT_COLOR = "#2ca02c"
PATH_COLOR = "#1f77b4"
PATH_WIDTH = 0.9
"""Line width of the robot's path [pt]: under the orbit's, which is drawn on top."""
PATH_ALPHA = 0.6
"""Opacity of the path [-]: laps that converged onto the orbit leave it visible."""
DPI = 110
OVERLAY_COLORS = ("#1f77b4", "#ff7f0e")
"""Path colours of the two variants in ``overlay.png`` (first, second)."""


def _circle(ax, circle_points: np.ndarray, color: str, label: str, style: str = "-") -> None:
    ax.plot(circle_points.real, circle_points.imag, style, color=color, lw=1.6, label=label)


def plot_run(scenario: Scenario, law: MobiusLaw, cols: dict[str, np.ndarray], out_dir: Path) -> list[Path]:
    """Write the four figures into ``out_dir`` and return their paths."""
    figures = {
        "trajectory.png": trajectory_figure(scenario, law, cols),
        "transformed.png": transformed_figure(scenario, law, cols),
        "errors.png": errors_figure(law, cols),
        "commands.png": commands_figure(scenario, cols),
    }
    return [_save(fig, out_dir / name) for name, fig in figures.items()]


def trajectory_figure(scenario: Scenario, law: MobiusLaw, cols: dict[str, np.ndarray]):
    """The actual plane: fence, the controller's fence if shrunk, the path, and the orbit on top.

    The path is thin and translucent and the orbit is drawn above it, so a converged path
    does not hide the circle it converged to.
    """
    geo = scenario.geometry
    fig, ax = plt.subplots(figsize=(6, 6))
    _circle(ax, Circle(geo.fence.center, geo.fence.radius).points(), FENCE_COLOR, "geofence C'")
    if scenario.controller.fence_margin > 0.0:
        _circle(ax, law.geometry.fence.points(), FENCE_COLOR, "fence used by the controller", "--")
    orbit = Circle(geo.orbit.center, geo.orbit.radius).points()
    _path_under_orbit(ax, cols["x"], cols["y"], "robot (true)", orbit, "desired orbit C")
    _plane_labels(ax, ("x [m]", "y [m]"), f"{scenario.name}: actual plane")
    return fig


def overlay_figure(scenario: Scenario, labels: list[str], cols_list: list[dict[str, np.ndarray]]):
    """Both variants' true paths from the same start over the fence and orbit of ``scenario``.

    The paths are thin and translucent, the orbit dotted on top, and each path's closest
    approach to the fence is marked, so the laws' margins can be read off one picture.
    """
    geo = scenario.geometry
    fence = Circle(geo.fence.center, geo.fence.radius)
    fig, ax = plt.subplots(figsize=(6, 6))
    _circle(ax, fence.points(), FENCE_COLOR, "geofence C'")
    for label, cols, color in zip(labels, cols_list, OVERLAY_COLORS, strict=False):
        x, y = cols["x"], cols["y"]
        ax.plot(x, y, color=color, lw=PATH_WIDTH, alpha=PATH_ALPHA, label=label)
        k = int(np.argmin(fence.margin(x + 1j * y)))
        margin = float(fence.margin(complex(x[k], y[k])))
        ax.plot(x[k], y[k], "x", color=color, ms=7, label=f"{label}: closest {margin:+.4f} m", zorder=4)
    orbit = Circle(geo.orbit.center, geo.orbit.radius).points()
    ax.plot(orbit.real, orbit.imag, ":", color=ORBIT_COLOR, lw=1.6, label="desired orbit C", zorder=3)
    x0, y0 = cols_list[0]["x"][0], cols_list[0]["y"][0]
    ax.plot(x0, y0, "o", color="k", ms=5, label="start", zorder=4)
    _plane_labels(ax, ("x [m]", "y [m]"), f"{scenario.name}: {' vs '.join(labels)}")
    return fig


def plot_overlay(
    scenario: Scenario, labels: list[str], cols_list: list[dict[str, np.ndarray]], path: Path
) -> Path:
    """Write :func:`overlay_figure` to ``path``."""
    return _save(overlay_figure(scenario, labels, cols_list), path)


def transformed_figure(scenario: Scenario, law: MobiusLaw, cols: dict[str, np.ndarray]):
    """The transformed plane: the concentric images f(C), f(C') and rho(t)."""
    fig, ax = plt.subplots(figsize=(6, 6))
    unit = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 256))
    _circle(ax, law.geometry.fence_image_radius * unit, FENCE_COLOR, "f(C')")
    _path_under_orbit(
        ax, cols["rho_x"], cols["rho_y"], "rho(t)", law.geometry.orbit_image_radius * unit, "f(C)"
    )
    title = f"transformed plane, alpha = {law.geometry.alpha:.4g} ({scenario.controller.root} root)"
    _plane_labels(ax, ("Re rho", "Im rho"), title)
    return fig


def _path_under_orbit(
    ax, x: np.ndarray, y: np.ndarray, label: str, orbit: np.ndarray, orbit_label: str
) -> None:
    """A thin translucent path, its start, and the orbit (complex points) dotted on top of it."""
    ax.plot(x, y, color=PATH_COLOR, lw=PATH_WIDTH, alpha=PATH_ALPHA, label=label)
    ax.plot(orbit.real, orbit.imag, ":", color=ORBIT_COLOR, lw=1.6, label=orbit_label, zorder=3)
    ax.plot(x[0], y[0], "o", color="k", ms=5, label="start", zorder=4)


def _plane_labels(ax, axis_labels: tuple[str, str], title: str) -> None:
    ax.set_aspect("equal")
    ax.set_xlabel(axis_labels[0])
    ax.set_ylabel(axis_labels[1])
    ax.set_title(title)
    ax.legend(loc="upper right", fontsize=8)


def errors_figure(law: MobiusLaw, cols: dict[str, np.ndarray]):
    """|e| (eq. ``error``) and |E| against time, with delta_T."""
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax1.plot(cols["t"], cols["e_abs"], color=PATH_COLOR)
    ax1.set_ylabel("|e| [m]")
    ax1.set_title("orbit error (actual plane) and barrier error (transformed plane)")
    ax2.plot(cols["t"], cols["E_abs"], color=PATH_COLOR, label="|E| (true)")
    ax2.plot(cols["t"], cols["E_meas_abs"], color="0.6", lw=0.6, label="|E| (measured)")
    ax2.axhline(law.delta_T, color=FENCE_COLOR, ls="--", label="delta_T")
    ax2.set_ylabel("|E|")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=8)
    return fig


def commands_figure(scenario: Scenario, cols: dict[str, np.ndarray]):
    """omega and both wheel speeds against time, with the wheel-speed limit (when finite)."""
    geo = scenario.geometry
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    ax1.plot(cols["t"], cols["omega_cmd"], color=PATH_COLOR)
    ax1.axhline(
        scenario.robot.speed / geo.orbit.radius * direction_sign(geo.orbit.direction),
        color=ORBIT_COLOR,
        ls="--",
        label="v / r_d",
    )
    ax1.set_ylabel("omega [rad/s]")
    ax1.legend(fontsize=8)
    limit = scenario.robot.dimensions.wheel_speed_limit_mps
    ax2.plot(cols["t"], cols["v_left_mps"], label="left", lw=1.0)
    ax2.plot(cols["t"], cols["v_right_mps"], label="right", lw=1.0)
    if np.isfinite(limit):
        for sign in (1, -1):
            label = f"wheel-speed limit ±{limit:g} m/s" if sign > 0 else None
            ax2.axhline(sign * limit, color=FENCE_COLOR, ls="--", lw=0.8, label=label)
    ax2.set_ylabel("wheel speed [m/s]")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=8)
    return fig


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
