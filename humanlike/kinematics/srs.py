"""``SRSArm``: a 7-DoF spherical-revolute-spherical arm with its swivel angle and analytic IK."""

from __future__ import annotations

from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_pose, check_scalar
from humanlike._jit import kernel
from humanlike.exceptions import RobotModelError
from humanlike.kinematics.robot import Robot
from humanlike.kinematics.srs_ik import SRSGeometry, solve_srs_ik, srs_ik_branches
from humanlike.swivel.geometry import (
    DOWN,
    check_swivel_conditioning,
    swivel_gradient_kernel,
    swivel_scalar,
)

__all__ = ["ArmFrames", "SRSArm", "as_pose", "swivel_jacobian_kernel"]


@kernel
def swivel_jacobian_kernel(J, shoulder, elbow, wrist, reference, n_e, n_w, jac):
    """psi, its conditioning and J_psi = d psi / d q (into ``jac``, ``(nv,)``) of an S-R-S arm.

    ``J`` (6, nv) are pinocchio's world-frame joint Jacobians (``computeJointJacobians``: the
    velocity of the point at the root origin, then omega). A point ``x`` carried by joint ``j``
    moves with ``v_j + omega_j x x``, so ``g . xdot = [g, x x g] . J[:, j]`` for the joints that
    carry it: the first ``n_e`` columns move the elbow centre, the first ``n_w`` the wrist
    centre; the shoulder centre is fixed. Returns ``(psi, conditioning)``; psi and ``jac`` are 0
    where the conditioning is 0 (see :func:`~humanlike.swivel.geometry.swivel_gradient_kernel`).
    """
    gE = np.empty(3)
    gW = np.empty(3)
    psi, cond = swivel_gradient_kernel(shoulder, elbow, wrist, reference, gE, gW)
    E, W = elbow, wrist
    cW0 = W[1] * gW[2] - W[2] * gW[1]
    cW1 = W[2] * gW[0] - W[0] * gW[2]
    cW2 = W[0] * gW[1] - W[1] * gW[0]
    cE0 = E[1] * gE[2] - E[2] * gE[1]
    cE1 = E[2] * gE[0] - E[0] * gE[2]
    cE2 = E[0] * gE[1] - E[1] * gE[0]
    for j in range(J.shape[1]):
        a = 0.0
        if j < n_w:
            a += gW[0] * J[0, j] + gW[1] * J[1, j] + gW[2] * J[2, j]
            a += cW0 * J[3, j] + cW1 * J[4, j] + cW2 * J[5, j]
        if j < n_e:
            a += gE[0] * J[0, j] + gE[1] * J[1, j] + gE[2] * J[2, j]
            a += cE0 * J[3, j] + cE1 * J[4, j] + cE2 * J[5, j]
        jac[j] = a
    return psi, cond


class ArmFrames(NamedTuple):
    """Names of the operational frames of an S-R-S arm (frames of ``SRSArm.model``)."""

    shoulder: str
    elbow: str
    wrist: str
    hand: str


def as_pose(hand_pose: pin.SE3 | ArrayLike, name: str = "hand_pose"):
    """Validate a hand pose and return ``(R, p)``: rotation ``(3, 3)`` and position [m] ``(3,)``.

    Accepts a ``pinocchio.SE3`` or a homogeneous 4x4 matrix whose rotation block is a rotation.

    Raises:
        InvalidInputError: Wrong type or shape, non-finite entries, or a non-rotation block
            (:func:`humanlike._checks.check_pose`).
    """
    return check_pose(hand_pose, name)


class SRSArm(Robot):
    """A 7-DoF S-R-S arm: joints 1-3 meet at the shoulder centre, 4 is the elbow, 5-7 meet at
    the wrist centre (axis 5 along the forearm).

    Frames ``shoulder_center``, ``elbow_center``, ``wrist_center`` and ``hand_frame`` are
    operational frames of ``model``. All positions are in the model's root frame [m].

    Attributes:
        frames: :class:`ArmFrames`, the names of the shoulder, elbow, wrist and hand frames.
        hand_frame: Name of the hand (flange) frame.
        swivel_reference: Unit vector defining psi = 0 (default gravity down, ``(0, 0, -1)``).
        geometry: Zero-configuration :class:`~humanlike.kinematics.srs_ik.SRSGeometry`.
    """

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
    ) -> None:
        if model.nq != 7 or model.nv != 7:
            raise RobotModelError(f"{name}: an S-R-S arm needs nq = nv = 7, got nq={model.nq}")
        for frame_name, joint in (
            ("shoulder_center", shoulder_joint),
            ("elbow_center", elbow_joint),
            ("wrist_center", wrist_joint),
        ):
            if not model.existJointName(joint):
                raise RobotModelError(f"{name}: joint {joint!r} not in model {list(model.names)}")
            if not model.existFrame(frame_name):
                jid = model.getJointId(joint)
                fid = model.getFrameId(joint)
                model.addFrame(
                    pin.Frame(frame_name, jid, fid, pin.SE3.Identity(), pin.FrameType.OP_FRAME)
                )
        super().__init__(name, model, urdf_path, description)
        self.hand_frame = hand_frame
        self.frames = ArmFrames("shoulder_center", "elbow_center", "wrist_center", hand_frame)
        self._hand_id = self.frame_id(hand_frame)
        self._js = model.getJointId(shoulder_joint)
        self._je = model.getJointId(elbow_joint)
        self._jw = model.getJointId(wrist_joint)
        # number of leading velocity columns that move the elbow / wrist centre
        self._nE = model.joints[self._je].idx_v + 1
        self._nW = model.joints[self._jw].idx_v + 1
        ref = np.asarray(swivel_reference, dtype=float)
        self.swivel_reference = ref / np.linalg.norm(ref)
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

    # ------------------------------------------------------------------ kinematics
    def centres(self, q: ArrayLike) -> tuple[NDArray, NDArray, NDArray]:
        """Shoulder, elbow and wrist centres S, E, W [m] (each shape ``(3,)``) at ``q``."""
        qa = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, qa)
        d = self.data
        return (
            np.array(d.oMi[self._js].translation),
            np.array(d.oMi[self._je].translation),
            np.array(d.oMi[self._jw].translation),
        )

    def fk(self, q: ArrayLike) -> pin.SE3:
        """Hand (flange) placement in the root frame at ``q`` [rad]."""
        qa = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, qa)
        return pin.SE3(pin.updateFramePlacement(self.model, self.data, self._hand_id))

    def swivel(self, q: ArrayLike) -> float:
        """Swivel angle psi [rad] in (-pi, pi] at configuration ``q`` [rad], shape ``(7,)``.

        Raises:
            DegenerateGeometryError: Elbow stretched, or reference parallel to S-W.
        """
        qa = self.check_q(q)
        pin.forwardKinematics(self.model, self.data, qa)
        oMi = self.data.oMi
        return swivel_scalar(
            oMi[self._js].translation,
            oMi[self._je].translation,
            oMi[self._jw].translation,
            self.swivel_reference,
        )

    def swivel_jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """D psi / d q [rad/rad], shape ``(7,)``, analytic (chain rule through S, E, W).

        Raises:
            DegenerateGeometryError: psi is undefined at ``q``.
        """
        return self.swivel_and_jacobian(self.check_q(q))[1]

    def swivel_and_jacobian(self, q: NDArray[np.float64]) -> tuple[float, NDArray[np.float64]]:
        """Psi [rad] and d psi / d q (shape ``(7,)``) in one pass; ``q`` is trusted.

        Intended for the control loop (one kinematics pass, no validation).
        """
        m, d = self.model, self.data
        J = pin.computeJointJacobians(m, d, q)  # (6, 7): [v at the root origin; omega]
        oMi = d.oMi
        jac = np.empty(m.nv)
        psi, cond = swivel_jacobian_kernel(
            J,
            oMi[self._js].translation,
            oMi[self._je].translation,
            oMi[self._jw].translation,
            self.swivel_reference,
            self._nE,
            self._nW,
            jac,
        )
        check_swivel_conditioning(cond)
        return float(psi), jac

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
        R, p = check_pose(hand_pose, "hand_pose")
        psi = check_scalar(psi, "psi", "[rad]")
        seed = 0.5 * (self.lower + self.upper) if q_seed is None else self.check_q(q_seed, "q_seed")
        return solve_srs_ik(self.geometry, R, p, psi, seed)

    def ik_all(self, hand_pose: pin.SE3 | ArrayLike, psi: float) -> list[NDArray[np.float64]]:
        """Every IK branch (up to 8) for the pose and psi, ignoring joint limits."""
        R, p = check_pose(hand_pose, "hand_pose")
        return srs_ik_branches(self.geometry, R, p, check_scalar(psi, "psi", "[rad]"))
