"""A Kinect-like depth camera on the robot, rendered by a compiled 2.5-D column ray caster.

**Sensing** (seeds/002: a Kinect on a TurtleBot, effective range 0.8-4 m, depth maps downsampled
to 160 x 120). :class:`DepthCamera` defaults: 160 x 120 pixels, the Kinect v1 data sheet's field
of view 57 deg x 43 deg, an ideal pinhole looking straight ahead (optical axis level with the
floor) at ``mount_height`` 0.40 m above the floor (an assumption: the paper gives no height),
depth measured along the optical axis (z-depth, as the Kinect reports it). The image is
:meth:`DepthCamera.render`:

1. the exact z-depth of every pixel (:meth:`DepthCamera.exact_depth`);
2. pixels nearer than ``min_range`` or farther than ``max_range`` are **missing**, value 0 (the
   Kinect's "no reading"): floor beyond 4 m, the ceiling, open corridor ends, and the floor just
   in front of the robot (closer than 0.8 m);
3. axial Gaussian noise of the Kinect v1 model of Nguyen, Izadi and Lovell (3DIMPVT 2012),
   ``sigma(z) = 0.0012 + 0.0019 (z - 0.4)^2`` [m] (about 2.6 cm at 4 m);
4. a random ``dropout`` fraction of the remaining pixels missing too (specular and
   low-reflectance spots).

The image is float32, shape ``(height, width)``, metres, 0 for missing; row 0 is the top, column
0 the left of the image (the robot's left). Noise and dropout are drawn in the compiled pass by
a splitmix64 generator seeded from the ``rng`` passed in (normals by Marsaglia's polar method,
dropouts as geometric gaps between them), so a seeded generator makes every image reproducible.

**Renderer.** The world is planar with vertical prisms (:mod:`~humanlike.nav.world`), so each
image column is one horizontal ray: the kernel intersects it once with every solid's footprint
(an interval ``[t_in, t_out]`` of horizontal distance), keeps the nearest floor-to-ceiling wall,
and then for each pixel of the column finds the first solid whose height range the pixel's
3-D ray crosses inside its interval (through a side face, or the top/bottom face when looking
down on or up at it), or the floor or ceiling plane. Solids farther than the range are culled
per frame by a bounding circle. :func:`exact_depth_reference` is the slow independent reference
(full 3-D slab and quadratic intersection of every pixel's ray with every solid, in NumPy) that
the tests hold the kernel to. Measured with ``python benchmarks/nav_render.py`` (docs/nav.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_vector
from humanlike._jit import kernel
from humanlike.exceptions import InvalidInputError
from humanlike.nav.exceptions import DepthImageError
from humanlike.nav.world import World

__all__ = ["DepthCamera", "exact_depth_reference", "check_depth_image"]


@kernel
def _cast(
    obs, px, py, pz, yaw, xn, yn, t_cap, max_range, ceiling, out
):  # pragma: no cover - compiled
    n = obs.shape[0]
    H = out.shape[0]
    W = out.shape[1]
    cand = np.empty(n, np.int64)
    m = 0
    for k in range(n):
        br = obs[k, 3] if obs[k, 0] == 1.0 else math.hypot(obs[k, 3], obs[k, 4])
        if math.hypot(obs[k, 1] - px, obs[k, 2] - py) - br < t_cap:
            cand[m] = k
            m += 1
    tin = np.empty(m)
    tout = np.empty(m)
    z0s = np.empty(m)
    z1s = np.empty(m)
    c, s = math.cos(yaw), math.sin(yaw)
    for u in range(W):
        f = math.sqrt(1.0 + xn[u] * xn[u])
        dx = (c - xn[u] * s) / f
        dy = (s + xn[u] * c) / f
        twall = t_cap
        h = 0
        for q in range(m):
            k = cand[q]
            ox, oy = px - obs[k, 1], py - obs[k, 2]
            if obs[k, 0] == 0.0:
                ck, sk = math.cos(obs[k, 5]), math.sin(obs[k, 5])
                lox, loy = ck * ox + sk * oy, -sk * ox + ck * oy
                ldx, ldy = ck * dx + sk * dy, -sk * dx + ck * dy
                a, b = -1e30, 1e30
                hit = True
                for axis in range(2):
                    o = lox if axis == 0 else loy
                    d = ldx if axis == 0 else ldy
                    half = obs[k, 3] if axis == 0 else obs[k, 4]
                    if abs(d) < 1e-12:
                        if abs(o) > half:
                            hit = False
                    else:
                        t1 = (-half - o) / d
                        t2 = (half - o) / d
                        if t1 > t2:
                            t1, t2 = t2, t1
                        a = max(a, t1)
                        b = min(b, t2)
                if not hit or a > b:
                    continue
            else:
                bb = ox * dx + oy * dy
                cc = ox * ox + oy * oy - obs[k, 3] * obs[k, 3]
                disc = bb * bb - cc
                if disc < 0.0:
                    continue
                sq = math.sqrt(disc)
                a, b = -bb - sq, -bb + sq
            if b <= 0.0 or a >= twall:
                continue
            a = max(a, 0.0)
            if obs[k, 6] <= 0.0 and obs[k, 7] >= ceiling:
                twall = a
                continue
            tin[h] = a
            tout[h] = b
            z0s[h] = obs[k, 6]
            z1s[h] = obs[k, 7]
            h += 1
        for v in range(H):
            kz = yn[v] / f  # height gained per metre of horizontal distance
            best = twall
            if kz < 0.0:
                best = min(best, -pz / kz)
            elif kz > 0.0:
                best = min(best, (ceiling - pz) / kz)
            for i in range(h):
                if tin[i] >= best:
                    continue
                if kz == 0.0:
                    if z0s[i] <= pz <= z1s[i]:
                        best = tin[i]
                    continue
                ta = (z0s[i] - pz) / kz
                tb = (z1s[i] - pz) / kz
                lo, hi = min(ta, tb), max(ta, tb)
                enter = max(tin[i], lo)
                if enter <= min(tout[i], hi) and enter < best:
                    best = enter
            d = best / f
            out[v, u] = d if best < t_cap and d <= max_range else np.inf


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_MIX1 = np.uint64(0xBF58476D1CE4E5B9)
_MIX2 = np.uint64(0x94D049BB133111EB)


@kernel
def _uniform(state):  # pragma: no cover - compiled
    """A uniform in [0, 1) from splitmix64 (Steele, Lea and Flood 2014); ``state`` uint64 (1,)."""
    state[0] += _GOLDEN
    x = state[0]
    x = (x ^ (x >> np.uint64(30))) * _MIX1
    x = (x ^ (x >> np.uint64(27))) * _MIX2
    x ^= x >> np.uint64(31)
    return float(x >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@kernel
def _gap(state, p):  # pragma: no cover - compiled
    """Valid pixels before the next dropout: geometric with success probability ``p``."""
    return int(math.log(1.0 - _uniform(state)) / math.log(1.0 - p))


@kernel
def _sense(exact, lo, hi, noise, dropout, seed, out):  # pragma: no cover - compiled
    """Range cut, axial noise (Marsaglia's polar normals) and dropout in one pass."""
    state = np.empty(1, np.uint64)
    state[0] = np.uint64(seed) * _GOLDEN + np.uint64(1)
    H, W = exact.shape
    nxt = _gap(state, dropout) if dropout > 0.0 else -1
    spare = 0.0
    have = False
    for v in range(H):
        for u in range(W):
            z = exact[v, u]
            if not (lo <= z <= hi):
                out[v, u] = 0.0
                continue
            if nxt == 0:
                nxt = _gap(state, dropout)
                out[v, u] = 0.0
                continue
            nxt -= 1
            if noise > 0.0:
                if have:
                    g = spare
                    have = False
                else:
                    r = 2.0
                    x1 = 0.0
                    x2 = 0.0
                    while r >= 1.0 or r == 0.0:
                        x1 = 2.0 * _uniform(state) - 1.0
                        x2 = 2.0 * _uniform(state) - 1.0
                        r = x1 * x1 + x2 * x2
                    f = math.sqrt(-2.0 * math.log(r) / r)
                    g = x1 * f
                    spare = x2 * f
                    have = True
                d = z - 0.4
                z += noise * (0.0012 + 0.0019 * d * d) * g
            out[v, u] = z


@dataclass(frozen=True)
class DepthCamera:
    """Kinect-like depth camera (defaults: the module docstring).

    Attributes:
        width: Image width [px].
        height: Image height [px].
        hfov: Horizontal field of view [rad] (Kinect v1: 57 deg).
        vfov: Vertical field of view [rad] (Kinect v1: 43 deg).
        min_range: Nearest valid depth [m] (paper: 0.8 m).
        max_range: Farthest valid depth [m] (paper: 4 m).
        mount_height: Optical centre above the floor [m].
        noise: Scale of the Kinect axial-noise model (0: exact depths).
        dropout: Fraction of valid pixels randomly missing.
    """

    width: int = 160
    height: int = 120
    hfov: float = math.radians(57.0)
    vfov: float = math.radians(43.0)
    min_range: float = 0.8
    max_range: float = 4.0
    mount_height: float = 0.40
    noise: float = 1.0
    dropout: float = 0.01

    def __post_init__(self) -> None:
        if not (isinstance(self.width, int) and isinstance(self.height, int)):
            raise InvalidInputError(
                f"Expected integer width and height [px], got {self.width!r}, {self.height!r}"
            )
        if self.width < 2 or self.height < 2:
            raise InvalidInputError(
                f"Expected an image of at least 2 x 2 px, got {self.width} x {self.height}"
            )
        if not (0.0 < self.hfov < math.pi and 0.0 < self.vfov < math.pi):
            raise InvalidInputError(
                f"Expected fields of view in (0, pi) [rad], got {self.hfov}, {self.vfov}"
            )
        if not (0.0 <= self.min_range < self.max_range):
            raise InvalidInputError(
                f"Expected 0 <= min_range < max_range [m], got {self.min_range}, {self.max_range}"
            )
        if not (self.noise >= 0.0 and 0.0 <= self.dropout < 1.0 and self.mount_height > 0.0):
            raise InvalidInputError(
                "Expected noise >= 0, dropout in [0, 1) and mount_height > 0 [m], got "
                f"{self.noise}, {self.dropout}, {self.mount_height}"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """Image shape ``(height, width)`` [px]."""
        return (self.height, self.width)

    def rays(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Normalised image coordinates: ``xn`` per column (left > 0), ``yn`` per row (up > 0)."""
        fx = (self.width / 2.0) / math.tan(self.hfov / 2.0)
        fy = (self.height / 2.0) / math.tan(self.vfov / 2.0)
        xn = (self.width / 2.0 - (np.arange(self.width) + 0.5)) / fx
        yn = (self.height / 2.0 - (np.arange(self.height) + 0.5)) / fy
        return xn.astype(np.float64), yn.astype(np.float64)

    def _t_cap(self, xn: NDArray) -> float:
        return float(self.max_range * math.sqrt(1.0 + float(np.max(xn**2))) * 1.001 + 1e-3)

    def exact_depth(self, world: World, pose: ArrayLike) -> NDArray[np.float64]:
        """Exact z-depth [m] of every pixel, ``inf`` where nothing lies within ``max_range``.

        The depth limit is on the z-depth itself (<= ``max_range``); solids beyond it are
        culled by a bounding circle of the horizontal reach.

        Args:
            world: The world.
            pose: Robot pose ``(x [m], y [m], yaw [rad])``; the camera sits above its centre.

        Returns:
            Depths, float64, shape ``(height, width)``.
        """
        p = check_vector(pose, 3, "pose", "[m, m, rad]")
        xn, yn = self.rays()
        out = np.empty(self.shape)
        _cast(
            world.obstacles,
            float(p[0]),
            float(p[1]),
            float(self.mount_height),
            float(p[2]),
            xn,
            yn,
            self._t_cap(xn),
            float(self.max_range),
            float(world.ceiling),
            out,
        )
        return out

    def sense(
        self, exact: NDArray[np.float64], rng: np.random.Generator | None
    ) -> NDArray[np.float32]:
        """The camera's reading of exact depths: range cut, noise, dropout (module docstring).

        Args:
            exact: Exact depths [m], shape ``(height, width)``.
            rng: Generator for noise and dropout; None gives the noise-free, dropout-free image.

        Returns:
            Depth image [m], float32, 0 for missing pixels.
        """
        out = np.empty(exact.shape, dtype=np.float32)
        if rng is None:
            _sense(exact, self.min_range, self.max_range, 0.0, 0.0, 0, out)
        else:
            seed = int(rng.integers(0, 2**31 - 1))
            _sense(exact, self.min_range, self.max_range, self.noise, self.dropout, seed, out)
        return out

    def render(
        self, world: World, pose: ArrayLike, rng: np.random.Generator | None = None
    ) -> NDArray[np.float32]:
        """The depth image seen from ``pose`` (exact depth, then :meth:`sense`).

        Args:
            world: The world.
            pose: Robot pose ``(x [m], y [m], yaw [rad])``.
            rng: Generator for noise and dropout (None: noise-free).

        Returns:
            Depth image [m], float32, shape ``(height, width)``, 0 for missing pixels.
        """
        return self.sense(self.exact_depth(world, pose), rng)


def exact_depth_reference(
    camera: DepthCamera, world: World, pose: ArrayLike
) -> NDArray[np.float64]:
    """Slow reference of :meth:`DepthCamera.exact_depth`: full 3-D ray casting in NumPy.

    Every pixel's ray ``o + s d`` (``d = forward + xn left + yn up``, so ``s`` is the z-depth) is
    intersected with every solid as a 3-D box (slab test in its frame) or finite cylinder
    (quadratic and z slab), and with the floor and ceiling planes.
    """
    p = check_vector(pose, 3, "pose", "[m, m, rad]")
    xn, yn = camera.rays()
    X, Y = np.meshgrid(xn, yn)  # (H, W)
    c, s = math.cos(p[2]), math.sin(p[2])
    d = np.stack([c - X * s, s + X * c, Y], axis=-1).reshape(-1, 3)
    o = np.array([p[0], p[1], camera.mount_height])
    best = np.full(len(d), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for plane in (0.0, world.ceiling):
            t = (plane - o[2]) / d[:, 2]
            best = np.where((t > 0) & (t < best), t, best)
        for row in world.obstacles:
            kind, cx, cy, a, b, yaw, z0, z1 = row
            rel = o - np.array([cx, cy, 0.0])
            lo = np.full(len(d), -np.inf)
            hi = np.full(len(d), np.inf)
            if kind == 0:
                ck, sk = math.cos(yaw), math.sin(yaw)
                R = np.array([[ck, sk, 0.0], [-sk, ck, 0.0], [0.0, 0.0, 1.0]])  # world -> local
                ol, dl = R @ rel, d @ R.T
                bounds = ((-a, a), (-b, b), (z0, z1))
                for ax in range(3):
                    t1 = (bounds[ax][0] - ol[ax]) / dl[:, ax]
                    t2 = (bounds[ax][1] - ol[ax]) / dl[:, ax]
                    par = dl[:, ax] == 0.0
                    inside = (bounds[ax][0] <= ol[ax]) & (ol[ax] <= bounds[ax][1])
                    t1 = np.where(par, -np.inf if inside else np.inf, t1)
                    t2 = np.where(par, np.inf if inside else -np.inf, t2)
                    lo = np.maximum(lo, np.minimum(t1, t2))
                    hi = np.minimum(hi, np.maximum(t1, t2))
            else:
                A = d[:, 0] ** 2 + d[:, 1] ** 2
                B = 2.0 * (rel[0] * d[:, 0] + rel[1] * d[:, 1])
                C = rel[0] ** 2 + rel[1] ** 2 - a * a
                disc = B * B - 4.0 * A * C
                sq = np.sqrt(np.maximum(disc, 0.0))
                lo = np.where(disc >= 0, (-B - sq) / (2.0 * A), np.inf)
                hi = np.where(disc >= 0, (-B + sq) / (2.0 * A), -np.inf)
                t1, t2 = (z0 - o[2]) / d[:, 2], (z1 - o[2]) / d[:, 2]
                par = d[:, 2] == 0.0
                inside = z0 <= o[2] <= z1
                t1 = np.where(par, -np.inf if inside else np.inf, t1)
                t2 = np.where(par, np.inf if inside else -np.inf, t2)
                lo = np.maximum(lo, np.minimum(t1, t2))
                hi = np.minimum(hi, np.maximum(t1, t2))
            enter = np.maximum(lo, 0.0)
            ok = (enter <= hi) & (hi > 0)
            best = np.where(ok & (enter < best), enter, best)
    best = best.reshape(camera.shape)
    return np.where(best <= camera.max_range, best, np.inf)


def check_depth_image(
    img: object, shape: tuple[int, int] = (120, 160), batch: bool = False, unit: str = "[m]"
):
    """Validate a depth image (or, with ``batch``, a stack of them) at the public boundary.

    Args:
        img: Depth image [m], shape ``shape`` (or ``(n, *shape)`` / ``(n, 1, *shape)``).
        shape: Expected ``(height, width)`` [px].
        batch: Accept a batch.
        unit: The unit the messages name (``"[m]"``; the scaled network input names its scale).

    Returns:
        The image(s) as float32.

    Raises:
        DepthImageError: ``Expected a depth image of shape (120, 160) [m], got shape (...)``,
            ``... to be finite ..., got NaN/inf`` (missing pixels are 0, never NaN), or
            ``Expected depths >= 0 [m] ...``.
    """
    a = np.asarray(img)
    if a.dtype.kind not in "fiu":
        raise DepthImageError(f"Expected a numeric depth image {unit}, got dtype {a.dtype}")
    want = f"(n, {shape[0]}, {shape[1]})" if batch else f"{shape}"
    ok = a.shape[-2:] == tuple(shape) and (
        a.ndim == 2 and not batch or batch and (a.ndim == 3 or a.ndim == 4 and a.shape[1] == 1)
    )
    if not ok:
        raise DepthImageError(f"Expected a depth image of shape {want} {unit}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise DepthImageError(
            f"Expected a finite depth image {unit} (missing pixels are 0), got NaN/inf at "
            f"{int(np.count_nonzero(~np.isfinite(a)))} pixel(s)"
        )
    if a.size and a.min() < 0:
        raise DepthImageError(
            f"Expected depths >= 0 {unit} (missing pixels are 0), got "
            f"{int(np.count_nonzero(a < 0))} negative pixel(s), the least {float(a.min()):.3g}"
        )
    return a.astype(np.float32, copy=False)
