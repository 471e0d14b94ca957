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
from geofence_mujoco.errors import ConfigError, InfeasibleStartError
from geofence_mujoco.loop.assembly import (
    check_start,
    make_law,
    nominal_path,
    region_margin,
    robust_parts,
    robust_setup,
)
from geofence_mujoco.loop.local_margin import pole_distance_over_disc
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
    error0 = abs(complex(law.transformed_state(*_start(band)).error))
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


def _start(scenario):
    s = scenario.robot.start
    return s.x, s.y, math.radians(s.heading_deg)


def test_check_prints_the_local_region():
    band = _band_start(
        load_scenario(EXPERIMENT, [*NOISE, *LOCAL]), 1.2944689652358932, 0.6685520818254731, 0.5
    )
    text = format_report(a_priori(band))
    assert "local margin" in text and "not a bound" in text and "the global margin" in text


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
    noise=st.booleans(),
    root=st.sampled_from(["small", "large"]),
    direction=st.sampled_from(["ccw", "cw"]),
    position=st.tuples(st.floats(0.0, 1.0), st.floats(-math.pi, math.pi)),
    share=st.floats(0.02, 0.98),
    seed=st.integers(0, 2**16),
)
def test_a_start_only_the_local_margin_accepts_keeps_the_true_error_below_delta_T(
    rate_hz, latency, noise, root, direction, position, share, seed
):
    """On the ideal unicycle with its hold, latency and noise: a start in the band the global
    margin refuses, if the local margin accepts it, keeps the true |E| below delta_T (about one
    band start in five gets a local margin on this plant; the others stay refused)."""
    data = scenario_dict(
        duration=10.0,
        geometry={"orbit": {"direction": direction}},
        controller={"root": root, "rate_hz": rate_hz, "robust": {"enabled": True, "local_margin": True}},
        sensors=mocap_sensors(noise, latency, seed),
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
        error0 = abs(complex(law.transformed_state(*_start(run.scenario)).error))
        assert (run.infeasible is None) == (error0 < setup.delta_robust), run.index
        local += setup.local is not None
    assert local > 0
