"""``load_arm``: any 7-DoF arm from a URDF, with the shoulder, elbow and wrist points named."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from humanlike._io import as_path
from humanlike.exceptions import InvalidInputError, RobotModelError
from humanlike.kinematics.arm import Arm, PointSpec
from humanlike.kinematics.robot import load_urdf
from humanlike.swivel.geometry import DOWN

__all__ = ["load_arm", "reduce_to_chain"]


def reduce_to_chain(model: pin.Model, hand: str, name: str = "arm") -> pin.Model:
    """The chain from the root to the hand frame's joint; every other joint (a gripper's
    fingers, another limb) locked at its neutral position with ``pinocchio.buildReducedModel``.

    Raises:
        RobotModelError: ``hand`` is not a frame of ``model``.
    """
    if not model.existFrame(hand):
        frames = [f.name for f in model.frames]
        raise RobotModelError(f"{name}: hand frame {hand!r} not in the URDF; frames are {frames}")
    chain = set(model.supports[model.frames[model.getFrameId(hand)].parentJoint])
    lock = [j for j in range(1, model.njoints) if j not in chain]
    if not lock:
        return model
    return pin.buildReducedModel(model, lock, pin.neutral(model))


def load_arm(
    urdf: str | Path,
    *,
    shoulder: PointSpec,
    elbow: PointSpec,
    wrist: PointSpec,
    hand: str,
    name: str | None = None,
    home: ArrayLike | None = None,
    swivel_reference: ArrayLike = DOWN,
) -> Arm:
    """Load a user's 7-DoF arm from a URDF.

    The joints that do not carry the hand (gripper fingers, other branches) are locked at their
    neutral position; what remains must be a serial chain of 7 one-DoF joints.

    Args:
        urdf: Path of the URDF file.
        shoulder: Shoulder point S: a joint or frame name (the point at its origin) or
            ``(name, offset)`` with ``offset`` [m], shape ``(3,)``, in that frame's axes.
        elbow: Elbow point E, as ``shoulder``.
        wrist: Wrist point W, as ``shoulder``.
        hand: Name of the frame the hand task controls (on the last link).
        name: Robot name (default the URDF's robot name).
        home: Home configuration [rad], shape ``(7,)`` (default the middle of the joint ranges).
        swivel_reference: Unit vector defining psi = 0 (default gravity down).

    Returns:
        An :class:`~humanlike.kinematics.Arm` (numeric IK; no closed form).

    Raises:
        RobotModelError: Not a path, a missing or corrupt URDF, unknown names or point specs
            that are not names, or a robot that is not a 7-DoF serial arm (the message gives
            its joints).
        InvalidInputError: A ``name`` that is not text, a malformed offset, ``home`` or
            ``swivel_reference`` (zero included).
    """
    if name is not None and not isinstance(name, str):
        raise InvalidInputError(f"Expected the robot name as text, got {type(name).__name__}")
    path = as_path(urdf, "URDF file", RobotModelError)
    full = load_urdf(path)
    robot_name = name or str(full.name) or path.stem
    model = reduce_to_chain(full, hand, robot_name)
    return Arm(
        robot_name,
        model,
        shoulder=shoulder,
        elbow=elbow,
        wrist=wrist,
        hand_frame=hand,
        urdf_path=path,
        description=f"7-DoF arm from {path.name}",
        swivel_reference=np.asarray(swivel_reference, dtype=float),
        home=home,
    )
