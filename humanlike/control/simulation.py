"""Closed-loop simulation: the controller at 1 kHz on Pinocchio forward dynamics (ABA).

The plant is a *copy* of the arm's model, optionally with an unknown payload (model mismatch:
the controller's compensation does not know it). Each step::

    q_m, v_m = q + n_q, v + n_v                        (sensor noise, Gaussian)
    tau = controller.step(q_m, v_m, target(t), psi_hat(t))
    a = ABA(q, v, tau + J_hand(q)^T F_ext(t))          (F_ext world-aligned, at the flange)
    v <- v + a dt,  q <- q + v dt                      (semi-implicit Euler)

Joint limits are enforced as hard stops: a joint beyond a limit is put back on it and its
outward velocity zeroed; each such event counts as a joint-limit violation.

The boundary is validated: the configuration (:class:`SimulationConfig`, the wrench
parameters) at construction, and what the callables return at every step (a finite target
position, a rotation, a finite twist, a finite psi_hat and a std >= 0, a finite wrench): a bad
value raises :class:`~humanlike.exceptions.InvalidInputError` naming it and the time, instead of
running on as QP failures, a ``LinAlgError`` or an empty record.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._checks import check_rotation, check_scalar, check_vector
from humanlike.control._bounds import check_count, check_fields, check_number
from humanlike.exceptions import InvalidInputError

__all__ = [
    "SimulationConfig",
    "SimulationResult",
    "Wrench",
    "ConstantWrench",
    "StepWrench",
    "SinusoidWrench",
    "simulate",
    "add_payload",
]

log = logging.getLogger(__name__)

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class Wrench:
    """External wrench on the hand: ``w(t)`` -> ``(6,)`` (force [N], torque [N m]), world axes."""

    def __call__(self, t: float) -> NDArray[np.float64]:  # pragma: no cover - abstract
        """Wrench at time ``t`` [s]."""
        raise NotImplementedError


def _vec6(x, name: str) -> NDArray[np.float64]:
    a = check_vector(x, None, name, "[N] or [N, N m]")
    if a.shape == (3,):
        a = np.concatenate([a, np.zeros(3)])
    if a.shape != (6,):
        raise InvalidInputError(
            f"Expected {name} as a force (3,) [N] or wrench (6,) [N, N m], got shape {a.shape}"
        )
    return a


class ConstantWrench(Wrench):
    """Constant wrench ``w`` (force (3,) or wrench (6,)) for all t."""

    def __init__(self, wrench) -> None:
        self.w = _vec6(wrench, "wrench")

    def __call__(self, t: float) -> NDArray[np.float64]:
        """Wrench at ``t`` [s]."""
        return self.w


class StepWrench(Wrench):
    """Wrench ``w`` between ``start`` and ``stop`` [s], zero otherwise."""

    def __init__(self, wrench, start: float = 1.0, stop: float = math.inf) -> None:
        self.w = _vec6(wrench, "wrench")
        self.start = check_number(start, "StepWrench start", "[s]")
        self.stop = check_number(stop, "StepWrench stop", "[s]", low=self.start, allow_inf=True)
        self._zero = np.zeros(6)

    def __call__(self, t: float) -> NDArray[np.float64]:
        """Wrench at ``t`` [s]."""
        return self.w if self.start <= t < self.stop else self._zero


class SinusoidWrench(Wrench):
    """``offset + amplitude sin(2 pi f t + phase)`` (amplitude, offset: (3,) or (6,))."""

    def __init__(self, amplitude, frequency: float, phase: float = 0.0, offset=None) -> None:
        self.a = _vec6(amplitude, "amplitude")
        self.o = np.zeros(6) if offset is None else _vec6(offset, "offset")
        self.f = check_number(frequency, "SinusoidWrench frequency", "[Hz]", low=0.0)
        self.phase = check_scalar(phase, "SinusoidWrench phase", "[rad]")

    def __call__(self, t: float) -> NDArray[np.float64]:
        """Wrench at ``t`` [s]."""
        return self.o + self.a * math.sin(2.0 * math.pi * self.f * t + self.phase)


@dataclass
class SimulationConfig:
    """Options of :func:`simulate`."""

    dt: float = 1e-3  # integration and control period [s]
    duration: float = 4.0  # [s]
    noise_q: float = 0.0  # std of the position sensor noise [rad]
    noise_v: float = 0.0  # std of the velocity sensor noise [rad/s]
    payload_mass: float = 0.0  # unknown payload at the flange [kg] (plant only)
    payload_offset: tuple[float, float, float] = (0.0, 0.0, 0.05)  # its CoM in the flange frame [m]
    seed: int = 0  # noise seed
    record_every: int = 1  # keep every n-th sample

    def __post_init__(self) -> None:
        """Validate every field (also after ``dataclasses.replace``; :func:`simulate` checks
        again, a field may be assigned later).

        Raises:
            InvalidInputError: A field out of its range, naming it
                (``Expected SimulationConfig.duration in (0, inf) [s], got -1.0``).
        """
        check_fields(
            self,
            {
                "dt": lambda x, n: check_number(x, n, "[s]", low=0.0, strict=True),
                "duration": lambda x, n: check_number(x, n, "[s]", low=0.0, strict=True),
                "noise_q": lambda x, n: check_number(x, n, "[rad]", low=0.0),
                "noise_v": lambda x, n: check_number(x, n, "[rad/s]", low=0.0),
                "payload_mass": lambda x, n: check_number(x, n, "[kg]", low=0.0),
                "payload_offset": lambda x, n: check_vector(x, 3, n, "[m]"),
                "seed": lambda x, n: check_count(x, n, low=0),
                "record_every": check_count,
            },
        )


class SimulationResult(NamedTuple):
    """Everything recorded (``T`` samples).

    Attributes:
        t: Time [s], ``(T,)``.
        q: True configuration [rad], ``(T, 7)``.
        v: True velocity [rad/s], ``(T, 7)``.
        q_d: Reference configuration [rad], ``(T, 7)``.
        tau: Commanded torque [N m], ``(T, 7)``.
        tau_F: Adaptive term [N m], ``(T, 7)``.
        hand_pos: True hand position [m], ``(T, 3)``.
        target_pos: Target hand position [m], ``(T, 3)``.
        hand_pos_err: ``|p - p_d|`` [m], ``(T,)``.
        hand_rot_err: ``|log3(R_d^T R)|`` [rad], ``(T,)``.
        psi: Swivel angle of the true configuration [rad], ``(T,)`` (NaN where undefined).
        psi_hat: psi_hat of each step (the source's or the one passed) [rad], ``(T,)``.
        psi_std: Its standard deviation [rad], ``(T,)`` (NaN where the source gave none).
        swivel_weight: Confidence weight of the swivel task [0, 1], ``(T,)``.
        wrench: External wrench [N, N m], ``(T, 6)``.
        qp_failed, swivel_active, swivel_degenerate, unreachable, singular, source_failed,
        adaptive_reset: Flags, ``(T,)`` bool.
        saturated: Per-joint saturation flags, ``(T, 7)`` bool.
        limit_hits: Joint-limit events per sample, ``(T,)`` int.
        step_us: Wall time of each controller step [us], ``(T,)``.
        effort_limit: Torque limits [N m], ``(7,)``.
        psi_target: The swivel task's target [rad], ``(T,)``: psi_hat moved into the swivel
            interval reachable within the joint ranges (``StepInfo.psi_target``).
    """

    t: NDArray
    q: NDArray
    v: NDArray
    q_d: NDArray
    tau: NDArray
    tau_F: NDArray
    hand_pos: NDArray
    target_pos: NDArray
    hand_pos_err: NDArray
    hand_rot_err: NDArray
    psi: NDArray
    psi_hat: NDArray
    psi_std: NDArray
    swivel_weight: NDArray
    wrench: NDArray
    qp_failed: NDArray
    swivel_active: NDArray
    swivel_degenerate: NDArray
    unreachable: NDArray
    singular: NDArray
    source_failed: NDArray
    adaptive_reset: NDArray
    saturated: NDArray
    limit_hits: NDArray
    step_us: NDArray
    effort_limit: NDArray
    psi_target: NDArray | None = None


def add_payload(model: pin.Model, frame_id: int, mass: float, offset) -> pin.Model:
    """Copy of ``model`` with a point payload [kg] at ``offset`` [m] in frame ``frame_id``."""
    m = pin.Model(model)
    if mass <= 0.0:
        return m
    fr = m.frames[frame_id]
    inertia = pin.Inertia.FromSphere(float(mass), 0.02)
    placement = fr.placement * pin.SE3(np.eye(3), np.asarray(offset, dtype=float))
    m.inertias[fr.parentJoint] = m.inertias[fr.parentJoint] + placement.act(inertia)
    return m


TargetFn = Callable[[float], tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]]
"""``t -> (position (3,) [m], rotation (3, 3), twist (6,) [m/s, rad/s])``."""


def _target_at(target: TargetFn, t: float):
    """``target(t)`` validated: ``(p (3,), R (3, 3), twist (6,))``."""
    out = target(t)
    if not (isinstance(out, tuple) and len(out) == 3):
        raise InvalidInputError(
            f"Expected target(t) to return (position (3,), rotation (3, 3), twist (6,)), got "
            f"{type(out).__name__} at t={t:g} s"
        )
    p = check_vector(out[0], 3, f"target position at t={t:g} s", "[m]")
    R = check_rotation(out[1], f"target rotation at t={t:g} s")
    tw = check_vector(out[2], 6, f"target twist at t={t:g} s", "[m/s, rad/s]")
    return p, R, tw


def _psi_hat_at(psi_hat: Callable, t: float) -> tuple[float, float | None]:
    """``psi_hat(t)`` validated: ``(psi [rad], std [rad] or None)``."""
    out = psi_hat(t)
    if isinstance(out, tuple):
        if len(out) != 2:
            raise InvalidInputError(
                f"Expected psi_hat(t) to return psi or (psi, std), got a tuple of {len(out)} "
                f"at t={t:g} s"
            )
        psi = check_scalar(out[0], f"psi_hat at t={t:g} s", "[rad]")
        sd = check_number(out[1], f"psi_hat std at t={t:g} s", "[rad]", low=0.0)
        return psi, sd
    return check_scalar(out, f"psi_hat at t={t:g} s", "[rad]"), None


def simulate(
    controller,
    q0: NDArray[np.float64],
    target: TargetFn,
    config: SimulationConfig | None = None,
    psi_hat: Callable[[float], float] | None = None,
    wrench: Wrench | None = None,
    progress: bool = False,
) -> SimulationResult:
    """Run the closed loop from rest at ``q0``.

    Args:
        controller: A :class:`~humanlike.control.controller.HumanlikeController`; it is reset at
            ``q0``.
        q0: Initial configuration [rad], shape ``(7,)``.
        target: Desired hand trajectory ``t -> (p, R, twist)``.
        config: :class:`SimulationConfig`.
        psi_hat: Optional ``t -> psi_hat`` [rad] or ``t -> (psi_hat, std)`` [rad, rad];
            default the controller's swivel source.
        wrench: Optional external wrench on the hand (``t -> (6,)`` [N, N m]).
        progress: Show a tqdm progress bar.

    Returns:
        :class:`SimulationResult`.

    Raises:
        InvalidInputError: A bad configuration field, a callable that is not callable, or a
            callable returning a bad value (non-finite, not a rotation, a negative std, wrong
            shape), named with the time it came.
    """
    cfg = config or SimulationConfig()
    if not isinstance(cfg, SimulationConfig):
        raise InvalidInputError(
            f"Expected config to be a SimulationConfig, got {type(cfg).__name__}"
        )
    cfg.__post_init__()  # fields may have been assigned since construction
    for name, fn, optional in (
        ("target", target, False),
        ("psi_hat", psi_hat, True),
        ("wrench", wrench, True),
    ):
        if not callable(fn) and not (optional and fn is None):
            raise InvalidInputError(
                f"Expected {name} to be a callable of t [s]{' or None' if optional else ''}, "
                f"got {type(fn).__name__}"
            )
    arm = controller.arm
    q = arm.check_q(q0, "q0").copy()
    if abs(cfg.dt - controller.cfg.dt) > 1e-12:
        raise InvalidInputError(
            f"Expected the simulation dt ({cfg.dt}) to equal the controller dt "
            f"({controller.cfg.dt})"
        )
    controller.reset(q)
    hand_id = arm.frame_id(arm.hand_frame)
    model = add_payload(arm.model, hand_id, cfg.payload_mass, cfg.payload_offset)
    data = model.createData()
    kin_data = arm.model.createData()
    from humanlike.control.kinematics import ArmKinematics

    kin = ArmKinematics(arm, kin_data)
    rng = np.random.default_rng(cfg.seed)
    dt = cfg.dt
    n = int(round(cfg.duration / dt))
    keep = list(range(0, n, max(1, cfg.record_every)))
    T = len(keep)
    rec = {k: np.zeros((T, 7)) for k in ("q", "v", "q_d", "tau", "tau_F", "saturated")}
    rec_sat = np.zeros((T, 7), dtype=bool)
    t_arr = np.zeros(T)
    hand_pos = np.zeros((T, 3))
    target_pos = np.zeros((T, 3))
    pos_err = np.zeros(T)
    rot_err = np.zeros(T)
    psi_arr = np.zeros(T)
    psi_hat_arr = np.zeros(T)
    psi_target_arr = np.full(T, np.nan)
    psi_std_arr = np.full(T, np.nan)
    weight_arr = np.ones(T)
    wr_arr = np.zeros((T, 6))
    flags = {
        k: np.zeros(T, dtype=bool)
        for k in (
            "qp_failed",
            "swivel_active",
            "swivel_degenerate",
            "unreachable",
            "singular",
            "source_failed",
            "adaptive_reset",
        )
    }
    limit_hits = np.zeros(T, dtype=int)
    step_us = np.zeros(T)
    v = np.zeros(7)
    lower, upper = arm.lower, arm.upper
    zero6 = np.zeros(6)
    it = range(n)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="simulate", unit="step", mininterval=1.0)
    j = 0
    for i in it:
        t = i * dt
        p_d, R_d, tw = _target_at(target, t)
        ph, sd = (None, None) if psi_hat is None else _psi_hat_at(psi_hat, t)
        q_m = q + rng.normal(0.0, cfg.noise_q, 7) if cfg.noise_q > 0 else q
        v_m = v + rng.normal(0.0, cfg.noise_v, 7) if cfg.noise_v > 0 else v
        t0 = time.perf_counter()
        out = controller.step_trusted(q_m, v_m, p_d, R_d, tw, ph, sd)
        dt_us = (time.perf_counter() - t0) * 1e6
        tau = out.tau
        # plant
        w = zero6 if wrench is None else check_vector(wrench(t), 6, f"wrench at t={t:g} s")
        st = kin.compute(q)  # true kinematics (for the external wrench and the records)
        tau_ext = st.hand_jacobian.T @ w if wrench is not None else 0.0
        a = pin.aba(model, data, q, v, tau + tau_ext)
        record = j < T and keep[j] == i
        if record:
            t_arr[j] = t
            rec["q"][j] = q
            rec["v"][j] = v
            rec["q_d"][j] = out.q_d
            rec["tau"][j] = tau
            rec["tau_F"][j] = out.tau_F
            rec_sat[j] = out.info.saturated
            hand_pos[j] = st.hand_position
            target_pos[j] = p_d
            pos_err[j] = np.linalg.norm(st.hand_position - p_d)
            rot_err[j] = np.linalg.norm(pin.log3(R_d.T @ st.hand_rotation))
            psi_arr[j] = st.psi if st.swivel_conditioning > 0.0 else np.nan
            psi_hat_arr[j] = out.info.psi_hat
            psi_target_arr[j] = out.info.psi_target
            psi_std_arr[j] = out.info.psi_std
            weight_arr[j] = out.info.swivel_weight
            wr_arr[j] = w
            flags["qp_failed"][j] = out.info.qp_failed
            flags["swivel_active"][j] = out.info.swivel_active
            flags["swivel_degenerate"][j] = out.info.swivel_degenerate
            flags["unreachable"][j] = out.info.unreachable
            flags["singular"][j] = out.info.singular
            flags["source_failed"][j] = out.info.swivel_source_failed
            flags["adaptive_reset"][j] = out.info.adaptive_reset
            step_us[j] = dt_us
        v = v + a * dt
        q = q + v * dt
        hi = q > upper
        lo = q < lower
        if hi.any() or lo.any():
            q = np.minimum(np.maximum(q, lower), upper)
            v = np.where(hi, np.minimum(v, 0.0), np.where(lo, np.maximum(v, 0.0), v))
            if record:
                limit_hits[j] = int(hi.sum() + lo.sum())
            log.debug("joint limit hit at t=%.3f", t)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            log.error("plant state became non-finite at t=%.3f; stopping", t)
            T = j + 1 if record else j
            break
        if record:
            j += 1
    s = slice(0, j)
    return SimulationResult(
        t=t_arr[s],
        q=rec["q"][s],
        v=rec["v"][s],
        q_d=rec["q_d"][s],
        tau=rec["tau"][s],
        tau_F=rec["tau_F"][s],
        hand_pos=hand_pos[s],
        target_pos=target_pos[s],
        hand_pos_err=pos_err[s],
        hand_rot_err=rot_err[s],
        psi=psi_arr[s],
        psi_hat=psi_hat_arr[s],
        psi_std=psi_std_arr[s],
        swivel_weight=weight_arr[s],
        wrench=wr_arr[s],
        qp_failed=flags["qp_failed"][s],
        swivel_active=flags["swivel_active"][s],
        swivel_degenerate=flags["swivel_degenerate"][s],
        unreachable=flags["unreachable"][s],
        singular=flags["singular"][s],
        source_failed=flags["source_failed"][s],
        adaptive_reset=flags["adaptive_reset"][s],
        saturated=rec_sat[s],
        limit_hits=limit_hits[s],
        step_us=step_us[s],
        effort_limit=controller.limit.copy(),
        psi_target=psi_target_arr[s],
    )
