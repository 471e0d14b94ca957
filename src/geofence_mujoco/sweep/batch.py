"""Many kinematic runs at once: the loop of ``run`` vectorised over runs with numpy.

Pure numpy. One step of :class:`~geofence_mujoco.loop.simulation.ClosedLoop` on
:class:`~geofence_mujoco.loop.kinematic.UnicyclePlant` is applied to every run of a chunk at once:
the same measurement (per-run seeded noise drawn from the same generator stream, latency),
pre-alignment, Möbius law (barrier floor, gain cap, tightened barrier), robust layer (speed
feedback and ramp, latency and hold compensation; course compensation runs on the physics
backend only, :func:`~geofence_mujoco.loop.simulation.robust_parts`), wheel mapping and
saturation (``clip``, ``scale``, ``turn_priority``) and exact arc integration under the zero-
order hold. Each run keeps its own parameters (speed, kappa, root, direction, geometry, seed,
start); runs that differ in loop structure (step count, period, latency, robust parts,
saturation strategy) go to different chunks.

Instead of a log, each run keeps the running minima, maxima and counts its ``summary.json``
is made of, so a chunk's memory is a few hundred bytes per run. The rows equal those of the
local executor (the same ``contained``; margins and errors within float rounding, 1e-9 m);
only ``wall_time_s`` and ``realtime_factor`` are the chunk's time shared among its runs. A
run whose pose turns non-finite or whose pre-alignment times out, and a run whose commanded
turn exceeds :data:`ALIASED_TURN_RAD` in one hold (its path then depends on rounding), is
rerun by the scalar loop (:func:`geofence_mujoco.sweep.execute.run_task`), which reports it
as ``run`` does.

The barrier-free baseline law and the physics backend are refused (:func:`refusal`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from geofence_mujoco.config.schema import Scenario
from geofence_mujoco.core.bounds import Thm6Bounds, thm6_bounds
from geofence_mujoco.core.control import POLE_GUARD, MobiusLaw
from geofence_mujoco.core.feasibility import POLE_DISTANCE_ORBIT_RADII, heading_window, wrap_angle
from geofence_mujoco.errors import ConfigError, run_exit_code
from geofence_mujoco.loop.kinematic import SMALL_TURN_RAD
from geofence_mujoco.loop.prealign import GAIN_PER_S as PREALIGN_GAIN_PER_S
from geofence_mujoco.loop.prealign import TIMEOUT_S as PREALIGN_TIMEOUT_S
from geofence_mujoco.loop.prealign import TOLERANCE_RAD as PREALIGN_TOL_RAD
from geofence_mujoco.loop.prealign import WHEEL_SHARE as PREALIGN_WHEEL_SHARE
from geofence_mujoco.loop.simulation import (
    RobustSetup,
    check_start,
    make_law,
    ramp_accel_mps2,
    robust_parts,
    robust_setup,
    scenario_plant_facts,
    start_pose,
)
from geofence_mujoco.runs.results import RunSummary
from geofence_mujoco.runs.runlog import FINAL_WINDOW_SHARE, SATURATION_TOL_MPS, scenario_keys, thm6_report

CHUNK_RUNS = 2048
"""Runs per chunk: large enough that numpy's per-call cost is spread thin, small enough to
stay in cache and to lose little when a sweep is interrupted [-]."""
ALIASED_TURN_RAD = 0.5
"""A run whose heading turns by more than this in one hold is rounding-sensitive [rad]:
the sampled loop aliases (the paper's law with no wheel limit, outside its barrier, asks for
thousands of rad/s), so a last-bit difference changes its path; the sweep redoes such runs
with the scalar loop, and ``map`` counts them."""
NOISE_BLOCK_STEPS = 256
"""Control steps of pose noise drawn at once per run (bounds a chunk's memory) [-]."""

TWO_PI = 2.0 * math.pi


def refusal(scenario: Scenario) -> ConfigError | None:
    """Why the batch engine cannot run ``scenario`` (naming the field), or None if it can."""
    if scenario.backend != "kinematic":
        return ConfigError(
            "--executor",
            "batch",
            f"runs only kinematic sweeps, and this one has backend = {scenario.backend!r}; use "
            "--executor local or dask (or auto, which picks local for physics)",
        )
    if scenario.controller.law != "mobius":
        return ConfigError(
            "--executor",
            "batch",
            f"vectorises the Möbius law only, and this sweep has controller.law = "
            f"{scenario.controller.law!r}; use --executor local or dask (or auto)",
        )
    return None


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
    )


PARAMS = (
    "ox", "oy", "fr", "fi", "rot", "cos_rot", "sin_rot", "alpha", "sign_delta", "sigma", "rd",
    "speed", "speed_std", "rate_gain", "two_alpha", "afr", "afi", "alpha2", "one_minus_alpha2",
    "inv_sigma", "delta2", "floor2", "kappa", "max_gain", "delta_T",
    "barrier_delta", "sep", "half_sep", "limit", "ramp", "x0", "y0", "h0", "target0",
    "turn_max_pre", "pos_std", "head_std", "fcx", "fcy", "fr_m", "body_r", "ocx", "ocy",
    "orbit_r", "conv_tol",
)  # fmt: skip
"""Per-run numbers the kernel reads (see :func:`law_params`)."""


def law_params(scenario: Scenario, law: MobiusLaw, setup: RobustSetup) -> dict[str, float]:
    """The per-run numbers of :data:`PARAMS`, for one scenario and its law."""
    g = law.geometry
    frame = g.frame
    factor = complex(frame.to_standard(frame.origin + 1.0))
    robot, geo = scenario.robot, scenario.geometry
    ramp = ramp_accel_mps2(scenario_plant_facts(scenario), setup.parts)
    x0, y0, h0 = start_pose(scenario)
    a = g.alpha
    delta = law.barrier_delta
    sep = robot.dimensions.wheel_separation_m
    limit = robot.dimensions.wheel_speed_limit_mps
    return {
        "ox": frame.origin.real, "oy": frame.origin.imag, "fr": factor.real, "fi": factor.imag,
        "rot": frame.rotation_rad, "cos_rot": math.cos(frame.rotation_rad),
        "sin_rot": math.sin(frame.rotation_rad), "alpha": a, "sign_delta": g.sign_delta,
        "sigma": law.sigma, "rd": g.orbit.radius_m, "speed": law.speed_mps,
        "speed_std": law.speed_std, "rate_gain": abs(a * (1.0 - a * a)), "two_alpha": 2.0 * a,
        "afr": a * factor.real, "afi": a * factor.imag, "alpha2": a * a, "one_minus_alpha2": 1.0 - a * a,
        "inv_sigma": 1.0 / law.sigma,
        "delta2": delta * delta, "floor2": law.barrier_floor * delta * delta, "kappa": law.kappa,
        "max_gain": law.max_gain, "delta_T": law.delta_T, "barrier_delta": delta,
        "sep": sep, "half_sep": 0.5 * sep, "limit": limit, "ramp": ramp if setup.enabled else math.inf,
        "x0": x0, "y0": y0, "h0": h0, "target0": 0.0,
        "turn_max_pre": 2.0 * PREALIGN_WHEEL_SHARE * limit / sep,
        "pos_std": scenario.sensors.position_noise_std,
        "head_std": math.radians(scenario.sensors.heading_noise_std_deg),
        "fcx": geo.fence.center[0], "fcy": geo.fence.center[1], "fr_m": geo.fence.radius,
        "body_r": robot.dimensions.body_radius_m, "ocx": geo.orbit.center[0],
        "ocy": geo.orbit.center[1], "orbit_r": geo.orbit.radius,
        "conv_tol": scenario.controller.convergence_tol,
    }  # fmt: skip


@dataclass
class ChunkResult:
    """Per-run reductions of one chunk (arrays of the chunk's length)."""

    min_fence_margin_m: np.ndarray
    last_outside_step: np.ndarray
    final_max_orbit_error_m: np.ndarray
    max_error_abs: np.ndarray
    max_error_meas_abs: np.ndarray
    clamped_steps: np.ndarray
    limit_steps: np.ndarray
    max_wheel_mps: np.ndarray
    max_abs_omega: np.ndarray
    max_abs_omega_law: np.ndarray
    max_abs_turn_radps: np.ndarray
    """Largest turn rate the (saturated) wheels made [rad/s]."""
    prealign_steps: np.ndarray
    law_start_step: np.ndarray
    law_start_pose: np.ndarray
    """(3, n) true (x, y, wrapped heading) at the first law step."""
    max_thm6_distance_m: np.ndarray
    failed: np.ndarray
    """True where the scalar loop must redo the run (non-finite pose, pre-alignment timeout)."""
    thm6: list | None
    """Per run: Theorem thm6's bounds at the first law step, or why there are none."""
    wall_time_s: float


def _wrap(angle_rad):
    """feasibility.wrap_angle for arrays, with floor instead of the slower fmod (equal to rounding)."""
    return angle_rad - TWO_PI * np.floor((angle_rad + math.pi) / TWO_PI)


def _arc(x, y, h, sin_h, cos_h, speed, omega, duration):
    """kinematic.arc for arrays, the new heading wrapped to [-pi, pi) (sin and cos are cheaper
    there); also returns sin and cos of the new heading."""
    turn = omega * duration
    h_new = _wrap(h + turn)
    sin_new, cos_new = np.sin(h_new), np.cos(h_new)
    radius = speed / omega
    x_new = sin_new - sin_h
    x_new *= radius
    x_new += x
    y_new = cos_new - cos_h
    y_new *= radius
    np.subtract(y, y_new, out=y_new)
    np.abs(turn, out=turn)
    small = ~(turn > SMALL_TURN_RAD)
    if small.any():
        mid = h + 0.5 * (omega * duration)
        step = speed * duration
        x_new = np.where(small, x + step * np.cos(mid), x_new)
        y_new = np.where(small, y + step * np.sin(mid), y_new)
    return x_new, y_new, h_new, sin_new, cos_new


def _distance2(x, y, cx, cy):
    """|(x, y) - (cx, cy)|^2."""
    dx = x - cx
    dx *= dx
    dy = y - cy
    dy *= dy
    dx += dy
    return dx


def _arc_pose(x, y, h, speed, omega, duration):
    x_new, y_new, h_new, _, _ = _arc(x, y, h, np.sin(h), np.cos(h), speed, omega, duration)
    return x_new, y_new, h_new


def _standard(p, x, y, cos_std, sin_std):
    """d = 1 + alpha z~, |d|^2, rho and e^{i gamma} (control.MobiusLaw.transformed_state) as reals.

    With w = alpha z~: d = 1 + w, rho = (w + alpha^2) conj(d) / |d|^2, whose imaginary part
    is Im(w) (1 - alpha^2) / |d|^2; in place where it saves a temporary.
    """
    dx = x - p["ox"]
    dy = y - p["oy"]
    w_re = dx * p["afr"]
    w_re -= dy * p["afi"]
    d_im = dx * p["afi"]
    d_im += dy * p["afr"]
    d_re = w_re + 1.0
    d_re2 = d_re * d_re
    d_im2 = d_im * d_im
    d_abs2 = d_re2 + d_im2
    np.maximum(d_abs2, POLE_GUARD, out=d_abs2)
    inv = np.reciprocal(d_abs2)
    w_re += p["alpha2"]
    w_re *= d_re
    w_re += d_im2
    rho_re = w_re
    rho_re *= inv
    rho_im = d_im * p["one_minus_alpha2"]
    rho_im *= inv
    c2_re = d_re2
    c2_re -= d_im2
    c2_im = d_re * d_im
    c2_im *= -2.0
    s = inv * p["sign_delta"]
    hu_re = c2_re * cos_std
    hu_re -= c2_im * sin_std
    hu_re *= s
    hu_im = c2_re * sin_std
    hu_im += c2_im * cos_std
    hu_im *= s
    return d_re, d_im, inv, rho_re, rho_im, hu_re, hu_im


def _error_abs2(p, x, y, cos_std, sin_std):
    """|E|^2 of world poses."""
    _, _, _, rho_re, rho_im, hu_re, hu_im = _standard(p, x, y, cos_std, sin_std)
    sigma = p["sigma"]
    e_re, e_im = rho_re - sigma * hu_im, rho_im + sigma * hu_re
    return e_re * e_re + e_im * e_im


def _omega(p, x, y, heading, speed_std, unit=None):
    """omega(r, theta) of MobiusLaw.omega for per-run laws; returns (omega, |E|^2, clamped).

    ``unit``: (cos, sin) of the standard-frame heading when the caller has them.
    """
    if unit is None:
        th = heading - p["rot"]
        cos_std, sin_std = np.cos(th), np.sin(th)
    else:
        cos_std, sin_std = unit
    d_re, d_im, inv, rho_re, rho_im, hu_re, hu_im = _standard(p, x, y, cos_std, sin_std)
    sigma = p["sigma"]
    e_re = rho_re - sigma * hu_im
    e_im = rho_im + sigma * hu_re
    error_abs2 = e_re * e_re
    error_abs2 += e_im * e_im
    gap = p["delta2"] - error_abs2
    floor = p["floor2"]
    clamped = gap < floor
    inner = rho_re * hu_re
    inner += rho_im * hu_im
    np.maximum(gap, floor, out=gap)
    gain = p["kappa"] / gap
    if p["capped"]:
        np.minimum(gain, p["max_gain"], out=gain)
    gain *= inner
    rate = speed_std * inv
    big = p["rate_gain"] * rate
    big += gain
    big *= p["inv_sigma"]
    turn = sin_std * d_re
    turn -= cos_std * d_im
    turn *= rate
    turn *= p["two_alpha"]
    big += turn
    return big, error_abs2, clamped


def _best_heading(p, x, y):
    """heading_window(...).best_heading_rad for arrays, and where it is defined (off the pole)."""
    dx, dy = x - p["ox"], y - p["oy"]
    zx = dx * p["fr"] - dy * p["fi"]
    zy = dx * p["fi"] + dy * p["fr"]
    inv_a = 1.0 / p["alpha"]
    ok = (zx + inv_a) ** 2 + zy * zy >= POLE_DISTANCE_ORBIT_RADII**2
    cos_std, sin_std = p["cos_rot"], -p["sin_rot"]
    _, _, _, rho_re, rho_im, hu_re, hu_im = _standard(p, x, y, cos_std, sin_std)
    w_re, w_im = -p["sigma"] * hu_im, p["sigma"] * hu_re
    c = np.arctan2(rho_re * w_im - rho_im * w_re, rho_re * w_re + rho_im * w_im)
    best = np.where((rho_re == 0.0) & (rho_im == 0.0), 0.0, _wrap(math.pi - c))
    return best, ok


def _saturate(speed, omega, half_sep, limit, strategy, unlimited=False):
    """wheels.saturate for arrays: (v_left, v_right, saturated); ``unlimited``: no wheel limit."""
    half = half_sep * omega
    v_left, v_right = speed - half, speed + half
    if unlimited:
        return v_left, v_right, np.zeros(v_left.shape, dtype=bool)
    saturated = ~((np.abs(v_left) <= limit) & (np.abs(v_right) <= limit))
    if not saturated.any():
        return v_left, v_right, saturated
    if strategy == "clip":
        new_left, new_right = np.clip(v_left, -limit, limit), np.clip(v_right, -limit, limit)
    elif strategy == "scale":
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = limit / np.maximum(np.abs(v_left), np.abs(v_right))
        new_left, new_right = v_left * factor, v_right * factor
    else:
        clipped = np.clip(half, -limit, limit)
        fwd = np.copysign(np.minimum(np.abs(speed), limit - np.abs(clipped)), speed)
        new_left, new_right = fwd - clipped, fwd + clipped
    return np.where(saturated, new_left, v_left), np.where(saturated, new_right, v_right), saturated


class _NoiseStream:
    """Per-run pose noise from ``default_rng(seed)``, drawn in blocks of steps (PoseSensor's stream)."""

    def __init__(self, seeds: np.ndarray, pos_std: np.ndarray, head_std: np.ndarray, n_steps: int) -> None:
        self.active = bool(np.any(pos_std > 0.0) or np.any(head_std > 0.0))
        self._rngs = [np.random.default_rng(int(s)) for s in seeds] if self.active else []
        self._pos, self._head = pos_std, head_std
        self._n_steps = n_steps
        self._block = None
        self._start = 0

    def at(self, step: int):
        """(dx, dy, dheading) arrays for ``step``, or None without noise."""
        if not self.active:
            return None
        if self._block is None or step >= self._start + self._block.shape[0]:
            count = min(NOISE_BLOCK_STEPS, self._n_steps - step)
            block = np.stack([rng.standard_normal((count, 3)) for rng in self._rngs], axis=2)
            block[:, :2, :] *= self._pos
            block[:, 2, :] *= self._head
            self._block, self._start = block, step
        row = self._block[step - self._start]
        return row[0], row[1], row[2]


def run_chunk(
    shape: LoopShape,
    p: dict[str, np.ndarray],
    seeds: np.ndarray,
    prealign: np.ndarray,
    thm6_laws: Sequence[MobiusLaw] | None = None,
) -> ChunkResult:
    """Simulate the runs of one chunk.

    Args:
        shape: the loop structure every run shares.
        p: per-run arrays of :data:`PARAMS`.
        seeds: per-run sensor seeds.
        prealign: per-run: turn in place to the feasible heading first.
        thm6_laws: per-run laws for Theorem thm6's position disc (its centre is needed
            during the run); None skips it.
    """
    wall_start = time.perf_counter()
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        result = _loop(shape, p, seeds, prealign, thm6_laws)
    result.wall_time_s = time.perf_counter() - wall_start
    return result


def _loop(shape, p, seeds, prealign, thm6_laws) -> ChunkResult:
    n_runs = seeds.shape[0]
    n, dt, lat = shape.n_steps, shape.dt_s, shape.latency_steps
    p = {**p, "capped": bool(np.any(np.isfinite(p["max_gain"])))}
    x, y, h = p["x0"].copy(), p["y0"].copy(), p["h0"].copy()
    sin_h, cos_h = np.sin(h), np.cos(h)
    cmd_left, cmd_right = np.zeros(n_runs), np.zeros(n_runs)
    law_on = ~prealign
    target = p["target0"].copy()
    prealign_steps = np.zeros(n_runs, dtype=np.int64)
    law_start = np.full(n_runs, -1, dtype=np.int64)
    noise = _NoiseStream(seeds, p["pos_std"], p["head_std"], n)
    delay = np.empty((lat + 1, 3, n_runs)) if lat else None
    final_start = min(n - 1, math.floor(n * (1.0 - FINAL_WINDOW_SHARE)))
    inf = np.full(n_runs, np.inf)
    max_fence_d2, max_final = np.zeros(n_runs), np.zeros(n_runs)
    out_hi2 = (p["orbit_r"] + p["conv_tol"]) ** 2
    out_lo2 = np.where(p["orbit_r"] > p["conv_tol"], (p["orbit_r"] - p["conv_tol"]) ** 2, -1.0)
    last_out1 = np.zeros(n_runs, dtype=np.int64)
    max_e2, max_e_meas2, max_wheel = -inf, -inf, np.zeros(n_runs)
    max_omega, max_omega_law, max_dist2 = np.zeros(n_runs), -inf, -inf
    max_turn = np.zeros(n_runs)
    clamped_steps = np.zeros(n_runs, dtype=np.int64)
    limit_steps = np.zeros(n_runs, dtype=np.int64)
    start_pose_law = np.full((3, n_runs), np.nan)
    center6 = np.full((2, n_runs), np.nan)
    thm6: list[Thm6Bounds | str | None] | None = [None] * n_runs if thm6_laws is not None else None
    failed = np.zeros(n_runs, dtype=bool)
    limit_tol = p["limit"] - SATURATION_TOL_MPS
    robust, predict = shape.robust, shape.latency_compensation
    v_sent, w_sent = p["speed"].copy(), np.zeros(n_runs)
    measured_speed = p["speed"].copy()
    if predict and lat:
        hist_v, hist_w = np.zeros((lat, n_runs)), np.zeros((lat, n_runs))
    reuse_law_error = not predict
    unlimited = bool(np.all(np.isinf(p["limit"])))
    same_pose = reuse_law_error and lat == 0 and not noise.active
    pending_pre = bool(prealign.any())
    for k in range(n):
        # The plant's heading is wrapped after each arc (the scalar plant's is not, the scalar
        # loop wraps what it measures): everything downstream is 2 pi periodic in it or wraps
        # differences, so the two differ only in rounding.
        if lat:
            slot = k % (lat + 1)
            delay[slot, 0], delay[slot, 1], delay[slot, 2] = x, y, h
            xs, ys, hs = delay[max(0, k - lat) % (lat + 1)]
        else:
            xs, ys, hs = x, y, h
        dn = noise.at(k)
        if dn is None:
            xm, ym, hm = xs, ys, hs
        else:
            xm, ym, hm = xs + dn[0], ys + dn[1], hs + dn[2]
        pre = None
        if pending_pre:
            pre = ~law_on
            if not pre.any():
                pending_pre, pre = False, None
        if pre is not None:
            best, ok = _best_heading(p, xm, ym)
            target = np.where(pre & ok, best, target)
            err = _wrap(target - hm)
            aligned = pre & (np.abs(err) < PREALIGN_TOL_RAD)
            law_on = law_on | aligned
            pre = pre & ~aligned
            prealign_steps += pre
            failed |= pre & (prealign_steps * dt > PREALIGN_TIMEOUT_S)
            turn_max = p["turn_max_pre"]
            omega_pre = np.clip(PREALIGN_GAIN_PER_S * err, -turn_max, turn_max)
            left_pre, right_pre, _ = _saturate(0.0, omega_pre, p["half_sep"], p["limit"], "clip")
        started = law_on & (law_start < 0) if (pre is not None or k == 0) else None
        if started is not None and started.any():
            law_start = np.where(started, k, law_start)
            for i in np.flatnonzero(started):
                heading_i = wrap_angle(float(h[i]))
                start_pose_law[:, i] = x[i], y[i], heading_i
                if thm6_laws is not None:
                    thm6[i] = _thm6_at(thm6_laws[i], x[i], y[i], heading_i)
                    if not isinstance(thm6[i], str):
                        center6[:, i] = thm6[i].position_center_xy_m
        xl, yl, hl = xm, ym, hm
        speed_std = p["speed_std"]
        if robust:
            measured_speed = np.where(law_on, 0.5 * (cmd_left + cmd_right), measured_speed)
            if predict:
                for j in range(k - lat, k):
                    if j < 0:
                        continue
                    valid = j >= law_start
                    if valid.any():
                        nx, ny, nh = _arc_pose(xl, yl, hl, hist_v[j % lat], hist_w[j % lat], dt)
                        xl, yl, hl = np.where(valid, nx, xl), np.where(valid, ny, yl), np.where(valid, nh, hl)
                xl, yl, hl = _arc_pose(xl, yl, hl, v_sent, w_sent, 0.5 * dt)
            if shape.speed_feedback:
                speed_std = measured_speed / p["rd"]
            speed_cmd = np.minimum(p["speed"], measured_speed + p["ramp"] * dt)
        else:
            speed_cmd = p["speed"]
        unit = None
        if same_pose:  # the law sees the true pose: rotate the heading's cached sin and cos
            unit = (cos_h * p["cos_rot"] + sin_h * p["sin_rot"], sin_h * p["cos_rot"] - cos_h * p["sin_rot"])
        omega, error_abs2, clamped = _omega(p, xl, yl, hl, speed_std, unit)
        left, right, _ = _saturate(speed_cmd, omega, p["half_sep"], p["limit"], shape.saturation, unlimited)
        if pre is not None:
            omega = np.where(law_on, omega, omega_pre)
            left, right = np.where(law_on, left, left_pre), np.where(law_on, right, right_pre)
            clamped = clamped & law_on
        cmd_left, cmd_right = left, right
        speed_now, omega_now = 0.5 * (left + right), (right - left) / p["sep"]
        if robust:
            v_sent = np.where(law_on, speed_now, v_sent)
            w_sent = np.where(law_on, omega_now, w_sent)
            if predict and lat:
                hist_v[k % lat], hist_w[k % lat] = v_sent, w_sent
        # the row of step k: true pose before the step, the command, the law's flags
        np.maximum(max_fence_d2, _distance2(x, y, p["fcx"], p["fcy"]), out=max_fence_d2)
        orbit_d2 = _distance2(x, y, p["ocx"], p["ocy"])
        outside = orbit_d2 >= out_hi2
        outside |= orbit_d2 <= out_lo2
        last_out1[outside] = k + 1
        if k >= final_start:
            np.maximum(max_final, np.abs(np.sqrt(orbit_d2) - p["orbit_r"]), out=max_final)
        abs_omega = np.abs(omega)
        if same_pose:
            e_true = e_meas = error_abs2
        else:
            cos_std = cos_h * p["cos_rot"] + sin_h * p["sin_rot"]
            sin_std = sin_h * p["cos_rot"] - cos_h * p["sin_rot"]
            e_true = _error_abs2(p, x, y, cos_std, sin_std)
            if reuse_law_error:
                e_meas = error_abs2
            else:
                th = hm - p["rot"]
                e_meas = _error_abs2(p, xm, ym, np.cos(th), np.sin(th))
        if pre is None:
            np.maximum(max_e2, e_true, out=max_e2)
            np.maximum(max_e_meas2, e_meas, out=max_e_meas2)
            np.maximum(max_omega_law, abs_omega, out=max_omega_law)
        else:
            max_e2 = np.where(law_on, np.maximum(max_e2, e_true), max_e2)
            max_e_meas2 = np.where(law_on, np.maximum(max_e_meas2, e_meas), max_e_meas2)
            max_omega_law = np.where(law_on, np.maximum(max_omega_law, abs_omega), max_omega_law)
        if thm6_laws is not None:
            dist2 = _distance2(x, y, center6[0], center6[1])
            if pre is None:
                np.fmax(max_dist2, dist2, out=max_dist2)
            else:
                max_dist2 = np.where(law_on, np.fmax(max_dist2, dist2), max_dist2)
        wheel = np.abs(left)
        np.maximum(wheel, np.abs(right), out=wheel)
        np.maximum(max_wheel, wheel, out=max_wheel)
        if not unlimited:
            limit_steps += wheel >= limit_tol
        clamped_steps += clamped
        np.maximum(max_omega, abs_omega, out=max_omega)
        np.maximum(max_turn, np.abs(omega_now), out=max_turn)
        x, y, h, sin_h, cos_h = _arc(x, y, h, sin_h, cos_h, speed_now, omega_now, dt)
    min_margin = p["fr_m"] - np.sqrt(max_fence_d2)
    max_e, max_e_meas = np.sqrt(max_e2), np.sqrt(max_e_meas2)
    failed |= ~(np.isfinite(x) & np.isfinite(y) & np.isfinite(h) & np.isfinite(min_margin))
    failed |= ~np.isfinite(max_e) | ~np.isfinite(max_omega)
    return ChunkResult(
        min_margin, last_out1 - 1, max_final, max_e, max_e_meas, clamped_steps, limit_steps, max_wheel,
        max_omega, max_omega_law, max_turn, prealign_steps, law_start, start_pose_law, np.sqrt(max_dist2),
        failed, thm6, 0.0,
    )  # fmt: skip


def _thm6_at(law: MobiusLaw, x_m: float, y_m: float, heading_rad: float) -> Thm6Bounds | str:
    try:
        return thm6_bounds(law, float(x_m), float(y_m), float(heading_rad))
    except ValueError as err:
        return str(err)


@dataclass(frozen=True)
class LawSetup:
    """What runs that differ only in start pose, seed and name share: law, robust setup, numbers."""

    law: MobiusLaw
    setup: RobustSetup
    params: dict[str, float]
    """:data:`PARAMS` with the base scenario's start."""
    robust: dict[str, Any]
    """``summary.robust`` without the slip estimate."""


def law_key(scenario: Scenario) -> tuple:
    """The parts of a scenario its law, robust setup and kernel numbers depend on."""
    robot, sensors = scenario.robot, scenario.sensors
    return (
        scenario.backend,
        scenario.duration,
        scenario.geometry,
        scenario.controller,
        robot.dimensions,
        robot.speed,
        robot.saturation,
        sensors.position_noise_std,
        sensors.heading_noise_std_deg,
        sensors.latency_steps,
    )


def law_setup(scenario: Scenario) -> LawSetup:
    """The :class:`LawSetup` of a scenario (raises ConfigError like ``run``)."""
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    return LawSetup(law, setup, law_params(scenario, law, setup), setup.to_dict())


@dataclass(frozen=True)
class PreparedRun:
    """One scenario made ready for the kernel."""

    scenario: Scenario
    shared: LawSetup
    prealign: bool
    start: tuple[float, float, float]
    target_rad: float


def prepare(scenario: Scenario, cache: dict[tuple, LawSetup] | None = None) -> PreparedRun:
    """Law, start and pre-alignment of one scenario; ``cache`` shares laws between runs.

    Raises:
        InfeasibleStartError: as ``run`` does (see :func:`simulation.check_start`).
    """
    key = law_key(scenario)
    shared = cache.get(key) if cache is not None else None
    if shared is None:
        shared = law_setup(scenario)
        if cache is not None:
            cache[key] = shared
    prealign = check_start(scenario, shared.law)
    x0, y0, h0 = start_pose(scenario)
    target = heading_window(shared.law, x0, y0).best_heading_rad if prealign else 0.0
    return PreparedRun(scenario, shared, prealign, (x0, y0, h0), target)


def stack_params(runs: Sequence[PreparedRun]) -> dict[str, np.ndarray]:
    """The per-run numbers of ``runs`` as arrays."""
    p = {name: np.array([r.shared.params[name] for r in runs], dtype=float) for name in PARAMS}
    p["x0"], p["y0"], p["h0"] = np.array([r.start for r in runs], dtype=float).T.copy()
    p["target0"] = np.array([r.target_rad for r in runs], dtype=float)
    return p


def simulate_prepared(runs: Sequence[PreparedRun]) -> list[dict[str, Any] | None]:
    """Summaries (``summary.json`` mappings) of runs sharing one :class:`LoopShape`.

    Returns:
        One summary per run, or None where the scalar loop must redo it (failed or
        :func:`aliased`).
    """
    if not runs:
        return []
    shape = loop_shape(runs[0].scenario)
    p = stack_params(runs)
    seeds = np.array([r.scenario.sensors.seed for r in runs], dtype=np.int64)
    prealign = np.array([r.prealign for r in runs], dtype=bool)
    res = run_chunk(shape, p, seeds, prealign, [r.shared.law for r in runs])
    share = res.wall_time_s / len(runs)
    redo = res.failed | aliased(res, shape)
    return [None if redo[i] else _summary(run, shape, res, i, share) for i, run in enumerate(runs)]


def aliased(res: ChunkResult, shape: LoopShape) -> np.ndarray:
    """Per run: whether the turn the wheels made exceeded :data:`ALIASED_TURN_RAD` in one hold."""
    return res.max_abs_turn_radps * shape.dt_s > ALIASED_TURN_RAD


def _summary(run: PreparedRun, shape: LoopShape, res: ChunkResult, i: int, wall_s: float) -> dict[str, Any]:
    """The summary of run ``i`` of a chunk (a :class:`RunSummary`, as ``summary.json`` holds it)."""
    scenario, law = run.scenario, run.shared.law
    n, dt = shape.n_steps, shape.dt_s
    body_r = run.shared.params["body_r"]
    last = int(res.last_outside_step[i])
    conv_t = 0.0 if last < 0 else (None if last == n - 1 else float((last + 1) * dt))
    min_margin = float(res.min_fence_margin_m[i])
    body = min_margin - body_r
    final = float(res.final_max_orbit_error_m[i])
    max_e = float(res.max_error_abs[i])
    duration = float(n * dt)
    return RunSummary(**{
        **scenario_keys(scenario, law),
        "duration_s": duration,
        "contained": min_margin > 0.0,
        "body_contained": body > 0.0,
        "min_fence_margin_m": min_margin,
        "min_body_margin_m": body,
        "final_orbit_error_m": final,
        "converged": final < scenario.controller.convergence_tol,
        "convergence_time_s": conv_t,
        "max_E_over_delta_T": max_e / law.delta_T,
        "max_E_over_delta_robust": max_e / law.barrier_delta,
        "max_E_meas_over_delta_T": float(res.max_error_meas_abs[i]) / law.delta_T,
        "clamped_steps": int(res.clamped_steps[i]),
        "saturated_fraction": float(res.limit_steps[i] / n),
        "max_wheel_speed_mps": float(res.max_wheel_mps[i]),
        "max_abs_omega_cmd_radps": float(res.max_abs_omega[i]),
        "prealigned": int(res.prealign_steps[i]) > 0,
        "prealign_time_s": int(res.prealign_steps[i]) * dt,
        "thm6": _thm6(res.thm6[i], res, i) if res.thm6 is not None else None,
        "wall_time_s": wall_s,
        "realtime_factor": float(duration / max(wall_s, 1e-12)),
        "status": "ok",
        "warnings": (),
        "robust": {**run.shared.robust, "course_tau_slip_s": None},  # no slip on the ideal unicycle
        "exit_code": run_exit_code(finished=True, contained=min_margin > 0.0),
    }).to_dict()  # fmt: skip


def _thm6(bounds: Thm6Bounds | str, res: ChunkResult, i: int) -> dict[str, Any]:
    """runlog.thm6_check from the chunk's reductions (``bounds``: the bounds or why none)."""
    if isinstance(bounds, str):
        return {"applicable": False, "reason": bounds}
    return thm6_report(
        bounds,
        float(res.max_error_abs[i]),
        float(res.max_abs_omega_law[i]),
        float(res.max_thm6_distance_m[i]),
    )


def group_by_shape(items: Sequence[Any], shape_of: Callable[[Any], LoopShape], size: int = CHUNK_RUNS):
    """Split ``items`` into chunks of at most ``size`` that share one :class:`LoopShape`, in order."""
    groups: dict[LoopShape, list[Any]] = {}
    for item in items:
        groups.setdefault(shape_of(item), []).append(item)
    return [group[i : i + size] for group in groups.values() for i in range(0, len(group), size)]


def check_batchable(scenario: Scenario) -> None:
    """Raise the :func:`refusal` of ``scenario``, if any."""
    err = refusal(scenario)
    if err is not None:
        raise err
