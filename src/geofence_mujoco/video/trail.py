"""The robot's trail as few straight pieces: a streaming polyline simplification.

Each trail piece is one scene geom, and on the CPU renderer every geom costs tens of
microseconds, so drawing one piece per logged step would dominate a frame. The trail is
therefore simplified greedily along the path: a vertex is kept only when the next point
would leave a corridor of half-width ``tolerance_m`` around the chord from the previous
kept vertex. The simplification of a prefix of the path is a prefix of the simplification
of the whole path, so the trail a frame shows grows without flicker: frame i draws the
vertices decided by its row plus one chord to the robot's current position.

Pure numpy.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

TOLERANCE_M = 0.001
"""Default corridor half-width [m]: 0.2 px in the ``top`` view of a 1.6 m fence at 720 px, about
1.5 px in the ``track`` view right next to the robot, and about 110 pieces per 10 m of a 1 m
circle instead of one per step."""

MAX_SPAN_POINTS = 256
"""Most input points one piece may replace [-]: bounds the work on long straight runs."""


class SimplifiedTrail(NamedTuple):
    """Kept vertices of a path and when each became known.

    Attributes:
        index: (k,) indices of the kept points in the input path, increasing, first = 0.
        decided: (k,) index of the input point at which each vertex was decided (the point
            that left the corridor; 0 for the first vertex), non-decreasing.
    """

    index: np.ndarray
    decided: np.ndarray


def _max_deviation(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance of ``points`` ((n, 2) [m]) from the segment a-b [m]."""
    ab = b - a
    length2 = float(ab @ ab)
    rel = points - a
    if length2 == 0.0:
        return float(np.max(np.hypot(rel[:, 0], rel[:, 1])))
    s = np.clip(rel @ ab / length2, 0.0, 1.0)
    off = rel - s[:, None] * ab
    return float(np.max(np.hypot(off[:, 0], off[:, 1])))


def simplify_trail(xy: np.ndarray, tolerance_m: float = TOLERANCE_M) -> SimplifiedTrail:
    """Greedy, prefix-stable simplification of the path ``xy`` ((n, 2) [m]).

    Args:
        xy: Path points, oldest first [m].
        tolerance_m: Largest distance of a dropped point from the chord replacing it [m].

    Returns:
        The kept vertices; every dropped point lies within ``tolerance_m`` of its chord, and
        every point after the last vertex lies within it of the chord from that vertex to
        the latest point. A piece never replaces more than ``MAX_SPAN_POINTS`` points.
    """
    xy = np.asarray(xy, float).reshape(-1, 2)
    n = len(xy)
    if n == 0:
        return SimplifiedTrail(np.zeros(0, int), np.zeros(0, int))
    index, decided = [0], [0]
    anchor = 0
    for j in range(2, n):
        if (
            j - anchor > MAX_SPAN_POINTS
            or _max_deviation(xy[anchor + 1 : j], xy[anchor], xy[j]) > tolerance_m
        ):
            anchor = j - 1
            index.append(anchor)
            decided.append(j)
    return SimplifiedTrail(np.asarray(index, int), np.asarray(decided, int))
