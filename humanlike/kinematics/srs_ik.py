"""Closed-form inverse kinematics of a 7-DoF S-R-S arm, from a hand pose and a swivel angle.

The arm is described by its zero configuration only (product of exponentials): joint axes
``w_i`` [-] in the root frame, the shoulder centre S where axes 1-3 meet, the elbow centre E0 on
axis 4, the wrist centre W0 where axes 5-7 meet (axis 5 runs along the forearm), and the hand
pose H0. Then ``H(q) = exp(w1 q1) ... exp(w7 q7) H0`` and the solution is geometric:

1. wrist centre ``W = T * (H0^-1 W0)`` from the target hand pose T;
2. elbow angle q4 from ``|W - S|`` (Paden-Kahan subproblem 3, two signs);
3. elbow centre E on the swivel circle at angle psi (:func:`~humanlike.swivel.elbow_on_circle`);
4. shoulder rotation from the two vector pairs (E0 - S -> E - S, W0(q4) - S -> W - S), split into
   q1..q3 (subproblems 2 and 1, two branches);
5. wrist rotation ``R5 R6 R7 = (R1 R2 R3 R4)^T R_T R_H0^T`` split into q5..q7 (two branches).

Up to 8 branches; each angle is mapped into the joint range where possible, and the branch
within limits that is nearest the seed is returned. A near gimbal-lock (axes 1 and 3, or 5 and
7, aligned) has infinitely many solutions: the first angle then keeps its seed value.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from humanlike.exceptions import DegenerateGeometryError, JointLimitError, UnreachablePoseError

__all__ = ["SRSGeometry", "solve_srs_ik", "rotation_about"]

_GIMBAL_TOL = 1e-9


def rotation_about(w: NDArray[np.float64], theta: float) -> NDArray[np.float64]:
    """Rotation matrix of angle ``theta`` [rad] about the unit axis ``w`` (Rodrigues)."""
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = w
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


def _sp1(w, p, q) -> tuple[float, float]:
    """Angle about unit axis w taking p to q (their components normal to w); and their size."""
    pw = p - w * (w @ p)
    qw = q - w * (w @ q)
    size = math.sqrt((pw @ pw) * (qw @ qw))
    return math.atan2(w @ np.cross(pw, qw), pw @ qw), size


@dataclass(frozen=True)
class SRSGeometry:
    """Zero-configuration geometry of an S-R-S arm, in its root frame (see module docstring).

    Attributes:
        axes: Joint axes at q = 0 [-], shape ``(7, 3)``, unit vectors.
        shoulder: Shoulder centre S [m], shape ``(3,)``.
        elbow0: Elbow centre at q = 0 [m], shape ``(3,)``.
        wrist0: Wrist centre at q = 0 [m], shape ``(3,)``.
        hand0_rot: Hand orientation at q = 0, shape ``(3, 3)``.
        hand0_pos: Hand position at q = 0 [m], shape ``(3,)``.
        lower: Joint lower limits [rad], shape ``(7,)``.
        upper: Joint upper limits [rad], shape ``(7,)``.
        reference: Swivel reference vector (unit), shape ``(3,)``.
    """

    axes: NDArray[np.float64]
    shoulder: NDArray[np.float64]
    elbow0: NDArray[np.float64]
    wrist0: NDArray[np.float64]
    hand0_rot: NDArray[np.float64]
    hand0_pos: NDArray[np.float64]
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]
    reference: NDArray[np.float64]

    @property
    def upper_arm(self) -> float:
        """|E - S| [m]."""
        return float(np.linalg.norm(self.elbow0 - self.shoulder))

    @property
    def forearm(self) -> float:
        """|W - E| [m]."""
        return float(np.linalg.norm(self.wrist0 - self.elbow0))

    @property
    def wrist_in_hand(self) -> NDArray[np.float64]:
        """Wrist centre in the hand frame [m], shape ``(3,)`` (constant)."""
        return self.hand0_rot.T @ (self.wrist0 - self.hand0_pos)


def _decompose(R, wa, wb, wc, seed_a) -> list[tuple[float, float, float]]:
    """All (a, b, c) with R = exp(wa a) exp(wb b) exp(wc c) (axes intersect at one point)."""
    p = wc
    q = R @ wc
    sols = []
    qa = q - wa * (wa @ q)
    if qa @ qa < _GIMBAL_TOL:  # wc maps onto +-wa: axes a and c aligned, keep a at its seed
        Ra = rotation_about(wa, seed_a)
        c_vec = Ra.T @ q
        b, _ = _sp1(wb, p, c_vec)
        pairs = [(seed_a, b)]
    else:
        k = wa @ wb
        den = k * k - 1.0
        alpha = (k * (wb @ p) - wa @ q) / den
        beta = (k * (wa @ q) - wb @ p) / den
        axb = np.cross(wa, wb)
        g2 = ((p @ p) - alpha * alpha - beta * beta - 2.0 * alpha * beta * k) / (axb @ axb)
        g = math.sqrt(g2) if g2 > 0.0 else 0.0
        pairs = []
        for gam in (g, -g) if g > 0.0 else (0.0,):
            c_vec = alpha * wa + beta * wb + gam * axb
            b, _ = _sp1(wb, p, c_vec)
            a, _ = _sp1(wa, c_vec, q)
            pairs.append((a, b))
    # Third angle from the remainder, using a vector normal to wc.
    x = np.cross(wc, wa)
    if x @ x < 1e-12:
        x = np.cross(wc, wb)
    x /= np.linalg.norm(x)
    for a, b in pairs:
        M = (rotation_about(wa, a) @ rotation_about(wb, b)).T @ R
        c, _ = _sp1(wc, x, M @ x)
        sols.append((a, b, c))
    return sols


def _into_range(theta: float, lo: float, hi: float, seed: float) -> float | None:
    """The representative theta + 2 pi k within [lo, hi] nearest to seed, or None."""
    best = None
    for k in (-1, 0, 1):
        t = theta + 2.0 * math.pi * k
        if lo - 1e-10 <= t <= hi + 1e-10 and (best is None or abs(t - seed) < abs(best - seed)):
            best = t
    return best


def solve_srs_ik(
    geo: SRSGeometry,
    rot: NDArray[np.float64],
    pos: NDArray[np.float64],
    psi: float,
    seed: NDArray[np.float64],
    all_solutions: bool = False,
) -> NDArray[np.float64] | list[NDArray[np.float64]]:
    """Solve the S-R-S IK; inputs are trusted (validated by ``SRSArm.ik``).

    Args:
        geo: The arm's zero-configuration geometry.
        rot: Target hand orientation, shape ``(3, 3)``.
        pos: Target hand position [m], shape ``(3,)``.
        psi: Swivel angle [rad].
        seed: Configuration [rad], shape ``(7,)``, that picks the branch.
        all_solutions: Return every branch (within limits or not, unwrapped) instead.

    Returns:
        The joint configuration [rad], shape ``(7,)``, or the list of all branches.

    Raises:
        UnreachablePoseError: The wrist centre is out of the arm's reach.
        JointLimitError: No branch is within the joint limits.
    """
    from humanlike.swivel.geometry import elbow_on_circle

    ax = geo.axes
    S = geo.shoulder
    W = pos + rot @ geo.wrist_in_hand
    d = float(np.linalg.norm(W - S))
    L1, L2 = geo.upper_arm, geo.forearm
    # Subproblem 3: |S - (E0 + R4 (W0 - E0))| = d.
    w4 = ax[3]
    u = geo.wrist0 - geo.elbow0
    v = S - geo.elbow0
    up = u - w4 * (w4 @ u)
    vp = v - w4 * (w4 @ v)
    dz = w4 @ (u - v)
    d_perp2 = d * d - dz * dz
    nu, nv = math.sqrt(up @ up), math.sqrt(vp @ vp)
    cos_arg = (nu * nu + nv * nv - d_perp2) / (2.0 * nu * nv)
    if not (-1.0 < cos_arg < 1.0):
        raise UnreachablePoseError(
            f"hand pose unreachable: the wrist centre is {d:.4f} m from the shoulder, expected "
            f"a distance in ({abs(L1 - L2):.4f}, {L1 + L2:.4f}) m (strictly, so the elbow bends)"
        )
    theta0 = math.atan2(w4 @ np.cross(up, vp), up @ vp)
    half = math.acos(cos_arg)
    try:
        E = elbow_on_circle(S, W, L1, L2, psi, geo.reference)
    except DegenerateGeometryError as exc:
        raise DegenerateGeometryError(
            f"{exc}: the swivel angle is undefined for this hand position"
        ) from exc
    a_tgt = E - S
    b_tgt = W - S
    F_tgt = _triad(a_tgt, b_tgt)
    a0 = geo.elbow0 - S
    R_hand_rest = rot @ geo.hand0_rot.T
    branches: list[NDArray[np.float64]] = []
    for q4 in (theta0 + half, theta0 - half):
        R4 = rotation_about(w4, q4)
        b0 = geo.elbow0 + R4 @ u - S
        R_sh = F_tgt @ _triad(a0, b0).T
        for q1, q2, q3 in _decompose(R_sh, ax[0], ax[1], ax[2], seed[0]):
            R_wr = (R_sh @ R4).T @ R_hand_rest
            for q5, q6, q7 in _decompose(R_wr, ax[4], ax[5], ax[6], seed[4]):
                branches.append(np.array([q1, q2, q3, q4, q5, q6, q7]))
    if all_solutions:
        return branches
    best, best_cost, worst_msg = None, math.inf, ""
    for br in branches:
        q = np.empty(7)
        ok = True
        for i in range(7):
            t = _into_range(br[i], geo.lower[i], geo.upper[i], seed[i])
            if t is None:
                ok = False
                worst_msg = (
                    f"joint {i + 1} would be {math.degrees(br[i]):.1f} deg, limits "
                    f"[{math.degrees(geo.lower[i]):.1f}, {math.degrees(geo.upper[i]):.1f}] deg"
                )
                break
            q[i] = t
        if not ok:
            continue
        cost = float(np.sum((q - seed) ** 2))
        if cost < best_cost:
            best, best_cost = q, cost
    if best is None:
        raise JointLimitError(
            f"no IK branch for this hand pose and psi={psi:.4f} rad is within the joint limits "
            f"({len(branches)} branches tried; e.g. {worst_msg}); try another swivel angle"
        )
    return best


def _triad(a, b) -> NDArray[np.float64]:
    """Orthonormal frame (columns) from two non-parallel vectors: a, the normal, their cross."""
    e1 = a / math.sqrt(a @ a)
    n = np.cross(a, b)
    nn = math.sqrt(n @ n)
    if nn < 1e-12:
        raise DegenerateGeometryError(
            "elbow fully stretched or folded: the shoulder rotation is not determined"
        )
    e2 = n / nn
    return np.column_stack((e1, e2, np.cross(e1, e2)))
