"""A scripted keyboard operator that teleoperates both OP3 arms to pick up an object.

A person at a keyboard moves the robot by discrete key presses, each one a fixed increment of one
joint. The keys act on both arms at once, mirrored (``l_* = -r_*``), so one key pair per joint:

=====  =====================  =====  =====================
key    action                 key    action
=====  =====================  =====  =====================
``w``  shoulder pitch +step   ``s``  shoulder pitch -step
``d``  shoulder roll +step    ``a``  shoulder roll -step
``e``  elbow +step            ``q``  elbow -step
=====  =====================  =====  =====================

The scripted operator has three goals per object: hands open beside the object (pre-grasp), hands
on the object's sides (grasp), object lifted up and towards the body (lift). Its goals are
joint-space targets found by inverse kinematics of the hands; towards each goal it presses, one
key per frame, the key of a joint still more than half a step away (a joint drawn with
probability proportional to its remaining error) and, with probability ``slip``, a wrong key that
it corrects later, as people do. After each press the joint positions and the head-camera image
are recorded. From the grasp on, the object moves with the hands.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._checks import check_int, check_range
from humanlike.exceptions import InvalidInputError
from humanlike.op3.robot import ARM_JOINTS, HAND_RADIUS, Op3Robot
from humanlike.op3.scene import PlacedObject

__all__ = ["KEYMAP", "TeleopConfig", "Frame", "hand_ik", "ScriptedOperator"]

KEYMAP: dict[str, tuple[int, int]] = {  # key -> (index in ARM_JOINTS, direction)
    "w": (0, +1),
    "s": (0, -1),
    "d": (1, +1),
    "a": (1, -1),
    "e": (2, +1),
    "q": (2, -1),
}
REST = (0.8, -1.2, 0.5)  # right arm (pitch, roll, elbow) at the start: ready, hands in front [rad]


@dataclass
class TeleopConfig:
    """Behaviour of the scripted operator.

    Attributes:
        step: Joint increment per key press [rad].
        slip: Probability that a press is a wrong key.
        start_jitter: Start pose offset, in key presses, drawn uniformly per joint in
            ``[-start_jitter, start_jitter]``.
        pregrasp_clearance: Extra lateral gap of the open hands beside the object [m].
        squeeze: How far the grasping hands press into the object's sides [m].
        lift_pitch: Shoulder-pitch increase that lifts the grasped object [rad].
        max_frames: Safety cap on the frames of one episode.
    """

    step: float = 0.05
    slip: float = 0.04
    start_jitter: int = 2
    pregrasp_clearance: float = 0.035
    squeeze: float = 0.003
    lift_pitch: float = 0.4
    max_frames: int = 400

    def __post_init__(self) -> None:
        """Refuse values the operator cannot use (InvalidInputError naming the field)."""
        check_range(self.step, "step", 0.0, 1.0, "[rad]", lo_open=True)
        check_range(self.slip, "slip", 0.0, 1.0, hi_open=True)
        check_int(self.start_jitter, "start_jitter", 0, 1000)
        check_range(self.pregrasp_clearance, "pregrasp_clearance", 0.0, 1.0, "[m]")
        check_range(self.squeeze, "squeeze", 0.0, 0.1, "[m]")
        check_range(self.lift_pitch, "lift_pitch", -3.2, 3.2, "[rad]")
        check_int(self.max_frames, "max_frames", 1, 1_000_000)


@dataclass
class Frame:
    """One recorded step.

    Attributes:
        q: Joint positions [rad], shape ``(8,)``.
        key: The key pressed before this frame (``""`` for the first frame).
        phase: 0 pre-grasp, 1 grasp, 2 lift.
        object_center: Object centre [m], shape ``(3,)``.
    """

    q: NDArray[np.float64]
    key: str
    phase: int
    object_center: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))


def hand_ik(
    robot: Op3Robot,
    target: NDArray[np.float64],
    seed=(0.9, -0.9, 0.8),
    iters: int = 200,
    tol: float = 1e-4,
) -> tuple[NDArray[np.float64], float]:
    """Right-arm joint positions placing the right hand centre at ``target``.

    Damped least squares on the hand position, clipped to the joint limits.

    Args:
        robot: The OP3.
        target: Hand centre in the body frame [m], shape ``(3,)``.
        seed: Initial ``(pitch, roll, elbow)`` [rad].
        iters: Iteration cap.
        tol: Position tolerance [m].

    Returns:
        ``(arm, error)``: ``(pitch, roll, elbow)`` [rad], shape ``(3,)``, and the remaining hand
        position error [m].

    Raises:
        InvalidInputError: ``target`` not 3 finite numbers, ``iters`` not an integer >= 1, or
            ``tol`` not > 0.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise InvalidInputError(f"expected a finite hand target of shape (3,) [m], got {target}")
    iters = check_int(iters, "iters", 1)  # 0 returned the seed with an error of inf
    tol = check_range(tol, "tol", 0.0, None, "[m]", lo_open=True)
    cols = [robot.joint_index("r_" + j) for j in ARM_JOINTS]
    lo, hi = robot.lower[cols], robot.upper[cols]
    arm = np.array(seed, dtype=float)
    fid = robot.frame_id("r_hand")
    err = np.inf
    for _ in range(iters):
        q = robot.symmetric_q(*arm)
        pin.computeJointJacobians(robot.model, robot.data, q)
        pin.framesForwardKinematics(robot.model, robot.data, q)
        e = target - robot.data.oMf[fid].translation
        err = float(np.linalg.norm(e))
        if err < tol:
            break
        jac = pin.getFrameJacobian(
            robot.model, robot.data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:3, cols]
        dq = jac.T @ np.linalg.solve(jac @ jac.T + 1e-4 * np.eye(3), e)
        arm = np.clip(arm + np.clip(dq, -0.2, 0.2), lo, hi)
    return arm, err


class ScriptedOperator:
    """Generates one pick-up episode per call, as a keyboard operator would.

    Args:
        robot: The OP3.
        config: Operator behaviour.
    """

    def __init__(self, robot: Op3Robot, config: TeleopConfig | None = None) -> None:
        self.robot = robot
        self.cfg = config or TeleopConfig()
        cols = [robot.joint_index("r_" + j) for j in ARM_JOINTS]
        self._lo, self._hi = robot.lower[cols], robot.upper[cols]

    def goals(self, obj: PlacedObject) -> list[NDArray[np.float64]]:
        """Right-arm ``(pitch, roll, elbow)`` goals [rad], each shape ``(3,)``, for pre-grasp,
        grasp and lift.
        """
        c = self.cfg
        x, y, z = obj.center
        side = obj.spec.half_width + HAND_RADIUS
        # The right hand goes to the object's right side (-y); the left hand mirrors it about
        # y = 0 (the mirrored keys cannot do otherwise), so the hands close on y = 0 and an
        # object placed off-centre is pushed to the middle when grasped.
        grasp, _ = hand_ik(self.robot, np.array([x, -(side - c.squeeze), z]))
        pre, _ = hand_ik(
            self.robot, np.array([x, -(side + c.pregrasp_clearance), z + 0.03]), tuple(grasp)
        )
        # Lifting swings both arms up about the shoulder-pitch axis (the y axis): the hands keep
        # their lateral positions, so the grasp holds while the object rises towards the body.
        lift = grasp + np.array([c.lift_pitch, 0.0, 0.0])
        return [pre, grasp, np.clip(lift, self._lo, self._hi)]

    def run(self, obj: PlacedObject, rng: np.random.Generator) -> list[Frame]:
        """Teleoperate one pick-up of ``obj`` (the object is moved in place while lifted).

        Args:
            obj: The object on the table; its ``center`` [m] is updated as it is pushed and
                lifted.
            rng: The random generator of the start pose, the key choices and the slips.

        Returns:
            The recorded frames, first the start pose.
        """
        c = self.cfg
        arm = np.array(REST) + c.step * rng.integers(-c.start_jitter, c.start_jitter + 1, 3)
        arm = np.clip(arm, self._lo, self._hi)
        frames = [Frame(self.robot.symmetric_q(*arm), "", 0, obj.center.copy())]
        keys_by_joint = {(j, s): k for k, (j, s) in KEYMAP.items()}
        offset = None
        for phase, goal in enumerate(self.goals(obj)):
            while len(frames) < c.max_frames:
                err = goal - arm
                open_ = np.abs(err) > 0.5 * c.step
                if not open_.any():
                    break
                if rng.random() < c.slip:
                    key = list(KEYMAP)[int(rng.integers(len(KEYMAP)))]
                else:
                    w = np.abs(err) * open_
                    j = int(rng.choice(3, p=w / w.sum()))
                    key = keys_by_joint[(j, int(np.sign(err[j])))]
                j, s = KEYMAP[key]
                arm[j] = np.clip(arm[j] + s * c.step, self._lo[j], self._hi[j])
                q = self.robot.symmetric_q(*arm)
                if offset is None:
                    self._push(obj, q)
                if phase == 2:
                    mid = self._hand_mid(q)
                    if offset is None:
                        offset = obj.center - mid
                    obj.center = mid + offset
                frames.append(Frame(q, key, phase, obj.center.copy()))
        return frames

    def _push(self, obj: PlacedObject, q: NDArray[np.float64]) -> None:
        """Closing hands at the object's height push it sideways to lie between them."""
        pts = self.robot.arm_points(q)
        r, left = pts["r"].hand, pts["l"].hand
        if abs(r[2] - obj.center[2]) > 0.5 * obj.spec.height + HAND_RADIUS:
            return
        side = obj.spec.half_width + HAND_RADIUS
        lo, hi = r[1] + side, left[1] - side
        obj.center[1] = np.clip(obj.center[1], lo, hi) if lo <= hi else 0.5 * (lo + hi)

    def _hand_mid(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        pts = self.robot.arm_points(q)
        return 0.5 * (pts["r"].hand + pts["l"].hand)
