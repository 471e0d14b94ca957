"""Property tests on the ideal unicycle: containment, the barrier, thm6 and convergence."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import scenario_dict
from geofence_mujoco.config.loading import parse_scenario
from geofence_mujoco.core.feasibility import heading_window, initial_error
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.loop.assembly import make_law, robust_setup
from geofence_mujoco.runs.runner import run_scenario, simulate

BARRIER_TIME_CONSTANT_S = 5.0


@st.composite
def feasible_scenarios(draw):
    """A random geometry (any centre, size, rotation, root, direction) and a feasible start."""
    rd = draw(st.floats(0.3, 3.0))
    lam = draw(st.floats(0.05, 0.8))
    gap = draw(st.floats(0.1, 1.0))
    angle = draw(st.floats(-math.pi, math.pi))
    c = complex(draw(st.floats(-3, 3)), draw(st.floats(-3, 3)))
    fc = c + lam * rd * complex(math.cos(angle), math.sin(angle))
    radius = rd * (1 + lam + gap)
    data = scenario_dict(
        duration=60.0,
        geometry={
            "orbit": {
                "center": [c.real, c.imag],
                "radius": rd,
                "direction": draw(st.sampled_from(["ccw", "cw"])),
            },
            "fence": {"center": [fc.real, fc.imag], "radius": radius},
        },
        robot={"speed": 0.5 * rd},
        controller={"root": draw(st.sampled_from(["small", "large"])), "rate_hz": 200},
    )
    start = fc + radius * math.sqrt(draw(st.floats(0.0, 0.95))) * complex(
        math.cos(a := draw(st.floats(-math.pi, math.pi))), math.sin(a)
    )
    data["robot"]["start"] = {"x": start.real, "y": start.imag, "heading_deg": 0.0}
    law = make_law(parse_scenario(data))
    window = heading_window(law, start.real, start.imag)
    assume(window.width_rad > 0.0)
    heading = window.best_heading_rad + draw(st.floats(-0.45, 0.45)) * window.width_rad
    data["robot"]["start"]["heading_deg"] = math.degrees(heading)
    # kappa from the barrier's time constant 2 delta_T^2 / kappa (see README)
    data["controller"]["kappa"] = 2.0 * law.delta_T**2 / BARRIER_TIME_CONSTANT_S
    assume(_leaves_room_for_the_hold(data, law, start, heading))
    return parse_scenario(data)


def _leaves_room_for_the_hold(data: dict, law, start: complex, heading_rad: float) -> bool:
    """Whether |E(0)| lies inside the sampled-data barrier delta' of the robust layer.

    Theorem ``thm6`` is continuous-time. Under the 200 Hz hold a start a hair below delta_T
    can cross it in one hold: hypothesis found |E(0)| = 0.9993 delta_T (large root, kappa 3.35)
    reaching 3.49 delta_T, while the run stayed inside. The robust layer's margin
    delta_T - delta' is the room one hold needs; the property is asserted from starts inside it.
    """
    robust = copy.deepcopy(data)
    robust["controller"]["robust"] = {"enabled": True}
    try:
        setup = robust_setup(parse_scenario(robust))
    except ConfigError:
        return False
    return initial_error(law, start.real, start.imag, heading_rad) < setup.delta_robust


@pytest.mark.slow
@settings(
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(feasible_scenarios())
def test_kinematic_run_stays_inside_keeps_the_barrier_and_converges(scenario):
    s = run_scenario(scenario, None, progress=False).summary
    assert s.contained, s
    assert s.max_E_over_delta_T < 1.0
    assert s.clamped_steps == 0
    thm6 = s.thm6
    assert thm6["applicable"]
    assert thm6["E_bound_held"] and thm6["omega_bound_held"] and thm6["position_bound_held"], thm6
    assert s.final_orbit_error_m < 0.01 * scenario.geometry.orbit.radius, s


def test_paper_run_converges_to_v_over_r_and_lyapunov_decreases():
    scenario = parse_scenario(scenario_dict(duration=40.0, controller={"rate_hz": 1000}))
    outcome = run_scenario(scenario, None, progress=False)
    s = outcome.summary
    assert s.contained and s.converged
    assert s.final_orbit_error_m < 1e-4
    assert s.max_E_over_delta_T == pytest.approx(s.E0 / s.delta_T, rel=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize("root", ["small", "large"])
def test_barrier_never_increases_on_the_ideal_unicycle(root):
    """S(t) is non-increasing (eq. Lyapunov_function_derivative_new) up to sampling error."""
    scenario = parse_scenario(scenario_dict(controller={"root": root, "rate_hz": 2000}, duration=15.0))
    sim = simulate(scenario)
    barrier = sim.law.barrier(sim.cols["E_abs"])
    assert np.max(np.diff(barrier)) < 1e-6
    assert barrier[-1] < 0.1 * barrier[0]


def test_clockwise_scenario_is_the_mirror_image_of_its_counter_clockwise_twin():
    """Reflect y -> -y: the fence (centred on the x axis) maps to itself, ccw becomes cw."""
    tracks = []
    for direction, sign in (("ccw", 1.0), ("cw", -1.0)):
        data = scenario_dict(
            duration=15.0,
            geometry={"orbit": {"direction": direction}},
            robot={"start": {"x": -0.9, "y": sign * -0.6653, "heading_deg": sign * -60.0}},
        )
        tracks.append(simulate(parse_scenario(data)).cols)
    ccw, cw = tracks
    np.testing.assert_allclose(cw["x"], ccw["x"], atol=1e-9)
    np.testing.assert_allclose(cw["y"], -ccw["y"], atol=1e-9)
    np.testing.assert_allclose(cw["omega_cmd"], -ccw["omega_cmd"], atol=1e-9)
    np.testing.assert_allclose(cw["E_abs"], ccw["E_abs"], atol=1e-12)


def test_a_start_a_hair_below_the_barrier_crosses_it_under_the_hold():
    """The sampled-data gap in the paper's guarantee, on the ideal unicycle (hypothesis found it).

    From |E(0)| = 0.9993 delta_T the paper's law at 200 Hz keeps the robot inside but lets |E|
    reach about 3.5 delta_T; the robust layer's sampled-data barrier refuses that start.
    """
    data = scenario_dict(
        duration=60.0,
        geometry={
            "orbit": {"center": [0.0, 0.0], "radius": 1.0, "direction": "ccw"},
            "fence": {"center": [-0.5092190355580453, -0.3800060794137114], "radius": 2.264286959941721},
        },
        robot={"speed": 0.5, "start": {"x": -0.5599596964780711, "y": 0.1794571798040751,
                                       "heading_deg": -100.58808165540232}},
        controller={"root": "large", "rate_hz": 200, "kappa": 3.348026591773878},
    )  # fmt: skip
    scenario = parse_scenario(data)
    law = make_law(scenario)
    start = scenario.robot.start
    ratio = initial_error(law, start.x, start.y, math.radians(start.heading_deg)) / law.delta_T
    assert 0.999 < ratio < 1.0
    s = run_scenario(scenario, None, progress=False).summary
    assert s.contained and s.max_E_over_delta_T > 3.0
    assert not _leaves_room_for_the_hold(
        data, law, complex(start.x, start.y), math.radians(start.heading_deg)
    )
