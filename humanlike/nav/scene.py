"""Meshcat animation of a robot run in a world, exported as one self-contained HTML file.

Walls, furniture and the floor are drawn from the world's solids (boxes and cylinders; walls
grey, furniture below the robot's height red, higher parts blue), the robot as a cylinder of its
radius and height with a small box for the camera's viewing direction, its path as a line. The
run is played as a meshcat animation (one frame per ``stride`` poses) and saved with meshcat's
static export, which opens offline in any browser. The viewer is headless (a local meshcat
server, no browser); ``HUMANLIKE_NO_VIEWER=1`` turns the export off (returns None), as for
:class:`humanlike.viz.Viewer`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from humanlike._io import atomic_write_text
from humanlike.exceptions import InvalidInputError, VisualizationError
from humanlike.nav.base import DiffDriveBase
from humanlike.nav.world import BOX, World

__all__ = ["export_run_html"]


def _pose_matrix(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:3, 3] = (x, y, z)
    return T


_UPRIGHT = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # y-axis -> z


def export_run_html(
    world: World,
    poses: ArrayLike,
    dt: float,
    path: str | Path,
    base: DiffDriveBase | None = None,
    stride: int = 2,
) -> Path | None:
    """Write an HTML animation of ``poses`` in ``world``.

    Args:
        world: The world.
        poses: Robot poses ``(x, y, yaw)`` [m, m, rad], shape ``(T, 3)``, one every ``dt``.
        dt: Time between poses [s].
        path: The HTML file to write.
        base: The base (its radius and height draw the robot).
        stride: Animate every ``stride``-th pose.

    Returns:
        The path written, or None when ``HUMANLIKE_NO_VIEWER=1``.

    Raises:
        VisualizationError: meshcat could not start or export.
    """
    P = np.asarray(poses, dtype=float)
    if P.ndim != 2 or P.shape[1] != 3 or len(P) == 0 or not np.all(np.isfinite(P)):
        raise InvalidInputError(f"Expected finite poses of shape (T, 3), got {P.shape}")
    if not dt > 0.0 or int(stride) < 1:
        raise InvalidInputError(f"Expected dt > 0 [s] and stride >= 1, got {dt}, {stride}")
    if os.environ.get("HUMANLIKE_NO_VIEWER", "") == "1":
        return None
    base = base or DiffDriveBase()
    try:
        import meshcat
        import meshcat.animation as ma
        import meshcat.geometry as g

        vis = meshcat.Visualizer()
    except Exception as exc:
        raise VisualizationError(f"cannot start the meshcat viewer: {exc}") from exc
    try:
        W, H = world.size
        vis["floor"].set_object(g.Box([W, H, 0.01]), g.MeshLambertMaterial(color=0xDDDDDD))
        vis["floor"].set_transform(_pose_matrix(W / 2, H / 2, -0.005, 0.0))
        for k, (kind, cx, cy, a, b, yaw, z0, z1) in enumerate(world.obstacles):
            colour = (
                0x888888
                if world.tags[k] == "wall"
                else (0xCC3333 if z0 < base.height else 0x3366CC)
            )
            node = vis["world"][f"{k:03d}_{world.tags[k]}"]
            h = z1 - z0
            if int(kind) == BOX:
                node.set_object(g.Box([2 * a, 2 * b, h]), g.MeshLambertMaterial(color=colour))
                node.set_transform(_pose_matrix(cx, cy, z0 + h / 2, yaw))
            else:
                node.set_object(g.Cylinder(h, a), g.MeshLambertMaterial(color=colour))
                node.set_transform(_pose_matrix(cx, cy, z0 + h / 2, 0.0) @ _UPRIGHT)
        line = np.vstack([P[:, 0], P[:, 1], np.full(len(P), 0.02)]).astype(np.float32)
        vis["path"].set_object(g.Line(g.PointsGeometry(line), g.LineBasicMaterial(color=0x0033FF)))
        robot = vis["robot"]
        robot["body"].set_object(
            g.Cylinder(base.height, base.radius), g.MeshLambertMaterial(color=0x222222)
        )
        robot["body"].set_transform(_pose_matrix(0, 0, base.height / 2, 0.0) @ _UPRIGHT)
        robot["camera"].set_object(g.Box([0.06, 0.25, 0.06]), g.MeshLambertMaterial(color=0xFFAA00))
        robot["camera"].set_transform(_pose_matrix(base.radius, 0, 0.40, 0.0))
        fps = max(1, int(round(1.0 / (dt * stride))))
        anim = ma.Animation(default_framerate=fps)
        for i, p in enumerate(P[:: int(stride)]):
            with anim.at_frame(vis, i) as frame:
                frame["robot"].set_transform(_pose_matrix(p[0], p[1], 0.0, p[2]))
        robot.set_transform(_pose_matrix(P[0, 0], P[0, 1], 0.0, P[0, 2]))
        vis.set_animation(anim, play=True)
        html = vis.static_html()
    except Exception as exc:
        raise VisualizationError(f"cannot export the meshcat scene: {exc}") from exc
    finally:
        try:
            vis.window.server_proc.kill()
        except Exception:  # server not owned by us or already gone
            pass
    p = Path(path)
    atomic_write_text(p, html)
    return p
