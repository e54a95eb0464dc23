r"""Inner layer: joint-space impedance around the reference from the velocity QP.

The outer (kinematic) layer integrates the QP's joint velocities into a reference ``(q_d, v_d,
a_d)``; the inner layer makes the arm follow it compliantly::

    tau_T = M(q) a_d + C(q, v) v + g(q) + K (q_d - q) + D (v_d - v)

``M`` (CRBA), ``C(q, v) v + g(q)`` (RNEA non-linear effects) come from Pinocchio's model of the
arm (which does not know a payload or an external force: that is the adaptive term's job).
``K = diag(stiffness)`` [N m/rad]; ``D = diag(2 zeta sqrt(K_i M_ii(q)))`` [N m s/rad], i.e. the
damping ratio ``zeta`` of each joint taken alone (refreshed every ``damping_update_every``
cycles: ``M_ii`` changes slowly).

Why joint space rather than Cartesian impedance: the QP already resolves the redundancy with
strict priority (hand first, swivel second), so ``q_d`` carries both tasks; a joint-space
impedance tracks both without a second, torque-level null-space projection, stays well defined at
kinematic singularities (no inverse of the hand Jacobian), and gives the hand the stiffness
``K_x = (J K^{-1} J^T)^{-1}`` seen from outside.

Torques are saturated at the URDF effort limits (times ``torque_limit_scale``) and the saturation
is reported.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.control._bounds import (
    check_bool,
    check_count,
    check_fields,
    check_number,
    check_numbers,
)
from humanlike.exceptions import InvalidInputError

__all__ = ["ImpedanceConfig", "ImpedanceController", "TorqueCommand", "saturate"]


@dataclass
class ImpedanceConfig:
    """Gains of the joint impedance."""

    stiffness: tuple[float, ...] = (2000.0, 2000.0, 1000.0, 1000.0, 400.0, 200.0, 100.0)
    # K [N m/rad] per joint
    damping_ratio: float = 0.9  # zeta [-]
    inertia_feedforward: bool = True  # include M(q) a_d
    gravity_coriolis_compensation: bool = True  # include C(q, v) v + g(q)
    damping_update_every: int = 20  # cycles between updates of D from M(q)
    torque_limit_scale: float = 1.0  # fraction of the URDF effort limit used for saturation
    extra_damping: tuple[float, ...] = field(default_factory=lambda: (0.0,) * 7)
    # added joint damping [N m s/rad]

    def __post_init__(self) -> None:
        """Validate every field (also after ``dataclasses.replace``).

        Raises:
            InvalidInputError: A field out of its range, naming it
                (``Expected ImpedanceConfig.damping_ratio in [0, inf) [-], got -0.1``).
        """
        check_fields(
            self,
            {
                "stiffness": lambda x, n: check_numbers(x, n, "[N m/rad]", low=0.0),
                "damping_ratio": lambda x, n: check_number(x, n, "[-]", low=0.0),
                "inertia_feedforward": check_bool,
                "gravity_coriolis_compensation": check_bool,
                "damping_update_every": check_count,
                "torque_limit_scale": lambda x, n: check_number(
                    x, n, "[-]", low=0.0, high=1.0, strict=True
                ),
                "extra_damping": lambda x, n: check_numbers(x, n, "[N m s/rad]", low=0.0),
            },
        )


class TorqueCommand(NamedTuple):
    """A saturated torque command.

    Attributes:
        tau: Commanded torque [N m], shape ``(nv,)``, within the limits.
        saturated: Per joint, whether the unsaturated torque exceeded the limit, shape ``(nv,)``.
    """

    tau: NDArray[np.float64]
    saturated: NDArray[np.bool_]


def saturate(tau: NDArray[np.float64], limit: NDArray[np.float64]) -> TorqueCommand:
    """Clip ``tau`` [N m] to ``[-limit, limit]``; a non-finite entry becomes 0, saturated.

    Args:
        tau: Torque [N m], shape ``(nv,)``.
        limit: Positive limits [N m], shape ``(nv,)``.
    """
    return TorqueCommand(*saturate_kernel(tau, limit))


@kernel
def saturate_kernel(tau, limit):
    """``(clipped torque, saturated flags)`` of :func:`saturate`, callable from other kernels."""
    n = tau.shape[0]
    out = np.empty(n)
    sat = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        out[i], sat[i] = clip_torque(tau[i], limit[i])
    return out, sat


@kernel
def clip_torque(t, limit):
    """``(clipped torque, saturated)`` of one joint; a non-finite torque gives ``(0, True)``.

    The per-joint core of :func:`saturate`, callable from other kernels (the controller's fused
    inner layer).
    """
    if not math.isfinite(t):
        return 0.0, True
    if t > limit:
        return limit, True
    if t < -limit:
        return -limit, True
    return t, False


@kernel
def impedance_torque(tau, K, e, D, e_dot):
    """``tau + K e + D e_dot`` [N m] (a new array): the impedance law on the model terms."""
    out = np.empty(tau.shape[0])
    for i in range(tau.shape[0]):
        out[i] = tau[i] + K[i] * e[i] + D[i] * e_dot[i]
    return out


class ImpedanceController:
    """Joint impedance with gravity/Coriolis compensation on the arm's Pinocchio model.

    Attributes:
        K: Stiffness [N m/rad], shape ``(nv,)``.
        D: Damping of the last refresh [N m s/rad], shape ``(nv,)``.
        limit: Torque limits [N m], shape ``(nv,)``.
        gains: ``K``, ``D`` and ``limit`` as the rows of one array, shape ``(3, nv)`` (the three
            attributes are views into it: change them in place).

    Args:
        model: Pinocchio model used for compensation (the controller's model, not the plant's).
        cfg: Gains.
    """

    def __init__(self, model: pin.Model, cfg: ImpedanceConfig | None = None) -> None:
        self.model = model
        self.data = model.createData()
        self.cfg = cfg or ImpedanceConfig()
        nv = model.nv
        K = np.asarray(self.cfg.stiffness, dtype=float)
        if K.shape != (nv,):
            raise InvalidInputError(f"Expected stiffness of shape ({nv},), got {K.shape}")
        self.extra_D = np.asarray(self.cfg.extra_damping, dtype=float)
        self._two_zeta = 2.0 * self.cfg.damping_ratio
        self._count = 0
        # K, D and the torque limits are the rows of one array (one argument of the control
        # loop's kernel instead of three): change them in place
        self.gains = np.zeros((3, nv))
        self.K, self.D, self.limit = self.gains
        self.K[:] = K
        self.limit[:] = self.cfg.torque_limit_scale * np.array(model.effortLimit, dtype=float)

    def compute(
        self,
        q: NDArray[np.float64],
        v: NDArray[np.float64],
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        a_d: NDArray[np.float64],
        e: NDArray[np.float64] | None = None,
        e_dot: NDArray[np.float64] | None = None,
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Unsaturated ``tau_T`` [N m] (shape ``(nv,)``) and the damping ``D`` used [N m s/rad].

        With both compensation terms on (the default), ``M(q) a_d + C(q, v) v + g(q)`` is one
        ``pinocchio.rnea(q, v, a_d)`` call and ``M`` (CRBA) is computed only when ``D`` is
        refreshed.

        Args:
            q: Measured configuration [rad].
            v: Measured joint velocity [rad/s].
            q_d: Reference configuration [rad].
            v_d: Reference velocity [rad/s].
            a_d: Reference acceleration [rad/s^2].
            e: ``q_d - q`` [rad] if the caller has it already (else computed).
            e_dot: ``v_d - v`` [rad/s] if the caller has it already (else computed).
        """
        tau = self.inverse_dynamics(q, v, a_d)
        if e is None:
            e = q_d - q
        if e_dot is None:
            e_dot = v_d - v
        return impedance_torque(tau, self.K, e, self.D, e_dot), self.D

    def inverse_dynamics(
        self, q: NDArray[np.float64], v: NDArray[np.float64], a_d: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The model terms of ``tau_T``: ``M(q) a_d + C(q, v) v + g(q)`` [N m], as configured.

        Counts one cycle and refreshes ``D`` when due; :meth:`compute` adds ``K e + D e_dot``.
        """
        m, d, c = self.model, self.data, self.cfg
        self._count -= 1
        refresh = self._count <= 0
        if refresh:
            self._count = c.damping_update_every
        if c.gravity_coriolis_compensation and c.inertia_feedforward:
            # M(q) a_d + C(q, v) v + g(q) in one recursive Newton-Euler pass; M only when D
            # is refreshed
            if refresh:
                self._update_damping(pin.crba(m, d, q))
            return pin.rnea(m, d, q, v, a_d)
        M = pin.crba(m, d, q)
        if refresh:
            self._update_damping(M)
        tau = (
            pin.nonLinearEffects(m, d, q, v) if c.gravity_coriolis_compensation else np.zeros(m.nv)
        )
        if c.inertia_feedforward:
            tau = tau + M @ a_d
        return tau

    def _update_damping(self, M: NDArray[np.float64]) -> None:
        self.D[:] = self._two_zeta * np.sqrt(self.K * np.maximum(M.diagonal(), 1e-6)) + self.extra_D
