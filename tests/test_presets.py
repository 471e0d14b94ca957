"""Every robot preset as a physics robot: generated from its numbers, loaded, driven, measured.

The model is generated from ``RobotDimensions`` (``physics/robot.py``); these tests check that
each preset's Menagerie-style files are that generator's output, that each robot steps under
random wheel commands without a MuJoCo warning or tipping, that it achieves the commanded
forward speed and turn rate within 1 %, and that a scenario's changed wheel radius changes the
model, so the commanded speed is still what the robot drives.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from conftest import SCENARIOS
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.core.wheels import WheelCommand, wheel_speeds
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.physics.arena import ArenaSpec, arena_names, compile_physics
from geofence_mujoco.physics.backend import PhysicsPlant
from geofence_mujoco.physics.paths import SCENE_FILE, models_dir, robot_xml_path
from geofence_mujoco.physics.robot import layout, robot_xml
from geofence_mujoco.robots.plant_facts import plant_facts
from geofence_mujoco.robots.presets import PRESET_NAMES, PRESETS

CONTROL_PERIOD_S = 0.01


def _spec(preset: str, **changes) -> ArenaSpec:
    spec = ArenaSpec(
        fence_center_xy_m=(0.0, 0.0),
        fence_radius_m=1.5,
        orbit_center_xy_m=(0.0, 0.0),
        orbit_radius_m=1.0,
        start_x_m=0.0,
        start_y_m=0.0,
        start_heading_rad=0.3,
        robot=PRESETS[preset],
        preset=preset,
        timestep_s=0.002,
        offscreen_width_px=1280,
        offscreen_height_px=720,
    )
    return dataclasses.replace(spec, **changes)


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(data.warning) if w.number}


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_model_files_are_the_generators_output(preset):
    path = robot_xml_path(preset)
    assert path.read_text(encoding="utf-8") == robot_xml(preset), (
        f"{path} is stale: run python -m geofence_mujoco.physics.robot"
    )
    assert (models_dir() / preset / "README.md").is_file()


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_preset_scene_loads_with_the_presets_numbers(preset):
    dims = PRESETS[preset]
    model = mujoco.MjModel.from_xml_path(str(models_dir() / preset / SCENE_FILE))
    chassis = model.body(preset)
    assert model.body_subtreemass[chassis.id] == pytest.approx(dims.mass_kg, rel=1e-9)
    left, right = model.body("left_wheel").pos, model.body("right_wheel").pos
    assert left[1] - right[1] == pytest.approx(dims.wheel_separation_m)
    assert model.geom("left_wheel").size[0] == pytest.approx(dims.wheel_radius_m)
    assert model.geom("shell_collision").size[0] == pytest.approx(dims.body_radius_m)
    shell = model.geom("shell_collision")
    assert shell.pos[2] + shell.size[1] == pytest.approx(dims.body_height_m)
    limit = dims.wheel_speed_limit_mps / dims.wheel_radius_m
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-limit, limit]] * 2, rtol=1e-9)


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_steps_under_random_wheel_commands_without_warnings_or_tipping(preset):
    model = compile_physics(_spec(preset)).model.ptr
    data = mujoco.MjData(model)
    root = model.joint(arena_names(preset).root_joint).qposadr[0]
    rng = np.random.default_rng(3)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    worst_tilt_rad, worst_z = 0.0, 0.0
    for _ in range(120):
        data.ctrl[:] = rng.uniform(low, high)
        for _ in range(25):
            mujoco.mj_step(model, data)
            _, x, y, _ = data.qpos[root + 3 : root + 7]
            worst_tilt_rad = max(worst_tilt_rad, math.acos(min(1.0, 1.0 - 2.0 * (x * x + y * y))))
            worst_z = max(worst_z, abs(data.qpos[root + 2]))
    assert not _warnings(data), _warnings(data)
    assert worst_tilt_rad < math.radians(1.0), "the chassis tipped or chattered under wheel torque"
    assert worst_z < 1e-3, "the robot left the floor or sank into it"


def _achieved(plant: PhysicsPlant, speed_mps: float, omega_rad_s: float, separation_m: float) -> tuple:
    """Forward speed [m/s] and turn rate [rad/s] over the last second of a 2 s held command."""
    left, right = wheel_speeds(speed_mps, omega_rad_s, separation_m)
    plant.apply(WheelCommand(left, right, False))
    poses = []
    for _ in range(200):
        plant.advance(CONTROL_PERIOD_S)
        poses.append(plant.pose())
    p = np.array(poses[100:])
    heading = np.unwrap(p[:, 2])
    duration_s = CONTROL_PERIOD_S * (len(p) - 1)
    turn = (heading[-1] - heading[0]) / duration_s
    path_m = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1])).sum()
    return path_m / duration_s, turn


def _plant(*overrides: str) -> PhysicsPlant:
    return PhysicsPlant(
        load_scenario(SCENARIOS / "khepera_experiment.yaml", ["video.enabled=false", *overrides])
    )


@pytest.mark.parametrize("preset", PRESET_NAMES)
@pytest.mark.parametrize(("speed_share", "turn_share"), [(0.6, 0.0), (0.6, 0.3), (0.0, 0.9)])
def test_preset_achieves_commanded_speed_and_turn_rate(preset, speed_share, turn_share):
    """Shares of the wheel-speed limit: straight, a circle with both wheels forward, a spin."""
    dims = PRESETS[preset]
    limit = dims.wheel_speed_limit_mps
    plant = _plant(f"robot.preset={preset}", "robot.wheel_speed_limit=null", f"robot.speed={0.5 * limit}")
    assert plant.names.robot_body == preset
    speed = speed_share * limit
    omega = turn_share * limit / (dims.wheel_separation_m / 2.0)
    achieved_speed, achieved_turn = _achieved(plant, speed, omega, dims.wheel_separation_m)
    assert achieved_speed == pytest.approx(speed, rel=0.01, abs=1e-4 * limit)
    assert achieved_turn == pytest.approx(omega, rel=0.01, abs=1e-3)
    assert not plant.warnings


def test_a_changed_wheel_radius_gives_the_commanded_speed():
    """robot.wheel_radius 0.042 (twice the Khepera's): the model's wheels grow with it, so the
    plant's v / r commands still drive at v (a fixed model would drive at half of it)."""
    plant = _plant("robot.wheel_radius=0.042")
    assert plant.model.geom("left_wheel").size[0] == pytest.approx(0.042)
    speed, turn = _achieved(plant, 0.5, 0.5, PRESETS["khepera4"].wheel_separation_m)
    assert speed == pytest.approx(0.5, rel=0.01)
    assert turn == pytest.approx(0.5, rel=0.01)
    left_mps, right_mps = plant.wheel_speeds()
    assert (left_mps + right_mps) / 2.0 == pytest.approx(0.5, rel=0.005)


def test_scenario_dimensions_reach_the_model():
    plant = _plant("robot.wheel_separation=0.12", "robot.mass=0.7", "robot.body_radius=0.08")
    model, names = plant.model, plant.names
    left, right = model.body("left_wheel").pos, model.body("right_wheel").pos
    assert left[1] - right[1] == pytest.approx(0.12)
    assert model.body_subtreemass[model.body(names.robot_body).id] == pytest.approx(0.7)
    assert model.geom("shell_collision").size[0] == pytest.approx(0.08)


def test_khepera_model_numbers_are_the_documented_ones():
    """The Khepera IV keeps models/khepera4/README.md's numbers (every scale is exactly 1)."""
    lay = layout(PRESETS["khepera4"])
    assert (lay.wheel_scale, lay.body_scale, lay.height_scale) == (1.0, 1.0, 1.0)
    assert (lay.velocity_gain, lay.torque_limit_nm, lay.caster_radius_m, lay.caster_offset_m) == (
        0.05,
        0.0158,
        0.005,
        0.05,
    )
    assert (lay.wheel_mass_kg, lay.chassis_mass_kg, lay.shell_center_z_m) == (0.01, 0.52, 0.0312)
    np.testing.assert_allclose(lay.chassis_inertia, (7.66024e-4, 7.66024e-4, 1.288602e-3), rtol=1e-6)


@pytest.mark.parametrize("preset", PRESET_NAMES)
def test_drive_scaling_keeps_acceleration_and_servo_time_constant(preset):
    """Torque limit / (half mass x radius) and kv / (half mass x radius^2) are the Khepera's."""
    dims, lay = PRESETS[preset], layout(PRESETS[preset])
    khepera = PRESETS["khepera4"]
    half, half_k = dims.mass_kg / 2.0, khepera.mass_kg / 2.0
    accel = lay.torque_limit_nm / (half * dims.wheel_radius_m)
    assert accel == pytest.approx(0.0158 / (half_k * khepera.wheel_radius_m))
    assert lay.velocity_gain / (half * dims.wheel_radius_m**2) == pytest.approx(
        0.05 / (half_k * khepera.wheel_radius_m**2)
    )
    assert plant_facts("physics", dims.wheel_separation_m, preset=preset).accel_max_mps2 < accel


def test_plant_facts_are_per_preset():
    khepera = plant_facts("physics", 0.1054)
    assert khepera == plant_facts("physics", 0.1054, preset="khepera4")
    assert khepera.lag_s == 0.02 and khepera.accel_max_mps2 == 2.74
    assert khepera.turn_accel_max_radps2 == pytest.approx(2.0 * 2.74 / 0.1054)
    epuck = plant_facts("physics", 0.053, preset="epuck")
    assert epuck.lag_s < khepera.lag_s
    assert epuck.turn_accel_max_radps2 == pytest.approx(2.0 * epuck.accel_max_mps2 / 0.053)
    assert math.isinf(plant_facts("kinematic", 0.053, preset="epuck").accel_max_mps2)
    with pytest.raises(ConfigError, match="robot.preset"):
        plant_facts("physics", 0.1, preset="nao")
