"""Wrap-aware angle helpers: every angle is in radians and wrapped to (-pi, pi]."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import as_real_array
from humanlike._jit import kernel
from humanlike.exceptions import InvalidInputError

__all__ = ["wrap_angle", "wrap_scalar", "angle_diff", "angle_rmse", "angle_mae", "unwrap_angle"]

_TWO_PI = 2.0 * np.pi


def wrap_angle(a: ArrayLike) -> NDArray[np.float64] | float:
    """Wrap angles to the half-open interval (-pi, pi].

    Args:
        a: Angle or array of angles [rad], any shape.

    Returns:
        The wrapped angles [rad], same shape (a float for a scalar input); NaN where ``a`` is
        NaN or inf.

    Raises:
        InvalidInputError: ``a`` is not real numbers (text, complex, ragged, None).
    """
    x = as_real_array(a, "angles a to be real numbers [rad]")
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

    Raises:
        InvalidInputError: ``a`` or ``b`` is not real numbers, or the two do not broadcast.
    """
    x = as_real_array(a, "angles a to be real numbers [rad]")
    y = as_real_array(b, "angles b to be real numbers [rad]")
    try:
        d = x - y
    except ValueError:
        raise InvalidInputError(
            f"Expected angles a and b of shapes that broadcast, got {x.shape} and {y.shape}"
        ) from None
    return wrap_angle(d)


def _paired(pred: ArrayLike, true: ArrayLike) -> NDArray[np.float64]:
    """``angle_diff(pred, true)`` of two non-empty arrays of one shape, as an array."""
    p = as_real_array(pred, "pred to be real numbers [rad]")
    t = as_real_array(true, "true to be real numbers [rad]")
    if p.shape != t.shape or p.size == 0:
        raise InvalidInputError(
            f"Expected pred and true of one non-empty shape, got {p.shape} and {t.shape}"
        )
    return np.asarray(angle_diff(p, t))


def angle_rmse(pred: ArrayLike, true: ArrayLike) -> float:
    """Wrap-aware root-mean-square error ``sqrt(mean(angle_diff(pred, true)**2))`` [rad].

    Raises:
        InvalidInputError: Not real numbers, shapes that differ, or no angles.
    """
    d = _paired(pred, true)
    return float(np.sqrt(np.mean(d * d)))


def angle_mae(pred: ArrayLike, true: ArrayLike) -> float:
    """Wrap-aware mean absolute error [rad].

    Raises:
        InvalidInputError: As :func:`angle_rmse`.
    """
    return float(np.mean(np.abs(_paired(pred, true))))


def unwrap_angle(a: ArrayLike) -> NDArray[np.float64]:
    """Remove the 2 pi jumps of a sampled angle signal (for plots), along the last axis."""
    return np.unwrap(np.asarray(a, dtype=float))
