"""The batch kernel: one step of the closed loop, for every run of a chunk, on a chunk plant.

Each step is the scalar loop's (:class:`~geofence_mujoco.loop.closed_loop.ClosedLoop`), in its
order: measure (latency, per-run seeded noise), pre-align, the robust layer's inputs (speed
feedback and ramp, course estimate, latency and hold compensation), the Möbius law (barrier
floor, gain cap, tightened barrier), wheel mapping and saturation (:func:`control_step`, the
controller's part), then the plant's step under the zero-order hold (:class:`ChunkPlant`): the
exact arc of the ideal unicycle (:class:`UnicycleArcs`, the default) or MuJoCo
(``sweep.batch.physics``). Instead of a log, each run keeps the running minima, maxima and
counts its ``summary.json`` is made of (:class:`Records`), so a chunk's memory is a few
hundred bytes per run.

The unicycle's heading is wrapped after each arc (the scalar plant's is not; the scalar loop
wraps what it measures): everything downstream is 2 pi periodic in it or wraps differences,
so the two differ only in rounding.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from geofence_mujoco.core.bounds import Thm6Bounds, thm6_bounds
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import wrap_angle
from geofence_mujoco.loop.prealign import GAIN_PER_S as PREALIGN_GAIN_PER_S
from geofence_mujoco.loop.prealign import TIMEOUT_S as PREALIGN_TIMEOUT_S
from geofence_mujoco.loop.prealign import TOLERANCE_RAD as PREALIGN_TOL_RAD
from geofence_mujoco.runs.runlog import FINAL_WINDOW_SHARE, SATURATION_TOL_MPS
from geofence_mujoco.sweep.batch.course import CourseArrays
from geofence_mujoco.sweep.batch.maths import (
    TurnRate,
    arc,
    arc_pose,
    best_heading,
    distance2,
    error_abs2,
    saturate,
    standard_heading,
    turn_rate,
    wrap,
)
from geofence_mujoco.sweep.batch.noise import NoiseStream
from geofence_mujoco.sweep.batch.params import KernelParams, LoopShape

Poses = tuple[np.ndarray, np.ndarray, np.ndarray]
"""Per-run (x [m], y [m], heading [rad])."""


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
    sum_abs_omega_law: np.ndarray
    """Sum of |omega| commanded on the law's steps [rad/s]."""
    max_omega_step_law: np.ndarray
    """Largest |change| of the commanded omega between consecutive law steps [rad/s]."""
    prealign_steps: np.ndarray
    law_start_step: np.ndarray
    law_start_pose: np.ndarray
    """(3, n) true (x, y, wrapped heading) at the first law step."""
    max_thm6_distance_m: np.ndarray
    failed: np.ndarray
    """True where the scalar loop must redo the run (non-finite pose, pre-alignment timeout)."""
    thm6: list | None
    """Per run: Theorem thm6's bounds at the first law step, or why there are none."""
    course_tau_slip_s: np.ndarray
    """The course estimate's final slip time (NaN without course compensation) [s]."""
    wall_time_s: float


class Constants(NamedTuple):
    """Numbers and switches of one chunk that no step changes."""

    final_start_step: int
    """First step of the final window ``final_orbit_error_m`` is judged on."""
    outside_hi2: np.ndarray
    """Squared distance from the orbit centre at or above which a pose is off the orbit [m^2]."""
    outside_lo2: np.ndarray
    """Squared distance at or below which a pose is off the orbit (-1: none) [m^2]."""
    limit_tol_mps: np.ndarray
    """Wheel speed counted as at the limit [m/s]."""
    unlimited: bool
    """No run has a wheel limit."""
    reuse_law_error: bool
    """The law saw the measured pose itself (no latency prediction, no course offset): its |E|
    is the measured one."""
    same_pose: bool
    """The law sees the true pose (no latency, prediction or noise)."""


@dataclass
class LoopState:
    """What the loop carries from one step to the next, per run."""

    x_m: np.ndarray
    y_m: np.ndarray
    heading_rad: np.ndarray
    sin_heading: np.ndarray
    cos_heading: np.ndarray
    law_on: np.ndarray
    """The law drives (pre-alignment done or off)."""
    target_rad: np.ndarray
    prealign_steps: np.ndarray
    law_start_step: np.ndarray
    failed: np.ndarray
    cmd_left_mps: np.ndarray
    cmd_right_mps: np.ndarray
    sent_speed_mps: np.ndarray
    sent_turn_radps: np.ndarray
    measured_speed_mps: np.ndarray
    delay: np.ndarray | None
    """(latency + 1, 3, n) ring of true poses, for the sensor's latency."""
    history: np.ndarray | None
    """(2, latency, n) ring of the sent (speed, turn rate), for the latency prediction."""
    prealign_pending: bool
    course: CourseArrays | None
    """The course estimate (course compensation only)."""


@dataclass
class Records:
    """The running reductions a run's summary is made of."""

    max_fence_d2: np.ndarray
    max_final_error_m: np.ndarray
    last_outside1: np.ndarray
    """1 + the last step off the orbit (0: none)."""
    max_e2: np.ndarray
    max_e_meas2: np.ndarray
    max_wheel_mps: np.ndarray
    max_omega: np.ndarray
    max_omega_law: np.ndarray
    max_dist2: np.ndarray
    max_turn_radps: np.ndarray
    sum_abs_omega_law: np.ndarray
    last_omega_law: np.ndarray
    """The previous law step's omega (NaN before the first)."""
    max_omega_step_law: np.ndarray
    clamped_steps: np.ndarray
    limit_steps: np.ndarray
    start_pose_law: np.ndarray
    center6: np.ndarray
    """(2, n) centre of Theorem thm6's position disc (NaN: none)."""
    thm6: list[Thm6Bounds | str | None] | None


class Prealign(NamedTuple):
    """The pre-alignment's command of one step."""

    omega_radps: np.ndarray
    v_left_mps: np.ndarray
    v_right_mps: np.ndarray


class Command(NamedTuple):
    """The command of one step: the law's turn rate, the wheels and what they make."""

    omega_radps: np.ndarray
    v_left_mps: np.ndarray
    v_right_mps: np.ndarray
    clamped: np.ndarray
    speed_mps: np.ndarray
    turn_radps: np.ndarray


class ChunkPlant(Protocol):
    """What the kernel needs from the plant of a chunk's runs (all runs at once)."""

    def start(self, state: LoopState) -> None:
        """Put the true start poses (and their sine and cosine) into ``state``."""

    def encoder_speed_mps(self, state: LoopState) -> np.ndarray:
        """Per run: the mean of the wheel speeds the encoders report before this step's
        command (``Plant.wheel_speeds``) [m/s]."""

    def advance(self, state: LoopState, cmd: Command, dt_s: float) -> None:
        """Hold ``cmd`` for one period: the new true poses into ``state``, and the runs the
        plant could not simulate into ``state.failed``."""


class UnicycleArcs:
    """The ideal unicycle of every run (``kinematic.UnicyclePlant``): the exact arc under the hold."""

    def start(self, state: LoopState) -> None:
        """The start poses are the scenarios' (already in ``state``)."""

    def encoder_speed_mps(self, state: LoopState) -> np.ndarray:
        """The held command: an ideal drive realises it exactly [m/s]."""
        return 0.5 * (state.cmd_left_mps + state.cmd_right_mps)

    def advance(self, state: LoopState, cmd: Command, dt_s: float) -> None:
        """Move along the arc of the held (v, omega)."""
        pose = arc(*_pose_and_trig(state), cmd.speed_mps, cmd.turn_radps, dt_s)
        state.x_m, state.y_m, state.heading_rad, state.sin_heading, state.cos_heading = pose


def run_chunk(
    shape: LoopShape,
    params: KernelParams,
    seeds: np.ndarray,
    prealign: np.ndarray,
    thm6_laws: Sequence[MobiusLaw] | None = None,
    plant: ChunkPlant | None = None,
) -> ChunkResult:
    """Simulate the runs of one chunk.

    Args:
        shape: the loop structure every run shares.
        params: per-run numbers.
        seeds: per-run sensor seeds.
        prealign: per-run: turn in place to the feasible heading first.
        thm6_laws: per-run laws for Theorem thm6's position disc (its centre is needed
            during the run); None skips it.
        plant: the runs' plant; None: the ideal unicycle (:class:`UnicycleArcs`).
    """
    wall_start = time.perf_counter()
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        result = _loop(shape, params, seeds, prealign, thm6_laws, plant or UnicycleArcs())
    result.wall_time_s = time.perf_counter() - wall_start
    return result


def _loop(shape: LoopShape, p: KernelParams, seeds, prealign, thm6_laws, plant: ChunkPlant) -> ChunkResult:
    noise = NoiseStream(seeds, p.noise.position_std_m, p.noise.heading_std_rad, shape.n_steps)
    consts = _constants(shape, p, noise.active)
    state = _initial_state(shape, p, prealign)
    plant.start(state)
    rec = _initial_records(p.n_runs, thm6_laws is not None)
    for k in range(shape.n_steps):
        cmd = control_step(shape, p, consts, state, rec, k, noise, thm6_laws, plant)
        plant.advance(state, cmd, shape.dt_s)
    return _result(p, state, rec)


def control_step(
    shape: LoopShape,
    p: KernelParams,
    consts: Constants,
    state: LoopState,
    rec: Records,
    k: int,
    noise: NoiseStream,
    thm6_laws: Sequence[MobiusLaw] | None,
    plant: ChunkPlant,
) -> Command:
    """The controller's part of step ``k`` for every run: measure, pre-align, the robust
    layer's inputs, the law, saturation; the command is held (``state``) and the step's row
    folded into ``rec``. The plant then advances under the command."""
    measured = _measure(state, noise, k, shape.latency_steps)
    pre = _prealign(p, state, measured, shape.dt_s)
    if pre is not None or k == 0:
        _note_law_start(state, rec, k, thm6_laws)
    law = _law(shape, p, consts, state, k, measured, plant)
    cmd = _command(shape, p, consts, state, law, pre)
    _send(shape, state, cmd, k)
    _record(p, consts, state, rec, k, measured, law, cmd, prealigning=pre is not None)
    return cmd


def _constants(shape: LoopShape, p: KernelParams, noisy: bool) -> Constants:
    n = shape.n_steps
    orbit_r, tol = p.circles.orbit_radius_m, p.circles.convergence_tol_m
    reuse_law_error = not (shape.latency_compensation or shape.course_compensation)
    return Constants(
        final_start_step=min(n - 1, math.floor(n * (1.0 - FINAL_WINDOW_SHARE))),
        outside_hi2=(orbit_r + tol) ** 2,
        outside_lo2=np.where(orbit_r > tol, (orbit_r - tol) ** 2, -1.0),
        limit_tol_mps=p.drive.wheel_limit_mps - SATURATION_TOL_MPS,
        unlimited=bool(np.all(np.isinf(p.drive.wheel_limit_mps))),
        reuse_law_error=reuse_law_error,
        same_pose=reuse_law_error and shape.latency_steps == 0 and not noisy,
    )


def _initial_state(shape: LoopShape, p: KernelParams, prealign: np.ndarray) -> LoopState:
    n_runs, lat = p.n_runs, shape.latency_steps
    h = p.start.heading_rad.copy()
    history = np.zeros((2, lat, n_runs)) if shape.robust and shape.latency_compensation and lat else None
    return LoopState(
        x_m=p.start.x_m.copy(),
        y_m=p.start.y_m.copy(),
        heading_rad=h,
        sin_heading=np.sin(h),
        cos_heading=np.cos(h),
        law_on=~prealign,
        target_rad=p.start.prealign_target_rad.copy(),
        prealign_steps=np.zeros(n_runs, dtype=np.int64),
        law_start_step=np.full(n_runs, -1, dtype=np.int64),
        failed=np.zeros(n_runs, dtype=bool),
        cmd_left_mps=np.zeros(n_runs),
        cmd_right_mps=np.zeros(n_runs),
        sent_speed_mps=p.law.speed_mps.copy(),
        sent_turn_radps=np.zeros(n_runs),
        measured_speed_mps=p.law.speed_mps.copy(),
        delay=np.empty((lat + 1, 3, n_runs)) if lat else None,
        history=history,
        prealign_pending=bool(prealign.any()),
        course=CourseArrays(shape.dt_s, lat, p.drive.prior_tau_slip_s) if shape.course_compensation else None,
    )


def _initial_records(n_runs: int, thm6: bool) -> Records:
    def lowest():
        return np.full(n_runs, -np.inf)

    return Records(
        max_fence_d2=np.zeros(n_runs),
        max_final_error_m=np.zeros(n_runs),
        last_outside1=np.zeros(n_runs, dtype=np.int64),
        max_e2=lowest(),
        max_e_meas2=lowest(),
        max_wheel_mps=np.zeros(n_runs),
        max_omega=np.zeros(n_runs),
        max_omega_law=lowest(),
        max_dist2=lowest(),
        max_turn_radps=np.zeros(n_runs),
        sum_abs_omega_law=np.zeros(n_runs),
        last_omega_law=np.full(n_runs, np.nan),
        max_omega_step_law=np.zeros(n_runs),
        clamped_steps=np.zeros(n_runs, dtype=np.int64),
        limit_steps=np.zeros(n_runs, dtype=np.int64),
        start_pose_law=np.full((3, n_runs), np.nan),
        center6=np.full((2, n_runs), np.nan),
        thm6=[None] * n_runs if thm6 else None,
    )


def _pose_and_trig(state: LoopState):
    return state.x_m, state.y_m, state.heading_rad, state.sin_heading, state.cos_heading


def _measure(state: LoopState, noise: NoiseStream, k: int, lat: int) -> Poses:
    """The measured pose of step ``k``: the true pose ``lat`` steps ago, plus noise."""
    if lat:
        slot = k % (lat + 1)
        state.delay[slot, 0], state.delay[slot, 1], state.delay[slot, 2] = (
            state.x_m,
            state.y_m,
            state.heading_rad,
        )
        xs, ys, hs = state.delay[max(0, k - lat) % (lat + 1)]
    else:
        xs, ys, hs = state.x_m, state.y_m, state.heading_rad
    dn = noise.at(k)
    if dn is None:
        return xs, ys, hs
    return xs + dn[0], ys + dn[1], hs + dn[2]


def _prealign(p: KernelParams, state: LoopState, measured: Poses, dt_s: float) -> Prealign | None:
    """``loop.prealign``'s turn in place for the runs still aligning; None when none is."""
    if not state.prealign_pending:
        return None
    pre = ~state.law_on
    if not pre.any():
        state.prealign_pending = False
        return None
    xm, ym, hm = measured
    best, ok = best_heading(p.frame, p.law, xm, ym)
    state.target_rad = np.where(pre & ok, best, state.target_rad)
    err = wrap(state.target_rad - hm)
    aligned = pre & (np.abs(err) < PREALIGN_TOL_RAD)
    state.law_on = state.law_on | aligned
    pre = pre & ~aligned
    state.prealign_steps += pre
    state.failed |= pre & (state.prealign_steps * dt_s > PREALIGN_TIMEOUT_S)
    turn_max = p.drive.prealign_turn_radps
    omega = np.clip(PREALIGN_GAIN_PER_S * err, -turn_max, turn_max)
    wheels = saturate(0.0, omega, p.drive.half_separation_m, p.drive.wheel_limit_mps, "clip")
    return Prealign(omega, wheels.v_left_mps, wheels.v_right_mps)


def _note_law_start(state: LoopState, rec: Records, k: int, thm6_laws) -> None:
    """Step and true pose of runs whose law starts at step ``k``, and their thm6 bounds."""
    started = state.law_on & (state.law_start_step < 0)
    if not started.any():
        return
    state.law_start_step = np.where(started, k, state.law_start_step)
    for i in np.flatnonzero(started):
        heading_i = wrap_angle(float(state.heading_rad[i]))
        rec.start_pose_law[:, i] = state.x_m[i], state.y_m[i], heading_i
        if thm6_laws is not None:
            bounds = _thm6_at(thm6_laws[i], state.x_m[i], state.y_m[i], heading_i)
            rec.thm6[i] = bounds
            if not isinstance(bounds, str):
                rec.center6[:, i] = bounds.position_center_xy_m


def _thm6_at(law: MobiusLaw, x_m: float, y_m: float, heading_rad: float) -> Thm6Bounds | str:
    try:
        return thm6_bounds(law, float(x_m), float(y_m), float(heading_rad))
    except ValueError as err:
        return str(err)


class LawStep(NamedTuple):
    """The law's output of one step and the forward speed asked of the wheels."""

    out: TurnRate
    speed_cmd_mps: np.ndarray


def _law(
    shape: LoopShape,
    p: KernelParams,
    consts: Constants,
    state: LoopState,
    k: int,
    measured: Poses,
    plant: ChunkPlant,
) -> LawStep:
    """The Möbius law on the (predicted, course-corrected) measured pose, at the robust layer's speed."""
    pose, speed_std, speed_cmd = measured, p.law.speed_std_per_s, p.law.speed_mps
    if shape.robust:
        encoder = plant.encoder_speed_mps(state)
        state.measured_speed_mps = np.where(state.law_on, encoder, state.measured_speed_mps)
        if state.course is not None:
            state.course.update(state.law_on, *measured)
        if shape.latency_compensation:
            pose = _predict(state, k, shape.latency_steps, shape.dt_s, measured)
        if state.course is not None:
            x_m, y_m, heading_rad = pose
            pose = x_m, y_m, heading_rad + state.course.tau_slip_s * state.sent_turn_radps
        if shape.speed_feedback:
            speed_std = state.measured_speed_mps / p.circles.orbit_radius_m
        speed_cmd = np.minimum(p.law.speed_mps, state.measured_speed_mps + p.drive.ramp_mps2 * shape.dt_s)
    unit = standard_heading(p.frame, state.sin_heading, state.cos_heading) if consts.same_pose else None
    return LawStep(turn_rate(p.frame, p.law, *pose, speed_std, unit), speed_cmd)


def _predict(state: LoopState, k: int, lat: int, dt_s: float, measured: Poses) -> Poses:
    """``RobustLaw``'s latency prediction: the sent commands of the last ``lat`` steps (those
    after the law started), then half a hold of the one in force."""
    xl, yl, hl = measured
    for j in range(max(0, k - lat), k):
        valid = j >= state.law_start_step
        if valid.any():
            speed, turn = state.history[0, j % lat], state.history[1, j % lat]
            nx, ny, nh = arc_pose(xl, yl, hl, speed, turn, dt_s)
            xl, yl, hl = np.where(valid, nx, xl), np.where(valid, ny, yl), np.where(valid, nh, hl)
    return arc_pose(xl, yl, hl, state.sent_speed_mps, state.sent_turn_radps, 0.5 * dt_s)


def _command(
    shape: LoopShape, p: KernelParams, consts: Constants, state: LoopState, law: LawStep, pre: Prealign | None
) -> Command:
    """Saturated wheel speeds of the law, or of the pre-alignment where it still runs."""
    drive = p.drive
    omega, clamped = law.out.omega_radps, law.out.clamped
    wheels = saturate(
        law.speed_cmd_mps,
        omega,
        drive.half_separation_m,
        drive.wheel_limit_mps,
        shape.saturation,
        consts.unlimited,
    )
    left, right = wheels.v_left_mps, wheels.v_right_mps
    if pre is not None:
        on = state.law_on
        omega = np.where(on, omega, pre.omega_radps)
        left, right = np.where(on, left, pre.v_left_mps), np.where(on, right, pre.v_right_mps)
        clamped = clamped & on
    speed, turn = 0.5 * (left + right), (right - left) / drive.separation_m
    return Command(omega, left, right, clamped, speed, turn)


def _send(shape: LoopShape, state: LoopState, cmd: Command, k: int) -> None:
    """Hold the command; the robust layer remembers what the law sent."""
    state.cmd_left_mps, state.cmd_right_mps = cmd.v_left_mps, cmd.v_right_mps
    if not shape.robust:
        return
    state.sent_speed_mps = np.where(state.law_on, cmd.speed_mps, state.sent_speed_mps)
    state.sent_turn_radps = np.where(state.law_on, cmd.turn_radps, state.sent_turn_radps)
    if state.history is not None:
        slot = k % shape.latency_steps
        state.history[0, slot], state.history[1, slot] = state.sent_speed_mps, state.sent_turn_radps
    if state.course is not None:
        state.course.applied(state.law_on, cmd.turn_radps)


def _record(p, consts, state, rec, k, measured, law: LawStep, cmd: Command, *, prealigning: bool) -> None:
    """Fold the row of step ``k`` (true pose before the step, the command, the law's flags)."""
    abs_omega = np.abs(cmd.omega_radps)
    _record_circles(p, consts, state, rec, k)
    _record_errors(p, consts, state, rec, measured, law.out.error_abs2, abs_omega, prealigning)
    _record_effort(state, rec, cmd.omega_radps, abs_omega, prealigning)
    wheel = np.abs(cmd.v_left_mps)
    np.maximum(wheel, np.abs(cmd.v_right_mps), out=wheel)
    np.maximum(rec.max_wheel_mps, wheel, out=rec.max_wheel_mps)
    if not consts.unlimited:
        rec.limit_steps += wheel >= consts.limit_tol_mps
    rec.clamped_steps += cmd.clamped
    np.maximum(rec.max_omega, abs_omega, out=rec.max_omega)
    np.maximum(rec.max_turn_radps, np.abs(cmd.turn_radps), out=rec.max_turn_radps)


def _record_effort(state, rec: Records, omega, abs_omega, prealigning: bool) -> None:
    """The turning effort on law steps: the sum of |omega| and the largest step-to-step change
    (NaN before a run's first law step, which ``fmax`` skips)."""
    step = np.abs(omega - rec.last_omega_law)
    if not prealigning:
        np.fmax(rec.max_omega_step_law, step, out=rec.max_omega_step_law)
        rec.sum_abs_omega_law += abs_omega
        rec.last_omega_law[...] = omega
        return
    on = state.law_on
    rec.max_omega_step_law = np.where(on, np.fmax(rec.max_omega_step_law, step), rec.max_omega_step_law)
    rec.sum_abs_omega_law = np.where(on, rec.sum_abs_omega_law + abs_omega, rec.sum_abs_omega_law)
    rec.last_omega_law = np.where(on, omega, rec.last_omega_law)


def _record_circles(p: KernelParams, consts: Constants, state: LoopState, rec: Records, k: int) -> None:
    """Distance to the fence centre, and where and how far the pose is off the orbit."""
    c = p.circles
    np.maximum(
        rec.max_fence_d2, distance2(state.x_m, state.y_m, c.fence_x_m, c.fence_y_m), out=rec.max_fence_d2
    )
    orbit_d2 = distance2(state.x_m, state.y_m, c.orbit_x_m, c.orbit_y_m)
    outside = orbit_d2 >= consts.outside_hi2
    outside |= orbit_d2 <= consts.outside_lo2
    rec.last_outside1[outside] = k + 1
    if k >= consts.final_start_step:
        error = np.abs(np.sqrt(orbit_d2) - c.orbit_radius_m)
        np.maximum(rec.max_final_error_m, error, out=rec.max_final_error_m)


def _record_errors(p, consts, state, rec, measured, law_e2, abs_omega, prealigning: bool) -> None:
    """|E| of the true and the measured pose, the law's |omega| and the thm6 distance, on law steps."""
    if consts.same_pose:
        e_true = e_meas = law_e2
    else:
        cos_std, sin_std = standard_heading(p.frame, state.sin_heading, state.cos_heading)
        e_true = error_abs2(p.frame, p.law, state.x_m, state.y_m, cos_std, sin_std)
        if consts.reuse_law_error:
            e_meas = law_e2
        else:
            xm, ym, hm = measured
            th = hm - p.frame.rotation_rad
            e_meas = error_abs2(p.frame, p.law, xm, ym, np.cos(th), np.sin(th))
    dist2 = distance2(state.x_m, state.y_m, rec.center6[0], rec.center6[1]) if rec.thm6 is not None else None
    if not prealigning:
        np.maximum(rec.max_e2, e_true, out=rec.max_e2)
        np.maximum(rec.max_e_meas2, e_meas, out=rec.max_e_meas2)
        np.maximum(rec.max_omega_law, abs_omega, out=rec.max_omega_law)
        if dist2 is not None:
            np.fmax(rec.max_dist2, dist2, out=rec.max_dist2)
        return
    on = state.law_on
    rec.max_e2 = np.where(on, np.maximum(rec.max_e2, e_true), rec.max_e2)
    rec.max_e_meas2 = np.where(on, np.maximum(rec.max_e_meas2, e_meas), rec.max_e_meas2)
    rec.max_omega_law = np.where(on, np.maximum(rec.max_omega_law, abs_omega), rec.max_omega_law)
    if dist2 is not None:
        rec.max_dist2 = np.where(on, np.fmax(rec.max_dist2, dist2), rec.max_dist2)


def _result(p: KernelParams, state: LoopState, rec: Records) -> ChunkResult:
    min_margin = p.circles.fence_radius_m - np.sqrt(rec.max_fence_d2)
    max_e, max_e_meas = np.sqrt(rec.max_e2), np.sqrt(rec.max_e_meas2)
    failed = state.failed
    failed |= ~(np.isfinite(state.x_m) & np.isfinite(state.y_m) & np.isfinite(state.heading_rad))
    failed |= ~np.isfinite(min_margin)
    failed |= ~np.isfinite(max_e) | ~np.isfinite(rec.max_omega)
    tau = state.course.tau_slip_s if state.course is not None else np.full(p.n_runs, np.nan)
    return ChunkResult(
        min_margin, rec.last_outside1 - 1, rec.max_final_error_m, max_e, max_e_meas, rec.clamped_steps,
        rec.limit_steps, rec.max_wheel_mps, rec.max_omega, rec.max_omega_law, rec.max_turn_radps,
        rec.sum_abs_omega_law, rec.max_omega_step_law, state.prealign_steps, state.law_start_step,
        rec.start_pose_law, np.sqrt(rec.max_dist2), failed, rec.thm6, tau, 0.0,
    )  # fmt: skip
