"""The task interface: an error ``e(q)`` and its Jacobian ``J = de/dq``, as in pink.

Every task of the velocity QP has the same form. With ``v`` the joint velocities [rad/s], the task
asks for the first-order error dynamics ``de/dt = J v = e_dot_ff - gain * e``, where
``e_dot_ff`` is an optional feed-forward (the target's own velocity, sign included). The
least-squares problem of one task, ``||J v - b||^2_W`` with ``b = e_dot_ff - gain * e``, is
written once, here, as its weighted rows ``(sqrt(W) J, sqrt(W) b)``
(:meth:`Task.compute_task_rows`), so that a task only implements :meth:`Task.compute_error` and
:meth:`Task.compute_jacobian`; the hierarchy (:mod:`humanlike.control.hierarchy`) stacks the
rows of each priority level.
"""

from __future__ import annotations

import abc

import numpy as np
from numpy.typing import NDArray

from humanlike.control.kinematics import ArmState
from humanlike.exceptions import InvalidInputError

__all__ = ["Task"]


class Task(abc.ABC):
    """Base class of every task of the velocity QP.

    Attributes:
        cost: Weight of the task error, a scalar or a vector of one weight per error row [-].
        gain: Feedback gain of the error dynamics [1/s].
    """

    def __init__(self, cost: float | NDArray[np.float64] = 1.0, gain: float = 50.0) -> None:
        self.cost = cost
        self.gain = float(gain)
        self.active = True

    @property
    def cost(self) -> float | NDArray[np.float64]:
        """Weight of the task error [-] (scalar or one per error row)."""
        return self._cost

    @cost.setter
    def cost(self, value: float | NDArray[np.float64]) -> None:
        w = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(w)) or np.any(w < 0.0):
            raise InvalidInputError(f"Expected finite non-negative task cost, got {value!r}")
        self._cost = value
        self._sqrt_cost = float(np.sqrt(w)) if w.ndim == 0 else np.sqrt(w)

    @abc.abstractmethod
    def compute_error(self, state: ArmState) -> NDArray[np.float64]:
        """Task error ``e(q)``, shape ``(m,)``, at the state of this control cycle."""

    @abc.abstractmethod
    def compute_jacobian(self, state: ArmState) -> NDArray[np.float64]:
        """Task Jacobian ``de/dq``, shape ``(m, nv)``."""

    def compute_feedforward(self, state: ArmState) -> NDArray[np.float64] | float:
        """Feed-forward error rate ``e_dot_ff`` (shape ``(m,)``); default 0."""
        return 0.0

    def is_active(self, state: ArmState) -> bool:
        """Whether the task takes part in this cycle (a degenerate task switches itself off)."""
        return self.active

    def compute_velocity_target(self, state: ArmState) -> NDArray[np.float64]:
        """Desired error rate ``b = e_dot_ff - gain * e``, shape ``(m,)``."""
        return self.compute_feedforward(state) - self.gain * self.compute_error(state)

    def compute_task_rows(self, state: ArmState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Weighted rows ``(sqrt(W) J, sqrt(W) b)`` of the task's least-squares problem."""
        J = np.atleast_2d(self.compute_jacobian(state))
        b = np.atleast_1d(self.compute_velocity_target(state))
        w = self._sqrt_cost
        if isinstance(w, float):
            return w * J, w * b
        return w[:, None] * J, w * b

    def rows_dim(self, nv: int) -> int | None:
        """Number of task rows for ``nv`` joints if it is fixed (None: unknown, generic path)."""
        return None

    def write_task_rows(
        self, state: ArmState, A: NDArray[np.float64], b: NDArray[np.float64]
    ) -> None:
        """Write :meth:`compute_task_rows` into preallocated views ``A`` (m, nv), ``b`` (m,).

        The control loop's path (no allocation of the QP matrices); subclasses write in place.
        """
        A[...], b[...] = self.compute_task_rows(state)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(cost={self.cost}, gain={self.gain})"
