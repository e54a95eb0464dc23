"""The grasp episode in meshcat: the Panda, its two fingers, the object and a table, as one
self-contained HTML file.

The arm is drawn by :class:`humanlike.viz.Viewer` (the Panda as a skeleton of its S, E, W and
hand points, since its URDF meshes live outside the project's robots folder); the fingers, the
object and the table are added as boxes through :meth:`humanlike.viz.Viewer.add_geometry` and
moved in the same animation by :meth:`~humanlike.viz.Viewer.animate`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["write_animation"]

_FPS = 25


def write_animation(res: dict, path: str | Path) -> Path | None:
    """Write ``res`` (of :func:`~humanlike.eeg.episode.run_episode`) as an HTML animation.

    Returns:
        The path, or None when the viewer is disabled (``HUMANLIKE_NO_VIEWER=1``).

    Raises:
        VisualizationError: meshcat cannot start or export.
    """
    import meshcat.geometry as g

    from humanlike.viz import Viewer

    rec = res["records"]
    arm, sim, grip, spec = rec["arm"], rec["sim"], rec["gripper"], rec["spec"]
    v = Viewer(arm, enabled=True)
    if not v.enabled:
        return None
    try:
        v.set_camera(position=(1.2, -1.0, 0.8), target=(0.4, 0.0, 0.3))
        finger_mat = g.MeshLambertMaterial(color=0x404040)
        for name in ("gripper/left", "gripper/right"):
            v.add_geometry(name, g.Box([0.018, 0.012, 0.05]), finger_mat)
        obj = np.asarray(rec["object"], dtype=float)
        table = np.eye(4)
        table[:3, 3] = [obj[0], obj[1], obj[2] - 0.02 - 0.01]
        v.add_geometry("object", g.Box([0.04, 0.04, 0.04]), g.MeshLambertMaterial(color=0xE03030))
        v.add_geometry(
            "table", g.Box([0.4, 0.4, 0.02]), g.MeshLambertMaterial(color=0xC8B08C), table
        )
        dt = float(sim.t[1] - sim.t[0]) if sim.t.size > 1 else 0.02
        stride = max(1, int(round(1.0 / (_FPS * dt))))
        origin = np.asarray(spec.finger_origin, dtype=float)
        axis = np.asarray(spec.finger_axis, dtype=float)
        idx = np.arange(0, sim.t.size, stride)
        moves: dict[str, np.ndarray] = {
            k: np.tile(np.eye(4), (idx.size, 1, 1))
            for k in ("gripper/left", "gripper/right", "object")
        }
        for j, i in enumerate(idx):
            hand = arm.fk(sim.q[i]).homogeneous
            for name, sign in (("left", 1.0), ("right", -1.0)):
                T = np.eye(4)
                # finger centre: from the joint origin out by the finger position, 2.5 cm down
                T[:3, 3] = origin + sign * axis * (grip.finger[i] + 0.006) + [0.0, 0.0, 0.02]
                moves[f"gripper/{name}"][j] = hand @ T
            To = moves["object"][j]
            To[:3, :3] = hand[:3, :3] if grip.held[i] else np.eye(3)
            To[:3, 3] = grip.object_pos[i]
        v.animate(sim.q[idx], stride * dt, swivel=False, play=True, geometry=moves)
        return v.export_html(path)
    finally:
        v.close()
