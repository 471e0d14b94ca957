"""``geofence-mujoco view``: the stepped loop equals the run loop, keys, push, session, CLI, Xvfb."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import glfw
import numpy as np
import pytest

from conftest import REPO, SCENARIOS
from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import load_scenario
from geofence_mujoco.errors import ConfigError
from geofence_mujoco.loop.assembly import build_loop
from geofence_mujoco.loop.closed_loop import LOG_COLUMNS
from geofence_mujoco.physics.arena import ARENA_NAMES
from geofence_mujoco.runs.runner import make_plant, simulate
from geofence_mujoco.viewer.session import (
    PUSH_DURATION_S,
    PUSH_FORCE_N,
    SPEED_MAX,
    SPEED_MIN,
    Action,
    ViewSession,
    ViewState,
    handle_key,
    overlay_lines,
    push_force,
    steps_due,
)

EXPERIMENT = SCENARIOS / "khepera_experiment.yaml"


# --- the stepper is the loop of run ------------------------------------------------------


@pytest.mark.parametrize(
    ("path", "overrides"),
    [
        (SCENARIOS / "khepera_noisy.yaml", ["duration=2"]),
        (EXPERIMENT, ["duration=2", "robot.start.heading_deg=60", "robot.prealign=true"]),
        (
            SCENARIOS / "paper_example1_small_root.yaml",
            ["duration=3", "sensors.position_noise_std=0.002", "controller.robust.enabled=true"],
        ),
    ],
)
def test_stepping_the_loop_equals_running_it(path, overrides):
    scenario = load_scenario(path, overrides)
    calls_run, calls_step = [], []
    whole = build_loop(scenario, make_plant(scenario), on_step=lambda k, t: calls_run.append((k, t))).run()
    loop = build_loop(scenario, make_plant(scenario), on_step=lambda k, t: calls_step.append((k, t)))
    rows = []
    while not loop.done:
        rows.append(loop.step())
    stepped = loop.result()
    assert calls_step == calls_run
    assert len(rows) == scenario.n_control_steps
    for i, name in enumerate(LOG_COLUMNS):
        assert np.array_equal(whole.columns[name], stepped.columns[name], equal_nan=True), name
        assert np.array_equal(np.array([r[i] for r in rows], float), stepped.columns[name]), name
    assert stepped.prealign_time_s == whole.prealign_time_s
    assert stepped.course_tau_slip_s == whole.course_tau_slip_s


# --- keys ----------------------------------------------------------------------------------


def test_space_pauses_and_resumes():
    state, action = handle_key(ViewState(), glfw.KEY_SPACE)
    assert state.paused and action is Action.NONE
    state, _ = handle_key(state, glfw.KEY_SPACE)
    assert not state.paused


@pytest.mark.parametrize("key", [glfw.KEY_EQUAL, glfw.KEY_KP_ADD])
def test_plus_doubles_the_speed_up_to_the_limit(key):
    state, action = handle_key(ViewState(speed=1.0), key)
    assert state.speed == 2.0 and action is Action.NONE
    for _ in range(20):
        state, _ = handle_key(state, key)
    assert state.speed == SPEED_MAX


@pytest.mark.parametrize("key", [glfw.KEY_MINUS, glfw.KEY_KP_SUBTRACT])
def test_minus_halves_the_speed_down_to_the_limit(key):
    state, _ = handle_key(ViewState(speed=1.0), key)
    assert state.speed == 0.5
    for _ in range(20):
        state, _ = handle_key(state, key)
    assert state.speed == SPEED_MIN


def test_r_restarts_b_switches_law_and_restarts_p_pushes():
    state = ViewState(law="mobius", speed=4.0, paused=True)
    assert handle_key(state, glfw.KEY_R) == (state, Action.RESTART)
    switched, action = handle_key(state, glfw.KEY_B)
    assert (switched.law, switched.speed, switched.paused, action) == ("baseline", 4.0, True, Action.RESTART)
    assert handle_key(switched, glfw.KEY_B)[0].law == "mobius"
    assert handle_key(state, glfw.KEY_P) == (state, Action.PUSH)
    assert handle_key(state, glfw.KEY_Q) == (state, Action.NONE)


@pytest.mark.parametrize(("law", "speed"), [("mobius", 0.0), ("mobius", SPEED_MAX * 2), ("pid", 1.0)])
def test_view_state_refuses_bad_values(law, speed):
    with pytest.raises(ConfigError):
        ViewState(law=law, speed=speed)


def test_push_is_lateral_and_points_away_from_the_orbit_centre():
    # robot at (1, 0) heading +y (ccw on the unit orbit): outward is +x
    fx, fy = push_force(1.0, 0.0, math.pi / 2, (0.0, 0.0))
    assert fx == pytest.approx(PUSH_FORCE_N) and fy == pytest.approx(0.0, abs=1e-9)
    # heading -y (cw): still outward
    fx, fy = push_force(1.0, 0.0, -math.pi / 2, (0.0, 0.0))
    assert fx == pytest.approx(PUSH_FORCE_N)
    heading = 0.3
    fx, fy = push_force(-0.2, 0.7, heading, (0.5, 0.0))
    assert fx * math.cos(heading) + fy * math.sin(heading) == pytest.approx(0.0, abs=1e-9)
    assert math.hypot(fx, fy) == pytest.approx(PUSH_FORCE_N)


def test_steps_due_keeps_the_remainder():
    assert steps_due(0.035, 0.01) == (3, pytest.approx(0.005))
    assert steps_due(0.03, 0.01)[0] == 3
    assert steps_due(0.004, 0.01) == (0, pytest.approx(0.004))


def test_overlay_shows_hud_figures_e_ratio_sat_and_pause():
    row = {
        "t": 1.5, "phase": 1.0, "orbit_error_m": 0.01, "fence_margin_m": 0.2, "omega_cmd": 0.5,
        "v_left_mps": 0.814, "v_right_mps": 0.2, "saturated": 1.0, "E_abs": 0.05, "delta_T": 0.1,
    }  # fmt: skip
    lines = overlay_lines("demo", row, ViewState(speed=0.5, paused=True), "note")
    text = "\n".join(lines)
    assert lines[0] == "demo" and "t = 1.50 s" in text and "|E| / delta_T = 0.500" in text
    assert "SAT" in text and "speed x0.5  PAUSED" in text and lines[-1] == "note"
    row["saturated"] = 0.0
    assert "SAT" not in "\n".join(overlay_lines("demo", row, ViewState()))


# --- the session (no display needed) --------------------------------------------------------


def test_session_log_is_the_log_of_run():
    session = ViewSession(EXPERIMENT, ["duration=3"])
    session.step(150)
    session.step(150)
    viewed = session.finish()
    ran = simulate(load_scenario(EXPERIMENT, ["duration=3"]))
    assert viewed.exit_code == ran.exit_code == 0
    for name, column in ran.cols.items():
        assert np.array_equal(viewed.cols[name], column, equal_nan=True), name
    assert viewed.summary.view["pushes_s"] == []


def test_push_moves_the_robot_then_releases_and_the_robot_recovers():
    quiet = ViewSession(EXPERIMENT, ["duration=26"])
    pushed = ViewSession(EXPERIMENT, ["duration=26"])
    for session in (quiet, pushed):
        session.step(2000)
    pushed.push()
    body = pushed.model.body(ARENA_NAMES.robot_body).id
    pushed.step(5)
    assert np.hypot(*pushed.data.xfrc_applied[body, :2]) == pytest.approx(PUSH_FORCE_N)
    pushed.step(round(PUSH_DURATION_S / pushed.loop.dt_s))
    assert not pushed.data.xfrc_applied[body].any()
    quiet.step(2000)
    pushed.step(2000)
    a, b = quiet.finish(), pushed.finish()
    after = a.cols["t"] >= 20.0
    ratio_a = a.cols["E_abs"][after] / a.cols["delta_T"][after]
    ratio_b = b.cols["E_abs"][after] / b.cols["delta_T"][after]
    assert ratio_b.max() > ratio_a.max() + 0.2
    assert b.summary.contained and b.summary.view["pushes_s"] == [pytest.approx(20.0)]
    assert ratio_b[-1] < 0.5 * ratio_b.max()


def test_restart_and_law_switch_reuse_the_viewers_data():
    session = ViewSession(EXPERIMENT, ["duration=5"])
    data = session.data
    start = session.plant.pose()
    session.step(200)
    assert session.plant.pose() != start and len(session.trail_xy) > 1
    session.restart("baseline")
    assert session.data is data and session.plant.data is data
    assert session.scenario.controller.law == "baseline" and session.loop.step_index == 0
    assert session.plant.pose() == pytest.approx(start) and len(session.trail_xy) == 1
    session.step(100)
    assert session.finish().summary.scenario == "khepera_experiment"
    assert session.title().endswith("(baseline law)")


# --- the command -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--screenshot", "x.png"], "--screenshot needs --duration"),
        (["--screenshot", "x.jpg", "--duration", "1"], "ending in .png"),
        (["--speed", "0"], "--speed"),
        (["--duration", "100", "--screenshot", "x.png"], "--duration"),
        (["--set", "backend=kinematic", "--set", "robot.wheel_speed_limit=.inf"], "backend"),
    ],
)
def test_bad_view_options_exit_2(tmp_path, capsys, extra, message):
    os.chdir(tmp_path)
    assert main(["view", str(EXPERIMENT), *extra]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.png").exists()


def test_no_display_exits_2_and_suggests_run_or_xvfb(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(EXPERIMENT), "--set", "duration=1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "no display" in err and "geofence-mujoco run" in err and "xvfb-run" in err


@pytest.mark.slow
@pytest.mark.skipif(
    shutil.which("xvfb-run") is None, reason="xvfb-run is not installed (apt-get install xvfb)"
)
def test_view_under_xvfb_saves_a_screenshot_with_the_fence(tmp_path):
    import cv2

    png, out = tmp_path / "view.png", tmp_path / "run"
    env = {**os.environ, "MUJOCO_GL": "glfw"}
    env.pop("DISPLAY", None)
    cmd = [sys.executable, "-m", "geofence_mujoco", "view", str(EXPERIMENT)]
    cmd += ["--screenshot", str(png), "--duration", "3", "--out", str(out)]
    done = subprocess.run(
        ["xvfb-run", "-a", *cmd], cwd=REPO, env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert "stayed inside the fence" in done.stdout
    image = cv2.imread(str(png))[:, :, ::-1].astype(int)
    assert image.shape == (720, 1280, 3)
    assert image.std() > 10.0  # not blank
    red, green, blue = image[..., 0], image[..., 1], image[..., 2]
    fence = (red > 150) & (red - np.maximum(green, blue) > 100)  # the fence's red, lit
    assert fence.sum() > 1000
    summary = json.loads((out / "summary.json").read_text())
    assert summary["exit_code"] == 0 and summary["duration_s"] == pytest.approx(3.0)


def test_a_law_switch_to_an_infeasible_start_changes_nothing():
    from geofence_mujoco.errors import InfeasibleStartError

    overrides = ["duration=5", "controller.law=baseline", "robot.start.heading_deg=60"]
    session = ViewSession(EXPERIMENT, overrides)
    session.step(50)
    with pytest.raises(InfeasibleStartError):
        session.restart("mobius")
    assert session.law_name == "baseline" and session.loop.step_index == 50 and session.running


def test_viewer_scene_gets_the_fence_and_orbit_rings_the_model_lacks():
    """The physics model has no ring geoms; the viewer's scene gets both rings as scene geoms."""
    import mujoco

    from geofence_mujoco.physics.arena import FENCE_RGBA, ORBIT_RGBA, RING_SEGMENTS
    from geofence_mujoco.viewer.session import _draw_rings

    scenario = load_scenario(EXPERIMENT)
    plant = make_plant(scenario)
    assert [
        plant.model.geom(i).name for i in range(plant.model.ngeom) if plant.model.geom_bodyid[i] == 0
    ] == [ARENA_NAMES.floor_geom]
    scene = mujoco.MjvScene(plant.model, maxgeom=1000)
    _draw_rings(scene, scenario)
    assert scene.ngeom == 2 * RING_SEGMENTS
    colours = {tuple(round(float(c), 3) for c in scene.geoms[k].rgba) for k in range(scene.ngeom)}
    assert colours == {FENCE_RGBA, ORBIT_RGBA}
    fence = np.array([scene.geoms[k].pos[:2] for k in range(RING_SEGMENTS)])
    radii = np.hypot(*(fence - scenario.geometry.fence.center).T)
    np.testing.assert_allclose(radii, scenario.geometry.fence.radius)
