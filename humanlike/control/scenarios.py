"""The three simulation scenarios on the LWR4: ``impedance``, ``nullspace`` and ``teleop``.

* ``impedance``: the hand tracks a slow circle (radius 3 cm, 0.25 Hz) while an *unknown* push
  of ``force`` N (default 15 N, along the base y axis) acts on the hand from t = 1 s, with an
  unmodelled 0.5 kg payload and sensor noise. Run twice, adaptive term on and off (same seed),
  to measure what ``tau_F`` buys.
* ``nullspace``: the hand holds its pose while psi_hat sweeps ``psi0 + 0.45 sin(2 pi 0.25 t)``
  [rad]: the elbow must follow in the null space of the hand task without moving the hand.
* ``teleop``: the hand follows a human wrist trajectory from the demonstrations (scaled by the
  ratio of the arm lengths into the robot's workspace, shifted by ``teleop_offset``), with
  psi_hat from a trained swivel model (``swivel_model``) or, without one, the swivel angle
  measured in the recording. Run twice, with and without the swivel task, to check that the
  human-like elbow costs the hand nothing.
"""

from __future__ import annotations

import importlib.util
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike.control.controller import ControllerConfig, HumanlikeController
from humanlike.control.metrics import compute_metrics
from humanlike.control.simulation import SimulationConfig, StepWrench, simulate
from humanlike.exceptions import ControlError, InvalidInputError
from humanlike.swivel.angles import angle_rmse

__all__ = [
    "SCENARIOS",
    "ScenarioConfig",
    "ScenarioResult",
    "run_scenario",
    "HumanSwivelSource",
    "nominal_pose",
    "TELEOP_MOUNTS",
    "TELEOP_MOUNT_OFFSETS",
    "TELEOP_MOUNT_HAND_RPY",
]

log = logging.getLogger(__name__)

SCENARIOS = ("impedance", "nullspace", "teleop")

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

HUMAN_ARM_LENGTH = 0.276 + 0.287
"""Reference human upper arm + forearm [m] (the swivel models' scale)."""


@dataclass
class ScenarioConfig:
    """Options of :func:`run_scenario` (``duration=None``: the scenario's fast or full length)."""

    name: str = "nullspace"  # one of SCENARIOS
    full: bool = False  # full-length run instead of the fast default
    duration: float | None = None  # [s] overrides the fast/full length
    adaptive: bool = True  # adaptive fuzzy term on
    force: float = 15.0  # impedance scenario: push magnitude [N]
    payload_mass: float = 0.5  # impedance scenario: unknown payload [kg]
    noise_q: float = 1e-4  # position sensor noise [rad]
    noise_v: float = 1e-3  # velocity sensor noise [rad/s]
    swivel_model: str | None = None  # teleop: path of a saved swivel model
    teleop_demo: str = "pour"  # teleop: task name of the demonstration
    teleop_data: str | None = None  # teleop: a recording file instead (any format that
    # humanlike.datasets.load_demonstrations reads; position-only recordings keep the start
    # hand orientation)
    teleop_side: str = "right"  # teleop: which arm of the recording (a left arm is mirrored)
    teleop_offset: tuple[float, float, float] | None = None  # teleop: workspace shift [m]
    # (None: the mount's TELEOP_MOUNT_OFFSETS entry)
    teleop_ramp: float = 1.0  # teleop: ease-in time [s] (the recording starts in motion)
    teleop_speed: float = 0.7  # teleop: playback rate of the recording [-] (at 1.0 the
    # x1.4 scaled human motion exceeds the LWR4 velocity limits in its fastest segments)
    teleop_mount: str = "upright"  # teleop: base mounting, one of TELEOP_MOUNTS
    seed: int = 0
    controller: ControllerConfig = field(default_factory=ControllerConfig)


class ScenarioResult(NamedTuple):
    """Metrics (``metrics.json``) and the recorded runs (name -> :class:`SimulationResult`)."""

    metrics: dict
    runs: dict


def nominal_pose() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hand pose of the impedance and null-space scenarios: ``(p (3,) [m], R (3, 3))``."""
    return np.array([0.6, 0.0, 0.5]), pin.utils.rpyToMatrix(0.0, math.pi / 2, 0.0)


PSI0 = 1.75
"""Central swivel angle of the impedance and null-space scenarios [rad] (elbow out and up,
well inside the LWR4's joint ranges for the nominal pose)."""


def _controller(arm, cfg: ScenarioConfig, q0, use_swivel=True, adaptive=None, source=None):
    c = ControllerConfig(
        **{k: getattr(cfg.controller, k) for k in cfg.controller.__dataclass_fields__}
    )
    c.use_swivel_task = use_swivel
    from dataclasses import replace

    c.adaptive = replace(
        cfg.controller.adaptive, enabled=cfg.adaptive if adaptive is None else adaptive
    )
    return HumanlikeController(arm, c, swivel_source=source, q0=q0)


def _sim_cfg(cfg: ScenarioConfig, duration: float, payload: float = 0.0) -> SimulationConfig:
    return SimulationConfig(
        dt=cfg.controller.dt,
        duration=duration,
        noise_q=cfg.noise_q,
        noise_v=cfg.noise_v,
        payload_mass=payload,
        seed=cfg.seed,
    )


def _prefixed(prefix: str, m: dict) -> dict:
    keys = (
        "hand_pos_rmse_m",
        "hand_rot_rmse_rad",
        "swivel_rmse_rad",
        "swivel_vs_recorded_rmse_rad",
        "max_abs_torque_ratio",
    )
    return {f"{prefix}_{k}": m[k] for k in keys if k in m}


def _impedance(arm, cfg: ScenarioConfig) -> ScenarioResult:
    T = cfg.duration or (12.0 if cfg.full else 4.0)
    p0, R0 = nominal_pose()
    q0 = arm.ik(pin.SE3(R0, p0), PSI0)
    r, f = 0.03, 0.25
    w = 2 * math.pi * f

    def target(t):
        p = p0 + r * np.array([0.0, math.cos(w * t) - 1.0, math.sin(w * t)])
        tw = np.array([0.0, -r * w * math.sin(w * t), r * w * math.cos(w * t), 0, 0, 0])
        return p, R0, tw

    wrench = StepWrench([0.0, cfg.force, 0.0], start=1.0) if cfg.force != 0.0 else None
    runs, mets = {}, {}
    for on in (True, False):
        ctrl = _controller(arm, cfg, q0, adaptive=on)
        res = simulate(ctrl, q0, target, _sim_cfg(cfg, T, cfg.payload_mass), lambda t: PSI0, wrench)
        runs["adaptive_on" if on else "adaptive_off"] = res
        mets[on] = compute_metrics(res)
    main = dict(mets[cfg.adaptive])
    main.update(_prefixed("adaptive_on", mets[True]))
    main.update(_prefixed("adaptive_off", mets[False]))
    off = mets[False]["hand_pos_rmse_m"]
    main["adaptive_rmse_reduction"] = 1.0 - mets[True]["hand_pos_rmse_m"] / off if off > 0 else 0.0
    main.update(force_n=cfg.force, payload_kg=cfg.payload_mass, adaptive=cfg.adaptive)
    return ScenarioResult(
        main, {"main": runs["adaptive_on" if cfg.adaptive else "adaptive_off"], **runs}
    )


def _nullspace(arm, cfg: ScenarioConfig) -> ScenarioResult:
    T = cfg.duration or (12.0 if cfg.full else 4.0)
    p0, R0 = nominal_pose()
    q0 = arm.ik(pin.SE3(R0, p0), PSI0)
    amp, f = 0.45, 0.25
    tw = np.zeros(6)
    ctrl = _controller(arm, cfg, q0)
    res = simulate(
        ctrl,
        q0,
        lambda t: (p0, R0, tw),
        _sim_cfg(cfg, T),
        lambda t: PSI0 + amp * math.sin(2 * math.pi * f * t),
    )
    m = compute_metrics(res)
    m.update(psi_sweep_amplitude_rad=amp, psi_sweep_frequency_hz=f, adaptive=cfg.adaptive)
    return ScenarioResult(m, {"main": res})


class HumanSwivelSource:
    """psi_hat for a robot hand pose from a human swivel model (the teleop mapping inverted).

    The robot's wrist target ``W = S + scale * w_h + offset`` came from a human wrist position
    ``w_h`` (shoulder frame, human scale) and its hand orientation ``R = R_h R_off``; this maps the
    desired *robot* hand pose back to ``(w_h, R_h)`` and asks the model.

    Args:
        model: Anything with ``predict_pose(position (3,), rotation (3, 3)) -> psi`` [rad].
        shoulder: Robot shoulder centre S [m], shape ``(3,)``.
        wrist_in_hand: Wrist centre in the hand frame [m], shape ``(3,)``.
        scale: Robot arm length / human arm length [-].
        offset: Workspace shift [m], shape ``(3,)``.
        rotation_offset: ``R_off`` (hand frame of the human -> robot flange), shape ``(3, 3)``.
    """

    def __init__(self, model, shoulder, wrist_in_hand, scale, offset, rotation_offset) -> None:
        if not hasattr(model, "predict_pose"):
            raise InvalidInputError("Expected a swivel model with predict_pose(position, rotation)")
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
            )

    def __call__(self, position: NDArray[np.float64], rotation: NDArray[np.float64]) -> float:
        """psi_hat [rad] for the desired flange position [m] and rotation (base frame)."""
        if self._fast is not None:
            return self._fast(position, rotation)
        w_h = position * self.inv_scale
        w_h += np.dot(rotation, self._w_hand_s)
        w_h -= self._c
        R_h = rotation if self._identity else np.dot(rotation, self.rotation_offset_T)
        return float(self.model.predict_pose(w_h, R_h))


def _smooth(x: NDArray[np.float64], k: int) -> NDArray[np.float64]:
    if k <= 1:
        return x
    ker = np.ones(k) / k
    pad = np.concatenate([np.repeat(x[:1], k, 0), x, np.repeat(x[-1:], k, 0)])
    out = np.stack([np.convolve(pad[:, j], ker, mode="same") for j in range(x.shape[1])], 1)
    return out[k:-k]


def learning_available() -> bool:
    """Whether the swivel-learning subpackage (and its demonstrations) is importable."""
    return (
        importlib.util.find_spec("humanlike.datasets") is not None
        and importlib.util.find_spec("humanlike.learning") is not None
    )


def _arm_length(demo) -> float:
    """Median upper arm + forearm length of a demonstration [m]."""
    upper = np.linalg.norm(demo.elbow - demo.shoulder, axis=1)
    fore = np.linalg.norm(demo.wrist - demo.elbow, axis=1)
    return float(np.median(upper + fore))


def _reference_wrist_mean(seed: int) -> NDArray[np.float64]:
    """Mean wrist position of the embedded 'pour' demonstration in its shoulder frame [m]."""
    ref = _teleop_demonstration(ScenarioConfig(name="teleop", seed=seed))
    return ref.hand_pose_in_shoulder_frame()[0].mean(axis=0)


def _teleop_demonstration(cfg: ScenarioConfig):
    """The demonstration the teleop scenario plays: a recording file or an embedded task."""
    from humanlike.datasets import default_demonstrations, load_demonstrations

    if cfg.teleop_data is not None:
        demos = load_demonstrations(cfg.teleop_data, side=cfg.teleop_side)
        if len(demos) != 1:
            raise InvalidInputError(
                f"Expected one recording in teleop_data, got {len(demos)} from {cfg.teleop_data}"
            )
        return demos[0]
    demos = default_demonstrations(seed=cfg.seed)
    names = [getattr(d, "task", getattr(d, "name", "")) for d in demos]
    demo = next((d for d, n in zip(demos, names, strict=True) if n == cfg.teleop_demo), None)
    if demo is None:
        raise ControlError(f"no demonstration {cfg.teleop_demo!r}; available: {names}")
    return demo


def teleop_trajectory(arm, cfg: ScenarioConfig, duration: float):
    """Robot hand trajectory and recorded psi of the teleop scenario.

    Returns:
        ``(target(t) -> (p, R, twist), psi_rec(t) -> psi [rad], mapping dict)``.
    """
    from scipy.interpolate import CubicSpline

    demo = _teleop_demonstration(cfg)
    pos, rot = demo.hand_pose_in_shoulder_frame()
    if demo.side == "left":  # the LWR4 plays a right arm: mirror y (and the orientations)
        M = np.diag([1.0, -1.0, 1.0])
        pos = pos @ M
        rot = None if rot is None else np.einsum("ij,njk,kl->nil", M, rot, M)
    if rot is None:  # position-only recording: the hand keeps its start orientation
        rot = np.repeat(np.eye(3)[None], len(pos), axis=0)
    psi = np.asarray(demo.target_psi(), float)
    t = np.asarray(demo.t, float) - float(demo.t[0])
    n = int(np.searchsorted(t, duration * max(cfg.teleop_speed, 1e-6) + 0.5)) + 1
    pos, rot, psi, t = pos[:n], rot[:n], psi[:n], t[:n]
    S = arm.geometry.shoulder
    scale = (arm.upper_arm_length + arm.forearm_length) / HUMAN_ARM_LENGTH
    mount_offset = TELEOP_MOUNT_OFFSETS.get(cfg.teleop_mount, TELEOP_MOUNT_OFFSETS["upright"])
    off = cfg.teleop_offset
    if cfg.teleop_data is not None:
        # a recorded subject: positions at the reference arm length (as the swivel models see
        # them), and by default centred where the embedded demonstration's wrist is on average
        pos = pos * (HUMAN_ARM_LENGTH / _arm_length(demo))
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
    kin_q = 0.5 * (arm.lower + arm.upper)
    oMh = arm.fk(kin_q)
    _, _, Wc = arm.centres(kin_q)
    wrist_in_hand = oMh.rotation.T @ (Wc - oMh.translation)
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
    )
    return target, psi_rec, mapping


def mounted_lwr4(arm, R_m: NDArray[np.float64]):
    """The LWR4 of ``arm`` with its base rotated by ``R_m`` (3, 3) in the world.

    Returns ``(arm_m, p_m)``: a new :class:`~humanlike.kinematics.SRSArm` on a fresh copy of the
    URDF whose gravity and swivel reference (gravity down) are expressed in the rotated base,
    and the base position [m] in the world that keeps the shoulder centre where the upright
    arm has it.
    """
    from humanlike.kinematics.robot import load_urdf
    from humanlike.kinematics.srs import SRSArm

    R_m = np.asarray(R_m, dtype=float)
    down = np.array([0.0, 0.0, -1.0])
    model = load_urdf(arm.urdf_path)
    g = np.linalg.norm(model.gravity.linear)
    model.gravity = pin.Motion(R_m.T @ (g * down), np.zeros(3))
    arm_m = SRSArm(
        arm.name,
        model,
        shoulder_joint="lwr_a2",
        elbow_joint="lwr_a4",
        wrist_joint="lwr_a6",
        hand_frame=arm.hand_frame,
        urdf_path=arm.urdf_path,
        description=f"{arm.name} mounted with base rotation {np.round(R_m, 3).tolist()}",
        swivel_reference=R_m.T @ down,
    )
    p_m = arm.geometry.shoulder - R_m @ arm_m.geometry.shoulder
    return arm_m, p_m


def _start_configuration(arm, p, R, psi_hat: float):
    """IK at the first target, psi as close to psi_hat as the joint limits allow."""
    best = None
    for d in np.linspace(0.0, math.pi, 25):
        for s in (1, -1):
            try:
                return arm.ik(pin.SE3(R, p), psi_hat + s * d)
            except Exception as exc:  # JointLimitError, UnreachablePoseError, ...
                best = exc
    raise ControlError(
        "no configuration within the joint limits reaches the first teleop target at any swivel "
        f"angle (the last tried: {best}); the start of the trajectory lies outside the robot's "
        "workspace: shift it (ScenarioConfig.teleop_offset, --teleop-offset) or use another mount"
    )


def _teleop(arm, cfg: ScenarioConfig) -> ScenarioResult:
    if not learning_available():
        raise ControlError("the teleop scenario needs humanlike.datasets and humanlike.learning")
    T = cfg.duration or (30.0 if cfg.full else 6.0)
    target, psi_rec, mp = teleop_trajectory(arm, cfg, T)
    source: Callable | None = None
    psi_fn: Callable[[float], float] | None = psi_rec
    src = "recorded psi (oracle)"
    if cfg.swivel_model:
        import humanlike

        model = humanlike.load_swivel(cfg.swivel_model)
        source = HumanSwivelSource(
            model,
            arm.geometry.shoulder,
            mp["wrist_in_hand"],
            mp["scale"],
            mp["offset"],
            mp["rotation_offset"],
        )
        psi_fn = None
        src = f"swivel model {Path(cfg.swivel_model).name}"
    if cfg.teleop_mount not in TELEOP_MOUNTS:
        raise InvalidInputError(
            f"Unknown teleop mount {cfg.teleop_mount!r}; expected one of {sorted(TELEOP_MOUNTS)}"
        )
    if cfg.teleop_mount != "upright":
        # world trajectory and world swivel source, seen from the rotated base
        R_m = pin.utils.rpyToMatrix(*TELEOP_MOUNTS[cfg.teleop_mount])
        arm, p_m = mounted_lwr4(arm, R_m)
        R_mT = R_m.T
        target_w, source_w = target, source

        def target(tt: float):
            p, R, tw = target_w(tt)
            return R_mT @ (p - p_m), R_mT @ R, np.concatenate([R_mT @ tw[:3], R_mT @ tw[3:]])

        if source_w is not None:

            def source(p, R):
                return source_w(R_m @ p + p_m, R_m @ R)

    p0, R0, _ = target(0.0)
    psi0 = source(p0, R0) if source is not None else psi_rec(0.0)
    q0 = _start_configuration(arm, p0, R0, psi0)
    runs, mets = {}, {}
    for use in (True, False):
        ctrl = _controller(arm, cfg, q0, use_swivel=use, source=source)
        res = simulate(ctrl, q0, target, _sim_cfg(cfg, T), psi_fn)
        key = "with_swivel" if use else "without_swivel"
        runs[key] = res
        mets[key] = compute_metrics(res)
        # how close the robot's elbow is to the human's, whatever psi_hat came from
        rec = np.array([psi_rec(float(tt)) for tt in res.t])
        ok = np.isfinite(res.psi)
        mets[key]["swivel_vs_recorded_rmse_rad"] = (
            float(angle_rmse(res.psi[ok], rec[ok])) if ok.any() else float("nan")
        )
    main = dict(mets["with_swivel"])
    main.update(_prefixed("without_swivel", mets["without_swivel"]))
    base = mets["without_swivel"]["hand_pos_rmse_m"]
    main["hand_error_ratio_with_vs_without"] = main["hand_pos_rmse_m"] / base if base > 0 else 1.0
    main.update(
        psi_hat_source=src,
        demonstration=cfg.teleop_demo if cfg.teleop_data is None else str(cfg.teleop_data),
        workspace_scale=mp["scale"],
        recording_played_s=mp["recording_played_s"],
        workspace_offset_m=mp["offset"].tolist(),
        mount=cfg.teleop_mount,
        adaptive=cfg.adaptive,
    )
    return ScenarioResult(main, {"main": runs["with_swivel"], **runs})


def run_scenario(arm, cfg: ScenarioConfig) -> ScenarioResult:
    """Run one scenario on ``arm`` (the LWR4).

    Raises:
        InvalidInputError: Unknown scenario name.
        ControlError: The teleop scenario without the learning subpackage.
    """
    if cfg.name not in SCENARIOS:
        raise InvalidInputError(f"Expected scenario in {SCENARIOS}, got {cfg.name!r}")
    fn = {"impedance": _impedance, "nullspace": _nullspace, "teleop": _teleop}[cfg.name]
    return fn(arm, cfg)
