"""The two-layer human-like controller (Figs. 5-6 of the paper).

Outer layer (kinematic, human-like), every cycle on the reference configuration ``q_d``:

1. kinematics of ``q_d`` (:class:`~humanlike.control.kinematics.ArmKinematics`);
2. ``psi_hat`` from the swivel source (any callable ``(position (3,), rotation (3, 3)) -> psi``
   or ``-> (psi, std)``, fed with the *desired* hand pose in the base frame) or given
   explicitly; with a standard deviation the swivel task is weighted by its confidence
   (:func:`swivel_confidence_weight`); on an arm with a closed-form IK, psi_hat is then moved
   into the swivel interval that the arm reaches with every joint
   ``ControllerConfig.swivel_range_margin`` inside its range (the swivel task's target
   ``psi_target``; :mod:`humanlike.control.swivel_range`);
3. the strict task hierarchy (:class:`~humanlike.control.hierarchy.TaskHierarchy`): level 0 the
   hand pose; then the joint-range level, on by default (``LimitConfig.secondary_margin``,
   0.5 rad; 0 turns it off), which keeps the levels below the hand that far inside the joint
   limits; level 1 the swivel angle; level 2 a weak posture regulariser; joint position and
   velocity limits as a hard box at every level;
4. ``q_d <- q_d + v_d dt``, ``a_d`` by a filtered finite difference of ``v_d``.

Inner layer (dynamic): joint impedance with gravity/Coriolis compensation
(:mod:`humanlike.control.impedance`) plus the adaptive fuzzy term ``tau_F``
(:mod:`humanlike.control.adaptive`), saturated at the torque limits.

A step never returns non-finite torques: problems inside the loop (QP failure, degenerate swivel
angle, unreachable target, a swivel source that fails) are flagged in :class:`StepInfo` and
logged; malformed inputs at the public API raise
:class:`~humanlike.exceptions.InvalidInputError`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_scalar, check_vector
from humanlike._jit import kernel
from humanlike.control._bounds import check_bool, check_count, check_fields, check_number
from humanlike.control.adaptive import (
    AdaptiveConfig,
    AdaptiveFuzzyCompensator,
    adaptive_fuzzy_kernel,
)
from humanlike.control.hierarchy import HierarchyResult, TaskHierarchy
from humanlike.control.impedance import (
    ImpedanceConfig,
    ImpedanceController,
    impedance_torque,
    saturate_kernel,
)
from humanlike.control.kinematics import ArmKinematics, ArmState
from humanlike.control.limits import LimitConfig, VelocityBox, VelocityBoxPair, elbow_stretch
from humanlike.control.solvers import DEFAULT_SOLVER
from humanlike.control.swivel_range import SwivelRange
from humanlike.control.tasks import HandPoseTask, PostureTask, SwivelTask, as_target_pose
from humanlike.control.tasks.swivel_task import wrap
from humanlike.exceptions import InvalidInputError, RobotModelError
from humanlike.kinematics import Arm

__all__ = [
    "ControllerConfig",
    "HumanlikeController",
    "StepInfo",
    "ControlOutput",
    "SwivelSource",
    "swivel_confidence_weight",
]

log = logging.getLogger(__name__)

SwivelSource = Callable[[NDArray[np.float64], NDArray[np.float64]], float | tuple[float, float]]
"""psi_hat [rad], or ``(psi_hat, std)`` [rad, rad], from the desired hand position (3,) [m]
and rotation (3, 3), base frame."""


def swivel_confidence_weight(std: float, std_min: float, std0: float) -> float:
    """Weight [0, 1] of the swivel task for a psi_hat of standard deviation ``std`` [rad].

    ``w = 1 / (1 + (max(std - std_min, 0) / std0)^2)``: 1 up to ``std_min`` (a confident
    model), 1/2 at ``std_min + std0``, falling as ``(std0 / std)^2`` beyond; smooth (its first
    derivative is continuous). ``std0 = inf`` gives 1 for every std (scaling off). A non-finite
    ``std`` gives 0 (no confidence).
    """
    if not std >= 0.0 or std == math.inf:  # NaN, negative, inf: no confidence
        return 0.0
    excess = std - std_min
    if excess <= 0.0 or std0 == math.inf:
        return 1.0
    r = excess / std0
    return 1.0 / (1.0 + r * r)


@dataclass
class ControllerConfig:
    """Configuration of :class:`HumanlikeController` (defaults are the ones the scenarios use).

    The controller validates it and reads the period, the tasks' gains and costs, the filters
    and the limits when it is constructed: to change one of them, build a new controller.
    """

    dt: float = 1e-3  # control period [s] (1 kHz)
    solver: str = DEFAULT_SOLVER  # QP backend, see humanlike.control.solvers
    priority: str = "strict"  # "strict" (lexicographic) or "weighted"
    use_swivel_task: bool = True  # level-1 swivel task on/off
    hand_gain: float = 50.0  # [1/s]
    hand_position_cost: float = 1.0  # [-]
    hand_orientation_cost: float = 0.5  # [-]
    swivel_gain: float = 20.0  # [1/s]
    swivel_cost: float = 1.0  # [-]
    swivel_min_conditioning: float = 0.05  # [-] below: swivel task off this cycle
    swivel_rate_filter: float = 0.05  # [s] time constant of the psi_hat rate filter
    swivel_rate_max: float = 2.0  # [rad/s] clip of the psi_hat rate feed-forward
    swivel_std_min: float = 0.20  # [rad] psi_hat std up to which the swivel task has full
    # weight (a source returning (psi, std); docs/control.md "Confidence-scaled swivel task")
    swivel_std0: float = 0.04  # [rad] weight 1/2 at std = swivel_std_min + swivel_std0
    # (math.inf: no scaling)
    swivel_range_margin: float | None = 0.15  # [rad] psi_hat moved to the nearest psi the arm
    # reaches with every joint this far inside its range (closed-form IK arms; None: psi_hat as
    # given; humanlike.control.swivel_range)
    swivel_range_step: float = 0.1  # [rad] resolution of that scan
    swivel_range_every: int = 100  # cycles between scans (the last one is reused between)
    posture_cost: float = 1e-3  # [-] level-2 regulariser toward the initial posture
    posture_gain: float = 1.0  # [1/s]
    damping: float = 1e-6  # Tikhonov term of each QP [-]
    acceleration_filter: float = 0.01  # [s] time constant of the a_d filter
    singular_threshold: float = 1e-2  # smallest hand-Jacobian singular value flagged singular
    conditioning_every: int = 10  # cycles between singular-value checks (the flag is held between)
    limits: LimitConfig = field(default_factory=LimitConfig)
    impedance: ImpedanceConfig = field(default_factory=ImpedanceConfig)
    adaptive: AdaptiveConfig = field(default_factory=AdaptiveConfig)

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every field (run at construction, by ``dataclasses.replace`` and again by
        :class:`HumanlikeController`, since a field may be assigned after construction).

        Raises:
            InvalidInputError: A field out of its range, naming it
                (``Expected ControllerConfig.conditioning_every an integer >= 1, got 0``).
        """

        def nonneg(unit: str):
            return lambda x, n: check_number(x, n, unit, low=0.0)

        def positive(unit: str, allow_inf: bool = False):
            return lambda x, n: check_number(x, n, unit, low=0.0, strict=True, allow_inf=allow_inf)

        def one_of(*choices: str):
            def rule(x, n):
                if x not in choices:
                    raise InvalidInputError(f"Expected {n} to be one of {choices}, got {x!r}")

            return rule

        def instance(cls):
            def rule(x, n):
                if not isinstance(x, cls):
                    raise InvalidInputError(
                        f"Expected {n} to be a {cls.__name__}, got {type(x).__name__}"
                    )

            return rule

        check_fields(
            self,
            {
                "dt": positive("[s]"),
                "solver": None,  # a name or a QPBackend: make_backend checks it
                "priority": one_of("strict", "weighted"),
                "use_swivel_task": check_bool,
                "hand_gain": positive("[1/s]"),
                "hand_position_cost": nonneg("[-]"),
                "hand_orientation_cost": nonneg("[-]"),
                "swivel_gain": nonneg("[1/s]"),
                "swivel_cost": nonneg("[-]"),
                "swivel_min_conditioning": lambda x, n: check_number(
                    x, n, "[-]", low=0.0, high=1.0
                ),
                "swivel_rate_filter": nonneg("[s]"),
                "swivel_rate_max": nonneg("[rad/s]"),
                "swivel_std_min": nonneg("[rad]"),
                "swivel_std0": positive("[rad]", allow_inf=True),
                "swivel_range_margin": lambda x, n: (
                    None if x is None else check_number(x, n, "[rad]", low=0.0)
                ),
                "swivel_range_step": positive("[rad]"),
                "swivel_range_every": check_count,
                "posture_cost": nonneg("[-]"),
                "posture_gain": nonneg("[1/s]"),
                "damping": nonneg("[-]"),
                "acceleration_filter": nonneg("[s]"),
                "singular_threshold": nonneg("[-]"),
                "conditioning_every": check_count,
                "limits": instance(LimitConfig),
                "impedance": instance(ImpedanceConfig),
                "adaptive": instance(AdaptiveConfig),
            },
        )


class StepInfo(NamedTuple):
    """Flags and diagnostics of one control step.

    Attributes:
        qp_failed: A QP of the hierarchy failed (fallback used).
        swivel_active: The swivel task took part in this cycle.
        swivel_degenerate: psi was ill-conditioned at the reference (task skipped).
        swivel_source_failed: The swivel source raised or returned a non-finite value.
        unreachable: The target wrist centre is beyond the arm's reach.
        singular: The hand Jacobian at the reference is near singular.
        saturated: Per joint, torque saturated this cycle, shape ``(nv,)``.
        psi_hat: psi_hat of this step [rad] (the source's, or the one passed; held when
            neither gave one).
        psi_ref: psi [rad] at the reference ``q_d`` this step's QP was solved at (before the
            step integrated ``q_d``; ``ControlOutput.q_d`` is the integrated one).
        residuals: Weighted residual norm of each task level (hand, swivel, posture) at
            ``v_d``; NaN for a level whose task is off this cycle.
        psi_std: Standard deviation of psi_hat [rad] (NaN: the source gave none).
        swivel_weight: Confidence weight of the swivel task [0, 1]
            (:func:`swivel_confidence_weight`; 1 without a std).
        adaptive_reset: The adaptive term's output was non-finite on some joint (its weights
            overflowed): those weights were zeroed and that joint's ``tau_F`` is 0 this cycle
            (``HumanlikeController.adaptive_resets`` counts these cycles).
        psi_target: The swivel task's target [rad]: ``psi_hat`` moved into the swivel interval
            reachable within the joint ranges (``ControllerConfig.swivel_range_margin``;
            equal to ``psi_hat`` where it is reachable or the range is off).
    """

    qp_failed: bool
    swivel_active: bool
    swivel_degenerate: bool
    swivel_source_failed: bool
    unreachable: bool
    singular: bool
    saturated: NDArray[np.bool_]
    psi_hat: float
    psi_ref: float
    residuals: tuple[float, ...]
    psi_std: float = math.nan
    swivel_weight: float = 1.0
    adaptive_reset: bool = False
    psi_target: float = math.nan


class ControlOutput(NamedTuple):
    """Result of :meth:`HumanlikeController.step`.

    Attributes:
        tau: Joint torque command [N m], shape ``(nv,)``, finite and within the limits.
        q_d: Reference configuration after this step [rad], shape ``(nv,)``.
        v_d: Reference velocity [rad/s], shape ``(nv,)``.
        tau_F: Adaptive term [N m], shape ``(nv,)``.
        info: :class:`StepInfo`.
    """

    tau: NDArray[np.float64]
    q_d: NDArray[np.float64]
    v_d: NDArray[np.float64]
    tau_F: NDArray[np.float64]
    info: StepInfo


@kernel
def _integrate_reference(v_new, v_d, a_d, q_d, integ, q):
    """``a_d <- keep a_d + gain (v_new - v_d)`` in place; ``q = clip(q_d + v_new dt)``.

    ``integ`` packs ``(dt, keep, gain, lower (n), upper (n))`` (one argument instead of five,
    see :func:`_inner_kernel`). The new configuration goes into the caller's (fresh) array
    ``q`` (cheaper than a returned array).
    """
    n = q_d.shape[0]
    dt, keep, gain = integ[0], integ[1], integ[2]
    for i in range(n):
        a_d[i] = a_d[i] * keep + (v_new[i] - v_d[i]) * gain
        q[i] = min(max(v_new[i] * dt + q_d[i], integ[3 + i]), integ[3 + n + i])


@kernel
def _filter_psi_rate(psi, prev, rate, dt, alpha, rate_max):
    """The rate of ``psi`` [rad/s] low-pass filtered and clipped (prev NaN: no rate)."""
    if prev == prev:
        raw = wrap(psi - prev) / dt
        rate += alpha * (raw - rate)
        rate = min(max(rate, -rate_max), rate_max)
    return rate


@kernel
def _inner_kernel(
    tau_id, q, v, q_d, v_d, gains, adaptive_on, refresh, tau, sat, tau_F, p, R, reach, rules,
    joint, misc,
):  # fmt: skip
    """``tau``, ``sat`` (saturated flags) and ``tau_F`` of the inner layer, into the caller's
    (fresh) arrays, from the inverse-dynamics term: the cores of
    ``AdaptiveFuzzyCompensator.step``, ``ImpedanceController.compute`` and ``saturate``.
    ``gains`` are the impedance's ``K, D, limit`` (``ImpedanceController.gains``),
    ``(rules, joint, misc)`` the compensator's ``kernel_args``. Returns a code: 1 for the
    ``unreachable`` flag (:func:`_wrist_beyond` of ``p, R`` and ``reach`` = ``(wrist in hand
    (3), shoulder (3), reach^2)``, in the same call: one dispatch less per cycle) plus 2 where
    the adaptive term reset a joint's weights (a non-finite output, dropped).

    Outputs are written, not returned: boxing a returned tuple of arrays cost 0.25 us more per
    call than arrays allocated by the caller (minimum over 400 blocks of 200 calls); and the
    arguments are packed (17 instead of 28: each array argument costs about 0.1 us of
    dispatch). ``tau`` and ``tau_F`` stay two arrays: the rows of one (2, nv) array would cost
    more to unpack (0.9 us) than the second allocation (0.1 us).
    """
    n = q.shape[0]
    e = np.empty(n)
    e_dot = np.empty(n)
    for i in range(n):
        e[i] = q_d[i] - q[i]
        e_dot[i] = v_d[i] - v[i]
    reset = False
    if adaptive_on:
        reset = adaptive_fuzzy_kernel(q_d, v_d, e, e_dot, refresh, True, rules, joint, misc, tau_F)
    else:
        tau_F[:] = 0.0
    tau_T = impedance_torque(tau_id, gains[0], e, gains[1], e_dot)
    tau_T += tau_F
    t, s = saturate_kernel(tau_T, gains[2])
    tau[:] = t
    sat[:] = s
    code = 2 if reset else 0
    if _wrist_beyond(p, R, reach[0:3], reach[3:6], reach[6]):
        code += 1
    return code


@kernel
def _both_finite(q, v) -> bool:
    """Whether every entry of the 1-D arrays ``q`` and ``v`` is finite."""
    for i in range(q.shape[0]):
        if not (math.isfinite(q[i]) and math.isfinite(v[i])):
            return False
    return True


_F64 = np.dtype(np.float64)
_new_tuple = tuple.__new__  # builds a NamedTuple from a full tuple of its fields


@kernel
def _wrist_beyond(p, R, wrist_in_hand, shoulder, reach2):
    """Whether the target wrist centre ``p + R w_hand`` lies beyond the reach (squared)."""
    d2 = 0.0
    for i in range(3):
        w = p[i] + R[i, 0] * wrist_in_hand[0] + R[i, 1] * wrist_in_hand[1]
        w += R[i, 2] * wrist_in_hand[2] - shoulder[i]
        d2 += w * w
    return d2 > reach2


SETTLE_GAIN2_PER_ACCELERATION = 1333.0
"""``hand_gain^2 / LimitConfig.acceleration_limit`` [1/rad] up to which the hand settled in the
measurements of docs/control.md "Limits" (above it the controller logs a warning)."""


def _check_rates(cfg: ControllerConfig) -> None:
    """Refuse a task or limit gain above ``1 / dt`` (a per-cycle step past the target); warn
    about a hand gain too large for the acceleration limit (a limit cycle, no divergence).
    """
    dt = cfg.dt
    gains = {
        "ControllerConfig.hand_gain": cfg.hand_gain,
        "ControllerConfig.swivel_gain": cfg.swivel_gain,
        "ControllerConfig.posture_gain": cfg.posture_gain,
        "LimitConfig.position_gain": cfg.limits.position_gain,
        "LimitConfig.secondary_gain": cfg.limits.secondary_gain,
    }
    for name, gain in gains.items():
        if gain * dt > 1.0:
            raise InvalidInputError(
                f"Expected {name} <= 1 / ControllerConfig.dt = {1.0 / dt:g} [1/s], got {gain!r}"
            )
    a_max = cfg.limits.acceleration_limit
    if a_max > 0.0 and cfg.hand_gain**2 > SETTLE_GAIN2_PER_ACCELERATION * a_max:
        log.warning(
            "ControllerConfig.hand_gain=%g /s is above sqrt(%g * LimitConfig.acceleration_limit)"
            " = %.3g /s: the hand may oscillate around the target instead of settling (lower "
            "the gain or raise the acceleration limit; docs/control.md, Limits)",
            cfg.hand_gain,
            SETTLE_GAIN2_PER_ACCELERATION,
            math.sqrt(SETTLE_GAIN2_PER_ACCELERATION * a_max),
        )


def _check_margins(limits: LimitConfig, arm) -> None:
    """Refuse a position or secondary margin of half the smallest joint range or more (the box
    would shrink to a point or invert and pull every joint to the middle of its range).
    """
    half = 0.5 * (np.asarray(arm.upper, float) - np.asarray(arm.lower, float))
    j = int(np.argmin(half))
    for name in ("position_margin", "secondary_margin"):
        m = getattr(limits, name)
        if m >= half[j]:
            raise InvalidInputError(
                f"Expected LimitConfig.{name} below half the smallest joint range of "
                f"{arm.name!r} ({half[j]:.4g} rad, joint {j + 1}) [rad], got {m!r}"
            )


def _elbow_guard(limits: LimitConfig, arm) -> tuple[int, float] | None:
    """The stretched-elbow bound of the hard box (:func:`elbow_stretch`), None where it is off
    or cannot apply; refuse an ``elbow_margin`` that leaves no room on a side of the joint.
    """
    m_e = limits.elbow_margin
    if not m_e > 0.0:
        return None
    found = elbow_stretch(arm, limits.position_margin)
    if found is None:
        return None
    j, q_s = found
    room = min(
        arm.upper[j] - limits.position_margin - q_s, q_s - arm.lower[j] - limits.position_margin
    )
    if m_e >= room:
        raise InvalidInputError(
            f"Expected LimitConfig.elbow_margin below the room between the stretched angle "
            f"{q_s:.4g} rad of joint {j + 1} of {arm.name!r} and its nearer limit (less the "
            f"position margin), {room:.4g} rad, got {m_e!r}"
        )
    return j, q_s


class HumanlikeController:
    """Outer velocity QP (hand pose > swivel > posture) and inner impedance + adaptive torque.

    Args:
        arm: A 7-DoF :class:`~humanlike.kinematics.Arm` (an S-R-S arm, the Panda, a user's
            URDF arm; its model is the controller's model).
        config: :class:`ControllerConfig`.
        swivel_source: Callable giving psi_hat [rad], or ``(psi_hat, std)`` [rad], from the
            desired hand pose (base frame); None: psi_hat must be passed to :meth:`step` (or
            the current psi is held). With a std, the swivel task is weighted by
            :func:`swivel_confidence_weight` (see :meth:`outer_step`).
        q0: Initial configuration [rad], shape ``(7,)`` (reference, posture target); default:
            the first measured ``q`` of :meth:`step` (the reference starts where the arm is, no
            jump; until that step ``q_d`` is ``arm.home``).

    Attributes:
        elbow_stretch: ``(joint index, stretched angle [rad])`` of the elbow that the hard box
            keeps ``LimitConfig.elbow_margin`` off straight
            (:func:`~humanlike.control.limits.elbow_stretch`), None where it is off or the
            joint range already does it.
        swivel_source_failures: Steps in which the swivel source raised or returned a bad
            value, since construction (only the first is logged).
        adaptive_resets: Steps in which the adaptive term reset a joint's weights, since
            construction (only the first is logged).
        swivel_range: The :class:`~humanlike.control.swivel_range.SwivelRange` that moves
            psi_hat into the reachable swivel interval, None where it is off (no swivel task,
            ``swivel_range_margin=None``, or an arm without closed-form IK).

    Raises:
        RobotModelError: ``arm`` is not an :class:`~humanlike.kinematics.Arm`.
        InvalidInputError: A bad ``config`` (a field out of its range; a task or limit gain
            above ``1 / dt``; a ``LimitConfig`` margin or a ``swivel_range_margin`` of half
            the smallest joint range or more, an ``elbow_margin`` with no room between the
            stretched elbow and a joint limit), a ``swivel_source`` that is not callable, a
            malformed ``q0``.
    """

    swivel_source_failures: int = 0  # per instance, set in __init__ (class level: for the docs)
    adaptive_resets: int = 0

    def __init__(
        self,
        arm,
        config: ControllerConfig | None = None,
        swivel_source: SwivelSource | None = None,
        q0: ArrayLike | None = None,
    ) -> None:
        if not isinstance(arm, Arm):
            name = arm if isinstance(arm, str) else getattr(arm, "name", None)
            raise RobotModelError(
                f"Expected a 7-DoF arm (humanlike.kinematics.Arm from humanlike.load_robot, e.g. "
                f"load_robot('kuka_lwr4')), got {type(arm).__name__} {name!r}"
            )
        self.arm = arm
        self.cfg = cfg = config or ControllerConfig()
        if not isinstance(cfg, ControllerConfig):
            raise InvalidInputError(
                f"Expected config to be a ControllerConfig, got {type(cfg).__name__}"
            )
        cfg.validate()  # fields may have been assigned since construction
        for sub in (cfg.limits, cfg.impedance, cfg.adaptive):
            sub.__post_init__()
        _check_rates(cfg)
        _check_margins(cfg.limits, arm)
        if swivel_source is not None and not callable(swivel_source):
            raise InvalidInputError(
                f"Expected swivel_source to be a callable (position, rotation) -> psi, got "
                f"{type(swivel_source)}"
            )
        self.swivel_source = swivel_source
        self.nv = arm.nv
        self.kin = ArmKinematics(arm)
        self.hand_task = HandPoseTask(
            cfg.hand_position_cost, cfg.hand_orientation_cost, cfg.hand_gain
        )
        self.swivel_task = SwivelTask(cfg.swivel_cost, cfg.swivel_gain, cfg.swivel_min_conditioning)
        self.swivel_task.active = cfg.use_swivel_task
        margin = cfg.swivel_range_margin
        self.swivel_range = (
            SwivelRange(arm, margin, cfg.swivel_range_step, cfg.swivel_range_every)
            if cfg.use_swivel_task and margin is not None and arm.has_closed_form_ik
            else None
        )
        # without q0: built at arm.home, restarted at the first measured q (see step_trusted)
        q_init = np.array(arm.home, dtype=float) if q0 is None else arm.check_q(q0, "q0")
        self.posture_task = PostureTask(q_init, cfg.posture_cost, cfg.posture_gain)
        self.hierarchy = TaskHierarchy(
            [[self.hand_task], [self.swivel_task], [self.posture_task]],
            solver=cfg.solver,
            priority=cfg.priority,
            damping=cfg.damping,
        )
        self.impedance = ImpedanceController(arm.model, cfg.impedance)
        self.adaptive = AdaptiveFuzzyCompensator(
            arm.lower, arm.upper, arm.effort_limit, cfg.adaptive
        )
        self.limit = self.impedance.limit
        self._dt = cfg.dt  # [s] the period, read once like every filter constant below
        self._acc_alpha = cfg.dt / (cfg.acceleration_filter + cfg.dt)
        self.elbow_stretch = _elbow_guard(cfg.limits, arm)  # (joint index, q_s [rad]) or None
        self._box = VelocityBox(
            arm.lower, arm.upper, arm.velocity_limit, cfg.limits, cfg.dt, elbow=self.elbow_stretch
        )
        self._soft_box = (
            VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg.limits, cfg.dt, True)
            if cfg.limits.secondary_margin > 0.0
            else None
        )
        self._box_pair = (
            None if self._soft_box is None else VelocityBoxPair(self._box, self._soft_box)
        )
        self._rate_alpha = cfg.dt / (cfg.swivel_rate_filter + cfg.dt)
        self._box_buf = np.empty((4, self.nv))  # lb, ub, soft lb, soft ub of each cycle
        self._box_rows = tuple(self._box_buf)
        # (dt, keep, gain, lower, upper) of the reference integration (_integrate_reference)
        self._integ = np.concatenate(
            [[cfg.dt, 1.0 - self._acc_alpha, self._acc_alpha / cfg.dt], arm.lower, arm.upper]
        ).astype(np.float64)
        # reach: the arm's wrist point fixed in the hand frame (W on an S-R-S arm, the origin of
        # joint 7 on the Panda, 0.088 m off W) and the bound of its distance from the shoulder
        st = self.kin.compute(q_init)
        self._reach = float(arm.reach)
        # (wrist in hand (3), shoulder (3), (0.999 reach)^2): the inner kernel's reach test
        self._reach_test = np.concatenate(
            [arm.wrist_in_hand, st.shoulder, [(self._reach * 0.999) ** 2]]
        ).astype(np.float64)
        self.swivel_source_failures = 0  # cycles whose swivel source failed, since construction
        self.adaptive_resets = 0  # cycles whose adaptive output was reset, since construction
        self.reset(q_init)
        self._start_at_measured = q0 is None

    # ------------------------------------------------------------------ state
    def reset(self, q0: ArrayLike) -> None:
        """Restart the reference at ``q0`` [rad] (zero velocity) and zero the adaptive weights.

        Raises:
            InvalidInputError: ``q0`` malformed.
        """
        q = self.arm.check_q(q0, "q0")
        self.q_d = np.clip(q, self.arm.lower, self.arm.upper)
        self.v_d = np.zeros(self.nv)
        self.a_d = np.zeros(self.nv)
        self.adaptive.reset()
        st = self.kin.compute(self.q_d)
        self.hand_task.set_target_trusted(st.hand_position, st.hand_rotation)
        self._psi_hat = self._psi_target = st.psi
        self._psi_std = math.nan
        self._swivel_weight = 1.0
        self._psi_rate = 0.0
        self._psi_rate_ready = False  # no psi_hat since the reset: no rate yet
        if self.swivel_range is not None:
            self.swivel_range.reset()
        self.posture_task.set_target(self.q_d)
        self._start_at_measured = False
        self._cycle = -1
        self._min_singular = float("nan")

    @property
    def psi_hat(self) -> float:
        """The psi_hat of the last step [rad]."""
        return self._psi_hat

    @property
    def psi_target(self) -> float:
        """The swivel task's target of the last step [rad]: psi_hat moved into the reachable
        swivel interval (:attr:`swivel_range`).
        """
        return self._psi_target

    @property
    def swivel_weight(self) -> float:
        """The confidence weight of the swivel task in the last step [0, 1]."""
        return self._swivel_weight

    def reference_state(self) -> ArmState:
        """Kinematic state of the reference configuration ``q_d``."""
        return self.kin.compute(self.q_d.copy())

    # ------------------------------------------------------------------ step
    def _update_psi_hat(self, p, R, psi_hat, psi_std=None) -> bool:
        failed = False
        if psi_hat is None and self.swivel_source is not None:
            sd = None
            out = error = None
            try:
                out = self.swivel_source(p, R)
                if isinstance(out, tuple):  # (psi, std)
                    val, sd = float(out[0]), float(out[1])
                else:
                    val = float(out)
            except Exception as exc:  # a model failure must not stop the arm
                val, sd, error = math.nan, None, exc
            if math.isfinite(val) and (sd is None or (math.isfinite(sd) and sd >= 0.0)):
                psi_hat, psi_std = val, sd
            else:
                failed = True
                self._source_failed(out, error)
        if psi_hat is None:
            return failed
        if psi_std is None:
            self._psi_std, self._swivel_weight = math.nan, 1.0
        else:
            cfg = self.cfg
            self._psi_std = psi_std
            self._swivel_weight = swivel_confidence_weight(
                psi_std, cfg.swivel_std_min, cfg.swivel_std0
            )
        psi_hat = wrap(float(psi_hat))
        self._psi_hat = psi_hat
        if self.swivel_range is not None:
            psi_hat = self.swivel_range.project(self.q_d, p, R, psi_hat)
        self._psi_rate = _filter_psi_rate(
            psi_hat,
            self._psi_target if self._psi_rate_ready else math.nan,
            self._psi_rate,
            self._dt,
            self._rate_alpha,
            self.cfg.swivel_rate_max,
        )
        self._psi_target, self._psi_rate_ready = psi_hat, True
        return failed

    def _source_failed(self, out, error: Exception | None) -> None:
        """Count a swivel source failure (it raised ``error`` or returned ``out``); log the
        first one of the controller only (at 1 kHz a line per cycle would flood the log).
        """
        self.swivel_source_failures += 1
        if self.swivel_source_failures == 1:
            why = f"raised {error!r}" if error is not None else f"returned {out!r}"
            log.warning(
                "swivel source %s; holding psi_hat. Further failures are counted in "
                "HumanlikeController.swivel_source_failures and flagged in "
                "StepInfo.swivel_source_failed, not logged",
                why,
            )

    def step(
        self,
        q: ArrayLike,
        v: ArrayLike,
        target,
        twist: ArrayLike | None = None,
        psi_hat: float | None = None,
        psi_std: float | None = None,
    ) -> ControlOutput:
        """One control cycle.

        Args:
            q: Measured configuration [rad], shape ``(7,)``.
            v: Measured joint velocity [rad/s], shape ``(7,)``.
            target: Desired hand pose, ``pinocchio.SE3`` or 4x4 matrix (base frame).
            twist: Desired hand twist (linear [m/s], angular [rad/s]; world-aligned), shape
                ``(6,)``; default zero.
            psi_hat: Desired swivel angle [rad]; default: from ``swivel_source`` (or held).
            psi_std: Standard deviation of ``psi_hat`` [rad] (>= 0), or None (full weight).

        Returns:
            :class:`ControlOutput` with finite torques within the limits.

        Raises:
            InvalidInputError: Wrong shapes or non-finite ``q``, ``v``, ``target``, ``twist``
                or ``psi_hat``; a negative or non-finite ``psi_std``, or one without
                ``psi_hat``.
        """
        nv = self.nv
        if (
            type(q) is np.ndarray
            and type(v) is np.ndarray
            and q.dtype == _F64
            and v.dtype == _F64
            and q.shape == v.shape == (nv,)
            and _both_finite(q, v)
        ):  # the loop's case, in one compiled test; anything else: check_vector and its message
            qa, va = q, v
        else:
            qa = check_vector(q, nv, "q", "[rad]")
            va = check_vector(v, nv, "v", "[rad/s]")
        p_t, R_t = as_target_pose(target)
        tw = None if twist is None else check_vector(twist, 6, "twist", "[m/s, rad/s]")
        psi = None if psi_hat is None else check_scalar(psi_hat, "psi_hat", "[rad]")
        sd = None
        if psi_std is not None:
            if psi is None:
                raise InvalidInputError("Expected psi_hat together with psi_std, got psi_std alone")
            sd = check_number(psi_std, "psi_std", "[rad]", low=0.0)
        return self.step_trusted(qa, va, p_t, R_t, tw, psi, sd)

    def step_trusted(self, q, v, p_t, R_t, twist=None, psi_hat=None, psi_std=None) -> ControlOutput:
        """:meth:`step` without input validation (for loops whose inputs are already checked)."""
        if self._start_at_measured:  # built without q0: the first measured q is the start
            self.reset(q)
        st, res, src_failed = self.outer_step(p_t, R_t, twist, psi_hat, psi_std)
        return self.inner_step(q, v, st, res, p_t, R_t, src_failed)

    def outer_step(self, p_t, R_t, twist=None, psi_hat=None, psi_std=None):
        """Outer (kinematic) layer only: psi_hat, kinematics, QP, reference integration.

        With a confidence weight ``w < 1`` (a psi_hat with a std above
        ``ControllerConfig.swivel_std_min``) the hierarchy is solved a second time without the
        swivel task (the posture task then takes the hand's null space) and the velocity is
        ``v = w v_swivel + (1 - w) v_posture``: both solutions satisfy the hand level and the
        box, so their blend does too, and the elbow relaxes toward the posture task as the
        model grows unsure. ``w = 1`` (no std, or a confident one) is one solve, as without
        a std.

        Returns:
            ``(state, hierarchy_result, swivel_source_failed)``; updates ``q_d``, ``v_d``,
            ``a_d``. The state's arrays are reused by the next step (copy what you keep).
        """
        src_failed = self._update_psi_hat(p_t, R_t, psi_hat, psi_std)
        self.hand_task.set_target_trusted(p_t, R_t, twist)
        sw = self.swivel_task
        sw.target = self._psi_target
        sw.target_rate = self._psi_rate
        q_d = self.q_d
        st = self.kin.compute(q_d, reuse=True)
        h = self.hierarchy
        self._cycle += 1
        h.compute_conditioning = self._cycle % self.cfg.conditioning_every == 0
        if self._box_pair is not None:
            self._box_pair.write(q_d, self.v_d, self._box_buf)
            boxes = self._box_rows
        else:
            boxes = self._box(q_d, self.v_d)
        res: HierarchyResult = h.solve(st, *boxes)
        if h.compute_conditioning:
            self._min_singular = res.min_singular
        w = self._swivel_weight
        if w < 1.0 and sw.is_active(st):
            res = self._relax_toward_posture(st, res, boxes, w)
        v_new = res.v
        self.q_d = q_new = np.empty(self.nv)
        _integrate_reference(v_new, self.v_d, self.a_d, q_d, self._integ, q_new)
        self.v_d = v_new
        return st, res, src_failed

    def _relax_toward_posture(self, st, res: HierarchyResult, boxes, w: float) -> HierarchyResult:
        """``w v + (1 - w) v_posture``, ``v_posture`` the solution without the swivel task."""
        h, sw = self.hierarchy, self.swivel_task
        v_swivel = res.v.copy()  # the next solve may reuse the result's buffer
        keep_cond = h.compute_conditioning
        h.compute_conditioning = False
        sw.active = False
        try:
            res0 = h.solve(st, *boxes)
        finally:
            sw.active = True
            h.compute_conditioning = keep_cond
        v = w * v_swivel + (1.0 - w) * res0.v
        return res._replace(v=v, qp_failed=res.qp_failed or res0.qp_failed)

    def inner_step(self, q, v, st, res, p_t, R_t, src_failed=False) -> ControlOutput:
        """Inner (dynamic) layer: impedance + adaptive torque on the measured ``(q, v)``."""
        q_d, v_d = self.q_d, self.v_d
        imp, ad = self.impedance, self.adaptive
        # one kernel: tau = sat(M a_d + C v + g + K e + D e_dot + tau_F), the same cores as
        # ImpedanceController.compute, AdaptiveFuzzyCompensator.step and saturate
        tau_id = imp.inverse_dynamics(q, v, self.a_d)
        adaptive_on = ad.cfg.enabled
        refresh = ad.advance(self._dt) if adaptive_on else False
        nv = self.nv
        tau, saturated, tau_F = np.empty(nv), np.empty(nv, np.bool_), np.empty(nv)
        rules, joint, misc = ad.kernel_args
        code = _inner_kernel(
            tau_id, q, v, q_d, v_d, imp.gains, adaptive_on, refresh, tau, saturated, tau_F,
            p_t, R_t, self._reach_test, rules, joint, misc,
        )  # fmt: skip
        adaptive_reset = code >= 2
        if adaptive_reset:
            self._adaptive_reset_seen()
        sw = self.swivel_task
        swivel_active = sw.is_active(st)
        if res.qp_failed:
            log.info("QP failed at q_d=%s; fallback velocity used", np.round(q_d, 3))
        # tuple.__new__: the same NamedTuples without their generated __new__ (Python functions:
        # 1.5 us per cycle for the two)
        info = _new_tuple(
            StepInfo,
            (
                res.qp_failed,
                swivel_active,
                sw.active and not swivel_active,
                src_failed,
                code & 1 == 1,
                self._min_singular < self.cfg.singular_threshold,
                saturated,
                self._psi_hat,
                st.psi,
                res.residuals,
                self._psi_std,
                self._swivel_weight,
                adaptive_reset,
                self._psi_target,
            ),
        )
        return _new_tuple(ControlOutput, (tau, q_d, v_d, tau_F, info))

    def _adaptive_reset_seen(self) -> None:
        """Count a cycle whose adaptive output was reset; log the first one of the controller."""
        self.adaptive_resets += 1
        if self.adaptive_resets == 1:
            log.warning(
                "adaptive term: non-finite output (weights overflowed; AdaptiveConfig.gamma "
                "too large?): weights reset and tau_F dropped on that joint; further resets are "
                "counted in HumanlikeController.adaptive_resets and flagged in "
                "StepInfo.adaptive_reset, not logged"
            )
