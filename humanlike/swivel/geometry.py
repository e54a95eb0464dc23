"""The swivel angle psi of an arm from its shoulder, elbow and wrist centres.

Definition (after Kreutz-Delgado et al. 1992 and Shimizu et al. 2008): let S, E, W be the
shoulder, elbow and wrist centres [m] and ``u = (W - S) / |W - S|`` the shoulder-wrist axis. The
*reference plane* contains the axis and the reference vector ``v`` (default: gravity down,
``(0, 0, -1)`` in the frame of the points); the *arm plane* contains the axis and the elbow.
psi [rad] is the angle from the reference plane to the arm plane, positive by the right-hand rule
about ``u``. psi = 0 when the elbow hangs as low as it can for that wrist (the relaxed human
posture), psi = +-pi when it points straight up.

In closed form, with ``r = E - S``::

    psi = atan2( u . (v x r),  v . r - (u . v)(u . r) )

The value lies in (-pi, pi]. It is undefined in three cases, all detected (never a silent NaN):
the wrist on the shoulder (``|W - S| ~ 0``), the elbow on the shoulder-wrist line (arm fully
stretched or folded) and ``v`` parallel to ``u``. The documented policy is to raise
:class:`~humanlike.exceptions.DegenerateGeometryError` naming the offending samples, unless a
``fallback_reference`` is given, which then replaces ``v`` wherever ``v`` is (nearly) parallel to
``u``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_scalar, check_vector
from humanlike._jit import kernel
from humanlike.exceptions import (
    DegenerateGeometryError,
    InvalidInputError,
    UnreachablePoseError,
)

__all__ = [
    "DOWN",
    "SwivelGradient",
    "elbow_on_circle",
    "swivel_angle",
    "swivel_gradient",
    "swivel_gradient_conditioned",
    "swivel_gradient_kernel",
    "check_swivel_conditioning",
    "swivel_scalar",
]

DOWN = np.array([0.0, 0.0, -1.0])
"""Default reference vector: gravity down in a z-up frame."""

Point = Sequence[float] | NDArray[np.float64]
"""A trusted 3-vector: a float array of shape ``(3,)`` or a sequence of three floats."""

DEFAULT_TOL = 1e-6
"""Relative tolerance [-] below which the geometry counts as degenerate."""


def _as_reference(name: str, v: ArrayLike | None, n: int | None) -> NDArray[np.float64]:
    """A unit reference vector (3,), or (n, 3) when there are ``n`` samples."""
    if v is None:
        return DOWN
    a = check_vector(v, 3, name, batch=n is not None)
    if a.ndim == 2 and a.shape[0] != n:
        raise InvalidInputError(
            f"Expected {name} to have shape (3,) or ({n}, 3) (one per sample), got shape {a.shape}"
        )
    norm = np.linalg.norm(a, axis=-1, keepdims=True)
    if np.any(norm < 1e-12):
        raise InvalidInputError(f"Expected {name} to be a non-zero vector, got {a}")
    return a / norm


def _components(s, e, w, v):
    a = w - s
    r = e - s
    la = np.linalg.norm(a, axis=-1)
    u = a / np.maximum(la, 1e-300)[..., None]
    y = np.sum(u * np.cross(v, r), axis=-1)
    x = np.sum(v * r, axis=-1) - np.sum(u * v, axis=-1) * np.sum(u * r, axis=-1)
    return a, r, la, u, x, y


def _check(la, u, r, v, fallback, tol, scale):
    """Return a boolean mask of samples whose reference is parallel to u; raise otherwise."""
    la = np.atleast_1d(la)
    if np.any(la < tol * scale):
        idx = np.flatnonzero(la < tol * scale)
        raise DegenerateGeometryError(
            f"swivel angle undefined: wrist on the shoulder (|W - S| < {tol * scale:.3g} m) at "
            f"sample(s) {idx[:10].tolist()}; expected distinct shoulder and wrist centres"
        )
    u2 = np.atleast_2d(u)
    r2 = np.atleast_2d(r)
    rperp = np.linalg.norm(np.cross(u2, r2), axis=-1)
    if np.any(rperp < tol * scale):
        idx = np.flatnonzero(rperp < tol * scale)
        raise DegenerateGeometryError(
            "swivel angle undefined: elbow on the shoulder-wrist line (arm fully stretched or "
            f"folded) at sample(s) {idx[:10].tolist()}; the arm plane needs a bent elbow"
        )
    vperp = np.linalg.norm(np.cross(u2, np.atleast_2d(v)), axis=-1)
    par = vperp < np.sqrt(tol)
    if np.any(par) and fallback is None:
        idx = np.flatnonzero(par)
        raise DegenerateGeometryError(
            "swivel angle undefined: reference vector parallel to the shoulder-wrist axis at "
            f"sample(s) {idx[:10].tolist()}; pass fallback_reference=... (a vector not parallel "
            "to the arm there) or choose another reference"
        )
    return par


def swivel_angle(
    shoulder: ArrayLike,
    elbow: ArrayLike,
    wrist: ArrayLike,
    reference: ArrayLike | None = None,
    *,
    fallback_reference: ArrayLike | None = None,
    tol: float = DEFAULT_TOL,
) -> NDArray[np.float64] | float:
    """Swivel angle psi of the elbow about the shoulder-wrist axis.

    Args:
        shoulder: Shoulder centre S [m], shape ``(3,)`` or ``(n, 3)``.
        elbow: Elbow centre E [m], same shape.
        wrist: Wrist centre W [m], same shape.
        reference: Reference vector v defining psi = 0, shape ``(3,)`` (or ``(n, 3)``), in the
            frame of the points; default gravity down ``(0, 0, -1)`` (z-up frame). Its length does
            not matter.
        fallback_reference: Used instead of ``reference`` for the samples where ``reference`` is
            parallel to the shoulder-wrist axis; without it such samples raise.
        tol: Relative degeneracy tolerance [-], scaled by the arm's size.

    Returns:
        psi [rad] in (-pi, pi]: a float for one triple, an array of shape ``(n,)`` otherwise.

    Raises:
        InvalidInputError: Wrong shapes or non-finite values.
        DegenerateGeometryError: psi is undefined for some sample (see module docstring).
    """
    s = check_vector(shoulder, 3, "shoulder", "[m]", batch=True)
    e = check_vector(elbow, 3, "elbow", "[m]", batch=True)
    w = check_vector(wrist, 3, "wrist", "[m]", batch=True)
    if not (s.shape == e.shape == w.shape):
        raise InvalidInputError(
            "Expected shoulder, elbow and wrist to have equal shapes (3,) or (n, 3), got "
            f"{s.shape}, {e.shape}, {w.shape}"
        )
    n = s.shape[0] if s.ndim == 2 else None
    v = _as_reference("reference", reference, n)
    a, r, la, u, x, y = _components(s, e, w, v)
    scale = max(float(np.max(np.linalg.norm(r, axis=-1))), 1e-3)
    par = _check(la, u, r, v, fallback_reference, tol, scale)
    if np.any(par):
        vf = _as_reference("fallback_reference", fallback_reference, n)
        _, _, _, _, xf, yf = _components(s, e, w, vf)
        if s.ndim == 1:
            x, y = xf, yf
        else:
            x = np.where(par, xf, x)
            y = np.where(par, yf, y)
    psi = np.arctan2(y, x)
    psi = np.where(psi <= -np.pi, np.pi, psi)
    return float(psi) if psi.ndim == 0 else psi


class SwivelGradient(NamedTuple):
    """psi and its gradient with respect to the three centres (each shape ``(3,)``, [rad/m])."""

    psi: float
    d_shoulder: NDArray[np.float64]
    d_elbow: NDArray[np.float64]
    d_wrist: NDArray[np.float64]


def swivel_gradient(
    shoulder: NDArray[np.float64],
    elbow: NDArray[np.float64],
    wrist: NDArray[np.float64],
    reference: NDArray[np.float64] = DOWN,
    tol: float = DEFAULT_TOL,
) -> SwivelGradient:
    """Psi of one point triple and its analytic gradient with respect to S, E and W.

    Inputs are trusted (shape ``(3,)`` float arrays, unit ``reference``). With ``X, Y`` the
    cosine and sine terms of :func:`swivel_angle`, ``d psi = (X dY - Y dX) / (X^2 + Y^2)`` where
    ``dY/dr = u x v``, ``dX/dr = v - (u.v) u``, ``dY/du = v x r``, ``dX/du = -(u.r) v - (u.v) r``
    and ``du/dW = (I - u u^T) / |W - S|``; ``d psi / dS = -(d psi/dE + d psi/dW)``.

    Raises:
        DegenerateGeometryError: ``X^2 + Y^2`` vanishes (psi undefined).
    """
    d_elbow, d_wrist = np.empty(3), np.empty(3)
    psi, cond = swivel_gradient_kernel(shoulder, elbow, wrist, reference, d_elbow, d_wrist)
    check_swivel_conditioning(cond, tol)
    return SwivelGradient(float(psi), -(d_elbow + d_wrist), d_elbow, d_wrist)


def check_swivel_conditioning(conditioning: float, tol: float = DEFAULT_TOL) -> None:
    """Raise where psi is undefined: ``conditioning`` (of :func:`swivel_gradient_kernel`) <= tol.

    Raises:
        DegenerateGeometryError: Elbow on the shoulder-wrist axis, wrist on the shoulder, or
            reference parallel to the axis (psi and its Jacobian do not exist there).
    """
    if not conditioning > tol:
        raise DegenerateGeometryError(
            "swivel angle undefined at this configuration (elbow on the shoulder-wrist axis, "
            "wrist on the shoulder, or reference parallel to the axis); its Jacobian does not "
            "exist here"
        )


@kernel
def swivel_gradient_kernel(shoulder, elbow, wrist, reference, d_elbow, d_wrist):
    """Kernel of :func:`swivel_gradient_conditioned` on float64 arrays ``(3,)``.

    Writes dpsi/dE into ``d_elbow`` and dpsi/dW into ``d_wrist`` (both ``(3,)``) and returns
    ``(psi, conditioning)``; psi, the gradients and the conditioning are 0 where psi is undefined.
    """
    sx, sy, sz = shoulder[0], shoulder[1], shoulder[2]
    vx, vy, vz = reference[0], reference[1], reference[2]
    ax, ay, az = wrist[0] - sx, wrist[1] - sy, wrist[2] - sz
    rx, ry, rz = elbow[0] - sx, elbow[1] - sy, elbow[2] - sz
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lr = math.sqrt(rx * rx + ry * ry + rz * rz)
    for i in range(3):
        d_elbow[i] = 0.0
        d_wrist[i] = 0.0
    if la < 1e-12 or lr < 1e-12:
        return 0.0, 0.0
    ux, uy, uz = ax / la, ay / la, az / la
    uv = ux * vx + uy * vy + uz * vz
    ur = ux * rx + uy * ry + uz * rz
    cond = min(math.sqrt(max(0.0, 1.0 - (ur / lr) ** 2)), math.sqrt(max(0.0, 1.0 - uv * uv)))
    # v x r
    cx, cy, cz = vy * rz - vz * ry, vz * rx - vx * rz, vx * ry - vy * rx
    y = ux * cx + uy * cy + uz * cz
    x = vx * rx + vy * ry + vz * rz - uv * ur
    den = x * x + y * y
    if den <= 1e-300 or cond == 0.0:
        return 0.0, 0.0
    # u x v
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    d_elbow[0] = (x * nx - y * (vx - uv * ux)) / den
    d_elbow[1] = (x * ny - y * (vy - uv * uy)) / den
    d_elbow[2] = (x * nz - y * (vz - uv * uz)) / den
    hx = (x * cx + y * (ur * vx + uv * rx)) / den
    hy = (x * cy + y * (ur * vy + uv * ry)) / den
    hz = (x * cz + y * (ur * vz + uv * rz)) / den
    uh = ux * hx + uy * hy + uz * hz
    d_wrist[0] = (hx - ux * uh) / la
    d_wrist[1] = (hy - uy * uh) / la
    d_wrist[2] = (hz - uz * uh) / la
    psi = math.atan2(y, x)
    if psi <= -math.pi:
        psi = math.pi
    return psi, cond


def swivel_gradient_conditioned(
    shoulder: Point,
    elbow: Point,
    wrist: Point,
    reference: Point = DOWN,
) -> tuple[float, tuple[float, float, float], tuple[float, float, float], float]:
    """``(psi, d psi/dE, d psi/dW, conditioning)``, never raising: for controllers that switch
    the swivel task off where psi is ill-conditioned.

    ``conditioning = min(sin angle(u, r), sin angle(u, v))`` [-] is 0 where psi is undefined
    (elbow on the shoulder-wrist line, reference parallel to it, wrist on the shoulder), and the
    returned psi and gradients are then 0. Inputs are trusted 3-sequences (float arrays or
    lists); ``reference`` is a unit vector. The control loop calls
    :func:`swivel_gradient_kernel` directly.
    """
    gE, gW = np.empty(3), np.empty(3)
    psi, cond = swivel_gradient_kernel(
        np.asarray(shoulder, dtype=np.float64),
        np.asarray(elbow, dtype=np.float64),
        np.asarray(wrist, dtype=np.float64),
        np.asarray(reference, dtype=np.float64),
        gE,
        gW,
    )
    a0, a1, a2 = gE.tolist()
    b0, b1, b2 = gW.tolist()
    return float(psi), (a0, a1, a2), (b0, b1, b2), float(cond)


def swivel_scalar(
    shoulder: NDArray[np.float64],
    elbow: NDArray[np.float64],
    wrist: NDArray[np.float64],
    reference: NDArray[np.float64] = DOWN,
    tol: float = DEFAULT_TOL,
) -> float:
    """Psi [rad] of one trusted point triple, in scalar arithmetic (the fast path of
    ``SRSArm.swivel``); same definition and degeneracy errors as :func:`swivel_angle`.
    """
    sx, sy, sz = shoulder.tolist()
    ex, ey, ez = elbow.tolist()
    wx, wy, wz = wrist.tolist()
    vx, vy, vz = reference.tolist()
    ax, ay, az = wx - sx, wy - sy, wz - sz
    rx, ry, rz = ex - sx, ey - sy, ez - sz
    la = math.sqrt(ax * ax + ay * ay + az * az)
    rr = math.sqrt(rx * rx + ry * ry + rz * rz)
    scale = max(rr, 1e-3)
    if la < tol * scale:
        raise DegenerateGeometryError(
            "swivel angle undefined: wrist on the shoulder; expected distinct shoulder and wrist"
        )
    ux, uy, uz = ax / la, ay / la, az / la
    # |u x r| and |u x v| for the degeneracy tests
    px, py, pz = uy * rz - uz * ry, uz * rx - ux * rz, ux * ry - uy * rx
    if math.sqrt(px * px + py * py + pz * pz) < tol * scale:
        raise DegenerateGeometryError(
            "swivel angle undefined: elbow on the shoulder-wrist line (arm fully stretched or "
            "folded); the arm plane needs a bent elbow"
        )
    qx, qy, qz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    if math.sqrt(qx * qx + qy * qy + qz * qz) < math.sqrt(tol):
        raise DegenerateGeometryError(
            "swivel angle undefined: reference vector parallel to the shoulder-wrist axis; "
            "choose another reference"
        )
    uv = ux * vx + uy * vy + uz * vz
    ur = ux * rx + uy * ry + uz * rz
    y = ux * (vy * rz - vz * ry) + uy * (vz * rx - vx * rz) + uz * (vx * ry - vy * rx)
    x = vx * rx + vy * ry + vz * rz - uv * ur
    psi = math.atan2(y, x)
    return math.pi if psi <= -math.pi else psi


def elbow_on_circle(
    shoulder: ArrayLike,
    wrist: ArrayLike,
    upper_arm: float,
    forearm: float,
    psi: ArrayLike,
    reference: ArrayLike | None = None,
) -> NDArray[np.float64]:
    """Elbow centre [m] for a swivel angle psi, given the shoulder and wrist centres.

    The elbow lies on the circle of points at ``upper_arm`` from S and ``forearm`` from W; psi
    selects the point on it (same convention as :func:`swivel_angle`).

    Args:
        shoulder: S [m], shape ``(3,)``.
        wrist: W [m], shape ``(3,)``.
        upper_arm: |E - S| [m].
        forearm: |W - E| [m].
        psi: Swivel angle(s) [rad], scalar or shape ``(k,)``.
        reference: Reference vector, default gravity down.

    Returns:
        Elbow centre(s) [m], shape ``(3,)`` or ``(k, 3)``.

    Raises:
        InvalidInputError: Wrong shapes or non-finite values.
        UnreachablePoseError: |W - S| is outside ``[|L1 - L2|, L1 + L2]``.
        DegenerateGeometryError: The reference is parallel to the shoulder-wrist axis.
    """
    s = check_vector(shoulder, 3, "shoulder", "[m]")
    w = check_vector(wrist, 3, "wrist", "[m]")
    v = _as_reference("reference", reference, None)
    a = w - s
    d = float(np.linalg.norm(a))
    if not (abs(upper_arm - forearm) < d < upper_arm + forearm):
        raise UnreachablePoseError(
            f"shoulder-wrist distance {d:.4f} m is outside the reachable range "
            f"({abs(upper_arm - forearm):.4f}, {upper_arm + forearm:.4f}) m"
        )
    u = a / d
    along = (upper_arm**2 - forearm**2 + d**2) / (2.0 * d)
    radius = np.sqrt(max(upper_arm**2 - along**2, 0.0))
    e1 = v - (v @ u) * u
    n1 = np.linalg.norm(e1)
    if n1 < 1e-9:
        raise DegenerateGeometryError("reference vector parallel to the shoulder-wrist axis")
    e1 /= n1
    e2 = np.cross(u, e1)
    p = (
        check_scalar(psi, "psi", "[rad]")
        if np.ndim(psi) == 0
        else check_vector(psi, None, "psi", "[rad]")
    )
    c = s + along * u
    return c + radius * (np.cos(p)[..., None] * e1 + np.sin(p)[..., None] * e2)
