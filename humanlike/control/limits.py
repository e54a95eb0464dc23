"""Joint position and velocity limits as a velocity box for the QP.

With ``q`` the reference configuration, ``k`` the position-limit gain [1/s] and ``m`` the margin
[rad], the box on the joint velocities ``v`` [rad/s] is::

    lb = max(-s v_max, k (q_min + m - q)),   ub = min(s v_max, k (q_max - m - q))

so that ``q + v dt`` approaches each limit at most exponentially and never crosses it (for
``k dt <= 1``: these functions use ``min(k, 1 / dt)``, and ``HumanlikeController`` refuses a
``position_gain`` or ``secondary_gain`` above ``1 / dt``, as it refuses a margin of half the
arm's smallest joint range or more). ``s`` scales the URDF velocity limits. In the control
loop the box is also intersected with ``v_prev +- a_max dt`` (an acceleration limit on the
reference, so that a jump of the target or of psi_hat cannot ask for an impulsive
``M(q) a_d``; from rest the first step's velocity is at most ``a_max dt`` per joint however far
the target is). Where ``q`` is already beyond a limit the box still contains the motion back
toward the range (``lb <= ub`` always).

**The stretched elbow.** Where the elbow joint can pass through the angle ``q_s`` at which the
arm is straight (the LWR4's joint 4 at 0, the Panda's joint 4 near -0.47 rad; found by
:func:`elbow_stretch`), the hard box also keeps that joint ``elbow_margin`` [rad] from ``q_s``
on the side it is on, with the same exponential rule (``lb >= k (q_s + m_e - q)`` above
``q_s``, ``ub <= k (q_s - m_e - q)`` below). Straight, the elbow is a singularity of the hand
and of psi; an arm driven through it (a target beyond reach) comes out on either elbow
branch, and on the other branch the same hand path can need a joint beyond its range. At
0.1 rad the LWR4 gives up 1 mm of its 0.79 m shoulder-wrist reach.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.control._bounds import check_fields, check_number

__all__ = ["LimitConfig", "VelocityBox", "VelocityBoxPair", "elbow_stretch", "velocity_box"]


@dataclass
class LimitConfig:
    """Limits of the velocity QP."""

    position_gain: float = 20.0  # k [1/s]: approach rate of a position limit
    position_margin: float = 0.03  # m [rad]: kept clear of every position limit
    velocity_scale: float = 0.9  # s [-]: fraction of the URDF velocity limit allowed
    secondary_margin: float = 0.5  # [rad] the tasks below the hand keep joints this far
    # from their limits (a joint-range level right after the hand task; 0 disables it)
    secondary_gain: float = 5.0  # [1/s] rate at which that level pushes a joint out of it
    acceleration_limit: float = 30.0  # [rad/s^2] |v - v_prev| <= a_max dt (0 disables)
    elbow_margin: float = 0.1  # [rad] the elbow joint kept this far from its stretched angle,
    # on the side it is on (the hard box; 0 disables; see the module docstring)

    def __post_init__(self) -> None:
        """Validate every field (also after ``dataclasses.replace``).

        Raises:
            InvalidInputError: A field out of its range, naming it
                (``Expected LimitConfig.velocity_scale in (0, 1] [-], got 1.5``).
        """
        check_fields(
            self,
            {
                "position_gain": lambda x, n: check_number(x, n, "[1/s]", low=0.0, strict=True),
                "position_margin": lambda x, n: check_number(x, n, "[rad]", low=0.0),
                "velocity_scale": lambda x, n: check_number(
                    x, n, "[-]", low=0.0, high=1.0, strict=True
                ),
                "secondary_margin": lambda x, n: check_number(x, n, "[rad]", low=0.0),
                "secondary_gain": lambda x, n: check_number(x, n, "[1/s]", low=0.0),
                "acceleration_limit": lambda x, n: check_number(x, n, "[rad/s^2]", low=0.0),
                "elbow_margin": lambda x, n: check_number(x, n, "[rad]", low=0.0),
            },
        )


def elbow_stretch(arm, margin: float = 0.0) -> tuple[int, float] | None:
    """The elbow joint of ``arm`` and the angle at which the arm is straight: ``(index, q_s)``.

    The elbow joint is the one joint whose angle alone changes the shoulder-wrist distance
    ``|W - S|`` at ``arm.home``; ``q_s`` [rad] maximises that distance (a grid over the joint's
    range, then SciPy's bounded scalar search, rounded to 1e-6 rad; 0 on the LWR4 and the human
    arm, -0.467 on the Panda). None where no single joint is the elbow, or where ``q_s`` is not
    more than ``margin`` [rad] inside the joint's range (the range limit then keeps the elbow on
    one side: the human arm, whose elbow stops at 0).
    """
    home = np.array(arm.home, dtype=float)
    lower, upper = np.asarray(arm.lower, float), np.asarray(arm.upper, float)

    def reach(j: int, x: float) -> float:
        q = home.copy()
        q[j] = x
        S, _, W = arm.centres(q)
        return float(np.linalg.norm(W - S))

    grids = {}
    for j in range(home.shape[0]):
        if not (np.isfinite(lower[j]) and np.isfinite(upper[j])):
            continue
        g = np.linspace(lower[j], upper[j], 41)
        d = np.array([reach(j, x) for x in g])
        if np.ptp(d) > 1e-9 * max(float(d.max()), 1.0):
            grids[j] = (g, d)
    if len(grids) != 1:
        return None
    ((j, (g, d)),) = grids.items()
    i = int(np.argmax(d))
    a, b = g[max(i - 1, 0)], g[min(i + 1, g.shape[0] - 1)]
    from scipy.optimize import minimize_scalar

    best = minimize_scalar(
        lambda x: -reach(j, x), bounds=(a, b), method="bounded", options={"xatol": 1e-9}
    )
    q_s = round(float(best.x), 6) + 0.0  # to the search's resolution [rad]; no -0.0
    if not lower[j] + margin < q_s < upper[j] - margin:
        return None
    return j, float(q_s)


class VelocityBox:
    """:func:`velocity_box` with the constant parts precomputed (the control-loop version).

    With ``secondary=True`` it uses ``secondary_margin`` and ``secondary_gain``: the tighter
    box that binds only the tasks below the hand (see ``TaskHierarchy.solve``). With
    ``elbow`` (``(index, q_s)`` of :func:`elbow_stretch`) and a positive ``elbow_margin`` the
    hard box also keeps that joint off its stretched angle (the module docstring).
    """

    def __init__(
        self,
        lower,
        upper,
        vmax,
        cfg: LimitConfig,
        dt: float,
        secondary: bool = False,
        elbow: tuple[int, float] | None = None,
    ) -> None:
        gain = cfg.secondary_gain if secondary else cfg.position_gain
        margin = cfg.secondary_margin if secondary else cfg.position_margin
        self.k = min(gain, 1.0 / dt)
        vm = cfg.velocity_scale * np.asarray(vmax, dtype=float)
        self.vm, self.neg_vm = vm, -vm
        self.lo = self.k * (np.asarray(lower, float) + margin)
        self.hi = self.k * (np.asarray(upper, float) - margin)
        self.dv = 0.0 if secondary else cfg.acceleration_limit * dt
        # (index, q_s, m_e) of the stretched-elbow bound; index -1: none
        self.elbow = (-1, 0.0, 0.0)
        if elbow is not None and not secondary and cfg.elbow_margin > 0.0:
            self.elbow = (int(elbow[0]), float(elbow[1]), float(cfg.elbow_margin))

    def __call__(
        self, q: NDArray[np.float64], v_prev: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(lb, ub)`` [rad/s] at ``q`` [rad].

        With ``v_prev`` (the previous velocity [rad/s]) and a positive ``acceleration_limit``,
        the box is also intersected with ``v_prev +- a_max dt``, joint by joint wherever that
        intersection is not empty (the position and velocity limits win otherwise).
        """
        kq = self.k * q
        lb = np.maximum(self.neg_vm, self.lo - kq)
        lb = np.minimum(lb, self.vm)
        ub = np.maximum(np.minimum(self.vm, self.hi - kq), lb)
        e, q_s, m_e = self.elbow
        if e >= 0:
            lb[e], ub[e] = _elbow_bounds(q[e], lb[e], ub[e], q_s, m_e, self.k, self.vm[e])
        if v_prev is None or self.dv <= 0.0:
            return lb, ub
        la = np.maximum(lb, v_prev - self.dv)
        ua = np.minimum(ub, v_prev + self.dv)
        ok = la <= ua
        if all(ok.tolist()):  # cheaper than ndarray.all() on 7 entries
            return la, ua
        return np.where(ok, la, lb), np.where(ok, ua, ub)


def velocity_box(
    q: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    vmax: NDArray[np.float64],
    cfg: LimitConfig,
    dt: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Velocity bounds ``(lb, ub)`` [rad/s], each shape ``(nv,)``, see the module docstring."""
    k = min(cfg.position_gain, 1.0 / dt)
    vm = cfg.velocity_scale * vmax
    lb = np.maximum(-vm, k * (lower + cfg.position_margin - q))
    ub = np.minimum(vm, k * (upper - cfg.position_margin - q))
    lb = np.minimum(lb, vm)
    ub = np.maximum(ub, lb)
    return lb, ub


class VelocityBoxPair:
    """Two :class:`VelocityBox` es (the hard box and the joint-range level's box) in one pass.

    The same bounds as calling both, computed in one compiled pass.

    Args:
        hard: The box of every level (with the acceleration limit).
        soft: The tighter box of the levels below the hand (``secondary=True``).
    """

    def __init__(self, hard: VelocityBox, soft: VelocityBox) -> None:
        self.hard, self.soft = hard, soft
        # the boxes' constants copied into one array each (fewer kernel arguments per cycle:
        # each array argument costs dispatch time); the boxes are not read again
        self._rows = np.ascontiguousarray(
            np.vstack([hard.lo, hard.hi, hard.vm, soft.lo, soft.hi, soft.vm]), dtype=np.float64
        )
        e, q_s, m_e = hard.elbow
        self._gains = np.array([hard.k, hard.dv, soft.k, e, q_s, m_e], dtype=np.float64)
        self._use_dv = hard.dv > 0.0

    def __call__(
        self, q: NDArray[np.float64], v_prev: NDArray[np.float64] | None = None
    ) -> tuple[NDArray[np.float64], ...]:
        """``(lb, ub, soft_lb, soft_ub)`` [rad/s] at ``q`` [rad], each shape ``(nv,)``."""
        out = np.empty((4, q.shape[0]))
        self.write(q, v_prev, out)
        return out[0], out[1], out[2], out[3]

    def write(
        self, q: NDArray[np.float64], v_prev: NDArray[np.float64] | None, out: NDArray[np.float64]
    ) -> None:
        """:meth:`__call__` into the rows of a caller's buffer ``out``, shape ``(4, nv)`` (the
        control loop's path).
        """
        if v_prev is None:
            _box_pair_kernel(q, q, False, self._rows, self._gains, out)
        else:
            _box_pair_kernel(q, v_prev, self._use_dv, self._rows, self._gains, out)


@kernel
def _elbow_bounds(q_e, lo_e, hi_e, q_s, m_e, k, vm_e):
    """The elbow joint's ``(lb, ub)`` [rad/s] tightened to keep ``q_e`` [rad] ``m_e`` from
    ``q_s`` on its side (``q_e >= q_s``: above), within ``+-vm_e``, ``lb <= ub``.
    """
    if q_e >= q_s:
        lo_e = max(lo_e, min(k * (q_s + m_e - q_e), vm_e))
        hi_e = max(hi_e, lo_e)
    else:
        hi_e = min(hi_e, max(k * (q_s - m_e - q_e), -vm_e))
        lo_e = min(lo_e, hi_e)
    return lo_e, hi_e


@kernel
def _box_pair_kernel(q, v_prev, use_prev, rows, gains, out):
    """Both boxes of :class:`VelocityBoxPair` into the rows of ``out`` (4, nv); ``rows`` holds
    ``lo, hi, vm`` of the hard box then of the soft one, ``gains`` ``(k, dv, k2, e, q_s,
    m_e)`` (``e``: the elbow joint of the hard box's stretched-elbow bound, -1 for none).
    """
    lo, hi, vm = rows[0], rows[1], rows[2]
    lo2, hi2, vm2 = rows[3], rows[4], rows[5]
    k, dv, k2 = gains[0], gains[1], gains[2]
    e, q_s, m_e = int(gains[3]), gains[4], gains[5]
    for i in range(q.shape[0]):
        lo_i = min(max(-vm[i], lo[i] - k * q[i]), vm[i])
        hi_i = max(min(vm[i], hi[i] - k * q[i]), lo_i)
        if i == e:
            lo_i, hi_i = _elbow_bounds(q[i], lo_i, hi_i, q_s, m_e, k, vm[i])
        if use_prev:
            # intersect with v_prev +- dv where that is not empty
            la = max(lo_i, v_prev[i] - dv)
            ua = min(hi_i, v_prev[i] + dv)
            if la <= ua:
                lo_i, hi_i = la, ua
        out[0, i] = lo_i
        out[1, i] = hi_i
        s_lo = min(max(-vm2[i], lo2[i] - k2 * q[i]), vm2[i])
        out[2, i] = s_lo
        out[3, i] = max(min(vm2[i], hi2[i] - k2 * q[i]), s_lo)
