"""Video benchmark (a script, not a test): the project's renderer against a bare MuJoCo loop.

One physics run of ``scenarios/khepera_experiment.yaml`` (20 s, 1280x720, 30 fps by default)
is simulated once; its recorded states are then rendered and encoded by

(a) a bare loop in one process: build the arena, a ``mujoco.Renderer``, and for every frame
    set ``qpos``, ``mj_forward``, ``update_scene``, ``render`` and encode with the project's
    H.264 settings (same codec options, same RGB -> I420 conversion);
(b) ``render_video(..., workers=1)``: the project's single-process path (adds the trail,
    HUD and transformed-plane inset, and caches the static ``top`` background);
(c) ``render_video(...)`` with the default workers (every core);

and, to show what the background cache is worth, (b) and (c) without it. Both (a) and the
project use the render settings of ``video.quality`` (printed). Targets: b / a <= 1.3 and
c / a <= 0.65 on two cores.

Usage::

    PYTHONPATH=src python benchmarks/bench_video.py [--duration 20] [--width 1280]
        [--height 720] [--fps 30] [--quality fast] [--repeat 1]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

from geofence_mujoco.provenance import versions

os.environ.setdefault("MUJOCO_GL", "egl")

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "khepera_experiment.yaml"

TARGET_SINGLE = 1.3
"""Target of (b) / (a) [-]."""
TARGET_PARALLEL = 0.65
"""Target of (c) / (a) on two cores [-]."""


def simulate(args: argparse.Namespace):
    """Run the physics scenario once; return (scenario, log columns, recorded qpos)."""
    from geofence_mujoco.config.loading import apply_overrides, parse_scenario, read_yaml
    from geofence_mujoco.loop.assembly import build_loop, check_start, make_law
    from geofence_mujoco.runs.runlog import derive_columns
    from geofence_mujoco.runs.runner import make_plant
    from geofence_mujoco.video.frames import QposRecorder, frame_rows

    overrides = [
        f"duration={args.duration}",
        f"video.width={args.width}",
        f"video.height={args.height}",
        f"video.fps={args.fps}",
        f"video.quality={args.quality}",
    ]
    scenario = parse_scenario(apply_overrides(read_yaml(SCENARIO), overrides))
    law = make_law(scenario)
    prealign = check_start(scenario, law)
    plant = make_plant(scenario)
    rows = frame_rows(scenario.n_control_steps, scenario.controller.rate_hz, scenario.video.fps)
    recorder = QposRecorder(plant, rows)
    loop = build_loop(scenario, plant, law=law, prealign=prealign, on_step=recorder).run()
    return scenario, derive_columns(scenario, law, loop), recorder.frames()


def bare_loop(scenario, qpos_frames, out_path: Path) -> float:
    """(a): build, render every frame with ``mujoco.Renderer`` and encode; wall time [s]."""
    import av
    import mujoco

    from geofence_mujoco.physics.arena import ARENA_NAMES, compile_physics
    from geofence_mujoco.physics.backend import arena_spec
    from geofence_mujoco.video.encode import CONTAINER_OPTIONS, i420_frame, open_h264_stream
    from geofence_mujoco.video.render import QUALITY, apply_quality, configure_scene

    video = scenario.video
    start = time.perf_counter()
    physics = compile_physics(arena_spec(scenario))
    model, data = physics.model.ptr, physics.data.ptr
    quality = QUALITY[video.quality]
    apply_quality(model, quality)
    camera = {"top": ARENA_NAMES.top_camera, "track": ARENA_NAMES.track_camera}[video.camera]
    with mujoco.Renderer(model, video.height, video.width) as renderer:
        configure_scene(renderer.scene, quality)
        container = av.open(str(out_path), "w", format="mp4", options=CONTAINER_OPTIONS)
        stream = open_h264_stream(container, video.width, video.height, video.fps, video.quality)
        for i, qpos in enumerate(qpos_frames):
            data.qpos[:] = qpos
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera)
            for packet in stream.encode(i420_frame(renderer.render(), i)):
                container.mux(packet)
        for packet in stream.encode(None):
            container.mux(packet)
        container.close()
    return time.perf_counter() - start


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print times and ratios."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--duration", type=float, default=20.0, help="simulated seconds")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=720)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--quality", choices=("fast", "high"), default="fast")
    parser.add_argument("--repeat", type=int, default=1, help="runs of each variant; the best counts")
    parser.add_argument("--json", type=Path, default=REPO / "benchmarks" / "results" / "video.json")
    args = parser.parse_args(argv)

    from geofence_mujoco.video.encode import X264_OPTIONS
    from geofence_mujoco.video.pipeline import available_cores, render_video, resolve_workers
    from geofence_mujoco.video.render import QUALITY

    scenario, cols, qpos_frames = simulate(args)
    video = scenario.video
    n = len(qpos_frames)
    print(
        f"{scenario.name}: {n} frames, {video.width}x{video.height} @ {video.fps:g} fps, "
        f"{args.duration:g} s, camera {video.camera}, layout {video.layout}, "
        f"{available_cores()} cores, MUJOCO_GL={os.environ['MUJOCO_GL']}"
    )
    print(f"render settings (both): quality={video.quality}: {QUALITY[video.quality]._asdict()}")
    print(f"encoder (both): libx264 yuv420p {X264_OPTIONS[video.quality]}, RGB->I420 by OpenCV")
    default_workers = resolve_workers(n, None)
    times: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="bench_video_") as tmp:
        folder = Path(tmp)

        def best(label: str, run) -> None:
            times[label] = min(run() for _ in range(args.repeat))
            print(f"  {label:<44} {times[label]:7.2f} s  {n / times[label]:6.1f} frames/s", flush=True)

        best("(a) bare loop, 1 process", lambda: bare_loop(scenario, qpos_frames, folder / "a.mp4"))
        for key, label, workers, cache in (
            ("b", "(b) render_video workers=1", 1, True),
            ("c", f"(c) render_video workers=default ({default_workers})", None, True),
            ("b2", "(b') workers=1, no background cache", 1, False),
            ("c2", f"(c') workers={default_workers}, no background cache", None, False),
        ):
            best(
                label,
                lambda w=workers, c=cache, name=key: render_video(
                    scenario,
                    cols,
                    qpos_frames,
                    folder / f"{name}.mp4",
                    workers=w,
                    progress=False,
                    cache_background=c,
                )["render_s"],
            )
        sizes = {p.name: p.stat().st_size for p in folder.glob("*.mp4")}
    a = times["(a) bare loop, 1 process"]
    b = times["(b) render_video workers=1"]
    c = next(v for k, v in times.items() if k.startswith("(c) "))
    b2 = times["(b') workers=1, no background cache"]
    c2 = next(v for k, v in times.items() if k.startswith("(c') "))
    print(f"b/a = {b / a:.2f} (target <= {TARGET_SINGLE})   c/a = {c / a:.2f} (target <= {TARGET_PARALLEL})")
    print(f"without the background cache: b'/a = {b2 / a:.2f}   c'/a = {c2 / a:.2f}")
    print("file sizes [bytes]: " + ", ".join(f"{k} {v}" for k, v in sorted(sizes.items())))
    result = {
        "versions": versions(),
        "scenario": scenario.name,
        "frames": n,
        "size": f"{video.width}x{video.height} @ {video.fps:g} fps",
        "cores": available_cores(),
        "default_workers": default_workers,
        "bare_s": a,
        "workers_1_s": b,
        "workers_default_s": c,
        "workers_1_no_cache_s": b2,
        "workers_default_no_cache_s": c2,
        "single_over_bare": b / a,
        "parallel_over_bare": c / a,
        "target_single": TARGET_SINGLE,
        "target_parallel": TARGET_PARALLEL,
        "command": "python benchmarks/bench_video.py",
    }
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(REPO / "src"))
    sys.exit(main())
