"""humanlike: human-like control of redundant robot arms.

The short API::

    import humanlike
    arm = humanlike.load_robot("kuka_lwr4")
    psi = arm.swivel(q)                        # elbow swivel angle [rad]
    q = arm.ik(hand_pose, psi, q_seed=q)       # closed-form S-R-S inverse kinematics
    humanlike.swivel_angle(S, E, W)            # psi from shoulder, elbow, wrist centres
"""

from __future__ import annotations

from importlib import metadata as _metadata
from typing import Any

from humanlike.exceptions import HumanlikeError
from humanlike.kinematics import available_robots, load_robot
from humanlike.swivel import angle_diff, angle_rmse, swivel_angle, wrap_angle

try:
    __version__ = _metadata.version("humanlike")
except _metadata.PackageNotFoundError:  # running from a checkout that is not installed
    __version__ = "0.0.0+unknown"

__all__ = [
    "HumanlikeError",
    "__version__",
    "angle_diff",
    "angle_rmse",
    "available_robots",
    "fit_swivel",
    "load_robot",
    "load_swivel",
    "swivel_angle",
    "wrap_angle",
]


def fit_swivel(*args: Any, **kwargs: Any):
    """Fit a swivel-angle model; see :func:`humanlike.learning.fit_swivel`."""
    from humanlike.learning import fit_swivel as _fit

    return _fit(*args, **kwargs)


def load_swivel(*args: Any, **kwargs: Any):
    """Load a saved swivel-angle model; see :func:`humanlike.learning.load_swivel`."""
    from humanlike.learning import load_swivel as _load

    return _load(*args, **kwargs)
