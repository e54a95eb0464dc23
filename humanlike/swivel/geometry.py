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

The value lies in (-pi, pi]. It is undefined in three cases, all detected (never a silent NaN),
by one rule (:func:`degeneracy_code`) that every path applies alike: the NumPy
:func:`swivel_angle`, the compiled scalar :func:`swivel_code_kernel` (``swivel_scalar``,
``SRSArm.swivel``) and the compiled gradient :func:`swivel_gradient_kernel` (``swivel_gradient``,
``swivel_jacobian``, the control loop). With ``L = max(|E - S|, 1 mm)`` and ``tol`` (default
:data:`DEFAULT_TOL`, 1e-6)::

    wrist on the shoulder:        |W - S|  < tol L
    elbow on the shoulder-wrist line (arm fully stretched or folded):  |u x r| < tol L
    reference parallel to the axis:  |u x v| < sqrt(tol)     (1e-3 rad at the default)

The documented policy is to raise :class:`~humanlike.exceptions.DegenerateGeometryError` naming
the offending samples, unless a ``fallback_reference`` is given, which then replaces ``v``
wherever ``v`` is (nearly) parallel to ``u``. The compiled gradient does not raise: it returns
psi, the gradients and the conditioning as 0 there (and the public wrappers raise).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_range, check_scalar, check_vector
from humanlike._jit import kernel
from humanlike.exceptions import (
    DegenerateGeometryError,
    InvalidInputError,
    UnreachablePoseError,
)

__all__ = [
    "DOWN",
    "MAX_DISTANCE",
    "SwivelGradient",
    "elbow_on_circle",
    "swivel_angle",
    "swivel_gradient",
    "swivel_gradient_conditioned",
    "swivel_gradient_kernel",
    "check_swivel_conditioning",
    "degeneracy_code",
    "raise_if_degenerate",
    "swivel_code_kernel",
    "swivel_scalar",
]

DOWN = np.array([0.0, 0.0, -1.0])
"""Default reference vector: gravity down in a z-up frame."""

Point = Sequence[float] | NDArray[np.float64]
"""A trusted 3-vector: a float array of shape ``(3,)`` or a sequence of three floats."""

DEFAULT_TOL = 1e-6
"""Relative tolerance [-] below which the geometry counts as degenerate."""

_MIN_SCALE = 1e-3  # [m] floor of the length scale L of the degeneracy rule

MAX_DISTANCE = 1e150
"""Largest distance [m] between the centres that :func:`swivel_angle` takes (the squared
distances of its norms overflow a float beyond about 1.3e154 m)."""

WRIST_ON_SHOULDER, ELBOW_ON_AXIS, REFERENCE_PARALLEL = 1, 2, 3
"""Codes of :func:`degeneracy_code` (0: psi is defined)."""


@kernel
def degeneracy_code(la, lr, ucr, ucv, tol):
    """The one degeneracy rule of psi: 0 where psi is defined, else the first case that holds.

    Args:
        la: ``|W - S|`` [m].
        lr: ``|E - S|`` [m].
        ucr: ``|u x r|`` [m] (distance of the elbow from the shoulder-wrist line).
        ucv: ``|u x v|`` [-] (sine of the angle between the axis and the unit reference).
        tol: Relative tolerance [-].

    Returns:
        0, :data:`WRIST_ON_SHOULDER` (``la < tol L``), :data:`ELBOW_ON_AXIS` (``ucr < tol L``)
        or :data:`REFERENCE_PARALLEL` (``ucv < sqrt(tol)``), ``L = max(lr, 1 mm)``. NaN inputs
        count as degenerate.
    """
    scale = max(lr, _MIN_SCALE)
    if not la >= tol * scale:
        return WRIST_ON_SHOULDER
    if not ucr >= tol * scale:
        return ELBOW_ON_AXIS
    if not ucv >= math.sqrt(tol):
        return REFERENCE_PARALLEL
    return 0


@kernel
def _degeneracy_codes(la, lr, ucr, ucv, tol, out):
    """:func:`degeneracy_code` of each sample (1-D arrays) into ``out`` (int64)."""
    for i in range(la.shape[0]):
        out[i] = degeneracy_code(la[i], lr[i], ucr[i], ucv[i], tol)


_MESSAGES = {
    WRIST_ON_SHOULDER: "swivel angle undefined: wrist on the shoulder (|W - S| < tol max(|E - S|, "
    "1 mm)){at}; expected distinct shoulder and wrist centres",
    ELBOW_ON_AXIS: "swivel angle undefined: elbow on the shoulder-wrist line (arm fully stretched "
    "or folded){at}; the arm plane needs a bent elbow",
    REFERENCE_PARALLEL: "swivel angle undefined: reference vector parallel to the shoulder-wrist "
    "axis{at}; pass fallback_reference=... (a vector not parallel to the arm there) or choose "
    "another reference",
}


def _raise_degenerate(code: int, samples: list[int] | None = None) -> None:
    at = "" if samples is None else f" at sample(s) {samples[:10]}"
    raise DegenerateGeometryError(_MESSAGES[code].format(at=at))


def _as_reference(name: str, v: ArrayLike | None, n: int | None) -> NDArray[np.float64]:
    """A unit reference vector (3,), or (n, 3) when there are ``n`` samples."""
    if v is None:
        return DOWN
    a = check_vector(v, 3, name, batch=n is not None)
    if a.ndim == 2 and a.shape[0] != n:
        raise InvalidInputError(
            f"Expected {name} to have shape (3,) or ({n}, 3) (one per sample), got shape {a.shape}"
        )
    # its length does not matter: scaled by its largest entry first, a reference of 1e300
    # does not overflow the norm (which made it the zero vector, "parallel to the axis")
    big = np.max(np.abs(a), axis=-1, keepdims=True)
    if np.any(big < 1e-12):
        raise InvalidInputError(f"Expected {name} to be a non-zero vector, got {a}")
    a = a / big
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _check_distances(s, e, w) -> None:
    """Refuse centres so far apart that the norms of :func:`swivel_angle` would overflow."""
    far = np.maximum(np.max(np.abs(w - s), axis=-1), np.max(np.abs(e - s), axis=-1))
    bad = np.flatnonzero(~(np.atleast_1d(far) <= MAX_DISTANCE))
    if bad.size:
        raise InvalidInputError(
            f"Expected shoulder, elbow and wrist within {MAX_DISTANCE:g} m of each other, got "
            f"{float(np.atleast_1d(far)[bad[0]]):.3g} m apart at sample(s) {bad[:10].tolist()}"
        )


def _components(s, e, w, v):
    a = w - s
    r = e - s
    la = np.linalg.norm(a, axis=-1)
    u = a / np.maximum(la, 1e-300)[..., None]
    y = np.sum(u * np.cross(v, r), axis=-1)
    x = np.sum(v * r, axis=-1) - np.sum(u * v, axis=-1) * np.sum(u * r, axis=-1)
    return a, r, la, u, x, y


def _check(la, u, r, v, fallback, tol):
    """Return a boolean mask of samples whose reference is parallel to u; raise otherwise.

    The rule is :func:`degeneracy_code`, sample by sample (the first case of the first
    offending sample is reported, with every sample where that case holds).
    """
    la = np.ascontiguousarray(np.atleast_1d(la), dtype=np.float64)
    r2 = np.atleast_2d(r)
    u2 = np.atleast_2d(u)
    lr = np.ascontiguousarray(np.linalg.norm(r2, axis=-1))
    ucr = np.ascontiguousarray(np.linalg.norm(np.cross(u2, r2), axis=-1))
    ucv = np.ascontiguousarray(
        np.broadcast_to(np.linalg.norm(np.cross(u2, np.atleast_2d(v)), axis=-1), la.shape)
    )
    codes = np.empty(la.shape[0], dtype=np.int64)
    _degeneracy_codes(la, lr, ucr, ucv, float(tol), codes)
    for code in (WRIST_ON_SHOULDER, ELBOW_ON_AXIS):
        if np.any(codes == code):
            _raise_degenerate(code, np.flatnonzero(codes == code).tolist())
    par = codes == REFERENCE_PARALLEL
    if np.any(par) and fallback is None:
        _raise_degenerate(REFERENCE_PARALLEL, np.flatnonzero(par).tolist())
    if np.any(par):
        # the fallback must not be parallel where it replaces the reference
        ucf = np.broadcast_to(
            np.linalg.norm(np.cross(u2, np.atleast_2d(fallback)), axis=-1), par.shape
        )
        both = par & ~(ucf >= math.sqrt(tol))
        if np.any(both):
            raise DegenerateGeometryError(
                "swivel angle undefined: reference and fallback_reference both parallel to the "
                f"shoulder-wrist axis at sample(s) {np.flatnonzero(both)[:10].tolist()}; expected "
                "a fallback_reference not parallel to the arm there"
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
        tol: Relative degeneracy tolerance [-] of the rule :func:`degeneracy_code` (the
            module docstring), in (0, 1).

    Returns:
        psi [rad] in (-pi, pi]: a float for one triple, an array of shape ``(n,)`` otherwise.

    Raises:
        InvalidInputError: Wrong shapes, non-finite values, a ``tol`` outside (0, 1), or
            centres more than :data:`MAX_DISTANCE` apart.
        DegenerateGeometryError: psi is undefined for some sample (see module docstring), also
            where ``fallback_reference`` is parallel to the axis too.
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
    vf = (
        None
        if fallback_reference is None
        else _as_reference("fallback_reference", fallback_reference, n)
    )
    tol = check_range(tol, "tol", 0.0, 1.0, "[-]", lo_open=True, hi_open=True)
    _check_distances(s, e, w)
    a, r, la, u, x, y = _components(s, e, w, v)
    par = _check(la, u, r, v, vf, tol)
    if np.any(par) and vf is not None:  # without a fallback, _check raised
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
        DegenerateGeometryError: psi is undefined (the rule :func:`degeneracy_code`).
    """
    d_elbow, d_wrist = np.empty(3), np.empty(3)
    psi, cond = swivel_gradient_kernel_tol(
        shoulder, elbow, wrist, reference, d_elbow, d_wrist, float(tol)
    )
    check_swivel_conditioning(cond)
    return SwivelGradient(float(psi), -(d_elbow + d_wrist), d_elbow, d_wrist)


def check_swivel_conditioning(conditioning: float, tol: float = DEFAULT_TOL) -> None:
    """Raise where psi is undefined: the ``conditioning`` of :func:`swivel_gradient_kernel` is 0.

    The kernel applies the degeneracy rule (:func:`degeneracy_code`) and returns a conditioning
    of 0 exactly where it holds, > 0 elsewhere. ``tol`` is kept for callers that also refuse
    a positive conditioning up to ``tol`` [-]; at the default it changes nothing (a defined
    psi has conditioning >= tol).

    Raises:
        DegenerateGeometryError: Elbow on the shoulder-wrist axis, wrist on the shoulder, or
            reference parallel to the axis (psi and its Jacobian do not exist there).
    """
    if not (conditioning > 0.0 and conditioning >= tol):
        raise DegenerateGeometryError(
            "swivel angle undefined at this configuration (elbow on the shoulder-wrist axis, "
            "wrist on the shoulder, or reference parallel to the axis); its Jacobian does not "
            "exist here"
        )


@kernel
def swivel_gradient_kernel(shoulder, elbow, wrist, reference, d_elbow, d_wrist):
    """Kernel of :func:`swivel_gradient_conditioned` on float64 arrays ``(3,)``.

    Writes dpsi/dE into ``d_elbow`` and dpsi/dW into ``d_wrist`` (both ``(3,)``) and returns
    ``(psi, conditioning)``, ``conditioning = min(|u x r| / |r|, |u x v|)`` [-]; psi, the
    gradients and the conditioning are 0 where psi is undefined by :func:`degeneracy_code` at
    :data:`DEFAULT_TOL` (the same rule as :func:`swivel_angle` and :func:`swivel_scalar`).
    """
    return swivel_gradient_kernel_tol(
        shoulder, elbow, wrist, reference, d_elbow, d_wrist, DEFAULT_TOL
    )


@kernel
def swivel_gradient_kernel_tol(shoulder, elbow, wrist, reference, d_elbow, d_wrist, tol):
    """:func:`swivel_gradient_kernel` with the tolerance ``tol`` [-] of the degeneracy rule."""
    sx, sy, sz = shoulder[0], shoulder[1], shoulder[2]
    vx, vy, vz = reference[0], reference[1], reference[2]
    ax, ay, az = wrist[0] - sx, wrist[1] - sy, wrist[2] - sz
    rx, ry, rz = elbow[0] - sx, elbow[1] - sy, elbow[2] - sz
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lr = math.sqrt(rx * rx + ry * ry + rz * rz)
    for i in range(3):
        d_elbow[i] = 0.0
        d_wrist[i] = 0.0
    if not la > 0.0:
        return 0.0, 0.0
    ux, uy, uz = ax / la, ay / la, az / la
    # |u x r| and |u x v| for the degeneracy rule
    px, py, pz = uy * rz - uz * ry, uz * rx - ux * rz, ux * ry - uy * rx
    ucr = math.sqrt(px * px + py * py + pz * pz)
    # u x v
    nx, ny, nz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    ucv = math.sqrt(nx * nx + ny * ny + nz * nz)
    if degeneracy_code(la, lr, ucr, ucv, tol) != 0:
        return 0.0, 0.0
    cond = min(ucr / lr, ucv)
    uv = ux * vx + uy * vy + uz * vz
    ur = ux * rx + uy * ry + uz * rz
    # v x r
    cx, cy, cz = vy * rz - vz * ry, vz * rx - vx * rz, vx * ry - vy * rx
    y = ux * cx + uy * cy + uz * cz
    x = vx * rx + vy * ry + vz * rz - uv * ur
    den = x * x + y * y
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


@kernel
def swivel_code_kernel(shoulder, elbow, wrist, reference, tol):
    """Psi [rad] in (-pi, pi] of one point triple (float64 arrays ``(3,)``) and its
    :func:`degeneracy_code`: ``(psi, 0)`` where psi is defined, ``(0.0, code)`` elsewhere.
    The arithmetic of :func:`swivel_scalar`, callable from other kernels.
    """
    ax = wrist[0] - shoulder[0]
    ay = wrist[1] - shoulder[1]
    az = wrist[2] - shoulder[2]
    rx = elbow[0] - shoulder[0]
    ry = elbow[1] - shoulder[1]
    rz = elbow[2] - shoulder[2]
    vx, vy, vz = reference[0], reference[1], reference[2]
    la = math.sqrt(ax * ax + ay * ay + az * az)
    lr = math.sqrt(rx * rx + ry * ry + rz * rz)
    if not la > 0.0:
        return 0.0, WRIST_ON_SHOULDER
    ux, uy, uz = ax / la, ay / la, az / la
    # |u x r| and |u x v| for the degeneracy rule
    px, py, pz = uy * rz - uz * ry, uz * rx - ux * rz, ux * ry - uy * rx
    qx, qy, qz = uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx
    code = degeneracy_code(
        la, lr, math.sqrt(px * px + py * py + pz * pz), math.sqrt(qx * qx + qy * qy + qz * qz), tol
    )
    if code:
        return 0.0, code
    uv = ux * vx + uy * vy + uz * vz
    ur = ux * rx + uy * ry + uz * rz
    y = ux * (vy * rz - vz * ry) + uy * (vz * rx - vx * rz) + uz * (vx * ry - vy * rx)
    x = vx * rx + vy * ry + vz * rz - uv * ur
    psi = math.atan2(y, x)
    return (math.pi if psi <= -math.pi else psi), 0


def raise_if_degenerate(code: int) -> None:
    """Raise the :func:`swivel_angle` error of a nonzero :func:`degeneracy_code`.

    Raises:
        DegenerateGeometryError: ``code`` is not 0; the message names the case.
    """
    if code:
        _raise_degenerate(code)


def swivel_scalar(
    shoulder: NDArray[np.float64],
    elbow: NDArray[np.float64],
    wrist: NDArray[np.float64],
    reference: NDArray[np.float64] = DOWN,
    tol: float = DEFAULT_TOL,
) -> float:
    """Psi [rad] of one trusted point triple (float64 arrays ``(3,)``) through
    :func:`swivel_code_kernel`; same definition and degeneracy rule (:func:`degeneracy_code`)
    and errors as :func:`swivel_angle`.
    """
    psi, code = swivel_code_kernel(shoulder, elbow, wrist, reference, tol)
    raise_if_degenerate(code)
    return float(psi)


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
        InvalidInputError: Wrong shapes, non-finite values, or a length that is not > 0.
        UnreachablePoseError: |W - S| is outside ``[|L1 - L2|, L1 + L2]``.
        DegenerateGeometryError: The reference is parallel to the shoulder-wrist axis.
    """
    s = check_vector(shoulder, 3, "shoulder", "[m]")
    w = check_vector(wrist, 3, "wrist", "[m]")
    upper_arm = check_range(upper_arm, "upper_arm", 0.0, None, "[m]", lo_open=True)
    forearm = check_range(forearm, "forearm", 0.0, None, "[m]", lo_open=True)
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
