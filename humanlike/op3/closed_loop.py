"""Closed loop in simulation: head-camera image -> trained model -> shoulder joint targets.

The test scenario of the paper: the held-out orange-ball manipulation. The scripted operator
performs it once as the reference. Then the simulated robot starts from the reference's first
pose and, at every frame, the camera image of the *simulated* scene is rendered, each trained
model predicts its shoulder joint (roll and/or pitch), and that prediction becomes the target of
the shoulder joint of both arms (mirrored); joints without a model (the elbow, and the pitch when
only a roll model is given) follow the reference. A joint moves towards its target by at most
``max_step`` per frame (the servo). The object is grasped when both hands are at its sides at the
start of the lift, and then moves with the hands; otherwise it stays on the table.

Because the images come from the simulated state, a wrong prediction changes the next image:
the loop is closed through the renderer.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_int, check_range
from humanlike.exceptions import InvalidInputError
from humanlike.op3.dataset import LABEL_JOINTS
from humanlike.op3.models import Op3Net
from humanlike.op3.render import Renderer
from humanlike.op3.robot import ARM_JOINTS, HAND_RADIUS, Op3Robot, load_op3
from humanlike.op3.scene import TEST_OBJECT, PlacedObject, place_object
from humanlike.op3.teleop import ScriptedOperator
from humanlike.op3.train import predict

__all__ = ["ClosedLoopResult", "run_closed_loop"]


@dataclass
class ClosedLoopResult:
    """One closed-loop run.

    Attributes:
        reference: Teleoperated joint positions [rad], shape ``(T, 8)``.
        q: Simulated joint positions [rad], shape ``(T, 8)``.
        predicted: joint (``"roll"``/``"pitch"``) -> model predictions [rad], shape ``(T,)``.
        object_center: Simulated object centre [m], shape ``(T, 3)``.
        reference_object_center: Object centre in the reference [m], shape ``(T, 3)``.
        grasped: Whether the simulated hands picked the object up.
        rms: ``"sho_pitch"``, ``"sho_roll"``, ``"el"`` -> RMS deviation of the simulated right
            arm's joint from the reference [rad].
        images: The rendered frames, ``(T, H, W, 3)`` uint8, if kept.
        joint_names: Columns of ``q``.
        object: The object (its final simulated pose).
    """

    reference: NDArray[np.float64]
    q: NDArray[np.float64]
    predicted: dict[str, NDArray[np.float64]]
    object_center: NDArray[np.float64]
    reference_object_center: NDArray[np.float64]
    grasped: bool
    rms: dict[str, float]
    joint_names: tuple[str, ...]
    object: PlacedObject
    images: NDArray[np.uint8] | None = None
    extra: dict = field(default_factory=dict)


def _near_sides(robot: Op3Robot, q: NDArray, obj: PlacedObject, tol: float) -> bool:
    pts = robot.arm_points(q)
    reach = obj.spec.half_width + HAND_RADIUS + tol
    return all(
        np.linalg.norm((pts[s].hand - obj.center)[[0, 2]]) < max(tol, 0.5 * obj.spec.height)
        and abs(abs(pts[s].hand[1] - obj.center[1]) - (reach - tol)) < tol
        for s in ("r", "l")
    )


def run_closed_loop(
    models: dict[str, Op3Net],
    robot: Op3Robot | None = None,
    seed: int = 10_000,
    max_step: float = 0.1,
    grasp_tolerance: float = 0.02,
    keep_images: bool = False,
    object_name: str = TEST_OBJECT,
    max_frames: int | None = None,
) -> ClosedLoopResult:
    """Drive the OP3 shoulders with trained models on the test manipulation.

    Args:
        models: ``{"roll": net}`` and/or ``{"pitch": net}``, all with the same input size.
        robot: The OP3 (loaded if None).
        seed: Seed of the reference manipulation (the training run's test episode uses
            ``seed + 10000`` of its own seed: 10000 for seed 0).
        max_step: Largest joint motion per frame [rad] (> 0).
        grasp_tolerance: How far [m] the hands may be from the object's sides to grasp it
            (>= 0).
        keep_images: Keep every rendered frame in the result.
        object_name: The object (default: the held-out orange ball).
        max_frames: Run only the first ``max_frames`` frames of the manipulation (None: all
            of it; a cut run ends before the lift, so nothing is grasped).

    Raises:
        InvalidInputError: No model, an unknown joint, a model that is not an :class:`Op3Net`,
            models of different input sizes, ``max_frames`` not an integer >= 1,
            ``max_step`` not > 0, ``grasp_tolerance`` < 0, ``seed`` < 0 or an unknown object.
    """
    if not isinstance(models, dict) or not models:
        raise InvalidInputError("expected at least one model: {'roll': net} and/or {'pitch': net}")
    for j, net in models.items():
        if j not in LABEL_JOINTS:
            raise InvalidInputError(f"expected model keys 'roll'/'pitch', got {j!r}")
        if not isinstance(net, Op3Net):
            raise InvalidInputError(
                f"Expected models[{j!r}] as an OP3 model (Op3Net, from load_model), got "
                f"{type(net).__name__}"
            )
    shapes = {tuple(net.cfg.input_shape) for net in models.values()}
    if len(shapes) != 1:
        raise InvalidInputError(f"expected models of one input size, got {sorted(shapes)}")
    if max_frames is not None and (
        isinstance(max_frames, bool) or not isinstance(max_frames, (int, np.integer))
    ):
        raise InvalidInputError(f"expected max_frames an integer >= 1 or None, got {max_frames!r}")
    if max_frames is not None and max_frames < 1:
        raise InvalidInputError(f"expected max_frames >= 1 or None, got {max_frames}")
    # a step <= 0 froze or reversed the servo, NaN made q NaN; a negative tolerance never grasps
    max_step = check_range(max_step, "max_step", 0.0, None, "[rad]", lo_open=True)
    grasp_tolerance = check_range(grasp_tolerance, "grasp_tolerance", 0.0, None, "[m]")
    check_int(seed, "seed", 0)
    if robot is not None and not isinstance(robot, Op3Robot):
        raise InvalidInputError(
            f"Expected robot as an Op3Robot (humanlike.load_robot('op3')) or None, got "
            f"{type(robot).__name__}"
        )
    _, h, w = shapes.pop()
    robot = robot or load_op3()
    renderer = Renderer(robot, h, w)
    rng = np.random.default_rng(seed)
    ref_obj = place_object(object_name, rng)
    start_center = ref_obj.center.copy()
    frames = ScriptedOperator(robot).run(ref_obj, rng)[:max_frames]
    reference = np.array([f.q for f in frames])
    ref_centers = np.array([f.object_center for f in frames])
    phases = np.array([f.phase for f in frames])
    obj = PlacedObject(ref_obj.spec, start_center.copy(), ref_obj.yaw)
    joint_of = {"roll": "sho_roll", "pitch": "sho_pitch"}
    lo, hi = robot.lower, robot.upper
    q = reference[0].copy()
    qs, centers, images = [], [], []
    preds: dict[str, list[float]] = {j: [] for j in models}
    offset, grasped = None, False
    for t in range(len(frames)):
        img = renderer.render(q, obj)
        qs.append(q.copy())
        centers.append(obj.center.copy())
        if keep_images:
            images.append(img)
        target = reference[min(t + 1, len(frames) - 1)].copy()
        for j, net in models.items():
            p = float(predict(net, img[None])[0])
            preds[j].append(p)
            target[robot.joint_index("r_" + joint_of[j])] = p
            target[robot.joint_index("l_" + joint_of[j])] = -p
        q = np.clip(q + np.clip(target - q, -max_step, max_step), lo, hi)
        if phases[min(t + 1, len(frames) - 1)] == 2 and offset is None and not grasped:
            grasped = _near_sides(robot, q, obj, grasp_tolerance)
            if grasped:
                pts = robot.arm_points(q)
                offset = obj.center - 0.5 * (pts["r"].hand + pts["l"].hand)
        if offset is not None:
            pts = robot.arm_points(q)
            obj.center = 0.5 * (pts["r"].hand + pts["l"].hand) + offset
    Q = np.array(qs)
    rms = {}
    for name in ARM_JOINTS:
        i = robot.joint_index("r_" + name)
        rms[name] = float(np.sqrt(np.mean((Q[:, i] - reference[:, i]) ** 2)))
    return ClosedLoopResult(
        reference=reference,
        q=Q,
        predicted={j: np.array(v) for j, v in preds.items()},
        object_center=np.array(centers),
        reference_object_center=ref_centers,
        grasped=grasped,
        rms=rms,
        joint_names=tuple(robot.joint_names),
        object=obj,
        images=np.array(images) if keep_images else None,
    )
