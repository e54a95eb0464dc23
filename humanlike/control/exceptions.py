"""Exceptions of :mod:`humanlike.control` (subclasses of ``humanlike.exceptions.ControlError``).

Inputs with the wrong shape or non-finite values raise
:class:`~humanlike.exceptions.InvalidInputError` (re-exported here); failures inside the control
loop (an infeasible QP, a degenerate swivel angle) are *not* raised but flagged in the step
information, because a controller must keep producing finite torques.
"""

from __future__ import annotations

from humanlike.exceptions import ControlError, InvalidInputError

__all__ = ["ControlError", "InvalidInputError", "QPSolverError", "UnknownSolverError"]


class QPSolverError(ControlError):
    """A QP backend could not be created or used (missing package, wrong problem size)."""


class UnknownSolverError(ControlError, KeyError):
    """A QP solver name is not known; the message lists the available solvers."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable.
        return str(self.args[0]) if self.args else ""
