"""One kinematics pass per control cycle: hand pose, hand Jacobian, swivel angle and its Jacobian.

:meth:`ArmKinematics.compute` fills an :class:`ArmState` with a single
``pinocchio.computeJointJacobians`` call; every task then reads from it, so that no task runs
forward kinematics again (the pink ``Configuration`` idea).

Any 7-DoF :class:`~humanlike.kinematics.Arm` works (an S-R-S arm or not): the shoulder, elbow
and wrist points are read from the arm (``point_joints``, ``point_offsets``, ``point_columns``).
psi, its conditioning and J_psi come from :func:`humanlike.kinematics.arm.swivel_jacobian_kernel`
(the one behind ``Arm.swivel_and_jacobian``) on the world-frame joint Jacobians of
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
from humanlike.kinematics.arm import Arm, swivel_jacobian_kernel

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
def _arm_state_kernel(J, views, offsets, reference, n_s, n_e, n_w, S, E, W, p, R, jac):
    """S, E, W (joint placement of each point applied to its offset) and the hand pose copied
    from ``views`` (rotation and translation of the shoulder, elbow and wrist joints, hand
    position, hand rotation); J_psi into ``jac``; returns ``(psi, conditioning)``.
    """
    rs, ts, re, te, rw, tw, hand_view, rot_view = views
    for i in range(3):
        S[i] = ts[i]
        E[i] = te[i]
        W[i] = tw[i]
        for k in range(3):
            S[i] += rs[i, k] * offsets[0, k]
            E[i] += re[i, k] * offsets[1, k]
            W[i] += rw[i, k] * offsets[2, k]
        p[i] = hand_view[i]
        for j in range(3):
            R[i, j] = rot_view[i, j]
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
        self._offsets = np.ascontiguousarray(arm.point_offsets, dtype=np.float64)
        # columns of J that move S, E and W: the joints up to (and including) their parent
        # joint (none for a shoulder fixed in the base)
        self._n_s, self._n_e, self._n_w = arm.point_columns
        self._shoulder = arm.shoulder  # S at the arm's home [m] (ArmState.shoulder is per call)
        # views into this data's placements (they follow every kinematics update)
        oMh = d.oMf[self.hand_id]
        views = []
        for j in arm.point_joints:
            views += [d.oMi[j].rotation, d.oMi[j].translation]
        self._views = (*views, oMh.translation, oMh.rotation)
        self._buffers = (
            np.empty(3),
            np.empty(3),
            np.empty(3),
            np.empty(3),
            np.empty((3, 3)),
            np.empty(m.nv),
        )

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
            S, E, W, p, R, jac = self._buffers
        else:
            S, E, W, p, R, jac = (
                np.empty(3),
                np.empty(3),
                np.empty(3),
                np.empty(3),
                np.empty((3, 3)),
                np.empty(m.nv),
            )
        psi, cond = _arm_state_kernel(
            J, self._views, self._offsets, self.reference, self._n_s, self._n_e, self._n_w,
            S, E, W, p, R, jac,
        )  # fmt: skip
        return ArmState(
            q,
            p,
            R,
            pin.getFrameJacobian(m, d, self.hand_id, _LWA),
            psi,
            jac,
            cond,
            S,
            E,
            W,
        )
