"""Posture task: keep the joints near a reference configuration (a low-priority regulariser)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_vector
from humanlike._jit import kernel
from humanlike.control.kinematics import ArmState
from humanlike.control.tasks.task import Task

__all__ = ["PostureTask"]


@kernel
def _write_posture_rhs(q_ref, q, wg, b):
    """``b = w gain (q_ref - q)``."""
    for i in range(q.shape[0]):
        b[i] = wg * (q_ref[i] - q[i])


class PostureTask(Task):
    """Error ``e = q - q_ref`` [rad] (shape ``(nv,)``), Jacobian the identity.

    Args:
        q_ref: Reference configuration [rad], shape ``(nv,)``.
        cost: Weight [-].
        gain: Feedback gain [1/s].
    """

    def __init__(self, q_ref: ArrayLike, cost: float = 1e-3, gain: float = 1.0) -> None:
        super().__init__(cost=cost, gain=gain)
        self.set_target(q_ref)

    def set_target(self, q_ref: ArrayLike) -> None:
        """Set the reference configuration [rad].

        Raises:
            InvalidInputError: Not a finite 1-D array.
        """
        q = check_vector(q_ref, None, "target posture", "[rad]")
        self.q_ref = q
        self._eye = np.eye(q.size)
        self._rows_cache: tuple | None = None
        self._written: tuple = (None, None)  # (last buffer written, rows written there)

    def compute_error(self, state: ArmState) -> NDArray[np.float64]:
        """``q - q_ref`` [rad]."""
        return state.q - self.q_ref

    def compute_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        """The identity, shape ``(nv, nv)``."""
        return self._eye

    def compute_task_rows(self, state: ArmState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fused version of the base method: ``(sqrt(w) I, sqrt(w) gain (q_ref - q))``."""
        w = self._sqrt_cost
        if self._rows_cache is None or self._rows_cache[0] != (w, self.gain):
            self._rows_cache = ((w, self.gain), w * self._eye, w * self.gain)
        return self._rows_cache[1], self._rows_cache[2] * (self.q_ref - state.q)

    def rows_dim(self, nv: int) -> int:
        """``nv`` rows."""
        return nv

    def write_task_rows(self, state: ArmState, A, b) -> None:
        """In-place :meth:`compute_task_rows`."""
        w = self._sqrt_cost
        if self._rows_cache is None or self._rows_cache[0] != (w, self.gain):
            self._rows_cache = ((w, self.gain), w * self._eye, w * self.gain)
        if A is not self._written[0] or self._written[1] is not self._rows_cache:
            # A is constant: rewritten only when the cost changes or into another buffer
            np.multiply(self._eye, w, out=A)
            self._written = (A, self._rows_cache)
        _write_posture_rhs(self.q_ref, state.q, self._rows_cache[2], b)
