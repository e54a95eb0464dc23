"""The OP3 upper body: ``load_op3()`` and :class:`Op3Robot` with arm and camera helpers.

Joint conventions (robots/op3/README.md): with every joint at 0 the arms point sideways
(right arm along -y, left along +y of the body frame: x forward, z up). ``r_sho_roll = -pi/2``
hangs the right arm down; ``r_sho_pitch > 0`` swings it forward. The left arm mirrors the right
through the body's x-z plane with ``l_* = -r_*`` for all three joints.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_scalar, check_vector
from humanlike.exceptions import InvalidInputError, RobotModelError
from humanlike.kinematics.resources import robot_dir
from humanlike.kinematics.robot import Robot, load_urdf
from humanlike.op3.paper import HEAD_PAN, HEAD_TILT

__all__ = [
    "Op3Robot",
    "load_op3",
    "ARM_JOINTS",
    "UPPER_ARM_RADIUS",
    "FOREARM_RADIUS",
    "HAND_RADIUS",
    "CAMERA_HFOV",
    "ArmPoints",
]

ARM_JOINTS = ("sho_pitch", "sho_roll", "el")
CAMERA_HFOV = 1.0123  # horizontal field of view of the simulated head camera [rad]
# Render geometry [m], the same numbers as robots/op3/generate_urdf.py.
UPPER_ARM_RADIUS = 0.018
FOREARM_RADIUS = 0.015
HAND_RADIUS = 0.02
BODY_BOX = ((-0.01, 0.0, 0.045), (0.09, 0.10, 0.13))  # centre, size in the body frame [m]


class ArmPoints(NamedTuple):
    """Joint centres of one arm in the body frame [m], each shape ``(3,)``."""

    shoulder: NDArray[np.float64]
    elbow: NDArray[np.float64]
    hand: NDArray[np.float64]


class Op3Robot(Robot):
    """The OP3 upper body (8 joints: head pan/tilt, both arms' shoulder pitch, roll, elbow)."""

    def joint_index(self, name: str) -> int:
        """Index in ``q`` of a joint, e.g. ``"r_sho_roll"``.

        Raises:
            InvalidInputError: Unknown joint; the message lists the joints.
        """
        if not self.model.existJointName(name):
            raise InvalidInputError(
                f"unknown OP3 joint {name!r}; expected one of {self.joint_names}"
            )
        return int(self.model.joints[self.model.getJointId(name)].idx_q)

    def symmetric_q(
        self,
        pitch: float,
        roll: float,
        elbow: float,
        head: tuple[float, float] = (HEAD_PAN, HEAD_TILT),
    ) -> NDArray[np.float64]:
        """A configuration, shape ``(8,)``, with both arms mirrored (``l_* = -r_*``).

        Args:
            pitch: ``r_sho_pitch`` [rad].
            roll: ``r_sho_roll`` [rad].
            elbow: ``r_el`` [rad].
            head: ``(head_pan, head_tilt)`` [rad].

        Raises:
            InvalidInputError: An angle that is not a finite number (NaN went into ``q``), or
                ``head`` not two of them. Angles beyond the joint limits are kept (the renderer
                draws them; the operator and the closed loop clip to the limits).
        """
        named = ((pitch, "pitch"), (roll, "roll"), (elbow, "elbow"))
        values = [check_scalar(v, n, "[rad]") for v, n in named]
        head_pt = check_vector(head, 2, "head (pan, tilt)", "[rad]")
        q = np.zeros(self.nq)
        for j, v in zip(ARM_JOINTS, values, strict=True):
            q[self.joint_index("r_" + j)] = v
            q[self.joint_index("l_" + j)] = -v
        q[self.joint_index("head_pan")] = head_pt[0]
        q[self.joint_index("head_tilt")] = head_pt[1]
        return q

    def right_arm(self, q: ArrayLike) -> NDArray[np.float64]:
        """``(r_sho_pitch, r_sho_roll, r_el)`` [rad] of a configuration, shape ``(3,)``."""
        qa = self.check_q(q)
        return np.array([qa[self.joint_index("r_" + j)] for j in ARM_JOINTS])

    def arm_points(self, q: ArrayLike) -> dict[str, ArmPoints]:
        """Shoulder (roll joint), elbow and hand centres of both arms in the body frame [m].

        Args:
            q: Configuration [rad], shape ``(8,)``.

        Returns:
            ``{"r": ArmPoints, "l": ArmPoints}``.
        """
        qa = self.check_q(q)
        pin.framesForwardKinematics(self.model, self.data, qa)
        out = {}
        for side in ("r", "l"):
            jr = self.model.getJointId(f"{side}_sho_roll")
            je = self.model.getJointId(f"{side}_el")
            hand = self.data.oMf[self.frame_id(f"{side}_hand")].translation
            out[side] = ArmPoints(
                np.array(self.data.oMi[jr].translation),
                np.array(self.data.oMi[je].translation),
                np.array(hand),
            )
        return out

    def camera_pose(self, q: ArrayLike) -> pin.SE3:
        """Placement of the camera's optical frame (z forward, x right, y down) in the body.

        Args:
            q: Configuration [rad], shape ``(8,)``.

        Returns:
            The body <- camera ``pinocchio.SE3`` (translation [m]).
        """
        return self.frame_placement(q, "cam_optical")


def load_op3(**kwargs) -> Op3Robot:
    """Load the OP3 upper body of ``robots/op3/op3.urdf``.

    Returns:
        An :class:`Op3Robot` with ``nq == 8``.

    Raises:
        RobotModelError: The URDF is missing, corrupt, or has another structure.
        InvalidInputError: An unexpected keyword argument was passed.
    """
    if kwargs:
        raise InvalidInputError(f"load_op3 takes no options, got {sorted(kwargs)}")
    path = robot_dir("op3") / "op3.urdf"
    model = load_urdf(path)
    if model.nq != 8:
        raise RobotModelError(f"{path}: expected an OP3 model with 8 joints, got nq={model.nq}")
    for frame in ("r_hand", "l_hand", "cam_optical"):
        if not model.existFrame(frame):
            raise RobotModelError(f"{path}: expected frame {frame!r}")
    return Op3Robot("op3", model, path, "ROBOTIS OP3-like upper body: arms, head, camera")
