"""``load_robot(name)``: the one entry point to every robot model of humanlike.

The registry sits above the subsystems that define robots (``kinematics`` for the arms, ``op3``
for the humanoid), so that no lower layer names an upper one. Loader modules are imported on
demand.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any, Literal, overload

from humanlike.exceptions import UnknownRobotError

if TYPE_CHECKING:  # the loaders' return types, without importing them at run time
    from humanlike.kinematics.srs import SRSArm
    from humanlike.op3.robot import Op3Robot

__all__ = ["available_robots", "load_robot", "robot_info"]

# name -> (module, loader function, one-line description). Modules are imported on demand.
_REGISTRY: dict[str, tuple[str, str, str]] = {
    "kuka_lwr4": (
        "humanlike.kinematics.lwr4",
        "load_kuka_lwr4",
        "KUKA LWR4+-like 7-DoF S-R-S arm (robots/kuka_lwr4)",
    ),
    "human_right_arm": (
        "humanlike.kinematics.human_arm",
        "load_human_right_arm",
        "human right arm, 7-DoF S-R-S, shoulder-centre root (example-robot-data human.urdf)",
    ),
    "human_left_arm": (
        "humanlike.kinematics.human_arm",
        "load_human_left_arm",
        "human left arm, 7-DoF S-R-S, shoulder-centre root (example-robot-data human.urdf)",
    ),
    "op3": (
        "humanlike.op3.robot",
        "load_op3",
        "ROBOTIS OP3-like upper body: arms, head, camera (robots/op3)",
    ),
}


def available_robots() -> list[str]:
    """Names accepted by :func:`load_robot`."""
    return list(_REGISTRY)


@overload
def load_robot(name: Literal["kuka_lwr4"]) -> SRSArm: ...


@overload
def load_robot(
    name: Literal["human_right_arm", "human_left_arm"],
    *,
    upper_arm: float = ...,
    forearm: float = ...,
    hand: float = ...,
) -> SRSArm: ...


@overload
def load_robot(name: Literal["op3"]) -> Op3Robot: ...


@overload
def load_robot(name: str, **kwargs: float) -> Any: ...


def load_robot(name: str, **kwargs: float) -> Any:
    """Load a robot model by name.

    Args:
        name: One of :func:`available_robots`: ``"kuka_lwr4"``, ``"human_right_arm"``,
            ``"human_left_arm"``, ``"op3"``.
        **kwargs: Passed to the robot's loader (for the human arms: ``upper_arm``, ``forearm``,
            ``hand`` segment lengths [m]).

    Returns:
        A :class:`~humanlike.kinematics.Robot` (an :class:`~humanlike.kinematics.SRSArm` for the
        7-DoF arms).

    Raises:
        UnknownRobotError: ``name`` is not known; the message lists the known names.
    """
    if name not in _REGISTRY:
        raise UnknownRobotError(f"unknown robot {name!r}; expected one of {available_robots()}")
    module, attr, _ = _REGISTRY[name]
    return getattr(importlib.import_module(module), attr)(**kwargs)


def robot_info(name: str) -> dict[str, Any]:
    """Name, degrees of freedom and description of a known robot (loads it)."""
    robot = load_robot(name)
    return {"name": name, "dof": robot.nv, "description": _REGISTRY[name][2]}
