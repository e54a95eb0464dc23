"""Input validation at the public boundary: one helper per kind of argument.

Every layer validates with these (``kinematics``, ``swivel``, ``control``), so that one kind of
argument is checked one way and refused with one wording:

* :func:`check_vector`: ``n`` numbers (a configuration, a velocity, a twist, a point), or a batch
  ``(m, n)`` of them; finite.
* :func:`check_scalar`: one finite number (an angle, a rate).
* :func:`check_pose`: a rigid transform, a ``pinocchio.SE3`` or a 4x4 homogeneous matrix, finite,
  its rotation block a rotation; :func:`check_rotation` the same for a 3x3 rotation.

Each raises :class:`~humanlike.exceptions.InvalidInputError` whose message names the argument,
the expected shape and unit, and what came. This module imports only NumPy, the exceptions and
the kernel decorator (no pinocchio: an ``SE3`` is recognised by its ``homogeneous`` matrix), so
that any layer may import it.
"""

from __future__ import annotations

import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._jit import kernel
from humanlike.exceptions import InvalidInputError

__all__ = [
    "as_real_array",
    "check_int",
    "check_pose",
    "check_range",
    "check_rotation",
    "check_scalar",
    "check_vector",
]

_F64 = np.dtype(np.float64)
_ORTHONORMAL_TOL = 1e-6  # max |R^T R - I| of a rotation block
_DET_TOL = 1e-5  # max |det R - 1|


@kernel
def all_finite(x) -> bool:
    """Whether every entry of the 1-D array ``x`` is finite (one compiled loop, no temporary)."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@kernel
def _is_finite_rotation(R, p) -> bool:
    """Whether ``p`` (3,) is finite and ``R`` (3, 3) a rotation (R^T R = I, det = 1)."""
    if not (math.isfinite(p[0]) and math.isfinite(p[1]) and math.isfinite(p[2])):
        return False
    off = 0.0
    for i in range(3):
        for j in range(i, 3):
            d = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j]
            if i == j:
                d -= 1.0
            off = max(off, abs(d))
    det = (
        R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1])
        - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
        + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0])
    )
    # NaN fails every comparison below
    return abs(det - 1.0) <= _DET_TOL and off <= _ORTHONORMAL_TOL


def _as_array(x: object, expected: str) -> NDArray[np.float64]:
    """``x`` as a float array, or ``Expected <expected>, got <what>`` if it is not real numbers.

    Refused: text, complex numbers (a cast would drop the imaginary part), ragged nesting,
    dicts and other objects that are not numbers, and numbers too large for a float.
    """
    return as_real_array(x, expected)


_REAL_KINDS = frozenset("biuf")


def as_real_array(x: object, expected: str) -> NDArray[np.float64]:
    """``x`` as a float64 array of real numbers, for the public boundary of every layer.

    Args:
        x: The argument.
        expected: What was expected, for the message (``"t to be real numbers [s]"``).

    Raises:
        InvalidInputError: ``Expected <expected>, got <what came>``: text, complex values,
            None, a ragged or non-numeric object, or an integer too large for a float.
    """
    if x is None or isinstance(x, (str, bytes, dict, set)):
        raise InvalidInputError(f"Expected {expected}, got {type(x).__name__}")
    try:
        a = np.asarray(x)
        if a.dtype.kind == "c":
            raise InvalidInputError(
                f"Expected {expected}, got complex values (the imaginary part would be lost)"
            )
        if a.dtype.kind not in _REAL_KINDS:
            if a.dtype.kind != "O":
                raise InvalidInputError(f"Expected {expected}, got an array of {a.dtype}")
            if any(isinstance(v, complex) for v in a.flat):
                raise InvalidInputError(
                    f"Expected {expected}, got complex values (the imaginary part would be lost)"
                )
            if any(isinstance(v, (str, bytes)) for v in a.flat):
                raise InvalidInputError(f"Expected {expected}, got text entries")
            if any(v is None for v in a.flat):
                raise InvalidInputError(f"Expected {expected}, got None entries")
        return np.asarray(a, dtype=float)
    except InvalidInputError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        why = "an integer too large for a float" if isinstance(exc, OverflowError) else None
        raise InvalidInputError(f"Expected {expected}, got {why or type(x).__name__}") from None


def _suffix(unit: str, owner: str | None) -> str:
    return (f" {unit}" if unit else "") + (f" for {owner}" if owner else "")


def check_vector(
    x: ArrayLike,
    n: int | None,
    name: str,
    unit: str = "",
    *,
    owner: str | None = None,
    batch: bool = False,
) -> NDArray[np.float64]:
    """Validate a vector of ``n`` numbers (or, with ``batch``, also an ``(m, n)`` stack of them).

    A float64 array of the right shape is returned as is (no copy); anything else is converted.

    Args:
        x: The argument.
        n: Expected length (None: any length).
        name: Its name in the message (``"q"``, ``"elbow"``).
        unit: Its unit in the message (``"[rad]"``), or empty.
        owner: What it belongs to, named in the message (a robot's name), or None.
        batch: Also accept shape ``(m, n)``.

    Returns:
        The vector, float64, shape ``(n,)`` (or ``(m, n)``).

    Raises:
        InvalidInputError: Not numeric, wrong shape, or a NaN/inf entry. The messages::

            Expected q to have shape (7,) [rad] for kuka_lwr4, got shape (6,)
            Expected elbow to have shape (3,) or (n, 3) [m], got shape (2,)
            Expected v to be finite [rad/s], got [nan 0. ...]
            Expected wrist to be finite [m], got NaN/inf at sample(s) [4, 9]
    """
    if (
        not batch
        and type(x) is np.ndarray
        and x.dtype == _F64
        and x.ndim == 1
        and (n is None or x.shape[0] == n)
        and all_finite(x)
    ):
        return x
    sfx = _suffix(unit, owner)
    k = "n" if n is None else str(n)
    shape = f"({k},) or (n, {k})" if batch else f"({k},)"
    a = _as_array(x, f"{name} to be a numeric array of shape {shape}{sfx}")
    ok = a.ndim == 1 or (batch and a.ndim == 2)
    if not ok or (n is not None and a.shape[-1] != n):
        raise InvalidInputError(f"Expected {name} to have shape {shape}{sfx}, got shape {a.shape}")
    if a.ndim == 1:
        if not all_finite(a):
            raise InvalidInputError(f"Expected {name} to be finite{sfx}, got {a}")
    elif not np.all(np.isfinite(a)):
        bad = np.flatnonzero(~np.all(np.isfinite(a), axis=1))
        raise InvalidInputError(
            f"Expected {name} to be finite{sfx}, got NaN/inf at sample(s) {bad[:10].tolist()}"
        )
    return a


def check_scalar(x: object, name: str, unit: str = "") -> float:
    """Validate one finite number; return it as a float.

    Accepts a real number (``int``, ``float``, a NumPy scalar or a 0-d array).

    Raises:
        InvalidInputError: Not a real number, not a scalar, or NaN/inf:
            ``Expected psi to be a finite scalar [rad], got nan``.
    """
    if type(x) is float and math.isfinite(x):
        return x
    v = x[()] if isinstance(x, np.ndarray) and x.ndim == 0 else x
    value = float(v) if isinstance(v, numbers.Real) else math.nan  # not a str, array, complex
    if not math.isfinite(value):
        raise InvalidInputError(
            f"Expected {name} to be a finite scalar{_suffix(unit, None)}, got {x!r}"
        )
    return value


def check_pose(pose: object, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a rigid transform; return ``(R (3, 3), p (3,) [m])``, copies of its blocks.

    Args:
        pose: A ``pinocchio.SE3`` (anything with a 4x4 ``homogeneous``) or a 4x4 homogeneous
            matrix.
        name: Its name in the message.

    Raises:
        InvalidInputError: Not a pose, wrong shape, a NaN/inf entry, or a rotation block that is
            not a rotation (to 1e-6 in ``R^T R = I``, 1e-5 in ``det R = 1``). The messages::

                Expected target to be a pinocchio.SE3 or a 4x4 homogeneous matrix, got shape (3, 3)
                Expected target to be finite, got NaN/inf entries
                Expected the rotation block of target to be a rotation matrix (R^T R = I, det = +1)
                Expected the bottom row of target to be (0, 0, 0, 1), got [1. 0. 0. 1.]
    """
    T = getattr(pose, "homogeneous", None)
    if type(T) is np.ndarray and T.shape == (4, 4):
        # pinocchio.SE3: .homogeneous is a fresh array, its views alias nobody's data
        R, p = T[:3, :3], T[:3, 3]
    else:
        what = f"{name} to be a pinocchio.SE3 or a 4x4 homogeneous matrix"
        T = _as_array(pose, what)
        if T.shape != (4, 4):
            raise InvalidInputError(f"Expected {what}, got shape {T.shape}")
        R, p = T[:3, :3].copy(), T[:3, 3].copy()
    if not _is_finite_rotation(R, p):
        if not (np.all(np.isfinite(R)) and np.all(np.isfinite(p))):
            raise InvalidInputError(f"Expected {name} to be finite, got NaN/inf entries")
        raise InvalidInputError(
            f"Expected the rotation block of {name} to be a rotation matrix (R^T R = I, det = +1)"
        )
    r0, r1, r2, r3 = T[3].tolist()  # scalar compares: NaN fails too (an SE3's row is exact)
    if not (abs(r0) <= 1e-9 and abs(r1) <= 1e-9 and abs(r2) <= 1e-9 and abs(r3 - 1.0) <= 1e-9):
        raise InvalidInputError(f"Expected the bottom row of {name} to be (0, 0, 0, 1), got {T[3]}")
    return R, p


_ZERO3 = np.zeros(3)


def check_rotation(R: ArrayLike, name: str) -> NDArray[np.float64]:
    """Validate a rotation matrix (3, 3): finite, ``R^T R = I`` to 1e-6, ``det R = 1`` to 1e-5.

    Raises:
        InvalidInputError: Wrong shape, NaN/inf, or not a rotation:
            ``Expected base_rotation to be a rotation matrix (R^T R = I, det = +1)``.
    """
    what = f"{name} to be a rotation matrix of shape (3, 3)"
    a = _as_array(R, what)
    if a.shape != (3, 3):
        raise InvalidInputError(f"Expected {what}, got shape {a.shape}")
    if not _is_finite_rotation(a, _ZERO3):
        if not np.all(np.isfinite(a)):
            raise InvalidInputError(f"Expected {name} to be finite, got NaN/inf entries")
        raise InvalidInputError(f"Expected {name} to be a rotation matrix (R^T R = I, det = +1)")
    return a


def check_range(
    x: object,
    name: str,
    lo: float | None = None,
    hi: float | None = None,
    unit: str = "",
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """Validate one finite number within ``[lo, hi]`` (either end open or absent); return it.

    Raises:
        InvalidInputError: Not a finite real number (as :func:`check_scalar`), or outside the
            range: ``Expected slip in [0, 1), got 1.5``.
    """
    v = check_scalar(x, name, unit)
    below = lo is not None and (v <= lo if lo_open else v < lo)
    above = hi is not None and (v >= hi if hi_open else v > hi)
    if below or above:
        left = "-inf" if lo is None else f"{lo:g}"
        right = "inf" if hi is None else f"{hi:g}"
        opening = "(" if lo_open or lo is None else "["
        closing = ")" if hi_open or hi is None else "]"
        interval = f"{opening}{left}, {right}{closing}"
        raise InvalidInputError(f"Expected {name} in {interval}{_suffix(unit, None)}, got {x!r}")
    return v


def check_int(x: object, name: str, lo: int | None = None, hi: int | None = None) -> int:
    """Validate an integer (``int`` or NumPy integer, not ``bool``) within ``[lo, hi]``.

    Raises:
        InvalidInputError: ``Expected max_frames an integer >= 1, got 2.5``.
    """
    if not isinstance(x, (bool, np.bool_)) and isinstance(x, (int, np.integer)):
        if (lo is None or x >= lo) and (hi is None or x <= hi):
            return int(x)
    if lo is not None and hi is not None:
        what = f"an integer in {lo}..{hi}"
    elif lo is not None:
        what = f"an integer >= {lo}"
    elif hi is not None:
        what = f"an integer <= {hi}"
    else:
        what = "an integer"
    raise InvalidInputError(f"Expected {name} {what}, got {x!r}")
