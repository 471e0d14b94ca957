"""No traceback reaches the user when renderers are collected at interpreter shutdown.

A ``SceneRenderer`` left to the garbage collector (an env that rendered and was never
closed, a render worker that exits) is finalised while module globals are being torn down;
its ``__del__`` must then stay silent instead of printing "Exception ignored ...".
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import SCENARIOS

NOISE = ("Traceback", "Exception ignored")


def _stderr_of(args: list[str]) -> str:
    env = dict(os.environ, MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    done = subprocess.run(args, capture_output=True, text=True, env=env, timeout=240, check=False)
    assert done.returncode == 0, done.stderr
    return done.stderr


@pytest.mark.slow
def test_an_env_left_unclosed_after_rendering_exits_silently():
    code = (
        "import gymnasium as gym, geofence_mujoco\n"
        "env = gym.make('geofence_mujoco/GeofenceKhepera-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "env.step(env.action_space.sample())\n"
        "assert env.render().ndim == 3\n"
    )
    stderr = _stderr_of([sys.executable, "-c", code])
    assert not any(word in stderr for word in NOISE), stderr


@pytest.mark.slow
def test_a_run_with_parallel_render_workers_prints_no_traceback(tmp_path):
    stderr = _stderr_of(
        [
            sys.executable, "-m", "geofence_mujoco", "run", str(SCENARIOS / "khepera_experiment.yaml"),
            "--out", str(tmp_path / "r"), "--workers", "2",
            "--set", "duration=8", "--set", "video.width=320", "--set", "video.height=240",
        ]
    )  # fmt: skip
    assert (tmp_path / "r" / "video.mp4").stat().st_size > 0
    assert not any(word in stderr for word in NOISE), stderr
