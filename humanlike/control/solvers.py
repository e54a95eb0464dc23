"""QP backends with persistent workspaces, behind one ``solve`` call.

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

The strict task hierarchy that calls them is :mod:`humanlike.control.hierarchy`.
"""

from __future__ import annotations

import importlib.util
import logging
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from humanlike.control.exceptions import QPSolverError, UnknownSolverError

__all__ = [
    "QPBackend",
    "DaqpBackend",
    "ProxqpBackend",
    "OsqpBackend",
    "QuadprogBackend",
    "QpsolversBackend",
    "make_backend",
    "available_solvers",
    "DEFAULT_SOLVER",
]

log = logging.getLogger(__name__)

DEFAULT_SOLVER = "daqp"
"""Default backend: the fastest reliable one in ``benchmarks/qp_solvers.py`` (docs/control.md)."""

_BIG = 1e20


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
    """daqp (MIT): dual active-set solver, called through its native ``daqp.solve``.

    Args:
        primal_tol: daqp's primal feasibility tolerance. daqp's default, 1e-6, let a lower
            level of the hierarchy leave the box by up to 1e-6 rad/s; clipped back, that moved
            the velocity off the higher levels' null space (level 0's objective 1.5e-6 above
            the optimum, relative, on ``tests/test_qp_reference.random_problem`` seed 119).
    """

    name = "daqp"

    def __init__(self, primal_tol: float = 1e-10) -> None:
        super().__init__()
        import daqp

        self._daqp = daqp
        self.primal_tol = primal_tol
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
        x, _, flag, _ = self._daqp.solve(H, c, Am, upper, lower, sense, primal_tol=self.primal_tol)
        return x if flag > 0 else None


class ProxqpBackend(QPBackend):
    """proxsuite's ProxQP (BSD-2), dense, a persistent workspace per problem size, warm start."""

    name = "proxqp"

    def __init__(self, eps_abs: float = 1e-9, eps_infeasible: float = 1e-12) -> None:
        super().__init__()
        from proxsuite import proxqp

        self._proxqp = proxqp
        self._qps: dict[tuple[int, int], Any] = {}  # proxqp.dense.QP objects (untyped)
        self._eye: dict[int, NDArray] = {}
        self.eps_abs = eps_abs
        self.eps_infeasible = eps_infeasible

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
            eps_abs = self.eps_abs
            qp.settings.eps_abs = eps_abs
            qp.settings.eps_rel = 0.0
            # without the duality-gap test proxsuite stopped on a wrong active set (level-0
            # objective 2e-6 above the optimum, relative, in tests/test_qp_reference.py)
            qp.settings.check_duality_gap = True
            qp.settings.eps_duality_gap_abs = eps_abs
            qp.settings.eps_duality_gap_rel = 0.0
            # the hierarchy's QPs are feasible by construction: proxsuite's default
            # infeasibility tolerances (1e-4) declared feasible degenerate problems infeasible
            qp.settings.eps_primal_inf = self.eps_infeasible
            qp.settings.eps_dual_inf = self.eps_infeasible
            qp.settings.verbose = False
            qp.init(H, c, None, None, A, lower, upper)
            qp.solve()
            # warm start only once a previous result exists (proxsuite 0.8 crashes otherwise)
            qp.settings.initial_guess = self._proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            self._qps[key] = qp
        else:
            qp.update(H, c, None, None, A, lower, upper)
            qp.solve()
        info = qp.results.info
        if info.status != self._proxqp.QPSolverOutput.PROXQP_SOLVED:
            # on degenerate vertices proxsuite can stop with a premature infeasibility verdict
            # (or at its iteration limit) although its iterate meets both residuals to
            # 100 eps_abs: that iterate is used (the hierarchy clips it into the box)
            tol = 100.0 * self.eps_abs
            if not (info.pri_res <= tol and info.dua_res <= tol):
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
                max_iter=100_000,  # degenerate lower levels took 11000 (test_qp_reference)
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
        tol = 10.0 * self.eps
        if int(res.info.status_val) != self._solved and not (
            res.info.prim_res <= tol and res.info.dual_res <= tol
        ):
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
