"""Evidence for the Möbius shield: episodes of each policy, shielded (and a few unshielded).

    python scripts/shield_evidence.py [--episodes 250] [--unshielded 25] [--duration 30]
        [--policies random,straight,toward_fence,spin,mobius] [--out reports/shield_evidence.json]
    python scripts/shield_evidence.py --video videos/shield_random.mp4 [--video-seconds 20]
    python scripts/shield_evidence.py --table reports/shield_evidence.json   # README table

Every policy meets the same starts (episode i is reset with seed ``--seed + i``: start, heading
and sensor noise). The default scenario is ``scenarios/gym_khepera.yaml`` (physics, 2 mm /
0.5 deg noise, 100 Hz); ``--duration`` shortens episodes. One process; the JSON is written
when everything has run (atomically: a temporary file renamed over the target).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import cv2

from geofence_mujoco.envs import POLICIES, GeofenceEnv, GeofenceShield, RandomPolicy
from geofence_mujoco.envs.evaluate import run_episode, summarize_episodes
from geofence_mujoco.envs.geofence_env import resolve_scenario
from geofence_mujoco.envs.shield import (
    DEFAULT_CEILING,
    DEFAULT_ENGAGE,
    DEFAULT_LOOKAHEAD_STEPS,
    DEFAULT_RELEASE,
)
from geofence_mujoco.provenance import versions
from geofence_mujoco.video.encode import VideoWriter
from geofence_mujoco.video.frames import frame_rows

EPISODE_COLUMNS = ("steps", "cost", "shield_steps", "min_fence_margin_m", "max_E_over_delta_T")
"""Per-episode numbers kept in the report (EpisodeStats fields)."""

SHIELD_RGB = (255, 150, 0)
"""Border colour of video frames whose step the shield drove (orange)."""
SHIELD_BORDER_PX = 6


def record(env, policy, seed: int, path: Path) -> None:
    """One episode as an MP4 (frames at ``video.fps``; an orange border while the shield acts)."""
    base = env.unwrapped
    video = base.scenario.video
    rows = set(frame_rows(base.max_episode_steps, base.scenario.controller.rate_hz, video.fps).tolist())
    obs, info = env.reset(seed=seed)
    policy.reset(seed=seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    with VideoWriter(path, video.width, video.height, video.fps) as writer:
        for step in range(base.max_episode_steps):
            if step in rows:
                frame = env.render()
                if info["shield_active"]:
                    cv2.rectangle(
                        frame, (0, 0), (video.width - 1, video.height - 1), SHIELD_RGB, SHIELD_BORDER_PX
                    )
                writer.write(frame)
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                break
    print(f"{path}: {writer.frames} frames, {path.stat().st_size / 1e6:.2f} MB", file=sys.stderr)


def table(report: dict) -> str:
    """The README's Markdown table of a report: one row per policy, shielded and unshielded."""
    lines = [
        "| policy | shield | episodes | steps | episodes with cost | total cost | shield active "
        "| worst episode's shield share | min fence margin [m] | max \\|E\\|/delta_T |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, row in report["policies"].items():
        for label, r in row.items():
            on = label == "shielded"
            share = f"{100 * r['shield_active_share']:.1f} %" if on else "-"
            worst = f"{100 * r['shield_active_share_max_episode']:.1f} %" if on else "-"
            lines.append(
                f"| {name} | {'on' if on else 'off'} | {r['episodes']} | {r['steps']} | "
                f"{r['episodes_with_cost']} | {r['total_cost']:.0f} | {share} | {worst} | "
                f"{r['min_fence_margin_m']:+.4f} | {r['max_E_over_delta_T']:.3f} |"
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=None, help="scenario YAML (default scenarios/gym_khepera.yaml)")
    parser.add_argument("--episodes", type=int, default=250, help="shielded episodes per policy")
    parser.add_argument("--unshielded", type=int, default=25, help="unshielded episodes per policy")
    parser.add_argument("--duration", type=float, default=None, help="episode length [s] (default: scenario)")
    parser.add_argument("--policies", default=",".join(POLICIES))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--engage", type=float, default=DEFAULT_ENGAGE)
    parser.add_argument("--release", type=float, default=DEFAULT_RELEASE)
    parser.add_argument("--lookahead", type=int, default=DEFAULT_LOOKAHEAD_STEPS)
    parser.add_argument("--ceiling", type=float, default=DEFAULT_CEILING)
    parser.add_argument("--out", type=Path, default=Path("reports/shield_evidence.json"))
    parser.add_argument("--video", type=Path, default=None, help="only record a shielded random episode")
    parser.add_argument("--video-seconds", type=float, default=20.0)
    parser.add_argument("--table", type=Path, default=None, help="only print a report's Markdown table")
    args = parser.parse_args(argv)
    if args.table is not None:
        print(table(json.loads(args.table.read_text(encoding="utf-8"))))
        return 0
    names = args.policies.split(",")
    unknown = [n for n in names if n not in POLICIES]
    if unknown:
        parser.error(f"--policies: unknown {unknown}; allowed: {list(POLICIES)}")
    scenario = resolve_scenario(args.scenario)
    if args.duration is not None:
        scenario = dataclasses.replace(scenario, duration=args.duration)
    if args.video is not None:
        scenario = dataclasses.replace(scenario, duration=args.video_seconds)
    env = GeofenceEnv(scenario, render_mode="rgb_array" if args.video else None)
    shielded = GeofenceShield(
        env, engage=args.engage, release=args.release, lookahead_steps=args.lookahead, ceiling=args.ceiling
    )
    if args.video is not None:
        record(shielded, RandomPolicy(shielded), args.seed, args.video)
        return 0
    rows = {}
    started = time.perf_counter()
    for name in names:
        row = {}
        for label, wrapped, count in (
            ("shielded", shielded, args.episodes),
            ("unshielded", env, args.unshielded),
        ):
            if count <= 0:
                continue
            policy = POLICIES[name](wrapped)
            t0 = time.perf_counter()
            episodes = [run_episode(wrapped, policy, args.seed + i) for i in range(count)]
            row[label] = {
                **summarize_episodes(episodes),
                "wall_s": round(time.perf_counter() - t0, 1),
                "per_episode": {
                    "columns": ["seed", *EPISODE_COLUMNS],
                    "rows": [
                        [args.seed + i, *(e._asdict()[c] for c in EPISODE_COLUMNS)]
                        for i, e in enumerate(episodes)
                    ],
                },
            }
            brief = {k: v for k, v in row[label].items() if k != "per_episode"}
            print(name, label, json.dumps(brief), file=sys.stderr, flush=True)
        rows[name] = row
    result = {
        "versions": versions(),
        "scenario": scenario.name,
        "duration_s": scenario.duration,
        "backend": scenario.backend,
        "seeds": [args.seed, args.seed + max(args.episodes, args.unshielded) - 1],
        "shield": {
            "engage": args.engage,
            "release": args.release,
            "ceiling": args.ceiling,
            "lookahead_steps": args.lookahead,
        },
        "policies": rows,
        "wall_s": round(time.perf_counter() - started, 1),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(f".{args.out.name}.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(result, indent=1) + "\n", encoding="utf-8")
    os.replace(tmp, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
