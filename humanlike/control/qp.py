"""QP backends with persistent workspaces, and the strict task hierarchy (lexicographic QP).

Problem form of every backend (``n`` variables, ``m`` constraint rows)::

    minimise 1/2 x^T H x + c^T x   subject to   l <= A x <= u

Backends (see ``docs/control.md`` for the benchmark and the licences):

============  ===============================  =========================================
name          package (licence)                workspace
============  ===============================  =========================================
``daqp``      daqp (MIT)                        dual active set, cold start each call
                                                (fast enough that warm starting does not pay)
``proxqp``    proxsuite (BSD-2)                 persistent dense ``proxqp.dense.QP``, warm
                                                started with the previous result
``osqp``      osqp (Apache-2.0)                 persistent workspace, matrices updated in place,
                                                warm started (OSQP's default)
``quadprog``  quadprog (GPL-2.0+, optional:     Goldfarb-Idnani dual, no workspace; only in the
              never a hard dependency)          ``bench`` extra
``qpsolvers:<name>``  qpsolvers (LGPL-3.0)      any solver qpsolvers knows, through
                                                ``qpsolvers.solve_qp`` (no workspace)
============  ===============================  =========================================

The hierarchy (:class:`TaskHierarchy`) solves one QP per priority level. Level 0 is solved over
the full joint velocity ``v`` with the box ``lb <= v <= ub``. A lower level k is solved over
``z`` in ``v = v_{k-1} + N_{k-1} z``, ``N_{k-1}`` an orthonormal basis of the null space of every
higher-level Jacobian stacked, subject to ``lb - v_{k-1} <= N_{k-1} z <= ub - v_{k-1}``. The
higher levels' task velocities ``J v`` are therefore *exactly* those they had alone (strict
priority), and the limits hold at every level.
"""

from __future__ import annotations

import importlib
import importlib.util
import logging
import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from humanlike._jit import kernel
from humanlike.control.exceptions import QPSolverError, UnknownSolverError
from humanlike.control.kinematics import ArmState
from humanlike.control.tasks.task import Task

__all__ = [
    "QPBackend",
    "DaqpBackend",
    "ProxqpBackend",
    "OsqpBackend",
    "QuadprogBackend",
    "QpsolversBackend",
    "make_backend",
    "available_solvers",
    "TaskHierarchy",
    "HierarchyResult",
    "DEFAULT_SOLVER",
]

log = logging.getLogger(__name__)

DEFAULT_SOLVER = "daqp"
"""Default backend: the fastest reliable one in ``benchmarks/qp_solvers.py`` (docs/control.md)."""

_BIG = 1e20
_DAQP_EQUALITY = 5  # daqp's sense flag of an equality row (blower ignored)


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
def _clip_finite(x, lb, ub):
    """Clip ``x`` into ``[lb, ub]`` in place; False (x untouched) if an entry is not finite."""
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    for i in range(x.shape[0]):
        x[i] = min(max(x[i], lb[i]), ub[i])
    return True


class QPBackend:
    """A QP solver behind one ``solve`` call; subclasses keep their own workspaces.

    Attributes:
        name: Backend name.
        failures: Number of calls that returned no solution.
    """

    name = "base"

    def __init__(self) -> None:
        self.failures = 0

    def solve(
        self,
        H: NDArray[np.float64],
        c: NDArray[np.float64],
        A: NDArray[np.float64] | None,
        lower: NDArray[np.float64],
        upper: NDArray[np.float64],
    ) -> NDArray[np.float64] | None:
        """Solve ``min 1/2 x'Hx + c'x`` s.t. ``lower <= A x <= upper`` (``A=None``: a box).

        Returns:
            The solution, shape ``(n,)``, or None when the solver reports no (finite) optimum.
        """
        try:
            x = self._solve(H, c, A, lower, upper)
        except Exception as exc:  # a solver error is a failed cycle, never a crash
            log.debug("%s raised %s", self.name, exc)
            x = None
        if x is None or not math.isfinite(float(x.sum())):
            self.failures += 1
            return None
        return x

    def _solve(self, H, c, A, lower, upper):  # pragma: no cover - abstract
        raise NotImplementedError


class DaqpBackend(QPBackend):
    """daqp (MIT): dual active-set solver, called through its native ``daqp.solve``."""

    name = "daqp"

    def __init__(self) -> None:
        super().__init__()
        import daqp

        self._daqp = daqp
        self._empty: dict[int, NDArray[np.float64]] = {}
        self._sense: dict[int, NDArray[np.int32]] = {}

    def _solve(self, H, c, A, lower, upper):
        m = lower.shape[0]
        if A is None:
            n = H.shape[0]
            Am = self._empty.get(n)
            if Am is None:
                Am = self._empty[n] = np.zeros((0, n))
        else:
            Am = np.ascontiguousarray(A)
        sense = self._sense.get(m)
        if sense is None:
            sense = self._sense[m] = np.zeros(m, dtype=np.int32)
        x, _, flag, _ = self._daqp.solve(H, c, Am, upper, lower, sense)
        return x if flag > 0 else None


class ProxqpBackend(QPBackend):
    """proxsuite's ProxQP (BSD-2), dense, a persistent workspace per problem size, warm start."""

    name = "proxqp"

    def __init__(self, eps_abs: float = 1e-9) -> None:
        super().__init__()
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._qps: dict[tuple[int, int], object] = {}
        self._eye: dict[int, NDArray] = {}
        self.eps_abs = eps_abs

    def _solve(self, H, c, A, lower, upper):
        n, m = H.shape[0], lower.shape[0]
        if A is None:
            A = self._eye.get(n)
            if A is None:
                A = self._eye[n] = np.eye(n)
        key = (n, m)
        qp = self._qps.get(key)
        if qp is None:
            qp = self._proxqp.dense.QP(n, 0, m)
            qp.settings.eps_abs = self.eps_abs
            qp.settings.eps_rel = 0.0
            qp.settings.verbose = False
            qp.init(H, c, None, None, A, lower, upper)
            qp.solve()
            # warm start only once a previous result exists (proxsuite 0.8 crashes otherwise)
            qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qps[key] = qp
        else:
            qp.update(H, c, None, None, A, lower, upper)
            qp.solve()
        if qp.results.info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            return None
        return np.array(qp.results.x)


class OsqpBackend(QPBackend):
    """OSQP (Apache-2.0) with a persistent workspace per problem size, updated in place.

    The sparsity patterns are dense (every entry stored), so the matrices can be updated without
    a new setup; OSQP warm starts from the previous solution by default. Tolerances are tight
    (1e-7) because the strict hierarchy needs accurate higher levels (polishing is off: osqp
    1.x prints a line per polished solve even with verbose=False).
    """

    name = "osqp"

    def __init__(self, eps: float = 1e-7) -> None:
        super().__init__()
        import osqp
        import scipy.sparse as sp

        self._osqp, self._sp = osqp, sp
        status = getattr(osqp, "SolverStatus", None)
        self._solved = int(status.OSQP_SOLVED) if status is not None else 1
        self._ws: dict[tuple[int, int, bool], tuple] = {}
        self.eps = eps

    def _solve(self, H, c, A, lower, upper, _retry=True):
        n, m = H.shape[0], lower.shape[0]
        box = A is None
        if box:
            A = np.eye(n)
        key = (n, m, box)
        ws = self._ws.get(key)
        iu = np.triu_indices(n)
        # CSC order of the upper triangle: column by column, rows 0..j
        order = np.lexsort((iu[0], iu[1]))
        rows, cols = iu[0][order], iu[1][order]
        Px = H[rows, cols]
        if ws is None:
            P = self._sp.csc_matrix((Px, (rows, cols)), shape=(n, n))
            if box:
                Asp = self._sp.csc_matrix(A)
            else:
                r, cc = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
                Asp = self._sp.csc_matrix((A.ravel(), (r.ravel(), cc.ravel())), shape=(m, n))
            prob = self._osqp.OSQP()
            prob.setup(
                P,
                c,
                Asp,
                lower,
                upper,
                verbose=False,
                eps_abs=self.eps,
                eps_rel=self.eps,
                polishing=False,  # osqp 1.x prints a line per polish even when not verbose
                max_iter=10000,
            )
            ws = (prob,)
            self._ws[key] = ws
        else:
            prob = ws[0]
            if box:
                prob.update(Px=Px, q=c, l=lower, u=upper)
            else:
                prob.update(Px=Px, Ax=np.asarray(A).ravel(order="F"), q=c, l=lower, u=upper)
        res = prob.solve(raise_error=False)
        if int(res.info.status_val) != self._solved:
            log.debug(
                "osqp status %s after %s iterations (prim %.1e); retrying from a fresh workspace",
                res.info.status,
                res.info.iter,
                res.info.prim_res,
            )
            # a warm-started workspace can stall after a large change of the bounds; a fresh
            # setup (cold start, default rho) solves those problems in ~100 iterations
            del self._ws[key]
            if _retry:
                return self._solve(H, c, None if box else A, lower, upper, _retry=False)
            return None
        return np.array(res.x)


class QuadprogBackend(QPBackend):
    """quadprog (GPL-2.0-or-later): optional, only for the benchmark (``bench`` extra)."""

    name = "quadprog"

    def __init__(self) -> None:
        super().__init__()
        try:
            import quadprog
        except ImportError as exc:
            raise QPSolverError(
                "quadprog is not installed; it is an optional (GPL) benchmark dependency: "
                "pip install 'humanlike[bench]' or choose solver='daqp'"
            ) from exc
        self._qp = quadprog

    def _solve(self, H, c, A, lower, upper):
        n = H.shape[0]
        if A is None:
            A = np.eye(n)
        C = np.vstack([A, -A]).T
        b = np.concatenate([lower, -upper])
        keep = np.abs(b) < _BIG
        x = self._qp.solve_qp(H, -c, np.ascontiguousarray(C[:, keep]), b[keep], 0)[0]
        return x


class QpsolversBackend(QPBackend):
    """Any solver known to qpsolvers (LGPL-3.0), through ``qpsolvers.solve_qp``; no workspace."""

    def __init__(self, solver: str) -> None:
        super().__init__()
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise UnknownSolverError(
                f"qpsolvers has no solver {solver!r}; available: {qpsolvers.available_solvers}"
            )
        self._qps = qpsolvers
        self.solver = solver
        self.name = f"qpsolvers:{solver}"

    def _solve(self, H, c, A, lower, upper):
        if A is None:
            return self._qps.solve_qp(H, c, lb=lower, ub=upper, solver=self.solver)
        G = np.vstack([A, -A])
        h = np.concatenate([upper, -lower])
        return self._qps.solve_qp(H, c, G=G, h=h, solver=self.solver)


_BACKENDS = {
    "daqp": DaqpBackend,
    "proxqp": ProxqpBackend,
    "osqp": OsqpBackend,
    "quadprog": QuadprogBackend,
}
_MODULES = {"daqp": "daqp", "proxqp": "proxsuite", "osqp": "osqp", "quadprog": "quadprog"}


def available_solvers() -> list[str]:
    """Names of the native backends whose package is installed."""
    out = []
    for name, mod in _MODULES.items():
        if importlib.util.find_spec(mod) is not None:
            out.append(name)
    return out


def make_backend(solver: str | QPBackend) -> QPBackend:
    """Create a backend from a name (``daqp``, ``proxqp``, ``osqp``, ``quadprog``,
    ``qpsolvers:<name>``) or pass an existing one through.

    Raises:
        UnknownSolverError: Unknown name; the message lists the known ones.
        QPSolverError: The solver's package is not installed.
    """
    if isinstance(solver, QPBackend):
        return solver
    if not isinstance(solver, str):
        raise UnknownSolverError(f"Expected a solver name (str), got {type(solver)}")
    if solver.startswith("qpsolvers:"):
        return QpsolversBackend(solver.split(":", 1)[1])
    cls = _BACKENDS.get(solver)
    if cls is None:
        raise UnknownSolverError(
            f"Unknown QP solver {solver!r}; expected one of {sorted(_BACKENDS)} or "
            "'qpsolvers:<name>'"
        )
    try:
        return cls()
    except ImportError as exc:
        raise QPSolverError(f"QP solver {solver!r} is not installed: {exc}") from exc


class HierarchyResult(NamedTuple):
    """Outcome of one hierarchy solve.

    Attributes:
        v: Joint velocities [rad/s], shape ``(nv,)``; always finite and within the box.
        qp_failed: Whether any level's QP failed (the cycle then fell back, see
            :meth:`TaskHierarchy.solve`).
        residuals: Weighted residual norm ``||sqrt(W)(J v - b)||`` of each level that was
            solved (empty when ``compute_residuals`` is off).
        null_dims: Null-space dimension left after each level.
        min_singular: Smallest singular value of the weighted level-0 Jacobian (its ``m``-th
            largest for ``m <= nv`` rows) [-], or a lower bound on it (>= 0.02) where the arm
            is far from singular; small near a singularity.
    """

    v: NDArray[np.float64]
    qp_failed: bool
    residuals: tuple[float, ...]
    null_dims: tuple[int, ...]
    min_singular: float = float("nan")


class TaskHierarchy:
    """Tasks in priority levels, solved as a lexicographic sequence of QPs (or weighted).

    Args:
        levels: ``levels[0]`` holds the highest-priority tasks (tasks of one level are weighted
            by their ``cost``).
        solver: Backend name or instance (default :data:`DEFAULT_SOLVER`).
        priority: ``"strict"`` (lexicographic, default) or ``"weighted"`` (one QP, every task
            weighted by its cost and by ``level_weights``).
        damping: Tikhonov regularisation ``damping * ||v||^2`` (level 0) or ``||z||^2`` (lower
            levels) [-], keeps every QP strictly convex near singularities.
        rank_tolerance: Relative singular-value threshold [-] below which a direction of the
            stacked Jacobian counts as part of the null space.
        level_weights: Multipliers of the levels in ``"weighted"`` mode.
        native_hierarchy: With daqp, solve all levels in one call of daqp's hierarchical mode
            (each level a block of soft equality rows, ``break_points`` between the blocks, the
            box hard), followed by a last level ``damping * v = 0`` that picks the smallest
            velocity among the remaining optima. Same lexicographic solution as the level-by-level
            method without Tikhonov damping, about 8x faster; if daqp reports a failure the
            level-by-level method runs instead.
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
            raise ValueError(f"Expected priority 'strict' or 'weighted', got {priority!r}")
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
        # daqp solves the whole lexicographic problem natively (break points between levels)
        self._native = bool(native_hierarchy) and isinstance(self.backend, DaqpBackend)
        # daqp's solve for the native hierarchy (only used when the backend is daqp)
        backend = self.backend
        self._daqp_solve: Any = backend._daqp.solve if isinstance(backend, DaqpBackend) else None
        self.native_failures = 0
        self._hqp_cache: dict[tuple, tuple] = {}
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
        self._hqp_cache = {}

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
        (the swivel angle) cannot use up the joint ranges the hand will need. With daqp it is a
        level of soft inequalities (it also pushes joints back out of the margin, inside the
        hand's null space); level by level, each lower level gets the box
        ``[max(lb, min(soft_lb, v)), min(ub, max(soft_ub, v))]`` around the solution ``v`` of
        the levels above (it may not move a joint further into the margin).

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
        n = lb.shape[0]
        if self.priority == "weighted":
            return self._solve_weighted(state, lb, ub)
        if self._native:
            native = self._solve_daqp_hqp(state, lb, ub, soft_lb, soft_ub)
            if native is not None:
                return native
            self.native_failures += 1
        lb0, ub0 = lb, ub
        damp = self._damp.get(n)
        if damp is None:
            damp = self._damp[n] = self.damping * np.eye(n)
        v: NDArray[np.float64] | None = None
        N: NDArray[np.float64] | None = None
        failed = False
        smin = float("nan")
        res: list[float] = []
        dims: list[int] = []
        tol2 = self.rank_tolerance**2
        for tasks in self.levels:
            if N is not None and N.shape[1] == 0:
                dims.append(0)
                continue
            A, b = self._rows(tasks, state)
            if A is None:
                dims.append(n if N is None else N.shape[1])
                continue
            if N is None:
                JtJ = A.T @ A
                x = self.backend.solve(JtJ + damp, A.T @ -b, None, lb, ub)
                if x is None:
                    failed = True
                    x = self._fallback(A, b, lb, ub)
                v = np.minimum(np.maximum(x, lb), ub)  # first-order solvers: ~eps outside
                N, smin = self._level0_null_space(A, JtJ, tol2)
                if soft_lb is not None and soft_ub is not None:
                    lb = np.maximum(lb0, np.minimum(soft_lb, v))
                    ub = np.minimum(ub0, np.maximum(soft_ub, v))
            elif v is None:  # pragma: no cover - level 0 always sets v and N
                raise AssertionError("lower level before level 0")
            elif N.shape[1] == 1 and A.shape[0] == 1:
                # one task row in a one-dimensional null space: all scalars
                nvec = N[:, 0]
                a = float(A[0] @ nvec)
                g = a * (float(A[0] @ v) - float(b[0]))
                z = self._solve_1d(a * a + self.damping, g, nvec, v, lb, ub)
                v = v + nvec * z
                if a * a > tol2 * float(A[0] @ A[0]):
                    N = N[:, :0]
            else:
                k = N.shape[1]
                AN = A @ N
                G = AN.T @ AN
                g = AN.T @ (A @ v - b)
                if k == 1:
                    z = self._solve_1d(
                        float(G[0, 0]) + self.damping, float(g[0]), N[:, 0], v, lb, ub
                    )
                    v = v + N[:, 0] * z
                else:
                    zs = self.backend.solve(G + damp[:k, :k], g, N, lb - v, ub - v)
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
            if self.compute_residuals:
                r = A @ v - b
                res.append(math.sqrt(float(r @ r)))
            dims.append(N.shape[1])
        if v is None:
            v = np.minimum(np.maximum(np.zeros(n), lb), ub)
        return HierarchyResult(v, failed, tuple(res), tuple(dims), smin)

    def _daqp_layout(self, state, n: int, soft: bool):
        """Active tasks per level and the cached daqp buffers of that activity pattern.

        Returns None when an active task does not declare its row count (generic path).
        The buffers: ``A`` (task rows, the joint-range identity, the last regularising level),
        ``bu``/``bl`` (the box first, then one bound per row), ``sense``, ``break_points``;
        constant rows are written once, at creation.
        """
        flat = self._flat_tasks
        if flat is None:
            flat = self._flat_tasks = [
                (k, t, t.rows_dim(n)) for k, tasks in enumerate(self.levels) for t in tasks
            ]
            self._flat_active = [t.is_active for _, t, _ in flat]
        key = (soft, n, *[f(state) for f in self._flat_active])
        lay = self._hqp_cache.get(key)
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
        level_rows = []  # (row0, row1) of each task level
        soft_rows = None
        r = 0
        for lv in active:
            if not lv:
                continue
            r0 = r
            for t, m in lv:
                writes.append((t, r, r + m))
                r += m
            sizes.append(r - r0)
            level_rows.append((r0, r))
            if soft and soft_rows is None:
                soft_rows = (r, r + n)
                r += n
                sizes.append(n)
        if not sizes:
            lay = None, (), None, None, None, None, None, ()
            self._hqp_cache[key] = lay
            return lay
        reg = sizes[-1] < n  # a last level "damping * v = 0" unless the last level has n rows
        if reg:
            sizes.append(n)
        A = np.zeros((r + (n if reg else 0), n))
        bu = np.zeros(n + A.shape[0])
        bl = np.zeros(n + A.shape[0])
        if soft_rows is not None:
            A[soft_rows[0] : soft_rows[1]] = np.eye(n)
        if reg:
            A[r:] = self.damping * np.eye(n)
        bps = np.cumsum([n, *sizes]).astype(np.int32)
        sense = np.zeros(bu.shape[0], np.int32)
        for _, r0, r1 in writes:
            sense[n + r0 : n + r1] = _DAQP_EQUALITY  # task rows: equalities (bupper only)
        views = tuple((t, A[r0:r1], bu[n + r0 : n + r1]) for t, r0, r1 in writes)
        soft_views = (
            None
            if soft_rows is None
            else (
                bu[n + soft_rows[0] : n + soft_rows[1]],
                bl[n + soft_rows[0] : n + soft_rows[1]],
                n + soft_rows[0],
            )
        )
        lay = (A, views, soft_views, bu, bl, sense, bps, tuple(level_rows))
        self._hqp_cache[key] = lay
        return lay

    def _solve_daqp_hqp(self, state, lb, ub, soft_lb=None, soft_ub=None) -> HierarchyResult | None:
        """One call of daqp's hierarchical least squares; None if daqp reports a failure.

        Task rows are written in place into buffers cached per activity pattern
        (:meth:`_daqp_layout`); tasks without a fixed row count take the generic path.
        """
        n = lb.shape[0]
        soft = soft_lb is not None and soft_ub is not None
        lay = self._daqp_layout(state, n, soft)
        if lay is None:
            return self._solve_daqp_hqp_generic(state, lb, ub, soft_lb, soft_ub)
        A, views, soft_views, bu, bl, sense, bps, level_rows = lay
        if A is None:
            return HierarchyResult(np.minimum(np.maximum(np.zeros(n), lb), ub), False, (), ())
        if soft_views is None:
            _fill_bounds(bu, bl, lb, ub, lb, ub, -1)
        else:
            _fill_bounds(bu, bl, lb, ub, soft_lb, soft_ub, soft_views[2])
        for t, Av, buv in views:
            t.write_task_rows(state, Av, buv)
        x, _, flag, _ = self._daqp_solve(None, None, A, bu, bl, sense, break_points=bps)
        if flag <= 0 or not _clip_finite(x, lb, ub):
            log.debug("daqp hierarchical solve failed (flag %s)", flag)
            return None
        smin = float("nan")
        if self.compute_conditioning:
            r0, r1 = level_rows[0]
            smin = self._smin_bound(A[r0:r1])
        res: tuple[float, ...] = ()
        if self.compute_residuals:
            res = tuple(
                float(np.linalg.norm(A[r0:r1] @ x - bu[n + r0 : n + r1])) for r0, r1 in level_rows
            )
        return HierarchyResult(x, False, res, (), smin)

    def _solve_daqp_hqp_generic(
        self, state, lb, ub, soft_lb=None, soft_ub=None
    ) -> HierarchyResult | None:
        """:meth:`_solve_daqp_hqp` for tasks without a fixed row count (stacks new arrays)."""
        n = lb.shape[0]
        As, bs, bls = [], [], []
        for tasks in self.levels:
            A, b = self._rows(tasks, state)
            if A is not None:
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
        if not As:
            return HierarchyResult(np.minimum(np.maximum(np.zeros(n), lb), ub), False, (), ())
        sizes = tuple(A.shape[0] for A in As)
        cache = self._hqp_cache.get(sizes)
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
            self._hqp_cache[sizes] = cache
        regA, regb, sense, bps = cache
        Aall = np.concatenate((*As, *regA))
        x, _, flag, _ = self._daqp_solve(
            None,
            None,
            Aall,
            np.concatenate((ub, *bs, *regb)),
            np.concatenate((lb, *bls, *regb)),
            sense,
            break_points=bps,
        )
        if flag <= 0 or not math.isfinite(float(x.sum())):
            log.debug("daqp hierarchical solve failed (flag %s)", flag)
            return None
        x = np.minimum(np.maximum(x, lb), ub)
        smin = self._smin_bound(As[0]) if self.compute_conditioning else float("nan")
        res: tuple[float, ...] = ()
        if self.compute_residuals:
            res = tuple(
                float(np.linalg.norm(A @ x - b))
                for A, b, bl_ in zip(As, bs, bls, strict=True)
                if b is bl_
            )
        return HierarchyResult(x, False, res, (), smin)

    def _smin_bound(self, A) -> float:
        """Lower bound on the smallest singular value of ``A`` (``m <= n`` rows), exact if small.

        ``det(A A^T)`` is the product of the squared singular values; with AM-GM on the other
        ``m - 1`` of them, ``s_min >= sqrt(det) / (|A|_F^2 / (m-1))^((m-1)/2)``. Below
        ``exact_below`` the exact value comes from the eigenvalues of ``A A^T``.
        """
        m = A.shape[0]
        G = A @ A.T
        if m == 1:
            return math.sqrt(max(float(G[0, 0]), 0.0))
        fro2 = float(G.trace())
        if fro2 <= 0.0:
            return 0.0
        det = float(np.linalg.det(G))
        bound = math.sqrt(max(det, 0.0)) / (fro2 / (m - 1)) ** (0.5 * (m - 1))
        if bound > self.exact_below:
            return bound
        return math.sqrt(max(float(np.linalg.eigvalsh(G)[0]), 0.0))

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
    def _solve_1d(h: float, g: float, nvec, v, lb, ub) -> float:
        """Exact minimiser of ``1/2 h z^2 + g z`` s.t. ``lb <= v + nvec z <= ub``."""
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
        z = -g / h
        return min(max(z, lo), hi)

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
        res = tuple(
            float("nan") if A is None else float(np.linalg.norm(A @ x - b)) for A, b in per_level
        )
        return HierarchyResult(x, failed, res, tuple(n for _ in per_level))
