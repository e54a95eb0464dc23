"""The strict task hierarchy (lexicographic QP) and its weighted alternative.

The hierarchy (:class:`TaskHierarchy`) solves one QP per priority level. Level 0 is solved over
the full joint velocity ``v`` with the box ``lb <= v <= ub``. A lower level k is solved over
``z`` in ``v = v_{k-1} + N_{k-1} z``, ``N_{k-1}`` an orthonormal basis of the null space of every
higher-level Jacobian stacked, subject to ``lb - v_{k-1} <= N_{k-1} z <= ub - v_{k-1}``. The
higher levels' task velocities ``J v`` are therefore *exactly* those they had alone (strict
priority), and the limits hold at every level. With daqp the whole hierarchy is one call of its
hierarchical mode instead (:class:`TaskHierarchy`, ``native_hierarchy``), with the rows of each
level rotated to equal norms so that daqp's row normalisation keeps the task costs. The QP
backends are in :mod:`humanlike.control.solvers`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.control.kinematics import ArmState
from humanlike.control.solvers import DEFAULT_SOLVER, DaqpBackend, QPBackend, make_backend
from humanlike.control.tasks.task import Task
from humanlike.exceptions import InvalidInputError

__all__ = ["TaskHierarchy", "HierarchyResult"]

log = logging.getLogger(__name__)

_DAQP_EQUALITY = 5  # daqp's sense flag of an equality row (blower ignored)
_new_tuple = tuple.__new__  # builds a NamedTuple from a full tuple of its fields


@kernel
def _fill_bounds(bu, bl, lb, ub, soft_lb, soft_ub, soft_row):
    """Box into ``bu[:n]``/``bl[:n]``; the joint-range level's bounds at ``soft_row`` (if >= 0)."""
    n = lb.shape[0]
    for i in range(n):
        bu[i] = ub[i]
        bl[i] = lb[i]
    if soft_row >= 0:
        for i in range(n):
            bu[soft_row + i] = soft_ub[i]
            bl[soft_row + i] = soft_lb[i]


@kernel
def _equalise_rows(A, b, r0, r1, d, b0=0):
    """Rotate rows ``r0:r1`` of ``(A, b)`` in place until every row has the same norm.

    A sequence of at most ``m - 1`` Givens rotations (the constructive Schur-Horn step): the
    shortest remaining row is rotated with the longest until its squared norm is the mean,
    which the others keep. An orthogonal change of the rows, so ``||A x - b||`` is unchanged for
    every ``x``; daqp's hierarchical mode scales each row to unit norm, which with equal norms
    scales the whole level by one factor and leaves its least-squares minimisers unchanged.
    ``d`` is a work buffer of at least ``r1 - r0`` entries (the squared row norms; a row
    already at the mean is marked -1); row ``r`` of ``A`` goes with ``b[b0 + r]``.
    """
    m = r1 - r0
    if m < 2:
        return
    n = A.shape[1]
    tot = 0.0
    for i in range(m):
        acc = 0.0
        for c in range(n):
            acc += A[r0 + i, c] * A[r0 + i, c]
        d[i] = acc
        tot += acc
    mu = tot / m
    if not mu > 0.0:
        return
    for _ in range(m - 1):
        i = -1
        j = -1
        for k in range(m):
            if d[k] >= 0.0:
                if i < 0 or d[k] < d[i]:
                    i = k
                if j < 0 or d[k] > d[j]:
                    j = k
        if d[j] - d[i] <= 1e-13 * mu:
            return
        g = 0.0
        for c in range(n):
            g += A[r0 + i, c] * A[r0 + j, c]
        # tan(theta) solves (d_j - mu) t^2 + 2 g t + (d_i - mu) = 0 (real: d_i <= mu <= d_j)
        a2 = d[j] - mu
        a1 = 2.0 * g
        a0 = d[i] - mu
        disc = math.sqrt(max(a1 * a1 - 4.0 * a2 * a0, 0.0))
        qq = -0.5 * (a1 + disc) if a1 >= 0.0 else -0.5 * (a1 - disc)
        t = a0 / qq if qq != 0.0 else 0.0
        cs = 1.0 / math.sqrt(1.0 + t * t)
        sn = t * cs
        for c in range(n):
            ai = A[r0 + i, c]
            aj = A[r0 + j, c]
            A[r0 + i, c] = cs * ai + sn * aj
            A[r0 + j, c] = cs * aj - sn * ai
        bi = b[b0 + r0 + i]
        bj = b[b0 + r0 + j]
        b[b0 + r0 + i] = cs * bi + sn * bj
        b[b0 + r0 + j] = cs * bj - sn * bi
        d[j] = d[i] + d[j] - mu
        d[i] = -1.0  # done: at the mean


# layout of the int array ``meta`` of a cached daqp layout (see TaskHierarchy._daqp_layout):
# n, m rows, joint-range row (-1: none), number of task levels, then the offsets in the float
# workspace W of A, A_raw, bu, bl, b_raw, the work buffer and the residuals, then per task
# level (level index, row0, row1)
_META = 11


@kernel
def _levels_to_daqp(W, meta, lb, ub, soft_lb, soft_ub):
    """Fill daqp's buffers of one cycle (views into the workspace ``W``, see ``_META``).

    The bounds (:func:`_fill_bounds`), then each task level's rows copied from the tasks'
    buffers ``A_raw``/``b_raw`` into ``A`` and ``bu`` (after the box) and equalised
    (:func:`_equalise_rows`). One compiled call with few arguments: each array argument costs
    dispatch time.
    """
    n = meta[0]
    m = meta[1]
    A = W[meta[4] : meta[4] + m * n].reshape((m, n))
    A_raw = W[meta[5] : meta[5] + m * n].reshape((m, n))
    bu = W[meta[6] : meta[6] + n + m]
    bl = W[meta[7] : meta[7] + n + m]
    b_raw = W[meta[8] : meta[8] + m]
    d = W[meta[9] : meta[9] + m]
    _fill_bounds(bu, bl, lb, ub, soft_lb, soft_ub, meta[2])
    for k in range(meta[3]):
        r0 = meta[_META + 3 * k + 1]
        r1 = meta[_META + 3 * k + 2]
        for r in range(r0, r1):
            for c in range(n):
                A[r, c] = A_raw[r, c]
            bu[n + r] = b_raw[r]
        _equalise_rows(A, bu, r0, r1, d, n)


@kernel
def _level_residuals(A, b, x, level_rows, out):
    """``out[k] = ||A[r0:r1] x - b[r0:r1]||`` for each row ``(k, r0, r1)`` of ``level_rows``."""
    for k in range(level_rows.shape[0]):
        acc = 0.0
        for r in range(level_rows[k, 1], level_rows[k, 2]):
            e = -b[r]
            for c in range(x.shape[0]):
                e += A[r, c] * x[c]
            acc += e * e
        out[level_rows[k, 0]] = math.sqrt(acc)


@kernel
def _clip_finite(x, lb, ub):
    """Clip ``x`` into ``[lb, ub]`` in place; False (x untouched) if an entry is not finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    for i in range(x.shape[0]):
        x[i] = min(max(x[i], lb[i]), ub[i])
    return True


PIN_TOL = 1e-7
"""[rad/s] joint-range violation above which a joint counts as violating (:func:`_pin_violated`);
above daqp's own feasibility tolerance on these rows (about 1e-9 rad/s here)."""
ON_BOUND_TOL = 1e-6
"""[rad/s] distance within which a joint counts as on its hard bound (:func:`_pin_violated`;
daqp's default primal tolerance)."""


@kernel
def _pin_violated(x, bu, bl, soft_lb, soft_ub, soft_row):
    """Pin the joints that violate the joint-range box at ``x`` on a hard bound; returns how
    many.

    For each joint beyond its joint-range bound by more than ``PIN_TOL`` and within
    ``ON_BOUND_TOL`` of its hard bound on the same side, its hard bounds (``bu[i]``, ``bl[i]``)
    become ``x_i`` (clipped into them) and its joint-range row (at ``soft_row + i``) is widened
    1 rad/s beyond the hard box, so that it cannot be active. See
    ``TaskHierarchy._solve_daqp_hqp`` for why this leaves the problem unchanged.
    """
    n = x.shape[0]
    count = 0
    for i in range(n):
        xi = x[i]
        lo, hi = bl[i], bu[i]
        low = xi < soft_lb[i] - PIN_TOL and xi <= lo + ON_BOUND_TOL  # below, on the hard bound
        high = xi > soft_ub[i] + PIN_TOL and xi >= hi - ON_BOUND_TOL
        if low or high:
            xi = min(max(xi, lo), hi)
            bu[i] = xi
            bl[i] = xi
            bu[soft_row + i] = hi + 1.0
            bl[soft_row + i] = lo - 1.0
            count += 1
    return count


@kernel
def _finish_daqp(x, W, meta, residuals, pin):
    """After daqp's solve: 0 if ``x`` is not finite; 2 if ``pin`` and :func:`_pin_violated`
    pinned a joint (the joint-range box is read from its rows in ``bu``/``bl``; solve again);
    else 1, with ``x`` clipped into the box (:func:`_clip_finite`, the box is
    ``bl[:n]``/``bu[:n]`` of ``W``) and (if ``residuals``) the task levels' residuals in ``W``'s
    residual slots (:func:`_level_residuals`).
    """
    n = meta[0]
    m = meta[1]
    bu = W[meta[6] : meta[6] + n + m]
    bl = W[meta[7] : meta[7] + n + m]
    s = meta[2]
    if pin and s >= 0 and _pin_violated(x, bu, bl, bl[s : s + n], bu[s : s + n], s) > 0:
        return 2
    if not _clip_finite(x, bl[:n], bu[:n]):
        return 0
    if residuals:
        A_raw = W[meta[5] : meta[5] + m * n].reshape((m, n))
        rows = meta[_META : _META + 3 * meta[3]].reshape((meta[3], 3))
        _level_residuals(A_raw, W[meta[8] : meta[8] + m], x, rows, W[meta[10] :])
    return 1


@kernel
def _smin_bound_kernel(A, exact_below):
    """:meth:`TaskHierarchy._smin_bound` in one compiled call (the Gram matrix, its
    determinant and, below ``exact_below``, its smallest eigenvalue).
    """
    m = A.shape[0]
    G = A @ A.T
    if m == 1:
        return math.sqrt(max(G[0, 0], 0.0))
    fro2 = 0.0
    for i in range(m):
        fro2 += G[i, i]
    if fro2 <= 0.0:
        return 0.0
    det = np.linalg.det(G)
    bound = math.sqrt(max(det, 0.0)) / (fro2 / (m - 1)) ** (0.5 * (m - 1))
    if bound > exact_below:
        return bound
    return math.sqrt(max(np.linalg.eigvalsh(G)[0], 0.0))


class HierarchyResult(NamedTuple):
    """Outcome of one hierarchy solve.

    Attributes:
        v: Joint velocities [rad/s], shape ``(nv,)``; always finite and within the box.
        qp_failed: Whether any level's QP failed (the cycle then fell back, see
            :meth:`TaskHierarchy.solve`).
        residuals: Weighted residual norm ``||sqrt(W)(J v - b)||`` of each task level at ``v``,
            one entry per entry of :attr:`TaskHierarchy.levels` (NaN for a level without an
            active task; the joint-range level is not counted); empty when
            ``TaskHierarchy.compute_residuals`` is off.
        min_singular: Smallest singular value of the weighted level-0 Jacobian (its ``m``-th
            largest for ``m <= nv`` rows) [-], or a lower bound on it (>= 0.02) where the arm
            is far from singular; small near a singularity. NaN on the cycles where
            ``TaskHierarchy.compute_conditioning`` is off.
    """

    v: NDArray[np.float64]
    qp_failed: bool
    residuals: tuple[float, ...]
    min_singular: float = float("nan")


class TaskHierarchy:
    """Tasks in priority levels, solved as a lexicographic sequence of QPs (or weighted).

    The problem (``priority="strict"``): level k minimises its cost-weighted least squares
    ``||sqrt(W_k)(J_k v - b_k)||^2`` (the tasks of one level stacked, each row weighted by its
    task's ``cost``) subject to the hard box ``lb <= v <= ub`` and to every level above keeping
    its optimum; the optional joint-range level right after level 0 minimises
    ``dist(v, [soft_lb, soft_ub])^2`` (see :meth:`solve`). Both implementations return that
    solution: ``tests/test_qp_reference.py`` checks every backend and mode against a dense
    reference (``scipy.optimize.lsq_linear`` level by level) on random problems with a binding
    box, unequal costs and rank-deficient levels: each level's objective within 1e-6 of the
    reference's, relative to ``1 + f_ref`` (measured: 1.2e-9 for daqp's hierarchical mode,
    1.4e-8 level by level, 1.5e-7 through ``qpsolvers:daqp``), and on the two degenerate
    ``range`` problems of ``benchmarks/qp_solvers.py`` where a joint sits on its hard bound
    while violating the joint-range bound, which daqp's hierarchical mode alone misses (the
    second, pinned solve of :meth:`_solve_daqp_hqp`).

    Args:
        levels: ``levels[0]`` holds the highest-priority tasks (tasks of one level are weighted
            by their ``cost``).
        solver: Backend name or instance (default :data:`DEFAULT_SOLVER`).
        priority: ``"strict"`` (lexicographic, default) or ``"weighted"`` (one QP, every task
            weighted by its cost and by ``level_weights``, the joint-range level not used).
        damping: Tikhonov regularisation ``damping * ||v||^2`` (level 0) or ``||z||^2`` (lower
            levels) [-] of the level-by-level method, keeps every QP strictly convex near
            singularities; daqp's hierarchical mode uses it as a last level
            ``damping * v = 0`` instead.
        rank_tolerance: Relative singular-value threshold [-] below which a direction of the
            stacked Jacobian counts as part of the null space.
        level_weights: Multipliers of the levels in ``"weighted"`` mode.
        native_hierarchy: With daqp, solve all levels in one call of daqp's hierarchical mode
            (each level a block of soft rows, ``break_points`` between the blocks, the box
            hard, a last level ``damping * v = 0`` that picks the smallest velocity among the
            remaining optima). daqp scales every soft row to unit norm, which alone would weight
            each row by ``1 / |row|^2`` and cancel the task costs; the rows of each level are
            therefore first rotated to equal norms (:func:`_equalise_rows`, an orthogonal
            change that leaves the level's least squares unchanged). About 2x faster than the
            level-by-level method with daqp (docs/control.md, "QP solvers"); if daqp reports a
            failure the level-by-level method runs instead.
    """

    def __init__(
        self,
        levels: Sequence[Sequence[Task]],
        solver: str | QPBackend = DEFAULT_SOLVER,
        priority: str = "strict",
        damping: float = 1e-6,
        rank_tolerance: float = 1e-3,
        level_weights: Sequence[float] | None = None,
        native_hierarchy: bool = True,
    ) -> None:
        if priority not in ("strict", "weighted"):
            raise InvalidInputError(f"Expected priority 'strict' or 'weighted', got {priority!r}")
        self.levels = levels
        self.backend = make_backend(solver)
        self.priority = priority
        self.damping = float(damping)
        self.rank_tolerance = float(rank_tolerance)
        if level_weights is None:
            level_weights = [10.0 ** (-2 * k) for k in range(len(self.levels))]
        self.level_weights = list(level_weights)
        self._damp: dict[int, NDArray[np.float64]] = {}
        self._eye: dict[int, NDArray[np.float64]] = {}
        self.compute_residuals = True
        self.compute_conditioning = True  # min_singular of level 0 (the "singular" flag)
        self.exact_below = 0.02  # below this bound on s_min, level 0 uses the exact eigh path
        # [rad/s] the lower levels' QPs see the box widened by this much (their result is then
        # clipped into the box): where a level starts on a degenerate vertex (more bounds
        # active than null-space directions) the exact box made ProxQP and OSQP stall and
        # quadprog report "inconsistent constraints" in tests/test_qp_reference.py
        self.bound_slack = 1e-9
        # daqp solves the whole lexicographic problem natively (break points between levels)
        self._native = bool(native_hierarchy) and isinstance(self.backend, DaqpBackend)
        # daqp's solve for the native hierarchy (only used when the backend is daqp)
        backend = self.backend
        self._daqp_solve: Any = backend._daqp.solve if isinstance(backend, DaqpBackend) else None
        self.native_failures = 0
        self.pinned_solves = 0  # daqp solves repeated with violating joints pinned (see solve)
        # two caches, one per key scheme (a shared dict could confuse (True, 7, True) with
        # (1, 7, 1), which compare equal): the in-place buffers per activity pattern
        # ``(soft, nv, *task active flags)``, and the generic path's constants per level sizes
        self._layout_cache: dict[tuple[bool, ...], tuple] = {}
        self._stacked_cache: dict[tuple[int, ...], tuple] = {}
        self._flat_tasks: list | None = None
        self._cof_idx: dict[int, tuple] = {}

    @property
    def levels(self) -> tuple[tuple[Task, ...], ...]:
        """Tasks per priority level, highest first (assign a new sequence to change them)."""
        return self._levels

    @levels.setter
    def levels(self, levels: Sequence[Sequence[Task]]) -> None:
        self._levels = tuple(tuple(lv) for lv in levels)
        self._flat_tasks = None  # the daqp layouts follow the new tasks
        self._layout_cache = {}
        self._stacked_cache = {}

    @staticmethod
    def _rows(tasks: Sequence[Task], state: ArmState):
        active = [t for t in tasks if t.is_active(state)]
        if not active:
            return None, None
        if len(active) == 1:
            return active[0].compute_task_rows(state)
        rows = [t.compute_task_rows(state) for t in active]
        return np.vstack([r[0] for r in rows]), np.concatenate([r[1] for r in rows])

    def _fallback(self, A, b, lb, ub):
        """Damped least squares clipped into the box: used when the level-0 QP fails."""
        n = lb.shape[0]
        H = A.T @ A + max(self.damping, 1e-4) * np.eye(n)
        v = np.linalg.solve(H, A.T @ b)
        v = np.clip(v, lb, ub)
        return np.where(np.isfinite(v), v, 0.0)

    def solve(
        self,
        state: ArmState,
        lb: NDArray[np.float64],
        ub: NDArray[np.float64],
        soft_lb: NDArray[np.float64] | None = None,
        soft_ub: NDArray[np.float64] | None = None,
    ) -> HierarchyResult:
        """Joint velocities for this cycle.

        ``(soft_lb, soft_ub)`` is an optional second, tighter box that binds the levels below
        level 0 only: a joint-range level placed right after level 0, so that the lower tasks
        (the swivel angle) cannot use up the joint ranges the hand will need. Its objective is
        the squared violation ``dist(v, [soft_lb, soft_ub])^2``, minimised among the optima of
        level 0 (it also pushes joints back out of the margin, inside the hand's null space);
        the levels below keep its optimum. With daqp it is a level of soft inequalities; level
        by level it is :meth:`_joint_range_level`. With ``priority="weighted"`` the joint-range
        level is not used.

        A failed level-0 QP falls back to damped least squares clipped into the box; a failed
        lower level keeps the solution of the levels above. Either way ``qp_failed`` is set.
        The null space of level 0 comes from the eigen-decomposition of ``J^T W J`` (its
        eigenvalues also give the smallest singular value, reported); lower levels restrict it
        further with the small matrix ``A_k N``. A level whose remaining null space is
        one-dimensional is a QP in one variable, solved exactly in closed form (the minimiser
        of the parabola clipped to the feasible interval); larger ones go to the backend.

        Args:
            state: Kinematic state of the cycle.
            lb: Lower velocity bounds [rad/s], shape ``(nv,)``.
            ub: Upper velocity bounds [rad/s], shape ``(nv,)``.
            soft_lb: Lower bounds of the joint-range level [rad/s], shape ``(nv,)``, or None.
            soft_ub: Upper bounds of the joint-range level [rad/s], shape ``(nv,)``, or None.
        """
        if self.priority == "weighted":
            return self._solve_weighted(state, lb, ub)
        if self._native:
            native = self._solve_daqp_hqp(state, lb, ub, soft_lb, soft_ub)
            if native is not None:
                return native
            self.native_failures += 1
        return self._solve_levels(state, lb, ub, soft_lb, soft_ub)

    def _solve_levels(self, state, lb, ub, soft_lb=None, soft_ub=None) -> HierarchyResult:
        """The level-by-level method (null-space parametrisation), see :meth:`solve`."""
        n = lb.shape[0]
        damp = self._damp.get(n)
        if damp is None:
            damp = self._damp[n] = self.damping * np.eye(n)
        v: NDArray[np.float64] | None = None
        N: NDArray[np.float64] | None = None
        failed = False
        smin = float("nan")
        tol2 = self.rank_tolerance**2
        rows = [self._rows(tasks, state) for tasks in self.levels]
        for A, b in rows:
            if A is None or (N is not None and N.shape[1] == 0):
                continue
            if N is None:
                JtJ = A.T @ A
                x = self._damped_qp(JtJ + damp, A.T @ -b, None, lb, ub, n)
                if x is None:
                    failed = True
                    x = self._fallback(A, b, lb, ub)
                v = np.minimum(np.maximum(x, lb), ub)  # first-order solvers: ~eps outside
                N, smin = self._level0_null_space(A, JtJ, tol2)
                if soft_lb is not None and soft_ub is not None:
                    v, lb, ub, jr_failed = self._joint_range_level(v, N, lb, ub, soft_lb, soft_ub)
                    failed = failed or jr_failed
            elif v is None:  # pragma: no cover - level 0 always sets v and N
                raise AssertionError("lower level before level 0")
            elif N.shape[1] == 1 and A.shape[0] == 1:
                # one task row in a one-dimensional null space: all scalars
                nvec = N[:, 0]
                a = float(A[0] @ nvec)
                g = a * (float(A[0] @ v) - float(b[0]))
                z = self._solve_1d(a * a + self.damping, g, nvec, v, lb, ub, self.damping)
                v = v + nvec * z
                if a * a > tol2 * float(A[0] @ A[0]):
                    N = N[:, :0]
            else:
                k = N.shape[1]
                AN = A @ N
                G = AN.T @ AN
                g = AN.T @ (A @ v - b)
                if k == 1:
                    h1 = float(G[0, 0]) + self.damping
                    z = self._solve_1d(h1, float(g[0]), N[:, 0], v, lb, ub, self.damping)
                    v = v + N[:, 0] * z
                else:
                    eps = self.bound_slack
                    zs = self._damped_qp(G + damp[:k, :k], g, N, lb - v - eps, ub - v + eps, k)
                    if zs is None:
                        failed = True
                    else:
                        v = np.minimum(np.maximum(v + N @ zs, lb), ub)
                scale = max(float(np.einsum("ij,ij->", A, A)), 1e-24)
                if k == 1:
                    N = N if G[0, 0] <= tol2 * scale else N[:, :0]
                else:
                    w, V = np.linalg.eigh(G)
                    N = N @ V[:, : int(np.count_nonzero(w <= tol2 * scale))]
        if v is None:
            return self._empty_result(lb, ub)
        res: tuple[float, ...] = ()
        if self.compute_residuals:
            res = tuple(
                math.nan if A is None else float(np.linalg.norm(A @ v - b)) for A, b in rows
            )
        return HierarchyResult(v, failed, res, smin)

    def _damped_qp(self, H, c, A, lower, upper, n_damped: int):
        """The backend's solution of a QP whose first ``n_damped`` variables carry the Tikhonov
        term ``damping``, with that term's bias removed where a constraint is active.

        ``damping * ||x||^2`` moves the minimiser off the optimal face of the undamped problem
        by O(damping) where constraints are active (measured on the problems of
        ``tests/test_qp_reference.random_problem``, seeds 24-223, with daqp: a level's objective
        up to 2.7e-6 above the optimum, relative, in 2 of them; with this step at most 6e-8). One
        proximal step, the same QP with ``damping * ||x - x1||^2`` around the first solution
        ``x1``, takes that to O(damping^2) and keeps the QP strictly convex.
        """
        x = self.backend.solve(H, c, A, lower, upper)
        if x is None or self.damping <= 0.0:
            return x
        Ax = x if A is None else A @ x
        tol = 1e-9 * (1.0 + float(np.max(np.abs(Ax))))
        if not np.any((Ax <= lower + tol) | (Ax >= upper - tol)):
            return x  # no constraint active: the damped minimiser's bias is O(damping^2)
        c2 = c.copy()
        c2[:n_damped] -= self.damping * x[:n_damped]
        x2 = self.backend.solve(H, c2, A, lower, upper)
        return x if x2 is None else x2

    def _joint_range_level(self, v, N, lb, ub, soft_lb, soft_ub):
        """The joint-range level of the level-by-level method, and the box of the levels below.

        Minimises ``dist(v + N z, [soft_lb, soft_ub])^2`` (the squared violations of the
        joint-range box, the same objective as daqp's soft inequality rows) subject to the hard
        box, as a QP over ``(z, s)``: ``min 1/2 ||s||^2 + 1/2 damping ||z||^2`` with
        ``soft_lb <= v + N z - s <= soft_ub``. Its optimal violation ``s*`` is unique, so the
        optima of this level are the velocities with ``soft_lb + s* <= v <= soft_ub + s*``: that
        box, intersected with the hard one, binds the levels below.

        Returns:
            ``(v, lb, ub, failed)``: the velocity after this level and the box of the levels
            below (it contains ``v``).
        """
        n, k = N.shape
        failed = False
        viol = v - np.minimum(np.maximum(v, soft_lb), soft_ub)
        if k > 0 and np.any(viol != 0.0):
            eye = self._eye.get(n)
            if eye is None:
                eye = self._eye[n] = np.eye(n)
            H = np.zeros((k + n, k + n))
            H[:k, :k] = self.damping * eye[:k, :k]
            H[k:, k:] = eye
            A = np.zeros((2 * n, k + n))
            A[:n, :k] = N
            A[n:, :k] = N
            A[n:, k:] = -eye
            eps = self.bound_slack
            lower = np.concatenate((lb - v - eps, soft_lb - v))
            upper = np.concatenate((ub - v + eps, soft_ub - v))
            x = self._damped_qp(H, np.zeros(k + n), A, lower, upper, k)
            if x is None:
                failed = True
            else:
                v = np.minimum(np.maximum(v + N @ x[:k], lb), ub)
                viol = v - np.minimum(np.maximum(v, soft_lb), soft_ub)
        lb2 = np.minimum(v, np.maximum(lb, soft_lb + viol))
        ub2 = np.maximum(v, np.minimum(ub, soft_ub + viol))
        return v, lb2, ub2, failed

    def _daqp_layout(self, state, n: int, soft: bool):
        """Active tasks per level and the cached daqp buffers of that activity pattern.

        Returns None when an active task does not declare its row count (generic path).
        The tasks write their rows into ``A_raw``/``b_raw`` (constant rows once); each cycle
        :func:`_levels_to_daqp` copies them into daqp's ``A``/``bu`` and equalises the row norms
        of each level. ``A`` also holds the joint-range identity and the last regularising
        level (written once); ``bu``/``bl`` hold the box first, then one bound per row;
        ``res_out`` the residual of each level (NaN where no task is active in this pattern).
        All of them are views into one float workspace ``W``, described to the kernels by the
        int array ``meta`` (``_META``: sizes, offsets, then ``(level, row0, row1)`` of each
        active task level), so that a kernel call passes two arrays instead of eight.
        """
        flat = self._flat_tasks
        if flat is None:
            flat = self._flat_tasks = [
                (k, t, t.rows_dim(n)) for k, tasks in enumerate(self.levels) for t in tasks
            ]
            self._flat_active = [t.is_active for _, t, _ in flat]
        key = (soft, n, *[f(state) for f in self._flat_active])
        lay = self._layout_cache.get(key)
        if lay is not None:
            return lay
        active: list[list] = [[] for _ in self.levels]
        for (k, t, m), on in zip(flat, key[2:], strict=True):
            if on:
                if m is None:
                    return None
                active[k].append((t, m))
        sizes: list[int] = []
        writes = []  # (task, row0, row1) in A
        level_rows = []  # (level, row0, row1) of each task level
        soft_rows = None
        r = 0
        for k, lv in enumerate(active):
            if not lv:
                continue
            r0 = r
            for t, m in lv:
                writes.append((t, r, r + m))
                r += m
            sizes.append(r - r0)
            level_rows.append((k, r0, r))
            if soft and soft_rows is None:
                soft_rows = (r, r + n)
                r += n
                sizes.append(n)
        if not sizes:
            lay = None, (), None, None, None, None, None, None, None, None
            self._layout_cache[key] = lay
            return lay
        reg = sizes[-1] < n  # a last level "damping * v = 0" unless the last level has n rows
        if reg:
            sizes.append(n)
        m = r + (n if reg else 0)
        n_lev = len(self.levels)
        sizes_w = (m * n, m * n, n + m, n + m, m, m, n_lev)  # A, A_raw, bu, bl, b_raw, d, res
        offsets = np.concatenate([[0], np.cumsum(sizes_w)]).astype(np.int64)
        W = np.zeros(int(offsets[-1]))
        A = W[offsets[0] : offsets[1]].reshape(m, n)
        A_raw = W[offsets[1] : offsets[2]].reshape(m, n)
        bu = W[offsets[2] : offsets[3]]
        bl = W[offsets[3] : offsets[4]]
        b_raw = W[offsets[4] : offsets[5]]
        res_out = W[offsets[6] : offsets[7]]
        res_out[:] = np.nan  # a level without an active task in this pattern stays NaN
        if soft_rows is not None:
            A[soft_rows[0] : soft_rows[1]] = np.eye(n)
        if reg:
            A[r:] = self.damping * np.eye(n)
        bps = np.cumsum([n, *sizes]).astype(np.int32)
        sense = np.zeros(bu.shape[0], np.int32)
        for _, r0, r1 in writes:
            sense[n + r0 : n + r1] = _DAQP_EQUALITY  # task rows: equalities (bupper only)
        views = tuple((t, A_raw[r0:r1], b_raw[r0:r1]) for t, r0, r1 in writes)
        soft_row = -1 if soft_rows is None else n + soft_rows[0]
        head = [n, m, soft_row, len(level_rows), *offsets[:7].tolist()]
        meta = np.array(head + [i for lr in level_rows for i in lr], dtype=np.int64)
        lay = (A, views, bu, bl, sense, bps, W, meta, A_raw, res_out)
        self._layout_cache[key] = lay
        return lay

    def _solve_daqp_hqp(self, state, lb, ub, soft_lb=None, soft_ub=None) -> HierarchyResult | None:
        """One call of daqp's hierarchical least squares; None if daqp reports a failure.

        Task rows are written in place into buffers cached per activity pattern
        (:meth:`_daqp_layout`), then copied into daqp's buffers with the row norms of each level
        equalised (:func:`_equalise_rows`: daqp scales every row to unit norm, which would
        otherwise weight each row by ``1 / |row|^2`` instead of by its task's cost); tasks
        without a fixed row count take the generic path.

        With the joint-range level, where the solution violates the joint-range box at a joint
        that sits on its hard bound, the problem is solved a second time with such joints pinned
        at their values
        (hard bounds ``lb_i = ub_i = v_i``, their joint-range rows out of reach,
        :func:`_pin_violated`). daqp's hierarchical mode can miss a lower level's optimum when a
        violated joint-range row and the hard bound of the same joint are both active (two
        identical active rows, a degenerate active set: ``benchmarks/qp_solvers.py``, ``range``
        problems 598 and 781, swivel residual 0.073 and 0.197 above the optimum). Pinning leaves
        the lexicographic problem unchanged: the joint-range level's optimal violation ``s*`` is
        unique, so every optimum of the levels above the swivel level has
        ``v_i = soft_bound_i + s*_i`` at a violated joint; the first solve's level 0 and
        joint-range level are exact there (only a lower level was missed). A violated joint
        inside its hard box is not pinned (no failure seen there, and pinning every violation
        had re-solved 346 of the 3000 cycles of ``benchmarks/controller_step.py``, against 15
        now). The second solve costs one more daqp call (:attr:`pinned_solves` counts them).
        """
        n = lb.shape[0]
        soft = soft_lb is not None and soft_ub is not None
        lay = self._daqp_layout(state, n, soft)
        if lay is None:
            return self._solve_daqp_hqp_generic(state, lb, ub, soft_lb, soft_ub)
        A, views, bu, bl, sense, bps, W, meta, A_raw, res_out = lay
        if A is None:
            return self._empty_result(lb, ub)
        for t, Av, bv in views:
            t.write_task_rows(state, Av, bv)
        if soft:
            _levels_to_daqp(W, meta, lb, ub, soft_lb, soft_ub)
        else:
            _levels_to_daqp(W, meta, lb, ub, lb, ub)
        x, _, flag, _ = self._daqp_solve(None, None, A, bu, bl, sense, break_points=bps)
        want_res = self.compute_residuals
        done = _finish_daqp(x, W, meta, want_res, True) if flag > 0 else 0
        if done == 2:  # joints pinned (the joint-range box violated there): once more
            self.pinned_solves += 1
            x, _, flag, _ = self._daqp_solve(None, None, A, bu, bl, sense, break_points=bps)
            done = _finish_daqp(x, W, meta, want_res, False) if flag > 0 else 0
        if not done:
            log.debug("daqp hierarchical solve failed (flag %s)", flag)
            return None
        smin = float("nan")
        if self.compute_conditioning:
            r0, r1 = int(meta[_META + 1]), int(meta[_META + 2])
            smin = self._smin_bound(A_raw[r0:r1])
        res = tuple(res_out.tolist()) if want_res else ()
        # tuple.__new__: the same NamedTuple without its generated __new__ (a Python function,
        # ~0.2-0.4 us per cycle on the loop's path)
        return _new_tuple(HierarchyResult, (x, False, res, smin))

    def _empty_result(self, lb, ub) -> HierarchyResult:
        """No active task: the smallest velocity in the box."""
        v = np.minimum(np.maximum(np.zeros(lb.shape[0]), lb), ub)
        res = tuple(math.nan for _ in self.levels) if self.compute_residuals else ()
        return HierarchyResult(v, False, res)

    def _solve_daqp_hqp_generic(
        self, state, lb, ub, soft_lb=None, soft_ub=None
    ) -> HierarchyResult | None:
        """:meth:`_solve_daqp_hqp` for tasks without a fixed row count (stacks new arrays)."""
        n = lb.shape[0]
        As, bs, bls = [], [], []
        level_rows = []
        raw = []
        r = 0
        for k, tasks in enumerate(self.levels):
            A, b = self._rows(tasks, state)
            if A is not None:
                raw.append((A, b))
                A, b = A.copy(), b.copy()
                _equalise_rows(A, b, 0, A.shape[0], np.empty(A.shape[0]))
                level_rows.append((k, r, r + A.shape[0]))
                r += A.shape[0]
                As.append(A)
                bs.append(b)
                bls.append(b)
                if len(As) == 1 and soft_lb is not None and soft_ub is not None:
                    eye = self._eye.get(n)
                    if eye is None:
                        eye = self._eye[n] = np.eye(n)
                    As.append(eye)
                    bs.append(soft_ub)
                    bls.append(soft_lb)
                    r += n
        if not As:
            return self._empty_result(lb, ub)
        sizes = tuple(A.shape[0] for A in As)
        cache = self._stacked_cache.get(sizes)
        if cache is None:
            # a last level "damping * v = 0" unless the last task level already has n rows
            reg = sizes[-1] < n
            bps = np.cumsum((n,) + sizes + ((n,) if reg else ())).astype(np.int32)
            m = int(bps[-1])
            cache = (
                (self.damping * np.eye(n),) if reg else (),
                (np.zeros(n),) if reg else (),
                np.zeros(m, np.int32),
                bps,
            )
            self._stacked_cache[sizes] = cache
        regA, regb, sense, bps = cache
        Aall = np.concatenate((*As, *regA))
        bu_all = np.concatenate((ub, *bs, *regb))
        bl_all = np.concatenate((lb, *bls, *regb))
        x, _, flag, _ = self._daqp_solve(None, None, Aall, bu_all, bl_all, sense, break_points=bps)
        if soft_lb is not None and soft_ub is not None and flag > 0 and level_rows:
            soft_row = n + level_rows[0][2]  # the joint-range rows follow level 0
            if _pin_violated(x, bu_all, bl_all, soft_lb, soft_ub, soft_row):
                self.pinned_solves += 1  # see _solve_daqp_hqp
                x, _, flag, _ = self._daqp_solve(
                    None, None, Aall, bu_all, bl_all, sense, break_points=bps
                )
        if flag <= 0 or not math.isfinite(float(x.sum())):
            log.debug("daqp hierarchical solve failed (flag %s)", flag)
            return None
        x = np.minimum(np.maximum(x, lb), ub)
        smin = self._smin_bound(raw[0][0]) if self.compute_conditioning else float("nan")
        res: tuple[float, ...] = ()
        if self.compute_residuals:
            out = [math.nan] * len(self.levels)
            for (k, _, _), (A, b) in zip(level_rows, raw, strict=True):
                out[k] = float(np.linalg.norm(A @ x - b))
            res = tuple(out)
        return HierarchyResult(x, False, res, smin)

    def _smin_bound(self, A) -> float:
        """Lower bound on the smallest singular value of ``A`` (``m <= n`` rows), exact if small.

        ``det(A A^T)`` is the product of the squared singular values; with AM-GM on the other
        ``m - 1`` of them, ``s_min >= sqrt(det) / (|A|_F^2 / (m-1))^((m-1)/2)``. Below
        ``exact_below`` the exact value comes from the eigenvalues of ``A A^T``.
        """
        return float(_smin_bound_kernel(np.ascontiguousarray(A), self.exact_below))

    def _level0_null_space(self, A, JtJ, tol2):
        """Null-space basis of the level-0 rows and (a bound on) their smallest singular value.

        For ``n - 1`` rows the null space is spanned by the cofactor vector
        ``c_j = (-1)^j det(A without column j)``, and ``|c| = sqrt(det(A A^T))`` is the product of
        the singular values (Cauchy-Binet); with ``s_1..s_{m-1} <= (|A|_F^2/(m-1))^{1/2}`` on
        average (AM-GM), ``s_min >= |c| / (|A|_F^2 / (m-1))^((m-1)/2)``. When that bound proves
        full rank the cheap cofactor vector is used; otherwise (near a singularity, or another
        row count) an eigen-decomposition of ``A^T A`` gives the exact rank and null space.
        """
        m, n = A.shape
        if m == n - 1 and m > 1:
            idx = self._cof_idx.get(n)
            if idx is None:
                idx = self._cof_idx[n] = (
                    np.array([[c for c in range(n) if c != j] for j in range(n)]),
                    np.array([(-1.0) ** j for j in range(n)]),
                )
            cof = np.linalg.det(A[:, idx[0]].transpose(1, 0, 2)) * idx[1]
            nc = math.sqrt(float(cof @ cof))
            fro2 = float(JtJ.trace())
            if fro2 > 0.0:
                bound = nc / (fro2 / (m - 1)) ** (0.5 * (m - 1))
                if bound > max(self.rank_tolerance * math.sqrt(fro2), self.exact_below):
                    return (cof / nc)[:, None], bound
        w, V = np.linalg.eigh(JtJ)
        tol = tol2 * max(float(w[-1]), 1e-24)
        null = int(np.count_nonzero(w <= tol))
        smin = math.sqrt(max(float(w[n - m]), 0.0)) if m <= n else math.sqrt(max(float(w[0]), 0.0))
        return V[:, :null], smin

    @staticmethod
    def _solve_1d(h: float, g: float, nvec, v, lb, ub, damping: float = 0.0) -> float:
        """Minimiser of ``1/2 h z^2 + g z`` s.t. ``lb <= v + nvec z <= ub``, ``h`` including
        the Tikhonov term ``damping``, whose bias two proximal steps (``damping (z - z_k)^2``
        instead of ``damping z^2``) reduce from ``damping / h`` to ``(damping / h)^3``
        relative: with a swivel row nearly orthogonal to the hand's null space the plain
        damped step had left the level 2e-6 above its optimum (``benchmarks/qp_solvers.py``).
        """
        lo, hi = -math.inf, math.inf
        for ni, vi, li, ui in zip(nvec.tolist(), v.tolist(), lb.tolist(), ub.tolist(), strict=True):
            if ni > 1e-12:
                lo = max(lo, (li - vi) / ni)
                hi = min(hi, (ui - vi) / ni)
            elif ni < -1e-12:
                lo = max(lo, (ui - vi) / ni)
                hi = min(hi, (li - vi) / ni)
        if lo > hi:  # numerically empty: v is on the boundary; stay there
            return 0.0
        z = min(max(-g / h, lo), hi)
        for _ in range(2 if damping > 0.0 else 0):
            z = min(max(-(g - damping * z) / h, lo), hi)
        return z

    def _solve_weighted(self, state, lb, ub) -> HierarchyResult:
        n = lb.shape[0]
        H = self.damping * np.eye(n)
        c = np.zeros(n)
        per_level = []
        for w, tasks in zip(self.level_weights, self.levels, strict=False):
            A, b = self._rows(tasks, state)
            per_level.append((A, b))
            if A is None:
                continue
            H = H + w * (A.T @ A)
            c = c - w * (A.T @ b)
        x = self.backend.solve(H, c, None, lb, ub)
        failed = x is None
        if x is None:
            x = np.clip(np.linalg.solve(H + 1e-4 * np.eye(n), -c), lb, ub)
            x = np.where(np.isfinite(x), x, 0.0)
        res: tuple[float, ...] = ()
        if self.compute_residuals:
            res = tuple(
                math.nan if A is None else float(np.linalg.norm(A @ x - b)) for A, b in per_level
            )
        return HierarchyResult(x, failed, res)
