"""The 7-DoF human arm, reduced from example-robot-data's ``human_description`` model.

The full-body URDF (BSD-2-Clause, Gepetto team) is y-up with the limb axes along -y. Here one
arm is cut out with ``pinocchio.buildReducedModel`` (every other joint locked at zero) and
re-rooted at its shoulder centre, in a frame with **x forward, y to the subject's left, z up**
(so gravity is ``(0, 0, -1)``). Joints, in order: shoulder Z, X, Y (one centre), elbow Z
(flexion), forearm rotation Y (pronation/supination, axis along the forearm), wrist Z, X.

The parametric variant rescales the segments: ``upper_arm`` (shoulder to elbow centre, default
0.276 m), ``forearm`` (elbow to wrist centre, default 0.287 m) and ``hand`` (wrist centre to the
``hand`` frame at the palm centre, default 0.08 m; our estimate, see robots/README). Inertias are
kept from the source model (this arm is for kinematics; do not trust its dynamics).
"""

from __future__ import annotations

import math
import numbers
from functools import lru_cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from humanlike.exceptions import InvalidInputError, RobotModelError
from humanlike.kinematics.resources import example_robot_data_path
from humanlike.kinematics.robot import load_urdf
from humanlike.kinematics.srs import SRSArm

__all__ = [
    "DEFAULT_UPPER_ARM",
    "DEFAULT_FOREARM",
    "DEFAULT_HAND",
    "human_urdf_path",
    "load_human_arm",
    "load_human_right_arm",
    "load_human_left_arm",
]

DEFAULT_UPPER_ARM = 0.276
DEFAULT_FOREARM = 0.287
DEFAULT_HAND = 0.08

_ARM_JOINTS = ["shoulder_Z", "shoulder_X", "shoulder_Y", "elbow_Z", "elbow_Y", "wrist_Z", "wrist_X"]
# Source frame (x forward, y up, z to the subject's right) -> arm root frame (x fwd, y left, z up).
_TO_Z_UP = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def human_urdf_path() -> Path:
    """Path of example-robot-data's ``human.urdf``.

    Raises:
        RobotModelError: example-robot-data is not installed or lacks the human model.
    """
    return example_robot_data_path("human_description/robots/human.urdf")


@lru_cache(maxsize=1)
def _full_model() -> pin.Model:
    return load_urdf(human_urdf_path())


def _positive_length(name: str, value: float) -> float:
    real = isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))
    v = float(value) if real else math.nan  # text, None, arrays and booleans are refused
    if not np.isfinite(v) or not 0.01 <= v <= 1.0:
        raise InvalidInputError(f"Expected {name} in [0.01, 1.0] m, got {value!r}")
    return v


def load_human_arm(
    side: str = "right",
    upper_arm: float = DEFAULT_UPPER_ARM,
    forearm: float = DEFAULT_FOREARM,
    hand: float = DEFAULT_HAND,
) -> SRSArm:
    """Build the 7-DoF human arm model of one side, rooted at its shoulder centre.

    Args:
        side: ``"right"`` or ``"left"``.
        upper_arm: Shoulder centre to elbow centre [m].
        forearm: Elbow centre to wrist centre [m].
        hand: Wrist centre to the ``hand`` frame (palm centre) [m].

    Returns:
        An :class:`~humanlike.kinematics.SRSArm` named ``human_<side>_arm``, hand frame ``hand``.
    """
    if side not in ("right", "left"):
        raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")
    L1 = _positive_length("upper_arm", upper_arm)
    L2 = _positive_length("forearm", forearm)
    L3 = _positive_length("hand", hand)
    full = _full_model()
    keep = {f"{side}_{j}" for j in _ARM_JOINTS}
    missing = keep - set(full.names)
    if missing:
        raise RobotModelError(f"human.urdf lacks the joints {sorted(missing)}")
    lock = [full.getJointId(n) for n in full.names[1:] if n not in keep]
    model = pin.buildReducedModel(full, lock, pin.neutral(full))
    if list(model.names)[1:] != [f"{side}_{j}" for j in _ARM_JOINTS]:
        raise RobotModelError(f"unexpected joint order after reduction: {list(model.names)}")
    # Re-root at the shoulder centre with a z-up frame.
    placement = model.jointPlacements[1]
    model.jointPlacements[1] = pin.SE3(_TO_Z_UP @ placement.rotation, np.zeros(3))
    # Subject-specific segment lengths: the limb runs along -y in each joint frame.
    model.jointPlacements[4] = pin.SE3(np.eye(3), np.array([0.0, -L1, 0.0]))
    model.jointPlacements[6] = pin.SE3(np.eye(3), np.array([0.0, -L2, 0.0]))
    wrist_x = model.getJointId(f"{side}_wrist_X")
    model.addFrame(
        pin.Frame(
            "hand",
            wrist_x,
            model.getFrameId(f"{side}_wrist_X"),
            pin.SE3(np.eye(3), np.array([0.0, -L3, 0.0])),
            pin.FrameType.OP_FRAME,
        )
    )
    return SRSArm(
        f"human_{side}_arm",
        model,
        shoulder_joint=f"{side}_shoulder_Z",
        elbow_joint=f"{side}_elbow_Z",
        wrist_joint=f"{side}_wrist_Z",
        hand_frame="hand",
        urdf_path=human_urdf_path(),
        description=f"human {side} arm (upper arm {L1} m, forearm {L2} m, hand {L3} m)",
    )


def load_human_right_arm(**kwargs: float) -> SRSArm:
    """The right human arm; keyword arguments as :func:`load_human_arm`."""
    return load_human_arm("right", **kwargs)


def load_human_left_arm(**kwargs: float) -> SRSArm:
    """The left human arm; keyword arguments as :func:`load_human_arm`."""
    return load_human_arm("left", **kwargs)
