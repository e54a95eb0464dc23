"""The exceptions of humanlike: one root, :class:`HumanlikeError`, and a subclass per failure.

Every message says what was expected, what came instead and, where there is one, what to do.
Two subsystems add subclasses of these in their own module: :mod:`humanlike.control.exceptions`
(``QPSolverError``, ``UnknownSolverError``) and :mod:`humanlike.op3.exceptions`
(``ImageShapeError``, ``DatasetFileError``, ``CheckpointError``); the readers add
``TooManyDropoutsError`` (a :class:`DataFormatError`) in :mod:`humanlike.datasets.readers`. The
others import theirs from here.
"""

from __future__ import annotations

__all__ = [
    "HumanlikeError",
    "InvalidInputError",
    "UnknownRobotError",
    "RobotModelError",
    "FrameNotFoundError",
    "DegenerateGeometryError",
    "IKError",
    "UnreachablePoseError",
    "JointLimitError",
    "DataFormatError",
    "ModelFileError",
    "ControlError",
    "VisualizationError",
]


class HumanlikeError(Exception):
    """Root of every exception raised on purpose by humanlike."""


class InvalidInputError(HumanlikeError, ValueError):
    """An argument at the public API has the wrong shape, type, or a non-finite value."""


class UnknownRobotError(HumanlikeError, KeyError):
    """``load_robot`` was given a name it does not know; the message lists the known names."""

    def __str__(self) -> str:  # KeyError quotes its message; keep it readable.
        return str(self.args[0]) if self.args else ""


class RobotModelError(HumanlikeError):
    """A robot description file is missing, corrupt, or does not have the expected structure."""


class FrameNotFoundError(RobotModelError):
    """A frame name is not in the model; the message lists the valid frame names."""


class DegenerateGeometryError(HumanlikeError, ValueError):
    """The swivel angle is undefined: wrist on the shoulder, elbow on the shoulder-wrist axis,
    or the reference vector parallel to the shoulder-wrist axis.
    """


class IKError(HumanlikeError):
    """Inverse kinematics found no acceptable solution."""


class UnreachablePoseError(IKError):
    """The hand pose asks for a shoulder-wrist distance the arm cannot span."""


class JointLimitError(IKError):
    """Every IK solution branch for this pose and swivel angle violates a joint limit."""


class DataFormatError(HumanlikeError, ValueError):
    """A data file (CSV, recording) is malformed; the message gives file and line numbers."""


class ModelFileError(HumanlikeError):
    """A saved model file is corrupt, truncated, of another version, or of another kind."""


class ControlError(HumanlikeError):
    """A controller or simulator was configured or called in a way it cannot honour."""


class VisualizationError(HumanlikeError):
    """The meshcat viewer could not be started or a scene could not be exported."""
