"""The three simulation scenarios: ``impedance``, ``nullspace`` and ``teleop``.

``impedance`` and ``nullspace`` run on any 7-DoF :class:`~humanlike.kinematics.Arm` (the LWR4,
the Panda, an arm of ``load_robot(urdf=...)``): they start at the arm's ``home`` configuration,
hold the hand at its pose there and sweep psi about its swivel angle there
(:func:`scenario_start`). ``teleop`` runs upright on any of them too (the workspace mapping
from the arm's shoulder point and segment lengths, the start from ``arm.ik``: closed-form on an
S-R-S arm, numeric otherwise); its rotated mounts rebuild the stock LWR4 and refuse another arm,
and a first target that no configuration within the joint limits reaches is a ``ControlError``
(the human arms with the default workspace shift: pass ``teleop_offset``).

* ``impedance``: the hand tracks a slow circle (radius 3 cm, 0.25 Hz) while an *unknown* push
  of ``force`` N (default 15 N, along the base y axis) acts on the hand from t = 1 s, with an
  unmodelled 0.5 kg payload and sensor noise. Run twice, adaptive term on and off (same seed),
  to measure what ``tau_F`` buys.
* ``nullspace``: the hand holds its pose while psi_hat sweeps ``psi0 + 0.45 sin(2 pi 0.25 t)``
  [rad]: the elbow must follow in the null space of the hand task without moving the hand.
* ``teleop``: the hand follows a human wrist trajectory from the demonstrations (scaled by the
  ratio of the arm lengths into the robot's workspace, shifted by ``teleop_offset``), with
  psi_hat from a swivel model (``swivel_model``: by default ``"human"``, the model trained on
  real people that ships with humanlike; a path of a saved model; or ``"recorded"`` for the
  swivel angle measured in the recording, an oracle). Run twice, with and without the swivel
  task, to check that the human-like elbow costs the hand nothing.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike.control.controller import ControllerConfig, HumanlikeController
from humanlike.control.metrics import compute_metrics
from humanlike.control.simulation import SimulationConfig, StepWrench, simulate
from humanlike.control.teleop import (
    TELEOP_MOUNTS,
    HumanSwivelSource,
    check_mountable,
    mounted_lwr4,
    start_configuration,
    teleop_trajectory,
)
from humanlike.exceptions import InvalidInputError, RobotModelError
from humanlike.kinematics.arm import Arm
from humanlike.kinematics.lwr4 import LWR4_HOME_POSE, LWR4_HOME_PSI
from humanlike.swivel.angles import angle_rmse

__all__ = [
    "SCENARIOS",
    "ScenarioConfig",
    "ScenarioResult",
    "check_arm",
    "run_scenario",
    "nominal_pose",
    "scenario_start",
]

SCENARIOS = ("impedance", "nullspace", "teleop")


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
    swivel_model: str | None = "human"  # teleop: psi_hat source: "human" (the shipped model
    # trained on real people), a saved model's path, or "recorded" / None (the recording's psi)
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


def nominal_pose(arm=None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hand pose of the impedance and null-space scenarios: ``(p (3,) [m], R (3, 3))``.

    Args:
        arm: The arm (its hand pose at ``arm.home``); None: the LWR4's
            (:data:`~humanlike.kinematics.lwr4.LWR4_HOME_POSE`).
    """
    if arm is None:
        return LWR4_HOME_POSE[0].copy(), LWR4_HOME_POSE[1].copy()
    _, p, R, _ = scenario_start(arm)
    return p, R


PSI0 = LWR4_HOME_PSI
"""Central swivel angle of the impedance and null-space scenarios on the LWR4 [rad] (elbow out
and up, well inside the LWR4's joint ranges for the nominal pose); other arms use
``arm.swivel(arm.home)``."""


def scenario_start(arm) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray, float]:
    """Start of the impedance and null-space scenarios on ``arm``: ``(q0, p0, R0, psi0)``.

    ``q0 = arm.home`` [rad] (7,), the hand pose there (``p0`` [m] (3,), ``R0`` (3, 3)) and
    ``psi0 = arm.swivel(q0)`` [rad]. No inverse kinematics is needed, so this works on any arm.

    Raises:
        RobotModelError: ``arm`` is not a 7-DoF :class:`~humanlike.kinematics.Arm`.
        DegenerateGeometryError: psi is undefined at ``arm.home``.
    """
    if not isinstance(arm, Arm):
        raise RobotModelError(
            f"Expected a 7-DoF arm (humanlike.kinematics.Arm) for the controller scenarios, got "
            f"{type(arm).__name__} {getattr(arm, 'name', '')!r}"
        )
    q0 = np.array(arm.home, dtype=float)
    oMh = arm.fk(q0)
    return q0, np.array(oMh.translation), np.array(oMh.rotation), arm.swivel(q0)


def _controller(arm, cfg: ScenarioConfig, q0, use_swivel=True, adaptive=None, source=None):
    enabled = cfg.adaptive if adaptive is None else adaptive
    c = replace(
        cfg.controller,
        use_swivel_task=use_swivel,
        adaptive=replace(cfg.controller.adaptive, enabled=enabled),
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
    q0, p0, R0, psi0 = scenario_start(arm)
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
        res = simulate(ctrl, q0, target, _sim_cfg(cfg, T, cfg.payload_mass), lambda t: psi0, wrench)
        runs["adaptive_on" if on else "adaptive_off"] = res
        mets[on] = compute_metrics(res)
    main = dict(mets[cfg.adaptive])
    main.update(_prefixed("adaptive_on", mets[True]))
    main.update(_prefixed("adaptive_off", mets[False]))
    off = mets[False]["hand_pos_rmse_m"]
    main["adaptive_rmse_reduction"] = 1.0 - mets[True]["hand_pos_rmse_m"] / off if off > 0 else 0.0
    main.update(
        force_n=cfg.force, payload_kg=cfg.payload_mass, adaptive=cfg.adaptive, robot=arm.name
    )
    return ScenarioResult(
        main, {"main": runs["adaptive_on" if cfg.adaptive else "adaptive_off"], **runs}
    )


def _nullspace(arm, cfg: ScenarioConfig) -> ScenarioResult:
    T = cfg.duration or (12.0 if cfg.full else 4.0)
    q0, p0, R0, psi0 = scenario_start(arm)
    amp, f = 0.45, 0.25
    tw = np.zeros(6)
    ctrl = _controller(arm, cfg, q0)
    res = simulate(
        ctrl,
        q0,
        lambda t: (p0, R0, tw),
        _sim_cfg(cfg, T),
        lambda t: psi0 + amp * math.sin(2 * math.pi * f * t),
    )
    m = compute_metrics(res)
    m.update(
        psi_sweep_amplitude_rad=amp,
        psi_sweep_frequency_hz=f,
        psi_sweep_centre_rad=psi0,
        adaptive=cfg.adaptive,
        robot=arm.name,
    )
    return ScenarioResult(m, {"main": res})


def _teleop(arm, cfg: ScenarioConfig) -> ScenarioResult:
    T = cfg.duration or (30.0 if cfg.full else 6.0)
    model, model_name = None, cfg.swivel_model
    if model_name and model_name != "recorded":
        from humanlike.learning.swivel_model import load_swivel  # torch: only when asked

        model = load_swivel(model_name)  # first: a missing file fails before the work
    target, psi_rec, mp = teleop_trajectory(arm, cfg, T)
    source: Callable | None = None
    psi_fn: Callable[[float], float] | None = psi_rec
    src = "recorded psi (oracle)"
    if model is not None and model_name:
        if model.n_features_ == 6 and mp["position_only"]:
            raise InvalidInputError(
                f"Expected a recording with hand orientations for the 6-D swivel model "
                f"{cfg.swivel_model!r}, got the position-only recording {cfg.teleop_data}: its "
                "hand keeps one orientation, so the model's psi_hat would be meaningless. Pass "
                "swivel_model='recorded' (--swivel-model recorded) to follow the recording's own "
                "psi, or a position-only (3-D) model"
            )
        source = HumanSwivelSource(
            model,
            arm.shoulder,
            mp["wrist_in_hand"],
            mp["scale"],
            mp["offset"],
            mp["rotation_offset"],
        )
        psi_fn = None
        src = f"swivel model {Path(model_name).name}"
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
    q0 = start_configuration(arm, p0, R0, psi0)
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


def check_arm(arm, scenario: str) -> None:
    """Refuse what is not a 7-DoF :class:`~humanlike.kinematics.Arm` for ``scenario``.

    Raises:
        RobotModelError: Another robot (the OP3 upper body, ...); the message names it.
    """
    if not isinstance(arm, Arm):
        raise RobotModelError(
            f"Expected a 7-DoF arm (humanlike.kinematics.Arm, e.g. load_robot('kuka_lwr4') or "
            f"load_robot('panda')) for scenario {scenario!r}, got {type(arm).__name__} "
            f"{getattr(arm, 'name', '')!r}"
        )


def run_scenario(arm, cfg: ScenarioConfig) -> ScenarioResult:
    """Run one scenario on ``arm``: any 7-DoF :class:`~humanlike.kinematics.Arm` (for
    ``teleop`` the mounts other than ``upright`` need the stock LWR4: they rebuild it with a
    rotated base; on an arm without closed-form IK the start is the numeric ``arm.ik``).

    Raises:
        InvalidInputError: Unknown scenario name, a ``duration`` shorter than one control step
            (``controller.dt``).
        RobotModelError: ``arm`` is not a 7-DoF arm, or a rotated teleop mount on another arm
            than the stock LWR4 (a copy of its URDF included).
        ControlError: teleop: no configuration within the joint limits reaches the first
            target at any swivel angle (shift it with ``teleop_offset``).
        ModelFileError: teleop: a ``swivel_model`` that is not a readable model file or a
            shipped model's name.
    """
    if cfg.name not in SCENARIOS:
        raise InvalidInputError(f"Expected scenario in {SCENARIOS}, got {cfg.name!r}")
    check_arm(arm, cfg.name)
    dt = cfg.controller.dt
    if cfg.duration is not None and not cfg.duration >= dt:
        raise InvalidInputError(
            f"Expected ScenarioConfig.duration of at least one control step ({dt} s), got "
            f"{cfg.duration}"
        )
    if cfg.name == "teleop" and cfg.teleop_mount != "upright":
        check_mountable(arm, f"teleop_mount {cfg.teleop_mount!r}")
    fn = {"impedance": _impedance, "nullspace": _nullspace, "teleop": _teleop}[cfg.name]
    return fn(arm, cfg)
