"""Collision of the robot's footprint (a disc) with the obstacles of a :class:`~.world.World`.

The robot is a vertical cylinder of radius ``radius`` and height ``height`` standing on the
floor. It collides with a solid when their footprints overlap and the solid reaches below
``height`` (``z0 < height``): a table top at 0.70 m does not stop a 0.5 m tall robot, its legs
do; a chair seat at 0.43 m does. Footprints: a disc against an oriented rectangle (the distance
from the disc centre to the rectangle, clamped in its frame) and against a disc.

:func:`first_hit` is the compiled kernel (:func:`humanlike._jit.kernel`) called every
simulation sub-step; :func:`clearance` the signed distance to the nearest footprint (start
poses, coverage); :func:`free_distance` how far the disc can slide along a heading (the
operator's look-around); :func:`arc_free_length` how far it can follow an arc. They are
tested against brute-force point sampling.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from humanlike._jit import kernel

__all__ = ["first_hit", "clearance", "footprint_clearance", "free_distance", "arc_free_length"]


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


@kernel
def free_distance(
    obs: NDArray, x: float, y: float, heading: float, radius: float, height: float, max_d: float
) -> float:
    """How far [m] the robot disc can slide from (x, y) along ``heading`` [rad] before it
    touches a solid below ``height`` (sphere-tracing on :func:`clearance`; at most ``max_d``).
    """
    c, s = math.cos(heading), math.sin(heading)
    d = 0.0
    while d < max_d:
        gap = clearance(obs, x + d * c, y + d * s, height) - radius
        if gap <= 1e-3:
            return d
        d += max(gap, 0.01)
    return max_d


@kernel
def arc_free_length(
    obs: NDArray,
    x: float,
    y: float,
    yaw: float,
    v: float,
    omega: float,
    horizon: float,
    ds: float,
    radius: float,
    height: float,
) -> tuple[float, float]:
    """Follow the arc of speed ``v`` [m/s] and turn rate ``omega`` [rad/s] from the pose
    (x, y, yaw) for ``horizon`` [s], checking the disc every ``ds`` metres of travel.

    Returns:
        ``(length, gap)``: the travel [m] before the disc of ``radius`` first touches a solid
        below ``height`` (``v * horizon`` when it never does), and the smallest gap [m]
        between the disc and the solids over that free part.
    """
    n = max(1, int(math.ceil(v * horizon / ds)))
    h = horizon / n
    gap = 1e9
    px, py, th = x, y, yaw
    for i in range(n):
        if abs(omega) < 1e-9:
            px += v * h * math.cos(th)
            py += v * h * math.sin(th)
        else:
            th1 = th + omega * h
            px += v / omega * (math.sin(th1) - math.sin(th))
            py -= v / omega * (math.cos(th1) - math.cos(th))
            th = th1
        g = clearance(obs, px, py, height) - radius
        if g <= 0.0:
            return v * h * i, max(gap, 0.0) if gap < 1e9 else 0.0
        if g < gap:
            gap = g
    return v * horizon, gap
