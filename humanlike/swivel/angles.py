"""Wrap-aware angle helpers: every angle is in radians and wrapped to (-pi, pi]."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._jit import kernel

__all__ = ["wrap_angle", "wrap_scalar", "angle_diff", "angle_rmse", "angle_mae", "unwrap_angle"]

_TWO_PI = 2.0 * np.pi


def wrap_angle(a: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to the half-open interval (-pi, pi].

    Args:
        a: Angle or array of angles [rad], any shape.

    Returns:
        The wrapped angles [rad], same shape (a float for a scalar input).
    """
    x = np.asarray(a, dtype=float)
    w = np.pi - np.mod(np.pi - x, _TWO_PI)
    return float(w) if w.ndim == 0 else w


@kernel
def wrap_scalar(a: float) -> float:
    """:func:`wrap_angle` of one float [rad], compiled: callable from Python and from kernels."""
    w = math.pi - np.fmod(math.pi - a, 2.0 * math.pi)  # Numba has no math.fmod; same C fmod
    if w > math.pi:
        w -= 2.0 * math.pi
    elif w <= -math.pi:
        w += 2.0 * math.pi
    return w


def angle_diff(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64] | float:
    """Smallest signed difference ``a - b`` of two angles, wrapped to (-pi, pi].

    ``angle_diff(pi - 0.1, -pi + 0.1)`` is ``-0.2``, not ``2 pi - 0.2``.

    Args:
        a: Angles [rad], broadcastable with ``b``.
        b: Angles [rad].

    Returns:
        ``wrap_angle(a - b)`` [rad].
    """
    return wrap_angle(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))


def angle_rmse(pred: ArrayLike, true: ArrayLike) -> float:
    """Wrap-aware root-mean-square error ``sqrt(mean(angle_diff(pred, true)**2))`` [rad]."""
    d = np.asarray(angle_diff(pred, true))
    return float(np.sqrt(np.mean(d * d)))


def angle_mae(pred: ArrayLike, true: ArrayLike) -> float:
    """Wrap-aware mean absolute error [rad]."""
    return float(np.mean(np.abs(np.asarray(angle_diff(pred, true)))))


def unwrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    """Remove the 2 pi jumps of a sampled angle signal (for plots), along the last axis."""
    return np.unwrap(np.asarray(a, dtype=float))
