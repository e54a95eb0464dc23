"""Collision of the robot's footprint (a disc) with the obstacles of a :class:`~.world.World`.

The robot is a vertical cylinder of radius ``radius`` and height ``height`` standing on the
floor. It collides with a solid when their footprints overlap and the solid reaches below
``height`` (``z0 < height``): a table top at 0.70 m does not stop a 0.5 m tall robot, its legs
do; a chair seat at 0.43 m does. Footprints: a disc against an oriented rectangle (the distance
from the disc centre to the rectangle, clamped in its frame) and against a disc.

:func:`first_hit` is the compiled kernel (:func:`humanlike._jit.kernel`), called every
simulation sub-step; :func:`footprint_clearance` the signed distance used by the operator and
the start-pose check. Both are tested against a brute-force point-sampling reference.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from humanlike._jit import kernel

__all__ = ["first_hit", "clearance", "footprint_clearance"]


@kernel
def _dist_to_solid(obs: NDArray, k: int, x: float, y: float) -> float:
    """Distance [m] from the point (x, y) to the footprint of solid k (negative inside)."""
    dx, dy = x - obs[k, 1], y - obs[k, 2]
    if obs[k, 0] == 0.0:  # box
        c, s = math.cos(obs[k, 5]), math.sin(obs[k, 5])
        lx, ly = c * dx + s * dy, -s * dx + c * dy
        qx, qy = abs(lx) - obs[k, 3], abs(ly) - obs[k, 4]
        if qx <= 0.0 and qy <= 0.0:
            return max(qx, qy)
        return math.hypot(max(qx, 0.0), max(qy, 0.0))
    return math.hypot(dx, dy) - obs[k, 3]


@kernel
def first_hit(obs: NDArray, x: float, y: float, radius: float, height: float) -> int:
    """Index of the first solid the robot disc at (x, y) overlaps, or -1 when it is free.

    Args:
        obs: The world's obstacles, shape ``(n, 8)`` (:data:`~.world.OBSTACLE_COLUMNS`).
        x: Disc centre x [m].
        y: Disc centre y [m].
        radius: Robot radius [m].
        height: Robot height [m]; solids with ``z0 >= height`` pass over it.
    """
    for k in range(obs.shape[0]):
        if obs[k, 6] >= height or obs[k, 7] <= 0.0:
            continue
        if _dist_to_solid(obs, k, x, y) < radius:
            return k
    return -1


@kernel
def clearance(obs: NDArray, x: float, y: float, height: float) -> float:
    """Distance [m] from the point (x, y) to the nearest footprint below ``height`` (<0 inside)."""
    best = 1e9
    for k in range(obs.shape[0]):
        if obs[k, 6] >= height or obs[k, 7] <= 0.0:
            continue
        d = _dist_to_solid(obs, k, x, y)
        if d < best:
            best = d
    return best


def footprint_clearance(obs: NDArray, xy: NDArray, height: float) -> NDArray[np.float64]:
    """:func:`clearance` at each point of ``xy`` [m], shape ``(n, 2)``; returns shape ``(n,)``."""
    pts = np.asarray(xy, dtype=float).reshape(-1, 2)
    return np.array([clearance(obs, float(p[0]), float(p[1]), float(height)) for p in pts])
