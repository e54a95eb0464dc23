"""A loaded robot: the Pinocchio model and data, joint limits and named frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_range, check_vector
from humanlike._io import as_path
from humanlike.exceptions import FrameNotFoundError, InvalidInputError, RobotModelError

__all__ = ["Robot", "load_urdf"]


def load_urdf(path: str | Path) -> pin.Model:
    """Build a Pinocchio model from a URDF file, with a clear error for a missing or corrupt file.

    Raises:
        RobotModelError: Not a path, a missing file, or one Pinocchio cannot parse.
    """
    p = as_path(path, "URDF file", RobotModelError)
    if not p.is_file():
        raise RobotModelError(f"URDF file not found: {p}")
    try:
        return pin.buildModelFromUrdf(str(p))
    except Exception as exc:  # Pinocchio raises ValueError/RuntimeError depending on the fault
        raise RobotModelError(f"cannot parse URDF {p}: {exc}; expected a valid URDF robot") from exc


class Robot:
    """A Pinocchio model with the facts a controller needs.

    Attributes:
        name: Registry name, e.g. ``"kuka_lwr4"``.
        model: ``pinocchio.Model``.
        data: ``pinocchio.Data`` for ``model`` (not thread-safe: one per thread).
        urdf_path: The URDF it was built from, or None for a model built in code.
        lower: Joint position lower limits [rad], shape ``(nq,)``.
        upper: Joint position upper limits [rad], shape ``(nq,)``.
        velocity_limit: Joint velocity limits [rad/s], shape ``(nv,)``.
        effort_limit: Joint torque limits [N m], shape ``(nv,)``.
    """

    def __init__(
        self,
        name: str,
        model: pin.Model,
        urdf_path: Path | None = None,
        description: str = "",
    ) -> None:
        self.name = name
        self.model = model
        self.data = model.createData()
        self.urdf_path = urdf_path
        self.description = description
        self.lower = np.array(model.lowerPositionLimit, dtype=float)
        self.upper = np.array(model.upperPositionLimit, dtype=float)
        self.velocity_limit = np.array(model.velocityLimit, dtype=float)
        self.effort_limit = np.array(model.effortLimit, dtype=float)

    @property
    def nq(self) -> int:
        """Number of configuration variables."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Number of velocity variables."""
        return int(self.model.nv)

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in configuration order."""
        return list(self.model.names)[1:]

    def frame_id(self, name: str) -> int:
        """Index of a frame of the model.

        Raises:
            InvalidInputError: ``name`` is not text.
            FrameNotFoundError: Unknown name; the message lists the frames.
        """
        if not isinstance(name, str):
            raise InvalidInputError(f"Expected a frame name (str), got {type(name).__name__}")
        if not self.model.existFrame(name):
            names = [f.name for f in self.model.frames]
            raise FrameNotFoundError(f"frame {name!r} not in {self.name}; frames are {names}")
        return int(self.model.getFrameId(name))

    def check_q(self, q: ArrayLike, name: str = "q") -> NDArray[np.float64]:
        """Validate a configuration at the public boundary: shape ``(nq,)``, finite.

        Raises:
            InvalidInputError: Not numeric, wrong shape or non-finite entries
                (:func:`humanlike._checks.check_vector`).
        """
        return check_vector(q, self.nq, name, "[rad]", owner=self.name)

    def within_limits(self, q: ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``q`` lies within the joint position limits (with tolerance ``tol`` [rad]).

        Raises:
            InvalidInputError: ``q`` as :meth:`check_q`, or ``tol`` not a finite number >= 0.
        """
        a = self.check_q(q)
        tol = check_range(tol, "tol", 0.0, None, "[rad]")
        return bool(np.all(a >= self.lower - tol) and np.all(a <= self.upper + tol))

    def random_configuration(self, rng: np.random.Generator | None = None) -> NDArray[np.float64]:
        """A configuration drawn uniformly within the joint limits.

        Raises:
            InvalidInputError: ``rng`` is neither None nor a ``numpy.random.Generator``.
        """
        if rng is not None and not isinstance(rng, np.random.Generator):
            raise InvalidInputError(
                f"Expected rng as a numpy.random.Generator or None, got {type(rng).__name__}"
            )
        rng = np.random.default_rng() if rng is None else rng
        return rng.uniform(self.lower, self.upper)

    def frame_placement(self, q: ArrayLike, frame: str) -> pin.SE3:
        """Placement of a frame in the model's root frame for configuration ``q``."""
        qa = self.check_q(q)
        fid = self.frame_id(frame)
        pin.framesForwardKinematics(self.model, self.data, qa)
        return pin.SE3(self.data.oMf[fid])

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, nq={self.nq})"
