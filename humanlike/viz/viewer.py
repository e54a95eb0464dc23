"""Meshcat scenes of an arm, its swivel circle and arm plane, target frames, and HTML export.

The viewer runs headless: ``meshcat.Visualizer()`` starts a local zmq/WebSocket server on
127.0.0.1 and no browser is needed. ``export_html`` writes meshcat's static export (one
self-contained HTML file, animation included) that opens in any browser offline.

Robots whose URDF lies under the project's ``robots/`` folder (``kuka_lwr4``, ``op3``, whose
URDFs carry primitive visuals) are drawn from their URDF visual geometry through
``pinocchio.visualize.MeshcatVisualizer``. Every other robot is drawn as a four-point skeleton
(spheres at S, E, W and the hand, cylinders for the segments): the human arms, the Panda
(example-robot-data's URDF, whose meshes are not loaded) and any arm of
``load_robot(urdf=...)``, whatever visuals its URDF has (drawing meshes is not supported).

Disable the viewer with ``Viewer(..., enabled=False)`` or the environment variable
``HUMANLIKE_NO_VIEWER=1``: every method is then a no-op and ``export_html`` returns None.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._io import atomic_write_text, make_output_file
from humanlike.exceptions import InvalidInputError, VisualizationError
from humanlike.kinematics import as_pose
from humanlike.kinematics.resources import robots_dir

__all__ = ["Viewer"]

_ROBOT = "robot"
_SWIVEL = "swivel"
_FRAMES = "frames"
_GEOMETRY = "geometry"
_SKELETON_RADIUS = 0.025  # [m]


def _circle_points(n: int = 96) -> NDArray[np.float32]:
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    return np.vstack([np.cos(a), np.sin(a), np.zeros(n)]).astype(np.float32)


def _segment_transform(a: NDArray, b: NDArray) -> NDArray:
    """4x4 transform placing meshcat's y-axis cylinder of unit height between a and b."""
    d = b - a
    length = float(np.linalg.norm(d))
    y = d / length if length > 1e-12 else np.array([0.0, 0.0, 1.0])
    x = np.cross(y, [0.0, 0.0, 1.0])
    if np.linalg.norm(x) < 1e-6:
        x = np.cross(y, [1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    z = np.cross(x, y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, y * max(length, 1e-6), z
    T[:3, 3] = 0.5 * (a + b)
    return T


def _check_geometry_name(name: object) -> None:
    if not isinstance(name, str) or not name.strip("/") or name != name.strip("/"):
        raise InvalidInputError(
            f"Expected a geometry name like 'object' or 'gripper/left', got {name!r}"
        )


def _check_transforms(T: ArrayLike, what: str, ndim: int) -> NDArray[np.float64]:
    """``T`` as float 4x4 (``ndim`` 2) or ``(n > 0, 4, 4)`` (``ndim`` 3), finite."""
    A = np.asarray(T, dtype=float)
    want = "(4, 4)" if ndim == 2 else "(n > 0, 4, 4)"
    if A.ndim != ndim or A.shape[-2:] != (4, 4) or A.size == 0:
        raise InvalidInputError(f"Expected {what} of shape {want}, got {A.shape}")
    if not np.all(np.isfinite(A)):
        raise InvalidInputError(f"Expected {what} to be finite, got NaN/inf")
    return A


class Viewer:
    """A meshcat scene of one robot.

    Args:
        robot: A :class:`~humanlike.kinematics.Robot` (an ``SRSArm`` for the swivel drawings).
        enabled: False makes every method a no-op (for tests, CI, batch runs).
        open_browser: Open the live viewer in a browser (needs a display).
        zmq_url: Connect to an already running ``meshcat-server`` instead of starting one.
    """

    def __init__(
        self,
        robot: Any,
        enabled: bool = True,
        open_browser: bool = False,
        zmq_url: str | None = None,
    ) -> None:
        self.robot = robot
        self.enabled = bool(enabled) and os.environ.get("HUMANLIKE_NO_VIEWER", "") != "1"
        self.vis: Any = None
        self._pin_viz: Any = None
        self._anim_frames: list[dict[str, NDArray]] = []
        self._geometry: set[str] = set()
        if not self.enabled:
            return
        try:
            import meshcat

            self.vis = meshcat.Visualizer(zmq_url=zmq_url)
        except Exception as exc:  # zmq port clash, missing server binary, ...
            raise VisualizationError(f"cannot start the meshcat viewer: {exc}") from exc
        if open_browser:
            self.vis.open()
        self.set_camera()
        self._load_robot()

    # ------------------------------------------------------------------ setup
    @property
    def url(self) -> str | None:
        """URL of the live viewer, or None when disabled."""
        return self.vis.url() if self.vis is not None else None

    def set_camera(self, position: ArrayLike = (1.3, -1.3, 1.0), target=(0.0, 0.0, 0.4)) -> None:
        """Place the camera at ``position`` [m] looking at ``target`` [m] (z-up world frame)."""
        if not self.enabled:
            return
        p = np.asarray(position, dtype=float) - np.asarray(target, dtype=float)
        # meshcat's camera lives in a y-up frame under /Cameras/default/rotated
        self.vis["/Cameras/default"].set_transform(
            np.block([[np.eye(3), np.asarray(target, float)[:, None]], [np.zeros((1, 3)), 1.0]])
        )
        self.vis["/Cameras/default/rotated/<object>"].set_property(
            "position", [float(p[0]), float(p[2]), float(-p[1])]
        )

    def _load_robot(self) -> None:
        urdf = getattr(self.robot, "urdf_path", None)
        # Our own URDFs carry primitive visuals that match the model joint for joint; any
        # other URDF (the Panda, a user's arm) gets the skeleton, its meshes are not loaded.
        if urdf is not None and Path(urdf).resolve().is_relative_to(robots_dir().resolve()):
            from pinocchio.visualize import MeshcatVisualizer

            _, collision, visual = pin.buildModelsFromUrdf(str(urdf))
            self._visual = visual
            self._visual_data = visual.createData()
            self._pin_viz = MeshcatVisualizer(self.robot.model, collision, visual)
            self._pin_viz.initViewer(viewer=self.vis[_ROBOT])
            self._pin_viz.loadViewerModel(rootNodeName="model")
        else:
            import meshcat.geometry as g

            mat = g.MeshLambertMaterial(color=0xE0B090)
            for name in ("shoulder", "elbow", "wrist", "hand"):
                self.vis[_ROBOT]["skeleton"][name].set_object(
                    g.Sphere(_SKELETON_RADIUS * (0.8 if name == "hand" else 1.2)), mat
                )
            for name in ("upper_arm", "forearm", "palm"):
                self.vis[_ROBOT]["skeleton"][name].set_object(
                    g.Cylinder(1.0, _SKELETON_RADIUS * 0.8), mat
                )

    # ------------------------------------------------------------------ drawing
    def _transforms(self, q: NDArray[np.float64], swivel: bool) -> dict[str, NDArray]:
        """Every node transform of the scene at q (used for display and animation frames)."""
        out: dict[str, NDArray] = {}
        m, d = self.robot.model, self.robot.data
        pin.forwardKinematics(m, d, q)
        if self._pin_viz is not None:
            pin.updateGeometryPlacements(m, d, self._visual, self._visual_data)
            group = self._pin_viz.viewerVisualGroupName
            for k, obj in enumerate(self._visual.geometryObjects):
                out[f"{_ROBOT}/{group}/{obj.name}"] = self._visual_data.oMg[k].homogeneous
        has_centres = hasattr(self.robot, "centres")
        if has_centres:
            S, E, W = (np.array(x) for x in self.robot.centres(q))
            H = np.array(self.robot.fk(q).translation)
        if self._pin_viz is None and has_centres:
            for name, p in (("shoulder", S), ("elbow", E), ("wrist", W), ("hand", H)):
                T = np.eye(4)
                T[:3, 3] = p
                out[f"{_ROBOT}/skeleton/{name}"] = T
            out[f"{_ROBOT}/skeleton/upper_arm"] = _segment_transform(S, E)
            out[f"{_ROBOT}/skeleton/forearm"] = _segment_transform(E, W)
            out[f"{_ROBOT}/skeleton/palm"] = _segment_transform(W, H)
        if swivel and has_centres:
            out.update(self._swivel_transforms(S, E, W))
        return out

    def _swivel_transforms(self, S, E, W) -> dict[str, NDArray]:
        a = W - S
        u = a / np.linalg.norm(a)
        r = E - S
        c = S + (r @ u) * u
        e = E - c
        radius = float(np.linalg.norm(e))
        e1 = e / radius if radius > 1e-9 else np.cross(u, [1.0, 0.0, 0.0])
        e2 = np.cross(u, e1)
        circle = np.eye(4)
        circle[:3, 0], circle[:3, 1], circle[:3, 2], circle[:3, 3] = (
            radius * e1,
            radius * e2,
            u,
            c,
        )
        n = np.cross(r, a)
        nn = np.linalg.norm(n)
        plane = np.eye(4)
        plane[:3, 0], plane[:3, 1] = r, a
        plane[:3, 2] = n / nn if nn > 1e-12 else u
        plane[:3, 3] = S
        ref = np.asarray(getattr(self.robot, "swivel_reference", [0.0, 0.0, -1.0]))
        vp = ref - (ref @ u) * u
        refT = np.eye(4)
        if np.linalg.norm(vp) > 1e-9:
            refT = _segment_transform(c, c + 0.8 * max(radius, 0.05) * vp / np.linalg.norm(vp))
        return {
            f"{_SWIVEL}/circle": circle,
            f"{_SWIVEL}/arm_plane": plane,
            f"{_SWIVEL}/reference": refT,
        }

    def _ensure_swivel_objects(self) -> None:
        import meshcat.geometry as g

        node = self.vis[_SWIVEL]
        node["circle"].set_object(
            g.LineLoop(g.PointsGeometry(_circle_points()), g.LineBasicMaterial(color=0x2060FF))
        )
        verts = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float32)
        faces = np.array([[0, 1, 2]], dtype=np.uint32)
        node["arm_plane"].set_object(
            g.TriangularMeshGeometry(verts, faces),
            g.MeshBasicMaterial(color=0x30C060, opacity=0.35, transparent=True, side=2),
        )
        node["reference"].set_object(g.Cylinder(1.0, 0.004), g.MeshBasicMaterial(color=0xFF3030))

    def _apply(self, transforms: dict[str, NDArray]) -> None:
        for path, T in transforms.items():
            self.vis[path].set_transform(T)

    def show(self, q: ArrayLike) -> None:
        """Display configuration ``q`` [rad], shape ``(nq,)``."""
        qa = self.robot.check_q(q)
        if not self.enabled:
            return
        self._apply(self._transforms(qa, swivel=False))

    def show_swivel(self, q: ArrayLike) -> None:
        """Display ``q`` with the swivel circle (blue), the arm plane S-E-W (green) and the
        reference direction (red) that defines psi = 0.
        """
        qa = self.robot.check_q(q)
        if not self.enabled:
            return
        self._ensure_swivel_objects()
        self._apply(self._transforms(qa, swivel=True))

    def show_frame(self, name: str, pose: pin.SE3 | ArrayLike, scale: float = 0.1) -> None:
        """Draw a coordinate triad (x red, y green, z blue) of length ``scale`` [m] at ``pose``."""
        R, p = as_pose(pose, name="pose")
        if not self.enabled:
            return
        import meshcat.geometry as g

        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R * scale, p
        self.vis[_FRAMES][name].set_object(g.triad(1.0))
        self.vis[_FRAMES][name].set_transform(T)

    def add_geometry(
        self, name: str, geometry: Any, material: Any = None, pose: ArrayLike | None = None
    ) -> None:
        """Add an object of the caller's to the scene (a tool, an object to grasp, a table).

        It lives under the node ``geometry/<name>``; :meth:`animate` moves it with its
        ``geometry`` argument, in the same animation as the robot.

        Args:
            name: Node name, non-empty, without ``/`` at either end (``"gripper/left"`` is a
                node ``left`` in a group ``gripper``).
            geometry: A ``meshcat.geometry`` geometry (``Box``, ``Sphere``, a mesh, ...).
            material: A ``meshcat.geometry`` material (meshcat's default when None).
            pose: Its transform, a 4x4 matrix (the identity when None).

        Raises:
            InvalidInputError: An empty or badly formed name, or a pose that is not a finite
                4x4 matrix.
        """
        _check_geometry_name(name)
        T = None if pose is None else _check_transforms(pose, f"the pose of {name!r}", 2)
        self._geometry.add(name)
        if not self.enabled:
            return
        node = self.vis[_GEOMETRY][name]
        node.set_object(geometry, material)
        if T is not None:
            node.set_transform(T)

    def animate(
        self,
        qs: ArrayLike,
        dt: float,
        swivel: bool = True,
        frames: dict[str, ArrayLike] | None = None,
        play: bool = True,
        geometry: Mapping[str, ArrayLike] | None = None,
    ) -> None:
        """Load an animation of the configurations ``qs`` (shape ``(T, nq)``), one every ``dt``
        seconds, into the scene (played in the browser, kept in the HTML export).

        Args:
            qs: Joint trajectory [rad], shape ``(T, nq)``.
            dt: Time between samples [s].
            swivel: Animate the swivel circle and arm plane too (S-R-S arms).
            frames: Optional extra triads to animate: name -> poses, shape ``(T, 4, 4)``.
            play: Start playing on load.
            geometry: Objects added with :meth:`add_geometry` to move: name -> transforms,
                shape ``(T, 4, 4)`` (a shorter sequence holds its last transform).

        Raises:
            InvalidInputError: ``qs`` of another shape or not finite, ``dt <= 0``, transforms
                that are not ``(n > 0, 4, 4)`` and finite, or a geometry name that
                :meth:`add_geometry` did not add.
        """
        Q = np.asarray(qs, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.robot.nq:
            raise InvalidInputError(
                f"Expected qs to have shape (T, {self.robot.nq}), got {Q.shape}"
            )
        if not np.all(np.isfinite(Q)):
            raise InvalidInputError("Expected a finite joint trajectory qs, got NaN/inf")
        if not dt > 0.0:
            raise InvalidInputError(f"Expected dt > 0 [s], got {dt}")
        moves = {
            k: _check_transforms(v, f"the transforms of {k!r}", 3)
            for k, v in (geometry or {}).items()
        }
        unknown = sorted(set(moves) - self._geometry)
        if unknown:
            raise InvalidInputError(
                f"Expected geometry added with add_geometry ({sorted(self._geometry)}), "
                f"got {unknown}"
            )
        if not self.enabled:
            return
        import meshcat.animation as ma
        import meshcat.geometry as g

        if swivel:
            self._ensure_swivel_objects()
        fps = max(1, int(round(1.0 / dt)))
        anim = ma.Animation(default_framerate=fps)
        extra = {k: np.asarray(v, dtype=float) for k, v in (frames or {}).items()}
        for name in extra:
            self.vis[_FRAMES][name].set_object(g.triad(0.1))
        for i, q in enumerate(Q):
            tr = self._transforms(q, swivel=swivel)
            for name, poses in extra.items():
                tr[f"{_FRAMES}/{name}"] = poses[min(i, len(poses) - 1)]
            for name, poses in moves.items():
                tr[f"{_GEOMETRY}/{name}"] = poses[min(i, len(poses) - 1)]
            with anim.at_frame(self.vis, i) as frame:
                for path, T in tr.items():
                    frame[path].set_transform(T)
            if i == 0:
                self._apply(tr)
        self.vis.set_animation(anim, play=play)

    def export_html(self, path: str | Path) -> Path | None:
        """Write the current scene (and animation) as one self-contained HTML file.

        Returns:
            The path written, or None when the viewer is disabled.

        Raises:
            InvalidInputError: ``path`` is a folder, or its folder cannot be made or written
                (checked before the scene is fetched).
            VisualizationError: The scene could not be fetched from the meshcat server.
        """
        if not self.enabled:
            return None
        p = make_output_file(path, "path")
        try:
            html = self.vis.static_html()
        except Exception as exc:
            raise VisualizationError(f"cannot export the meshcat scene: {exc}") from exc
        atomic_write_text(p, html)
        return p

    def close(self) -> None:
        """Stop the meshcat server started by this viewer."""
        if self.vis is not None:
            try:
                self.vis.window.server_proc.kill()
            except Exception:  # server not owned by us or already gone
                pass
            self.vis = None
            self.enabled = False

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
