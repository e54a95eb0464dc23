"""Closed-form inverse kinematics of a 7-DoF S-R-S arm, from a hand pose and a swivel angle.

The arm is described by its zero configuration only (product of exponentials): joint axes
``w_i`` [-] in the root frame, the shoulder centre S where axes 1-3 meet, the elbow centre E0 on
axis 4, the wrist centre W0 where axes 5-7 meet (axis 5 runs along the forearm), and the hand
pose H0. Then ``H(q) = exp(w1 q1) ... exp(w7 q7) H0`` and the solution is geometric:

1. wrist centre ``W = T * (H0^-1 W0)`` from the target hand pose T;
2. elbow angle q4 from ``|W - S|`` (Paden-Kahan subproblem 3, two signs);
3. elbow centre E on the swivel circle at angle psi (same convention as
   :func:`~humanlike.swivel.swivel_angle`);
4. shoulder rotation from the two vector pairs (E0 - S -> E - S, W0(q4) - S -> W - S), split into
   q1..q3 (subproblems 2 and 1, two branches);
5. wrist rotation ``R5 R6 R7 = (R1 R2 R3 R4)^T R_T R_H0^T`` split into q5..q7 (two branches).

Both shoulder branches give the same shoulder rotation, so the wrist depends on the elbow branch
only, and the cost ``|q - seed|^2`` separates: the nearest feasible branch is found from 2 + 2 x 2
decompositions rather than 8 full solutions. Each angle is mapped into its joint range where a
``2 pi`` shift allows. A near gimbal-lock (axes 1 and 3, or 5 and 7, aligned) has infinitely
many solutions: the first angle of the group then keeps its seed value.

The arithmetic is scalar Python on tuples: on 3-vectors NumPy's per-call overhead costs more
than the arithmetic itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import product
from typing import Any

import numpy as np
from numpy.typing import NDArray

from humanlike.exceptions import DegenerateGeometryError, JointLimitError, UnreachablePoseError

__all__ = ["SRSGeometry", "rotation_about", "solve_srs_ik", "srs_ik_branches"]

_GIMBAL_TOL = 1e-12
_TWO_PI = 2.0 * math.pi

Vec = tuple[float, ...]  # a 3-vector as plain floats


def rotation_about(w: NDArray[np.float64], theta: float) -> NDArray[np.float64]:
    """Rotation matrix of angle ``theta`` [rad] about the unit axis ``w`` (Rodrigues)."""
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = (float(a) for a in w)
    C = 1.0 - c
    return np.array(
        [
            [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
            [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
            [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
        ]
    )


# ---------------------------------------------------------------------- scalar 3-vector helpers
def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _rotv(w: Vec, theta: float, v: Vec) -> Vec:
    """V rotated by theta about the unit axis w (Rodrigues, vector form)."""
    c, s = math.cos(theta), math.sin(theta)
    w0, w1, w2 = w
    v0, v1, v2 = v
    k = (w0 * v0 + w1 * v1 + w2 * v2) * (1.0 - c)
    return (
        v0 * c + (w1 * v2 - w2 * v1) * s + w0 * k,
        v1 * c + (w2 * v0 - w0 * v2) * s + w1 * k,
        v2 * c + (w0 * v1 - w1 * v0) * s + w2 * k,
    )


def _matvec(M: tuple[float, ...], v: Vec) -> Vec:
    return (
        M[0] * v[0] + M[1] * v[1] + M[2] * v[2],
        M[3] * v[0] + M[4] * v[1] + M[5] * v[2],
        M[6] * v[0] + M[7] * v[1] + M[8] * v[2],
    )


def _sp1(w: Vec, p: Vec, q: Vec) -> float:
    """Paden-Kahan subproblem 1: the angle about unit axis w taking p to q."""
    w0, w1, w2 = w
    p0, p1, p2 = p
    q0, q1, q2 = q
    return math.atan2(
        w0 * (p1 * q2 - p2 * q1) + w1 * (p2 * q0 - p0 * q2) + w2 * (p0 * q1 - p1 * q0),
        p0 * q0 + p1 * q1 + p2 * q2 - (w0 * p0 + w1 * p1 + w2 * p2) * (w0 * q0 + w1 * q1 + w2 * q2),
    )


def _triad(a: Vec, b: Vec) -> tuple[Vec, Vec, Vec]:
    """Orthonormal frame (three column vectors) from two non-parallel vectors."""
    na = math.sqrt(_dot(a, a))
    e1 = (a[0] / na, a[1] / na, a[2] / na)
    n = _cross(a, b)
    nn = math.sqrt(_dot(n, n))
    if nn < 1e-12:
        raise DegenerateGeometryError(
            "elbow fully stretched or folded: the shoulder rotation is not determined"
        )
    e2 = (n[0] / nn, n[1] / nn, n[2] / nn)
    return e1, e2, _cross(e1, e2)


def _frame_product_t(F: tuple[Vec, Vec, Vec], G: tuple[Vec, Vec, Vec]) -> tuple[float, ...]:
    """Row-major F G^T for frames given as column triples."""
    (a0, a1, a2), (b0, b1, b2), (c0, c1, c2) = F
    (d0, d1, d2), (e0, e1, e2), (f0, f1, f2) = G
    return (
        a0 * d0 + b0 * e0 + c0 * f0, a0 * d1 + b0 * e1 + c0 * f1, a0 * d2 + b0 * e2 + c0 * f2,
        a1 * d0 + b1 * e0 + c1 * f0, a1 * d1 + b1 * e1 + c1 * f1, a1 * d2 + b1 * e2 + c1 * f2,
        a2 * d0 + b2 * e0 + c2 * f0, a2 * d1 + b2 * e1 + c2 * f1, a2 * d2 + b2 * e2 + c2 * f2,
    )  # fmt: skip


def _matmul_tn(A: tuple[float, ...], B: tuple[float, ...]) -> tuple[float, ...]:
    """Row-major A^T B."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        a0 * b0 + a3 * b3 + a6 * b6, a0 * b1 + a3 * b4 + a6 * b7, a0 * b2 + a3 * b5 + a6 * b8,
        a1 * b0 + a4 * b3 + a7 * b6, a1 * b1 + a4 * b4 + a7 * b7, a1 * b2 + a4 * b5 + a7 * b8,
        a2 * b0 + a5 * b3 + a8 * b6, a2 * b1 + a5 * b4 + a8 * b7, a2 * b2 + a5 * b5 + a8 * b8,
    )  # fmt: skip


def _rot_tuple(w: Vec, theta: float) -> tuple[float, ...]:
    c, s = math.cos(theta), math.sin(theta)
    x, y, z = w
    C = 1.0 - c
    return (
        c + x * x * C, x * y * C - z * s, x * z * C + y * s,
        y * x * C + z * s, c + y * y * C, y * z * C - x * s,
        z * x * C - y * s, z * y * C + x * s, c + z * z * C,
    )  # fmt: skip


def _matmul(A: tuple[float, ...], B: tuple[float, ...]) -> tuple[float, ...]:
    """Row-major A B."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8,
        a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8,
        a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8,
    )  # fmt: skip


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
    _c: dict[str, Any] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        # Constants of the solver, precomputed once as plain floats.
        w = [tuple(float(x) for x in a) for a in self.axes]
        S = tuple(float(x) for x in self.shoulder)
        E0 = tuple(float(x) for x in self.elbow0)
        W0 = tuple(float(x) for x in self.wrist0)
        u = tuple(W0[i] - E0[i] for i in range(3))
        v = tuple(S[i] - E0[i] for i in range(3))
        w4 = w[3]
        up = tuple(u[i] - w4[i] * _dot(w4, u) for i in range(3))
        vp = tuple(v[i] - w4[i] * _dot(w4, v) for i in range(3))
        c = {
            "w": w,
            "S": S,
            "u": u,
            "a0": tuple(E0[i] - S[i] for i in range(3)),
            "dz2": _dot(w4, tuple(u[i] - v[i] for i in range(3))) ** 2,
            "nu": math.sqrt(_dot(up, up)),
            "nv": math.sqrt(_dot(vp, vp)),
            "theta0": math.atan2(_dot(w4, _cross(up, vp)), _dot(up, vp)),
            "h": tuple(float(x) for x in self.wrist_in_hand),
            "H0t": tuple(float(x) for x in self.hand0_rot.T.ravel()),
            "L1": self.upper_arm,
            "L2": self.forearm,
            "ref": tuple(float(x) for x in self.reference),
            "lo": [float(x) for x in self.lower],
            "hi": [float(x) for x in self.upper],
            "x_sh": _unit_normal(w[2], w[0], w[1]),
            "x_wr": _unit_normal(w[6], w[4], w[5]),
        }
        object.__setattr__(self, "_c", c)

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


def _unit_normal(wc: Vec, wa: Vec, wb: Vec) -> Vec:
    x = _cross(wc, wa)
    if _dot(x, x) < 1e-12:
        x = _cross(wc, wb)
    n = math.sqrt(_dot(x, x))
    return (x[0] / n, x[1] / n, x[2] / n)


def _decompose(
    R: tuple[float, ...], wa: Vec, wb: Vec, wc: Vec, x: Vec, seed_a: float
) -> list[tuple[float, float, float]]:
    """All (a, b, c) with R = exp(wa a) exp(wb b) exp(wc c) (axes meeting at one point)."""
    q = _matvec(R, wc)
    wq = wa[0] * q[0] + wa[1] * q[1] + wa[2] * q[2]
    qa2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - wq * wq
    pairs: list[tuple[float, float]] = []
    if qa2 < _GIMBAL_TOL:  # wc maps onto +-wa: axes a and c aligned; keep a at its seed
        cv = _rotv(wa, -seed_a, q)
        pairs.append((seed_a, _sp1(wb, wc, cv)))
    else:
        k = wa[0] * wb[0] + wa[1] * wb[1] + wa[2] * wb[2]
        den = k * k - 1.0
        wbp = wb[0] * wc[0] + wb[1] * wc[1] + wb[2] * wc[2]
        alpha = (k * wbp - wq) / den
        beta = (k * wq - wbp) / den
        n0, n1, n2 = _cross(wa, wb)
        g2 = (1.0 - alpha * alpha - beta * beta - 2.0 * alpha * beta * k) / (
            n0 * n0 + n1 * n1 + n2 * n2
        )
        g = math.sqrt(g2) if g2 > 0.0 else 0.0
        base = (
            alpha * wa[0] + beta * wb[0],
            alpha * wa[1] + beta * wb[1],
            alpha * wa[2] + beta * wb[2],
        )
        for gam in (g, -g) if g > 0.0 else (0.0,):
            cv = (base[0] + gam * n0, base[1] + gam * n1, base[2] + gam * n2)
            pairs.append((_sp1(wa, cv, q), _sp1(wb, wc, cv)))
    y = _matvec(R, x)
    return [(a, b, _sp1(wc, x, _rotv(wb, -b, _rotv(wa, -a, y)))) for a, b in pairs]


def _into_range(t: float, lo: float, hi: float) -> float | None:
    """T shifted by 2 pi into [lo, hi] if possible, else None."""
    if t < lo - 1e-10:
        t += _TWO_PI
    elif t > hi + 1e-10:
        t -= _TWO_PI
    return t if lo - 1e-10 <= t <= hi + 1e-10 else None


def _best(sols, first: int, seed, lo, hi):
    """Nearest-to-seed member of sols within limits: (cost, angles) or None; plus a reason."""
    best, reason = None, ""
    for sol in sols:
        cost = 0.0
        angles = []
        for j, t in enumerate(sol):
            i = first + j
            tt = _into_range(t, lo[i], hi[i])
            if tt is None:
                reason = (
                    f"joint {i + 1} would be {math.degrees(t):.1f} deg, limits "
                    f"[{math.degrees(lo[i]):.1f}, {math.degrees(hi[i]):.1f}] deg"
                )
                break
            angles.append(tt)
            cost += (tt - seed[i]) ** 2
        else:
            if best is None or cost < best[0]:
                best = (cost, angles)
    return best, reason


def srs_ik_branches(
    geo: SRSGeometry, rot: NDArray[np.float64] | Vec, pos: NDArray[np.float64] | Vec, psi: float
) -> list[NDArray[np.float64]]:
    """Every IK branch (up to 8) for a hand pose and psi, ignoring joint limits."""
    return _solve(geo, rot, pos, psi, np.zeros(7), True)  # type: ignore[return-value]


def solve_srs_ik(
    geo: SRSGeometry,
    rot: NDArray[np.float64] | Vec,
    pos: NDArray[np.float64] | Vec,
    psi: float,
    seed: NDArray[np.float64],
) -> NDArray[np.float64]:
    """Solve the S-R-S IK; inputs are trusted (validated by ``SRSArm.ik``).

    Args:
        geo: The arm's zero-configuration geometry.
        rot: Target hand orientation, shape ``(3, 3)`` (or its 9 row-major floats).
        pos: Target hand position [m], shape ``(3,)`` (or a 3-tuple).
        psi: Swivel angle [rad].
        seed: Configuration [rad], shape ``(7,)``, that picks the branch.

    Returns:
        The joint configuration [rad], shape ``(7,)``.

    Raises:
        UnreachablePoseError: The wrist centre is out of the arm's reach.
        JointLimitError: No branch is within the joint limits.
        DegenerateGeometryError: The reference is parallel to the shoulder-wrist axis.
    """
    return _solve(geo, rot, pos, psi, seed, False)  # type: ignore[return-value]


def _solve(geo, rot, pos, psi, seed, all_solutions):
    c = geo._c
    w, S, h = c["w"], c["S"], c["h"]
    seed = seed.tolist() if isinstance(seed, np.ndarray) else seed
    Rt = tuple(rot.ravel().tolist()) if isinstance(rot, np.ndarray) else rot
    p = tuple(pos.tolist()) if isinstance(pos, np.ndarray) else pos
    Rh = _matvec(Rt, h)
    W = (p[0] + Rh[0], p[1] + Rh[1], p[2] + Rh[2])
    b_t = (W[0] - S[0], W[1] - S[1], W[2] - S[2])
    d2 = _dot(b_t, b_t)
    d = math.sqrt(d2)
    L1, L2 = c["L1"], c["L2"]
    nu, nv = c["nu"], c["nv"]
    cos_arg = (nu * nu + nv * nv - (d2 - c["dz2"])) / (2.0 * nu * nv)
    if not (-1.0 < cos_arg < 1.0):
        raise UnreachablePoseError(
            f"hand pose unreachable: the wrist centre is {d:.4f} m from the shoulder, expected "
            f"a distance in ({abs(L1 - L2):.4f}, {L1 + L2:.4f}) m (strictly, so the elbow bends)"
        )
    half = math.acos(cos_arg)
    # Elbow centre on the swivel circle.
    uu = (b_t[0] / d, b_t[1] / d, b_t[2] / d)
    ref = c["ref"]
    rv = _dot(ref, uu)
    e1 = (ref[0] - rv * uu[0], ref[1] - rv * uu[1], ref[2] - rv * uu[2])
    ne1 = math.sqrt(_dot(e1, e1))
    if ne1 < 1e-9:
        raise DegenerateGeometryError(
            "swivel angle undefined for this hand position: the reference vector is parallel to "
            "the shoulder-wrist axis"
        )
    e1 = (e1[0] / ne1, e1[1] / ne1, e1[2] / ne1)
    e2 = _cross(uu, e1)
    along = (L1 * L1 - L2 * L2 + d2) / (2.0 * d)
    radius = math.sqrt(max(L1 * L1 - along * along, 0.0))
    cp, sp = radius * math.cos(psi), radius * math.sin(psi)
    a_t = (
        along * uu[0] + cp * e1[0] + sp * e2[0],
        along * uu[1] + cp * e1[1] + sp * e2[1],
        along * uu[2] + cp * e1[2] + sp * e2[2],
    )
    F_t = _triad(a_t, b_t)
    a0, u = c["a0"], c["u"]
    R_hand = _matmul(Rt, c["H0t"])  # R_T R_H0^T
    lo, hi = c["lo"], c["hi"]
    everything = []
    best_q, best_cost, reason = None, math.inf, ""
    elbows = [c["theta0"] + half, c["theta0"] - half]
    if not all_solutions:  # nearest elbow branch first, so the other can often be skipped
        elbows = [_into_range(t, lo[3], hi[3]) for t in elbows]
        if elbows[0] is None and elbows[1] is None:
            reason = f"joint 4 (elbow) would leave [{math.degrees(lo[3]):.1f}, " + (
                f"{math.degrees(hi[3]):.1f}] deg"
            )
        elbows = sorted((t for t in elbows if t is not None), key=lambda t: abs(t - seed[3]))
    for q4 in elbows:
        cost4 = (q4 - seed[3]) ** 2
        if cost4 >= best_cost:
            break
        Ru = _rotv(w[3], q4, u)
        b0 = (a0[0] + Ru[0], a0[1] + Ru[1], a0[2] + Ru[2])
        R_sh = _frame_product_t(F_t, _triad(a0, b0))
        shoulder = _decompose(R_sh, w[0], w[1], w[2], c["x_sh"], seed[0])
        R_wr = _matmul_tn(_matmul(R_sh, _rot_tuple(w[3], q4)), R_hand)
        wrist = _decompose(R_wr, w[4], w[5], w[6], c["x_wr"], seed[4])
        if all_solutions:
            everything += [np.array([*s, q4, *wr]) for s, wr in product(shoulder, wrist)]
            continue
        bs, r1 = _best(shoulder, 0, seed, lo, hi)
        bw, r2 = _best(wrist, 4, seed, lo, hi)
        if bs is None or bw is None:
            reason = r1 or r2
            continue
        cost = bs[0] + bw[0] + cost4
        if cost < best_cost:
            best_cost = cost
            best_q = [*bs[1], q4, *bw[1]]
    if all_solutions:
        return everything
    if best_q is None:
        raise JointLimitError(
            f"no IK branch for this hand pose and psi={psi:.4f} rad is within the joint limits "
            f"(e.g. {reason}); try another swivel angle"
        )
    return np.array(best_q)
