"""PNG figures of a run, after the paper's Figs. ``plot1`` and ``plot2``.

* ``trajectory.png``: actual plane, fence, controller fence (if shrunk), orbit, path.
* ``transformed.png``: transformed plane, the concentric images f(C), f(C') and rho(t).
* ``errors.png``: |e| (eq. ``error``) and |E| against time, with delta_T.
* ``commands.png``: omega and both wheel speeds against time, with the wheel limit.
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
DPI = 110


def _circle(ax, circle_points: np.ndarray, color: str, label: str, style: str = "-") -> None:
    ax.plot(circle_points.real, circle_points.imag, style, color=color, lw=1.6, label=label)


def plot_run(scenario: Scenario, law: MobiusLaw, cols: dict[str, np.ndarray], out_dir: Path) -> list[Path]:
    """Write the four figures into ``out_dir`` and return their paths."""
    geo = scenario.geometry
    fence = Circle(geo.fence.center, geo.fence.radius)
    orbit = Circle(geo.orbit.center, geo.orbit.radius)
    written = []

    fig, ax = plt.subplots(figsize=(6, 6))
    _circle(ax, fence.points(), FENCE_COLOR, "geofence C'")
    if scenario.controller.fence_margin > 0.0:
        _circle(ax, law.geometry.fence.points(), FENCE_COLOR, "fence used by the controller", "--")
    _circle(ax, orbit.points(), ORBIT_COLOR, "desired orbit C")
    ax.plot(cols["x"], cols["y"], color=PATH_COLOR, lw=1.0, label="robot (true)")
    ax.plot(cols["x"][0], cols["y"][0], "o", color="k", ms=5, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{scenario.name}: actual plane")
    ax.legend(loc="upper right", fontsize=8)
    written.append(_save(fig, out_dir / "trajectory.png"))

    fig, ax = plt.subplots(figsize=(6, 6))
    angle = np.linspace(0.0, 2.0 * np.pi, 256)
    unit = np.exp(1j * angle)
    _circle(ax, law.geometry.fence_image_radius * unit, FENCE_COLOR, "f(C')")
    _circle(ax, law.geometry.orbit_image_radius * unit, ORBIT_COLOR, "f(C)")
    ax.plot(cols["rho_x"], cols["rho_y"], color=PATH_COLOR, lw=1.0, label="rho(t)")
    ax.plot(cols["rho_x"][0], cols["rho_y"][0], "o", color="k", ms=5, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("Re rho")
    ax.set_ylabel("Im rho")
    ax.set_title(f"transformed plane, alpha = {law.geometry.alpha:.4g} ({scenario.controller.root} root)")
    ax.legend(loc="upper right", fontsize=8)
    written.append(_save(fig, out_dir / "transformed.png"))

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
    written.append(_save(fig, out_dir / "errors.png"))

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
    for sign in (1, -1):
        ax2.axhline(sign * limit, color=FENCE_COLOR, ls="--", lw=0.8)
    ax2.set_ylabel("wheel speed [m/s]")
    ax2.set_xlabel("t [s]")
    ax2.legend(fontsize=8)
    written.append(_save(fig, out_dir / "commands.png"))
    return written


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
