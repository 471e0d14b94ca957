"""The robust layer: containment and a sub-centimetre residual in the physical loop.

The paper-law tests elsewhere run with ``controller.robust.enabled: false``; these run the
default layer and check what it promises: the fence holds under physics for high gains, long
runs, saturation and noise, for both roots and both directions; starts near the fence are
either refused beforehand or contained; and on the kinematic loop with a hold and an injected
actuator lag the sampled-data margin keeps the true |E| below delta_T.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from conftest import SCENARIOS, mocap_sensors, scenario_dict
from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import load_scenario, parse_scenario
from geofence_mujoco.core.bounds import region_rates
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import ConfigError, InfeasibleStartError
from geofence_mujoco.loop.assembly import check_start, make_law, region_margin, robust_setup
from geofence_mujoco.loop.kinematic import arc
from geofence_mujoco.loop.robust import CourseEstimator, gain_in_force, window_rise_sq
from geofence_mujoco.robots.plant_facts import KHEPERA_MAX_HEADING_GAIN_PER_S
from geofence_mujoco.runs.runner import run_scenario
from test_batch_properties import random_law, random_poses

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


WHEEL_LIMITS_MPS = (0.13, 0.22, 0.814, 5.0, 100.0, math.inf)
"""The issue's wheel limits: the e-puck's and the Burger's, the Khepera's, fast, 'no limit', none."""


# Found by hypothesis on the earlier margin: with course compensation on the ideal unicycle this
# start chattered to |E| = 1.0088 delta_T (assembly.robust_parts: no course compensation without
# sideslip).
@example(limit=0.814, rate_hz=100, latency=0, noise=False, kappa=0.5, root="small",
         direction="ccw", position=(0.0, 0.0), edge=0.75, seed=0)  # fmt: skip
@pytest.mark.slow
@settings(max_examples=int(os.environ.get("GEOFENCE_MARGIN_EXAMPLES", "120")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])  # fmt: skip
@given(
    limit=st.sampled_from(WHEEL_LIMITS_MPS),
    rate_hz=st.sampled_from([20, 50, 100, 1000]),
    latency=st.sampled_from([0, 1, 3]),
    noise=st.booleans(),
    kappa=st.sampled_from([0.02, 0.2, 0.5]),
    root=st.sampled_from(["small", "large"]),
    direction=st.sampled_from(["ccw", "cw"]),
    position=st.tuples(st.floats(0.0, 1.0), st.floats(-math.pi, math.pi)),
    edge=st.floats(-0.98, 0.98),
    seed=st.integers(0, 2**16),
)
def test_the_loops_own_margin_keeps_the_true_error_below_delta_T(
    limit, rate_hz, latency, noise, kappa, root, direction, position, edge, seed
):
    """From any start the robust window accepts, on the ideal unicycle with its hold, latency and
    noise, the true |E| stays below delta_T: the margin is the loop's own (robust_setup)."""
    speed = min(0.5, 0.6 * limit)
    data = scenario_dict(
        duration=min(15.0, 10_000 / rate_hz),
        geometry={"orbit": {"direction": direction}},
        robot={"speed": speed, "wheel_speed_limit": limit},
        controller={"root": root, "rate_hz": rate_hz, "kappa": kappa, "robust": {"enabled": True}},
        sensors=mocap_sensors(noise, latency, seed),
    )
    try:
        scenario = parse_scenario(data)
        setup = robust_setup(scenario)
    except ConfigError:
        assume(False)
    law = make_law(scenario, setup)
    fence = scenario.geometry.fence
    z = complex(*fence.center) + fence.radius * math.sqrt(position[0]) * 0.999 * complex(
        math.cos(position[1]), math.sin(position[1])
    )
    try:
        window = heading_window(law, z.real, z.imag)
    except InfeasibleStartError:
        assume(False)
    assume(window.width_rad > 0.0)
    heading = window.best_heading_rad + 0.5 * window.width_rad * edge
    start = dataclasses.replace(scenario.robot.start, x=z.real, y=z.imag, heading_deg=math.degrees(heading))
    scenario = dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, start=start))
    s = run_scenario(scenario, None, progress=False).summary
    assert s.contained and s.max_E_over_delta_T < 1.0, (s.max_E_over_delta_T, setup.margin)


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
    parts_off = [f"controller.robust.{part}=false" for part in off]
    base = load_scenario(EXPERIMENT, parts_off)
    window = heading_window(make_law(base), base.robot.start.x, base.robot.start.y)
    ((low, _),) = window.intervals_deg()
    overrides = [f"robot.start.heading_deg={low + 0.001}", "duration=3", *parts_off]
    s = run_scenario(load_scenario(EXPERIMENT, overrides), None, progress=False).summary
    assert (s.max_E_over_delta_T >= 1.0) is crosses, s.max_E_over_delta_T


EXAMPLE_1 = {root: SCENARIOS / f"paper_example1_{root}_root.yaml" for root in ("small", "large")}
LAYER_ON = ("controller.robust.enabled=true",)


def test_the_margin_is_continuous_in_the_wheel_limit():
    """'No saturation' written as 100 m/s or as .inf gives the same margin: the law's own turn-rate
    bound (with the gain cap in force) is below both wheel ranges, so no branch switches."""
    at_100 = robust_setup(load_scenario(EXAMPLE_1["small"], [*LAYER_ON, "robot.wheel_speed_limit=100"]))
    at_inf = robust_setup(load_scenario(EXAMPLE_1["small"], [*LAYER_ON, "robot.wheel_speed_limit=.inf"]))
    assert at_100.margin._replace(wheel_turn_rate_max_radps=math.inf) == at_inf.margin
    assert math.isfinite(at_inf.margin.total) and at_inf.margin.total < 0.05 * at_inf.delta_T
    # and the margin does follow a limit that binds: 0.814 m/s wheels turn the robot slower
    tight = robust_setup(load_scenario(EXAMPLE_1["small"], [*LAYER_ON, "robot.wheel_speed_limit=1.2"]))
    assert tight.margin.turn_rate_max_radps < at_inf.margin.turn_rate_max_radps


def test_the_margin_follows_the_gain_in_force():
    """The hold term grows with the barrier gain the law may use: a cap of 1 1/s, the automatic
    cap, and no cap give three different margins, in that order."""
    base = load_scenario(EXPERIMENT, ["backend=kinematic"])
    capped = robust_setup(dataclasses.replace(base, controller=_robust(base, max_gain=1.0)))
    auto = robust_setup(base)
    uncapped = robust_setup(dataclasses.replace(base, controller=_robust(base, gain_cap=False)))
    assert capped.margin.gain_per_s == 1.0 and uncapped.margin.gain_per_s > auto.margin.gain_per_s
    assert capped.margin.hold < auto.margin.hold < uncapped.margin.hold
    assert capped.margin.condition_holds and not uncapped.margin.condition_holds


def _robust(scenario, **changes):
    ctrl = scenario.controller
    return dataclasses.replace(ctrl, robust=dataclasses.replace(ctrl.robust, **changes))


@pytest.mark.slow
@pytest.mark.parametrize("root", ["small", "large"])
def test_the_papers_example_1_runs_with_the_layer_on_unlimited_wheels(root):
    """Example 1 as a user writes it (1 kHz, no noise, no wheel limit, the paper's start and
    kappa) is accepted with the robust layer on, and stays inside with |E| < delta_T."""
    scenario = load_scenario(EXAMPLE_1[root], [*LAYER_ON, "robot.wheel_speed_limit=.inf", "duration=20"])
    s = run_scenario(scenario, None, progress=False).summary
    assert s.contained and s.max_E_over_delta_T < 1.0
    assert s.robust["sampled_margin"] and s.robust["delta_robust"] < s.robust["delta_T"]


@pytest.mark.parametrize(
    ("overrides", "key"),
    [
        (("controller.rate_hz=4", "controller.robust.max_gain=0.5"), "controller.rate_hz"),
        (("sensors.position_noise_std=0.03",), "sensors.position_noise_std"),
        (("sensors.heading_noise_std_deg=12",), "sensors.heading_noise_std_deg"),
        (
            ("controller.robust.latency_compensation=false", "sensors.latency_steps=40"),
            "controller.robust.latency_compensation",
        ),
    ],
    ids=["hold", "position-noise", "heading-noise", "latency"],
)
def test_a_refusal_names_the_dominant_term_and_its_key(overrides, key):
    with pytest.raises(ConfigError) as err:
        robust_setup(load_scenario(EXPERIMENT, ["backend=kinematic", *overrides]))
    message = str(err.value)
    assert message.startswith(key), message
    others = {"controller.rate_hz", "sensors.position_noise_std", "sensors.heading_noise_std_deg"} - {key}
    assert not any(message.startswith(k) for k in others)
    assert "sampled_margin: false" in message and "%" in message


WINDOW_SUBSTEPS = 40
"""Points per hold window at which the one-window test reads |E| [-]."""


def _window_rise(law, pose, previous_omega, age_s, hold_s):
    """max over one hold window of |E(t)|^2 - |E(start)|^2 on the exact unicycle, for the
    command the law computes at ``pose`` and holds from ``age_s`` after it (before that the
    robot turns at ``previous_omega``); None where the path leaves |E| <= delta_T."""
    command = float(law.omega(*pose).omega_radps)
    x, y, heading = arc(*pose, law.speed_mps, previous_omega, age_s)
    errors = []
    for k in range(WINDOW_SUBSTEPS + 1):
        x_k, y_k, h_k = arc(x, y, heading, law.speed_mps, command, hold_s * k / WINDOW_SUBSTEPS)
        errors.append(abs(complex(law.transformed_state(x_k, y_k, h_k).error)))
    if max(errors) > law.delta_T:
        return None
    return max(e * e for e in errors) - errors[0] ** 2


@pytest.mark.parametrize("root", ["small", "large"])
@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_the_hold_term_bounds_the_rise_of_E_over_one_window_on_general_geometry(root, direction):
    """The worst case behind the margin's hold term (``robust.window_rise_sq``), checked on the
    exact unicycle: from poses anywhere in |E| <= delta_T of laws in general position (any
    centre, scale, gain cap, barrier and floor), with a command up to three holds old and any
    earlier turn rate in the law's range, |E|^2 never rises more than the bound in the window."""
    rng = np.random.default_rng(1917 + 10 * (root == "large") + (direction == "cw"))
    checked = tight = 0
    for _ in range(60):
        law = random_law(rng, root, direction)
        law = dataclasses.replace(law, max_gain=min(law.max_gain, 10.0 ** rng.uniform(-1, 2)))
        orbit_gain = law.kappa / law.barrier_delta**2
        gain = gain_in_force(law.max_gain, orbit_gain, law.barrier_floor)
        rates = region_rates(law, law.delta_T, gain, math.inf)
        period = law.geometry.orbit.radius_m / law.speed_mps
        for _ in range(15):
            x, y, _ = random_poses(rng, law)
            window = heading_window(law, x, y, 0.98 * law.delta_T)
            if window.width_rad <= 0.0:
                continue
            pose = (x, y, window.best_heading_rad + 0.5 * window.width_rad * rng.uniform(-1.0, 1.0))
            hold_s = period * 10.0 ** rng.uniform(-3.5, -1.5)
            age_s = hold_s * rng.choice([0.0, rng.uniform(0.0, 3.0)])
            previous = rng.uniform(-1.0, 1.0) * rates.law_turn_rate_max_radps
            rise = _window_rise(law, pose, previous, age_s, hold_s)
            if rise is None:
                continue
            bound = window_rise_sq(law, rates, gain, age_s, hold_s)
            assert rise <= bound * (1.0 + 1e-9) + 1e-15, (rise, bound, law, pose, age_s, hold_s)
            checked += 1
            tight += rise > 0.05 * bound
    assert checked > 500
    assert tight > 0, "the bound is never within 20x of a rise: the test could not catch a loose term"


@pytest.mark.parametrize("name", ["khepera_noisy.yaml", "general_position_cw.yaml"])
def test_the_sublevel_margin_at_delta_T_is_the_loops_and_shrinks_with_the_level(name):
    """``region_margin`` (``scripts/margin_acceptance.py``'s local form) is the loop's own
    margin over the whole barrier region, and over a smaller sublevel set its bounds shrink;
    the room e - Delta(e) it leaves still grows with e (what the report measures per start)."""
    scenario = load_scenario(SCENARIOS / name)
    delta_T = make_law(scenario).delta_T
    whole = robust_setup(scenario).margin
    assert region_margin(scenario, error_abs_max=delta_T) == whole
    levels = np.linspace(0.5, 1.0, 11) * delta_T
    margins = [region_margin(scenario, error_abs_max=e) for e in levels]
    assert all(a.lipschitz < b.lipschitz for a, b in itertools.pairwise(margins))
    assert all(a.law_turn_rate_max_radps < b.law_turn_rate_max_radps for a, b in itertools.pairwise(margins))
    rooms = [e - m.total for e, m in zip(levels, margins, strict=True)]
    assert all(a < b for a, b in itertools.pairwise(rooms))
