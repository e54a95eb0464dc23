"""One kinematics pass per control cycle: hand pose, hand Jacobian, swivel angle and its Jacobian.

:meth:`ArmKinematics.compute` fills an :class:`ArmState` with a single
``pinocchio.computeJointJacobians`` call; every task then reads from it, so that no task runs
forward kinematics again (the pink ``Configuration`` idea).

Any 7-DoF :class:`~humanlike.kinematics.Arm` works (an S-R-S arm or not): the shoulder, elbow
and wrist points are read from the arm (``point_joints``, ``point_offsets``, ``point_columns``).
psi, its conditioning and J_psi come from :func:`humanlike.kinematics.arm.swivel_jacobian_kernel`
(the one behind ``Arm.swivel_and_jacobian``) on the world-frame joint Jacobians of
``computeJointJacobians``, inside one compiled kernel per cycle. Pinocchio's joint placements are
read through views into its data taken once at construction (they follow every
``computeJointJacobians``); the hand pose and its LOCAL_WORLD_ALIGNED Jacobian are computed in
the same kernel from them (``updateFramePlacement`` and ``getFrameJacobian`` would be two
more Python-level calls per cycle).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.exceptions import RobotModelError
from humanlike.kinematics.arm import Arm, swivel_jacobian_kernel

__all__ = ["ArmState", "ArmKinematics"]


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
        shoulder: Shoulder point S [m], shape ``(3,)``.
        elbow: Elbow point E [m], shape ``(3,)``.
        wrist: Wrist point W [m], shape ``(3,)``.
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
def _arm_state_kernel(J, views, offsets, reference, n_s, n_e, n_w, S, E, W, p, R, jac, hand):
    """S, E, W (joint placement of each point applied to its offset), the hand pose and the
    hand Jacobian; J_psi into ``jac``; returns ``(psi, conditioning)``.

    ``views`` are the rotation and translation of the shoulder, elbow and wrist joints and of
    the hand frame's parent joint (pinocchio's ``oMi``), then the hand frame's placement in
    that joint ``(R_f, p_f)``: ``R = R_i R_f``, ``p = p_i + R_i p_f`` (what
    ``updateFramePlacement`` computes). ``hand`` (6, nv) receives the LOCAL_WORLD_ALIGNED hand
    Jacobian (``getFrameJacobian``): ``[J_v + omega x p ; omega]`` for the first ``n_h`` columns
    (the joints that carry the hand; ``n_h`` is ``offsets[3, 0]``), 0 for the others.
    """
    rs, ts, re, te, rw, tw, rh, th, rf, pf = views
    for i in range(3):
        S[i] = ts[i]
        E[i] = te[i]
        W[i] = tw[i]
        p[i] = th[i]
        for k in range(3):
            S[i] += rs[i, k] * offsets[0, k]
            E[i] += re[i, k] * offsets[1, k]
            W[i] += rw[i, k] * offsets[2, k]
            p[i] += rh[i, k] * pf[k]
        for j in range(3):
            R[i, j] = rh[i, 0] * rf[0, j] + rh[i, 1] * rf[1, j] + rh[i, 2] * rf[2, j]
    n_h = int(offsets[3, 0])
    for j in range(J.shape[1]):
        if j < n_h:
            wx, wy, wz = J[3, j], J[4, j], J[5, j]
            hand[0, j] = J[0, j] + wy * p[2] - wz * p[1]
            hand[1, j] = J[1, j] + wz * p[0] - wx * p[2]
            hand[2, j] = J[2, j] + wx * p[1] - wy * p[0]
            hand[3, j] = wx
            hand[4, j] = wy
            hand[5, j] = wz
        else:
            for i in range(6):
                hand[i, j] = 0.0
    return swivel_jacobian_kernel(J, S, E, W, reference, n_s, n_e, n_w, jac)


class ArmKinematics:
    """Computes :class:`ArmState` for a 7-DoF :class:`~humanlike.kinematics.Arm` on its own data.

    Args:
        arm: The arm (an :class:`~humanlike.kinematics.Arm`: an S-R-S arm, the Panda, or any arm
            of :func:`humanlike.load_robot`).
        data: Pinocchio data to use; default a fresh ``arm.model.createData()`` so that the
            controller never disturbs ``arm.data``.

    Raises:
        RobotModelError: ``arm`` is not a 7-DoF :class:`~humanlike.kinematics.Arm` (for example
            the OP3 upper body).
    """

    def __init__(self, arm, data: pin.Data | None = None) -> None:
        if not isinstance(arm, Arm):
            raise RobotModelError(
                f"Expected a 7-DoF arm (humanlike.kinematics.Arm, e.g. load_robot('kuka_lwr4') "
                f"or load_robot('panda')), got {type(arm).__name__} "
                f"{getattr(arm, 'name', '')!r}; load your own arm with load_robot(urdf=..., "
                "shoulder=..., elbow=..., wrist=..., hand=...)"
            )
        self.arm = arm
        self.model = m = arm.model
        self.data = d = m.createData() if data is None else data
        self.hand_id = arm.frame_id(arm.hand_frame)
        self.reference = np.ascontiguousarray(arm.swivel_reference, dtype=np.float64)
        self.shoulder_joint, self.elbow_joint, self.wrist_joint = arm.point_joints
        # rows: the S, E, W offsets, then (n_h, 0, 0): the leading columns that carry the hand
        hand_joint = m.frames[self.hand_id].parentJoint
        n_h = m.joints[hand_joint].idx_v + m.joints[hand_joint].nv
        self._offsets = np.ascontiguousarray(
            np.vstack([np.asarray(arm.point_offsets, dtype=np.float64), [n_h, 0.0, 0.0]])
        )
        # columns of J that move S, E and W: the joints up to (and including) their parent
        # joint (none for a shoulder fixed in the base)
        self._n_s, self._n_e, self._n_w = arm.point_columns
        self._shoulder = arm.shoulder  # S at the arm's home [m] (ArmState.shoulder is per call)
        # views into this data's placements (they follow every kinematics update), and the
        # hand frame's constant placement in its joint
        views = []
        for j in (*arm.point_joints, hand_joint):
            views += [d.oMi[j].rotation, d.oMi[j].translation]
        fMi = m.frames[self.hand_id].placement
        self._views = (
            *views,
            np.ascontiguousarray(fMi.rotation, dtype=np.float64),
            np.ascontiguousarray(fMi.translation, dtype=np.float64),
        )
        self._buffers = self._new_buffers()

    def _new_buffers(self):
        nv = self.model.nv
        return (
            np.empty(3),
            np.empty(3),
            np.empty(3),
            np.empty(3),
            np.empty((3, 3)),
            np.empty(nv),
            np.empty((6, nv)),
        )

    def compute(self, q: NDArray[np.float64], reuse: bool = False) -> ArmState:
        """Fill an :class:`ArmState` at the trusted configuration ``q`` [rad], shape ``(7,)``.

        Args:
            q: Configuration [rad] (kept by reference in the state).
            reuse: Write the state's arrays into buffers owned by this object (the control loop's
                path: the state is then valid until the next ``reuse=True`` call); default
                fresh arrays.
        """
        J = pin.computeJointJacobians(self.model, self.data, q)  # (6, nv) world frame
        S, E, W, p, R, jac, hand = self._buffers if reuse else self._new_buffers()
        psi, cond = _arm_state_kernel(
            J, self._views, self._offsets, self.reference, self._n_s, self._n_e, self._n_w,
            S, E, W, p, R, jac, hand,
        )  # fmt: skip
        return ArmState(q, p, R, hand, psi, jac, cond, S, E, W)
