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
from humanlike.kinematics.arm import (
    Arm,
    copied_placements,
    placements_view,
    swivel_jacobian_kernel,
)

__all__ = ["ArmState", "ArmKinematics"]

_new_tuple = tuple.__new__  # builds a NamedTuple from a full tuple of its fields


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


# layout of ArmKinematics' buffers: the float array ``geo`` (constant geometry), the int array
# ``ints`` (joint ids and column counts) and the output array ``out`` (one per state)
_GEO_OFFSETS, _GEO_REFERENCE, _GEO_RF, _GEO_PF, _GEO_SIZE = 0, 9, 12, 21, 24
_OUT_S, _OUT_E, _OUT_W, _OUT_P, _OUT_R, _OUT_JAC = 0, 3, 6, 9, 12, 21


@kernel
def _arm_state_kernel(J, oMi, geo, ints, out):
    """S, E, W (joint placement of each point applied to its offset), the hand pose and the
    hand Jacobian, J_psi, all into ``out``; returns ``(psi, conditioning)``.

    ``oMi`` (njoints, 12) holds pinocchio's joint placements, one row per joint: the rotation
    column-major (9), then the translation (3) (a view into the data's ``oMi``, see
    :meth:`ArmKinematics._data_views`). ``geo``: the S, E, W offsets (3 x 3, row per
    point), the swivel reference (3), the hand frame's placement in its joint ``(R_f``
    row-major, ``p_f)``. ``ints``: the joint ids of S, E, W and of the hand frame's parent, then
    ``n_s, n_e, n_w, n_h`` (the leading columns that move S, E, W and the hand). ``out``: S, E,
    W, p (3 each), R (3 x 3 row-major), J_psi (nv), the hand Jacobian (6 x nv row-major).

    The hand: ``R = R_i R_f``, ``p = p_i + R_i p_f`` (what ``updateFramePlacement`` computes),
    its LOCAL_WORLD_ALIGNED Jacobian (``getFrameJacobian``) ``[J_v + omega x p ; omega]`` for
    the first ``n_h`` columns, 0 for the others. Two arrays in, one out: each array argument
    costs about 0.1 us of dispatch per call (docs/kernels.md), more than the arithmetic here.
    """
    nv = J.shape[1]
    js, je, jw, jh = ints[0], ints[1], ints[2], ints[3]
    S = out[_OUT_S : _OUT_S + 3]
    E = out[_OUT_E : _OUT_E + 3]
    W = out[_OUT_W : _OUT_W + 3]
    p = out[_OUT_P : _OUT_P + 3]
    for i in range(3):
        S[i] = oMi[js, 9 + i]
        E[i] = oMi[je, 9 + i]
        W[i] = oMi[jw, 9 + i]
        p[i] = oMi[jh, 9 + i]
        for k in range(3):
            S[i] += oMi[js, i + 3 * k] * geo[_GEO_OFFSETS + k]
            E[i] += oMi[je, i + 3 * k] * geo[_GEO_OFFSETS + 3 + k]
            W[i] += oMi[jw, i + 3 * k] * geo[_GEO_OFFSETS + 6 + k]
            p[i] += oMi[jh, i + 3 * k] * geo[_GEO_PF + k]
        for j in range(3):
            r = 0.0
            for k in range(3):
                r += oMi[jh, i + 3 * k] * geo[_GEO_RF + 3 * k + j]
            out[_OUT_R + 3 * i + j] = r
    n_h = ints[7]
    h0 = _OUT_JAC + nv
    for j in range(nv):
        if j < n_h:
            wx, wy, wz = J[3, j], J[4, j], J[5, j]
            out[h0 + j] = J[0, j] + wy * p[2] - wz * p[1]
            out[h0 + nv + j] = J[1, j] + wz * p[0] - wx * p[2]
            out[h0 + 2 * nv + j] = J[2, j] + wx * p[1] - wy * p[0]
            out[h0 + 3 * nv + j] = wx
            out[h0 + 4 * nv + j] = wy
            out[h0 + 5 * nv + j] = wz
        else:
            for i in range(6):
                out[h0 + i * nv + j] = 0.0
    reference = geo[_GEO_REFERENCE : _GEO_REFERENCE + 3]
    jac = out[_OUT_JAC : _OUT_JAC + nv]
    return swivel_jacobian_kernel(J, S, E, W, reference, ints[4], ints[5], ints[6], jac)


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
        self.data = m.createData() if data is None else data
        self.hand_id = arm.frame_id(arm.hand_frame)
        self.reference = np.ascontiguousarray(arm.swivel_reference, dtype=np.float64)
        self.shoulder_joint, self.elbow_joint, self.wrist_joint = arm.point_joints
        hand_joint = m.frames[self.hand_id].parentJoint
        n_h = m.joints[hand_joint].idx_v + m.joints[hand_joint].nv  # columns that carry the hand
        self._shoulder = arm.shoulder  # S at the arm's home [m] (ArmState.shoulder is per call)
        # the constant geometry and the ids, packed for the kernel (see _arm_state_kernel):
        # columns of J that move S, E and W are the joints up to (and including) their parent
        # joint (none for a shoulder fixed in the base)
        fMi = m.frames[self.hand_id].placement
        geo = np.empty(_GEO_SIZE)
        geo[_GEO_OFFSETS:_GEO_REFERENCE] = np.asarray(arm.point_offsets, dtype=np.float64).ravel()
        geo[_GEO_REFERENCE:_GEO_RF] = self.reference
        geo[_GEO_RF:_GEO_PF] = np.asarray(fMi.rotation, dtype=np.float64).ravel()
        geo[_GEO_PF:] = np.asarray(fMi.translation, dtype=np.float64)
        self._geo = geo
        self._ints = np.array([*arm.point_joints, hand_joint, *arm.point_columns, n_h], np.int64)
        self._oMi, self._J = self._data_views()
        self._buffers = self._new_buffers()

    def _data_views(self):
        """Views into this data's joint placements ``(njoints, 12)`` and joint Jacobians.

        Pinocchio keeps ``oMi`` as one contiguous vector of SE3 and ``J`` as one (6, nv)
        matrix, both allocated once with the data; one strided view of each, taken here,
        follows every ``computeJointJacobians``: one kernel argument instead of eight. The
        placements' view is :func:`humanlike.kinematics.arm.placements_view`; both are checked
        here on one configuration. Where they do not hold (another pinocchio build), both are
        None and :meth:`compute` copies the placements each call instead (slower, same numbers).
        """
        m, d = self.model, self.data
        J = d.J
        q = pin.integrate(m, pin.neutral(m), 0.1 + 0.05 * np.arange(m.nv))  # nothing special
        J_copy = pin.computeJointJacobians(m, d, q)
        oMi = placements_view(d.oMi)  # checked against the placements at q
        if oMi is None or not np.array_equal(J, J_copy):
            return None, None
        return oMi, J

    def _new_buffers(self):
        """``(out, S, E, W, p, R, jac, hand)``: the kernel's output array and its views."""
        nv = self.model.nv
        out = np.empty(_OUT_JAC + 7 * nv)
        return (
            out,
            out[_OUT_S : _OUT_S + 3],
            out[_OUT_E : _OUT_E + 3],
            out[_OUT_W : _OUT_W + 3],
            out[_OUT_P : _OUT_P + 3],
            out[_OUT_R:_OUT_JAC].reshape(3, 3),
            out[_OUT_JAC : _OUT_JAC + nv],
            out[_OUT_JAC + nv :].reshape(6, nv),
        )

    def compute(self, q: NDArray[np.float64], reuse: bool = False) -> ArmState:
        """Fill an :class:`ArmState` at the trusted configuration ``q`` [rad], shape ``(7,)``.

        Args:
            q: Configuration [rad] (kept by reference in the state).
            reuse: Write the state's arrays into buffers owned by this object (the control loop's
                path: the state is then valid until the next ``reuse=True`` call); default
                fresh arrays.
        """
        J = pin.computeJointJacobians(self.model, self.data, q)  # (6, nv) world frame, a copy
        out, S, E, W, p, R, jac, hand = self._buffers if reuse else self._new_buffers()
        oMi = self._oMi
        if oMi is None:
            oMi = copied_placements(self.data.oMi)
        else:
            J = self._J
        psi, cond = _arm_state_kernel(J, oMi, self._geo, self._ints, out)
        # tuple.__new__: the same NamedTuple without its generated __new__ (a Python function:
        # 0.8 instead of 0.4 us for ten fields)
        return _new_tuple(ArmState, (q, p, R, hand, psi, jac, cond, S, E, W))
