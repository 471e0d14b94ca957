"""The CBF-QP comparison law (core/cbf.py) on the ideal unicycle, and its closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from geofence_mujoco.core.cbf import (
    CbfLaw,
    heading_window,
    hold_drop_bound_m2,
    is_feasible_start,
    sampled_floor_m2,
    solve_filter,
    turn_rate_bound_radps,
)
from geofence_mujoco.core.geometry import Circle
from geofence_mujoco.errors import ModelError

RATE_HZ = 1000.0
"""Control rate of the property test; the command is held per step (exact arcs) [Hz]."""
STARTS = 24
"""Feasible starts simulated together per drawn law [-]."""


def step(x, y, theta, omega, speed, dt):
    """The exact unicycle arc over one hold of ``dt`` with ``omega`` held."""
    half = 0.5 * omega * dt
    chord = speed * dt * np.sinc(half / np.pi)
    return x + chord * np.cos(theta + half), y + chord * np.sin(theta + half), theta + 2.0 * half


def feasible_starts(law: CbfLaw, rng: np.random.Generator, n: int):
    """Up to ``n`` poses of the safe set: random ones, half of them on its edge (window ends)."""
    fence = law.fence
    r = fence.radius_m * np.sqrt(rng.uniform(0.0, 1.0, 40 * n))
    a = rng.uniform(-np.pi, np.pi, r.size)
    x, y = fence.center_xy_m[0] + r * np.cos(a), fence.center_xy_m[1] + r * np.sin(a)
    poses = []
    for xi, yi in zip(x, y, strict=True):
        window = heading_window(law, float(xi), float(yi))
        if window.width_rad == 0.0:
            continue
        if window.width_rad >= 2 * np.pi:
            heading = rng.uniform(-np.pi, np.pi)
        else:  # an edge of the window (h_c = h_margin) or inside it
            frac = rng.choice([-1.0, 1.0]) if len(poses) % 2 else rng.uniform(-1.0, 1.0)
            heading = window.best_heading_rad + 0.5 * frac * window.width_rad * (1.0 - 1e-9)
        poses.append((xi, yi, heading))
        if len(poses) == n:
            break
    return np.array(poses).T


@st.composite
def laws(draw):
    """General position: fence centre off the orbit centre, any radii, both directions."""
    r_o = draw(st.floats(0.3, 3.0))
    c_o = complex(draw(st.floats(-3.0, 3.0)), draw(st.floats(-3.0, 3.0)))
    lam = draw(st.floats(0.05, 1.0))
    angle = draw(st.floats(-math.pi, math.pi))
    c_f = c_o + lam * r_o * complex(math.cos(angle), math.sin(angle))
    fence_radius = r_o * (1.0 + lam + draw(st.floats(0.2, 1.5)))
    speed = r_o * draw(st.floats(0.3, 1.0))
    rho = r_o * draw(st.floats(0.1, 0.9))
    finite = draw(st.booleans())
    omega_max = draw(st.floats(1.25, 4.0)) * speed / rho if finite else math.inf
    kwargs = dict(
        fence=Circle((c_f.real, c_f.imag), fence_radius),
        orbit=Circle((c_o.real, c_o.imag), r_o),
        speed_mps=speed,
        direction=draw(st.sampled_from(["ccw", "cw"])),
        path_gain_per_m=draw(st.floats(0.3, 3.0)) / r_o,
        heading_gain_per_s=draw(st.floats(0.5, 5.0)),
        barrier_gain_per_s=draw(st.floats(0.2, 5.0)),
        turn_radius_m=rho,
        omega_max_radps=omega_max,
    )
    law = CbfLaw(**kwargs)
    assume(law.guaranteed)  # the constraint is feasible on the whole safe set
    # the sampled-data tightening for the 1 kHz hold (finite bound), else a small fixed one
    bound = omega_max if finite else 4.0 * speed / rho
    margin = min(sampled_floor_m2(law, 1.0 / RATE_HZ, bound), 0.01 * (fence_radius - rho) ** 2)
    try:
        law = CbfLaw(**{**kwargs, "h_margin_m2": margin})
    except ModelError:
        assume(False)
    return law, draw(st.integers(0, 2**32 - 1))


def simulate(law: CbfLaw, x, y, theta, duration_s: float, rate_hz: float = RATE_HZ):
    """Run the filtered law on the ideal unicycle; the per-step outputs, stacked."""
    dt = 1.0 / rate_hz
    rows = []
    for _ in range(round(duration_s * rate_hz)):
        out = law.omega(x, y, theta)
        rows.append(
            (
                out.omega_radps,
                out.constraint_a,
                out.constraint_b,
                out.h,
                out.fence_margin_m,
                out.conflict,
                out.active,
                out.error_abs,
            )
        )
        x, y, theta = step(x, y, theta, out.omega_radps, law.speed_mps, dt)
    names = ("omega", "a", "b", "h", "fence_margin", "conflict", "active", "error_abs")
    return {name: np.array([row[i] for row in rows]) for i, name in enumerate(names)}, (x, y, theta)


def check_safety(law: CbfLaw, seed: int, duration_s: float) -> None:
    x, y, theta = feasible_starts(law, np.random.default_rng(seed), STARTS)
    assume(np.size(x) >= 4)
    assert np.all(is_feasible_start(law, x, y, theta))
    log, _ = simulate(law, x, y, theta, duration_s)
    assert not log["conflict"].any()
    scale = np.maximum(1.0, np.abs(log["b"]))
    assert np.all(log["a"] * log["omega"] >= log["b"] - 1e-9 * scale), "a omega >= b broken"
    assert np.all(log["fence_margin"] >= 0.0), np.min(log["fence_margin"])
    floor = sampled_floor_m2(law, 1.0 / RATE_HZ, float(np.max(np.abs(log["omega"]))))
    assert np.min(log["h"]) >= law.h_margin_m2 - floor - 1e-12
    assert np.max(np.abs(log["omega"])) <= turn_rate_bound_radps(law) * (1 + 1e-12)


@settings(
    max_examples=2, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)
@given(laws())
def test_filtered_law_keeps_the_constraint_and_the_fence_from_feasible_starts(case):
    law, seed = case
    check_safety(law, seed, duration_s=20.0)


@pytest.mark.slow
@settings(
    max_examples=4, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much]
)
@given(laws())
def test_filtered_law_keeps_the_constraint_and_the_fence_many_draws(case):
    law, seed = case
    check_safety(law, seed, duration_s=15.0)


def test_closed_form_equals_brute_force_minimisation():
    rng = np.random.default_rng(21)
    n = 400
    omega_nom = rng.uniform(-6.0, 6.0, n)
    a = rng.normal(size=n) * rng.choice([0.0, 1e-3, 1.0, 10.0], n)
    b = rng.normal(size=n) * rng.choice([0.0, 1.0, 10.0], n)
    w = rng.choice([0.5, 2.0, 5.0], n)
    grid = np.linspace(-1.0, 1.0, 40001)
    omega, active, conflict = solve_filter(omega_nom, a, b, w)
    omega_inf, _, conflict_inf = solve_filter(omega_nom, a, b, math.inf)
    for i in range(n):
        candidates = w[i] * grid
        ok = a[i] * candidates >= b[i]
        spacing = 2.0 * w[i] / (grid.size - 1)
        assert conflict[i] == (not ok.any())
        assert active[i] == (a[i] * omega_nom[i] < b[i])
        if ok.any():
            best = candidates[ok][np.argmin((candidates[ok] - omega_nom[i]) ** 2)]
            assert a[i] * omega[i] >= b[i] - 1e-12 * max(1.0, abs(b[i]))
        elif a[i] == 0.0:  # every command is equally (un)safe: the nominal, clipped, is kept
            best = np.clip(omega_nom[i], -w[i], w[i])
        else:
            best = candidates[np.argmax(a[i] * candidates)]
        assert abs(omega[i] - best) <= spacing, (i, omega_nom[i], a[i], b[i], w[i], omega[i], best)
        # unbounded: infeasible only for a = 0 < b, else the projection on {a omega >= b}
        assert conflict_inf[i] == (a[i] == 0.0 and b[i] > 0.0)
        if a[i] != 0.0:
            expected = max(omega_nom[i], b[i] / a[i]) if a[i] > 0 else min(omega_nom[i], b[i] / a[i])
            assert omega_inf[i] == pytest.approx(expected, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_nominal_law_converges_to_the_orbit_when_the_fence_does_not_bind(direction):
    orbit = Circle((0.4, -0.3), 1.0)
    law = CbfLaw(Circle((1.0, 0.0), 12.0), orbit, 0.5, direction, turn_radius_m=0.5)
    x = np.array([2.5, -1.0, 0.4, 0.1])
    y = np.array([0.0, 1.5, -0.2, -2.8])
    theta = np.array([0.0, 2.0, -1.0, 3.0])
    log, (x, y, theta) = simulate(law, x, y, theta, duration_s=30.0, rate_hz=200.0)
    assert not log["active"].any()
    tol_m = 1e-4 * orbit.radius_m
    assert np.all(log["error_abs"][-1] < tol_m), log["error_abs"][-1]
    # the heading is tangent to the orbit, in its direction
    radial = np.arctan2(y - orbit.center_xy_m[1], x - orbit.center_xy_m[0])
    tangent = radial + (np.pi / 2 if direction == "ccw" else -np.pi / 2)
    assert np.all(np.abs(np.angle(np.exp(1j * (theta - tangent)))) < 1e-3)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_a_bound_below_v_over_rho_conflicts_and_gives_the_safest_endpoint(direction):
    s = 1.0 if direction == "ccw" else -1.0
    fence, rho = Circle((0.0, 0.0), 2.0), 0.5
    law = CbfLaw(fence, Circle((0.2, 0.0), 0.5), 1.0, direction, turn_radius_m=rho, omega_max_radps=0.5)
    assert not law.guaranteed
    # escape centre on the edge of the safe set, moving outwards: a omega >= b needs s v / rho
    theta = 0.3
    p = complex(1.5, 0.0) - s * rho * 1j * complex(math.cos(theta), math.sin(theta))
    out = law.omega(p.real, p.imag, theta)
    assert out.h == pytest.approx(0.0, abs=1e-12)
    assert out.constraint_b / out.constraint_a == pytest.approx(s * law.speed_mps / rho)
    assert out.conflict and out.clamped
    assert out.omega_radps == s * law.omega_max_radps
    assert not is_feasible_start(law, p.real, p.imag, theta)
    # with room in the bound the same pose is feasible, and turning at s v / rho meets it
    roomy = CbfLaw(fence, law.orbit, 1.0, direction, turn_radius_m=rho, omega_max_radps=3.0)
    fine = roomy.omega(p.real, p.imag, theta)
    assert not fine.conflict and is_feasible_start(roomy, p.real, p.imag, theta)
    assert fine.constraint_a * fine.omega_radps >= fine.constraint_b
    escape = solve_filter(s / rho, fine.constraint_a, fine.constraint_b, 3.0)
    assert not escape[1] and escape[0] == s / rho


@pytest.mark.parametrize(
    ("change", "quantity"),
    [
        ({"speed_mps": 0.0}, "speed_mps"),
        ({"speed_mps": math.inf}, "speed_mps"),
        ({"direction": "up"}, "direction"),
        ({"path_gain_per_m": -1.0}, "path_gain_per_m"),
        ({"heading_gain_per_s": 0.0}, "heading_gain_per_s"),
        ({"heading_gain_per_s": math.nan}, "heading_gain_per_s"),
        ({"barrier_gain_per_s": -0.1}, "barrier_gain_per_s"),
        ({"barrier_gain_per_s": math.inf}, "barrier_gain_per_s"),
        ({"omega_max_radps": 0.0}, "omega_max_radps"),
        ({"omega_max_radps": math.nan}, "omega_max_radps"),
        ({"turn_radius_m": None, "omega_max_radps": math.inf}, "turn_radius_m"),
        ({"turn_radius_m": -0.2}, "turn_radius_m"),
        ({"turn_radius_m": 3.0}, "turn_radius_m"),
        ({"h_margin_m2": -1e-3}, "h_margin_m2"),
        ({"h_margin_m2": 10.0}, "h_margin_m2"),
        ({"orbit": Circle((2.0, 0.0), 1.0)}, "orbit"),  # leaves the fence
        ({"turn_radius_m": 1.7}, "orbit"),  # escape circle of the orbit leaves the fence
    ],
)
def test_bad_parameters_raise_model_error(change, quantity):
    base = dict(
        fence=Circle((0.3, 0.0), 2.5), orbit=Circle((0.0, 0.0), 1.0), speed_mps=0.5, turn_radius_m=0.4
    )
    CbfLaw(**base)
    with pytest.raises(ModelError) as err:
        CbfLaw(**{**base, **change})
    assert err.value.quantity == quantity


def test_scalars_and_arrays_give_the_same_numbers():
    law = CbfLaw(Circle((0.3, -0.2), 2.0), Circle((0.0, 0.0), 0.8), 0.6, "cw", omega_max_radps=2.5)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-1.8, 1.8, 60), rng.uniform(-1.8, 1.8, 60)
    theta = rng.uniform(-4.0, 4.0, 60)
    arrays = law.omega(x, y, theta, speed_mps=0.55)
    assert arrays.conflict.any() or arrays.active.any()  # the sample exercises the filter
    for i in range(x.size):
        one = law.omega(float(x[i]), float(y[i]), float(theta[i]), speed_mps=0.55)
        for name, value in one._asdict().items():
            expected = getattr(arrays, name)[i]
            if isinstance(expected, np.bool_):
                assert type(value) is bool and value == expected, name
            else:
                assert type(value) is float and value == pytest.approx(expected, rel=1e-13, abs=1e-13), name
        assert (
            is_feasible_start(law, float(x[i]), float(y[i]), float(theta[i]))
            == is_feasible_start(law, x, y, theta)[i]
        )


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_heading_window_is_the_set_of_headings_with_h_above_the_margin(direction):
    law = CbfLaw(
        Circle((0.3, -0.2), 2.0), Circle((0.0, 0.0), 0.8), 0.6, direction, turn_radius_m=0.5, h_margin_m2=0.2
    )
    headings = np.linspace(-np.pi, np.pi, 2001)
    rng = np.random.default_rng(4)
    for x, y in [(0.3, -0.2), *rng.uniform(-2.2, 2.2, (40, 2))]:
        window = heading_window(law, x, y)
        h, _ = law.barrier(x, y, headings)
        inside = np.array([window.contains(t) for t in headings])
        in_intervals = np.array([any(lo <= t <= hi for lo, hi in window.intervals_rad) for t in headings])
        edge = np.abs(h - law.h_margin_m2) < 1e-6
        assert np.all((inside == (h >= law.h_margin_m2)) | edge)
        assert np.all((in_intervals == inside) | edge)
        assert window.max_h_m2 == pytest.approx(float(law.barrier(x, y, window.best_heading_rad)[0]))
        assert window.max_h_m2 >= np.max(h) - 1e-12


def test_turn_rate_and_hold_drop_bounds_hold_on_sampled_poses():
    law = CbfLaw(
        Circle((0.5, 0.0), 2.0),
        Circle((0.0, 0.0), 1.0),
        0.7,
        "ccw",
        omega_max_radps=math.inf,
        turn_radius_m=0.3,
    )
    rng = np.random.default_rng(5)
    x, y, theta = rng.uniform(-1.5, 2.5, 20000), rng.uniform(-2.0, 2.0, 20000), rng.uniform(-4, 4, 20000)
    keep = is_feasible_start(law, x, y, theta)
    x, y, theta = x[keep], y[keep], theta[keep]
    out = law.omega(x, y, theta)
    assert np.max(np.abs(out.omega_radps)) <= turn_rate_bound_radps(law)
    # one hold with any |omega| <= omega_b from the safe set
    hold_s, omega_b = 0.05, 8.0
    omega = rng.uniform(-omega_b, omega_b, x.size)
    x1, y1, theta1 = step(x, y, theta, omega, law.speed_mps, hold_s)
    drop = law.barrier(x, y, theta)[0] - law.barrier(x1, y1, theta1)[0]
    assert np.max(drop) <= hold_drop_bound_m2(law, hold_s, omega_b)
