"""Headless, deterministic numpy ray caster of the OP3 head camera.

Why a hand-written ray caster: the set-up must stay ``pip install`` only (no system GL, no EGL,
no display), the scene is a dozen primitives (the URDF's boxes, cylinders and spheres, the table,
one object), and numpy can intersect every pixel's ray with every primitive at once. Each
primitive is first tested against its bounding sphere, so only the rays that can hit it pay for
the exact test. Shading is Lambertian with one directional light, an ambient term and a hard
shadow of the robot and the object on the table. The same inputs give bit-identical images
(pure numpy float64, no threads, no randomness).

Measured with ``python benchmarks/op3_render.py`` (see docs/op3.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_int, check_range
from humanlike.exceptions import InvalidInputError
from humanlike.op3.paper import PAPER_RESOLUTION
from humanlike.op3.robot import CAMERA_HFOV, Op3Robot
from humanlike.op3.scene import TABLE_CENTER, TABLE_SIZE, PlacedObject

__all__ = ["Primitive", "HeadCamera", "Renderer", "MAX_IMAGE_SIDE"]

MAX_IMAGE_SIDE = 8192
"""The largest image height or width [px] the camera renders and a model is built for (the
paper's images are 360 x 640; a 99999 px side asked for terabytes before)."""

_H, _W = PAPER_RESOLUTION  # default image size [px]
_LIGHT = np.array([0.35, 0.25, 1.0]) / np.linalg.norm([0.35, 0.25, 1.0])
_AMBIENT = 0.35
_FLOOR_Z = -0.75  # floor below the table [m]
_TABLE_COLOR = np.array([0.80, 0.78, 0.72])


@dataclass
class Primitive:
    """One solid in the body frame.

    Attributes:
        kind: ``"box"``, ``"cylinder"`` (along its local z) or ``"sphere"``.
        center: Centre [m], shape ``(3,)``.
        rotation: body <- local rotation, shape ``(3, 3)``.
        size: Box half-extents ``(hx, hy, hz)``; cylinder ``(radius, half_length)``; sphere
            ``(radius,)`` [m].
        color: RGB in [0, 1], shape ``(3,)``.
        casts_shadow: Whether it shadows the table.
    """

    kind: str
    center: NDArray[np.float64]
    rotation: NDArray[np.float64]
    size: tuple[float, ...]
    color: NDArray[np.float64]
    casts_shadow: bool = True

    @property
    def bound_radius(self) -> float:
        """Radius of a sphere about ``center`` that contains the primitive [m]."""
        if self.kind == "box":
            return float(np.linalg.norm(self.size))
        if self.kind == "cylinder":
            return float(np.hypot(self.size[0], self.size[1]))
        return float(self.size[0])

    def intersect(self, o: NDArray, d: NDArray) -> tuple[NDArray, NDArray]:
        """Nearest positive hit of rays ``o + t d``.

        Args:
            o: Ray origins, shape ``(3,)`` or ``(n, 3)`` [m].
            d: Unit directions, shape ``(n, 3)``.

        Returns:
            ``(t, normal)``: distances [m], shape ``(n,)``, ``inf`` for a miss, and unit outward
            normals in the body frame, shape ``(n, 3)``.
        """
        ol = (o - self.center) @ self.rotation  # into the local frame
        dl = d @ self.rotation
        if ol.ndim == 1:
            ol = np.broadcast_to(ol, dl.shape)
        if self.kind == "sphere":
            t, nl = _sphere(ol, dl, self.size[0])
        elif self.kind == "box":
            t, nl = _box(ol, dl, np.asarray(self.size))
        else:
            t, nl = _cylinder(ol, dl, *self.size)
        return t, nl @ self.rotation.T


def _sphere(o: NDArray, d: NDArray, r: float) -> tuple[NDArray, NDArray]:
    b = np.einsum("ij,ij->i", o, d)
    c = np.einsum("ij,ij->i", o, o) - r * r
    disc = b * b - c
    hit = disc > 0
    t = np.full(len(d), np.inf)
    th = -b[hit] - np.sqrt(disc[hit])
    th[th <= 0] = np.inf
    t[hit] = th
    n = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    return t, n / r


def _box(o: NDArray, d: NDArray, half: NDArray) -> tuple[NDArray, NDArray]:
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / np.where(np.abs(d) < 1e-12, 1e-12, d)
        t1 = (-half - o) * inv
        t2 = (half - o) * inv
    tnear = np.minimum(t1, t2)
    tmin = tnear.max(axis=1)
    tmax = np.maximum(t1, t2).min(axis=1)
    hit = (tmax >= tmin) & (tmin > 0)  # rays starting inside the box do not see it
    t = np.where(hit, tmin, np.inf)
    axis = tnear.argmax(axis=1)
    n = np.zeros_like(d)
    rows = np.arange(len(d))
    n[rows, axis] = -np.sign(d[rows, axis])
    return t, n


def _cylinder(o: NDArray, d: NDArray, r: float, hl: float) -> tuple[NDArray, NDArray]:
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1]
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - r * r
    disc = b * b - a * c
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = (-b - np.sqrt(np.maximum(disc, 0.0))) / np.where(a > 1e-12, a, 1e-12)
    zs = o[:, 2] + ts * d[:, 2]
    side = (disc > 0) & (a > 1e-12) & (ts > 0) & (np.abs(zs) <= hl)
    t_side = np.where(side, ts, np.inf)
    t_cap = np.full(len(d), np.inf)
    ncap = np.zeros(len(d))
    for zc in (hl, -hl):
        with np.errstate(divide="ignore", invalid="ignore"):
            tc = (zc - o[:, 2]) / np.where(np.abs(d[:, 2]) > 1e-12, d[:, 2], 1e-12)
        px = o[:, 0] + tc * d[:, 0]
        py = o[:, 1] + tc * d[:, 1]
        ok = (tc > 0) & (px * px + py * py <= r * r) & (tc < t_cap)
        t_cap = np.where(ok, tc, t_cap)
        ncap = np.where(ok, np.sign(zc), ncap)
    t = np.minimum(t_side, t_cap)
    p = o + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    n = np.zeros_like(d)
    use_side = t_side <= t_cap
    n[:, 0] = np.where(use_side, p[:, 0] / r, 0.0)
    n[:, 1] = np.where(use_side, p[:, 1] / r, 0.0)
    n[:, 2] = np.where(use_side, 0.0, ncap)
    return t, n


class HeadCamera:
    """Pinhole model of the head camera (optical frame: z forward, x right, y down).

    Args:
        height: Image height [px] (the paper's by default), an integer in ``1..MAX_IMAGE_SIDE``.
        width: Image width [px] (the paper's by default), likewise.
        hfov: Horizontal field of view [rad]; the vertical one follows from the aspect ratio.

    Raises:
        InvalidInputError: A size that is not such an integer (20.7 was cut to 20 before) or
            a field of view outside (0, pi).
    """

    def __init__(self, height: int = _H, width: int = _W, hfov: float = CAMERA_HFOV) -> None:
        height = check_int(height, "height", 1, MAX_IMAGE_SIDE)
        width = check_int(width, "width", 1, MAX_IMAGE_SIDE)
        hfov = check_range(hfov, "hfov", 0.0, np.pi, "[rad]", lo_open=True, hi_open=True)
        self.height, self.width, self.hfov = height, width, hfov
        self.focal = 0.5 * self.width / np.tan(0.5 * self.hfov)  # [px]
        u = (np.arange(self.width) + 0.5 - 0.5 * self.width) / self.focal
        v = (np.arange(self.height) + 0.5 - 0.5 * self.height) / self.focal
        uu, vv = np.meshgrid(u, v)
        rays = np.stack([uu, vv, np.ones_like(uu)], axis=-1).reshape(-1, 3)
        self.rays = rays / np.linalg.norm(rays, axis=1, keepdims=True)  # (H*W, 3), camera frame

    def project(self, points: ArrayLike, pose: pin.SE3) -> NDArray[np.float64]:
        """Pixel coordinates ``(col, row)`` [px] of body-frame points, shape ``(n, 2)``.

        Args:
            points: Points in the body frame [m], shape ``(3,)`` or ``(n, 3)``.
            pose: The camera's optical frame in the body (:meth:`Op3Robot.camera_pose`).
        """
        p = (np.asarray(points, dtype=float).reshape(-1, 3) - pose.translation) @ pose.rotation
        return np.stack(
            [
                p[:, 0] / p[:, 2] * self.focal + 0.5 * self.width,
                p[:, 1] / p[:, 2] * self.focal + 0.5 * self.height,
            ],
            axis=1,
        )


class Renderer:
    """Renders head-camera RGB images of the OP3's arms, the table and one object.

    Args:
        robot: The OP3 model (its URDF visuals are the robot's primitives).
        height: Image height [px] (the paper: 360).
        width: Image width [px] (the paper: 640).
        shadows: Whether the robot and object cast a shadow on the table.

    Raises:
        InvalidInputError: ``robot`` is not an :class:`Op3Robot`, or a bad size
            (:class:`HeadCamera`).

    Example::

        r = Renderer(load_op3(), 360, 640)
        img = r.render(q, placed_object)      # uint8, shape (360, 640, 3)
    """

    def __init__(
        self, robot: Op3Robot, height: int = _H, width: int = _W, shadows: bool = True
    ) -> None:
        if not isinstance(robot, Op3Robot):
            raise InvalidInputError(
                f"Expected robot as an Op3Robot (humanlike.load_robot('op3')), got "
                f"{type(robot).__name__}"
            )
        self.robot = robot
        self.camera = HeadCamera(height, width)
        self.shadows = shadows
        self.geom = pin.buildGeomFromUrdf(
            robot.model, str(robot.urdf_path), pin.GeometryType.VISUAL
        )
        self.geom_data = pin.GeometryData(self.geom)
        # The head encloses the camera; it is never seen from inside.
        self._visible = [
            i for i, g in enumerate(self.geom.geometryObjects) if not g.name.startswith("head")
        ]

    def primitives(self, q: ArrayLike, obj: PlacedObject | None = None) -> list[Primitive]:
        """The solids of the scene for configuration ``q`` [rad], shape ``(8,)``: the table,
        the robot's visuals (the head's excepted) and ``obj`` if given.
        """
        qa = self.robot.check_q(q)
        if obj is not None and not isinstance(obj, PlacedObject):
            raise InvalidInputError(
                f"Expected obj as a PlacedObject (humanlike.op3.scene.place_object) or None, "
                f"got {type(obj).__name__}"
            )
        pin.framesForwardKinematics(self.robot.model, self.robot.data, qa)
        pin.updateGeometryPlacements(self.robot.model, self.robot.data, self.geom, self.geom_data)
        prims = [
            Primitive(
                "box",
                np.array(TABLE_CENTER),
                np.eye(3),
                tuple(0.5 * s for s in TABLE_SIZE),
                _TABLE_COLOR,
                False,
            )
        ]
        for i in self._visible:
            g = self.geom.geometryObjects[i]
            placement = self.geom_data.oMg[i]
            shape = g.geometry
            name = type(shape).__name__
            if name == "Box":
                kind, size = "box", tuple(float(x) for x in shape.halfSide)
            elif name == "Cylinder":
                kind, size = "cylinder", (float(shape.radius), float(shape.halfLength))
            elif name == "Sphere":
                kind, size = "sphere", (float(shape.radius),)
            else:  # pragma: no cover - the OP3 URDF has primitives only
                continue
            prims.append(
                Primitive(
                    kind,
                    np.array(placement.translation),
                    np.array(placement.rotation),
                    size,
                    np.array(g.meshColor[:3], dtype=float),
                )
            )
        if obj is not None:
            s = obj.spec
            if s.shape == "box":
                size = tuple(0.5 * x for x in s.size)
            elif s.shape == "cylinder":
                size = (s.size[0], 0.5 * s.size[1])
            else:
                size = (s.size[0],)
            prims.append(
                Primitive(
                    s.shape,
                    np.asarray(obj.center, dtype=float),
                    obj.rotation,
                    size,
                    np.asarray(s.color, dtype=float),
                )
            )
        return prims

    def render(self, q: ArrayLike, obj: PlacedObject | None = None) -> NDArray[np.uint8]:
        """Render the head-camera image for configuration ``q``.

        Args:
            q: OP3 configuration [rad], shape ``(8,)``.
            obj: The object on the table or in the hands, or None.

        Returns:
            RGB image, ``uint8``, shape ``(height, width, 3)``.

        Raises:
            InvalidInputError: ``q`` not 8 finite numbers, or ``obj`` not a PlacedObject.
        """
        qa = self.robot.check_q(q)
        pose = self.robot.camera_pose(qa)
        origin = np.array(pose.translation)
        dirs = self.camera.rays @ np.array(pose.rotation).T  # (n, 3) in the body frame
        n = len(dirs)
        t_best = np.full(n, np.inf)
        normal = np.zeros((n, 3))
        color = np.zeros((n, 3))
        prims = self.primitives(qa, obj)
        for p in prims:
            idx = _bound_hits(origin, dirs, p.center, p.bound_radius)
            if idx.size == 0:
                continue
            t, nrm = p.intersect(origin, dirs[idx])
            closer = t < t_best[idx]
            sel = idx[closer]
            t_best[sel] = t[closer]
            normal[sel] = nrm[closer]
            color[sel] = p.color
        hit = np.isfinite(t_best)
        shade = np.ones(n)
        shade[hit] = _AMBIENT + (1 - _AMBIENT) * np.clip(normal[hit] @ _LIGHT, 0.0, 1.0)
        # Table texture: faint 2 cm checker, so that the table plane is visible in the image.
        pts = origin + np.where(hit, t_best, 0.0)[:, None] * dirs
        table = hit & (np.all(color == _TABLE_COLOR, axis=1))
        checker = ((np.floor(pts[:, 0] / 0.02) + np.floor(pts[:, 1] / 0.02)) % 2) == 0
        shade[table & checker] *= 0.93
        if self.shadows:
            casters = [p for p in prims if p.casts_shadow]
            lit = np.nonzero(table)[0]
            for p in casters:
                if lit.size == 0:
                    break
                o = pts[lit] + 1e-6 * _LIGHT
                near = _bound_hits(o, _LIGHT, p.center, p.bound_radius)
                if near.size == 0:
                    continue
                ts, _ = p.intersect(o[near], np.broadcast_to(_LIGHT, (near.size, 3)).copy())
                blocked = near[np.isfinite(ts)]
                shade[lit[blocked]] = _AMBIENT
                lit = np.delete(lit, blocked)
        # Background: floor (grey) below the horizon, wall above.
        miss = ~hit
        floor = miss & (dirs[:, 2] < 0)
        color[floor] = (0.45, 0.45, 0.48)
        color[miss & ~floor] = (0.75, 0.78, 0.82)
        rgb = np.clip(color * shade[:, None], 0.0, 1.0)
        img = np.round(rgb * 255.0).astype(np.uint8)
        return img.reshape(self.camera.height, self.camera.width, 3)


def _bound_hits(o: NDArray, d: NDArray, c: NDArray, r: float) -> NDArray[np.intp]:
    """Indices of the rays ``o + t d`` that pass within ``r`` of ``c`` in front of ``o``.

    Either one origin ``(3,)`` and many directions ``(n, 3)``, or many origins ``(n, 3)`` and
    one direction ``(3,)``.
    """
    oc = c - o
    if oc.ndim == 1:
        b = d @ oc
        dist2 = oc @ oc - b * b
    else:
        b = oc @ d
        dist2 = np.einsum("ij,ij->i", oc, oc) - b * b
    return np.nonzero((dist2 <= r * r) & (b > -r))[0]
