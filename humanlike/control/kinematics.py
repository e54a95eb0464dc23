"""One kinematics pass per control cycle: hand pose, hand Jacobian, swivel angle and its Jacobian.

:meth:`ArmKinematics.compute` fills an :class:`ArmState` with a single
``pinocchio.computeJointJacobians`` call; every task then reads from it, so that no task runs
forward kinematics again (the pink ``Configuration`` idea).

psi, its conditioning and J_psi come from
:func:`humanlike.kinematics.srs.swivel_jacobian_kernel` (the one behind
``SRSArm.swivel_and_jacobian``) on the world-frame joint Jacobians of
``computeJointJacobians``, inside one compiled kernel per cycle. Pinocchio's placements are
read through views into its data taken once at construction (they follow every
``computeJointJacobians``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.exceptions import RobotModelError
from humanlike.kinematics.srs import swivel_jacobian_kernel

__all__ = ["ArmState", "ArmKinematics"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ArmState(NamedTuple):
    """Kinematic quantities of one configuration, shared by every task of a control cycle.

    Attributes:
        q: Configuration [rad], shape ``(7,)``.
        hand_position: Hand (flange) position in the base frame [m], shape ``(3,)``.
        hand_rotation: Hand orientation in the base frame, shape ``(3, 3)``.
        hand_jacobian: Hand Jacobian, LOCAL_WORLD_ALIGNED (rows: linear [m/rad], angular
            [rad/rad]), shape ``(6, 7)``.
        psi: Swivel angle [rad] in (-pi, pi] (0 where undefined, see ``swivel_conditioning``).
        swivel_jacobian: dpsi/dq [rad/rad], shape ``(7,)`` (zero where psi is undefined).
        swivel_conditioning: ``min(sin angle(u, r), sin angle(u, v))`` [-]; psi is undefined at
            0 and ill-conditioned near it.
        shoulder: Shoulder centre S [m], shape ``(3,)``.
        elbow: Elbow centre E [m], shape ``(3,)``.
        wrist: Wrist centre W [m], shape ``(3,)``.
    """

    q: NDArray[np.float64]
    hand_position: NDArray[np.float64]
    hand_rotation: NDArray[np.float64]
    hand_jacobian: NDArray[np.float64]
    psi: float
    swivel_jacobian: NDArray[np.float64]
    swivel_conditioning: float
    shoulder: NDArray[np.float64]
    elbow: NDArray[np.float64]
    wrist: NDArray[np.float64]


@kernel
def _arm_state_kernel(J, views, reference, n_e, n_w, E, W, p, R, jac):
    """E, W, the hand pose copied from ``views`` (shoulder, elbow, wrist, hand position, hand
    rotation rows); J_psi into ``jac``; returns ``(psi, conditioning)``.
    """
    shoulder, elbow_view, wrist_view, hand_view, rot_view = views
    for i in range(3):
        E[i] = elbow_view[i]
        W[i] = wrist_view[i]
        p[i] = hand_view[i]
        for j in range(3):
            R[i, j] = rot_view[i, j]
    return swivel_jacobian_kernel(J, shoulder, E, W, reference, n_e, n_w, jac)


class ArmKinematics:
    """Computes :class:`ArmState` for an :class:`~humanlike.kinematics.SRSArm` on its own data.

    Args:
        arm: The arm (an :class:`~humanlike.kinematics.SRSArm`).
        data: Pinocchio data to use; default a fresh ``arm.model.createData()`` so that the
            controller never disturbs ``arm.data``.
    """

    def __init__(self, arm, data: pin.Data | None = None) -> None:
        self.arm = arm
        self.model = m = arm.model
        self.data = d = m.createData() if data is None else data
        self.hand_id = arm.frame_id(arm.hand_frame)
        self.shoulder_id = arm.frame_id("shoulder_center")
        self.elbow_id = arm.frame_id("elbow_center")
        self.wrist_id = arm.frame_id("wrist_center")
        self.reference = np.ascontiguousarray(arm.swivel_reference, dtype=np.float64)
        self.elbow_joint = m.frames[self.elbow_id].parentJoint
        self.wrist_joint = m.frames[self.wrist_id].parentJoint
        for fid in (self.elbow_id, self.wrist_id):
            if not m.frames[fid].placement.isIdentity():
                raise RobotModelError(
                    "Expected the elbow/wrist centre frames at their joint origins"
                )
        # columns of J that move E and W: the joints up to (and including) their parent joint
        self._n_w = m.joints[self.wrist_joint].idx_v + 1
        self._n_e = m.joints[self.elbow_joint].idx_v + 1
        # S is fixed in the base frame on an S-R-S arm (checked by SRSArm)
        d0 = m.createData()
        pin.framesForwardKinematics(m, d0, pin.neutral(m))
        self._shoulder = np.array(d0.oMf[self.shoulder_id].translation)
        # views into this data's placements (they follow every kinematics update)
        oMh = d.oMf[self.hand_id]
        self._views = (
            self._shoulder,
            d.oMi[self.elbow_joint].translation,
            d.oMi[self.wrist_joint].translation,
            oMh.translation,
            oMh.rotation,
        )
        self._buffers = (np.empty(3), np.empty(3), np.empty(3), np.empty((3, 3)), np.empty(m.nv))

    def compute(self, q: NDArray[np.float64], reuse: bool = False) -> ArmState:
        """Fill an :class:`ArmState` at the trusted configuration ``q`` [rad], shape ``(7,)``.

        Args:
            q: Configuration [rad] (kept by reference in the state).
            reuse: Write the state's arrays into buffers owned by this object (the control loop's
                path: the state is then valid until the next ``reuse=True`` call); default
                fresh arrays.
        """
        m, d = self.model, self.data
        J = pin.computeJointJacobians(m, d, q)  # (6, nv) world frame: [v at the origin; omega]
        pin.updateFramePlacement(m, d, self.hand_id)
        if reuse:
            E, W, p, R, jac = self._buffers
        else:
            E, W, p, R, jac = (
                np.empty(3),
                np.empty(3),
                np.empty(3),
                np.empty((3, 3)),
                np.empty(m.nv),
            )
        psi, cond = _arm_state_kernel(
            J, self._views, self.reference, self._n_e, self._n_w, E, W, p, R, jac
        )
        return ArmState(
            q,
            p,
            R,
            pin.getFrameJacobian(m, d, self.hand_id, _LWA),
            psi,
            jac,
            cond,
            self._shoulder,
            E,
            W,
        )
