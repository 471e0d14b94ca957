"""A run's ``summary.json`` mapping from the batch kernel's reductions.

The same keys and values as ``runs.runlog.summarize`` gives for the scalar loop's log: the
kernel keeps, instead of the log, the extremes and counts that function reads off it.
The batch/local equality tests (``tests/test_batch.py``) hold the two together.
"""

from __future__ import annotations

from typing import Any

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.bounds import Thm6Bounds
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.errors import run_exit_code
from geofence_mujoco.runs.results import RunSummary
from geofence_mujoco.runs.runlog import effort_keys, scenario_keys, thm6_report
from geofence_mujoco.sweep.batch.kernel import ChunkResult
from geofence_mujoco.sweep.batch.params import LoopShape


def run_summary(
    scenario: Scenario,
    law: MobiusLaw,
    robust: dict[str, Any],
    shape: LoopShape,
    res: ChunkResult,
    i: int,
    wall_s: float,
) -> dict[str, Any]:
    """The summary of run ``i`` of a chunk (a :class:`RunSummary`, as ``summary.json`` holds it).

    Args:
        robust: ``summary.robust`` without the slip estimate (``RobustSetup.to_dict()``).
        wall_s: the run's share of the chunk's wall time [s].
    """
    n, dt = shape.n_steps, shape.dt_s
    min_margin = float(res.min_fence_margin_m[i])
    body = min_margin - scenario.robot.dimensions.body_radius_m
    final = float(res.final_max_orbit_error_m[i])
    max_e = float(res.max_error_abs[i])
    duration = float(n * dt)
    law_steps = n - int(res.prealign_steps[i])
    return RunSummary(**{
        **scenario_keys(scenario, law),
        "duration_s": duration,
        "contained": min_margin > 0.0,
        "body_contained": body > 0.0,
        "min_fence_margin_m": min_margin,
        "min_body_margin_m": body,
        "final_orbit_error_m": final,
        "converged": final < scenario.controller.convergence_tol,
        "convergence_time_s": convergence_time_s(int(res.last_outside_step[i]), n, dt),
        "max_E_over_delta_T": max_e / law.delta_T,
        "max_E_over_delta_robust": max_e / law.barrier_delta,
        "max_E_meas_over_delta_T": float(res.max_error_meas_abs[i]) / law.delta_T,
        "clamped_steps": int(res.clamped_steps[i]),
        "saturated_fraction": float(res.limit_steps[i] / n),
        "max_wheel_speed_mps": float(res.max_wheel_mps[i]),
        "max_abs_omega_cmd_radps": float(res.max_abs_omega[i]),
        **effort_keys(float(res.sum_abs_omega_law[i]), float(res.max_omega_step_law[i]), law_steps, dt),
        "prealigned": int(res.prealign_steps[i]) > 0,
        "prealign_time_s": int(res.prealign_steps[i]) * dt,
        "thm6": _thm6(res.thm6[i], res, i) if res.thm6 is not None else None,
        "wall_time_s": wall_s,
        "realtime_factor": float(duration / max(wall_s, 1e-12)),
        "status": "ok",
        "warnings": (),
        "robust": {**robust, "course_tau_slip_s": _course_tau(shape, res, i)},
        "exit_code": run_exit_code(finished=True, contained=min_margin > 0.0),
    }).to_dict()  # fmt: skip


def convergence_time_s(last_outside_step: int, n_steps: int, dt_s: float) -> float | None:
    """``runlog.convergence_time`` from the last step off the orbit (-1: none; the last step:
    never converged, None) [s]."""
    if last_outside_step < 0:
        return 0.0
    if last_outside_step == n_steps - 1:
        return None
    return float((last_outside_step + 1) * dt_s)


def _course_tau(shape: LoopShape, res: ChunkResult, i: int) -> float | None:
    """The course estimate's final slip time [s]; None without course compensation (the ideal
    unicycle has no slip)."""
    return float(res.course_tau_slip_s[i]) if shape.course_compensation else None


def _thm6(bounds: Thm6Bounds | str, res: ChunkResult, i: int) -> dict[str, Any]:
    """``runlog.thm6_check`` from the chunk's reductions (``bounds``: the bounds or why none)."""
    if isinstance(bounds, str):
        return {"applicable": False, "reason": bounds}
    return thm6_report(
        bounds,
        float(res.max_error_abs[i]),
        float(res.max_abs_omega_law[i]),
        float(res.max_thm6_distance_m[i]),
    )
