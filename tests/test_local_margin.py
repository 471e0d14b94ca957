"""The local sampled-data margin (``loop.local_margin``, ``controller.robust.local_margin``)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from conftest import SCENARIOS, mocap_sensors, scenario_dict
from geofence_mujoco.config.loading import load_scenario, parse_scenario
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import ConfigError, InfeasibleStartError, ModelError
from geofence_mujoco.loop.assembly import (
    check_start,
    make_law,
    nominal_path,
    ramp_accel_mps2,
    region_margin,
    robust_parts,
    robust_setup,
    scenario_plant_facts,
    start_pose,
)
from geofence_mujoco.loop.local_margin import DEFAULT_ALLOWANCE, Allowance, pole_distance_over_disc
from geofence_mujoco.runs.check_report import a_priori, format_report
from geofence_mujoco.runs.runner import run_scenario, simulate
from test_batch_properties import random_law, random_poses

EXPERIMENT = SCENARIOS / "khepera_experiment.yaml"
NOISE = ("sensors.position_noise_std=0.002", "sensors.heading_noise_std_deg=0.5")
LOCAL = ("controller.robust.local_margin=true",)
BAND_XY = (1.2944689652358932, 0.6685520818254731)
"""A position of the evidence sweep where the local margin accepted a start the global one refused [m]."""


def _with_start(scenario, x_m, y_m, heading_rad):
    start = dataclasses.replace(scenario.robot.start, x=x_m, y=y_m, heading_deg=math.degrees(heading_rad))
    return dataclasses.replace(scenario, robot=dataclasses.replace(scenario.robot, start=start))


def _band_start(scenario, x_m, y_m, share):
    """``scenario`` started at (x, y) with |E(0)| = delta_T - share x the global margin (just below)."""
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    level = law.delta_T - share * setup.margin_global.total
    window = heading_window(law, x_m, y_m, level)
    return _with_start(scenario, x_m, y_m, window.best_heading_rad + 0.5 * window.width_rad * (1 - 1e-9))


@pytest.mark.parametrize("root", ["small", "large"])
def test_the_disc_bound_on_rho_minus_one_is_exact_on_general_geometry(root):
    """max |rho - 1| over a world disc (the local region's widening) is bounded and the bound
    is attained, for laws in general position: sampled points of the disc never exceed it, and
    the point of the disc nearest the map's pole reaches it."""
    rng = np.random.default_rng(7 + (root == "large"))
    checked = 0
    for _ in range(40):
        law = random_law(rng, root, "ccw")
        x, y, _ = random_poses(rng, law)
        q = abs(complex(law.transformed_state(x, y, 0.0).rho) - 1.0)
        radius_m = law.geometry.orbit.radius_m * 10.0 ** rng.uniform(-3, -0.5)
        bound = pole_distance_over_disc(law, q, radius_m)
        if not math.isfinite(bound):
            continue
        angles = np.linspace(-math.pi, math.pi, 721)
        r = radius_m * np.sqrt(rng.uniform(0.0, 1.0, angles.size))
        ring = complex(x, y) + np.concatenate([radius_m * np.exp(1j * angles), r * np.exp(1j * angles)])
        rho = law.transformed_state(ring.real, ring.imag, np.zeros(ring.size)).rho
        sampled = np.abs(rho - 1.0)
        assert sampled.max() <= bound * (1 + 1e-9), (sampled.max(), bound)
        assert sampled.max() >= bound * (1 - 1e-3), (sampled.max(), bound)
        checked += 1
    assert checked >= 30


@pytest.mark.parametrize("name", ["khepera_noisy.yaml", "general_position_cw.yaml"])
def test_the_margin_over_the_whole_region_is_the_global_one_and_shrinks_with_it(name):
    """The margin with its bounds over |rho - 1| <= 1 + |alpha| + delta_T is the loop's global
    margin, exactly; over a smaller region the Lipschitz constant, the rates and every part
    with position in it shrink."""
    scenario = load_scenario(SCENARIOS / name)
    law = make_law(scenario)
    whole = 1.0 + abs(law.geometry.alpha) + law.delta_T
    glob = robust_setup(scenario).margin
    assert region_margin(scenario) == glob
    assert region_margin(scenario, pole_distance_max=whole) == glob
    assert region_margin(scenario, pole_distance_max=2.0 * whole) == glob
    margins = [region_margin(scenario, pole_distance_max=q) for q in np.linspace(0.2, 1.0, 9) * whole]
    for a, b in itertools.pairwise(margins):
        assert a.lipschitz < b.lipschitz and a.feedforward_rate_radps2 < b.feedforward_rate_radps2
        assert a.hold < b.hold and a.noise_position <= b.noise_position and a.total < b.total
    assert margins[-1] == glob


def test_the_nominal_path_is_the_loop_itself_on_the_ideal_unicycle():
    """The rollout the local margin reads is the scenario's own loop: on the kinematic backend
    without noise (here with a sensor latency), the run's true path and the nominal path are
    the same to the bit."""
    scenario = load_scenario(EXPERIMENT, ["backend=kinematic", "duration=3", "sensors.latency_steps=2"])
    setup = robust_setup(scenario)
    law = make_law(scenario, setup)
    check_start(scenario, law)
    cols = simulate(scenario).cols
    path = np.array(
        list(itertools.islice(nominal_path(scenario, law, robust_parts(scenario)), len(cols["x"])))
    )
    assert np.array_equal(path[:, 0], cols["x"]) and np.array_equal(path[:, 1], cols["y"])
    assert np.array_equal(path[:, 2], cols["heading_rad"])


def test_the_local_margin_serves_only_the_starts_the_global_margin_refuses():
    """A start the global margin accepts keeps it (and its law); a start in the band between the
    global margin and delta_T gets a smaller local margin that accepts it; a start the paper's
    law refuses gets none; without the key the band start is refused as before."""
    base = load_scenario(EXPERIMENT, [*NOISE, *LOCAL])
    glob = robust_setup(base)
    assert glob.local is None and glob.margin == glob.margin_global
    band = _band_start(base, *BAND_XY, 0.5)
    local = robust_setup(band)
    law = make_law(band, local)
    error0 = abs(complex(law.transformed_state(*start_pose(band)).error))
    assert law.delta_T - glob.margin.total < error0 < local.delta_robust
    assert local.local is not None and local.margin.total < local.margin_global.total == glob.margin.total
    assert local.local.pole_distance_max < local.local.pole_distance_whole
    assert local.to_dict()["margin_region"] == "local"
    check_start(band, law)
    off = dataclasses.replace(
        band,
        controller=dataclasses.replace(
            band.controller, robust=dataclasses.replace(band.controller.robust, local_margin=False)
        ),
    )
    with pytest.raises(InfeasibleStartError):
        check_start(off, make_law(off))
    outside = _band_start(base, *BAND_XY, -0.5)
    assert robust_setup(outside).local is None


def test_check_says_what_the_local_margin_does_for_the_start():
    """``check`` prints the region of a local margin (its exit and region times, not a speed),
    and a note for each case: a local margin, none for a start it was tried on, and the key
    doing nothing without a sampled margin."""
    base = load_scenario(EXPERIMENT, [*NOISE, *LOCAL])
    band = _band_start(base, *BAND_XY, 0.5)
    region = robust_setup(band).local
    text = format_report(a_priori(band))
    times = (
        f"after {region.band_time_s:.3g} s; the region holds the path's first {region.region_time_s:.3g} s"
    )
    assert times in text
    assert "this start's margin is local" in text and "not a bound" in text
    refused = _band_start(base, *BAND_XY, 0.05)
    assert robust_setup(refused).local is None
    assert "the local margin gives this start none" in format_report(a_priori(refused))
    assert a_priori(base).local_margin_warnings == ()
    off = load_scenario(EXPERIMENT, [*LOCAL, "controller.robust.sampled_margin=false"])
    assert "does nothing" in format_report(a_priori(off))
    assert a_priori(load_scenario(EXPERIMENT)).local_margin_warnings == ()


@pytest.mark.parametrize(
    "field", [{"tube_m": -0.01}, {"band_time_factor": 0.9}, {"band_time_extra_s": math.inf}], ids=str
)
def test_an_allowance_refuses_values_that_would_break_the_region(field):
    with pytest.raises(ModelError) as err:
        Allowance(**field)
    assert next(iter(field)) in str(err.value)


@pytest.mark.parametrize("what", ["env", "map"])
def test_one_law_for_many_starts_refuses_the_local_margin(what):
    """The Gymnasium env and the containment map draw many starts from one scenario's law: they
    refuse the per-start local margin with one message naming the key."""
    scenario = load_scenario(EXPERIMENT, [*LOCAL])
    with pytest.raises(ConfigError) as err:
        if what == "env":
            from geofence_mujoco.envs.geofence_env import GeofenceEnv

            GeofenceEnv(scenario)
        else:
            from geofence_mujoco.sweep.containment_map import plan_map

            plan_map(scenario, 5, 2, 1)
    assert str(err.value).startswith("controller.robust.local_margin")


@pytest.mark.slow
@settings(max_examples=int(os.environ.get("GEOFENCE_LOCAL_MARGIN_EXAMPLES", "30")), deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])  # fmt: skip
@given(
    rate_hz=st.sampled_from([20, 50, 100]),
    latency=st.sampled_from([0, 1]),
    root=st.sampled_from(["small", "large"]),
    direction=st.sampled_from(["ccw", "cw"]),
    position=st.tuples(st.floats(0.0, 1.0), st.floats(-math.pi, math.pi)),
    share=st.floats(0.02, 0.98),
    seed=st.integers(0, 2**16),
)
def test_a_start_only_the_local_margin_accepts_keeps_the_true_error_below_delta_T(
    rate_hz, latency, root, direction, position, share, seed
):
    """On the ideal unicycle with its hold, latency and motion-capture noise: a start in the band
    the global margin refuses, if the local margin accepts it, keeps the true |E| below delta_T
    (about one band start in five gets a local margin on this plant; the others stay refused).
    Noise is always on: without it the run is the nominal path the margin was taken on."""
    data = scenario_dict(
        duration=10.0,
        geometry={"orbit": {"direction": direction}},
        controller={"root": root, "rate_hz": rate_hz, "robust": {"enabled": True, "local_margin": True}},
        sensors=mocap_sensors(True, latency, seed),
    )
    try:
        scenario = parse_scenario(data)
        robust_setup(scenario)
    except ConfigError:
        assume(False)
    fence = scenario.geometry.fence
    z = complex(*fence.center) + fence.radius * math.sqrt(position[0]) * 0.999 * complex(
        math.cos(position[1]), math.sin(position[1])
    )
    try:
        scenario = _band_start(scenario, z.real, z.imag, share)
        setup = robust_setup(scenario)
    except (InfeasibleStartError, ConfigError):
        assume(False)
    assume(setup.local is not None)
    s = run_scenario(scenario, None, progress=False).summary
    assert s.contained and s.max_E_over_delta_T < 1.0, (s.max_E_over_delta_T, setup.local)


def test_batch_runs_with_the_local_margin_keep_each_starts_own_law():
    """The batch engine shares a law between runs of one scenario (``batch.law_key``); with the
    local margin the law belongs to the start, so two band starts get their own delta'."""
    from geofence_mujoco.sweep import batch

    base = load_scenario(EXPERIMENT, [*NOISE, *LOCAL])
    first, second = _band_start(base, *BAND_XY, 0.5), _band_start(base, *BAND_XY, 0.7)
    cache: dict = {}
    prepared = [batch.prepare(s, cache) for s in (first, second)]
    deltas = [p.shared.setup.delta_robust for p in prepared]
    assert deltas == [robust_setup(first).delta_robust, robust_setup(second).delta_robust]
    assert deltas[0] != deltas[1] and len(cache) == 2
    rolling = dataclasses.replace(first, physics=dataclasses.replace(first.physics, start_at_speed=True))
    batch.prepare(rolling, cache)
    assert len(cache) == 3, "a start at speed has its own nominal path, so its own law"


@pytest.mark.slow
def test_a_sweep_plans_each_start_with_its_own_margin(tmp_path):
    """The sweep plan judges each drawn start with the margin of that start: a run is planned
    infeasible exactly when its |E(0)| is at or above its own delta'."""
    from geofence_mujoco.sweep.plan import plan_sweep
    from geofence_mujoco.sweep.spec import load_sweep

    text = (SCENARIOS.parent / "sweeps" / "margin_evidence_local.yaml").read_text()
    path = tmp_path / "sweeps" / "local.yaml"
    path.parent.mkdir()
    path.write_text(text.replace("samples: 167", "samples: 90").replace("../scenarios/", f"{SCENARIOS}/"))
    plan = plan_sweep(load_sweep(path))
    local = 0
    for run in plan.runs:
        setup = robust_setup(run.scenario)
        law = make_law(run.scenario, setup)
        error0 = abs(complex(law.transformed_state(*start_pose(run.scenario)).error))
        assert (run.infeasible is None) == (error0 < setup.delta_robust), run.index
        local += setup.local is not None
    assert local > 0


def test_the_region_is_the_nominal_path_up_to_the_read_ahead_of_its_exit():
    """The local region's bookkeeping against an independent reading of the docstring: the exit
    is the first sample k with |E_k| + Delta <= e_g, where Delta is taken over the path up to
    sample ceil(1.5 k + 0.25 s / h) widened by the tube plus each sample's travel; the region's
    times, length, q and margin are those of that prefix."""
    band = _band_start(load_scenario(EXPERIMENT, [*NOISE, *LOCAL]), *BAND_XY, 0.4)
    setup = robust_setup(band)
    law = make_law(band, setup)
    region, a, h = setup.local, DEFAULT_ALLOWANCE, band.control_period_s
    path = list(itertools.islice(nominal_path(band, law, robust_parts(band)), 4000))
    xs, ys, hs, vs = (np.array(c) for c in zip(*path, strict=True))
    state = law.transformed_state(xs, ys, hs)
    errors, qs = np.abs(state.error), np.abs(state.rho - 1.0)
    discs = [pole_distance_over_disc(law, q, a.tube_m + abs(v) * h) for q, v in zip(qs, vs, strict=True)]
    for k in range(len(path)):
        n = math.ceil(a.band_time_factor * k + a.band_time_extra_s / h - 1e-9)
        q_region = max(discs[: n + 1])
        margin = region_margin(band, pole_distance_max=q_region)
        assert errors[: n + 1].max() + margin.total < law.delta_T
        if errors[k] + margin.total <= region.level_error_abs:
            break
    assert k > 0, "the start exits at once: the test would not see the read-ahead"
    assert region.band_time_s == pytest.approx(k * h) and region.region_time_s == pytest.approx(n * h)
    assert region.path_length_m == pytest.approx(float(np.sum(np.abs(vs[:n]))) * h)
    # numpy's complex abs may differ from Python's in the last bit
    assert region.pole_distance_max == pytest.approx(q_region, rel=1e-12)
    assert setup.margin.total == pytest.approx(margin.total, rel=1e-12)
    assert region.peak_error_abs == pytest.approx(errors[: n + 1].max(), rel=1e-12)


@pytest.mark.parametrize("at_speed", [False, True])
def test_the_nominal_path_starts_as_the_physics_robot_does(at_speed):
    """From rest the nominal path's first hold is the speed ramp's first step; with
    ``physics.start_at_speed`` it is already rolling at the robot's speed."""
    scenario = load_scenario(EXPERIMENT, [f"physics.start_at_speed={str(at_speed).lower()}"])
    law = make_law(scenario)
    first = next(nominal_path(scenario, law, robust_parts(scenario)))
    ramp = assembly_ramp(scenario)
    expected = (
        scenario.robot.speed if at_speed else min(scenario.robot.speed, ramp * scenario.control_period_s)
    )
    assert first[3] == pytest.approx(expected)


def assembly_ramp(scenario):
    from geofence_mujoco.loop.assembly import robust_parts

    return ramp_accel_mps2(scenario_plant_facts(scenario), robust_parts(scenario))


def test_the_docs_quote_the_shipped_allowances():
    """docs/containment.md types the local margin's parameters in its derivation; they must be the
    module's (a changed constant fails here until the page says so)."""
    from geofence_mujoco.loop import local_margin as lm

    text = (SCENARIOS.parent / "docs" / "containment.md").read_text(encoding="utf-8")
    section = text[text.index("### The local margin") :]
    for quoted in (
        f"{lm.BAND_TIME_FACTOR:g} k + {lm.BAND_TIME_EXTRA_S:g} s / h",
        f"within {lm.TUBE_M:g} m plus one hold's travel",
        f"the {lm.TUBE_M:g} m tube and the band-time extension",
        f"extension {lm.BAND_TIME_FACTOR:g} x + {lm.BAND_TIME_EXTRA_S:g} s",
        f"for at most {lm.HORIZON_S:g} s",
        f"at most {lm.MAX_FIXED_POINT_ROUNDS} rollouts",
    ):
        assert quoted in section, quoted
