"""The robust layer: containment and a sub-centimetre residual in the physical loop.

The paper-law tests elsewhere run with ``controller.robust.enabled: false``; these run the
default layer and check what it promises: the fence holds under physics for high gains, long
runs, saturation and noise, for both roots and both directions; starts near the fence are
either refused beforehand or contained; and on the kinematic loop with a hold and an injected
actuator lag the sampled-data margin keeps the true |E| below delta_T.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import load_scenario, parse_scenario
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.core.wheels import WheelCommand, turn_rate_range_radps
from geofence_mujoco.errors import InfeasibleStartError
from geofence_mujoco.loop.assembly import build_loop, check_start, make_law, robust_setup
from geofence_mujoco.loop.kinematic import UnicyclePlant
from geofence_mujoco.loop.robust import CourseEstimator, sampled_margin
from geofence_mujoco.robots.plant_facts import KHEPERA_MAX_HEADING_GAIN_PER_S
from geofence_mujoco.runs.runner import run_scenario

RESIDUAL_M = 0.01
"""The issue's goal for the robust layer's residual orbit error under physics [m]."""

EXPERIMENT = SCENARIOS / "khepera_experiment.yaml"
ON_ORBIT = ("robot.start.x=0.0", "robot.start.y=-1.02")
"""A start the alpha_l barrier accepts under noise (the experiment's start has no robust heading)."""
NOISE = ("sensors.position_noise_std=0.002", "sensors.heading_noise_std_deg=0.5")

PHYSICS_CASES = {
    "alpha_s-ccw-kappa0.5": ("controller.kappa=0.5", "duration=60"),
    "alpha_s-cw-kappa0.5-noisy": (
        "controller.kappa=0.5",
        "geometry.orbit.direction=cw",
        "duration=60",
        *NOISE,
    ),
    "alpha_l-ccw-kappa0.5-v0.7-noisy": (
        "controller.kappa=0.5",
        "controller.root=large",
        *ON_ORBIT,
        "robot.speed=0.7",
        "robot.saturation=scale",
        "duration=60",
        *NOISE,
    ),
    "alpha_l-cw-kappa0.2-noisy": (
        "controller.kappa=0.2",
        "controller.root=large",
        *ON_ORBIT,
        "geometry.orbit.direction=cw",
        "duration=60",
        *NOISE,
    ),
    "alpha_s-ccw-kappa0.2-noisy-300s": ("controller.kappa=0.2", "duration=300", *NOISE),
}


@pytest.mark.slow
@pytest.mark.parametrize("overrides", PHYSICS_CASES.values(), ids=PHYSICS_CASES)
def test_robust_layer_contains_and_settles_under_physics(overrides):
    scenario = load_scenario(EXPERIMENT, [*overrides, "robot.prealign=true", "video.enabled=false"])
    s = run_scenario(scenario, None, progress=False).summary
    assert s.status == "ok" and not s.warnings
    assert s.contained, s.min_fence_margin_m
    assert s.max_E_over_delta_T < 1.0
    assert s.final_orbit_error_m < RESIDUAL_M, s.final_orbit_error_m
    assert s.robust["enabled"] and s.robust["gain_cap"] and s.robust["course_compensation"]


@pytest.mark.slow
def test_robust_layer_holds_the_saturation_stress_scenario():
    scenario = load_scenario(SCENARIOS / "khepera_saturation_stress.yaml", ["video.enabled=false"])
    s = run_scenario(scenario, None, progress=False).summary
    assert s.saturated_fraction > 0.05
    assert s.contained and s.max_E_over_delta_T < 1.0
    assert s.final_orbit_error_m < RESIDUAL_M, s.final_orbit_error_m


@pytest.mark.slow
def test_the_paper_law_is_what_fails_at_high_gain_under_physics():
    """The same run with the layer off: the law as printed limit-cycles far off the orbit."""
    scenario = load_scenario(
        EXPERIMENT, ["controller.kappa=0.5", "duration=60", "controller.robust.enabled=false"]
    )
    s = run_scenario(scenario, None, progress=False).summary
    assert s.final_orbit_error_m > 10 * RESIDUAL_M


def _near_fence_starts(n: int, seed: int) -> list[tuple[float, float, float]]:
    """Paper-feasible starts within 6 cm of the fence, at the edge of the heading window."""
    scenario = load_scenario(EXPERIMENT, ["controller.robust.enabled=false"])
    law = make_law(scenario)
    fence = scenario.geometry.fence
    rng = np.random.default_rng(seed)
    starts = []
    while len(starts) < n:
        depth = rng.uniform(0.005, 0.06)
        z = complex(*fence.center) + (fence.radius - depth) * np.exp(1j * rng.uniform(-np.pi, np.pi))
        window = heading_window(law, z.real, z.imag)
        if window.width_rad <= 0.0:
            continue
        edge = 0.5 * window.width_rad * rng.uniform(0.8, 0.98) * rng.choice([-1.0, 1.0])
        starts.append((z.real, z.imag, window.best_heading_rad + edge))
    return starts


@pytest.mark.slow
@pytest.mark.parametrize("start", _near_fence_starts(8, seed=8), ids=lambda s: f"{s[0]:.2f},{s[1]:.2f}")
def test_near_fence_paper_feasible_starts_are_refused_or_contained(start):
    x, y, heading = start
    scenario = load_scenario(
        EXPERIMENT,
        [f"robot.start.x={x}", f"robot.start.y={y}", f"robot.start.heading_deg={math.degrees(heading)}",
         "duration=30", *NOISE],
    )  # fmt: skip
    try:
        check_start(scenario, make_law(scenario))
    except InfeasibleStartError:
        return
    s = run_scenario(scenario, None, progress=False).summary
    assert s.contained, s.min_fence_margin_m
    assert s.max_E_over_delta_T < 1.0


class LaggedUnicycle(UnicyclePlant):
    """The ideal unicycle whose drive answers each new command ``lag_s`` late."""

    def __init__(self, x_m, y_m, heading_rad, separation_m, lag_s):
        super().__init__(x_m, y_m, heading_rad, separation_m)
        self._lag_s = lag_s
        self._previous = WheelCommand(0.0, 0.0, False)
        self._next = self._previous

    def apply(self, command):
        self._previous, self._next = self._next, command

    def advance(self, duration_s):
        lag = min(self._lag_s, duration_s)
        super().apply(self._previous)
        super().advance(lag)
        super().apply(self._next)
        super().advance(duration_s - lag)


# Found by hypothesis: with course compensation on the ideal unicycle this start chattered to
# |E| = 1.0088 delta_T (assembly.robust_parts: no course compensation without sideslip).
@example(
    root="small",
    direction="ccw",
    lag_ms=1.0,
    noise=False,
    rate_hz=100,
    position=(0.0, 0.0),
    edge=0.75,
    seed=0,
)
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    root=st.sampled_from(["small", "large"]),
    direction=st.sampled_from(["ccw", "cw"]),
    lag_ms=st.floats(0.0, 20.0),
    noise=st.booleans(),
    rate_hz=st.sampled_from([50, 100]),
    position=st.tuples(st.floats(0.0, 1.0), st.floats(-math.pi, math.pi)),
    edge=st.floats(-0.98, 0.98),
    seed=st.integers(0, 2**16),
)
def test_sampled_margin_keeps_the_true_error_below_delta_T_with_hold_and_lag(
    root, direction, lag_ms, noise, rate_hz, position, edge, seed
):
    data = scenario_dict(
        duration=15.0,
        geometry={"orbit": {"direction": direction}},
        robot={"speed": 0.5, "wheel_speed_limit": 0.814},
        controller={"root": root, "rate_hz": rate_hz, "kappa": 0.5, "robust": {"enabled": True}},
        sensors={"position_noise_std": 0.002 * noise, "heading_noise_std_deg": 0.5 * noise, "seed": seed},
    )
    scenario = parse_scenario(data)
    law = make_law(scenario)
    lag_s = 1e-3 * lag_ms
    setup = robust_setup(scenario)
    turn_max = turn_rate_range_radps(0.5, 0.814, scenario.robot.dimensions.wheel_separation_m)
    margin = sampled_margin(
        law,
        position_noise_std_m=scenario.sensors.position_noise_std,
        heading_noise_std_rad=math.radians(scenario.sensors.heading_noise_std_deg),
        hold_s=scenario.control_period_s,
        lag_s=lag_s,
        turn_accel_max_radps2=setup.max_gain_per_s * turn_max,
        latency_s=0.0,
        latency_compensated=True,
        turn_rate_max_radps=turn_max,
    )
    law = dataclasses.replace(law, barrier_radius=law.delta_T - margin.total)
    fence = scenario.geometry.fence
    z = complex(*fence.center) + fence.radius * math.sqrt(position[0]) * 0.999 * complex(
        math.cos(position[1]), math.sin(position[1])
    )
    window = heading_window(law, z.real, z.imag)
    if window.width_rad <= 0.0:
        return
    heading = window.best_heading_rad + 0.5 * window.width_rad * edge
    plant = LaggedUnicycle(z.real, z.imag, heading, scenario.robot.dimensions.wheel_separation_m, lag_s)
    start = dataclasses.replace(scenario.robot.start, x=z.real, y=z.imag, heading_deg=math.degrees(heading))
    scenario = dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, start=start))
    cols = build_loop(scenario, plant, law=law, prealign=False).run().columns
    error = np.abs(law.transformed_state(cols["x"], cols["y"], cols["heading_rad"]).error)
    assert error.max() < law.delta_T, (error.max() / law.delta_T, margin)


def test_course_estimator_recovers_the_slip_of_a_circle():
    period_s, tau_slip_s, speed, omega = 0.01, -0.0095, 0.5, 0.5
    estimator = CourseEstimator(period_s)
    x = y = heading = 0.0
    for _ in range(2000):
        estimator.update(x, y, heading)
        estimator.applied(omega)
        course = heading + tau_slip_s * omega
        x += speed * period_s * math.cos(course + 0.5 * omega * period_s)
        y += speed * period_s * math.sin(course + 0.5 * omega * period_s)
        heading += omega * period_s
    assert estimator.tau_slip_s == pytest.approx(tau_slip_s, rel=0.02)


def test_gain_cap_bounds_the_barrier_gain_everywhere():
    scenario = load_scenario(EXPERIMENT, ["controller.kappa=0.5"])
    paper_scenario = load_scenario(EXPERIMENT, ["controller.kappa=0.5", "controller.robust.enabled=false"])
    capped, paper = make_law(scenario), make_law(paper_scenario)
    assert capped.max_gain == pytest.approx(KHEPERA_MAX_HEADING_GAIN_PER_S) and math.isinf(paper.max_gain)
    rng = np.random.default_rng(3)
    x, y, h = rng.uniform(-1.0, 1.5, 400), rng.uniform(-1.2, 1.2, 400), rng.uniform(-np.pi, np.pi, 400)
    s = capped.transformed_state(x, y, h)
    inner = (s.rho.conjugate() * s.heading_unit).real
    big_omega = (capped.omega(x, y, h).omega_radps - s.chi_dot) * capped.sigma
    assert np.all(np.abs(big_omega - s.rho_speed) <= capped.max_gain * np.abs(inner) * (1 + 1e-9) + 1e-12)
    assert np.abs(paper.omega(x, y, h).omega_radps).max() > np.abs(capped.omega(x, y, h).omega_radps).max()


def _barrier_gain(law, x, y, heading):
    """(|E| / delta', the barrier gain g the law applies) at poses, read back from its turn rate:
    Omega sigma = |rho_dot| + g <rho, e^{i gamma}> (eq. ``control_law_transformed``)."""
    s = law.transformed_state(x, y, heading)
    inner = (s.rho.conjugate() * s.heading_unit).real
    gain = ((law.omega(x, y, heading).omega_radps - s.chi_dot) * law.sigma - s.rho_speed) / inner
    return np.abs(s.error) / law.barrier_delta, gain


def _just_off_the_orbit(scenario):
    """Poses on the orbit, heading 0.01 rad off its tangent (|E| a few % of delta')."""
    orbit = scenario.geometry.orbit
    phase = np.linspace(-np.pi, np.pi, 64, endpoint=False)
    z = complex(*orbit.center) + orbit.radius * np.exp(1j * phase)
    return z.real, z.imag, phase + 0.5 * np.pi + 0.01


def test_auto_kappa_puts_half_the_cap_at_the_orbit_and_the_cap_from_delta_over_root_2():
    scenario = load_scenario(EXPERIMENT, ["controller.kappa=auto", *NOISE])
    assert robust_setup(scenario).kappa_auto
    law = make_law(scenario)
    error, gain = _barrier_gain(law, *_just_off_the_orbit(scenario))
    assert error.max() < 0.05
    np.testing.assert_allclose(gain, 0.5 * law.max_gain, rtol=3e-3)
    rng = np.random.default_rng(5)
    x, y, h = rng.uniform(-1.5, 1.5, 4000), rng.uniform(-1.5, 1.5, 4000), rng.uniform(-np.pi, np.pi, 4000)
    error, gain = _barrier_gain(law, x, y, h)
    capped = np.isclose(gain, law.max_gain, rtol=1e-9)
    assert np.all(capped[(error > 0.72) & (error < 1.0)]) and not np.any(capped[error < 0.69])


def test_a_fixed_kappa_keeps_its_gain_at_the_orbit_when_the_margin_tightens_the_barrier():
    tight = load_scenario(EXPERIMENT, NOISE)
    paper = load_scenario(EXPERIMENT, [*NOISE, "controller.robust.sampled_margin=false"])
    tight_law, paper_law = make_law(tight), make_law(paper)
    assert tight_law.barrier_delta < paper_law.barrier_delta == paper_law.delta_T
    _, tight_gain = _barrier_gain(tight_law, *_just_off_the_orbit(tight))
    _, paper_gain = _barrier_gain(paper_law, *_just_off_the_orbit(paper))
    assert np.all(tight_gain < tight_law.max_gain)
    np.testing.assert_allclose(tight_gain, paper_gain, rtol=2e-3)


@pytest.mark.slow
def test_the_robust_layer_is_named_in_summary_and_check(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["run", str(EXPERIMENT), "--out", str(out), "--no-video", "--set", "duration=3"]) == 0
    robust = json.loads((out / "summary.json").read_text())["robust"]
    for part in ("gain_cap", "course_compensation", "latency_compensation", "sampled_margin"):
        assert robust[part] is True
    assert 0 < robust["delta_robust"] < robust["delta_T"] and robust["margin"]["total"] > 0
    capsys.readouterr()
    assert main(["check", str(EXPERIMENT), "--set", "controller.kappa=0.5"]) == 0
    text = capsys.readouterr().out
    assert "robust layer       on: gain_cap, course_compensation" in text
    assert "WARNING" in text and "the gain cap holds it there" in text
    assert main(["check", str(EXPERIMENT), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["paper_heading_window_width_deg"] > report["heading_window_width_deg"] > 0


def test_start_outside_the_robust_window_is_refused_with_exit_1(tmp_path, capsys):
    assert (
        main(
            ["check", str(EXPERIMENT), "--json", "--set=robot.prealign=true", *[f"--set={o}" for o in NOISE]]
        )
        == 0
    )
    report = json.loads(capsys.readouterr().out)
    ((_, robust_hi),) = report["heading_window_deg"]
    ((_, paper_hi),) = report["paper_heading_window_deg"]
    assert robust_hi < paper_hi
    heading = 0.5 * (robust_hi + paper_hi)
    args = ["run", str(EXPERIMENT), "--no-video", "--out", str(tmp_path / "r"), "--set", "duration=1",
            "--set", f"robot.start.heading_deg={heading}", *[f"--set={o}" for o in NOISE]]  # fmt: skip
    assert main(args) == 1
    err = capsys.readouterr().err
    assert "robust barrier" in err and err.count("\n") == 1
    assert not (tmp_path / "r").exists()
    assert main([*args, "--set", "controller.robust.enabled=false"]) == 0


@pytest.mark.parametrize(
    ("off", "crosses"),
    [((), False), (("speed_feedback",), True), (("speed_ramp",), True)],
    ids=["full layer", "no speed feedback", "no speed ramp"],
)
def test_launch_from_rest_at_the_window_edge_needs_speed_feedback_and_ramp(off, crosses):
    """From rest both wheel servos sit at their torque limit, so the robot cannot turn at first;
    a start at the robust window's edge then crosses delta_T unless both parts are on."""
    base = load_scenario(EXPERIMENT)
    window = heading_window(make_law(base), base.robot.start.x, base.robot.start.y)
    ((low, _),) = window.intervals_deg()
    overrides = [f"robot.start.heading_deg={low + 0.05}", "duration=3"]
    overrides += [f"controller.robust.{part}=false" for part in off]
    s = run_scenario(load_scenario(EXPERIMENT, overrides), None, progress=False).summary
    assert (s.max_E_over_delta_T >= 1.0) is crosses, s.max_E_over_delta_T
