"""The MP4 of a run: readback, what the pixels show, HUD numbers, parallel = serial, layouts.

Small frames (320x240, 10 fps, a few seconds) keep the file fast on two CPU cores.
"""

from __future__ import annotations

import itertools
import math
import re
import warnings

import av
import mujoco
import numpy as np
import pytest

from conftest import SCENARIOS, scenario_dict
from geofence_mujoco.cli.app import main
from geofence_mujoco.config.loading import apply_overrides, parse_scenario, read_yaml
from geofence_mujoco.physics.arena import compile_physics
from geofence_mujoco.physics.backend import arena_spec
from geofence_mujoco.runs.runlog import CSV_COLUMNS
from geofence_mujoco.runs.runner import run_scenario, simulate
from geofence_mujoco.video import encode, pipeline
from geofence_mujoco.video.frames import frame_rows
from geofence_mujoco.video.hud import fence_warn_threshold_m, hud_lines
from geofence_mujoco.video.trail import simplify_trail

WIDTH, HEIGHT, FPS = 320, 240, 10
SMALL_VIDEO = [f"video.width={WIDTH}", f"video.height={HEIGHT}", f"video.fps={FPS}", "video.path="]
NUMBER = re.compile(r"[-+]?\d+\.(\d+)")


def physics_scenario(*overrides: str, duration: float = 2.4):
    """The Khepera experiment, shortened and with a small video."""
    data = read_yaml(SCENARIOS / "khepera_experiment.yaml")
    return parse_scenario(apply_overrides(data, [f"duration={duration}", *SMALL_VIDEO, *overrides]))


def read_video(path):
    """(codec name, width, height, duration [s], frames as RGB arrays) of an MP4."""
    with av.open(str(path)) as container:
        stream = container.streams.video[0]
        frames = [f.to_ndarray(format="rgb24") for f in container.decode(stream)]
        duration = float(stream.duration * stream.time_base)
        return stream.codec_context.name, stream.width, stream.height, duration, frames


def read_csv(path):
    table = np.genfromtxt(path, delimiter=",", names=True)
    return {name: table[name] for name in CSV_COLUMNS}


@pytest.fixture(scope="module")
def physics_run(tmp_path_factory):
    """A short physics run through the runner, recording the HUD text of every frame drawn."""
    scenario = physics_scenario("video.transformed_inset=false")
    out = tmp_path_factory.mktemp("video") / "run"
    drawn: list[list[str]] = []
    original = pipeline.format_hud

    def recording(title, values):
        lines = original(title, values)
        drawn.append(lines)
        return lines

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(pipeline, "format_hud", recording)
        outcome = run_scenario(scenario, out, video=True, workers=1, progress=False, write_plots=False)
    return scenario, out, outcome.summary, drawn


@pytest.mark.slow
def test_physics_video_reads_back_as_h264(physics_run):
    scenario, out, summary, _ = physics_run
    codec, width, height, duration, frames = read_video(out / "video.mp4")
    n = len(frame_rows(scenario.n_control_steps, scenario.controller.rate_hz, FPS))
    assert (codec, width, height) == ("h264", WIDTH, HEIGHT)
    assert len(frames) == n == summary.video["frames"] == 24
    assert duration == pytest.approx(n / FPS, abs=0.5 / FPS)
    info = summary.video
    assert (info["codec"], info["pix_fmt"], info["width"], info["height"]) == (
        "h264",
        "yuv420p",
        WIDTH,
        HEIGHT,
    )
    assert info["render_s"] > 0 and info["workers"] == 1
    assert (out / "video.mp4").stat().st_size < 2_000_000
    assert not list(out.glob(".*partial*"))
    for frame in (frames[0], frames[-1]):
        assert frame.std() > 10.0 and 40.0 < frame.mean() < 230.0
    assert np.abs(frames[-1].astype(int) - frames[0]).max() > 50


def _project(model, data, camera: str, points_xyz: np.ndarray, width: int, height: int) -> np.ndarray:
    """Pixel (column, row) of world points in a camera, from its pose and fovy."""
    cam = model.camera(camera).id
    centre, rot = data.cam_xpos[cam], data.cam_xmat[cam].reshape(3, 3)
    local = (points_xyz - centre) @ rot
    focal = (height / 2.0) / math.tan(math.radians(model.cam_fovy[cam]) / 2.0)
    u = width / 2.0 + focal * local[:, 0] / -local[:, 2]
    v = height / 2.0 - focal * local[:, 1] / -local[:, 2]
    return np.column_stack([u, v])


def _dominance(frame: np.ndarray, uv: np.ndarray, channel: int, radius: int = 2) -> np.ndarray:
    """Per point, the largest excess of ``channel`` over the other two in a small neighbourhood
    (H.264 halves the chroma resolution, so a 1-2 px line blurs into its surroundings)."""
    out = []
    others = [c for c in range(3) if c != channel]
    for u, v in np.rint(uv).astype(int):
        patch = frame[v - radius : v + radius + 1, u - radius : u + radius + 1].astype(int)
        excess = patch[..., channel] - patch[..., others].max(axis=-1)
        out.append(excess.max())
    return np.asarray(out)


def test_fence_and_orbit_pixels_are_where_the_camera_projects_them(physics_run):
    scenario, out, _, _ = physics_run
    *_, frames = read_video(out / "video.mp4")
    physics = compile_physics(arena_spec(scenario))
    model, data = physics.model.ptr, physics.data.ptr
    mujoco.mj_forward(model, data)
    world_geoms = [model.geom(i).name for i in range(model.ngeom) if model.geom_bodyid[i] == 0]
    assert world_geoms == ["floor"], "fence and orbit must be drawn by the renderer, not be model geoms"
    geo = scenario.geometry
    angles = np.radians(np.arange(0, 360, 30))

    def ring(center, radius):
        xy = np.column_stack([center[0] + radius * np.cos(angles), center[1] + radius * np.sin(angles)])
        uv = _project(model, data, "top", np.column_stack([xy, np.full(len(xy), 0.002)]), WIDTH, HEIGHT)
        clear = ~((uv[:, 0] < 0.45 * WIDTH) & (uv[:, 1] < 0.45 * HEIGHT))
        inside = (uv[:, 0] > 3) & (uv[:, 0] < WIDTH - 3) & (uv[:, 1] > 3) & (uv[:, 1] < HEIGHT - 3)
        return uv[clear & inside]

    fence_uv = ring(geo.fence.center, geo.fence.radius)
    orbit_uv = ring(geo.orbit.center, geo.orbit.radius)
    gap_uv = ring(geo.fence.center, geo.fence.radius - 0.12)
    assert len(fence_uv) >= 6 and len(orbit_uv) >= 6
    frame = frames[0]
    assert (_dominance(frame, fence_uv, 0) > 60).all(), "fence pixels are not red"
    assert (_dominance(frame, orbit_uv, 1) > 40).all(), "orbit pixels are not green"
    assert (_dominance(frame, gap_uv, 0) < 30).mean() > 0.5, "red away from the fence"


def _numbers(line: str) -> list[tuple[float, int]]:
    return [(float(m.group(0)), len(m.group(1))) for m in NUMBER.finditer(line)]


def test_hud_values_are_the_log_csv_rows(physics_run):
    scenario, out, _, drawn = physics_run
    cols = read_csv(out / "log.csv")
    rows = frame_rows(len(cols["t"]), scenario.controller.rate_hz, FPS)
    assert len(drawn) == len(rows)
    fields = [
        None,
        ("t",),
        ("orbit_error_m",),
        ("fence_margin_m",),
        ("omega_cmd",),
        ("v_left_mps", "v_right_mps"),
    ]
    for lines, row in zip(drawn, rows, strict=True):
        assert lines[0].startswith(scenario.name)
        for line, names in zip(lines, fields, strict=True):
            if names is None:
                continue
            values = _numbers(line)
            assert len(values) == len(names), line
            for (value, decimals), name in zip(values, names, strict=True):
                assert value == pytest.approx(cols[name][row], abs=0.5 * 10**-decimals + 1e-9), (name, row)
        assert lines[-1].endswith("SAT") == bool(cols["saturated"][row])
        assert hud_lines(cols, row, scenario) == lines


@pytest.mark.slow
def test_parallel_and_single_process_frames_are_identical(tmp_path):
    scenario = physics_scenario("video.layout=pip")
    sim = simulate(scenario, record_frames=True)
    cols, qpos = sim.cols, sim.qpos_frames
    plan = pipeline.plan_frames(scenario, cols, qpos)
    serial = [f.copy() for f in pipeline.iter_frames(plan, workers=1)]
    parallel = [f.copy() for f in pipeline.iter_frames(plan, workers=2)]
    assert len(serial) == len(parallel) == plan.n_frames == 24
    for a, b in zip(serial, parallel, strict=True):
        assert np.array_equal(a, b)
    info = pipeline.render_video(scenario, cols, qpos, tmp_path / "par.mp4", workers=2, progress=False)
    codec, width, height, _, frames = read_video(tmp_path / "par.mp4")
    assert info["workers"] == 2 and (codec, width, height, len(frames)) == ("h264", WIDTH, HEIGHT, 24)
    assert list(tmp_path.iterdir()) == [tmp_path / "par.mp4"]


def test_background_cache_equals_full_render():
    scenario = physics_scenario(duration=1.2)
    sim = simulate(scenario, record_frames=True)
    cols, qpos = sim.cols, sim.qpos_frames
    cached = pipeline.plan_frames(scenario, cols, qpos, cache_background=True)
    full = pipeline.plan_frames(scenario, cols, qpos, cache_background=False)
    a = pipeline.FrameComposer(cached)
    b = pipeline.FrameComposer(full)
    assert a.renderer.cache_background and not b.renderer.cache_background
    out_a, out_b = (np.empty((HEIGHT, WIDTH, 3), np.uint8) for _ in range(2))
    for i in (0, cached.n_frames // 2, cached.n_frames - 1):
        assert np.array_equal(a.frame(i, out_a), b.frame(i, out_b))
    a.close()
    b.close()


@pytest.mark.slow
@pytest.mark.parametrize(("layout", "camera"), [("single", "track"), ("side_by_side", "top"), ("pip", "top")])
def test_kinematic_backend_renders_every_layout(tmp_path, layout, camera):
    data = scenario_dict(
        duration=2.0,
        video={
            "enabled": True,
            "width": WIDTH,
            "height": HEIGHT,
            "fps": FPS,
            "layout": layout,
            "camera": camera,
        },
    )
    scenario = parse_scenario(data)
    outcome = run_scenario(
        scenario, tmp_path / "run", video=True, workers=1, progress=False, write_plots=False
    )
    codec, width, height, _, frames = read_video(tmp_path / "run" / "video.mp4")
    assert (codec, width, height, len(frames)) == ("h264", WIDTH, HEIGHT, 20)
    assert outcome.summary.video["layout"] == layout
    assert all(f.std() > 10.0 for f in (frames[0], frames[-1]))
    assert np.abs(frames[-1].astype(int) - frames[0]).max() > 50


BAD_VIDEO = [
    ("video.width=321", "video.width"),
    ("video.height=5000", "video.height"),
    ("video.fps=0", "video.fps"),
    ("video.fps=-5", "video.fps"),
    ("video.camera=side", "video.camera"),
    ("video.layout=grid", "video.layout"),
    ("video.quality=ultra", "video.quality"),
]


@pytest.mark.parametrize(("override", "field"), BAD_VIDEO)
def test_bad_video_settings_exit_2_before_simulating(tmp_path, capsys, override, field):
    out = tmp_path / "run"
    code = main(["run", str(SCENARIOS / "khepera_experiment.yaml"), "--out", str(out), "--set", override])
    assert code == 2
    assert field in capsys.readouterr().err
    assert not out.exists() and not list(tmp_path.iterdir())


def test_trail_simplification_is_prefix_stable_and_within_tolerance():
    t = np.linspace(0.0, 4.0 * np.pi, 3000)
    xy = np.column_stack([(1 + 0.2 * np.sin(3 * t)) * np.cos(t), np.sin(t)])
    tol = 0.002
    whole = simplify_trail(xy, tol)
    assert 20 < len(whole.index) < 600 and whole.index[0] == 0
    for k in (500, 1234, 2999):
        part = simplify_trail(xy[: k + 1], tol)
        decided = whole.decided <= k
        assert np.array_equal(part.index, whole.index[decided])
    kept = np.append(whole.index, len(xy) - 1)
    for a, b in itertools.pairwise(kept):
        ab = xy[b] - xy[a]
        rel = xy[a : b + 1] - xy[a]
        s = np.clip(rel @ ab / max(ab @ ab, 1e-30), 0, 1)
        assert np.hypot(*(rel - s[:, None] * ab).T).max() <= tol + 1e-12


def test_fence_warning_threshold():
    assert fence_warn_threshold_m(0.2) == pytest.approx(0.05)
    assert fence_warn_threshold_m(2.0) == pytest.approx(0.2)
    assert fence_warn_threshold_m(-1.0) == pytest.approx(0.05)


def test_writer_is_atomic_and_falls_back_to_mp4v_with_a_warning(tmp_path, monkeypatch):
    frame = np.full((64, 96, 3), 128, np.uint8)
    target = tmp_path / "broken.mp4"
    with pytest.raises(RuntimeError, match="boom"), encode.VideoWriter(target, 96, 64, 10) as writer:
        writer.write(frame)
        raise RuntimeError("boom")
    assert not list(tmp_path.iterdir())
    monkeypatch.setattr(encode, "h264_available", lambda: False)
    with (
        pytest.warns(RuntimeWarning, match="mp4v"),
        encode.VideoWriter(tmp_path / "v.mp4", 96, 64, 10) as writer,
    ):
        for _ in range(5):
            writer.write(frame)
    assert writer.codec == "mpeg4"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        codec, width, height, _, frames = read_video(tmp_path / "v.mp4")
    assert (codec, width, height, len(frames)) == ("mpeg4", 96, 64, 5)
    with pytest.raises(ValueError, match="even"):
        encode.VideoWriter(tmp_path / "odd.mp4", 95, 64, 10)
