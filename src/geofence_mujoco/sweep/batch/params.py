"""What the batch kernel reads: the loop structure a chunk shares, and each run's numbers.

A chunk's runs share one :class:`LoopShape` (step count, period, latency, robust parts,
saturation strategy); everything else is a :class:`KernelParams`, a frozen dataclass of
arrays with one entry per run. The law's terms are computed once per scenario, in Python
floats, so that the kernel's arithmetic is the scalar loop's.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TypeVar

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.loop.assembly import (
    RobustSetup,
    ramp_accel_mps2,
    robust_parts,
    scenario_plant_facts,
    start_pose,
)
from geofence_mujoco.loop.prealign import turn_limit_radps

Terms = TypeVar("Terms")
"""One of the terms groups of :class:`KernelParams`."""


@dataclass(frozen=True)
class LoopShape:
    """What every run of one chunk shares: the structure of the loop."""

    n_steps: int
    dt_s: float
    latency_steps: int
    saturation: str
    robust: bool
    latency_compensation: bool
    speed_feedback: bool
    course_compensation: bool = False
    """The law is fed the estimated course (a plant that slips: physics only)."""


def loop_shape(scenario: Scenario) -> LoopShape:
    """The :class:`LoopShape` of a (batchable) scenario."""
    parts = robust_parts(scenario)
    return LoopShape(
        scenario.n_control_steps,
        scenario.control_period_s,
        scenario.sensors.latency_steps,
        scenario.robot.saturation,
        scenario.controller.robust.enabled,
        parts["latency_compensation"],
        parts["speed_feedback"],
        parts["course_compensation"],
    )


@dataclass(frozen=True)
class FrameTerms:
    """The world -> standard frame map z~ = (r - origin) * factor (``geometry.StandardFrame``)."""

    origin_x_m: np.ndarray
    origin_y_m: np.ndarray
    factor_re_per_m: np.ndarray
    """Re of e^{-i rotation} / scale [1/m]."""
    factor_im_per_m: np.ndarray
    """Im of e^{-i rotation} / scale [1/m]."""
    rotation_rad: np.ndarray
    cos_rotation: np.ndarray
    sin_rotation: np.ndarray


@dataclass(frozen=True)
class LawTerms:
    """The Möbius law's constants (``control.MobiusLaw``), and products of them the kernel reuses."""

    alpha: np.ndarray
    sign_delta: np.ndarray
    """sgn(1/alpha - alpha) [-]."""
    sigma: np.ndarray
    inv_sigma: np.ndarray
    speed_mps: np.ndarray
    """The law's constant forward speed v [m/s]."""
    speed_std_per_s: np.ndarray
    """v / r_d [orbit radii / s]."""
    rate_gain: np.ndarray
    """|alpha (1 - alpha^2)|: |rho_dot| |1 + alpha z~|^2 per unit standard speed [-]."""
    two_alpha: np.ndarray
    alpha2: np.ndarray
    one_minus_alpha2: np.ndarray
    alpha_factor_re_per_m: np.ndarray
    """Re of alpha * the frame factor [1/m]."""
    alpha_factor_im_per_m: np.ndarray
    """Im of alpha * the frame factor [1/m]."""
    kappa: np.ndarray
    max_gain_per_s: np.ndarray
    """Cap on the barrier gain (inf: none) [1/s]."""
    barrier_delta2: np.ndarray
    """delta^2 of the barrier: delta_T, or the robust layer's delta' [-]."""
    barrier_floor2: np.ndarray
    """Floor of delta^2 - |E|^2: barrier_floor * delta^2 [-]."""

    @cached_property
    def gain_capped(self) -> bool:
        """Whether any run caps its barrier gain."""
        return bool(np.any(np.isfinite(self.max_gain_per_s)))


@dataclass(frozen=True)
class DriveTerms:
    """The differential drive and the speed ramp."""

    separation_m: np.ndarray
    half_separation_m: np.ndarray
    wheel_limit_mps: np.ndarray
    ramp_mps2: np.ndarray
    """Speed ramp of the robust layer (inf without it) [m/s^2]."""
    prealign_turn_radps: np.ndarray
    """Largest turn rate of the pre-alignment [rad/s]."""
    prior_tau_slip_s: np.ndarray
    """The plant's identified slip time, where the course estimate starts (0: none) [s]."""


@dataclass(frozen=True)
class StartTerms:
    """The start pose, and the heading the pre-alignment turns to (0 without it)."""

    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    prealign_target_rad: np.ndarray


@dataclass(frozen=True)
class NoiseTerms:
    """Standard deviations of the pose noise (``loop.sensing.PoseSensor``)."""

    position_std_m: np.ndarray
    heading_std_rad: np.ndarray


@dataclass(frozen=True)
class CircleTerms:
    """The world circles a run is judged by."""

    fence_x_m: np.ndarray
    fence_y_m: np.ndarray
    fence_radius_m: np.ndarray
    """The scenario's fence (not shrunk by ``fence_margin``) [m]."""
    orbit_x_m: np.ndarray
    orbit_y_m: np.ndarray
    orbit_radius_m: np.ndarray
    convergence_tol_m: np.ndarray


@dataclass(frozen=True)
class KernelParams:
    """Every per-run number the kernel reads, grouped by what it describes."""

    frame: FrameTerms
    law: LawTerms
    drive: DriveTerms
    start: StartTerms
    noise: NoiseTerms
    circles: CircleTerms

    @property
    def n_runs(self) -> int:
        """Runs these arrays describe [-]."""
        return int(self.start.x_m.shape[0])

    def map_arrays(self, fn: Callable[[np.ndarray], np.ndarray]) -> KernelParams:
        """A copy with ``fn`` applied to every array (e.g. repeat, index)."""
        return _combine(lambda arrays: fn(arrays[0]), [self])

    def repeated(self, n_runs: int) -> KernelParams:
        """``n_runs`` copies of a one-run :class:`KernelParams`."""
        return self.map_arrays(lambda array: np.full(n_runs, array[0]))

    def with_start(self, start: StartTerms) -> KernelParams:
        """A copy with other start poses."""
        return dataclasses.replace(self, start=start)


def stack(params: Sequence[KernelParams]) -> KernelParams:
    """One :class:`KernelParams` of the runs of ``params``, in order."""
    return _combine(np.concatenate, params)


def concat(groups: Sequence[Terms]) -> Terms:
    """One terms group (e.g. :class:`LawTerms`) of the runs of ``groups``, in order."""
    cls = type(groups[0])
    return cls(
        **{f.name: np.concatenate([getattr(g, f.name) for g in groups]) for f in dataclasses.fields(cls)}
    )


def _combine(fn: Callable[[list[np.ndarray]], np.ndarray], params: Sequence[KernelParams]) -> KernelParams:
    """Apply ``fn`` to the lists of each array over ``params``, group by group."""
    groups = {}
    for group in dataclasses.fields(KernelParams):
        parts = [getattr(p, group.name) for p in params]
        cls = type(parts[0])
        groups[group.name] = cls(
            **{f.name: fn([getattr(g, f.name) for g in parts]) for f in dataclasses.fields(cls)}
        )
    return KernelParams(**groups)


def kernel_params(scenario: Scenario, law: MobiusLaw, setup: RobustSetup) -> KernelParams:
    """The one-run :class:`KernelParams` of a scenario and its law, at the scenario's start."""
    x0, y0, h0 = start_pose(scenario)
    start = {"x_m": x0, "y_m": y0, "heading_rad": h0, "prealign_target_rad": 0.0}
    noise = {
        "position_std_m": scenario.sensors.position_noise_std,
        "heading_std_rad": math.radians(scenario.sensors.heading_noise_std_deg),
    }
    return KernelParams(
        frame=frame_terms(law),
        law=law_terms(law),
        drive=_one_run(DriveTerms, _drive_terms(scenario, setup)),
        start=_one_run(StartTerms, start),
        noise=_one_run(NoiseTerms, noise),
        circles=_one_run(CircleTerms, _circle_terms(scenario)),
    )


def _one_run(cls, values: dict[str, float]):
    """A terms group of one run from its values."""
    return cls(**{name: np.array([value], dtype=float) for name, value in values.items()})


def frame_terms(law: MobiusLaw) -> FrameTerms:
    """The one-run :class:`FrameTerms` of a law's geometry."""
    frame = law.geometry.frame
    factor = complex(frame.to_standard(frame.origin + 1.0))
    return _one_run(
        FrameTerms,
        {
            "origin_x_m": frame.origin.real,
            "origin_y_m": frame.origin.imag,
            "factor_re_per_m": factor.real,
            "factor_im_per_m": factor.imag,
            "rotation_rad": frame.rotation_rad,
            "cos_rotation": math.cos(frame.rotation_rad),
            "sin_rotation": math.sin(frame.rotation_rad),
        },
    )


def law_terms(law: MobiusLaw) -> LawTerms:
    """The one-run :class:`LawTerms` of a law."""
    g = law.geometry
    factor = complex(g.frame.to_standard(g.frame.origin + 1.0))
    a, delta = g.alpha, law.barrier_delta
    return _one_run(
        LawTerms,
        {
            "alpha": a,
            "sign_delta": g.sign_delta,
            "sigma": law.sigma,
            "inv_sigma": 1.0 / law.sigma,
            "speed_mps": law.speed_mps,
            "speed_std_per_s": law.speed_std,
            "rate_gain": abs(a * (1.0 - a * a)),
            "two_alpha": 2.0 * a,
            "alpha2": a * a,
            "one_minus_alpha2": 1.0 - a * a,
            "alpha_factor_re_per_m": a * factor.real,
            "alpha_factor_im_per_m": a * factor.imag,
            "kappa": law.kappa,
            "max_gain_per_s": law.max_gain,
            "barrier_delta2": delta * delta,
            "barrier_floor2": law.barrier_floor * delta * delta,
        },
    )


def _drive_terms(scenario: Scenario, setup: RobustSetup) -> dict[str, float]:
    dims = scenario.robot.dimensions
    sep, limit = dims.wheel_separation_m, dims.wheel_speed_limit_mps
    facts = scenario_plant_facts(scenario)
    ramp = ramp_accel_mps2(facts, setup.parts)
    return {
        "separation_m": sep,
        "half_separation_m": 0.5 * sep,
        "wheel_limit_mps": limit,
        "ramp_mps2": ramp if setup.enabled else math.inf,
        "prealign_turn_radps": turn_limit_radps(limit, sep),
        "prior_tau_slip_s": facts.slip_time_s,
    }


def _circle_terms(scenario: Scenario) -> dict[str, float]:
    geo = scenario.geometry
    return {
        "fence_x_m": geo.fence.center[0],
        "fence_y_m": geo.fence.center[1],
        "fence_radius_m": geo.fence.radius,
        "orbit_x_m": geo.orbit.center[0],
        "orbit_y_m": geo.orbit.center[1],
        "orbit_radius_m": geo.orbit.radius,
        "convergence_tol_m": scenario.controller.convergence_tol,
    }
