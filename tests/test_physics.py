"""The MuJoCo backend: containment under physics and saturation, noise, determinism, health."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from conftest import SCENARIOS
from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import apply_overrides, load_scenario, parse_scenario, read_yaml
from geofence_mujoco.core.feasibility import heading_window
from geofence_mujoco.errors import SimulationError
from geofence_mujoco.loop.assembly import make_law
from geofence_mujoco.runs.results import RunSummary
from geofence_mujoco.runs.runner import run_scenario

PHYSICS_SCENARIOS = sorted(
    p for p in SCENARIOS.glob("*.yaml") if yaml.safe_load(p.read_text()).get("backend") == "physics"
)
RESIDUAL_ORBIT_ERROR_M = 0.1
"""Bound on the final orbit error of these short (30-40 s) runs, some of which have not yet
converged (kappa 0.005 on the whole-body fence); the robust layer's sub-centimetre residual
is tested on long runs in test_robust.py."""


def physics_summary(path, *overrides) -> RunSummary:
    return run_scenario(load_scenario(path, overrides), None, progress=False).summary


def test_there_are_physics_scenarios():
    names = {p.stem for p in PHYSICS_SCENARIOS}
    assert {"khepera_experiment", "khepera_saturation_stress", "khepera_noisy", "khepera_whole_body"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("path", PHYSICS_SCENARIOS, ids=lambda p: p.stem)
def test_shipped_physics_scenarios_stay_inside_and_settle(path):
    scenario = load_scenario(path)
    s = run_scenario(scenario, None, progress=False).summary
    assert s.status == "ok" and not s.warnings
    assert s.contained, s
    if scenario.controller.fence_margin >= scenario.robot.dimensions.body_radius_m:
        assert s.body_contained, s
    assert s.final_orbit_error_m < RESIDUAL_ORBIT_ERROR_M, s
    if path.stem == "khepera_saturation_stress":
        assert s.saturated_fraction > 0.05


def _random_physics_cases(n: int, seed: int) -> list[dict]:
    """Feasible random starts on the Khepera experiment's geometry, random noise seeds."""
    rng = np.random.default_rng(seed)
    base = read_yaml(SCENARIOS / "khepera_experiment.yaml")
    cases = []
    while len(cases) < n:
        data = apply_overrides(
            yaml.safe_load(yaml.safe_dump(base)),
            [
                "duration=30",
                f"controller.root={rng.choice(['small', 'large'])}",
                f"geometry.orbit.direction={rng.choice(['ccw', 'cw'])}",
                f"robot.saturation={rng.choice(['clip', 'scale', 'turn_priority'])}",
                "sensors.position_noise_std=0.002",
                "sensors.heading_noise_std_deg=0.5",
                f"sensors.seed={int(rng.integers(0, 2**31))}",
            ],
        )
        fence = data["geometry"]["fence"]
        z = complex(*fence["center"]) + fence["radius"] * math.sqrt(rng.uniform(0, 0.9)) * np.exp(
            1j * rng.uniform(-np.pi, np.pi)
        )
        data["robot"]["start"] = {"x": z.real, "y": z.imag, "heading_deg": 0.0}
        law = make_law(parse_scenario(data))
        window = heading_window(law, z.real, z.imag)
        if window.width_rad < math.radians(2.0):
            continue
        heading = window.best_heading_rad + rng.uniform(-0.3, 0.3) * window.width_rad
        data["robot"]["start"]["heading_deg"] = math.degrees(heading)
        if data["controller"]["root"] == "large":
            data["controller"]["kappa"] = 2 * law.delta_T**2 / 3.0
        cases.append(data)
    return cases


RANDOM_CASES = _random_physics_cases(50, seed=2026)


@pytest.mark.slow
@pytest.mark.parametrize("index", range(len(RANDOM_CASES)))
def test_random_feasible_starts_stay_inside_under_physics_noise_and_saturation(index):
    data = RANDOM_CASES[index]
    s = run_scenario(parse_scenario(data), None, progress=False).summary
    assert s.status == "ok"
    assert s.contained, (data["robot"], s.min_fence_margin_m)
    assert s.final_orbit_error_m < RESIDUAL_ORBIT_ERROR_M, (data["robot"], s.final_orbit_error_m)


@pytest.mark.slow
def test_measured_minus_true_pose_has_the_configured_spread(tmp_path):
    path = SCENARIOS / "khepera_noisy.yaml"
    out = tmp_path / "noisy"
    assert main(["run", str(path), "--out", str(out), "--no-video", "--set", "sensors.latency_steps=0"]) == 0
    log = np.genfromtxt(out / "log.csv", delimiter=",", names=True)
    assert np.std(log["x_meas"] - log["x"]) == pytest.approx(0.002, rel=0.05)
    assert np.std(log["y_meas"] - log["y"]) == pytest.approx(0.002, rel=0.05)
    dh = np.angle(np.exp(1j * (log["heading_meas_rad"] - log["heading_rad"])))
    assert np.std(dh) == pytest.approx(math.radians(0.5), rel=0.05)


@pytest.mark.slow
def test_same_seed_identical_physics_log_other_seed_different(tmp_path):
    path = SCENARIOS / "khepera_noisy.yaml"
    logs = []
    for i, seed in enumerate((5, 5, 6)):
        out = tmp_path / f"r{i}"
        args = [
            "run",
            str(path),
            "--out",
            str(out),
            "--no-video",
            "--set",
            f"sensors.seed={seed}",
            "--set",
            "duration=8",
        ]
        assert main(args) == 0
        logs.append((out / "log.csv").read_bytes())
    assert logs[0] == logs[1]
    assert logs[0] != logs[2]


@pytest.mark.slow
def test_kinematic_and_physics_agree_on_the_noise_free_experiment():
    """Same scenario, robot already rolling at t = 0, only the plant differs.

    Stated tolerance: every physics sample lies within 0.12 m of the kinematic path, the
    last-10-s orbit errors differ by under 4 cm and the steady turn rates by under 3 %.
    """
    from geofence_mujoco.runs.runner import simulate

    cols = {}
    for backend in ("kinematic", "physics"):
        scenario = load_scenario(
            SCENARIOS / "khepera_experiment.yaml", [f"backend={backend}", "physics.start_at_speed=true"]
        )
        cols[backend] = simulate(scenario).cols
    kin, phy = (cols[b]["x"] + 1j * cols[b]["y"] for b in ("kinematic", "physics"))
    path_gap = np.abs(phy[:, None] - kin[None, ::4]).min(axis=1)
    assert path_gap.max() < 0.12, path_gap.max()
    last = slice(-1000, None)
    orbit_gap = np.abs(cols["kinematic"]["orbit_error_m"][last] - cols["physics"]["orbit_error_m"][last])
    assert orbit_gap.max() < 0.04, orbit_gap.max()
    omega = {b: cols[b]["omega_cmd"][last].mean() for b in cols}
    assert omega["physics"] == pytest.approx(omega["kinematic"], rel=0.03)


def test_infeasible_heading_is_prealigned_when_asked():
    s = physics_summary(SCENARIOS / "khepera_whole_body.yaml", "duration=10")
    assert s.prealigned and 0.0 < s.prealign_time_s < 2.0
    assert s.delta_T < s.E0
    assert s.max_E_over_delta_T < 1.0
    assert s.body_contained


def test_infeasible_heading_without_prealign_is_refused(capsys, tmp_path):
    code = main(
        ["run", str(SCENARIOS / "khepera_whole_body.yaml"), "--out", str(tmp_path / "x"), "--no-video",
         "--set", "robot.prealign=false"]
    )  # fmt: skip
    assert code == 1
    err = capsys.readouterr().err
    assert "feasible headings at this position" in err and "robot.prealign" in err
    assert not (tmp_path / "x").exists()


def test_mujoco_warning_ends_the_run_with_exit_3_and_is_recorded(tmp_path, monkeypatch, capsys):
    from geofence_mujoco.physics import backend

    original = backend.PhysicsPlant.advance
    calls = {"n": 0}

    def poisoned(self, duration_s):
        calls["n"] += 1
        if calls["n"] == 200:
            self.data.qvel[0] = float("nan")
        original(self, duration_s)

    monkeypatch.setattr(backend.PhysicsPlant, "advance", poisoned)
    out = tmp_path / "bad"
    code = main(["run", str(SCENARIOS / "khepera_experiment.yaml"), "--out", str(out), "--no-video"])
    assert code == 3
    assert "simulation error" in capsys.readouterr().err
    summary = yaml.safe_load((out / "summary.json").read_text())
    assert summary["status"] == "simulation_error" and summary["warnings"]
    assert summary["duration_s"] == pytest.approx(2.0, abs=0.02)


def test_plant_health_check_raises_on_non_finite_state():
    from geofence_mujoco.physics.backend import PhysicsPlant

    plant = PhysicsPlant(load_scenario(SCENARIOS / "khepera_experiment.yaml"))
    plant.data.qacc_warmstart[:] = 0
    plant.data.qpos[0] = float("inf")
    with pytest.raises(SimulationError):
        plant.advance(0.01)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("strategy", "contained"), [("clip", False), ("scale", True), ("turn_priority", True)]
)
def test_saturation_strategy_decides_containment_when_the_orbit_needs_more_than_the_limit(
    strategy, contained
):
    """At 0.8 m/s the outer wheel needs 0.842 > 0.814 m/s on the 1 m orbit: per-wheel clipping
    loses curvature and the robot drifts out; scaling or keeping omega hold the fence."""
    s = physics_summary(
        SCENARIOS / "khepera_experiment.yaml", "robot.speed=0.8", f"robot.saturation={strategy}"
    )
    assert s.saturated_fraction > 0.9
    assert s.contained is contained, s.min_fence_margin_m


SETTLE_HEADINGS_DEG = (110.0, 110.0048, 30.0, -70.0, 55.5, 200.1)
"""Start headings whose first yaw answer from an unsettled rest falls on either side (found by
probing the experiment's start position; docs/evidence.md, the launch)."""
SETTLE = "physics.settle=0.2"


def test_a_settled_robot_keeps_its_start_pose_and_answers_a_turn_in_its_direction():
    """``physics.settle`` lets the robot sink onto its contacts before t = 0: x, y and the heading
    stay, the clock starts at 0, and the first 10 ms of a turn command from rest turn the body
    the commanded way at every start heading probed. Unsettled, some of the same headings turn
    it the other way first (what the key is for)."""
    from geofence_mujoco.core.wheels import WheelCommand
    from geofence_mujoco.physics.backend import PhysicsPlant

    first = (-0.005, 0.033)  # the robust layer's first command at a band start of the evidence [m/s]
    turn_rad = (first[1] - first[0]) / 0.1054 * 0.01  # the commanded turn over 10 ms

    def first_turn(plant):
        heading0 = plant.pose()[2]
        plant.apply(WheelCommand(*first, False))
        plant.advance(0.01)
        return plant.pose()[2] - heading0

    against = 0
    for heading_deg in SETTLE_HEADINGS_DEG:
        overrides = ["robot.start.x=1.2944689652358932", "robot.start.y=0.6685520818254731"]
        overrides.append(f"robot.start.heading_deg={heading_deg}")
        placed = PhysicsPlant(load_scenario(SCENARIOS / "khepera_experiment.yaml", overrides))
        settled = PhysicsPlant(load_scenario(SCENARIOS / "khepera_experiment.yaml", [*overrides, SETTLE]))
        assert settled.pose() == pytest.approx(placed.pose(), abs=1e-9) and settled.data.time == 0.0
        assert settled.data.qpos[2] < placed.data.qpos[2] - 5e-5, "the robot did not sink onto its contacts"
        assert np.abs(settled.data.qvel).max() < 1e-4
        assert first_turn(settled) > 0.5 * turn_rad, heading_deg
        against += first_turn(placed) < 0.0
    assert against > 0, "no probed heading turns against the command unsettled: the headings lost their point"
