"""``SRSArm``: a 7-DoF spherical-revolute-spherical arm with its swivel angle and analytic IK."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_scalar
from humanlike.exceptions import RobotModelError
from humanlike.kinematics.arm import Arm, ArmFrames, as_pose, swivel_jacobian_kernel
from humanlike.kinematics.srs_ik import SRSGeometry, solve_srs_ik, srs_ik_branches
from humanlike.swivel.geometry import DOWN

__all__ = ["ArmFrames", "SRSArm", "as_pose", "swivel_jacobian_kernel"]


class SRSArm(Arm):
    """A 7-DoF S-R-S arm: joints 1-3 meet at the shoulder centre, 4 is the elbow, 5-7 meet at
    the wrist centre (axis 5 along the forearm). An :class:`~humanlike.kinematics.Arm` whose
    points are the joint origins of ``shoulder_joint``, ``elbow_joint`` and ``wrist_joint``,
    with closed-form inverse kinematics.

    Frames ``shoulder_center``, ``elbow_center``, ``wrist_center`` and ``hand_frame`` are
    operational frames of ``model``. All positions are in the model's root frame [m].

    Attributes:
        frames: :class:`ArmFrames`, the names of the shoulder, elbow, wrist and hand frames.
        hand_frame: Name of the hand (flange) frame.
        swivel_reference: Unit vector defining psi = 0 (default gravity down, ``(0, 0, -1)``).
        geometry: Zero-configuration :class:`~humanlike.kinematics.srs_ik.SRSGeometry`.

    Raises:
        RobotModelError: Not a 7-DoF serial arm (see :class:`~humanlike.kinematics.Arm`), an
            unknown joint, or axes that do not meet as an S-R-S arm's do.
    """

    has_closed_form_ik = True

    def __init__(
        self,
        name: str,
        model: pin.Model,
        *,
        shoulder_joint: str,
        elbow_joint: str,
        wrist_joint: str,
        hand_frame: str,
        urdf_path: Path | None = None,
        description: str = "",
        swivel_reference: ArrayLike = DOWN,
        home: ArrayLike | None = None,
    ) -> None:
        for joint in (shoulder_joint, elbow_joint, wrist_joint):
            if not model.existJointName(joint):
                raise RobotModelError(f"{name}: joint {joint!r} not in model {list(model.names)}")
        super().__init__(
            name,
            model,
            shoulder=shoulder_joint,
            elbow=elbow_joint,
            wrist=wrist_joint,
            hand_frame=hand_frame,
            urdf_path=urdf_path,
            description=description,
            swivel_reference=swivel_reference,
            home=home,
        )
        self._js, self._je, self._jw = self.point_joints
        self.geometry = self._zero_geometry()

    # ------------------------------------------------------------------ geometry
    def _zero_geometry(self) -> SRSGeometry:
        m, d = self.model, self.data
        q0 = pin.neutral(m)
        pin.forwardKinematics(m, d, q0)
        pin.updateFramePlacements(m, d)
        J = pin.computeJointJacobians(m, d, q0)
        axes = np.array(J[3:, :].T)  # angular part of each joint's spatial axis at q = 0
        S = np.array(d.oMi[self._js].translation)
        geo = SRSGeometry(
            axes=axes,
            shoulder=S,
            elbow0=np.array(d.oMi[self._je].translation),
            wrist0=np.array(d.oMi[self._jw].translation),
            hand0_rot=np.array(d.oMf[self._hand_id].rotation),
            hand0_pos=np.array(d.oMf[self._hand_id].translation),
            lower=self.lower.copy(),
            upper=self.upper.copy(),
            reference=self.swivel_reference,
        )
        self._check_srs(geo)
        return geo

    def _check_srs(self, geo: SRSGeometry) -> None:
        J = np.array(pin.computeJointJacobians(self.model, self.data, pin.neutral(self.model)))
        lin = J[:3, :]

        # For a revolute joint with unit axis w through point c, v = -w x c (spatial velocity at
        # the origin): the axis passes through point p iff v + w x p = 0.
        def through(i: int, p: NDArray[np.float64]) -> bool:
            return bool(np.linalg.norm(lin[:, i] + np.cross(geo.axes[i], p)) < 1e-9)

        checks = [through(i, geo.shoulder) for i in range(3)]
        checks += [through(3, geo.elbow0)]
        checks += [through(i, geo.wrist0) for i in range(4, 7)]
        if not all(checks):
            raise RobotModelError(
                f"{self.name}: not an S-R-S arm (axes 1-3 must meet at the shoulder centre, 4 "
                f"pass through the elbow, 5-7 meet at the wrist centre); checks {checks}"
            )
        if geo.upper_arm < 1e-6 or geo.forearm < 1e-6:
            raise RobotModelError(f"{self.name}: upper arm or forearm of zero length")

    @property
    def upper_arm_length(self) -> float:
        """Shoulder-to-elbow distance [m]."""
        return self.geometry.upper_arm

    @property
    def forearm_length(self) -> float:
        """Elbow-to-wrist distance [m]."""
        return self.geometry.forearm

    def ik(
        self,
        hand_pose: pin.SE3 | ArrayLike,
        psi: float,
        q_seed: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """Closed-form inverse kinematics for a hand pose and a swivel angle.

        Args:
            hand_pose: Target hand (flange) pose in the root frame: ``pinocchio.SE3`` or 4x4.
            psi: Swivel angle [rad].
            q_seed: Configuration [rad], shape ``(7,)``; the branch nearest to it is returned.
                Default: the middle of the joint ranges.

        Returns:
            q [rad], shape ``(7,)``, within the joint limits.

        Raises:
            InvalidInputError: Malformed pose, psi or seed.
            UnreachablePoseError: The wrist centre is out of reach.
            JointLimitError: Every branch violates a joint limit.
            DegenerateGeometryError: psi undefined (reference parallel to shoulder-wrist axis).
        """
        R, p = as_pose(hand_pose, "hand_pose")
        psi = check_scalar(psi, "psi", "[rad]")
        seed = 0.5 * (self.lower + self.upper) if q_seed is None else self.check_seed(q_seed)
        return solve_srs_ik(self.geometry, R, p, psi, seed)

    def ik_all(self, hand_pose: pin.SE3 | ArrayLike, psi: float) -> list[NDArray[np.float64]]:
        """Every IK branch (up to 8) for the pose and psi, ignoring joint limits."""
        R, p = as_pose(hand_pose, "hand_pose")
        return srs_ik_branches(self.geometry, R, p, check_scalar(psi, "psi", "[rad]"))
