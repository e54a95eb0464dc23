"""Every QP backend and mode of the task hierarchy against an independent dense reference.

The documented problem (``humanlike.control.hierarchy``): per priority level, the cost-weighted
least squares ``||sqrt(W_k)(J_k v - t_k)||^2`` under the hard box ``lb <= v <= ub`` and the
optimality of every level above; the optional joint-range level right after level 0 minimises
the squared violation ``dist(v, [soft_lb, soft_ub])^2``. The reference solves it here with
``scipy.optimize.lsq_linear`` (bounded-variable least squares), level by level: a level's
optimum is the unique value of its fitted rows, so each lower problem keeps the higher levels'
fitted values ``A_j v = A_j v_j*`` as extra rows weighted by ``HELD`` (checked below to change
nothing when ``HELD`` changes). The joint-range level is the bounded least squares
``||v - u||^2`` over ``v`` in the hard box and ``u`` in the joint-range box. The weighted mode is
one bounded least squares on all rows, level k weighted by ``level_weights[k]``, plus its
damping term.

Random problems: 7 joints, unequal per-row costs (1e-3 to 10), targets beyond the velocity box
(the box binds), rank-deficient levels (repeated rows, a level inside the span of level 0),
with and without the joint-range box. Every backend, daqp's hierarchical mode (in-place buffers
and the stacked call) and the level-by-level method, and the weighted mode: each level's
objective within ``TOL`` of the reference's (relative to ``1 + f_ref``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from humanlike.control import ControllerConfig, HumanlikeController
from humanlike.control.exceptions import QPSolverError
from humanlike.control.hierarchy import TaskHierarchy
from humanlike.control.solvers import available_solvers
from humanlike.control.tasks.task import Task

N = 7
HELD = 1e7
TOL = 1e-6  # on each level's objective f_k, relative to 1 + f_ref
SEEDS = range(24)


class RowsTask(Task):
    """A task with given rows: error ``-t`` (gain 1), Jacobian ``J``, per-row ``cost``."""

    def __init__(self, J, t, cost, fixed_rows: bool = True) -> None:
        super().__init__(cost=cost, gain=1.0)
        self.J, self.t = np.asarray(J, float), np.asarray(t, float)
        self.fixed_rows = fixed_rows

    def compute_error(self, state):
        return -self.t

    def compute_jacobian(self, state):
        return self.J

    def rows_dim(self, nv: int):
        return self.J.shape[0] if self.fixed_rows else None


def random_problem(seed: int):
    """``(levels of (J, t, cost), lb, ub, soft box or None)`` of one random test problem."""
    rng = np.random.default_rng(seed)
    kind = seed % 4

    def rows(m, scale):
        J = rng.normal(size=(m, N)) * rng.uniform(0.05, 2.0, size=(m, 1))
        return J, scale * rng.normal(size=m), rng.uniform(1e-3, 10.0, size=m)

    m0 = (6, 3, 6, 5)[kind]
    J0, t0, c0 = rows(m0, 10.0)  # a target the box cannot reach
    if kind == 2:  # rank-deficient level 0: a repeated row (rank 5 of 6)
        J0[5] = J0[0]
    levels = [(J0, t0, c0)]
    J1, t1, c1 = rows(2, 2.0)
    if kind == 3:  # level 1 in the span of level 0: fully decided by level 0
        J1 = rng.normal(size=(2, m0)) @ J0
    levels.append((J1, t1, c1))
    levels.append((np.eye(N), rng.normal(size=N), np.full(N, 1e-3)))  # posture-like
    ub = rng.uniform(0.2, 1.5, size=N)
    lb = -rng.uniform(0.2, 1.5, size=N)
    if seed % 5 == 0:  # a joint that must move: a box away from zero
        lb[0], ub[0] = 0.3, 0.9
    soft = None
    if seed % 2 == 0:
        slb = lb + rng.uniform(0.0, 0.6, size=N) * (ub - lb)
        sub = np.maximum(slb + 0.01, ub - rng.uniform(0.0, 0.6, size=N) * (ub - lb))
        soft = (slb, sub)
    return levels, lb, ub, soft


def weighted_rows(levels):
    return [(np.sqrt(c)[:, None] * J, np.sqrt(c) * t) for J, t, c in levels]


def reference(levels, lb, ub, soft, held=HELD):
    """Objective of each level at the lexicographic optimum: task levels, then the joint-range
    level (NaN without a soft box)."""
    rows = weighted_rows(levels)
    if soft is None:
        n_var, bounds = N, (lb, ub)
    else:  # variables (v, u): v in the hard box, u in the joint-range box
        n_var = 2 * N
        bounds = (np.concatenate([lb, soft[0]]), np.concatenate([ub, soft[1]]))
    lift = [(np.hstack([A, np.zeros((A.shape[0], n_var - N))]), b) for A, b in rows]
    order = list(lift)
    if soft is not None:
        order.insert(1, (np.hstack([np.eye(N), -np.eye(N)]), np.zeros(N)))
    held_A, held_b = np.zeros((0, n_var)), np.zeros(0)
    y = None
    for A, b in order:
        M = np.vstack([A, held * held_A])
        r = np.concatenate([b, held * held_b])
        y = lsq_linear(M, r, bounds=bounds, method="bvls", tol=1e-14, lsmr_tol=None).x
        held_A, held_b = np.vstack([held_A, A]), np.concatenate([held_b, A @ y])
    assert y is not None
    v = y[:N]
    return objectives(levels, v, soft)


def objectives(levels, v, soft):
    f = [float(np.sum((A @ v - b) ** 2)) for A, b in weighted_rows(levels)]
    if soft is None:
        return [*f, math.nan]
    viol = v - np.clip(v, soft[0], soft[1])
    return [*f, float(viol @ viol)]


def modes():
    out = [("daqp", True, True), ("daqp", True, False)]  # hierarchical: buffers, stacked
    out += [(s, False, True) for s in available_solvers()]  # level by level
    out.append(("qpsolvers:daqp", False, True))
    return out


def make_hierarchy(levels, solver, native, fixed_rows, **kw):
    tasks = [[RowsTask(J, t, c, fixed_rows)] for J, t, c in levels]
    try:
        return TaskHierarchy(tasks, solver=solver, native_hierarchy=native, **kw)
    except QPSolverError:
        pytest.skip(f"{solver} not installed")


_REFS: dict[int, list[float]] = {}


def ref_of(seed):
    if seed not in _REFS:
        levels, lb, ub, soft = random_problem(seed)
        _REFS[seed] = reference(levels, lb, ub, soft)
    return _REFS[seed]


def test_reference_is_insensitive_to_the_held_weight():
    """The reference's device (held rows weighted by HELD) does not decide its answer."""
    for seed in range(8):
        levels, lb, ub, soft = random_problem(seed)
        a = reference(levels, lb, ub, soft, held=HELD)
        b = reference(levels, lb, ub, soft, held=30 * HELD)
        np.testing.assert_allclose(a, b, rtol=1e-8, atol=1e-9)


def test_problems_exercise_box_costs_and_rank():
    """The random problems are the hard ones: the box binds, level 0 is not met, costs unequal."""
    binding = 0
    for seed in SEEDS:
        levels, lb, ub, soft = random_problem(seed)
        f = ref_of(seed)
        assert f[0] > 1e-2  # level 0 cannot be met
        free = np.linalg.lstsq(weighted_rows(levels)[0][0], weighted_rows(levels)[0][1])[0]
        binding += int(np.any((free < lb) | (free > ub)))
        assert np.ptp(levels[0][2]) > 1.0
    assert binding == len(SEEDS)


@pytest.mark.parametrize(("solver", "native", "fixed_rows"), modes())
def test_strict_hierarchy_matches_reference(solver, native, fixed_rows):
    worst = 0.0
    for seed in SEEDS:
        levels, lb, ub, soft = random_problem(seed)
        h = make_hierarchy(levels, solver, native, fixed_rows)
        res = h.solve(None, lb, ub, *(soft or (None, None)))
        assert not res.qp_failed
        assert h.native_failures == 0
        assert np.all(res.v >= lb - 1e-12) and np.all(res.v <= ub + 1e-12)
        f = objectives(levels, res.v, soft)
        f_ref = ref_of(seed)
        for k, (a, b) in enumerate(zip(f, f_ref, strict=True)):
            if math.isnan(b):
                continue
            gap = abs(a - b) / (1.0 + b)
            worst = max(worst, gap)
            assert gap <= TOL, f"seed {seed} level {k}: {a} vs reference {b}"
        # residuals: one per task level, at the returned v
        np.testing.assert_allclose(res.residuals, np.sqrt(f[:3]), rtol=1e-9, atol=1e-12)
    print(f"{solver} native={native} fixed_rows={fixed_rows}: worst relative gap {worst:.1e}")


@pytest.mark.parametrize("solver", [*available_solvers(), "qpsolvers:daqp"])
def test_weighted_mode_matches_reference(solver):
    weights = [1.0, 1e-2, 1e-4]
    for seed in SEEDS:
        levels, lb, ub, _ = random_problem(seed)
        h = make_hierarchy(levels, solver, False, True, priority="weighted", level_weights=weights)
        res = h.solve(None, lb, ub)
        assert not res.qp_failed
        rows = [
            (math.sqrt(w) * A, math.sqrt(w) * b)
            for w, (A, b) in zip(weights, weighted_rows(levels), strict=True)
        ]
        rows.append((math.sqrt(h.damping) * np.eye(N), np.zeros(N)))
        M, r = np.vstack([A for A, _ in rows]), np.concatenate([b for _, b in rows])
        v_ref = lsq_linear(M, r, bounds=(lb, ub), method="bvls", tol=1e-14, lsmr_tol=None).x
        f, f_ref = np.sum((M @ res.v - r) ** 2), np.sum((M @ v_ref - r) ** 2)
        assert abs(f - f_ref) <= TOL * (1.0 + f_ref), f"seed {seed}: {f} vs {f_ref}"


def _first_velocity(arm, q0, far: bool, priority: str = "strict", solver: str = "daqp", **costs):
    """``v_d`` of one controller step toward a target 0.3 m away (far) or 2 mm away, with the
    swivel target 0.5 rad from the current psi."""
    import pinocchio as pin

    from humanlike.control.limits import LimitConfig

    limits = LimitConfig(acceleration_limit=0.0)  # the velocity limits only
    cfg = ControllerConfig(priority=priority, solver=solver, limits=limits, **costs)
    ctrl = HumanlikeController(arm, cfg, q0=q0)
    T = arm.fk(q0)
    offset = np.array([0.0, 0.3, -0.15]) if far else np.array([0.0, 0.002, 0.0])
    R = T.rotation @ pin.exp3(np.array([0.4, 0.0, 0.0]) if far else np.zeros(3))
    out = ctrl.step(
        q0, np.zeros(7), pin.SE3(R, T.translation + offset), psi_hat=arm.swivel(q0) + 0.5
    )
    assert not out.info.qp_failed
    return out.v_d


@pytest.mark.parametrize("solver", ["daqp", "quadprog"])
def test_each_controller_cost_changes_the_solution_when_it_should(arm, q0, solver):
    """Strict priority: the hand's position/orientation costs weigh its rows against each other,
    so they decide the velocity where the box keeps the hand level from being met, and change
    nothing where it is met; a one-row level (swivel) or a uniformly weighted level (posture) is
    not changed by a scale of its cost. The weighted mode trades every level against the others,
    so each cost changes its solution."""
    if solver not in available_solvers():
        pytest.skip(f"{solver} not installed")
    base = _first_velocity(arm, q0, True, solver=solver)
    near = _first_velocity(arm, q0, False, solver=solver)
    for name, value in (("hand_orientation_cost", 0.1), ("hand_position_cost", 0.1)):
        moved = _first_velocity(arm, q0, True, solver=solver, **{name: value})
        assert np.max(np.abs(moved - base)) > 1.0, name  # [rad/s]
        # met: only the 1e-6 regularisation, now relatively larger, moves it (up to 2e-5)
        near2 = _first_velocity(arm, q0, False, solver=solver, **{name: value})
        np.testing.assert_allclose(near2, near, atol=1e-4, err_msg=name)
    for name, value in (("swivel_cost", 1e-2), ("posture_cost", 1e-1)):
        moved = _first_velocity(arm, q0, True, solver=solver, **{name: value})
        np.testing.assert_allclose(moved, base, atol=1e-9, err_msg=name)
    wbase = _first_velocity(arm, q0, True, "weighted", solver)
    for name, value in (
        ("hand_orientation_cost", 1e-3),
        ("hand_position_cost", 1e-3),
        ("swivel_cost", 1e2),
        ("posture_cost", 10.0),
    ):
        moved = _first_velocity(arm, q0, True, "weighted", solver, **{name: value})
        assert np.max(np.abs(moved - wbase)) > 1e-3, name


@pytest.mark.parametrize("use_swivel", [True, False])
def test_step_info_residuals_on_the_default_path(arm, q0, use_swivel):
    """``StepInfo.residuals``: one weighted residual per task level at ``v_d`` (NaN where the
    level's task is off), on the default daqp hierarchical path."""
    import pinocchio as pin

    ctrl = HumanlikeController(arm, ControllerConfig(use_swivel_task=use_swivel), q0=q0)
    st = ctrl.reference_state()
    T = arm.fk(q0)
    target = pin.SE3(T.rotation, T.translation + np.array([0.0, 0.2, 0.0]))  # beyond the box
    out = ctrl.step(q0, np.zeros(7), target, psi_hat=arm.swivel(q0) + 0.3)
    tasks = (ctrl.hand_task, ctrl.swivel_task, ctrl.posture_task)
    expected = [
        float(np.linalg.norm(A @ out.v_d - b)) if t.is_active(st) else math.nan
        for t in tasks
        for A, b in [t.compute_task_rows(st)]
    ]
    assert len(out.info.residuals) == 3
    np.testing.assert_allclose(out.info.residuals, expected, rtol=1e-9, atol=1e-12)
    assert out.info.residuals[0] > 1.0  # the hand level is not met: a real residual
    assert math.isnan(out.info.residuals[1]) != use_swivel


def test_equalise_rows_is_an_orthogonal_change_to_equal_norms():
    """The rows daqp sees: equal norms, the same least squares (``A^T A``, ``A^T b``, ``b^T b``
    unchanged), compiled and plain Python alike; a single row, equal rows and zero rows too."""
    from humanlike.control.hierarchy import _equalise_rows

    rng = np.random.default_rng(3)
    for trial in range(300):
        m = int(rng.integers(1, 9))
        A = rng.normal(size=(m, N)) * rng.uniform(1e-3, 10.0, size=(m, 1))
        b = rng.normal(size=m)
        if trial % 5 == 1 and m > 1:
            A[-1] = 0.0  # a zero-cost row
            b[-1] = 0.0
        if trial % 5 == 2 and m > 2:
            A[1], b[1] = A[0], b[0]  # a repeated row
        if trial % 5 == 3:
            m = min(m, N)
            A, b = np.sqrt(2.0) * np.eye(N)[:m], b[:m]  # already equal (posture rows)
        Aj, bj = A.copy(), b.copy()
        _equalise_rows(Aj, bj, 0, m, np.empty(m))
        Ap, bp = A.copy(), b.copy()
        _equalise_rows.py_func(Ap, bp, 0, m, np.empty(m))
        np.testing.assert_allclose(Aj, Ap, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(bj, bp, rtol=1e-12, atol=1e-12)
        norms = np.einsum("ij,ij->i", Aj, Aj)
        np.testing.assert_allclose(norms, np.mean(np.einsum("ij,ij->i", A, A)), rtol=1e-10)
        scale = 1.0 + np.abs(A.T @ A).max()
        np.testing.assert_allclose(Aj.T @ Aj, A.T @ A, atol=1e-12 * scale)
        np.testing.assert_allclose(Aj.T @ bj, A.T @ b, atol=1e-12 * scale * (1 + abs(b).max()))
        assert bj @ bj == pytest.approx(b @ b, rel=1e-12, abs=1e-15)
        if trial % 5 == 3:
            np.testing.assert_array_equal(Aj, A)  # nothing to do: rows untouched


DEGENERATE = Path(__file__).parent / "data" / "qp_range_degenerate.npz"


def degenerate_problem(name: str):
    """Problems 598 and 781 of the ``range`` family of ``benchmarks/qp_solvers.py`` (the
    controller's weighted rows of hand, swivel and posture, the velocity box and the joint-range
    box of a moving-target loop on the LWR4 with the hand target beyond reach), stored in
    ``tests/data/qp_range_degenerate.npz``: ``(levels of (A, b, cost 1), lb, ub, soft box)``."""
    z = np.load(DEGENERATE)
    levels = [
        (z[f"{name}_A{k}"], z[f"{name}_b{k}"], np.ones(z[f"{name}_b{k}"].shape)) for k in range(3)
    ]
    return levels, z[f"{name}_lb"], z[f"{name}_ub"], (z[f"{name}_soft_lb"], z[f"{name}_soft_ub"])


@pytest.mark.parametrize("name", ["p598", "p781"])
def test_degenerate_joint_range_case_matches_reference(name):
    """A violated joint-range row and the hard bound of the same joint both active at the optimum
    (joint 4 on its velocity bound, 2.4 rad/s below the joint-range box): daqp's hierarchical mode
    alone missed the swivel level's optimum there (residual 0.197 above it in p781, 0.073 in
    p598); solved again with the violating joints pinned, every backend and mode is within TOL
    of the reference on every level."""
    levels, lb, ub, soft = degenerate_problem(name)
    f_ref = reference(levels, lb, ub, soft)
    assert f_ref[1] < 1e-12 if name == "p781" else f_ref[1] > 0.1  # the swivel level's optimum
    # the degenerate pattern: a joint-range violation where the joint sits on its hard bound
    h = make_hierarchy(levels, "daqp", True, True)
    v = h.solve(None, lb, ub, *soft).v
    viol = v - np.clip(v, *soft)
    assert np.any((np.abs(viol) > 1.0) & ((v <= lb + 1e-6) | (v >= ub - 1e-6)))
    assert h.pinned_solves == 1
    for solver, native, fixed_rows in modes():
        h = make_hierarchy(levels, solver, native, fixed_rows)
        res = h.solve(None, lb, ub, *soft)
        assert not res.qp_failed and h.native_failures == 0
        f = objectives(levels, res.v, soft)
        for k, (a, b) in enumerate(zip(f, f_ref, strict=True)):
            assert abs(a - b) / (1.0 + b) <= TOL, f"{solver} {native} {fixed_rows} level {k}"
    # without the second, pinned solve daqp's hierarchical mode misses the swivel optimum: one
    # call of daqp on the same buffers (rows written, equalised, bounds filled)
    import daqp

    from humanlike.control.hierarchy import _levels_to_daqp

    h = make_hierarchy(levels, "daqp", True, True)
    A, views, bu, bl, sense, bps, W, meta, *_ = h._daqp_layout(None, N, True)
    for task, Av, bv in views:
        task.write_task_rows(None, Av, bv)
    _levels_to_daqp(W, meta, lb, ub, *soft)
    x = daqp.solve(None, None, A, bu, bl, sense, break_points=bps)[0]
    f = objectives(levels, np.clip(x, lb, ub), soft)
    assert f[1] - f_ref[1] > 1e-3
