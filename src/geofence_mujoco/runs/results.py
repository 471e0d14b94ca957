"""Typed results: a run's summary (``summary.json``) and a scenario's a-priori check
(``check --json``).

Each is a frozen dataclass whose fields are the JSON keys, each with a one-line description
(``metadata["doc"]``) from which the README's tables are generated. ``to_dict()`` gives the
JSON mapping; keys marked optional are left out while they are None.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from geofence_mujoco.config.schema import Backend
from geofence_mujoco.core.control import Direction
from geofence_mujoco.core.geometry import Root
from geofence_mujoco.errors import ConfigError

Status = Literal["ok", "simulation_error"]
"""``ok``: the loop ran to the end; ``simulation_error``: it stopped early (see ``error``)."""


def _key(doc: str, *, optional: bool = False, default: Any = dataclasses.MISSING, json: str = "") -> Any:
    meta = {"doc": doc, "optional": optional, "json": json}
    if optional:
        return field(default=None, metadata=meta)
    return field(default=default, metadata=meta)


class _Result:
    """``to_dict`` and ``from_dict`` for the result dataclasses."""

    def to_dict(self) -> dict[str, Any]:
        """The JSON mapping: every key in field order, optional ones only when set."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if f.metadata.get("optional") and value is None:
                continue
            out[f.metadata["json"] or f.name] = _plain(value)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Any:
        """Rebuild from :meth:`to_dict` output (e.g. a ``summary.json`` read back).

        Raises:
            ConfigError: ``data`` is not a mapping, or lacks required keys (named).
        """
        if not isinstance(data, Mapping):
            raise ConfigError("data", data, f"must be a mapping of {cls.__name__} keys (as to_dict gives)")
        fields = dataclasses.fields(cls)  # type: ignore[arg-type]
        names = {f.metadata["json"] or f.name: f.name for f in fields}
        required = [k for k, f in zip(names, fields, strict=True) if _required(f)]
        missing = [k for k in required if k not in data]
        if missing:
            raise ConfigError(
                "data", f"{len(data)} keys", f"lacks the {cls.__name__} keys {', '.join(missing)}"
            )
        return cls(**{names[k]: v for k, v in data.items() if k in names})

    @classmethod
    def key_docs(cls) -> list[tuple[str, str]]:
        """(key, description) of every field, for the README's tables."""
        return [(f.metadata["json"] or f.name, f.metadata["doc"]) for f in dataclasses.fields(cls)]  # type: ignore[arg-type]


def _required(f: dataclasses.Field) -> bool:
    return f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING


def _plain(value: Any) -> Any:
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True, kw_only=True)
class RunSummary(_Result):
    """The ``summary.json`` of a run. Containment and errors are judged on the TRUE pose."""

    scenario: str = _key("scenario name")
    backend: Backend = _key("physics or kinematic")
    seed: int = _key("sensors.seed")
    duration_s: float = _key("simulated time [s]")
    root: Root = _key("the Möbius root used: small (alpha_s) or large (alpha_l)")
    direction: Direction = _key("ccw or cw")
    alpha: float = _key("the chosen root alpha (eq. mobius_rrot)")
    sigma: float = _key("sigma of eq. sigma")
    delta_T: float = _key("delta_T of eq. delta_transformed")
    E0: float = _key("|E(0)| at the start pose")
    robot: dict[str, Any] = _key(
        "robot.preset and the dimensions in force (the preset's, with explicit keys put in)"
    )
    contained: bool = _key("the robot centre stayed strictly inside the fence at every control step")
    body_contained: bool = _key("the whole body disc (robot.body_radius) stayed inside")
    min_fence_margin_m: float = _key("smallest distance of the centre inside the fence [m]")
    min_body_margin_m: float = _key("smallest distance of the body disc inside the fence [m]")
    fence_margin_m: float = _key("controller.fence_margin [m]")
    final_orbit_error_m: float = _key("largest ||p - c_orbit| - r_orbit| over the last 10 % of the run [m]")
    converged: bool = _key("final_orbit_error_m < controller.convergence_tol")
    convergence_time_s: float | None = _key(
        "first time after which |orbit error| stays below convergence_tol [s]; null: never"
    )
    max_E_over_delta_T: float | None = _key("largest true |E| / delta_T under the law")
    max_E_over_delta_robust: float | None = _key("largest true |E| / delta' (the robust barrier)")
    max_E_meas_over_delta_T: float | None = _key("largest measured |E| / delta_T")
    clamped_steps: int = _key("control steps with |E| >= delta (barrier floor in use)")
    saturated_fraction: float = _key("share of control steps with a wheel at its limit")
    max_wheel_speed_mps: float = _key("largest commanded wheel speed [m/s]")
    max_abs_omega_cmd_radps: float = _key("largest |omega| commanded [rad/s]")
    mean_abs_omega_cmd_radps: float | None = _key(
        "mean |omega| commanded on the law's steps: the turning effort [rad/s]"
    )
    max_abs_omega_rate_radps2: float | None = _key(
        "largest change of the commanded omega between consecutive law steps, per second [rad/s^2]"
    )
    prealigned: bool = _key("the robot first turned in place to a feasible heading")
    prealign_time_s: float = _key("time spent pre-aligning [s]")
    thm6: dict[str, Any] | None = _key(
        "Theorem thm6 bounds from the first law step and whether the run kept them"
    )
    wall_time_s: float = _key("wall-clock time of the loop [s]")
    realtime_factor: float = _key("simulated time / wall_time_s")
    robust: dict[str, Any] = _key(
        "the robust layer: each part on or off, kappa in force, max_gain_per_s, delta_robust, "
        "each margin term, margin_region (global, or local where controller.robust.local_margin "
        "gave the start its own), local_region (where that margin was taken) and "
        "margin_global_total, the final slip estimate course_tau_slip_s (CBF law: law cbf, its "
        "parts, the gains in force, h_margin_m2 and its terms)"
    )
    cbf_active_fraction: float | None = _key(
        "CBF law: share of law steps where the barrier constraint moved the command (absent for "
        "the other laws)",
        optional=True,
    )
    cbf_conflict_steps: int | None = _key(
        "CBF law: law steps where the constraint and the wheels' bound could not both be met, so "
        "the safest bound command was sent (absent for the other laws)",
        optional=True,
    )
    cbf_min_h_m2: float | None = _key(
        "CBF law: smallest barrier h_c = (R_f - rho)^2 - |p_c - c_f|^2 at the TRUE pose over the law "
        "steps [m^2] (>= 0 keeps the body centre inside; absent for the other laws)",
        optional=True,
    )
    status: Status = _key("ok, or simulation_error when the loop stopped early")
    warnings: tuple[str, ...] = _key("MuJoCo warnings raised during the run")
    exit_code: int = _key("the command's exit code for this run (0 ok, 1 breach, 3 simulation error)")
    error: str | None = _key("the simulation error, when status is simulation_error", optional=True)
    video: dict[str, Any] | None = _key(
        "the MP4: path, frames, size, encoder (when one was written)", optional=True
    )
    view: dict[str, Any] | None = _key(
        "the interactive viewer's session: pushes, speed (view only)", optional=True
    )


@dataclass(frozen=True, kw_only=True)
class CheckResult(_Result):
    """The a-priori figures of a scenario (``geofence-mujoco check --json``)."""

    scenario: str = _key("scenario name")
    backend: Backend = _key("physics or kinematic")
    lam: float = _key("lambda of the standard form (eq. standard_form)", json="lambda")
    mu: float = _key("mu of the standard form")
    alpha_s: float = _key("the small root (trajectory-constraining)")
    alpha_l: float = _key("the large root (obstacle-avoidance)")
    root: Root = _key("the root used")
    alpha: float = _key("the chosen root")
    sigma: float = _key("sigma of eq. sigma")
    sign_delta: float = _key("the sign of delta in eq. delta_transformed")
    direction: Direction = _key("ccw or cw")
    orbit_image_radius: float = _key("radius of the orbit's image |w|")
    fence_image_radius: float = _key("radius of the fence's image")
    delta_T: float = _key("delta_T of eq. delta_transformed")
    fence_margin_m: float = _key("controller.fence_margin [m]")
    rho0: tuple[float, float] = _key("the start's image rho(0) in the transformed plane")
    gamma0_deg: float = _key("the start heading's image gamma(0) [deg]")
    E0: float = _key("|E(0)|")
    feasible: bool = _key("|E(0)| < delta (delta' with the robust layer)")
    paper_feasible: bool = _key("|E(0)| < delta_T (the paper's condition)")
    heading_deg: float = _key("robot.start.heading_deg")
    heading_window_deg: tuple[tuple[float, float], ...] = _key(
        "feasible start headings at the start position [deg]"
    )
    heading_window_width_deg: float = _key("total width of heading_window_deg [deg]")
    paper_heading_window_deg: tuple[tuple[float, float], ...] = _key(
        "the paper's window (|E| < delta_T) [deg]"
    )
    paper_heading_window_width_deg: float = _key("its width [deg]")
    best_heading_deg: float = _key("the heading with the smallest |E(0)| [deg]")
    robust: dict[str, Any] = _key("the robust layer resolved to numbers (as in summary.json)")
    robot: dict[str, Any] = _key("robot.preset and the dimensions in force (as in summary.json)")
    prealign: bool = _key("robot.prealign")
    omega_bound: float | None = _key("Theorem thm6 bound on |omega| [rad/s]; null when infeasible")
    omega_bound_tight: float | None = _key("its tighter form [rad/s]")
    omega_wheel_max_radps: float = _key("largest |omega| the wheels allow at robot.speed [rad/s]")
    omega_bound_fits_wheels: bool | None = _key("omega_bound <= omega_wheel_max_radps")
    E_bound: float | None = _key("Theorem thm6 bound on |E|")
    position_bound: dict[str, Any] | None = _key("Theorem thm6 disc that holds the robot: center, radius [m]")
    steady_state_omega_radps: float = _key("v / r_d, the turn rate on the orbit [rad/s]")
    kappa: float = _key("kappa in force (after auto and the delta' rescaling)")
    kappa_given: float | str = _key("controller.kappa as given")
    barrier_gain_per_s: float = _key("kappa / delta^2, the heading gain near the orbit [1/s]")
    kappa_exceeds_plant: bool = _key("barrier_gain_per_s is more than the plant follows")
    gain_cap_binds_at_orbit: bool = _key(
        "barrier_gain_per_s >= the gain cap: kappa no longer changes the run"
    )
    barrier_time_constant_s: float = _key("decay time of |E| near the orbit [s]")
    kappa_note: str = _key("how kappa acts")
    estimate_time_s: float = _key("estimated run time without video [s]")
    estimate_memory_bytes: int = _key("estimated peak memory [bytes]")
    robot_warnings: tuple[str, ...] = _key(
        "what the robot cannot do here, known in advance (a body crossing the fence; on physics: tip, slide)",
        default=(),
    )
    local_margin_warnings: tuple[str, ...] = _key(
        "what controller.robust.local_margin does for this start when it is on: nothing (no "
        "sampled margin), none for this start, or a margin over measured allowances",
        default=(),
    )
    cbf: dict[str, Any] | None = _key(
        "CBF law only: feasible_start (h_c(0) >= h_margin, constraint met), h0_m2, heading_window_deg, "
        "best_heading_deg, turn_rate_bound_radps against omega_wheel_max_radps, guaranteed "
        "(omega_max >= v / rho), h_margin_m2 and its terms, the gains in force",
        optional=True,
    )

    @property
    def runnable(self) -> bool:
        """Whether ``run`` will start: feasible, or pre-alignment is on (the CBF law: its own
        feasible start; it does not pre-align)."""
        if self.cbf is not None:
            return bool(self.cbf["feasible_start"])
        return self.feasible or self.prealign


@dataclass(frozen=True)
class RunResult:
    """What :func:`geofence_mujoco.run` returns.

    Attributes:
        summary: the run's summary (``summary.json``).
        log: each ``log.csv`` column name mapped to its numpy array (one row per control step).
        out_dir: the run folder written, or None when nothing was written.
    """

    summary: RunSummary
    log: dict[str, np.ndarray]
    out_dir: Path | None = None

    @property
    def exit_code(self) -> int:
        """The command's exit code for this run (0 contained, 1 breach, 3 simulation error)."""
        return self.summary.exit_code

    def to_pandas(self) -> Any:
        """The log as a ``pandas.DataFrame`` (needs the optional extra ``geofence-mujoco[pandas]``).

        Raises:
            ImportError: pandas is not installed (the message says how to install it).
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError(
                "RunResult.to_pandas needs pandas: pip install 'geofence-mujoco[pandas]' (or pandas)"
            ) from None
        return pd.DataFrame(self.log)
