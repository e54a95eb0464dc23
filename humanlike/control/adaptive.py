r"""Adaptive fuzzy (normalised RBF) compensation term ``tau_F``, after Li et al., IEEE TFS 2014.

The unknown part of the joint dynamics, ``f(Z) = J^T F_e + (model error)`` (an external push on
the hand, an unmodelled payload), is approximated joint by joint by a fuzzy logic system with
Gaussian membership functions over the desired tracking state ``Z_i = (q_d,i, v_d,i)`` (as
Li et al. feed the virtual control alpha and its derivative to the fuzzy system)::

    e = q_d - q,   s = (v_d - v) + Lambda e                        (filtered tracking error)
    mu_il = exp(-(q_d,i - c_l)^2 / (2 w_q^2) - (v_d,i - d_l)^2 / (2 w_v^2))  (rule l, joint i)
    phi_il = mu_il / sum_l mu_il                                   (fuzzy basis functions)
    tau_F,i = W_i^T phi_i

with the rule centres ``c_l`` on a grid over the joint range and ``d_l`` over
``[-v_c, v_c]``. Memberships over the *reference* rather than the measured state keep sensor
noise out of the basis: with a noisy ``s`` in the basis, ``phi(s) s`` rectifies the noise and the
weights drift (observed in simulation).
The normalisation makes ``sum_l phi_il = 1``, so a constant disturbance is represented exactly.
The weights follow the Lyapunov-based law with sigma-modification::

    dW_i/dt = Gamma_i (phi_i s_i - sigma W_i)

From ``V = 1/2 s^T M s + 1/2 sum_i (W_i - W_i*)^T Gamma_i^{-1} (W_i - W_i*)`` and the joint
impedance (which supplies ``-K_s s`` with ``K_s > 0``) one gets
``dV/dt <= -s^T K_s s - sigma/2 |W - W*|^2 + sigma/2 |W*|^2 + |eps| |s|``: ``s`` and the weights
are uniformly ultimately bounded, the bound shrinking with larger gains; sigma keeps the weights
from drifting under noise (no persistence of excitation needed). The law is integrated by
forward Euler at the control rate, and ``tau_F`` is clipped to ``max_torque_fraction`` of the
effort limit. The memberships are evaluated every ``basis_every`` cycles and held in between
(the reference moves a few mrad per cycle against widths of 0.5 rad and more); the output and
the update always use the same ``phi``. The memberships are normalised after subtracting the
smallest exponent of the joint (the same ``phi``), so they never underflow to ``0 / 0`` however
far ``v_d`` lies from the velocity centres.

One compiled kernel per cycle evaluates the basis (when due), the output and the update.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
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

__all__ = ["AdaptiveConfig", "AdaptiveFuzzyCompensator"]

MIN_VELOCITY_WIDTH = 1e-6
"""Smallest velocity membership width ``2 v_c / (velocity_rules - 1)`` accepted [rad/s]."""


@dataclass
class AdaptiveConfig:
    """Gains of the adaptive fuzzy term."""

    enabled: bool = True  # switch tau_F on/off
    position_rules: int = 5  # rule centres per joint over the joint range
    velocity_rules: int = 3  # rule centres per joint over [-v_c, v_c]
    v_c: float = 0.5  # half-range of the velocity centres [rad/s]
    lambda_: float = 10.0  # Lambda [1/s] of s = e_dot + Lambda e
    gamma: tuple[float, ...] = (6000.0, 6000.0, 4000.0, 4000.0, 1500.0, 800.0, 400.0)
    # Gamma_i [N m / (rad/s) / s] per joint (same for every rule)
    sigma: float = 1e-4  # sigma-modification leakage [-] (weights decay at Gamma*sigma [1/s],
    # integrated exactly: stable for any sigma)
    max_torque_fraction: float = 0.5  # |tau_F,i| <= fraction * effort limit
    basis_every: int = 4  # cycles between membership evaluations (held in between)

    def __post_init__(self) -> None:
        """Validate every field (also after ``dataclasses.replace``).

        Raises:
            InvalidInputError: A field out of its range, naming it
                (``Expected AdaptiveConfig.v_c in (0, inf) [rad/s], got 0.0``); a ``v_c``
                whose velocity membership width ``2 v_c / (velocity_rules - 1)`` is below
                ``MIN_VELOCITY_WIDTH`` (1e-6 rad/s: the widths' ``1 / (2 w_v^2)`` would
                overflow or make every membership exponent huge).
        """
        check_fields(
            self,
            {
                "enabled": check_bool,
                "position_rules": check_count,
                "velocity_rules": check_count,
                "v_c": lambda x, n: check_number(x, n, "[rad/s]", low=0.0, strict=True),
                "lambda_": lambda x, n: check_number(x, n, "[1/s]", low=0.0),
                "gamma": lambda x, n: check_numbers(x, n, "[N m / (rad/s) / s]", low=0.0),
                "sigma": lambda x, n: check_number(x, n, "[-]", low=0.0),
                "max_torque_fraction": lambda x, n: check_number(x, n, "[-]", low=0.0, high=1.0),
                "basis_every": check_count,
            },
        )
        width = 2.0 * self.v_c / max(self.velocity_rules - 1, 1)
        if not width >= MIN_VELOCITY_WIDTH:
            raise InvalidInputError(
                f"Expected AdaptiveConfig.v_c with a velocity membership width 2 v_c / "
                f"(velocity_rules - 1) >= {MIN_VELOCITY_WIDTH:g} [rad/s], got v_c={self.v_c!r} "
                f"with velocity_rules={self.velocity_rules} (width {width:g})"
            )


@kernel
def _basis_kernel(q_d, v_d, cq, cv, inv2wq, inv2wv, phi):
    """Normalised memberships into ``phi`` (nv, n_rules); see the module docstring.

    Each joint's exponents are shifted by their minimum before ``exp`` (the normalisation
    cancels the shift): the largest membership is exactly 1, so the sum never underflows.
    """
    nv, nr = phi.shape
    for i in range(nv):
        lowest = math.inf
        for r in range(nr):
            dq = q_d[i] - cq[i, r]
            dv = v_d[i] - cv[r]
            x = dq * dq * inv2wq[i] + dv * dv * inv2wv
            phi[i, r] = x
            lowest = min(lowest, x)
        total = 0.0
        for r in range(nr):
            mu = math.exp(lowest - phi[i, r])
            phi[i, r] = mu
            total += mu
        for r in range(nr):
            phi[i, r] /= total


@kernel
def adaptive_fuzzy_kernel(q_d, v_d, e, e_dot, refresh, update, rules, joint, misc, tau):
    """``tau = clip(W . phi)`` into ``tau`` (nv,), then (if ``update``)
    ``W <- W exp(-dt Gamma sigma) + dt Gamma phi s``; returns whether a joint's weights were
    reset (a non-finite output: that joint's ``W`` zeroed, its ``tau`` 0).

    The compensator's arrays come packed (:attr:`AdaptiveFuzzyCompensator.kernel_args`: three
    arrays instead of eleven arguments, about 0.1 us of dispatch each): ``rules`` (3, nv,
    n_rules) = weights ``W`` and basis ``phi`` (both updated in place), position centres;
    ``joint`` (4, nv) = ``1 / (2 w_q^2)``, ``dt Gamma``, torque limits,
    ``exp(-dt Gamma sigma)``; ``misc`` = ``(1 / (2 w_v^2), sigma, lambda, velocity
    centres...)``.
    """
    W, phi, cq = rules[0], rules[1], rules[2]
    inv2wq, dt_gamma, limit, decay = joint[0], joint[1], joint[2], joint[3]
    inv2wv, lam = misc[0], misc[2]
    if refresh:
        _basis_kernel(q_d, v_d, cq, misc[3:], inv2wq, inv2wv, phi)
    nv, nr = W.shape
    reset = False
    for i in range(nv):
        t = 0.0
        for r in range(nr):
            t += W[i, r] * phi[i, r]
        if not math.isfinite(t):  # overflowed weights: start this joint's learning again
            for r in range(nr):
                W[i, r] = 0.0
            t = 0.0
            reset = True
        tau[i] = min(max(t, -limit[i]), limit[i])
        if update:
            gs = dt_gamma[i] * (e_dot[i] + lam * e[i])
            k = decay[i]
            for r in range(nr):
                W[i, r] = W[i, r] * k + gs * phi[i, r]
    return reset


class AdaptiveFuzzyCompensator:
    """Per-joint normalised Gaussian fuzzy system with an online Lyapunov update.

    Attributes:
        weights_: Current weights ``W``, shape ``(nv, n_rules)`` [N m].
        centres_q_: Position centres, shape ``(nv, n_rules)`` [rad].
        centres_v_: Velocity centres, shape ``(n_rules,)`` [rad/s].
        resets_: Cycles of :meth:`step` in which a joint's weights were reset (a non-finite
            output) [-].

    Args:
        lower: Joint lower limits [rad], shape ``(nv,)``.
        upper: Joint upper limits [rad], shape ``(nv,)``.
        effort_limit: Torque limits [N m], shape ``(nv,)``.
        cfg: Gains.
    """

    def __init__(self, lower, upper, effort_limit, cfg: AdaptiveConfig | None = None) -> None:
        self.cfg = cfg or AdaptiveConfig()
        c = self.cfg
        nv = len(lower)
        grid_q = np.linspace(0.0, 1.0, c.position_rules)
        grid_s = (
            np.linspace(-c.v_c, c.v_c, c.velocity_rules) if c.velocity_rules > 1 else np.zeros(1)
        )
        gq, gs = np.meshgrid(grid_q, grid_s, indexing="ij")
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        self.width_q = (hi - lo) / max(c.position_rules - 1, 1)  # [rad]
        self.width_v = 2.0 * c.v_c / max(c.velocity_rules - 1, 1)  # [rad/s]
        self.gamma = np.asarray(c.gamma, dtype=float)
        # the kernel's three packed arrays (see adaptive_fuzzy_kernel); the attributes below are
        # views into them, so they must be changed in place
        n_rules = gq.size
        self._rules = np.zeros((3, nv, n_rules))
        self._W, self._phi, self.centres_q_ = self._rules
        self.centres_q_[:] = lo[:, None] + (hi - lo)[:, None] * gq.ravel()[None, :]
        self._joint = np.zeros((4, nv))
        self._inv2wq, self._dt_gamma, self.limit, self._decay = self._joint
        self._inv2wq[:] = 1.0 / (2.0 * self.width_q**2)
        self.limit[:] = c.max_torque_fraction * np.asarray(effort_limit, dtype=float)
        self._misc = np.concatenate(
            [[1.0 / (2.0 * self.width_v**2), float(c.sigma), float(c.lambda_)], gs.ravel()]
        )
        self.centres_v_ = self._misc[3:]
        self._zeros = np.zeros(nv)
        self._count = 0
        self.resets_ = 0  # cycles in which a joint's weights were reset (non-finite output)
        self._dt: float | None = None
        self._kargs = (self._rules, self._joint, self._misc)

    @property
    def weights_(self) -> NDArray[np.float64]:
        """Current weights ``W`` [N m], shape ``(nv, n_rules)``."""
        return self._W

    def reset(self) -> None:
        """Zero the weights."""
        self._W[:] = 0.0
        self._count = 0

    def basis(self, q_d: NDArray[np.float64], v_d: NDArray[np.float64]) -> NDArray[np.float64]:
        """Fuzzy basis ``phi`` (rows sum to 1), shape ``(nv, n_rules)``.

        The exponents are shifted by their minimum per joint before ``exp``, so the largest
        membership of each row is 1 and the normalisation never divides by 0.
        """
        phi = np.empty_like(self.centres_q_)
        _basis_kernel(
            np.ascontiguousarray(q_d, dtype=float),
            np.ascontiguousarray(v_d, dtype=float),
            self.centres_q_,
            self.centres_v_,
            self._inv2wq,
            self._misc[0],
            phi,
        )
        return phi

    def step(
        self,
        q_d: NDArray[np.float64],
        v_d: NDArray[np.float64],
        e: NDArray[np.float64],
        e_dot: NDArray[np.float64],
        dt: float,
        update: bool = True,
    ) -> NDArray[np.float64]:
        """``tau_F`` [N m] (shape ``(nv,)``) for this cycle, then one step of the weights.

        The basis is evaluated every ``basis_every`` cycles and held in between. A cycle in
        which a joint's weights are reset (see the module docstring) adds 1 to ``resets_``.

        Args:
            q_d: Reference configuration [rad].
            v_d: Reference velocity [rad/s].
            e: Position tracking error ``q_d - q`` [rad].
            e_dot: Velocity tracking error ``v_d - v`` [rad/s].
            dt: Control period [s].
            update: Whether to adapt the weights this cycle.
        """
        if not self.cfg.enabled:
            return self._zeros
        refresh = self.advance(dt)
        tau = np.empty(self._zeros.shape[0])
        if adaptive_fuzzy_kernel(q_d, v_d, e, e_dot, refresh, update, *self.kernel_args, tau):
            self.resets_ += 1
        return tau

    def advance(self, dt: float) -> bool:
        """Count one cycle of period ``dt`` [s]; True when the basis is due this cycle.

        With :attr:`kernel_args` this is what a fused control loop needs to call
        ``adaptive_fuzzy_kernel`` itself (see ``HumanlikeController.inner_step``).
        """
        if dt != self._dt:
            self._dt = dt
            self._dt_gamma[:] = dt * self.gamma
            self._decay[:] = np.exp(-self._dt_gamma * self.cfg.sigma)
        self._count -= 1
        if self._count <= 0:
            self._count = self.cfg.basis_every
            return True
        return False

    @property
    def kernel_args(self) -> tuple:
        """The arrays of ``adaptive_fuzzy_kernel`` after ``(q_d, v_d, e, e_dot, refresh,
        update)`` and before ``tau``: ``(rules, joint, misc)``, the weights and basis updated in
        place.
        """
        return self._kargs
