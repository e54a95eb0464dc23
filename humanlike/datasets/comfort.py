"""The comfort cost of an elbow placement, on the elbow circle: one law, two users.

The synthetic generator (:func:`humanlike.datasets.synthetic.elbow_law`) places the elbow where
this cost is lowest (plus a smoothness term and an offset); the comfort prior
(:class:`humanlike.datasets.ComfortPrior`) fits its weights to real recordings and predicts with
its arg-min. Both evaluate it here, on the same 72-point grid of swivel angles (5 degrees)::

    J(psi) = w_height * (elbow height + L1) / L1 + w_wrist * (1 - f . a)
             + w_pronation * (wrap(phi - phi0) / (pi / 2))^2
             + w_torso * inside^2 + w_back * back^2

``f`` the unit forearm direction (elbow to wrist), ``a`` the unit wrist-to-fingers direction,
``phi`` the forearm rotation that brings the thumb where the hand has it (the angle, about
``f``, from the direction towards the shoulder to the thumb, both made normal to ``f``),
``inside`` how far the elbow is inside the torso (``(y - 0.03) / 0.05`` beyond 3 cm to the body
side, faded out in front of the chest by a logistic in ``x`` centred 10 cm forward) and
``back`` how far behind the back (``(-x - 0.05) / 0.10`` beyond 5 cm). Positions are in the
right-arm shoulder frame (x forward, y left, z up) [m]; the swivel angle is measured from the
gravity-down direction made normal to the shoulder-wrist axis (the forward axis when the arm is
vertical), right-hand rule about shoulder -> wrist.

The compiled single-pose twin of :func:`cost_terms` + :func:`grid_argmin` is
``humanlike.datasets.prior._pose_psi`` (tested against these to 1e-9).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._jit import kernel
from humanlike.swivel.angles import wrap_angle

__all__ = [
    "GRID",
    "GRID_SIZE",
    "GRID_STEP",
    "CostTerms",
    "cost_terms",
    "comfort_cost",
    "grid_argmin",
    "cost_argmin",
]

GRID_SIZE = 72
GRID = np.linspace(-np.pi, np.pi, GRID_SIZE, endpoint=False)
"""The swivel angles [rad] at which the cost is evaluated, shape ``(72,)``."""
GRID_STEP = float(GRID[1] - GRID[0])
_COS = np.cos(GRID)
_SIN = np.sin(GRID)
_DOWN = np.array([0.0, 0.0, -1.0])
_FORWARD = np.array([1.0, 0.0, 0.0])


def elbow_circle(
    W: NDArray[np.float64], L1: ArrayLike, L2: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The circle of elbow positions that keep each wrist where it is (shoulder at the origin).

    Args:
        W: Wrist centres [m], shape ``(n, 3)``, reachable and off the shoulder.
        L1: Upper-arm length(s) [m], a float or ``(n,)``.
        L2: Forearm length(s) [m], a float or ``(n,)``.

    Returns:
        ``(centre (n, 3), radius (n,), e1 (n, 3), e2 (n, 3))``: the elbow at swivel angle psi
        is ``centre + radius * (cos psi e1 + sin psi e2)``; ``e1`` is gravity-down made normal
        to the arm axis (forward for a vertical arm), ``e2 = u x e1``.
    """
    d = np.linalg.norm(W, axis=1)
    u = W / d[:, None]
    L1 = np.asarray(L1, dtype=np.float64)
    L2 = np.asarray(L2, dtype=np.float64)
    al = (L1**2 - L2**2 + d**2) / (2.0 * d)
    radius = np.sqrt(np.maximum(L1**2 - al**2, 0.0))
    e1 = _DOWN[None] - (u @ _DOWN)[:, None] * u
    vertical = np.linalg.norm(e1, axis=1) < 1e-6
    e1[vertical] = _FORWARD - u[vertical, 0:1] * u[vertical]
    e1 /= np.linalg.norm(e1, axis=1, keepdims=True)
    e2 = np.cross(u, e1)
    return al[:, None] * u, radius, e1, e2


class CostTerms(NamedTuple):
    """The unweighted cost terms on the grid, each ``(n, GRID_SIZE)``."""

    height: NDArray[np.float64]
    wrist: NDArray[np.float64]
    phi: NDArray[np.float64]  # forearm rotation [rad] (its term is (wrap(phi - phi0)/(pi/2))^2)
    torso: NDArray[np.float64]  # inside^2
    back: NDArray[np.float64]  # back^2


def cost_terms(
    W: NDArray[np.float64],
    along: NDArray[np.float64],
    thumb: NDArray[np.float64],
    L1: ArrayLike,
    L2: ArrayLike,
    *,
    margin: float = 0.0,
) -> CostTerms:
    """The cost terms of every frame's elbow circle (see the module doc).

    Args:
        W: Wrist centres relative to the shoulder [m], shape ``(n, 3)``, none at the origin.
        along: Wrist-to-fingers directions (any length), shape ``(n, 3)``.
        thumb: Thumb directions, shape ``(n, 3)``.
        L1: Upper-arm length(s) [m], a float or shape ``(n,)``.
        L2: Forearm length(s) [m], a float or shape ``(n,)``.
        margin: A wrist beyond reach (or closer than ``|L1 - L2|``) is moved this far [m] inside
            the reachable shell; 0 for wrists known to be reachable.
    """
    n = W.shape[0]
    L1 = np.broadcast_to(np.asarray(L1, dtype=np.float64), (n,))
    L2 = np.broadcast_to(np.asarray(L2, dtype=np.float64), (n,))
    if margin > 0.0:
        d = np.linalg.norm(W, axis=1)
        dc = np.clip(d, np.abs(L1 - L2) + margin, L1 + L2 - margin)
        W = W * (dc / d)[:, None]
    c, radius, e1, e2 = elbow_circle(W, L1, L2)
    E = c[:, None, :] + radius[:, None, None] * (
        _COS[None, :, None] * e1[:, None] + _SIN[None, :, None] * e2[:, None]
    )
    f = W[:, None, :] - E
    f /= np.linalg.norm(f, axis=-1, keepdims=True)
    a = along / np.linalg.norm(along, axis=1, keepdims=True)
    height = (E[..., 2] + L1[:, None]) / L1[:, None]
    wrist = 1.0 - np.einsum("ngk,nk->ng", f, a)
    n0 = -E - np.sum(-E * f, axis=-1, keepdims=True) * f  # towards the shoulder, normal to f
    t = thumb[:, None, :]
    tp = t - np.sum(t * f, axis=-1, keepdims=True) * f
    phi = np.arctan2(np.sum(f * np.cross(n0, tp), axis=-1), np.sum(n0 * tp, axis=-1))
    Ex, Ey = E[..., 0], E[..., 1]
    inside = np.maximum(Ey - 0.03, 0.0) / 0.05 / (1.0 + np.exp((Ex - 0.10) / 0.03))
    back = np.maximum(-Ex - 0.05, 0.0) / 0.10
    return CostTerms(height, wrist, phi, inside**2, back**2)


def comfort_cost(
    terms: CostTerms,
    w_height: float,
    w_wrist: float,
    w_pronation: float,
    w_torso: float,
    w_back: float,
    phi0: float,
) -> NDArray[np.float64]:
    """The weighted cost ``J`` on the grid, shape ``(n, GRID_SIZE)`` (weights [-], phi0 [rad])."""
    pr = wrap_angle(terms.phi - phi0) / (np.pi / 2)
    return (
        w_height * terms.height
        + w_wrist * terms.wrist
        + w_pronation * pr * pr
        + w_torso * terms.torso
        + w_back * terms.back
    )


def grid_argmin(J: NDArray[np.float64], offset: float = 0.0) -> NDArray[np.float64]:
    """Each row's grid arg-min [rad], refined by a parabola through its circular neighbours
    (at most one grid step), plus ``offset`` [rad], wrapped; ``J`` of shape ``(n, GRID_SIZE)``.
    """
    k = np.argmin(J, axis=1)
    rows = np.arange(len(k))
    jm, j0, jp = J[rows, k - 1], J[rows, k], J[rows, (k + 1) % GRID_SIZE]
    den = jm - 2.0 * j0 + jp
    ok = den > 1e-12
    off = np.where(ok, 0.5 * (jm - jp) / np.where(ok, den, 1.0), 0.0)
    return np.asarray(wrap_angle(GRID[k] + np.clip(off, -1.0, 1.0) * GRID_STEP + offset))


def cost_argmin(
    terms: CostTerms,
    w_height: float,
    w_wrist: float,
    w_pronation: float,
    w_torso: float,
    w_back: float,
    phi0: float,
    offset: float = 0.0,
) -> NDArray[np.float64]:
    """``grid_argmin(comfort_cost(terms, ...), offset)`` [rad], shape ``(n,)``, in one pass.

    The same numbers, bit for bit (the same operations in the same order), without the
    ``(n, GRID_SIZE)`` temporaries of the NumPy expression: the inner loop of the prior's
    inverse optimisation, where those temporaries cost more than the arithmetic (and far more
    where the allocator returns every large block to the system, as in a Dask worker, whose
    nanny sets ``MALLOC_TRIM_THRESHOLD_``).
    """
    parts = [np.ascontiguousarray(a, dtype=np.float64) for a in terms]
    n = parts[0].shape[0]
    out = np.empty(n)
    if n:
        _cost_argmin_rows(*parts, float(w_height), float(w_wrist), float(w_pronation),
                          float(w_torso), float(w_back), float(phi0), float(offset), GRID,
                          GRID_STEP, out)  # fmt: skip
    return out


@kernel
def _wrap_np(x: float) -> float:
    """``np.pi - np.mod(np.pi - x, 2 pi)`` of one float (:func:`wrap_angle`), the same bits.

    NumPy's float mod is ``m = fmod(a, b)``, plus ``b`` where ``m`` is negative (``b > 0``),
    ``+0.0`` where it is zero. For ``-b < a < 2 b`` the branches below give that without the
    (slow) ``fmod``: ``fmod(a, b)`` is ``a`` for ``|a| < b`` and ``a - b`` (exact, Sterbenz) for
    ``b <= a < 2 b``; anything else (and NaN) takes ``fmod``.
    """
    b = 2.0 * math.pi
    a = math.pi - x
    if 0.0 < a < b:
        m = a
    elif b <= a < 2.0 * b:
        m = a - b  # +0.0 where a == b, as NumPy's
    elif -b < a < 0.0:
        m = a + b
    else:
        m = np.fmod(a, b)
        if m != 0.0:
            if m < 0.0:  # the divisor is positive: NumPy's mod takes the divisor's sign
                m += b
        else:
            m = 0.0
    return math.pi - m


@kernel
def _cost_argmin_rows(height, wrist, phi, torso, back, wh, ww, wp, wt, wb, phi0, offset, grid,
                      step, out) -> None:  # fmt: skip
    """:func:`cost_argmin` of every row into ``out (n,)``; the terms ``(n, G)`` C-contiguous."""
    n, g = height.shape
    half_pi = math.pi / 2
    row = np.empty(g)
    for i in range(n):
        k = 0
        best = math.inf
        nan_at = -1
        for j in range(g):
            pr = _wrap_np(phi[i, j] - phi0) / half_pi
            v = wh * height[i, j] + ww * wrist[i, j] + wp * pr * pr + wt * torso[i, j]
            v = v + wb * back[i, j]
            row[j] = v
            if v != v:
                if nan_at < 0:
                    nan_at = j
            elif v < best:
                best = v
                k = j
        if nan_at >= 0:  # np.argmin returns the first NaN
            k = nan_at
        jm = row[k - 1] if k > 0 else row[g - 1]
        j0 = row[k]
        jp = row[(k + 1) % g]
        den = jm - 2.0 * j0 + jp
        off = 0.5 * (jm - jp) / den if den > 1e-12 else 0.0
        off = min(max(off, -1.0), 1.0)
        out[i] = _wrap_np(grid[k] + off * step + offset)
