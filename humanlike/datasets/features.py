"""Input features of the swivel-angle models, in a gravity-aligned shoulder frame.

The convention (used by every reader, by :meth:`Demonstration.features` and by
:meth:`humanlike.learning.SwivelModel.predict_pose`):

* **Shoulder frame** ``{s}``: origin at the shoulder centre S, **z up** (minus the recording's
  ``down`` direction), **y to the subject's left**, **x forward** (``x = y cross z``) - the frame of
  the human arm model (``humanlike.load_robot("human_right_arm")``). The left direction comes from
  the shoulder line when both shoulders were recorded (Kinect, human_assembly), otherwise from the
  recording's ``forward`` hint (arm CSV; default: the file's x axis made horizontal).
* **Left arms are mirrored** into a right arm (``y -> -y``; the swivel angle changes sign), so one
  model serves both sides.
* **Position** ``p = (W - S)`` expressed in ``{s}`` [m], where W is the *wrist centre* (the point
  that, with S, fixes the elbow circle; for a robot: its S-R-S wrist centre), scaled to the
  reference arm length ``REFERENCE_ARM_LENGTH`` (upper arm + forearm of the default human arm):
  ``p * REFERENCE_ARM_LENGTH / (L_upper + L_fore)``. Subjects of other sizes thus map to the same
  normalised workspace; at the reference size the features are plain metres.
* **Orientation** ``theta = [theta_x, theta_y, theta_z]`` [rad]: the rotation vector (axis times
  angle, ``|theta| <= pi``) of ``R0^T R``, where ``R`` is the hand orientation in ``{s}`` and
  ``R0 = NEUTRAL_HAND`` the hand of the arm model with the elbow flexed 90 degrees and the forearm
  pointing forward. Centring on that posture keeps everyday hand orientations far from the
  ``|theta| = pi`` cut of the rotation vector.

The hand frame is the arm model's ``hand`` frame: ``-y`` points from the wrist towards the
fingers, ``x`` to the thumb side (for a right hand), ``z = x cross y``; the wrist centre sits at
``(0, +hand, 0)`` in it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import as_real_array, check_scalar
from humanlike.exceptions import InvalidInputError

__all__ = [
    "REFERENCE_ARM_LENGTH",
    "NEUTRAL_HAND",
    "MIRROR",
    "mirror_pose",
    "pose_features",
    "rotation_to_rotvec",
    "rotvec_to_rotation",
    "quat_to_rotation",
    "rotation_to_quat",
    "shoulder_frame",
    "orthonormal_hand_frame",
    "check_pose_mapping",
]

REFERENCE_ARM_LENGTH = 0.276 + 0.287
"""Upper arm + forearm of the default human arm [m]; features are scaled to this size."""

NEUTRAL_HAND = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
"""Hand orientation in the shoulder frame with the elbow flexed 90 deg, forearm forward."""

MIRROR = np.diag([1.0, -1.0, 1.0])
"""Reflection ``y -> -y`` that maps a left arm onto a right arm."""

_FLIP_Z = np.diag([1.0, 1.0, -1.0])


def mirror_pose(
    positions: NDArray[np.float64], rotations: NDArray[np.float64] | None
) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """Mirror left-arm poses in the shoulder frame onto a right arm (``y -> -y``).

    A left hand frame is built like a right one (``-y`` to the fingers, ``x`` to the thumb,
    ``z = x cross y``); its mirror image is the right hand frame ``MIRROR @ R @ diag(1, 1, -1)``.
    """
    p = positions @ MIRROR
    r = None if rotations is None else MIRROR @ rotations @ _FLIP_Z
    return p, r


def quat_to_rotation(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices from unit quaternions ``(x, y, z, w)``, shape ``(n, 4) -> (n, 3, 3)``."""
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def rotation_to_quat(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit quaternions ``(x, y, z, w)`` with ``w >= 0`` from rotations ``(n, 3, 3) -> (n, 4)``."""
    R = np.asarray(R, dtype=float)
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    # Shepperd: the largest of 4 candidates gives a well-conditioned division.
    cands = np.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], axis=-1)
    k = np.argmax(cands, axis=-1)
    q = np.empty(R.shape[:-2] + (4,))
    r = R
    # case w largest
    s = np.sqrt(np.maximum(1.0 + tr, 1e-300)) * 2
    qw = np.stack(
        [
            (r[..., 2, 1] - r[..., 1, 2]) / s,
            (r[..., 0, 2] - r[..., 2, 0]) / s,
            (r[..., 1, 0] - r[..., 0, 1]) / s,
            0.25 * s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + r[..., 0, 0] - r[..., 1, 1] - r[..., 2, 2], 1e-300)) * 2
    qx = np.stack(
        [
            0.25 * s,
            (r[..., 0, 1] + r[..., 1, 0]) / s,
            (r[..., 0, 2] + r[..., 2, 0]) / s,
            (r[..., 2, 1] - r[..., 1, 2]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + r[..., 1, 1] - r[..., 0, 0] - r[..., 2, 2], 1e-300)) * 2
    qy = np.stack(
        [
            (r[..., 0, 1] + r[..., 1, 0]) / s,
            0.25 * s,
            (r[..., 1, 2] + r[..., 2, 1]) / s,
            (r[..., 0, 2] - r[..., 2, 0]) / s,
        ],
        axis=-1,
    )
    s = np.sqrt(np.maximum(1.0 + r[..., 2, 2] - r[..., 0, 0] - r[..., 1, 1], 1e-300)) * 2
    qz = np.stack(
        [
            (r[..., 0, 2] + r[..., 2, 0]) / s,
            (r[..., 1, 2] + r[..., 2, 1]) / s,
            0.25 * s,
            (r[..., 1, 0] - r[..., 0, 1]) / s,
        ],
        axis=-1,
    )
    q = np.where(
        (k == 0)[..., None],
        qw,
        np.where((k == 1)[..., None], qx, np.where((k == 2)[..., None], qy, qz)),
    )
    q = q * np.where(q[..., 3:4] < 0, -1.0, 1.0)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotation_to_rotvec(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vectors (axis * angle [rad], ``|.| <= pi``) of rotations ``(n, 3, 3) -> (n, 3)``."""
    q = rotation_to_quat(R)
    v = q[..., :3]
    s = np.linalg.norm(v, axis=-1)
    angle = 2.0 * np.arctan2(s, q[..., 3])
    # angle / s -> 2 as s -> 0 (small-angle limit)
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-300), 2.0)
    return v * scale[..., None]


def rotvec_to_rotation(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices from rotation vectors [rad], ``(n, 3) -> (n, 3, 3)`` (Rodrigues)."""
    v = np.asarray(v, dtype=float)
    th = np.linalg.norm(v, axis=-1)
    half = 0.5 * th
    s = np.where(th > 1e-12, np.sin(half) / np.maximum(th, 1e-300), 0.5)
    q = np.concatenate([v * s[..., None], np.cos(half)[..., None]], axis=-1)
    return quat_to_rotation(q)


def shoulder_frame(
    down: ArrayLike, left: ArrayLike | None = None, forward: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Rotation ``R_fs`` whose columns are the shoulder-frame axes (x fwd, y left, z up).

    The columns are expressed in the recording's frame, so ``p_s = R_fs.T @ p_file``.

    Args:
        down: Gravity direction in the recording's frame, shape ``(3,)`` (any length).
        left: The subject's left direction (e.g. right shoulder -> left shoulder), shape ``(3,)``;
            takes precedence over ``forward``.
        forward: The subject's forward direction, shape ``(3,)``; used when ``left`` is None.
            Default: the recording's x axis (or its y axis if x is vertical).

    Returns:
        ``(3, 3)`` rotation matrix.

    Raises:
        InvalidInputError: A zero or non-finite vector, or a heading parallel to ``down``.
    """
    z = -_unit("down", down)
    if left is not None:
        y = _unit("left", left)
        y = y - (y @ z) * z
        ny = np.linalg.norm(y)
        if ny < 1e-6:
            raise InvalidInputError(
                "Expected the left direction not parallel to down, got parallel"
            )
        y /= ny
        x = np.cross(y, z)
    else:
        if forward is None:
            x = np.array([1.0, 0.0, 0.0])
            if abs(x @ z) > 0.9:
                x = np.array([0.0, 1.0, 0.0])
        else:
            x = _unit("forward", forward)
        x = x - (x @ z) * z
        nx = np.linalg.norm(x)
        if nx < 1e-6:
            raise InvalidInputError(
                "Expected the forward direction not parallel to down, got parallel"
            )
        x /= nx
        y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _unit(name: str, v: ArrayLike) -> NDArray[np.float64]:
    a = as_real_array(v, f"{name} as a finite non-zero 3-vector")
    if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-12:
        raise InvalidInputError(f"Expected {name} as a finite non-zero 3-vector, got {v!r}")
    return a / np.linalg.norm(a)


def orthonormal_hand_frame(
    along: NDArray[np.float64], thumb: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Hand frames from the wrist-to-fingers direction and the thumb direction, ``(n, 3, 3)``.

    ``-y`` = ``along`` (normalised), ``x`` = ``thumb`` made orthogonal to it, ``z = x cross y``.
    """
    y = -along / np.linalg.norm(along, axis=-1, keepdims=True)
    x = thumb - np.sum(thumb * y, axis=-1, keepdims=True) * y
    x = x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def pose_features(
    positions: ArrayLike,
    rotations: ArrayLike | None = None,
    arm_length: float | None = None,
) -> NDArray[np.float64]:
    """Model inputs from wrist positions and hand orientations in the (right-arm) shoulder frame.

    Args:
        positions: Wrist centre relative to the shoulder, in the shoulder frame [m],
            shape ``(n, 3)`` or ``(3,)``.
        rotations: Hand orientations in the shoulder frame, shape ``(n, 3, 3)`` or ``(3, 3)``;
            None for position-only features.
        arm_length: Upper arm + forearm of the subject [m]; None means the reference size
            (no scaling).

    Returns:
        ``(n, 6)`` ``[x, y, z, theta_x, theta_y, theta_z]`` ([m] at reference scale, [rad]) or
        ``(n, 3)`` without rotations (a 1-D array for a single pose).

    Raises:
        InvalidInputError: Arrays that are not real numbers or of the wrong shape, or an
            ``arm_length`` that is not a finite positive number.
    """
    p = as_real_array(positions, "positions to be real wrist positions [m]")
    if p.ndim not in (1, 2) or p.shape[-1] != 3:
        raise InvalidInputError(
            f"Expected positions to have shape (n, 3) or (3,) [m], got shape {p.shape}"
        )
    single = p.ndim == 1
    p = np.atleast_2d(p)
    if arm_length is None:
        scale = 1.0
    else:
        length = check_scalar(arm_length, "arm_length", "[m]")
        if not length > 0.0:
            raise InvalidInputError(f"Expected arm_length > 0 [m], got {arm_length!r}")
        scale = REFERENCE_ARM_LENGTH / length
    feats = p * scale
    if rotations is not None:
        R = as_real_array(rotations, "rotations to be real rotation matrices")
        if R.shape[-2:] != (3, 3) or R.size != 9 * p.shape[0]:
            raise InvalidInputError(
                f"Expected rotations to have shape ({p.shape[0]}, 3, 3) to match positions, got "
                f"shape {R.shape}"
            )
        R = R.reshape(-1, 3, 3)
        rel = np.einsum("ji,njk->nik", NEUTRAL_HAND, R)
        feats = np.concatenate([feats, rotation_to_rotvec(rel)], axis=1)
    return feats[0] if single else feats


def check_pose_mapping(
    position_scale: object = 1.0,
    hand_offset: object = (0.0, 0.0, 0.0),
    origin: object = (0.0, 0.0, 0.0),
    rotation_offset: object = None,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
    """The map ``(a p + R b - c, R Q)`` of the ``pose_predictor`` callables, checked.

    Used by :meth:`humanlike.learning.SwivelModel.pose_predictor` and
    :meth:`humanlike.datasets.ComfortPrior.pose_predictor`: ``a = position_scale`` [-],
    ``b = hand_offset`` [m] (hand frame), ``c = origin`` [m], ``Q = rotation_offset`` (3, 3).

    Returns:
        ``(a, b (3,), c (3,), Q)``, fresh arrays; ``Q`` None for the identity (not given, or
        exactly the identity).

    Raises:
        InvalidInputError: Not real numbers, a wrong shape, or NaN/inf entries.
    """
    a = as_real_array(position_scale, "position_scale to be a real number")
    b = as_real_array(hand_offset, "hand_offset to be real numbers [m]")
    c = as_real_array(origin, "origin to be real numbers [m]")
    if a.shape != () or b.shape != (3,) or c.shape != (3,):
        raise InvalidInputError(
            "Expected a scalar position_scale and hand_offset, origin of shape (3,), got shapes "
            f"{a.shape}, {b.shape}, {c.shape}"
        )
    Q = None
    if rotation_offset is not None:
        Q = as_real_array(rotation_offset, "rotation_offset to be real numbers").copy()
        if Q.shape != (3, 3):
            raise InvalidInputError(f"Expected rotation_offset of shape (3, 3), got {Q.shape}")
    if not (np.isfinite(a) and np.all(np.isfinite(b)) and np.all(np.isfinite(c))
            and (Q is None or np.all(np.isfinite(Q)))):  # fmt: skip
        raise InvalidInputError("Expected a finite pose mapping, got NaN/inf")
    if Q is not None and np.array_equal(Q, np.eye(3)):
        Q = None
    return float(a), b.copy(), c.copy(), Q
