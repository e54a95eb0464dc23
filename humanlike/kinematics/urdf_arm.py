"""``load_arm``: any 7-DoF arm from a URDF, with the shoulder, elbow and wrist points named."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path
from types import FrameType

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from humanlike._io import as_path
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError, RobotModelError
from humanlike.kinematics.arm import Arm, PointSpec
from humanlike.kinematics.robot import load_urdf
from humanlike.swivel.geometry import DOWN

__all__ = ["HomeConfigurationWarning", "load_arm", "reduce_to_chain"]

SWIVEL_NULLSPACE_MIN = 0.1
"""Least ``|J_psi n|`` [rad/rad] (``n`` the unit null vector of the hand Jacobian) at which
:func:`load_arm` takes its default home (the middle of the joint ranges) without a warning: the
hand's null space must move the elbow there. The Panda's home has 0.63, the LWR4's 0.73; the
middle of the Panda's ranges (q2 = 0: joint axes 1 and 3 aligned) has 0."""


class HomeConfigurationWarning(UserWarning):
    """The default home of a URDF arm (the middle of its joint ranges) is a poor start: psi is
    undefined there or the hand's null space does not move the elbow (aligned joint axes, a
    singular hand Jacobian). Pass ``home=`` (``robots/panda/README.md`` says how its home was
    chosen).
    """


def reduce_to_chain(model: pin.Model, hand: str, name: str = "arm") -> pin.Model:
    """The chain from the root to the hand frame's joint; every other joint (a gripper's
    fingers, another limb) locked at its neutral position with ``pinocchio.buildReducedModel``.

    Raises:
        RobotModelError: ``hand`` is not a frame name of ``model``.
    """
    if not isinstance(hand, str):
        raise RobotModelError(f"{name}: expected the hand frame named by a string, got {hand!r}")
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
        home: Home configuration [rad], shape ``(7,)``, where the scenarios start (default the
            middle of the joint ranges, which on many arms aligns two joint axes: a
            :class:`HomeConfigurationWarning` then says so; choose ``home`` as
            ``robots/panda/README.md`` does).
        swivel_reference: Unit vector defining psi = 0 (default gravity down).

    Returns:
        An :class:`~humanlike.kinematics.Arm` (numeric IK; no closed form).

    Raises:
        RobotModelError: Not a path, a missing or corrupt URDF, unknown names or point specs
            that are not names, or a robot that is not a 7-DoF serial arm (the message gives
            its joints), a ``hand`` that is not a frame name.
        InvalidInputError: A ``name`` that is not text, a malformed offset, ``home`` or
            ``swivel_reference`` (zero included).
    """
    if name is not None and not isinstance(name, str):
        raise InvalidInputError(f"Expected the robot name as text, got {type(name).__name__}")
    path = as_path(urdf, "URDF file", RobotModelError)
    full = load_urdf(path)
    robot_name = name or str(full.name) or path.stem
    model = reduce_to_chain(full, hand, robot_name)
    arm = Arm(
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
    if home is None:
        _check_default_home(arm)
    return arm


def _caller_level() -> int:
    """``stacklevel`` of the first frame outside the humanlike package, seen from the caller
    of this function (so a warning names the user's ``load_robot`` line, not ours).
    """
    package = str(Path(__file__).resolve().parents[1])
    frame: FrameType | None = sys._getframe(1)
    level = 1
    while frame is not None and frame.f_code.co_filename.startswith(package):
        frame, level = frame.f_back, level + 1
    return level


def _check_default_home(arm: Arm) -> None:
    """Warn (:class:`HomeConfigurationWarning`) where the middle of the joint ranges is a poor
    home: psi undefined, or the hand's null space not moving the elbow.
    """
    q = arm.home
    advice = (
        "the scenarios start there (hold the hand, sweep psi); pass home= a configuration "
        "away from aligned joint axes and the limits (robots/panda/README.md, 'The home "
        "configuration', says how the Panda's was chosen)"
    )
    where = f"{arm.name}: the default home (the middle of the joint ranges, {np.round(q, 3)})"
    try:
        jpsi = arm.swivel_jacobian(q)
    except DegenerateGeometryError:
        warnings.warn(
            f"{where} leaves psi undefined (elbow on the shoulder-wrist line): {advice}",
            HomeConfigurationWarning,
            stacklevel=_caller_level(),
        )
        return
    J = pin.computeFrameJacobian(
        arm.model, arm.data, q, arm.frame_id(arm.hand_frame), pin.LOCAL_WORLD_ALIGNED
    )
    _, sv, Vt = np.linalg.svd(J)
    gain = float(abs(jpsi @ Vt[-1]))
    if sv[-1] < 1e-3 * sv[0] or gain < SWIVEL_NULLSPACE_MIN:
        warnings.warn(
            f"{where} is singular for the swivel task: the hand's null space moves psi by "
            f"{gain:.3g} rad/rad, expected at least {SWIVEL_NULLSPACE_MIN} (two joint axes "
            f"aligned, or the hand Jacobian singular: smallest singular value {sv[-1]:.3g}); "
            f"{advice}",
            HomeConfigurationWarning,
            stacklevel=_caller_level(),
        )
