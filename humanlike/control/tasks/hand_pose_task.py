"""Hand pose task: position and orientation of the flange frame, the main task."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import _is_finite_rotation, check_pose, check_vector
from humanlike._jit import kernel
from humanlike.control.kinematics import ArmState
from humanlike.control.tasks.task import Task

__all__ = ["HandPoseTask", "as_target_pose"]


def as_target_pose(target, name: str = "target") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a hand target; return ``(position (3,) [m], rotation (3, 3))``.

    Accepts a ``pinocchio.SE3`` or a 4x4 homogeneous matrix.

    Raises:
        InvalidInputError: Wrong type or shape, NaN/inf entries, or a non-rotation block
            (:func:`humanlike._checks.check_pose`).
    """
    T = getattr(target, "homogeneous", None)
    if type(T) is np.ndarray and T.shape == (4, 4) and T.dtype == np.float64 and _exact_pose(T):
        # the control loop's path (a pinocchio.SE3, whose .homogeneous is a fresh array that
        # aliases nobody's data): one compiled test instead of check_pose's NumPy calls. It
        # accepts a subset of what check_pose accepts (the bottom row exactly (0, 0, 0, 1));
        # anything else goes to check_pose, which accepts it or raises its message
        return T[:3, 3], T[:3, :3]
    R, p = check_pose(target, name)
    return p, R


@kernel
def _exact_pose(T) -> bool:
    """Whether the 4x4 ``T`` is finite, its rotation block a rotation (the tolerances of
    :func:`humanlike._checks.check_pose`) and its bottom row exactly ``(0, 0, 0, 1)``.
    """
    if not (T[3, 0] == 0.0 and T[3, 1] == 0.0 and T[3, 2] == 0.0 and T[3, 3] == 1.0):
        return False
    return _is_finite_rotation(T[:3, :3], T[:3, 3])


@kernel
def _log3(R, w):
    """Rotation vector of ``R`` into ``w`` (3,); returns its angle theta in [0, pi].

    Same result as ``pinocchio.log3`` (tested against it): ``theta / (2 sin theta) vee(R - R^T)``,
    its Taylor series near 0 and the axis from the symmetric part near pi.
    """
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)  # cos(theta)
    vx = R[2, 1] - R[1, 2]
    vy = R[0, 2] - R[2, 0]
    vz = R[1, 0] - R[0, 1]  # vee(R - R^T) = 2 sin(theta) a
    nv = math.sqrt(vx * vx + vy * vy + vz * vz)
    theta = math.atan2(0.5 * nv, c)  # accurate over [0, pi], unlike acos near 0 and pi
    if theta < 1e-4:
        k = 0.5 + theta * theta / 12.0  # theta / (2 sin theta) to O(theta^4)
        w[0], w[1], w[2] = k * vx, k * vy, k * vz
    elif theta < math.pi - 1e-3:
        k = theta / nv
        w[0], w[1], w[2] = k * vx, k * vy, k * vz
    else:
        # R + R^T = 2 c I + 2 (1 - c) a a^T: the axis from the largest diagonal entry, its sign
        # from vee(R - R^T) = 2 sin(theta) a
        c = min(max(c, -1.0), 1.0)
        d = 1.0 - c
        i = 0
        if R[1, 1] > R[i, i]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        a = np.empty(3)
        a[i] = math.sqrt(max((R[i, i] - c) / d, 0.0))
        for j in range(3):
            if j != i:
                a[j] = (R[i, j] + R[j, i]) / (2.0 * d * a[i])
        if a[0] * vx + a[1] * vy + a[2] * vz < 0.0:
            a = -a
        w[0], w[1], w[2] = theta * a[0], theta * a[1], theta * a[2]
    return theta


@kernel
def _jlog3(theta, w, J):
    """Jacobian of ``log3`` at the rotation of vector ``w`` (angle theta) into ``J`` (3, 3).

    ``J = alpha w w^T + beta I + 1/2 [w]x`` with ``beta = theta / (2 tan(theta / 2))`` and
    ``alpha = 1 / theta^2 - 1 / (2 theta tan(theta / 2))`` (series near 0), as
    ``pinocchio.Jlog3``.
    """
    if theta < 1e-3:
        t2 = theta * theta
        alpha = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
        beta = 1.0 - t2 / 12.0 - t2 * t2 / 720.0
    else:
        cot = 1.0 / math.tan(0.5 * theta)  # sin / (1 - cos), without the cancellation
        alpha = 1.0 / (theta * theta) - cot / (2.0 * theta)
        beta = 0.5 * theta * cot
    for i in range(3):
        for j in range(3):
            J[i, j] = alpha * w[i] * w[j]
        J[i, i] += beta
    J[0, 1] -= 0.5 * w[2]
    J[1, 0] += 0.5 * w[2]
    J[0, 2] += 0.5 * w[1]
    J[2, 0] -= 0.5 * w[1]
    J[1, 2] -= 0.5 * w[0]
    J[2, 1] += 0.5 * w[0]


@kernel
def _write_hand_rows(J, p, R, p_d, R_d, twist, w, gain, A, b):
    """Rows of :meth:`HandPoseTask.write_task_rows` into ``A`` (6, nv) and ``b`` (6,)."""
    rel = np.empty((3, 3))  # R_d^T R
    for i in range(3):
        for j in range(3):
            rel[i, j] = R_d[0, i] * R[0, j] + R_d[1, i] * R[1, j] + R_d[2, i] * R[2, j]
    log_rel = np.empty(3)
    theta = _log3(rel, log_rel)
    jlog_rel = np.empty((3, 3))
    _jlog3(theta, log_rel, jlog_rel)
    # M = R_d Jlog3(rel) R^T, row-scaled by the orientation weights
    T = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            T[i, j] = (
                R_d[i, 0] * jlog_rel[0, j] + R_d[i, 1] * jlog_rel[1, j] + R_d[i, 2] * jlog_rel[2, j]
            )
    M = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            M[i, j] = (T[i, 0] * R[j, 0] + T[i, 1] * R[j, 1] + T[i, 2] * R[j, 2]) * w[3 + i]
    nv = J.shape[1]
    for i in range(3):
        wi = w[i]
        for j in range(nv):
            A[i, j] = J[i, j] * wi
    for i in range(3):
        for j in range(nv):
            A[3 + i, j] = M[i, 0] * J[3, j] + M[i, 1] * J[4, j] + M[i, 2] * J[5, j]
    for i in range(3):
        e_p = p[i] - p_d[i]
        e_w = R_d[i, 0] * log_rel[0] + R_d[i, 1] * log_rel[1] + R_d[i, 2] * log_rel[2]
        b[i] = (twist[i] - gain * e_p) * w[i]
        b[3 + i] = (twist[3 + i] - gain * e_w) * w[3 + i]


class HandPoseTask(Task):
    """Drive the hand frame to a target pose.

    Error (shape ``(6,)``), with ``(p, R)`` the hand pose and ``(p_d, R_d)`` the target, both in
    the base frame::

        e = [ p - p_d ;  R_d log3(R_d^T R) ]      ([m] ; [rad], world-aligned)

    Jacobian: ``de/dq = [J_v ; R_d Jlog3(R_d^T R) R^T J_w]`` with ``(J_v, J_w)`` the
    LOCAL_WORLD_ALIGNED frame Jacobian; it equals ``J_w`` at zero error.
    Feed-forward: the target twist ``(v_d, w_d)`` [m/s, rad/s], world-aligned.

    Args:
        position_cost: Weight of the three position rows [-].
        orientation_cost: Weight of the three orientation rows [-] (errors in rad vs m: 1 rad
            of orientation weighs like 1 m of position at 1.0).
        gain: Feedback gain [1/s].
    """

    def __init__(
        self, position_cost: float = 1.0, orientation_cost: float = 0.5, gain: float = 50.0
    ) -> None:
        super().__init__(
            cost=np.array([position_cost] * 3 + [orientation_cost] * 3, dtype=float), gain=gain
        )
        self.target_position = np.zeros(3)
        self.target_rotation = np.eye(3)
        self.target_twist = np.zeros(6)
        self._zero_twist = np.zeros(6)
        self._wvec_src: object = None
        self._wvec = np.empty(6)

    @property
    def _sqrt_cost_col(self) -> NDArray[np.float64]:
        col = getattr(self, "_col_cache", None)
        if col is None or col[0] is not self._sqrt_cost:
            w = np.asarray(self._sqrt_cost, dtype=float)
            col = self._col_cache = (self._sqrt_cost, w[:, None])
        return col[1]

    def set_target(self, target, twist: ArrayLike | None = None) -> None:
        """Set the target pose (``pinocchio.SE3`` or 4x4) and optionally its twist ``(6,)``.

        Raises:
            InvalidInputError: Malformed pose or twist.
        """
        p, R = as_target_pose(target)
        tw = np.zeros(6) if twist is None else check_vector(twist, 6, "twist", "[m/s, rad/s]")
        self.target_position, self.target_rotation, self.target_twist = p, R, tw

    def set_target_trusted(self, p: NDArray, R: NDArray, twist: NDArray | None = None) -> None:
        """Set an already validated target (position (3,), rotation (3, 3), twist (6,))."""
        self.target_position, self.target_rotation = p, R
        self.target_twist = self._zero_twist if twist is None else twist

    def _rel(self, state: ArmState) -> NDArray[np.float64]:
        return self.target_rotation.T @ state.hand_rotation

    def compute_error(self, state: ArmState) -> NDArray[np.float64]:
        """Pose error ``[p - p_d ; R_d log3(R_d^T R)]`` [m, rad], shape ``(6,)``."""
        e = np.empty(6)
        e[:3] = state.hand_position - self.target_position
        e[3:] = self.target_rotation @ pin.log3(self._rel(state))
        return e

    def compute_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        """Exact ``de/dq``, shape ``(6, 7)``."""
        J = state.hand_jacobian
        out = np.empty_like(J)
        out[:3] = J[:3]
        M = self.target_rotation @ pin.Jlog3(self._rel(state)) @ state.hand_rotation.T
        out[3:] = M @ J[3:]
        return out

    def compute_task_rows(self, state: ArmState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fused, faster version of the base method (one ``log3``/``Jlog3`` per cycle)."""
        Rd = self.target_rotation
        Rh = state.hand_rotation
        rel = Rd.T @ Rh
        J = state.hand_jacobian
        w = self._sqrt_cost
        col = self._sqrt_cost_col if not isinstance(w, float) else np.full((6, 1), w)
        A = J * col
        A[3:] = ((Rd @ pin.Jlog3(rel) @ Rh.T) * col[3:]) @ J[3:]
        e = np.concatenate((state.hand_position - self.target_position, Rd @ pin.log3(rel)))
        return A, (self.target_twist - self.gain * e) * w

    def rows_dim(self, nv: int) -> int:
        """Six rows (position, orientation)."""
        return 6

    def write_task_rows(self, state: ArmState, A, b) -> None:
        """In-place :meth:`compute_task_rows` (the control loop's path, one compiled kernel).

        ``A = [sqrt(w_p) J_v ; M J_w]``, ``M = sqrt(w_o) R_d Jlog3(R_d^T R) R^T``, and
        ``b = sqrt(w) (v_d - gain e)``, written into the QP's buffers.
        """
        w = self._sqrt_cost
        wv = self._wvec if w is self._wvec_src else self._set_wvec(w)
        _write_hand_rows(
            state.hand_jacobian,
            state.hand_position,
            state.hand_rotation,
            self.target_position,
            self.target_rotation,
            self.target_twist,
            wv,
            self.gain,
            A,
            b,
        )

    def _set_wvec(self, w) -> NDArray[np.float64]:
        self._wvec_src = w
        self._wvec = np.ascontiguousarray(np.broadcast_to(np.asarray(w, dtype=float), (6,)))
        return self._wvec

    def compute_feedforward(self, state: ArmState) -> NDArray[np.float64]:
        """Target twist [m/s, rad/s], shape ``(6,)``."""
        return self.target_twist
