"""Which log rows become video frames, and the recorder that keeps their MuJoCo state.

Pure numpy. Frames are sampled from the simulation at 1 / fps, independent of the physics
step: frame i shows the state of control step round(i / fps * rate_hz), the same row of
``log.csv`` that its HUD prints.
"""

from __future__ import annotations

import numpy as np


def frame_rows(n_rows: int, rate_hz: float, fps: float) -> np.ndarray:
    """Log-row index of every frame of a run with ``n_rows`` control steps [-]."""
    duration_s = n_rows / rate_hz
    n_frames = max(1, int(np.floor(duration_s * fps + 1e-9)))
    rows = np.rint(np.arange(n_frames) / fps * rate_hz).astype(int)
    return np.minimum(rows, n_rows - 1)


class QposRecorder:
    """A loop callback that copies the plant's ``qpos`` at each frame's control step.

    Args:
        plant: anything with a ``qpos() -> np.ndarray`` method (the physics plant).
        rows: the frame rows of :func:`frame_rows`, non-decreasing.
    """

    def __init__(self, plant, rows: np.ndarray) -> None:
        self._plant = plant
        self._rows = rows.tolist()
        self._next = 0
        self._frames: list[np.ndarray] = []

    def __call__(self, step: int, _t: float) -> None:
        while self._next < len(self._rows) and self._rows[self._next] == step:
            self._frames.append(self._plant.qpos())
            self._next += 1

    def frames(self) -> np.ndarray:
        """Recorded qpos, one row per frame (shape n_frames x nq)."""
        return np.asarray(self._frames)
