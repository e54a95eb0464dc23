"""One kinematics pass per control cycle: hand pose, hand Jacobian, swivel angle and its Jacobian.

:meth:`ArmKinematics.compute` fills an :class:`ArmState` with a single
``pinocchio.computeJointJacobians`` call; every task then reads from it, so that no task runs
forward kinematics again (the pink ``Configuration`` idea).

The swivel angle and its gradient come from
:func:`humanlike.swivel.geometry.swivel_gradient_conditioned` (psi, dpsi/dE, dpsi/dW and the
conditioning number, on plain floats). The Jacobian uses the world-frame joint Jacobians ``J``
of ``computeJointJacobians``: a point ``x`` carried by joint ``j`` moves with
``v_j + omega_j x x``, so ``g . xdot = [g, x x g] . J[:, j]`` for the joints that support
``x``, and::

    J_psi = ([gW, W x gW] @ J) * (j < nW) + ([gE, E x gE] @ J) * (j < nE)

(S is fixed on an S-R-S arm). One ``(2, 6) @ (6, 7)`` product and two masks per cycle.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike.swivel.geometry import swivel_gradient_conditioned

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
        self.data = m.createData() if data is None else data
        self.hand_id = arm.frame_id(arm.hand_frame)
        self.shoulder_id = arm.frame_id("shoulder_center")
        self.elbow_id = arm.frame_id("elbow_center")
        self.wrist_id = arm.frame_id("wrist_center")
        self.reference = np.asarray(arm.swivel_reference, dtype=float)
        self._ref = self.reference.tolist()
        self.elbow_joint = m.frames[self.elbow_id].parentJoint
        self.wrist_joint = m.frames[self.wrist_id].parentJoint
        for fid in (self.elbow_id, self.wrist_id):
            if not m.frames[fid].placement.isIdentity():
                raise ValueError("Expected the elbow/wrist centre frames at their joint origins")
        # columns of J that move E and W: the joints up to (and including) their parent joint
        idx = np.arange(m.nv)
        self._mask_w = (idx <= m.joints[self.wrist_joint].idx_v).astype(float)
        self._mask_e = (idx <= m.joints[self.elbow_joint].idx_v).astype(float)
        # S is fixed in the base frame on an S-R-S arm (checked by SRSArm)
        d0 = m.createData()
        pin.framesForwardKinematics(m, d0, pin.neutral(m))
        self._shoulder = np.array(d0.oMf[self.shoulder_id].translation)
        self._shoulder_list = self._shoulder.tolist()

    def compute(self, q: NDArray[np.float64]) -> ArmState:
        """Fill an :class:`ArmState` at the trusted configuration ``q`` [rad], shape ``(7,)``."""
        m, d = self.model, self.data
        J = pin.computeJointJacobians(m, d, q)  # (6, nv) world frame: [v at the origin; omega]
        oMh = pin.updateFramePlacement(m, d, self.hand_id)
        oMi = d.oMi
        E = oMi[self.elbow_joint].translation.copy()  # the translations are views into data
        W = oMi[self.wrist_joint].translation.copy()
        ex, ey, ez = El = E.tolist()
        wx, wy, wz = Wl = W.tolist()
        psi, gE, gW, cond = swivel_gradient_conditioned(self._shoulder_list, El, Wl, self._ref)
        ax, ay, az = gE
        bx, by, bz = gW
        P = np.dot(
            np.array(
                (
                    (bx, by, bz, wy * bz - wz * by, wz * bx - wx * bz, wx * by - wy * bx),
                    (ax, ay, az, ey * az - ez * ay, ez * ax - ex * az, ex * ay - ey * ax),
                )
            ),
            J,
        )
        jac = P[0] * self._mask_w
        jac += P[1] * self._mask_e
        return ArmState(
            q,
            oMh.translation.copy(),
            oMh.rotation.copy(),
            pin.getFrameJacobian(m, d, self.hand_id, _LWA),
            psi,
            jac,
            cond,
            self._shoulder,
            E,
            W,
        )
