"""humanlike: human-like control of redundant robot arms.

The short API::

    import humanlike
    arm = humanlike.load_robot("kuka_lwr4")
    psi = arm.swivel(q)                        # elbow swivel angle [rad]
    q = arm.ik(hand_pose, psi, q_seed=q)       # closed-form S-R-S inverse kinematics
    humanlike.swivel_angle(S, E, W)            # psi from shoulder, elbow, wrist centres
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from humanlike._version import __version__
from humanlike.exceptions import HumanlikeError
from humanlike.robots import available_robots, load_robot
from humanlike.swivel import angle_diff, angle_rmse, swivel_angle, wrap_angle

if TYPE_CHECKING:  # real signatures for help(), IDEs and mypy; imported lazily at run time
    from humanlike.learning import fit_swivel, load_swivel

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

# Names served from a subpackage on first use, so that ``import humanlike`` loads no torch.
_LAZY = {"fit_swivel": "humanlike.learning", "load_swivel": "humanlike.learning"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value  # later look-ups skip this hook
        return value
    raise AttributeError(f"module 'humanlike' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
