"""Swivel task: drive the elbow's swivel angle psi toward the human-like psi_hat."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_scalar
from humanlike._jit import kernel
from humanlike.control.kinematics import ArmState
from humanlike.control.tasks.task import Task
from humanlike.swivel.angles import wrap_scalar as wrap

__all__ = ["SwivelTask", "wrap"]


@kernel
def _write_swivel_row(jac, psi, target, rate, w, gain, A, b):
    """``A[0] = w J_psi``, ``b[0] = w (rate - gain wrap(psi - target))``."""
    for j in range(jac.shape[0]):
        A[0, j] = w * jac[j]
    b[0] = w * (rate - gain * wrap(psi - target))


class SwivelTask(Task):
    """One-row task on the swivel angle.

    Error ``e = wrap(psi(q) - psi_hat)`` [rad]; Jacobian ``J_psi = dpsi/dq`` (shape ``(1, 7)``);
    feed-forward ``psi_hat_dot`` [rad/s]. The task switches itself off (and the controller flags
    it) where psi is ill-conditioned: ``state.swivel_conditioning < min_conditioning``, i.e. the
    elbow nearly stretched or the shoulder-wrist axis nearly vertical.

    Args:
        cost: Weight [-].
        gain: Feedback gain [1/s].
        min_conditioning: Conditioning threshold [-] (sine of the smallest angle).
    """

    def __init__(self, cost: float = 1.0, gain: float = 20.0, min_conditioning: float = 0.05):
        super().__init__(cost=cost, gain=gain)
        self.target = 0.0
        self.target_rate = 0.0
        self.min_conditioning = float(min_conditioning)

    def set_target(self, psi_hat: float, rate: float = 0.0) -> None:
        """Set psi_hat [rad] and its rate [rad/s].

        Raises:
            InvalidInputError: Non-finite or non-scalar values.
        """
        self.target = wrap(check_scalar(psi_hat, "psi_hat", "[rad]"))
        self.target_rate = check_scalar(rate, "psi_hat rate", "[rad/s]")

    def is_active(self, state: ArmState) -> bool:
        """Off where psi is ill-conditioned."""
        return self.active and state.swivel_conditioning >= self.min_conditioning

    def compute_error(self, state: ArmState) -> NDArray[np.float64]:
        """``wrap(psi - psi_hat)`` [rad], shape ``(1,)``."""
        return np.array([wrap(state.psi - self.target)])

    def compute_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        """``dpsi/dq`` [rad/rad], shape ``(1, 7)``."""
        return state.swivel_jacobian[None, :]

    def compute_task_rows(self, state: ArmState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fused version of the base method (scalar arithmetic)."""
        w = self._sqrt_cost
        e = wrap(state.psi - self.target)
        return (w * state.swivel_jacobian)[None, :], np.array(
            [w * (self.target_rate - self.gain * e)]
        )

    def rows_dim(self, nv: int) -> int:
        """One row."""
        return 1

    def write_task_rows(self, state: ArmState, A, b) -> None:
        """In-place :meth:`compute_task_rows` (one compiled kernel)."""
        _write_swivel_row(
            state.swivel_jacobian,
            state.psi,
            self.target,
            self.target_rate,
            self._sqrt_cost,
            self.gain,
            A,
            b,
        )

    def compute_feedforward(self, state: ArmState) -> NDArray[np.float64]:
        """``psi_hat_dot`` [rad/s], shape ``(1,)``."""
        return np.array([self.target_rate])
