"""The batch kernel's array maths against the scalar functions the closed loop calls.

Each property draws many laws in general position at once: the orbit centre anywhere, the
fence centre at any angle from it, radii over three decades, both roots, both directions,
barrier floors, tightened barriers and gain caps mixed in one array (some capped, some not),
and compares the kernel's function, run once over all of them, with the scalar one per law.
"""

from __future__ import annotations

import math
import zlib

import numpy as np
import pytest

from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import heading_window, near_pole_reason, wrap_angle
from geofence_mujoco.core.geometry import Circle, GeofenceGeometry
from geofence_mujoco.core.wheels import SATURATIONS, saturate
from geofence_mujoco.loop.kinematic import SMALL_TURN_RAD, arc
from geofence_mujoco.loop.sensing import PoseSensor, SensorModel
from geofence_mujoco.sweep.batch import maths
from geofence_mujoco.sweep.batch.noise import NOISE_BLOCK_STEPS, NoiseStream
from geofence_mujoco.sweep.batch.params import concat, frame_terms, law_terms

N_LAWS = 300
"""Laws drawn per property [-]."""
RTOL = 1e-9
"""Largest difference between the kernel and the scalar function, relative above 1 [-]."""


def close(got, expected, scale=1.0) -> np.ndarray:
    """Where ``got`` equals ``expected`` to :data:`RTOL` of max(1, |expected|, scale)."""
    bound = RTOL * np.maximum(np.maximum(1.0, np.abs(expected)), scale)
    return np.abs(np.asarray(got) - np.asarray(expected)) <= bound


def random_law(rng: np.random.Generator, root: str, direction: str) -> MobiusLaw:
    """A law in general position: any orbit centre, fence centre at any angle, any scale."""
    radius_m = 10.0 ** rng.uniform(-1.5, 1.5)
    orbit_xy = radius_m * rng.uniform(-20.0, 20.0, 2)
    lam = rng.uniform(0.05, 2.0)
    angle = rng.uniform(-math.pi, math.pi)
    fence_xy = orbit_xy + lam * radius_m * np.array([math.cos(angle), math.sin(angle)])
    mu = 1.0 + lam + rng.uniform(0.1, 2.0)
    geometry = GeofenceGeometry(
        Circle(tuple(orbit_xy), radius_m), Circle(tuple(fence_xy), mu * radius_m), root
    )
    base = MobiusLaw(geometry, speed_mps=rng.uniform(0.1, 2.0) * radius_m, kappa=10.0 ** rng.uniform(-3, 0))
    return MobiusLaw(
        geometry,
        speed_mps=base.speed_mps,
        kappa=base.kappa,
        direction=direction,
        barrier_floor=10.0 ** rng.uniform(-4, math.log10(0.5)),
        barrier_radius=None if rng.uniform() < 0.5 else rng.uniform(0.3, 1.0) * base.delta_T,
        max_gain=math.inf if rng.uniform() < 0.5 else 10.0 ** rng.uniform(-1, 3),
    )


def random_poses(rng: np.random.Generator, law: MobiusLaw) -> tuple[float, float, float]:
    """A pose inside the fence (or just outside it), off the map's pole, any heading."""
    fence = law.geometry.fence
    while True:
        r = fence.radius_m * math.sqrt(rng.uniform(0.0, 1.1))
        z = fence.center + r * complex(math.cos(a := rng.uniform(-math.pi, math.pi)), math.sin(a))
        if near_pole_reason(law, z.real, z.imag) is None:
            return z.real, z.imag, rng.uniform(-3 * math.pi, 3 * math.pi)


@pytest.fixture(params=[(root, d) for root in ("small", "large") for d in ("ccw", "cw")], ids=str)
def laws(request):
    """:data:`N_LAWS` random laws of one root and direction, their kernel terms and a pose each."""
    root, direction = request.param
    rng = np.random.default_rng(zlib.crc32("-".join(request.param).encode()))
    drawn = [random_law(rng, root, direction) for _ in range(N_LAWS)]
    poses = np.array([random_poses(rng, law) for law in drawn]).T
    frame = concat([frame_terms(law) for law in drawn])
    terms = concat([law_terms(law) for law in drawn])
    return drawn, frame, terms, poses, rng


def test_the_laws_are_in_general_position(laws):
    drawn, frame, _, _, _ = laws
    assert np.ptp(np.cos(frame.rotation_rad)) > 1.5 and np.ptp(np.sin(frame.rotation_rad)) > 1.5
    assert np.ptp(np.log10([law.geometry.orbit.radius_m for law in drawn])) > 2.0
    assert np.ptp(frame.origin_x_m) > 1.0 and np.ptp(frame.origin_y_m) > 1.0
    assert any(math.isinf(law.max_gain) for law in drawn) and any(
        math.isfinite(law.max_gain) for law in drawn
    )


def test_transformed_state_is_the_laws(laws):
    drawn, frame, terms, (x, y, h), _ = laws
    th = h - frame.rotation_rad
    t = maths.transformed(frame, terms, x, y, np.cos(th), np.sin(th))
    for i, law in enumerate(drawn):
        s = law.transformed_state(float(x[i]), float(y[i]), float(h[i]))
        rho, unit = complex(s.rho), complex(s.heading_unit)
        assert close(t.rho_re[i], rho.real, abs(rho)) and close(t.rho_im[i], rho.imag, abs(rho)), i
        assert close(t.heading_re[i], unit.real) and close(t.heading_im[i], unit.imag), i


def test_the_laws_array_form_is_its_scalar_form_bit_for_bit(laws):
    """``MobiusLaw.transformed_state`` of arrays (the vector env, the run log) gives each pose
    exactly the bits, signed zeros included, that it gives that pose alone, at the law's speed
    and at another, and at the special poses where a product is an exact zero (the heading
    +-0, the orbit's or the fence's centre, an axis through either)."""
    drawn, _, _, (x, y, h), rng = laws
    fields = ("rho", "heading_unit", "error", "rho_speed", "chi_dot")
    root, direction = drawn[0].geometry.root, drawn[0].direction
    paper = GeofenceGeometry(Circle((0.0, 0.0), 1.0), Circle((0.5, 0.0), math.sqrt(2.5)), root)
    aligned = MobiusLaw(paper, speed_mps=1.0, kappa=0.02, direction=direction)  # no frame rotation
    for i, law in enumerate([aligned, *drawn[:60]]):
        geo = law.geometry
        orbit, fence = geo.orbit.center, geo.fence.center
        xs, ys, hs = (v + rng.normal(0.0, 0.05 * geo.orbit.radius_m, 40) for v in (x[i], y[i], h[i]))
        xs[:4], ys[:4] = (
            (orbit.real, fence.real, orbit.real, x[i]),
            (orbit.imag, fence.imag, y[i], orbit.imag),
        )
        hs[:8] = (0.0, -0.0, 0.0, -0.0, geo.frame.rotation_rad, -0.0, math.pi, -math.pi)
        for speed in (None, 0.37 * law.speed_mps):
            arrays = law.transformed_state(xs, ys, hs, speed)
            for j in range(xs.size):
                one = law.transformed_state(float(xs[j]), float(ys[j]), float(hs[j]), speed)
                for field in fields:
                    ours, theirs = getattr(arrays, field)[j], getattr(one, field)
                    assert np.array(ours, complex).tobytes() == np.array(theirs, complex).tobytes(), (
                        field,
                        j,
                        ours,
                        theirs,
                    )


def test_turn_rate_is_the_laws_omega_at_any_speed(laws):
    drawn, frame, terms, (x, y, h), rng = laws
    speed = np.array([law.speed_mps for law in drawn]) * rng.uniform(0.0, 2.0, N_LAWS)
    radius = np.array([law.geometry.orbit.radius_m for law in drawn])
    got = maths.turn_rate(frame, terms, x, y, h, speed / radius)
    sin_h, cos_h = np.sin(h), np.cos(h)
    cached = maths.turn_rate(
        frame, terms, x, y, h, speed / radius, maths.standard_heading(frame, sin_h, cos_h)
    )
    errors = maths.error_abs2(frame, terms, x, y, *maths.standard_heading(frame, sin_h, cos_h))
    clamped = 0
    for i, law in enumerate(drawn):
        out = law.omega(float(x[i]), float(y[i]), float(h[i]), float(speed[i]))
        e2 = float(out.error_abs) ** 2
        assert close(got.omega_radps[i], out.omega_radps) and close(cached.omega_radps[i], out.omega_radps), i
        assert close(got.error_abs2[i], e2) and close(errors[i], e2), i
        assert bool(got.clamped[i]) == bool(out.clamped), i
        clamped += bool(out.clamped)
    assert 0 < clamped < N_LAWS  # both sides of the barrier floor were drawn


def test_best_heading_is_the_windows(laws):
    drawn, frame, terms, (x, y, _), _ = laws
    best, ok = maths.best_heading(frame, terms, x, y)
    assert ok.all()  # the poses were drawn off the pole
    for i, law in enumerate(drawn):
        expected = heading_window(law, float(x[i]), float(y[i])).best_heading_rad
        assert abs(wrap_angle(float(best[i]) - expected)) <= RTOL, i


def test_best_heading_marks_the_pole_as_undefined(laws):
    drawn, frame, terms, _, rng = laws
    poles = [law.geometry.frame.from_standard(-1.0 / law.geometry.alpha) for law in drawn]
    nudge = np.array([law.geometry.orbit.radius_m for law in drawn]) * rng.uniform(-1e-3, 1e-3, N_LAWS)
    x = np.array([p.real for p in poles]) + nudge
    y = np.array([p.imag for p in poles])
    _, ok = maths.best_heading(frame, terms, x, y)
    assert not ok.any()
    assert all(near_pole_reason(law, float(x[i]), float(y[i])) is not None for i, law in enumerate(drawn))


@pytest.mark.parametrize("strategy", SATURATIONS)
def test_saturate_is_the_wheels(strategy):
    rng = np.random.default_rng(11)
    n = 2000
    sep = 10.0 ** rng.uniform(-2, 0, n)
    limit = 10.0 ** rng.uniform(-1, 1, n)
    speed = limit * rng.uniform(-1.5, 1.5, n)
    omega = limit / sep * rng.uniform(-4.0, 4.0, n)
    got = maths.saturate(speed, omega, 0.5 * sep, limit, strategy)
    for i in range(n):
        want = saturate(float(speed[i]), float(omega[i]), float(sep[i]), float(limit[i]), strategy)
        assert (got.v_left_mps[i], got.v_right_mps[i], bool(got.saturated[i])) == tuple(want), i
    assert 0.1 < got.saturated.mean() < 0.9


def test_saturate_without_any_limit_is_the_plain_mapping():
    rng = np.random.default_rng(12)
    speed, omega, sep = rng.uniform(-2, 2, 50), rng.uniform(-50, 50, 50), rng.uniform(0.01, 1, 50)
    got = maths.saturate(speed, omega, 0.5 * sep, np.full(50, np.inf), "clip", unlimited=True)
    for i in range(50):
        want = saturate(float(speed[i]), float(omega[i]), float(sep[i]), math.inf, "clip")
        assert (got.v_left_mps[i], got.v_right_mps[i], bool(got.saturated[i])) == tuple(want)


def test_arc_is_the_unicycles_for_turns_large_small_and_none():
    rng = np.random.default_rng(13)
    n = 3000
    x, y = rng.uniform(-50, 50, n), rng.uniform(-50, 50, n)
    h = rng.uniform(-10.0, 10.0, n)
    speed = 10.0 ** rng.uniform(-3, 1, n) * rng.choice([-1.0, 1.0], n)
    dt = 10.0 ** rng.uniform(-3, -1, n)
    omega = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-14, 2, n)
    omega[:20] = 0.0
    with np.errstate(divide="ignore", invalid="ignore"):  # omega = 0: the straight line is used
        got = maths.arc(x, y, h, np.sin(h), np.cos(h), speed, omega, dt)
    small = 0
    for i in range(n):
        wx, wy, wh = arc(
            float(x[i]), float(y[i]), float(h[i]), float(speed[i]), float(omega[i]), float(dt[i])
        )
        # radius * (sin(h + turn) - sin(h)) cancels: both forms lose eps * |h| * radius
        turn = max(abs(omega[i] * dt[i]), SMALL_TURN_RAD)
        lost = 1e-15 * (1.0 + abs(h[i])) * abs(speed[i] * dt[i]) / turn / RTOL
        assert close(got.x_m[i], wx, lost) and close(got.y_m[i], wy, lost), i
        assert abs(wrap_angle(float(got.heading_rad[i]) - wh)) <= 1e-12 * max(1.0, abs(wh)), i
        assert -math.pi <= got.heading_rad[i] < math.pi
        small += abs(omega[i] * dt[i]) <= SMALL_TURN_RAD
    np.testing.assert_array_equal(got.sin_heading, np.sin(got.heading_rad))
    np.testing.assert_array_equal(got.cos_heading, np.cos(got.heading_rad))
    assert 20 < small < n - 100


def test_wrap_is_wrap_angle():
    angles = np.concatenate([np.random.default_rng(14).uniform(-1e3, 1e3, 5000), [-math.pi, math.pi, 0.0]])
    got = maths.wrap(angles)
    assert np.all((got >= -math.pi) & (got < math.pi))
    for angle, wrapped in zip(angles, got, strict=True):
        assert abs(wrap_angle(float(wrapped) - wrap_angle(float(angle)))) <= 1e-12 * max(1.0, abs(angle))


def test_noise_stream_is_the_pose_sensors_across_blocks():
    seeds = np.array([0, 7, 123_456, 2**31 - 1])
    pos, head = np.array([0.002, 0.0, 0.01, 1.0]), np.array([0.01, 0.5, 0.0, 2.0])
    n_steps = 2 * NOISE_BLOCK_STEPS + 17
    stream = NoiseStream(seeds, pos, head, n_steps)
    sensors = [
        PoseSensor(SensorModel(float(p), float(q), 0, int(s)), n_steps)
        for s, p, q in zip(seeds, pos, head, strict=True)
    ]
    for step in range(n_steps):
        dx, dy, dh = stream.at(step)
        for i, sensor in enumerate(sensors):
            assert (dx[i], dy[i], dh[i]) == sensor.measure(step, 0.0, 0.0, 0.0), (step, i)


def test_noise_stream_without_noise_draws_nothing():
    stream = NoiseStream(np.array([1, 2]), np.zeros(2), np.zeros(2), 10)
    assert not stream.active and stream.at(0) is None
