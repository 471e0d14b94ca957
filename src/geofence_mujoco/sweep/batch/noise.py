"""Per-run pose noise for the batch kernel: the stream ``loop.sensing.PoseSensor`` draws."""

from __future__ import annotations

import numpy as np

NOISE_BLOCK_STEPS = 256
"""Control steps of pose noise drawn at once per run (bounds a chunk's memory) [-]."""


class NoiseStream:
    """Per-run pose noise from ``default_rng(seed)``, drawn in blocks of steps.

    ``PoseSensor`` draws all ``(n_steps, 3)`` standard normals of a run at once; drawing them
    in blocks of rows from the same generator gives the same numbers.
    """

    def __init__(
        self, seeds: np.ndarray, pos_std_m: np.ndarray, head_std_rad: np.ndarray, n_steps: int
    ) -> None:
        self.active = bool(np.any(pos_std_m > 0.0) or np.any(head_std_rad > 0.0))
        self._rngs = [np.random.default_rng(int(s)) for s in seeds] if self.active else []
        self._pos, self._head = pos_std_m, head_std_rad
        self._n_steps = n_steps
        self._block = None
        self._start = 0

    def at(self, step: int):
        """(dx, dy, dheading) arrays for ``step`` (steps in increasing order), or None without noise."""
        if not self.active:
            return None
        if self._block is None or step >= self._start + self._block.shape[0]:
            count = min(NOISE_BLOCK_STEPS, self._n_steps - step)
            block = np.stack([rng.standard_normal((count, 3)) for rng in self._rngs], axis=2)
            block[:, :2, :] *= self._pos
            block[:, 2, :] *= self._head
            self._block, self._start = block, step
        row = self._block[step - self._start]
        return row[0], row[1], row[2]
