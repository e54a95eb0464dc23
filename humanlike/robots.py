"""``load_robot(name)``: the one entry point to every robot model of humanlike.

The registry sits above the subsystems that define robots (``kinematics`` for the arms, ``op3``
for the humanoid), so that no lower layer names an upper one. Loader modules are imported on
demand.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, overload

from humanlike.exceptions import InvalidInputError, UnknownRobotError

if TYPE_CHECKING:  # the loaders' return types, without importing them at run time
    from humanlike.kinematics.arm import Arm, PointSpec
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
    "panda": (
        "humanlike.kinematics.panda",
        "load_panda",
        "Franka Emika Panda, 7-DoF, not S-R-S, numeric IK (example-robot-data panda.urdf)",
    ),
    "op3": (
        "humanlike.op3.robot",
        "load_op3",
        "ROBOTIS OP3-like upper body: arms, head, camera (robots/op3)",
    ),
}


# name -> the keyword arguments its loader takes (checked here: a typo is refused by name,
# not with the loader's TypeError)
_KEYWORDS: dict[str, tuple[str, ...]] = {
    "kuka_lwr4": ("base_rotation",),
    "human_right_arm": ("upper_arm", "forearm", "hand"),
    "human_left_arm": ("upper_arm", "forearm", "hand"),
    "panda": (),
    "op3": (),
}
_URDF_KEYWORDS = ("shoulder", "elbow", "wrist", "hand", "robot_name", "home", "swivel_reference")


def _check_keywords(what: str, kwargs: dict[str, Any], known: tuple[str, ...]) -> None:
    unknown = sorted(k for k in kwargs if k not in known)
    if unknown:
        raise InvalidInputError(
            f"Expected keyword arguments of {what} among {list(known)}, got unknown {unknown}"
        )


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
def load_robot(name: Literal["panda"]) -> Arm: ...


@overload
def load_robot(name: Literal["op3"]) -> Op3Robot: ...


@overload
def load_robot(
    name: None = None,
    *,
    urdf: str | Path,
    shoulder: PointSpec,
    elbow: PointSpec,
    wrist: PointSpec,
    hand: str,
    robot_name: str | None = ...,
    **kwargs: Any,
) -> Arm: ...


@overload
def load_robot(name: str, **kwargs: Any) -> Any: ...


def load_robot(name: str | None = None, *, urdf: str | Path | None = None, **kwargs: Any) -> Any:
    """Load a robot model by name, or a user's 7-DoF arm from a URDF.

    Args:
        name: One of :func:`available_robots`: ``"kuka_lwr4"``, ``"human_right_arm"``,
            ``"human_left_arm"``, ``"panda"``, ``"op3"``. None with ``urdf``.
        urdf: Path of a 7-DoF arm's URDF (instead of ``name``); then ``shoulder``, ``elbow``,
            ``wrist`` (each a joint or frame name, or ``(name, offset [m])``) and ``hand`` (the
            frame the hand task controls) are required, and ``robot_name`` (default the
            URDF's robot name), ``home``, ``swivel_reference`` optional
            (:func:`humanlike.kinematics.load_arm`).
        **kwargs: Passed to the robot's loader (for the human arms: ``upper_arm``, ``forearm``,
            ``hand`` segment lengths [m]; for ``urdf``: see above).

    Returns:
        A :class:`~humanlike.kinematics.Robot`: an :class:`~humanlike.kinematics.Arm` for the
        7-DoF arms (an :class:`~humanlike.kinematics.SRSArm`, with closed-form IK, for
        ``kuka_lwr4`` and the human arms).

    Raises:
        UnknownRobotError: ``name`` is not known; the message lists the known names.
        InvalidInputError: Both or neither of ``name`` and ``urdf``, ``urdf`` without one of
            ``shoulder``, ``elbow``, ``wrist``, ``hand``, a keyword argument the robot's loader
            does not take, or a bad value of one (a segment length outside [0.01, 1] m).
        RobotModelError: The URDF is not a 7-DoF serial arm (for example a humanoid or a 6-DoF
            arm), or names a point or frame it lacks.
    """
    if urdf is not None:
        _check_keywords("load_robot(urdf=...)", kwargs, _URDF_KEYWORDS)
        if name is not None:
            raise InvalidInputError(
                f"Expected either a robot name or urdf=PATH, got both ({name!r}, {str(urdf)!r}); "
                "name a URDF arm with robot_name="
            )
        missing = [k for k in ("shoulder", "elbow", "wrist", "hand") if kwargs.get(k) is None]
        if missing:
            raise InvalidInputError(
                f"Expected shoulder, elbow, wrist and hand with urdf={str(urdf)!r}, missing "
                f"{missing}"
            )
        from humanlike.kinematics.urdf_arm import load_arm

        robot_name = kwargs.pop("robot_name", None)
        return load_arm(urdf, name=robot_name, **kwargs)
    if name is None:
        raise InvalidInputError(
            f"Expected a robot name (one of {available_robots()}) or urdf=PATH, got neither"
        )
    if name not in _REGISTRY:
        raise UnknownRobotError(f"unknown robot {name!r}; expected one of {available_robots()}")
    _check_keywords(f"load_robot({name!r})", kwargs, _KEYWORDS[name])
    module, attr, _ = _REGISTRY[name]
    return getattr(importlib.import_module(module), attr)(**kwargs)


def robot_info(name: str) -> dict[str, Any]:
    """Name, degrees of freedom and description of a known robot (loads it)."""
    robot = load_robot(name)
    return {"name": name, "dof": robot.nv, "description": _REGISTRY[name][2]}
