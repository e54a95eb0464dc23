"""The Franka Panda's two-finger gripper, from example-robot-data's ``panda.urdf``.

``humanlike.load_robot("panda")`` locks the two finger joints (the controller drives the 7 arm
joints). The gripper is simulated beside the arm here, kinematically: both fingers move
symmetrically (``panda_finger_joint2`` mimics ``panda_finger_joint1``), each between 0 and
its URDF limit of 0.04 m (opening 0-0.08 m) at its URDF velocity limit of 0.2 m/s, towards the
commanded state, and stop on an object between them. :func:`panda_gripper` reads these numbers
and the finger joints' placement relative to the tool centre point (``panda_hand_tcp``) from the
URDF with Pinocchio, so nothing here is typed in from a data sheet.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._checks import check_range, check_vector
from humanlike.eeg.decision import CLOSED, Action
from humanlike.exceptions import InvalidInputError
from humanlike.kinematics.panda import PANDA_URDF
from humanlike.kinematics.resources import example_robot_data_path

__all__ = ["GripperSpec", "panda_gripper", "GraspObject", "GripperTrace", "simulate_gripper"]


@dataclass(frozen=True)
class GripperSpec:
    """A parallel two-finger gripper.

    Attributes:
        stroke: Travel of each finger [m] (opening = 2 x finger position).
        speed: Finger speed [m/s].
        finger_origin: Origin of the finger joints in the tool frame [m], ``(3,)``.
        finger_axis: Direction the first finger opens along, in the tool frame, ``(3,)``.
    """

    stroke: float
    speed: float
    finger_origin: tuple[float, float, float]
    finger_axis: tuple[float, float, float]

    def check_width(self, width: float) -> None:
        """Refuse an object wider than the gripper opens (``2 x stroke``) [m].

        Raises:
            InvalidInputError: ``Expected an object at most 0.08 m wide (the gripper's
                opening, 2 x its stroke of 0.04 m), got 0.1 m``.
        """
        if width > 2.0 * self.stroke:
            raise InvalidInputError(
                f"Expected an object at most {2.0 * self.stroke:g} m wide (the gripper's "
                f"opening, 2 x its stroke of {self.stroke:g} m), got {width:g} m"
            )


def panda_gripper() -> GripperSpec:
    """The Panda's gripper as its URDF describes it (``panda_finger_joint1``/``2``).

    Raises:
        RobotModelError: example-robot-data is missing (from ``example_robot_data_path``).
    """
    model = pin.buildModelFromUrdf(str(example_robot_data_path(PANDA_URDF)))
    jid = model.getJointId("panda_finger_joint1")
    iq, iv = model.idx_qs[jid], model.idx_vs[jid]
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    tcp = data.oMf[model.getFrameId("panda_hand_tcp")]
    finger = data.oMi[jid]
    rel = tcp.inverse() * finger
    # the first finger's prismatic axis (URDF "0 1 0" in the finger joint frame), in the tool frame
    axis = rel.rotation @ np.array([0.0, 1.0, 0.0])
    return GripperSpec(
        stroke=float(model.upperPositionLimit[iq] - model.lowerPositionLimit[iq]),
        speed=float(model.velocityLimit[iv]),
        finger_origin=tuple(float(x) for x in rel.translation),  # type: ignore[arg-type]
        finger_axis=tuple(float(x) for x in axis),  # type: ignore[arg-type]
    )


@dataclass
class GraspObject:
    """A box to grasp: its centre [m] ``(3,)`` (the tool centre point at a grasp), its width
    across the fingers [m] and the hand's position tolerance for a grasp [m].
    """

    position: tuple[float, float, float]
    width: float = 0.04
    tolerance: float = 0.01

    def __post_init__(self) -> None:
        """Raises InvalidInputError for a position that is not 3 finite numbers, or a width
        or tolerance that is not a finite number > 0.
        """
        check_vector(self.position, 3, "position", "[m]")
        check_range(self.width, "width", 0.0, None, "[m]", lo_open=True)
        check_range(self.tolerance, "tolerance", 0.0, None, "[m]", lo_open=True)


class GripperTrace(NamedTuple):
    """The gripper and the object over time (``T`` samples on the arm's record grid).

    Attributes:
        finger: Position of each finger [m] (0 closed, ``stroke`` open), ``(T,)``.
        command: Commanded state (0 open, 1 closed), ``(T,)``.
        held: Whether the object is held, ``(T,)`` bool.
        object_pos: Object centre [m], ``(T, 3)``.
        grasps: Per close action: ``(time [s], success)``.
    """

    finger: NDArray[np.float64]
    command: NDArray[np.int64]
    held: NDArray[np.bool_]
    object_pos: NDArray[np.float64]
    grasps: list[tuple[float, bool]]


def simulate_gripper(
    t: NDArray,
    hand_pos: NDArray,
    actions: list[Action],
    spec: GripperSpec,
    obj: GraspObject,
) -> GripperTrace:
    """Fingers and object along a recorded arm motion.

    The fingers move at ``spec.speed`` towards the commanded state (open: ``stroke``; closed:
    0, or half the object's width when the object is between them). A close action grasps the
    object when the fingers reach it while the tool centre point is within ``obj.tolerance`` of
    the object's centre; a held object moves with the hand and stays where it is let go.

    Args:
        t: Times of the arm record [s], ``(T,)``.
        hand_pos: Tool centre point [m], ``(T, 3)``.
        actions: Gripper actions (:func:`~humanlike.eeg.decision.decide`); the gripper starts
            open.
        spec: :class:`GripperSpec`.
        obj: :class:`GraspObject`.

    Raises:
        InvalidInputError: ``t`` and ``hand_pos`` not of shapes ``(T,)`` and ``(T, 3)``, or an
            object wider than the gripper opens (``2 x spec.stroke``: it could never be
            grasped, and every close action would fail without a word).
    """
    tt = np.asarray(t, dtype=float)
    H = np.asarray(hand_pos, dtype=float)
    if tt.ndim != 1 or H.shape != (tt.size, 3):
        raise InvalidInputError(f"Expected t (T,) and hand_pos (T, 3), got {tt.shape}, {H.shape}")
    spec.check_width(obj.width)
    n = tt.size
    finger = np.zeros(n)
    command = np.zeros(n, dtype=np.int64)
    held = np.zeros(n, dtype=bool)
    obj_pos = np.zeros((n, 3))
    pos = np.asarray(obj.position, dtype=float).copy()
    f = spec.stroke
    cmd = 0
    is_held = False
    k = 0
    grasps: list[tuple[float, bool]] = []
    pending: float | None = None  # time of a close action whose outcome is not known yet
    half = 0.5 * obj.width
    for i in range(n):
        while k < len(actions) and actions[k].t <= tt[i]:
            cmd = actions[k].state
            if cmd == CLOSED:
                if pending is not None:
                    grasps.append((pending, False))
                pending = actions[k].t
            else:
                if pending is not None:
                    grasps.append((pending, False))
                    pending = None
                is_held = False
            k += 1
        dt = tt[i] - tt[i - 1] if i else 0.0
        near = float(np.linalg.norm(H[i] - pos)) <= obj.tolerance
        between = is_held or (near and f >= half)
        goal = spec.stroke if cmd == 0 else (half if between else 0.0)
        step = spec.speed * dt
        f = min(f + step, goal) if goal > f else max(f - step, goal)
        if cmd == CLOSED and not is_held and between and abs(f - half) < 1e-12:
            is_held = True
            if pending is not None:
                grasps.append((pending, True))
                pending = None
        if cmd == CLOSED and not is_held and f <= 1e-12 and pending is not None:
            grasps.append((pending, False))  # closed on nothing
            pending = None
        if is_held:
            pos = H[i].copy()
        finger[i], command[i], held[i], obj_pos[i] = f, cmd, is_held, pos
    if pending is not None:
        grasps.append((pending, False))
    return GripperTrace(finger, command, held, obj_pos, grasps)
