"""Frames on which the swivel angle is well conditioned.

The swivel angle psi is the angle of the elbow about the shoulder-wrist line, measured from the
plane through that line and the vertical. It is defined whenever the elbow is off the line and
the line is not vertical, but it is *ill-conditioned* near those cases: with the elbow within a
few centimetres of the line, marker noise of a few millimetres turns psi by tens of degrees; with
the line near vertical, the reference plane itself spins. :func:`well_conditioned_frames` keeps
the frames where

* the elbow is at least ``min_elbow_offset`` (default :data:`MIN_ELBOW_OFFSET`, 3 cm) off the
  shoulder-wrist line, and
* that line is at least ``min_axis_angle`` (default :data:`MIN_AXIS_ANGLE`, 18 deg) from the
  vertical (the recording's ``down``, either way: hanging or raised).

Swivel models are scored on these frames only (an evaluation says how many frames it scored and
skipped). :meth:`humanlike.datasets.Demonstration.well_conditioned` applies it to a recording.
"""

from __future__ import annotations

import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import as_real_array
from humanlike.exceptions import InvalidInputError

__all__ = ["MIN_AXIS_ANGLE", "MIN_ELBOW_OFFSET", "well_conditioned_frames"]

MIN_ELBOW_OFFSET = 0.03
"""Smallest distance of the elbow from the shoulder-wrist line on a scored frame [m]."""

MIN_AXIS_ANGLE = float(np.deg2rad(18.0))
"""Smallest angle between the shoulder-wrist line and the vertical on a scored frame [rad]."""


def _is_real(x: object) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, (bool, np.bool_))


def well_conditioned_frames(
    shoulder: ArrayLike,
    elbow: ArrayLike,
    wrist: ArrayLike,
    down: ArrayLike = (0.0, 0.0, -1.0),
    *,
    min_elbow_offset: float = MIN_ELBOW_OFFSET,
    min_axis_angle: float = MIN_AXIS_ANGLE,
) -> NDArray[np.bool_]:
    """Frames on which the swivel angle is well conditioned (see the module doc).

    Args:
        shoulder: Shoulder centres S [m], shape ``(n, 3)``.
        elbow: Elbow centres E [m], shape ``(n, 3)``.
        wrist: Wrist centres W [m], shape ``(n, 3)``.
        down: The vertical (gravity direction) in the same frame, shape ``(3,)``, any length.
        min_elbow_offset: Smallest distance of E from the line S-W [m] (kept when ``>=``).
        min_axis_angle: Smallest angle of the line S-W from the vertical [rad], in
            ``[0, pi/2]`` (kept when ``>=``).

    Returns:
        Boolean mask, shape ``(n,)``: True where both conditions hold. A frame with the wrist on
        the shoulder is False.

    Raises:
        InvalidInputError: Points that are not real numbers, shapes that do not match, a zero
            ``down``, or thresholds that are not numbers in range.
    """
    S, E, W = (
        as_real_array(a, f"{name} to be real numbers of shape (n, 3) [m]")
        for a, name in ((shoulder, "shoulder"), (elbow, "elbow"), (wrist, "wrist"))
    )
    if S.ndim != 2 or S.shape[1] != 3 or E.shape != S.shape or W.shape != S.shape:
        raise InvalidInputError(
            f"Expected shoulder, elbow and wrist of one shape (n, 3), got {S.shape}, {E.shape}, "
            f"{W.shape}"
        )
    d = as_real_array(down, "down as a finite non-zero 3-vector")
    if d.shape != (3,) or not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-12:
        raise InvalidInputError(f"Expected down as a finite non-zero 3-vector, got {down!r}")
    if not (_is_real(min_elbow_offset) and np.isfinite(min_elbow_offset)) or min_elbow_offset < 0:
        raise InvalidInputError(f"Expected min_elbow_offset >= 0 [m], got {min_elbow_offset!r}")
    if not (_is_real(min_axis_angle) and 0.0 <= min_axis_angle <= np.pi / 2):
        raise InvalidInputError(
            f"Expected min_axis_angle in [0, pi/2] [rad], got {min_axis_angle!r}"
        )
    d = d / np.linalg.norm(d)
    a = W - S
    la = np.linalg.norm(a, axis=1)
    ok = la > 1e-9
    u = a / np.where(ok, la, 1.0)[:, None]
    r = E - S
    offset = np.linalg.norm(r - np.sum(r * u, axis=1, keepdims=True) * u, axis=1)
    # angle from the vertical >= min_axis_angle  <=>  |cos| <= cos(min_axis_angle)
    vertical_cos = np.abs(u @ d)
    return ok & (offset >= min_elbow_offset) & (vertical_cos <= np.cos(min_axis_angle))
