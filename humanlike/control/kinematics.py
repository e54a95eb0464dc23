"""One kinematics pass per control cycle: hand pose, hand Jacobian, swivel angle and its Jacobian.

:meth:`ArmKinematics.compute` fills an :class:`ArmState` with a single
``pinocchio.computeJointJacobians`` call; every task then reads from it, so that no task runs
forward kinematics again (the pink ``Configuration`` idea).

The swivel angle and its gradient come from
:func:`humanlike.swivel.geometry.swivel_gradient_kernel` (psi, dpsi/dE, dpsi/dW and the
conditioning number), called inside one compiled kernel per cycle. The Jacobian uses the
world-frame joint Jacobians ``J`` of ``computeJointJacobians``: a point ``x`` carried by
joint ``j`` moves with ``v_j + omega_j x x``, so ``g . xdot = [g, x x g] . J[:, j]`` for the
joints that support ``x``, and::

    J_psi[j] = [gW, W x gW] . J[:, j] (j < nW)  +  [gE, E x gE] . J[:, j] (j < nE)

(S is fixed on an S-R-S arm). Pinocchio's placements are read through views into its data taken
once at construction (they follow every ``computeJointJacobians``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.swivel.geometry import swivel_gradient_kernel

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
    gE = np.empty(3)
    gW = np.empty(3)
    psi, cond = swivel_gradient_kernel(shoulder, E, W, reference, gE, gW)
    # x x g for the points W and E: [g, x x g] . J[:, j] is g . (velocity of x) for joint j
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
                raise ValueError("Expected the elbow/wrist centre frames at their joint origins")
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
