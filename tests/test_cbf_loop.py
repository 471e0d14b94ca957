"""The CBF-QP comparison law in the loop (``controller.law: cbf``): keys, loop, check, compare."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from tests.conftest import SCENARIOS

from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.cbf import heading_window
from geofence_mujoco.errors import ConfigError, InfeasibleStartError
from geofence_mujoco.loop.assembly import build_loop, cbf_setup, check_start, make_cbf_law, make_law
from geofence_mujoco.loop.cbf_controller import CbfController
from geofence_mujoco.runs.compare import compare_products, expand_against
from geofence_mujoco.runs.results import RunSummary
from geofence_mujoco.runs.runlog import CSV_COLUMNS
from geofence_mujoco.runs.runner import make_plant, simulate

KHEPERA = SCENARIOS / "khepera_experiment.yaml"
NOISE = ["sensors.position_noise_std=0.002", "sensors.heading_noise_std_deg=0.5"]
"""The evidence noise: 2 mm per axis, 0.5 deg."""
STARTS = ((-0.27, -1.15), (1.6, 0.0), (0.5, 1.2), (-0.6, 0.3))
"""Start positions inside the Khepera fence [m]."""
EDGE_SHARE = 0.7
"""Start headings this share of the half window from the barrier's best heading [-]."""
CBF_KEYS = ("cbf_active_fraction", "cbf_conflict_steps", "cbf_min_h_m2")


def cbf_scenario(*overrides: str, backend: str = "kinematic", duration: float = 20.0):
    """The Khepera experiment under the CBF law."""
    return load_scenario(
        KHEPERA,
        [
            "controller.law=cbf",
            f"backend={backend}",
            f"duration={duration}",
            "video.enabled=false",
            *overrides,
        ],
    )


def edge_start(x: float, y: float, direction: str, *overrides: str) -> list[str]:
    """Overrides for a start at (x, y) heading near the edge of the CBF window there."""
    where = [f"geometry.orbit.direction={direction}", f"robot.start.x={x}", f"robot.start.y={y}", *overrides]
    window = heading_window(make_cbf_law(cbf_scenario(*where)), x, y)
    half = 0.5 * min(window.width_rad, 2.0 * math.pi - 1e-6)
    return [*where, f"robot.start.heading_deg={math.degrees(window.best_heading_rad + EDGE_SHARE * half)}"]


@pytest.mark.parametrize(
    ("override", "key"),
    [
        ("controller.cbf.barrier_gain=0", "controller.cbf.barrier_gain"),
        ("controller.cbf.heading_gain=-1", "controller.cbf.heading_gain"),
        ("controller.cbf.path_gain=fast", "controller.cbf.path_gain"),
        ("controller.cbf.turn_radius=2.0", "controller.cbf.turn_radius"),
        ("controller.cbf.bogus=1", "controller.cbf"),
    ],
)
def test_cbf_keys_are_validated_naming_the_key(override, key):
    with pytest.raises(ConfigError) as err:
        cbf_scenario(override)
    assert err.value.field.startswith(key)


def test_unlimited_wheels_need_a_turn_radius():
    with pytest.raises(ConfigError, match="turn_radius"):
        cbf_scenario("robot.wheel_speed_limit=.inf")
    assert (
        cbf_scenario("robot.wheel_speed_limit=.inf", "controller.cbf.turn_radius=0.2").controller.law == "cbf"
    )


def test_defaults_and_the_robust_parts_named():
    scenario = cbf_scenario(*NOISE, backend="physics")
    setup = cbf_setup(scenario).to_dict()
    assert setup["law"] == "cbf" and setup["guaranteed"]
    assert all(setup[p] for p in ("gain_cap", "speed_feedback", "speed_ramp", "latency_compensation"))
    assert setup["sampled_margin"] and 0.0 < setup["h_margin_m2"] < setup["margin"]["room"]
    assert setup["margin"]["hold"] > setup["margin"]["noise"] > 0.0
    off = cbf_setup(cbf_scenario("controller.robust.enabled=false")).to_dict()
    assert not off["enabled"] and off["h_margin_m2"] == 0.0 and off["margin"] is None


def test_fence_margin_shrinks_the_cbf_fence():
    law = make_cbf_law(cbf_scenario("controller.fence_margin=0.01"))
    assert law.fence.radius_m == pytest.approx(math.sqrt(2.5) - 0.01)


@pytest.mark.parametrize("direction", ["ccw", "cw"])
def test_kinematic_run_keeps_the_filter_constraint_at_every_step(direction):
    for x, y in STARTS:
        scenario = cbf_scenario(*edge_start(x, y, direction), duration=10.0)
        loop = build_loop(scenario, make_plant(scenario))
        cols = loop.run().columns
        controller = loop.controller
        assert isinstance(controller, CbfController)
        record = controller.record
        assert len(record) == len(cols["t"])
        a = np.array([s.constraint_a for s in record])
        b = np.array([s.constraint_b for s in record])
        omega = np.array([s.omega_radps for s in record])
        conflict = np.array([s.conflict for s in record])
        assert not conflict.any()
        assert np.all(a * omega >= b - 1e-9 * (1.0 + np.abs(b)))
        h, _ = controller.law.barrier(cols["x"], cols["y"], cols["heading_rad"])
        assert np.min(h) >= 0.0
        assert np.all(controller.law.fence.margin(cols["x"] + 1j * cols["y"]) > 0.0)


def test_physics_run_with_noise_is_contained():
    scenario = cbf_scenario(*edge_start(*STARTS[0], "ccw", *NOISE), backend="physics")
    summary = simulate(scenario).summary
    assert summary.contained and summary.cbf_conflict_steps == 0 and summary.cbf_min_h_m2 > 0.0
    assert summary.robust["law"] == "cbf" and summary.robust["course_compensation"]


@pytest.mark.slow
@pytest.mark.parametrize("direction", ["ccw", "cw"])
@pytest.mark.parametrize("seed", [1, 2])
def test_physics_containment_from_seeded_starts(direction, seed):
    rng = np.random.default_rng(seed)
    x, y = STARTS[int(rng.integers(len(STARTS)))]
    scenario = cbf_scenario(
        *edge_start(x, y, direction, *NOISE, f"sensors.seed={seed}"), backend="physics", duration=30.0
    )
    summary = simulate(scenario).summary
    assert summary.contained  # the barrier keeps the centre in (body: controller.fence_margin)
    assert summary.cbf_conflict_steps == 0 and summary.cbf_min_h_m2 > 0.0
    assert summary.final_orbit_error_m < 0.03


def test_summary_keys_for_the_cbf_law_and_unchanged_for_the_mobius_law():
    cbf = simulate(cbf_scenario(*NOISE, duration=5.0)).summary.to_dict()
    assert all(k in cbf for k in CBF_KEYS)
    assert 0.0 <= cbf["cbf_active_fraction"] <= 1.0
    mobius = simulate(
        load_scenario(KHEPERA, ["backend=kinematic", "duration=5", "video.enabled=false"])
    ).summary
    data = mobius.to_dict()
    assert not any(k in data for k in CBF_KEYS)
    assert "law" not in data["robust"] and "delta_robust" in data["robust"]
    required = [k for k, _ in RunSummary.key_docs() if k not in (*CBF_KEYS, "error", "video", "view")]
    assert list(data) == required
    assert len(CSV_COLUMNS) == 25


def test_same_scenario_and_seed_give_an_identical_log():
    scenario = cbf_scenario(
        *NOISE, "sensors.seed=7", "sensors.latency_steps=2", backend="physics", duration=4.0
    )
    first, second = simulate(scenario).cols, simulate(scenario).cols
    for name in CSV_COLUMNS:
        np.testing.assert_array_equal(first[name], second[name])


def test_infeasible_start_is_refused_with_the_window():
    scenario = cbf_scenario("robot.start.x=2.0", "robot.start.y=0", "robot.start.heading_deg=0")
    with pytest.raises(InfeasibleStartError, match="feasible headings"):
        check_start(scenario, make_law(scenario))
    with pytest.raises(InfeasibleStartError, match="prealign does not apply"):
        prealigned = cbf_scenario(
            "robot.start.x=2.0", "robot.start.y=0", "robot.start.heading_deg=0", "robot.prealign=true"
        )
        check_start(prealigned, make_law(prealigned))


def test_check_prints_the_cbf_figures(capsys):
    code = main(
        ["check", str(KHEPERA), "--set", "controller.law=cbf", *(arg for o in NOISE for arg in ("--set", o))]
    )
    out = capsys.readouterr().out
    assert code == 0
    for line in (
        "cbf start",
        "feasible (>=",
        "cbf window",
        "cbf |omega| bound",
        "fits the wheels",
        "cbf guaranteed     yes",
        "cbf h margin",
    ):
        assert line in out
    main(["check", str(KHEPERA), "--set", "controller.law=cbf", "--json"])
    report = json.loads(capsys.readouterr().out)
    assert (
        report["cbf"]["feasible_start"]
        and report["cbf"]["turn_rate_bound_radps"] <= report["omega_wheel_max_radps"]
    )
    main(["check", str(KHEPERA), "--json"])
    assert "cbf" not in json.loads(capsys.readouterr().out)


def test_against_words_expand_and_key_value_passes():
    assert expand_against(["cbf"]) == ["controller.law=cbf"]
    assert expand_against(["baseline", "robot.speed=0.3"]) == ["controller.law=baseline", "robot.speed=0.3"]


def test_compare_against_cbf_writes_both_runs_and_the_overlay(tmp_path, capsys):
    out = tmp_path / "cmp"
    code = main([
        "compare", str(KHEPERA), "--against", "cbf", "--set", "backend=kinematic", "--set", "duration=4",
        "--no-video", "--no-progress", "--out", str(out),
    ])  # fmt: skip
    assert code == 0
    labels = ["mobius_small", "cbf"]
    for name in compare_products(labels):
        assert (out / name).is_file(), name
    assert (out / "overlay.png").stat().st_size > 1000
    report = json.loads((out / "compare.json").read_text())
    assert "cbf_conflict_steps" in report["variants"]["cbf"]
    assert "cbf_conflict_steps" not in report["variants"]["mobius_small"]
    assert "cbf" in capsys.readouterr().out
