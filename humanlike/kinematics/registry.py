"""``load_robot(name)``: the one entry point to every robot model of humanlike."""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any

from humanlike.exceptions import UnknownRobotError

__all__ = ["available_robots", "load_robot", "module_exists", "robot_info"]


def module_exists(module: str) -> bool:
    """Whether ``module`` can be imported (False also when a parent package is missing)."""
    try:
        return importlib.util.find_spec(module) is not None
    except ModuleNotFoundError:  # a parent package is missing
        return False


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
    """Names accepted by :func:`load_robot` whose implementation is installed."""
    names = []
    for name, (module, _, _) in _REGISTRY.items():
        if module_exists(module):
            names.append(name)
    return names


def load_robot(name: str, **kwargs: Any):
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
    if name not in _REGISTRY or name not in available_robots():
        raise UnknownRobotError(f"unknown robot {name!r}; expected one of {available_robots()}")
    module, attr, _ = _REGISTRY[name]
    return getattr(importlib.import_module(module), attr)(**kwargs)


def robot_info(name: str) -> dict[str, Any]:
    """Name, degrees of freedom and description of a known robot (loads it)."""
    robot = load_robot(name)
    return {"name": name, "dof": robot.nv, "description": _REGISTRY[name][2]}
