"""Feasible heading window (closed form vs brute force) and the thm6 bounds."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from geofence_mujoco.core.bounds import thm6_bounds
from geofence_mujoco.core.control import MobiusLaw
from geofence_mujoco.core.feasibility import heading_window, initial_error, is_feasible, near_pole_reason
from geofence_mujoco.core.geometry import Circle, GeofenceGeometry
from geofence_mujoco.errors import InfeasibleStartError

PAPER = (Circle((0.0, 0.0), 1.0), Circle((0.5, 0.0), math.sqrt(2.5)))


def law_for(root="small", direction="ccw", circles=PAPER, speed=1.0, kappa=0.02) -> MobiusLaw:
    return MobiusLaw(GeofenceGeometry(*circles, root), speed, kappa, direction)


def test_paper_start_window_is_about_17_degrees_and_contains_minus_60():
    window = heading_window(law_for(), -0.9, -0.6653)
    assert math.degrees(window.width_rad) == pytest.approx(17.16, abs=0.01)
    assert window.contains(math.radians(-60.0))
    assert not window.contains(math.radians(-30.0))
    assert is_feasible(law_for(), -0.9, -0.6653, math.radians(-60))


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-1.5, 2.0),
    st.floats(-1.5, 1.5),
    st.sampled_from(["small", "large"]),
    st.sampled_from(["ccw", "cw"]),
)
def test_window_matches_brute_force(x, y, root, direction):
    law = law_for(root, direction)
    if law.geometry.fence.margin(complex(x, y)) <= 0:
        return
    if near_pole_reason(law, x, y) is not None:
        with pytest.raises(InfeasibleStartError, match="pole"):
            heading_window(law, x, y)
        return
    window = heading_window(law, x, y)
    headings = np.linspace(-np.pi, np.pi, 3601)[:-1]
    errors = np.abs(
        law.transformed_state(np.full_like(headings, x), np.full_like(headings, y), headings).error
    )
    inside = errors < law.delta_T
    claimed = np.array([window.contains(h) for h in headings])
    near_edge = np.abs(errors - law.delta_T) < 1e-3 * law.delta_T
    np.testing.assert_array_equal(claimed[~near_edge], inside[~near_edge])
    best = initial_error(law, x, y, window.best_heading_rad)
    assert best <= errors.min() + 1e-12
    assert best == pytest.approx(errors.min(), abs=abs(law.geometry.alpha) * np.pi / 3600)
    assert window.min_error_abs == pytest.approx(best, abs=1e-12)
    assert window.width_rad == pytest.approx(inside.mean() * 2 * np.pi, abs=2 * np.pi / 3600 * 3)


def test_thm6_theta_equals_error_ratio_and_bounds_are_ordered():
    law = law_for()
    b = thm6_bounds(law, -0.9, -0.6653, math.radians(-60))
    e0 = initial_error(law, -0.9, -0.6653, math.radians(-60))
    assert b.theta_ratio == pytest.approx(e0 / law.delta_T)
    assert b.error_abs_max == pytest.approx(e0)
    assert b.rho_abs_min < law.geometry.orbit_image_radius < b.rho_abs_max <= law.geometry.fence_image_radius
    assert b.omega_max_tight_radps <= b.omega_max_radps
    # the position disc lies inside the fence and contains the orbit
    fence = law.geometry.fence
    center = complex(*b.position_center_xy_m)
    assert abs(center - fence.center) + b.position_radius_m <= fence.radius_m + 1e-12
    assert abs(center) + 1.0 <= b.position_radius_m + 1e-12


def test_thm6_refuses_infeasible_start():
    with pytest.raises(ValueError, match="feasible"):
        thm6_bounds(law_for(), -0.9, -0.6653, math.radians(120))


def test_thm6_at_theta_one_is_the_fence_and_theta_zero_the_orbit():
    law = law_for("large")
    g = law.geometry
    # A pose on the orbit, tangent: E = 0, Theta = 0 -> position disc is the orbit itself.
    b = thm6_bounds(law, 0.0, -1.0, 0.0)
    assert b.theta_ratio == pytest.approx(0.0, abs=1e-12)
    assert b.position_radius_m == pytest.approx(1.0)
    assert complex(*b.position_center_xy_m) == pytest.approx(0.0, abs=1e-12)
    assert b.rho_abs_max == pytest.approx(g.orbit_image_radius)
