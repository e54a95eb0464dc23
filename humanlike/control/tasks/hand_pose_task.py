"""Hand pose task: position and orientation of the flange frame, the main task."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike.control.kinematics import ArmState
from humanlike.control.tasks.task import Task
from humanlike.exceptions import InvalidInputError

__all__ = ["HandPoseTask", "as_target_pose"]


def as_target_pose(target, name: str = "target") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validate a hand target; return ``(position (3,) [m], rotation (3, 3))``.

    Accepts a ``pinocchio.SE3`` or a 4x4 homogeneous matrix.

    Raises:
        InvalidInputError: Wrong type or shape, NaN/inf entries, or a non-rotation block.
    """
    if isinstance(target, pin.SE3):
        R = target.rotation.copy()  # views into the SE3: copied
        p = target.translation.copy()
    else:
        try:
            T = np.asarray(target, dtype=float)
        except (TypeError, ValueError) as exc:
            raise InvalidInputError(
                f"Expected {name} to have shape (4, 4) or be a pinocchio.SE3, got {type(target)}"
            ) from exc
        if T.shape != (4, 4):
            raise InvalidInputError(
                f"Expected {name} to have shape (4, 4) or be a pinocchio.SE3, got shape {T.shape}"
            )
        R, p = T[:3, :3].copy(), T[:3, 3].copy()
    r0, r1, r2, r3, r4, r5, r6, r7, r8 = R.ravel().tolist()
    if not math.isfinite(r0 + r1 + r2 + r3 + r4 + r5 + r6 + r7 + r8 + sum(p.tolist())):
        raise InvalidInputError(f"Expected {name} to be finite, got NaN/inf entries")
    det = r0 * (r4 * r8 - r5 * r7) - r1 * (r3 * r8 - r5 * r6) + r2 * (r3 * r7 - r4 * r6)
    # R^T R = I: unit columns, orthogonal to each other
    off = max(
        abs(r0 * r0 + r3 * r3 + r6 * r6 - 1.0),
        abs(r1 * r1 + r4 * r4 + r7 * r7 - 1.0),
        abs(r2 * r2 + r5 * r5 + r8 * r8 - 1.0),
        abs(r0 * r1 + r3 * r4 + r6 * r7),
        abs(r0 * r2 + r3 * r5 + r6 * r8),
        abs(r1 * r2 + r4 * r5 + r7 * r8),
    )
    if abs(det - 1.0) > 1e-5 or off > 1e-6 or off != off:
        raise InvalidInputError(
            f"Expected the rotation block of {name} to be a rotation matrix (R^T R = I, det = +1)"
        )
    return p, R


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
        self._twist_is_zero = False
        self._M = np.zeros((3, 3))  # orientation block of write_task_rows
        self._write_cache: tuple | None = None
        self._e3 = np.empty(3)

    @property
    def _sqrt_cost_col(self) -> NDArray[np.float64]:
        col = getattr(self, "_col_cache", None)
        if col is None or col[0] is not self._sqrt_cost:
            col = self._col_cache = (self._sqrt_cost, self._sqrt_cost[:, None])
        return col[1]

    def set_target(self, target, twist: ArrayLike | None = None) -> None:
        """Set the target pose (``pinocchio.SE3`` or 4x4) and optionally its twist ``(6,)``.

        Raises:
            InvalidInputError: Malformed pose or twist.
        """
        p, R = as_target_pose(target)
        if twist is None:
            tw = np.zeros(6)
        else:
            tw = np.asarray(twist, dtype=float)
            if tw.shape != (6,) or not np.all(np.isfinite(tw)):
                raise InvalidInputError(
                    "Expected target twist to be a finite array of shape (6,) [m/s, rad/s], got "
                    f"shape {tw.shape}"
                )
        self.target_position, self.target_rotation, self.target_twist = p, R, tw
        self._twist_is_zero = False

    def set_target_trusted(self, p: NDArray, R: NDArray, twist: NDArray | None = None) -> None:
        """Set an already validated target (position (3,), rotation (3, 3), twist (6,))."""
        self.target_position, self.target_rotation = p, R
        if twist is None:
            self.target_twist = self._zero_twist
            self._twist_is_zero = True
        else:
            self.target_twist = twist
            self._twist_is_zero = False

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
        """In-place :meth:`compute_task_rows` (the control loop's path).

        ``A = [sqrt(w_p) J_v ; M J_w]``, ``M = sqrt(w_o) R_d Jlog3(R_d^T R) R^T``, and
        ``b = sqrt(w) (v_d - gain e)``, written into the QP's buffers.
        """
        Rd = self.target_rotation
        Rh = state.hand_rotation
        rel = np.dot(Rd.T, Rh)
        w = self._sqrt_cost
        c = self._write_cache
        if c is None or c[0] is not A or c[1] is not b or c[2] is not w or c[3] != self.gain:
            wc = self._sqrt_cost_col if not isinstance(w, float) else np.full((6, 1), w)
            # views of the buffers and the weights, rebuilt when they change
            c = self._write_cache = (
                A,
                b,
                w,
                self.gain,
                A[:3],
                A[3:],
                b[:3],
                b[3:],
                wc[:3],
                wc[3:],
                -self.gain * w,
            )
        _, _, _, _, A_v, A_w, b_v, b_w, wc_v, wc_w, neg_gw = c
        J = state.hand_jacobian
        M = self._M
        np.multiply(np.dot(np.dot(Rd, pin.Jlog3(rel)), Rh.T), wc_w, out=M)
        np.multiply(J[:3], wc_v, out=A_v)
        np.dot(M, J[3:], out=A_w)
        np.subtract(state.hand_position, self.target_position, out=b_v)
        np.dot(Rd, pin.log3(rel), out=self._e3)
        b_w[...] = self._e3
        if self._twist_is_zero:
            b *= neg_gw
        else:
            b *= -self.gain
            b += self.target_twist
            b *= w

    def compute_feedforward(self, state: ArmState) -> NDArray[np.float64]:
        """Target twist [m/s, rad/s], shape ``(6,)``."""
        return self.target_twist
