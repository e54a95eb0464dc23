"""Teleoperation retargeting: a recorded human arm mapped onto a 7-DoF arm (the LWR4 by default).

* :func:`teleop_trajectory`: the robot hand trajectory (and the recorded psi) from a human
  wrist trajectory, scaled by the ratio of the arm lengths into the robot's workspace and
  shifted by an offset, the hand orientation following the human hand's;
* :class:`HumanSwivelSource`: the inverse mapping, so that a human swivel model gives psi_hat
  for a desired *robot* hand pose;
* :func:`mounted_lwr4`: the LWR4 with its base rotated in the world (hung from the ceiling, or
  out from a shoulder), so that the human elbow posture suits its joint ranges;
* :func:`start_configuration`: the IK of the first target, psi as close to psi_hat as the joint
  limits allow.

The ``teleop`` scenario of :mod:`humanlike.control.scenarios` puts them together.
"""

from __future__ import annotations

import functools
import logging
import math
from pathlib import Path
from typing import Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike.exceptions import ControlError, InvalidInputError, RobotModelError
from humanlike.kinematics.lwr4 import load_kuka_lwr4
from humanlike.kinematics.resources import robot_dir
from humanlike.kinematics.srs import SRSArm
from humanlike.swivel.angles import wrap_angle

__all__ = [
    "HumanSwivelSource",
    "TeleopOptions",
    "TELEOP_MOUNTS",
    "TELEOP_MOUNT_OFFSETS",
    "TELEOP_MOUNT_HAND_RPY",
    "check_mountable",
    "mounted_lwr4",
    "start_configuration",
    "teleop_trajectory",
]

log = logging.getLogger(__name__)

TELEOP_MOUNTS = {
    "upright": (0.0, 0.0, 0.0),  # base z up (the URDF's frame is the world)
    "ceiling": (math.pi, 0.0, 0.0),  # base z down: the arm hangs from the shoulder like a human's
    # base z (0, -1, -1)/sqrt(2): out to the right of the body (the demonstrations are right
    # arms; world y is left) and 45 deg down, base x (0, -1, 1)/sqrt(2): R = Rx(3 pi/4) Rz(pi/2)
    "shoulder": (math.pi, -math.pi / 4, -math.pi / 2),
}
"""Base mountings of the teleop scenario: roll, pitch, yaw [rad] of the base in the world. The
shoulder centre stays on the same world point; the URDF is untouched (gravity and the swivel
reference, gravity down, are expressed in the rotated base)."""

TELEOP_MOUNT_OFFSETS = {
    "upright": (0.1, 0.0, 0.2),
    "ceiling": (0.1, 0.0, 0.2),
    "shoulder": (0.08, 0.0, 0.05),
}
"""Default teleop workspace shift [m] (world) per mount (``ScenarioConfig.teleop_offset=None``)."""

TELEOP_MOUNT_HAND_RPY = {
    "upright": (0.0, math.pi / 2, 0.0),  # flange z forward (world x)
    "ceiling": (0.0, math.pi / 2, 0.0),
    "shoulder": (0.0, math.pi / 2, math.pi / 4),  # flange z forward and 45 deg toward the body
}
"""Robot hand orientation at the start of the teleop trajectory (roll, pitch, yaw [rad], world)
per mount. With the elbow down (the human psi) a flange z straight forward lies along the
forearm for much of the ``pour`` motion: joint 6 passes 0 (axes 5 and 7 aligned, a wrist
singularity); turned 45 deg toward the body it keeps |q6| >= 0.65 rad at psi_hat
(``examples/sim_teleop_mounts_lwr4.py``)."""


class TeleopOptions(Protocol):
    """What :func:`teleop_trajectory` reads from its options; a
    :class:`~humanlike.control.scenarios.ScenarioConfig` has all of it (the fields are
    documented there).
    """

    teleop_demo: str
    teleop_data: str | None
    teleop_side: str
    teleop_offset: tuple[float, float, float] | None
    teleop_ramp: float
    teleop_speed: float
    teleop_mount: str
    seed: int


class HumanSwivelSource:
    """psi_hat for a robot hand pose from a human swivel model (the teleop mapping inverted).

    The robot's wrist target ``W = S + scale * w_h + offset`` came from a human wrist position
    ``w_h`` (shoulder frame, human scale) and its hand orientation ``R = R_h R_off``; this maps the
    desired *robot* hand pose back to ``(w_h, R_h)`` and asks the model.

    With ``return_std`` it returns ``(psi, std)`` [rad, rad], the model's calibrated standard
    deviation, and the controller weights its swivel task by that confidence
    (:func:`~humanlike.control.controller.swivel_confidence_weight`).

    Args:
        model: Anything with ``predict_pose(position (3,), rotation (3, 3)) -> psi`` [rad]
            (and ``predict_pose(..., return_std=True) -> (psi, std)`` for ``return_std``).
        shoulder: Robot shoulder centre S [m], shape ``(3,)``.
        wrist_in_hand: Wrist centre in the hand frame [m], shape ``(3,)``.
        scale: Robot arm length / human arm length [-].
        offset: Workspace shift [m], shape ``(3,)``.
        rotation_offset: ``R_off`` (hand frame of the human -> robot flange), shape ``(3, 3)``.
        return_std: Return ``(psi, std)``; None (default): whenever the model has an
            uncertainty estimate (its ``has_std``, true for the shipped ``"human"`` ensemble).
    """

    def __init__(
        self,
        model,
        shoulder,
        wrist_in_hand,
        scale,
        offset,
        rotation_offset,
        return_std: bool | None = None,
    ) -> None:
        if not hasattr(model, "predict_pose"):
            raise InvalidInputError("Expected a swivel model with predict_pose(position, rotation)")
        has_std = bool(getattr(model, "has_std", False))
        if return_std is None:
            return_std = has_std
        elif return_std and not has_std:
            raise InvalidInputError(
                "Expected a swivel model with an uncertainty estimate (has_std) for "
                f"return_std=True, got {type(model).__name__} without one"
            )
        self.return_std = bool(return_std)
        self.model = model
        self.shoulder = np.asarray(shoulder, float)
        self.wrist_in_hand = np.asarray(wrist_in_hand, float)
        self.inv_scale = 1.0 / float(scale)
        self.offset = np.asarray(offset, float)
        self.rotation_offset_T = np.asarray(rotation_offset, float).T
        # w_h = p / scale + R (w_hand / scale) - (S + offset) / scale
        self._w_hand_s = self.wrist_in_hand * self.inv_scale
        self._c = (self.shoulder + self.offset) * self.inv_scale
        self._identity = bool(np.array_equal(self.rotation_offset_T, np.eye(3)))
        # models with a compiled pose path (SwivelModel DCNN / FFNN / CFNN): the mapping above
        # and the prediction in one kernel call; others (LSTM, any predict_pose) the generic path
        make = getattr(model, "pose_predictor", None)
        self._fast = None
        if callable(make):
            self._fast = make(
                self.inv_scale,
                self._w_hand_s,
                self._c,
                None if self._identity else self.rotation_offset_T,
                **({"return_std": True} if self.return_std else {}),
            )

    def __call__(
        self, position: NDArray[np.float64], rotation: NDArray[np.float64]
    ) -> float | tuple[float, float]:
        """psi_hat [rad] (with ``return_std``: ``(psi_hat, std)``) for the desired flange
        position [m] and rotation (base frame).
        """
        if self._fast is not None:
            return self._fast(position, rotation)
        w_h = position * self.inv_scale
        w_h += np.dot(rotation, self._w_hand_s)
        w_h -= self._c
        R_h = rotation if self._identity else np.dot(rotation, self.rotation_offset_T)
        if self.return_std:
            psi, sd = self.model.predict_pose(w_h, R_h, return_std=True)
            return float(psi), float(sd)
        return float(self.model.predict_pose(w_h, R_h))


def _smooth(x: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    if k <= 1:
        return x
    ker = np.ones(k) / k
    pad = np.concatenate([np.repeat(x[:1], k, 0), x, np.repeat(x[-1:], k, 0)])
    out = np.stack([np.convolve(pad[:, j], ker, mode="same") for j in range(x.shape[1])], 1)
    return out[k:-k]


def _arm_length(demo) -> float:
    """Median upper arm + forearm length of a demonstration [m]."""
    upper = np.linalg.norm(demo.elbow - demo.shoulder, axis=1)
    fore = np.linalg.norm(demo.wrist - demo.elbow, axis=1)
    return float(np.median(upper + fore))


def _reference_wrist_mean(seed: int) -> NDArray[np.float64]:
    """Mean wrist position of the embedded 'pour' demonstration in its shoulder frame [m]."""
    return np.array(_reference_wrist_mean_cached(int(seed)))


@functools.lru_cache(maxsize=8)
def _reference_wrist_mean_cached(seed: int) -> tuple[float, ...]:
    # generating the embedded demonstrations takes seconds; the mean is the same every time
    ref = _demonstration(None, "right", "pour", seed)
    return tuple(ref.hand_pose_in_shoulder_frame()[0].mean(axis=0).tolist())


def _demonstration(data: str | None, side: str, task: str, seed: int):
    """The demonstration the teleop scenario plays: a recording file or an embedded task."""
    from humanlike.datasets import default_demonstrations, load_demonstrations

    if data is not None:
        demos = load_demonstrations(data, side=side)
        if len(demos) != 1:
            raise InvalidInputError(
                f"Expected one recording in teleop_data, got {len(demos)} from {data}"
            )
        return demos[0]
    demos = default_demonstrations(seed=seed)
    names = [getattr(d, "task", getattr(d, "name", "")) for d in demos]
    demo = next((d for d, n in zip(demos, names, strict=True) if n == task), None)
    if demo is None:
        raise ControlError(f"no demonstration {task!r}; available: {names}")
    return demo


def teleop_trajectory(arm, cfg: TeleopOptions, duration: float):
    """Robot hand trajectory and recorded psi of the teleop scenario.

    Returns:
        ``(target(t) -> (p, R, twist), psi_rec(t) -> psi [rad], mapping dict)``.
    """
    from scipy.interpolate import CubicSpline

    from humanlike.datasets.features import REFERENCE_ARM_LENGTH

    demo = _demonstration(cfg.teleop_data, cfg.teleop_side, cfg.teleop_demo, cfg.seed)
    pos, rot = demo.hand_pose_in_shoulder_frame()
    if demo.side == "left":  # the LWR4 plays a right arm: mirror y (and the orientations)
        M = np.diag([1.0, -1.0, 1.0])
        pos = pos @ M
        rot = None if rot is None else np.einsum("ij,njk,kl->nil", M, rot, M)
    position_only = rot is None
    if rot is None:  # position-only recording: the hand keeps its start orientation
        rot = np.repeat(np.eye(3)[None], len(pos), axis=0)
    psi = np.asarray(demo.target_psi(), float)
    t = np.asarray(demo.t, float) - float(demo.t[0])
    n = int(np.searchsorted(t, duration * max(cfg.teleop_speed, 1e-6) + 0.5)) + 1
    pos, rot, psi, t = pos[:n], rot[:n], psi[:n], t[:n]
    S = arm.shoulder  # any 7-DoF Arm: S, |E - S| and |W - E| at its home
    scale = (arm.upper_arm_length + arm.forearm_length) / REFERENCE_ARM_LENGTH
    mount_offset = TELEOP_MOUNT_OFFSETS.get(cfg.teleop_mount, TELEOP_MOUNT_OFFSETS["upright"])
    off = cfg.teleop_offset
    if cfg.teleop_data is not None:
        # a recorded subject: positions at the reference arm length (as the swivel models see
        # them), and by default centred where the embedded demonstration's wrist is on average
        pos = pos * (REFERENCE_ARM_LENGTH / _arm_length(demo))
        if off is None:
            centre = S + scale * _reference_wrist_mean(cfg.seed) + np.asarray(mount_offset)
            off = tuple(centre - S - scale * pos.mean(axis=0))
    if off is None:
        off = mount_offset
    offset = np.asarray(off, dtype=float)
    R_f0 = pin.utils.rpyToMatrix(
        *TELEOP_MOUNT_HAND_RPY.get(cfg.teleop_mount, TELEOP_MOUNT_HAND_RPY["upright"])
    )
    R_off = rot[0].T @ R_f0
    # the wrist point fixed in the hand frame (W on an S-R-S arm, the origin of joint 7 on the
    # Panda, 0.088 m from its W): the target wrist is p + R wrist_in_hand
    wrist_in_hand = arm.wrist_in_hand
    rv = np.array([pin.log3(rot[0].T @ R) for R in rot])
    k = 7  # moving average over 7 samples (0.23 s at 30 Hz): removes the Kinect-like noise
    W = S + scale * _smooth(pos, k) + offset
    sp_w = CubicSpline(t, W)
    sp_rv = CubicSpline(t, _smooth(rv, k))
    sp_psi = _smooth(np.unwrap(psi)[:, None], k)[:, 0]  # the same filter as the positions

    Tr = max(cfg.teleop_ramp, 1e-6)
    t_end = float(t[-1])
    if cfg.teleop_speed * (duration - 0.5 * Tr) > t_end:
        log.warning(
            "the recording lasts %.1f s, the run needs %.1f s of it: the last pose is held",
            t_end,
            cfg.teleop_speed * (duration - 0.5 * Tr),
        )

    sp = float(cfg.teleop_speed)

    def warp(tt: float) -> tuple[float, float]:
        """Recording time and its rate: ``sp t^2 / (2 Tr)`` during the ramp, then
        ``sp (t - Tr/2)``.
        """
        if tt < Tr:
            tau, rate = sp * tt * tt / (2.0 * Tr), sp * tt / Tr
        else:
            tau, rate = sp * (tt - 0.5 * Tr), sp
        if tau >= t_end:  # past the end of the recording: hold its last pose (no extrapolation)
            return t_end, 0.0
        return tau, rate

    def target(tt: float):
        tau, rate = warp(tt)
        R = rot[0] @ pin.exp3(sp_rv(tau)) @ R_off
        Wt = sp_w(tau)
        p = Wt - R @ wrist_in_hand
        omega = rate * (rot[0] @ sp_rv(tau, 1))  # small-offset approximation, feed-forward
        v = rate * sp_w(tau, 1) - np.cross(omega, R @ wrist_in_hand)
        return p, R, np.concatenate([v, omega])

    def psi_rec(tt: float) -> float:
        return float(np.interp(warp(tt)[0], t, sp_psi))

    mapping = dict(
        scale=scale,
        offset=offset,
        rotation_offset=R_off,
        wrist_in_hand=wrist_in_hand,
        recording_played_s=min(t_end, max(0.0, cfg.teleop_speed * (duration - 0.5 * Tr))),
        position_only=position_only,
    )
    return target, psi_rec, mapping


def check_mountable(arm, what: str) -> None:
    """Refuse an arm that :func:`mounted_lwr4` cannot rebuild: anything but the stock LWR4 (an
    :class:`~humanlike.kinematics.SRSArm` from ``robots/kuka_lwr4/kuka_lwr4.urdf``; a copy of
    that URDF, even named ``kuka_lwr4``, is not rebuilt, since its edits would be lost).

    Raises:
        RobotModelError: Another arm; the message says what came.
    """
    stock = robot_dir("kuka_lwr4") / "kuka_lwr4.urdf"
    path = getattr(arm, "urdf_path", None)
    same = path is not None and Path(path).resolve() == stock.resolve()
    if isinstance(arm, SRSArm) and getattr(arm, "name", None) == "kuka_lwr4" and same:
        return
    got = f"{type(arm).__name__} {getattr(arm, 'name', '')!r}"
    if path is not None:
        got += f" from {path}"
    raise RobotModelError(
        f"Expected the LWR4 (load_robot('kuka_lwr4')) for {what}, got {got}: the rotated "
        "mounts rebuild the stock LWR4 (robots/kuka_lwr4/kuka_lwr4.urdf); use "
        "teleop_mount='upright' on this arm"
    )


def mounted_lwr4(arm, R_m: NDArray[np.float64]):
    """The LWR4 of ``arm`` with its base rotated by ``R_m`` (3, 3) in the world.

    Raises :class:`~humanlike.exceptions.RobotModelError` for another arm than the LWR4.

    Returns ``(arm_m, p_m)``: a new :class:`~humanlike.kinematics.SRSArm`
    (:func:`~humanlike.kinematics.lwr4.load_kuka_lwr4` with ``base_rotation=R_m``) whose gravity
    and swivel reference (gravity down) are expressed in the rotated base, and the base position
    [m] in the world that keeps the shoulder centre where ``arm`` (upright) has it.
    """
    check_mountable(arm, "a rotated teleop mount")
    R_m = np.asarray(R_m, dtype=float)
    arm_m = load_kuka_lwr4(base_rotation=R_m)
    p_m = arm.geometry.shoulder - R_m @ arm_m.geometry.shoulder
    return arm_m, p_m


def start_configuration(arm, p, R, psi_hat: float | tuple[float, float]):
    """IK at the first target, psi as close to psi_hat [rad] as the joint limits allow.

    ``psi_hat`` may be a source's ``(psi, std)`` pair (the std is not used here).
    """
    if isinstance(psi_hat, tuple):
        psi_hat = psi_hat[0]
    best = None
    for d in np.linspace(0.0, math.pi, 25):
        for s in (1, -1):
            try:
                return arm.ik(pin.SE3(R, p), float(wrap_angle(psi_hat + s * d)))
            except Exception as exc:  # JointLimitError, UnreachablePoseError, ...
                best = exc
    raise ControlError(
        "no configuration within the joint limits reaches the first teleop target at any swivel "
        f"angle (the last tried: {best}); the start of the trajectory lies outside the robot's "
        "workspace: shift it (ScenarioConfig.teleop_offset, --teleop-offset) or use another mount"
    )
