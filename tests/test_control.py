"""The barrier law: paper numbers, both forms, chi_dot, invariances, never NaN."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geofence_mujoco.config.schema import MODEL_FIELDS, config_error
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.geometry import Circle, GeofenceGeometry
from geofence_mujoco.errors import ConfigError, GeometryError, ModelError

ORBIT = Circle((0.0, 0.0), 1.0)
FENCE = Circle((0.5, 0.0), math.sqrt(2.5))
START = (-0.9, -0.6653, math.radians(-60.0))


def paper_law(root: str, direction: str = "ccw") -> MobiusLaw:
    return MobiusLaw(GeofenceGeometry(ORBIT, FENCE, root), speed_mps=1.0, kappa=0.02, direction=direction)


def eta_terms(law: MobiusLaw, x: float, y: float, heading: float) -> tuple[float, float, float]:
    """eta_a, eta_b, eta of Remark "Feasible initial conditions", written out as printed."""
    a = law.geometry.alpha
    r = complex(x, y)
    r_abs, phi = abs(r), math.atan2(y, x)
    s = law.sigma * law.geometry.sign_delta
    eta_a = a * a + a * r_abs * math.cos(phi) - s * (math.sin(heading) + a * r_abs * math.sin(heading - phi))
    eta_b = a * r_abs * math.sin(phi) + s * (math.cos(heading) + a * r_abs * math.cos(heading - phi))
    eta = math.sqrt(1 + 2 * a * r_abs * math.cos(phi) + a * a * r_abs * r_abs)
    return eta_a, eta_b, eta


# Section 7, "Numerical Simulations": (root, delta_T, rho(0), gamma(0) deg, |E(0)|, eta_a, eta_b, eta)
PAPER_TABLE = [
    ("small", 0.1325, (0.0016, -0.6039), 2.3326, 0.106, -0.045, -0.0511, 0.6428),
    ("large", 0.4189, (0.0044, 1.656), 2.0313, 0.3509, -0.5162, 0.1741, 1.5526),
]


def _digits(printed: float) -> float:
    """Half a unit in the last printed digit."""
    text = f"{printed}"
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10.0**-decimals


@pytest.mark.parametrize(("root", "delta", "rho0", "gamma0", "e0", "eta_a", "eta_b", "eta"), PAPER_TABLE)
def test_section_7_numbers(root, delta, rho0, gamma0, e0, eta_a, eta_b, eta):
    law = paper_law(root)
    s = law.transformed_state(*START)
    assert law.delta_T == pytest.approx(delta, abs=_digits(delta))
    assert s.rho.real == pytest.approx(rho0[0], abs=_digits(rho0[0]))
    assert s.rho.imag == pytest.approx(rho0[1], abs=_digits(rho0[1]))
    gamma_deg = math.degrees(math.atan2(s.heading_unit.imag, s.heading_unit.real))
    assert (gamma_deg - gamma0 + 90) % 180 - 90 == pytest.approx(0.0, abs=_digits(gamma0))
    assert abs(s.error) == pytest.approx(e0, abs=_digits(e0))
    got = eta_terms(law, *START)
    for value, printed in zip(got, (eta_a, eta_b, eta), strict=True):
        assert value == pytest.approx(printed, abs=_digits(printed))
    # eq. initial_conditions and eq. error_actual_plane_parameters describe the same |E(0)|
    assert math.hypot(got[0], got[1]) / got[2] == pytest.approx(abs(s.error), rel=1e-12)


def test_section_7_signs():
    small, large = paper_law("small"), paper_law("large")
    assert (small.sigma, small.geometry.sign_delta) == pytest.approx((0.5, 1.0))
    assert (large.sigma, large.geometry.sign_delta) == pytest.approx((-2.0, -1.0))
    assert paper_law("small", "cw").sigma == pytest.approx(-0.5)


def random_poses(law: MobiusLaw, rng: np.random.Generator, n: int) -> tuple[np.ndarray, ...]:
    fence = law.geometry.fence
    radius = fence.radius_m * np.sqrt(rng.uniform(0, 0.98, n))
    z = fence.center + radius * np.exp(1j * rng.uniform(0, 2 * np.pi, n))
    return z.real, z.imag, rng.uniform(-np.pi, np.pi, n)


@pytest.mark.parametrize("root", ["small", "large"])
@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_actual_and_transformed_forms_agree(root, direction):
    law = paper_law(root, direction)
    x, y, heading = random_poses(law, np.random.default_rng(1), 4000)
    s = law.transformed_state(x, y, heading)
    gamma = np.angle(s.heading_unit)
    actual = law.omega(x, y, heading)
    transformed = law.omega_transformed(s.rho, gamma)
    assert (~actual.clamped).sum() > 100
    np.testing.assert_array_equal(transformed.clamped, actual.clamped)
    np.testing.assert_allclose(transformed.omega_radps, actual.omega_radps, rtol=1e-7, atol=1e-7)


def test_printed_xi_dot_has_the_wrong_sign_for_the_large_root():
    """The printed xi_dot lacks sgn(Delta): it equals chi_dot for alpha_s, -chi_dot for alpha_l."""
    for root, expected_sign in (("small", 1.0), ("large", -1.0)):
        law = paper_law(root)
        a = law.geometry.alpha
        x, y, heading = random_poses(law, np.random.default_rng(2), 50)
        s = law.transformed_state(x, y, heading)
        gamma, psi = np.angle(s.heading_unit), np.angle(s.rho)
        printed_xi_dot = 2 * a * 1.0 / (1 - a * a) * (np.abs(s.rho) * np.sin(gamma - psi) - np.sin(gamma))
        np.testing.assert_allclose(-printed_xi_dot, expected_sign * s.chi_dot, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("root", ["small", "large"])
def test_chi_dot_matches_finite_difference_along_a_trajectory(root):
    law = paper_law(root)
    dt = 1e-4
    n = 4000
    x, y, heading = START
    xs, ys, hs = np.empty(n), np.empty(n), np.empty(n)
    for k in range(n):
        xs[k], ys[k], hs[k] = x, y, heading
        omega = 0.7 + 0.5 * math.sin(3 * k * dt)
        x += law.speed_mps * math.cos(heading + 0.5 * omega * dt) * dt
        y += law.speed_mps * math.sin(heading + 0.5 * omega * dt) * dt
        heading += omega * dt
    s = law.transformed_state(xs, ys, hs)
    chi = np.unwrap(hs - np.angle(s.heading_unit))
    numeric = np.gradient(chi, dt)
    np.testing.assert_allclose(numeric[5:-5], s.chi_dot[5:-5], rtol=1e-3, atol=1e-4)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-3, 3), st.floats(-3, 3), st.floats(0.2, 4), st.floats(-math.pi, math.pi),
    st.floats(0.05, 0.9), st.floats(0.1, 2.0), st.sampled_from(["small", "large"]),
    st.sampled_from(["ccw", "cw"]), st.integers(0, 10**6),
)  # fmt: skip
def test_translation_rotation_scaling_invariance(cx, cy, scale, angle, lam, gap, root, direction, seed):
    """A congruent copy (scaled by r_d, speed scaled too) gets the same omega and |E|."""
    base = MobiusLaw(
        GeofenceGeometry(Circle((0, 0), 1), Circle((lam, 0), 1 + lam + gap), root),
        0.5,
        0.05,
        direction,
    )
    rot = complex(math.cos(angle), math.sin(angle))
    c = complex(cx, cy)
    moved_fence = c + scale * rot * lam
    moved = MobiusLaw(
        GeofenceGeometry(
            Circle((cx, cy), scale),
            Circle((moved_fence.real, moved_fence.imag), scale * (1 + lam + gap)),
            root,
        ),
        0.5 * scale,
        0.05,
        direction,
    )
    x, y, heading = random_poses(base, np.random.default_rng(seed), 20)
    z = c + scale * rot * (x + 1j * y)
    a = base.omega(x, y, heading)
    b = moved.omega(z.real, z.imag, heading + angle)
    np.testing.assert_allclose(b.error_abs, a.error_abs, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(b.omega_radps, a.omega_radps, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize("root", ["small", "large"])
def test_clockwise_is_the_mirror_image_of_counter_clockwise(root):
    ccw, cw = paper_law(root, "ccw"), paper_law(root, "cw")
    x, y, heading = random_poses(ccw, np.random.default_rng(3), 200)
    a = ccw.omega(x, y, heading)
    b = cw.omega(x, -y, -heading)
    np.testing.assert_allclose(b.omega_radps, -a.omega_radps, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(b.error_abs, a.error_abs, rtol=1e-9)


def test_law_is_finite_everywhere_and_clamps_outside_the_barrier():
    law = paper_law("large")
    grid = np.linspace(-3, 3, 121)
    x, y = np.meshgrid(grid, grid)
    x, y = x.ravel(), y.ravel()
    for heading in np.linspace(-np.pi, np.pi, 7):
        out = law.omega(x, y, np.full_like(x, heading))
        assert np.all(np.isfinite(out.omega_radps))
        np.testing.assert_array_equal(
            out.clamped, out.error_abs**2 > law.delta_T**2 * (1 - law.barrier_floor)
        )
    pole = -1.0 / law.geometry.alpha
    assert math.isfinite(float(law.omega(pole, 0.0, 0.3).omega_radps))
    assert math.isfinite(float(law.omega(np.array([pole]), np.array([0.0]), np.array([0.3])).omega_radps[0]))


def test_steady_state_turn_rate_is_v_over_r():
    """On the orbit, tangent and moving ccw, E = 0 and omega = v / r_d (Section 7)."""
    for root in ("small", "large"):
        law = MobiusLaw(GeofenceGeometry(Circle((1, 2), 2.0), Circle((1.5, 2.2), 3.5), root), 0.5, 0.02)
        phase = np.linspace(0, 2 * np.pi, 13)
        z = complex(1, 2) + 2.0 * np.exp(1j * phase)
        out = law.omega(z.real, z.imag, phase + np.pi / 2)
        np.testing.assert_allclose(out.error_abs, 0.0, atol=1e-12)
        np.testing.assert_allclose(out.omega_radps, 0.25, rtol=1e-12)


def test_barrier_is_zero_on_orbit_and_infinite_at_delta():
    law = paper_law("small")
    assert law.barrier(0.0) == 0.0
    assert math.isinf(law.barrier(law.delta_T))
    assert law.barrier(0.5 * law.delta_T) == pytest.approx(0.5 * math.log(1 / 0.75))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"speed_mps": 0.0}, "speed_mps"), ({"kappa": -1.0}, "kappa"),
     ({"direction": "up"}, "direction"), ({"barrier_floor": 0.0}, "barrier_floor"),
     ({"barrier_floor": 0.6}, "barrier_floor")],
)  # fmt: skip
def test_bad_law_parameters_name_the_quantity_not_a_yaml_path(kwargs, field):
    params = {"geometry": GeofenceGeometry(ORBIT, FENCE), "speed_mps": 1.0, "kappa": 0.02} | kwargs
    with pytest.raises(ModelError, match=f"^{field} = ") as caught:
        MobiusLaw(**params)
    assert not isinstance(caught.value, ConfigError)
    assert config_error(caught.value).field == MODEL_FIELDS[field]


def test_case_ii_is_mapped_but_rejected_by_the_controller():
    geometry = GeofenceGeometry(ORBIT, Circle((0.4, 0.0), 0.4))
    with pytest.raises(GeometryError, match="inside the orbit"):
        MobiusLaw(geometry, 1.0, 0.02)
