"""Standard form, Möbius roots, images of the circles and the paper's examples."""

from __future__ import annotations

import cmath
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geofence_mujoco.core.geometry import (
    Circle,
    Enclosure,
    GeofenceGeometry,
    MobiusMap,
    StandardFrame,
    classify,
    mobius_roots,
)
from geofence_mujoco.errors import GeometryError, ModelError

UNIT = Circle((0.0, 0.0), 1.0)


def test_example_1_roots_and_images():
    """Example example_1: lambda = 1/2, mu = sqrt(5/2) -> alpha = 1/2 and 2."""
    fence = Circle((0.5, 0.0), math.sqrt(2.5))
    small = GeofenceGeometry(UNIT, fence, "small")
    large = GeofenceGeometry(UNIT, fence, "large")
    assert small.enclosure is Enclosure.FENCE_ENCLOSES_ORBIT
    assert small.alpha == pytest.approx(0.5, abs=1e-12)
    assert large.alpha == pytest.approx(2.0, abs=1e-12)
    assert small.orbit_image_radius == pytest.approx(0.5)
    assert small.fence_image_radius == pytest.approx(math.sqrt(2 / 5))
    assert large.orbit_image_radius == pytest.approx(2.0)
    assert large.fence_image_radius == pytest.approx(math.sqrt(5 / 2))


def test_example_2_roots_and_images_case_ii():
    """Example example_2 (C encircles C'): alpha = -1/2 and -2, images 1/2, 1/4 and 2, 4."""
    fence = Circle((0.4, 0.0), 0.4)
    assert classify(0.4, 0.4) is Enclosure.ORBIT_ENCLOSES_FENCE
    small = GeofenceGeometry(UNIT, fence, "small")
    large = GeofenceGeometry(UNIT, fence, "large")
    assert small.alpha == pytest.approx(-0.5)
    assert large.alpha == pytest.approx(-2.0)
    assert (small.orbit_image_radius, small.fence_image_radius) == pytest.approx((0.5, 0.25))
    assert (large.orbit_image_radius, large.fence_image_radius) == pytest.approx((2.0, 4.0))
    for geo in (small, large):
        for circle, radius in ((UNIT, geo.orbit_image_radius), (fence, geo.fence_image_radius)):
            assert np.abs(geo.to_transformed(circle.points(64))) == pytest.approx(radius)


def test_roots_product_is_one_and_satisfy_quadratic():
    lam, mu = 0.3, 2.1
    roots = mobius_roots(lam, mu)
    assert roots.alpha_s * roots.alpha_l == pytest.approx(1.0)
    for a in roots:
        assert lam * a * a + (lam * lam - mu * mu + 1) * a + lam == pytest.approx(0.0, abs=1e-12)
    assert abs(roots.alpha_s) < 1.0 < abs(roots.alpha_l)


geometries = st.builds(
    lambda cx, cy, rd, angle, lam, gap: (
        Circle((cx, cy), rd),
        Circle((cx + lam * rd * math.cos(angle), cy + lam * rd * math.sin(angle)), rd * (1 + lam + gap)),
    ),
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(0.1, 5),
    st.floats(-math.pi, math.pi),
    st.floats(0.02, 3.0),
    st.floats(0.05, 3.0),
)


@settings(max_examples=60, deadline=None)
@given(geometries, st.sampled_from(["small", "large"]))
def test_circles_map_to_concentric_circles(circles, root):
    orbit, fence = circles
    geo = GeofenceGeometry(orbit, fence, root)
    assert np.abs(geo.to_transformed(orbit.points(97))) == pytest.approx(geo.orbit_image_radius, rel=1e-9)
    assert np.abs(geo.to_transformed(fence.points(97))) == pytest.approx(geo.fence_image_radius, rel=1e-9)
    z = orbit.center + 0.3 * orbit.radius_m * np.exp(1j * np.linspace(0, 6, 9))
    assert geo.from_transformed(geo.to_transformed(z)) == pytest.approx(z, abs=1e-9)


@settings(max_examples=40, deadline=None)
@given(geometries, st.integers(0, 2**31))
def test_small_root_preserves_and_large_root_reverses_regions(circles, seed):
    orbit, fence = circles
    rng = np.random.default_rng(seed)
    small = GeofenceGeometry(orbit, fence, "small")
    large = GeofenceGeometry(orbit, fence, "large")
    angle = rng.uniform(0, 2 * np.pi, 50)
    inside_orbit = orbit.center + orbit.radius_m * rng.uniform(0, 0.95, 50) * np.exp(1j * angle)
    outside_fence = fence.center + fence.radius_m * rng.uniform(1.05, 3.0, 50) * np.exp(1j * angle)
    assert np.all(np.abs(small.to_transformed(inside_orbit)) < small.orbit_image_radius)
    assert np.all(np.abs(small.to_transformed(outside_fence)) > small.fence_image_radius)
    assert np.all(np.abs(large.to_transformed(inside_orbit)) > large.orbit_image_radius)
    assert np.all(np.abs(large.to_transformed(outside_fence)) < large.fence_image_radius)


def test_standard_frame_puts_orbit_on_unit_circle_and_fence_on_real_axis():
    orbit, fence = Circle((2.0, -1.0), 0.5), Circle((2.0, -0.7), 1.0)
    frame = StandardFrame.from_circles(orbit, fence)
    assert abs(frame.to_standard(orbit.center)) == pytest.approx(0.0)
    zf = frame.to_standard(fence.center)
    assert zf.imag == pytest.approx(0.0, abs=1e-12)
    assert zf.real == pytest.approx(0.6)
    assert frame.heading_to_standard(math.pi / 2) == pytest.approx(0.0)
    z = 1.3 - 0.2j
    assert frame.from_standard(frame.to_standard(z)) == pytest.approx(z)


def test_mobius_derivative_matches_finite_difference():
    f = MobiusMap(0.37)
    z, h = 0.3 + 0.4j, 1e-6
    numeric = (f.forward(z + h) - f.forward(z - h)) / (2 * h)
    assert f.derivative(z) == pytest.approx(numeric, rel=1e-7)
    assert cmath.isclose(f.inverse(f.forward(z)), z, rel_tol=1e-12)


@pytest.mark.parametrize(
    ("fence", "phrase"),
    [
        (Circle((0.0, 0.0), 2.0), "concentric"),
        (Circle((0.5, 0.0), 1.5), "touches"),
        (Circle((0.5, 0.0), 1.0), "intersects"),
        (Circle((5.0, 0.0), 1.0), "disjoint"),
    ],
)
def test_bad_circle_pairs_are_rejected_with_a_reason(fence, phrase):
    with pytest.raises(GeometryError, match=phrase):
        GeofenceGeometry(UNIT, fence)


@pytest.mark.parametrize("radius", [0.0, -1.0, float("nan"), float("inf")])
def test_non_positive_or_non_finite_radius_is_rejected(radius):
    with pytest.raises(ModelError, match="radius"):
        Circle((0.0, 0.0), radius)


def test_unknown_root_is_rejected():
    with pytest.raises(ModelError, match="root"):
        GeofenceGeometry(UNIT, Circle((0.5, 0.0), 2.0), "medium")
