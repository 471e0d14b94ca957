"""Tests of the Khepera IV MJCF model, its scene and the per-scenario arena.

In the spirit of MuJoCo Menagerie and dm_control: every scene loads and steps without a MuJoCo
warning, every element is named, the actuators realise the differential-drive wheel mapping, the
physics model holds no drawn markings (only the wall), and identical runs give identical arrays.
(Every preset: tests/test_presets.py.)
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from geofence_mujoco.physics import arena as arena_mod
from geofence_mujoco.physics.arena import ARENA_NAMES, ArenaSpec, build_arena, compile_physics
from geofence_mujoco.physics.paths import models_dir
from geofence_mujoco.physics.robot import build_robot, layout
from geofence_mujoco.robots.presets import DEFAULT_PRESET, PRESETS

KHEPERA = PRESETS["khepera4"]
WHEEL_RADIUS_M = KHEPERA.wheel_radius_m
WHEEL_SEPARATION_M = KHEPERA.wheel_separation_m
BODY_RADIUS_M = KHEPERA.body_radius_m
MASS_KG = KHEPERA.mass_kg
DEFAULT_WHEEL_SPEED_LIMIT_MPS = KHEPERA.wheel_speed_limit_mps
ROBOT_GEOMS = 13
"""Geoms of the Khepera model: 7 visual, the collision shell, 2 wheels, 2 casters and the floor."""


def wheel_speed_to_ctrl(speed_mps: float) -> float:
    return speed_mps / WHEEL_RADIUS_M


SCENE_XML = models_dir() / "khepera4" / "scene.xml"

PAPER_SPEC = ArenaSpec(
    fence_center_xy_m=(0.5, 0.0),
    fence_radius_m=1.5811,
    orbit_center_xy_m=(0.0, 0.0),
    orbit_radius_m=1.0,
    start_x_m=-0.27,
    start_y_m=-1.15,
    start_heading_rad=math.radians(-30.0),
    robot=PRESETS[DEFAULT_PRESET],
    preset=DEFAULT_PRESET,
    timestep_s=0.002,
    offscreen_width_px=1280,
    offscreen_height_px=720,
)

WHEEL_GEOMS = ("left_wheel", "right_wheel")
CASTER_GEOMS = ("front_caster", "back_caster")


@pytest.fixture(scope="module")
def scene_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(SCENE_XML))


@pytest.fixture(scope="module")
def arena_model() -> mujoco.MjModel:
    return compile_physics(PAPER_SPEC).model.ptr


@pytest.fixture(scope="module")
def wall_model() -> mujoco.MjModel:
    return compile_physics(dataclasses.replace(PAPER_SPEC, wall=True)).model.ptr


@pytest.fixture(scope="module")
def no_orbit_model() -> mujoco.MjModel:
    return compile_physics(dataclasses.replace(PAPER_SPEC, draw_orbit=False)).model.ptr


@pytest.fixture(params=["scene", "arena", "wall"])
def any_model(request, scene_model, arena_model, wall_model) -> mujoco.MjModel:
    return {"scene": scene_model, "arena": arena_model, "wall": wall_model}[request.param]


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    return {
        mujoco.mjtWarning(i).name: int(data.warning[i].number)
        for i in range(len(data.warning))
        if data.warning[i].number
    }


def _yaw(quat_wxyz: np.ndarray) -> float:
    w, x, y, z = quat_wxyz
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _drive(model: mujoco.MjModel, left_mps: float, right_mps: float, duration_s: float) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.actuator("left_wheel").ctrl = wheel_speed_to_ctrl(left_mps)
    data.actuator("right_wheel").ctrl = wheel_speed_to_ctrl(right_mps)
    mujoco.mj_step(model, data, nstep=round(duration_s / model.opt.timestep))
    return data


def _site_velocity(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    """Forward speed [m/s] along the robot's heading and yaw rate [rad/s] of the pose site."""
    velocity = np.zeros(6)
    site_id = model.site("pose").id
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, site_id, velocity, 1)
    return float(velocity[3]), float(velocity[2])


def _run_random(model: mujoco.MjModel, seed: int, duration_s: float = 1.0) -> np.ndarray:
    """Step under piecewise-constant random wheel commands inside the range; return qpos history."""
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    steps_per_command = 25
    history = []
    for _ in range(round(duration_s / model.opt.timestep / steps_per_command)):
        data.ctrl[:] = rng.uniform(low, high)
        mujoco.mj_step(model, data, nstep=steps_per_command)
        history.append(data.qpos.copy())
    assert not _warnings(data), _warnings(data)
    return np.asarray(history)


def test_scene_options(any_model):
    assert any_model.opt.timestep == pytest.approx(0.002)
    assert any_model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert (any_model.vis.global_.offwidth, any_model.vis.global_.offheight) == (1280, 720)
    assert any_model.vis.quality.shadowsize == 0


def test_steps_under_random_commands_without_warnings(any_model):
    qpos = _run_random(any_model, seed=7)
    assert np.all(np.isfinite(qpos))
    root = any_model.joint("root")
    z = qpos[:, root.qposadr[0] + 2]
    assert np.all(np.abs(z) < 1e-3), "the robot left the floor or sank into it"
    _, x, y, _ = qpos[:, root.qposadr[0] + 3 : root.qposadr[0] + 7].T
    tilt_rad = np.arccos(np.clip(1.0 - 2.0 * (x * x + y * y), -1.0, 1.0))
    assert np.all(tilt_rad < math.radians(2.0)), "the chassis tipped under wheel torque"


def test_every_element_is_named(any_model):
    counts = {
        mujoco.mjtObj.mjOBJ_BODY: any_model.nbody,
        mujoco.mjtObj.mjOBJ_JOINT: any_model.njnt,
        mujoco.mjtObj.mjOBJ_GEOM: any_model.ngeom,
        mujoco.mjtObj.mjOBJ_SITE: any_model.nsite,
        mujoco.mjtObj.mjOBJ_ACTUATOR: any_model.nu,
        mujoco.mjtObj.mjOBJ_SENSOR: any_model.nsensor,
        mujoco.mjtObj.mjOBJ_CAMERA: any_model.ncam,
        mujoco.mjtObj.mjOBJ_LIGHT: any_model.nlight,
        mujoco.mjtObj.mjOBJ_MATERIAL: any_model.nmat,
        mujoco.mjtObj.mjOBJ_TEXTURE: any_model.ntex,
    }
    unnamed = [
        (obj.name, i)
        for obj, count in counts.items()
        for i in range(count)
        if not mujoco.mj_id2name(any_model, obj, i)
    ]
    assert not unnamed


def test_expected_elements_exist(any_model):
    for name in ("left_wheel", "right_wheel"):
        assert any_model.actuator(name).trntype == mujoco.mjtTrn.mjTRN_JOINT
    for name in ("left_wheel_joint", "right_wheel_joint"):
        assert any_model.joint(name).type == mujoco.mjtJoint.mjJNT_HINGE
    for name in ("left_wheel_vel", "right_wheel_vel", "pose_pos", "pose_quat"):
        any_model.sensor(name)
    any_model.site("pose")
    any_model.camera("top")
    any_model.camera("track")


def test_arena_names_resolve(arena_model):
    kinds = {
        "root_joint": arena_model.joint,
        "robot_body": arena_model.body,
        "left_actuator": arena_model.actuator,
        "right_actuator": arena_model.actuator,
        "left_wheel_joint": arena_model.joint,
        "right_wheel_joint": arena_model.joint,
        "pose_site": arena_model.site,
        "left_wheel_vel_sensor": arena_model.sensor,
        "right_wheel_vel_sensor": arena_model.sensor,
        "pose_pos_sensor": arena_model.sensor,
        "pose_quat_sensor": arena_model.sensor,
        "top_camera": arena_model.camera,
        "track_camera": arena_model.camera,
        "floor_geom": arena_model.geom,
    }
    for field, accessor in kinds.items():
        accessor(getattr(ARENA_NAMES, field))
    assert arena_model.joint(ARENA_NAMES.root_joint).type == mujoco.mjtJoint.mjJNT_FREE
    assert arena_model.actuator(0).name == ARENA_NAMES.left_actuator
    assert arena_model.actuator(1).name == ARENA_NAMES.right_actuator


def test_physical_parameters(scene_model):
    robot = scene_model.body("khepera4")
    assert scene_model.body_subtreemass[robot.id] == pytest.approx(MASS_KG)
    left = scene_model.body("left_wheel").pos
    right = scene_model.body("right_wheel").pos
    assert left[1] > 0.0 > right[1], "left wheel must be on the +y side"
    assert left[1] - right[1] == pytest.approx(WHEEL_SEPARATION_M)
    assert scene_model.geom("left_wheel").size[0] == pytest.approx(WHEEL_RADIUS_M)
    assert scene_model.geom("shell_collision").size[0] == pytest.approx(BODY_RADIUS_M)
    for name in CASTER_GEOMS:
        caster = scene_model.geom(name)
        assert caster.condim[0] == 1
        assert caster.priority[0] == 1
    for name in WHEEL_GEOMS:
        assert scene_model.geom(name).condim[0] == 3
    limit = wheel_speed_to_ctrl(DEFAULT_WHEEL_SPEED_LIMIT_MPS)
    np.testing.assert_allclose(scene_model.actuator_ctrlrange, [[-limit, limit]] * 2, rtol=1e-6)
    assert np.all(scene_model.actuator_ctrllimited == 1)


def test_only_wheels_and_casters_touch_the_floor(arena_model):
    data = _drive(arena_model, 0.3, 0.6, 1.0)
    floor = arena_model.geom(ARENA_NAMES.floor_geom).id
    allowed = {arena_model.geom(n).id for n in WHEEL_GEOMS + CASTER_GEOMS}
    touching = set()
    for contact in data.contact[: data.ncon]:
        assert floor in (contact.geom1, contact.geom2)
        touching.add(contact.geom2 if contact.geom1 == floor else contact.geom1)
    assert touching == allowed


def test_positive_joint_velocity_drives_forward_on_each_side(scene_model):
    left_only = _drive(scene_model, 0.3, 0.0, 0.5)
    right_only = _drive(scene_model, 0.0, 0.3, 0.5)
    assert left_only.qpos[0] > 0.02 and right_only.qpos[0] > 0.02
    assert _yaw(left_only.qpos[3:7]) < -0.1, "left wheel alone must turn the robot clockwise"
    assert _yaw(right_only.qpos[3:7]) > 0.1, "right wheel alone must turn counter-clockwise"


@pytest.mark.parametrize("fixture", ["scene_model", "arena_model"])
def test_forward_speed_tracks_command(fixture, request):
    model = request.getfixturevalue(fixture)
    data = _drive(model, 0.5, 0.5, 1.5)
    forward_mps, yaw_rate = _site_velocity(model, data)
    assert forward_mps == pytest.approx(0.5, rel=0.02)
    assert abs(yaw_rate) < 1e-3
    wheel_rate = data.sensor("left_wheel_vel").data[0]
    assert wheel_rate * WHEEL_RADIUS_M == pytest.approx(0.5, rel=0.01)


@pytest.mark.parametrize(("speed_mps", "omega_rad_s"), [(0.5, 0.5), (0.3, 2.0), (0.0, 3.0)])
def test_turn_rate_tracks_differential_drive_mapping(scene_model, speed_mps, omega_rad_s):
    right = speed_mps + WHEEL_SEPARATION_M / 2.0 * omega_rad_s
    left = speed_mps - WHEEL_SEPARATION_M / 2.0 * omega_rad_s
    data = _drive(scene_model, left, right, 1.5)
    forward_mps, yaw_rate = _site_velocity(scene_model, data)
    assert yaw_rate == pytest.approx(omega_rad_s, rel=0.03)
    assert forward_mps == pytest.approx(speed_mps, rel=0.02, abs=1e-3)


def test_command_beyond_range_is_clamped(arena_model):
    data = mujoco.MjData(arena_model)
    limit = wheel_speed_to_ctrl(DEFAULT_WHEEL_SPEED_LIMIT_MPS)
    data.ctrl[:] = [5.0 * limit, -5.0 * limit]
    joints = [
        arena_model.joint(ARENA_NAMES.left_wheel_joint),
        arena_model.joint(ARENA_NAMES.right_wheel_joint),
    ]
    peak = 0.0
    for _ in range(750):
        mujoco.mj_step(arena_model, data)
        peak = max(peak, *(abs(data.qvel[j.dofadr[0]]) for j in joints))
    assert peak <= limit * 1.005, "more than the velocity servo's small overshoot"
    for joint in joints:
        assert abs(data.qvel[joint.dofadr[0]]) == pytest.approx(limit, rel=2e-3)


def test_wheel_speed_limit_sets_ctrlrange():
    spec = dataclasses.replace(PAPER_SPEC, robot=dataclasses.replace(KHEPERA, wheel_speed_limit_mps=0.5))
    model = compile_physics(spec).model.ptr
    np.testing.assert_allclose(model.actuator_ctrlrange, [[-0.5 / WHEEL_RADIUS_M, 0.5 / WHEEL_RADIUS_M]] * 2)
    assert layout(dataclasses.replace(KHEPERA, wheel_speed_limit_mps=1.0)).ctrl_limit_rad_s == pytest.approx(
        1.0 / WHEEL_RADIUS_M
    )
    with pytest.raises(ValueError, match="robot"):
        dataclasses.replace(PAPER_SPEC, robot=dataclasses.replace(KHEPERA, wheel_speed_limit_mps=math.inf))


def test_robot_only_model_compiles_with_everything_named():
    model = mujoco.MjModel.from_xml_path(str(models_dir() / "khepera4" / "khepera4.xml"))
    assert (model.nbody, model.njnt, model.nu, model.nsensor) == (4, 3, 2, 4)
    assert model.joint("root").type == mujoco.mjtJoint.mjJNT_FREE
    for obj, count in [
        (mujoco.mjtObj.mjOBJ_GEOM, model.ngeom),
        (mujoco.mjtObj.mjOBJ_MATERIAL, model.nmat),
        (mujoco.mjtObj.mjOBJ_CAMERA, model.ncam),
    ]:
        assert all(mujoco.mj_id2name(model, obj, i) for i in range(count))


def test_arena_robot_is_the_scene_robot_without_an_attachment_frame(arena_model, scene_model):
    """The arena generates the robot straight into the scene: same bodies, joints, names."""
    assert build_robot(KHEPERA).find("joint", "root") is not None
    for model in (arena_model, scene_model):
        assert [model.body(i).name for i in range(model.nbody)] == [
            "world",
            "khepera4",
            "left_wheel",
            "right_wheel",
        ]
        assert model.joint(ARENA_NAMES.root_joint).type == mujoco.mjtJoint.mjJNT_FREE
        assert model.body(ARENA_NAMES.robot_body).jntadr[0] == model.joint(ARENA_NAMES.root_joint).id


def test_physics_model_holds_no_drawn_markings(arena_model, scene_model):
    """Fence and orbit are drawn at render time: the arena has the scene's geoms and no more."""
    assert arena_model.ngeom == scene_model.ngeom == ROBOT_GEOMS
    world_geoms = [
        arena_model.geom(i).name for i in range(arena_model.ngeom) if arena_model.geom_bodyid[i] == 0
    ]
    assert world_geoms == [ARENA_NAMES.floor_geom]


def test_wall_is_a_real_geom_ring(wall_model):
    wall = [i for i in range(wall_model.ngeom) if wall_model.geom(i).name.startswith(ARENA_NAMES.wall_prefix)]
    assert len(wall) == arena_mod.RING_SEGMENTS == wall_model.ngeom - ROBOT_GEOMS
    assert np.all(wall_model.geom_contype[wall] == 1)
    assert np.all(wall_model.geom_conaffinity[wall] == 1)
    assert np.all(wall_model.geom_bodyid[wall] == 0)


def test_draw_orbit_does_not_change_the_trajectory(arena_model, no_orbit_model):
    with_ring = _run_random(arena_model, seed=3)
    without_ring = _run_random(no_orbit_model, seed=3)
    np.testing.assert_array_equal(with_ring, without_ring)


def test_wall_keeps_the_robot_inside(wall_model):
    data = mujoco.MjData(wall_model)
    root = wall_model.joint(ARENA_NAMES.root_joint).qposadr[0]
    data.qpos[root : root + 2] = [PAPER_SPEC.fence_center_xy_m[0], -1.2]
    data.qpos[root + 3 : root + 7] = [math.cos(-math.pi / 4), 0.0, 0.0, math.sin(-math.pi / 4)]
    data.ctrl[:] = wheel_speed_to_ctrl(0.5)
    worst = -math.inf
    for _ in range(1500):
        mujoco.mj_step(wall_model, data)
        offset = data.qpos[root : root + 2] - np.asarray(PAPER_SPEC.fence_center_xy_m)
        worst = max(worst, float(np.hypot(*offset)))
    assert not _warnings(data)
    assert worst + BODY_RADIUS_M < PAPER_SPEC.fence_radius_m + 0.02
    assert worst > PAPER_SPEC.fence_radius_m - BODY_RADIUS_M - 0.03, "the robot never met the wall"


def test_robot_starts_at_requested_pose():
    spec = dataclasses.replace(PAPER_SPEC, start_x_m=0.4, start_y_m=-0.7, start_heading_rad=2.5)
    physics = compile_physics(spec)
    model, data = physics.model.ptr, physics.data.ptr
    for _ in range(2):
        position = data.sensor(ARENA_NAMES.pose_pos_sensor).data
        assert position[:2] == pytest.approx([0.4, -0.7], abs=1e-4)
        assert _yaw(data.sensor(ARENA_NAMES.pose_quat_sensor).data) == pytest.approx(2.5, abs=1e-4)
        mujoco.mj_step(model, data, nstep=250)


def test_top_camera_frames_the_whole_fence(arena_model):
    data = mujoco.MjData(arena_model)
    mujoco.mj_forward(arena_model, data)
    camera = arena_model.camera(ARENA_NAMES.top_camera)
    position = data.cam_xpos[camera.id]
    rotation = data.cam_xmat[camera.id].reshape(3, 3)
    tan_half_y = math.tan(math.radians(camera.fovy[0]) / 2.0)
    tan_half_x = tan_half_y * PAPER_SPEC.aspect
    cx, cy = PAPER_SPEC.fence_center_xy_m
    radius = PAPER_SPEC.fence_radius_m + arena_mod.ring_width_m(PAPER_SPEC) / 2.0
    angles = np.linspace(0.0, 2.0 * math.pi, 72, endpoint=False)
    points = np.stack([cx + radius * np.cos(angles), cy + radius * np.sin(angles), 0 * angles], 1)
    local = (points - position) @ rotation
    depth = -local[:, 2]
    assert np.all(depth > 0.0)
    ndc_x = np.abs(local[:, 0] / depth) / tan_half_x
    ndc_y = np.abs(local[:, 1] / depth) / tan_half_y
    assert np.all(ndc_x < 1.0) and np.all(ndc_y < 1.0)
    assert max(ndc_x.max(), ndc_y.max()) > 0.8, "the fence should fill most of the frame"
    np.testing.assert_allclose(rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-12)


def test_identical_runs_are_identical(arena_model):
    np.testing.assert_array_equal(_run_random(arena_model, seed=11), _run_random(arena_model, seed=11))
    rebuilt = compile_physics(PAPER_SPEC).model.ptr
    np.testing.assert_array_equal(_run_random(arena_model, seed=5), _run_random(rebuilt, seed=5))


def test_build_arena_returns_mjcf_root():
    root = build_arena(PAPER_SPEC)
    assert root.model == "geofence_arena"
    assert root.find("camera", "top") is not None


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("fence_center_xy_m", (0.0,)),
        ("fence_center_xy_m", "ab"),
        ("fence_radius_m", 0.0),
        ("fence_radius_m", float("nan")),
        ("orbit_center_xy_m", (0.0, float("inf"))),
        ("orbit_radius_m", -1.0),
        ("start_x_m", "1.0"),
        ("start_y_m", None),
        ("start_heading_rad", float("inf")),
        ("robot", 0.0),
        ("preset", "nao"),
        ("timestep_s", 0.0),
        ("timestep_s", 0.05),
        ("offscreen_width_px", 640.5),
        ("offscreen_height_px", 0),
        ("wall", 1),
        ("draw_orbit", "yes"),
    ],
)
def test_arena_spec_rejects_bad_values(field, value):
    with pytest.raises(ValueError, match=field):
        dataclasses.replace(PAPER_SPEC, **{field: value})


def test_arena_spec_normalises_values():
    spec = dataclasses.replace(PAPER_SPEC, fence_center_xy_m=[1, 2], fence_radius_m=3)
    assert spec.fence_center_xy_m == (1.0, 2.0)
    assert isinstance(spec.fence_radius_m, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.fence_radius_m = 2.0  # type: ignore[misc]
