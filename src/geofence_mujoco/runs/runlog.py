"""From loop arrays to the run's products: derived log columns, ``summary.json``, ``log.csv``.

Containment and the paper's guarantees are judged on the TRUE pose; the ``*_meas`` columns
and ``E_meas_abs`` show what the controller saw. Derived columns are computed vectorised
after the run, off the control loop's hot path.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.bounds import Thm6Bounds, thm6_bounds
from geofence_mujoco.core.cbf import CbfLaw
from geofence_mujoco.core.control import MobiusLaw, direction_sign
from geofence_mujoco.core.feasibility import initial_error
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.errors import run_exit_code
from geofence_mujoco.loop.assembly import start_pose
from geofence_mujoco.loop.cbf_controller import FilterStats
from geofence_mujoco.loop.closed_loop import LOOP_COLUMN_DOCS, PHASE_LAW, LoopResult
from geofence_mujoco.progress import progress_bar
from geofence_mujoco.runs.results import RunSummary

FINAL_WINDOW_SHARE = 0.10
"""final_orbit_error_m is the max |orbit error| over this last share of the run [-]."""
BOUND_RTOL = 1e-6
"""Relative slack when checking the thm6 bounds against a simulated run [-]."""
SATURATION_TOL_MPS = 1e-9
"""A wheel within this of its limit counts as at its limit [m/s]."""

CSV_COLUMNS = (
    "t", "phase", "x", "y", "heading_rad", "x_meas", "y_meas", "heading_meas_rad",
    "omega_cmd", "v_left_mps", "v_right_mps", "v_left_meas_mps", "v_right_meas_mps",
    "saturated", "E_abs", "E_meas_abs", "clamped", "delta_T", "fence_margin_m",
    "body_margin_m", "orbit_error_m", "e_abs", "rho_x", "rho_y", "gamma_rad",
)  # fmt: skip
_INTEGER_COLUMNS = frozenset({"phase", "saturated", "clamped"})
DERIVED_COLUMN_DOCS: dict[str, str] = {
    "E_abs": "true |E| (eq. error_transformed_plane)",
    "E_meas_abs": "|E| at the measured pose (empty while pre-aligning)",
    "delta_T": "delta_T (eq. delta_transformed)",
    "fence_margin_m": "distance of the true centre inside the fence [m]; < 0 outside",
    "body_margin_m": "fence_margin_m minus the body radius [m]",
    "orbit_error_m": "|p - c_orbit| - r_orbit [m]",
    "e_abs": "|e| of eq. error [m]",
    "rho_x": "real part of rho = f(r), the transformed position (eq. position_trnsformed_plane)",
    "rho_y": "imaginary part of rho",
    "gamma_rad": "heading in the transformed plane [rad]",
}
"""What each derived ``log.csv`` column holds."""
COLUMN_DOCS = {**LOOP_COLUMN_DOCS, **DERIVED_COLUMN_DOCS}
"""Every ``log.csv`` column (:data:`CSV_COLUMNS`) and what it holds."""


def derive_columns(scenario: Scenario, law: MobiusLaw, loop: LoopResult) -> dict[str, np.ndarray]:
    """Add the true-state columns of :data:`CSV_COLUMNS` to the loop's arrays."""
    cols = dict(loop.columns)
    x, y, heading = cols["x"], cols["y"], cols["heading_rad"]
    z = x + 1j * y
    state = law.transformed_state(x, y, heading)
    measured = law.transformed_state(cols["x_meas"], cols["y_meas"], cols["heading_meas_rad"])
    cols["E_meas_abs"] = np.where(cols["phase"] == PHASE_LAW, np.abs(measured.error), np.nan)
    geo = scenario.geometry
    fence = Circle(geo.fence.center, geo.fence.radius)
    orbit_center = complex(*geo.orbit.center)
    cols["E_abs"] = np.abs(state.error)
    cols["delta_T"] = np.full_like(x, law.delta_T)
    cols["fence_margin_m"] = fence.margin(z)
    cols["body_margin_m"] = cols["fence_margin_m"] - scenario.robot.dimensions.body_radius_m
    cols["orbit_error_m"] = np.abs(z - orbit_center) - geo.orbit.radius
    # eq. ``error`` in world units: e = (r - c_d) +- i r_d e^{i theta}
    turn = 1j * direction_sign(geo.orbit.direction) * geo.orbit.radius
    cols["e_abs"] = np.abs(z - orbit_center + turn * np.exp(1j * heading))
    cols["rho_x"], cols["rho_y"] = state.rho.real, state.rho.imag
    cols["gamma_rad"] = np.angle(state.heading_unit)
    return cols


def turning_effort(omega_law_radps: np.ndarray, dt_s: float) -> dict[str, float | None]:
    """The summary's turning-effort keys from the commanded omega of the law's steps."""
    steps = omega_law_radps.size
    max_step = float(np.max(np.abs(np.diff(omega_law_radps)))) if steps > 1 else 0.0
    return effort_keys(float(np.sum(np.abs(omega_law_radps))), max_step, steps, dt_s)


def effort_keys(sum_abs_omega_radps: float, max_step_radps: float, law_steps: int, dt_s: float) -> dict:
    """Mean |omega| commanded on the law's steps, and the largest change of the command from one
    law step to the next per second (None without law steps, or without two of them)."""
    return {
        "mean_abs_omega_cmd_radps": sum_abs_omega_radps / law_steps if law_steps > 0 else None,
        "max_abs_omega_rate_radps2": max_step_radps / dt_s if law_steps > 1 else None,
    }


def convergence_time(t: np.ndarray, orbit_error_m: np.ndarray, tol_m: float) -> float | None:
    """First time after which |orbit error| stays below ``tol_m``; None if it never does."""
    outside = np.flatnonzero(np.abs(orbit_error_m) >= tol_m)
    if outside.size == 0:
        return float(t[0])
    if outside[-1] == t.size - 1:
        return None
    return float(t[outside[-1] + 1])


def summarize(
    scenario: Scenario,
    law: MobiusLaw,
    loop: LoopResult,
    cols: dict[str, np.ndarray],
    *,
    robust: dict[str, Any],
    warnings: list[str],
    error: str | None = None,
    view: dict[str, Any] | None = None,
    cbf: dict[str, Any] | None = None,
) -> RunSummary:
    """The run's :class:`~geofence_mujoco.runs.results.RunSummary`.

    Args:
        robust: the robust layer's numbers (``RobustSetup.to_dict()`` and the slip estimate).
        warnings: MuJoCo warnings of the run.
        error: the simulation error that ended the loop early, or None.
        view: the interactive viewer's session figures (``view`` only).
        cbf: the CBF law's ``cbf_*`` keys (:func:`cbf_keys`); None for the other laws.
    """
    robot, ctrl = scenario.robot, scenario.controller
    t = cols["t"]
    n = t.size
    final = slice(min(n - 1, math.floor(n * (1.0 - FINAL_WINDOW_SHARE))), n)
    law_rows = cols["phase"] == PHASE_LAW
    wheel_abs = np.maximum(np.abs(cols["v_left_mps"]), np.abs(cols["v_right_mps"]))
    at_limit = wheel_abs >= robot.dimensions.wheel_speed_limit_mps - SATURATION_TOL_MPS
    conv_t = convergence_time(t, cols["orbit_error_m"], ctrl.convergence_tol)
    contained = bool(np.all(cols["fence_margin_m"] > 0.0))
    status = "ok" if error is None else "simulation_error"
    return RunSummary(**{
        **scenario_keys(scenario, law),
        "duration_s": float(n * scenario.control_period_s),
        "contained": contained,
        "body_contained": bool(np.all(cols["body_margin_m"] > 0.0)),
        "min_fence_margin_m": float(np.min(cols["fence_margin_m"])),
        "min_body_margin_m": float(np.min(cols["body_margin_m"])),
        "final_orbit_error_m": float(np.max(np.abs(cols["orbit_error_m"][final]))),
        "converged": bool(float(np.max(np.abs(cols["orbit_error_m"][final]))) < ctrl.convergence_tol),
        "convergence_time_s": conv_t,
        "max_E_over_delta_T": float(np.max(cols["E_abs"][law_rows]) / law.delta_T)
        if law_rows.any()
        else None,
        "max_E_over_delta_robust": float(np.max(cols["E_abs"][law_rows]) / law.barrier_delta)
        if law_rows.any()
        else None,
        "max_E_meas_over_delta_T": float(np.nanmax(cols["E_meas_abs"]) / law.delta_T)
        if law_rows.any()
        else None,
        "clamped_steps": int(np.sum(cols["clamped"])),
        "saturated_fraction": float(np.mean(at_limit)),
        "max_wheel_speed_mps": float(np.max(wheel_abs)),
        "max_abs_omega_cmd_radps": float(np.max(np.abs(cols["omega_cmd"]))),
        **turning_effort(cols["omega_cmd"][law_rows], scenario.control_period_s),
        "prealigned": loop.prealign_time_s > 0.0,
        "prealign_time_s": loop.prealign_time_s,
        "thm6": thm6_check(law, cols) if law_rows.any() else None,
        "wall_time_s": loop.wall_time_s,
        "realtime_factor": float(n * scenario.control_period_s / max(loop.wall_time_s, 1e-12)),
        "robust": robust,
        "status": status,
        "warnings": tuple(warnings),
        "exit_code": run_exit_code(finished=error is None, contained=contained),
        "error": error,
        "view": view,
        **(cbf or {}),
    })  # fmt: skip


def cbf_keys(law: CbfLaw, cols: dict[str, np.ndarray], stats: FilterStats | None) -> dict[str, Any]:
    """The summary's ``cbf_*`` keys of a CBF-law run: the filter's active share and conflict
    steps from its record (None where the controller kept none, as in the viewer), and the
    smallest barrier h_c at the true pose over the law steps."""
    law_rows = cols["phase"] == PHASE_LAW
    h, _ = law.barrier(cols["x"][law_rows], cols["y"][law_rows], cols["heading_rad"][law_rows])
    return {
        "cbf_active_fraction": stats.active_fraction if stats is not None else None,
        "cbf_conflict_steps": stats.conflict_steps if stats is not None else None,
        "cbf_min_h_m2": float(np.min(h)) if h.size else None,
    }


def scenario_keys(scenario: Scenario, law: MobiusLaw) -> dict[str, Any]:
    """The summary keys that depend on the scenario and its law only, not on the run."""
    x0, y0, h0 = start_pose(scenario)
    return {
        "scenario": scenario.name,
        "backend": scenario.backend,
        "seed": scenario.sensors.seed,
        "root": scenario.controller.root,
        "direction": scenario.geometry.orbit.direction,
        "alpha": law.geometry.alpha,
        "sigma": law.sigma,
        "delta_T": law.delta_T,
        "E0": initial_error(law, x0, y0, h0),
        "robot": scenario.robot.resolved(),
        "fence_margin_m": scenario.controller.fence_margin,
    }


def thm6_check(law: MobiusLaw, cols: dict[str, np.ndarray]) -> dict[str, Any]:
    """Theorem ``thm6`` bounds from the first law step, and whether the run kept them.

    They are guaranteed for the continuous, noise-free, unsaturated law; a sampled,
    noisy or saturated run may exceed them, which is what this reports.
    """
    law_rows = np.flatnonzero(cols["phase"] == PHASE_LAW)
    k0 = law_rows[0]
    x, y, heading = cols["x"][k0], cols["y"][k0], cols["heading_rad"][k0]
    try:
        bounds = thm6_bounds(law, float(x), float(y), float(heading))
    except ValueError as err:
        return {"applicable": False, "reason": str(err)}
    sl = slice(k0, None)
    z = cols["x"][sl] + 1j * cols["y"][sl]
    center = complex(*bounds.position_center_xy_m)
    max_error = float(np.max(cols["E_abs"][sl]))
    max_omega = float(np.max(np.abs(cols["omega_cmd"][sl])))
    max_dist = float(np.max(np.abs(z - center)))
    return thm6_report(bounds, max_error, max_omega, max_dist)


def thm6_report(bounds: Thm6Bounds, max_error: float, max_omega: float, max_dist: float) -> dict[str, Any]:
    """``summary.thm6``: each bound of a run and whether the run's extreme (|E|, |omega| [rad/s],
    distance from the position disc's centre [m]) kept it, with :data:`BOUND_RTOL` slack."""
    slack = 1.0 + BOUND_RTOL
    return {
        "applicable": True,
        "Theta": bounds.theta_ratio,
        "E_bound": bounds.error_abs_max,
        "max_E": max_error,
        "E_bound_held": max_error <= bounds.error_abs_max * slack,
        "omega_bound_radps": bounds.omega_max_radps,
        "omega_bound_tight_radps": bounds.omega_max_tight_radps,
        "max_abs_omega_radps": max_omega,
        "omega_bound_held": max_omega <= bounds.omega_max_radps * slack,
        "position_bound_center_xy_m": list(bounds.position_center_xy_m),
        "position_bound_radius_m": bounds.position_radius_m,
        "position_bound_held": max_dist <= bounds.position_radius_m * slack,
    }


def write_csv(path: Path, cols: dict[str, np.ndarray]) -> None:
    """One row per control step, the columns of :data:`CSV_COLUMNS`, fixed precision."""
    with path.open("w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(CSV_COLUMNS) + "\n")
        formats = ["%d" if c in _INTEGER_COLUMNS else "%.10g" for c in CSV_COLUMNS]
        data = np.column_stack([cols[c] for c in CSV_COLUMNS])
        np.savetxt(fh, data, fmt=formats, delimiter=",")


def dumps_json(data: Any) -> str:
    """Strict, pretty JSON: NaN and infinity become null, so any JSON reader accepts it."""
    return json.dumps(_finite(data), indent=2, allow_nan=False)


def write_json(path: Path, data: Any) -> None:
    """:func:`dumps_json` of ``data`` (a mapping, or a result with ``to_dict()``) into ``path``."""
    if hasattr(data, "to_dict"):
        data = data.to_dict()
    path.write_text(dumps_json(data) + "\n", encoding="utf-8")


def _finite(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, float | np.floating):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def make_progress(total_steps: int, label: str, enabled: bool) -> Callable[[int, float], None] | None:
    """A tqdm progress callback for the loop, or None when output is not a terminal."""
    bar = progress_bar(total_steps, label, "step", enabled=enabled)
    if bar is None:
        return None

    def update(step: int, _t: float) -> None:
        bar.update(1)
        if step == total_steps - 1:
            bar.close()

    return update
