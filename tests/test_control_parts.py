"""Smaller pieces of humanlike.control: mappings, wrenches, payload, options."""

import math

import numpy as np
import pinocchio as pin
import pytest

import humanlike
from humanlike.control import (
    ConstantWrench,
    ControllerConfig,
    HumanlikeController,
    SinusoidWrench,
    StepWrench,
    available_solvers,
)
from humanlike.control.adaptive import AdaptiveConfig, AdaptiveFuzzyCompensator
from humanlike.control.simulation import add_payload
from humanlike.control.tasks.swivel_task import wrap
from humanlike.control.teleop import HumanSwivelSource
from humanlike.exceptions import InvalidInputError


def test_wrap_matches_library():
    for a in np.linspace(-20, 20, 401):
        assert wrap(float(a)) == pytest.approx(float(humanlike.wrap_angle(a)), abs=1e-12)
    assert wrap(math.pi) == pytest.approx(math.pi)
    assert wrap(-math.pi) == pytest.approx(math.pi)


def test_human_swivel_source_inverts_the_teleop_mapping():
    seen = {}

    class Recorder:
        def predict_pose(self, position, rotation):
            seen["p"], seen["R"] = position, rotation
            return 0.3

    S = np.array([0.0, 0.0, 0.31])
    w_in_hand = np.array([0.0, 0.0, -0.078])
    scale, offset = 1.4, np.array([0.1, 0.0, 0.2])
    R_off = pin.utils.rpyToMatrix(0.1, 0.2, 0.3)
    src = HumanSwivelSource(Recorder(), S, w_in_hand, scale, offset, R_off)
    w_h = np.array([0.3, -0.1, -0.2])
    R_h = pin.utils.rpyToMatrix(-0.4, 0.5, 0.1)
    R = R_h @ R_off
    W = S + scale * w_h + offset
    p = W - R @ w_in_hand
    assert src(p, R) == 0.3
    np.testing.assert_allclose(seen["p"], w_h, atol=1e-12)
    np.testing.assert_allclose(seen["R"], R_h, atol=1e-12)
    with pytest.raises(InvalidInputError, match="predict_pose"):
        HumanSwivelSource(object(), S, w_in_hand, scale, offset, R_off)


def test_wrenches():
    assert np.allclose(ConstantWrench([1, 2, 3])(5.0), [1, 2, 3, 0, 0, 0])
    s = StepWrench([0, 15, 0], start=1.0, stop=2.0)
    assert s(0.5)[1] == 0 and s(1.5)[1] == 15 and s(2.5)[1] == 0
    sn = SinusoidWrench([1, 0, 0], frequency=1.0)
    assert sn(0.25)[0] == pytest.approx(1.0)
    with pytest.raises(InvalidInputError, match="force"):
        ConstantWrench([1, 2])


def test_payload_adds_mass(arm):
    m = add_payload(arm.model, arm.frame_id(arm.hand_frame), 0.5, (0, 0, 0.05))
    total = sum(i.mass for i in m.inertias)
    assert total == pytest.approx(sum(i.mass for i in arm.model.inertias) + 0.5)


def test_adaptive_basis_is_a_partition_of_unity(arm):
    ad = AdaptiveFuzzyCompensator(arm.lower, arm.upper, arm.effort_limit, AdaptiveConfig())
    rng = np.random.default_rng(0)
    for _ in range(20):
        phi = ad.basis(rng.uniform(arm.lower, arm.upper), rng.uniform(-3, 3, 7))
        np.testing.assert_allclose(phi.sum(axis=1), 1.0)
        assert np.all(phi >= 0)


def test_adaptive_weights_stay_bounded_with_sigma_modification(arm, q0):
    ad = AdaptiveFuzzyCompensator(arm.lower, arm.upper, arm.effort_limit, AdaptiveConfig())
    q = q0
    e = np.full(7, 1e-3)
    for _ in range(20000):
        tau = ad.step(q, np.zeros(7), e, np.zeros(7), 1e-3)
    # constant error: weights converge to phi s / sigma, never diverge; tau is clipped
    assert np.all(np.isfinite(ad.weights_))
    assert np.all(np.abs(tau) <= ad.limit + 1e-12)


@pytest.mark.parametrize("solver", available_solvers())
def test_controller_runs_with_every_solver(arm, solver, q0):
    ctrl = HumanlikeController(arm, ControllerConfig(solver=solver), q0=q0)
    q, v = ctrl.q_d.copy(), np.zeros(7)
    T = arm.fk(q)
    T.translation += np.array([0.02, 0.01, -0.01])
    for _ in range(200):
        out = ctrl.step(q, v, T, psi_hat=1.4)
        q, v = out.q_d, out.v_d
        assert not out.info.qp_failed
    assert np.linalg.norm(arm.fk(q).translation - T.translation) < 1e-3


def test_weighted_priority_option(arm, q0):
    """``priority="weighted"``: one bounded least squares on every level's rows, level k weighted
    by ``level_weights[k]`` (default ``100^-k``), plus the damping term. It equals that problem
    solved here by scipy's bounded least squares, and, against the strict hierarchy on a
    conflict (the swivel target 1 rad away, the velocity box active), it gives up some hand
    accuracy for the swivel task and reaches a lower weighted objective.
    """
    from scipy.optimize import lsq_linear

    from humanlike.control import TaskHierarchy

    ctrl = HumanlikeController(arm, ControllerConfig(priority="weighted"), q0=q0)
    q_d, v_d = ctrl.q_d.copy(), ctrl.v_d.copy()
    st = ctrl.kin.compute(q_d.copy())
    lb, ub = ctrl._box(q_d, v_d)
    out = ctrl.step(q_d, np.zeros(7), arm.fk(q_d), psi_hat=arm.swivel(q_d) + 1.0)
    h = ctrl.hierarchy
    assert h.level_weights == [1.0, 1e-2, 1e-4]
    rows, rhs = [], []
    for w, tasks in zip(h.level_weights, h.levels, strict=True):
        for t in tasks:
            A, b = t.compute_task_rows(st)
            rows.append(np.sqrt(w) * A)
            rhs.append(np.sqrt(w) * b)
    rows.append(np.sqrt(h.damping) * np.eye(7))
    rhs.append(np.zeros(7))
    A_all, b_all = np.vstack(rows), np.concatenate(rhs)
    ref = lsq_linear(A_all, b_all, bounds=(lb, ub), method="bvls", tol=1e-14).x
    np.testing.assert_allclose(out.v_d, ref, atol=1e-9)
    assert np.count_nonzero((ref <= lb + 1e-9) | (ref >= ub - 1e-9)) >= 2  # the box binds

    # the strict hierarchy (level by level: the exact lexicographic optimum) on the same rows
    strict = TaskHierarchy(h.levels, solver="daqp", damping=h.damping, native_hierarchy=False)
    v_s = strict.solve(st, lb, ub).v

    def residual(task, v):
        A, b = task.compute_task_rows(st)
        return float(np.linalg.norm(A @ v - b))

    def objective(v):
        return float(np.sum((A_all @ v - b_all) ** 2))

    hand_s, hand_w = residual(ctrl.hand_task, v_s), residual(ctrl.hand_task, out.v_d)
    assert hand_s < 1e-9 < 1e-3 < hand_w  # strict keeps the hand exact, weighted trades it
    assert residual(ctrl.swivel_task, out.v_d) < residual(ctrl.swivel_task, v_s) - 1e-3
    assert objective(out.v_d) < objective(v_s) - 1e-4
    with pytest.raises(ValueError, match="priority"):
        HumanlikeController(arm, ControllerConfig(priority="first"))


def test_swivel_task_can_be_switched_off(arm, q0):
    ctrl = HumanlikeController(arm, ControllerConfig(use_swivel_task=False), q0=q0)
    psi0 = arm.swivel(ctrl.q_d)
    q, v = ctrl.q_d.copy(), np.zeros(7)
    T = arm.fk(q)
    for _ in range(300):
        out = ctrl.step(q, v, T, psi_hat=psi0 + 0.5)
        q, v = out.q_d, out.v_d
    assert not out.info.swivel_active
    assert abs(arm.swivel(q) - psi0) < 0.05


@pytest.mark.slow
def test_teleop_with_a_fitted_swivel_model(arm, tmp_path):
    from humanlike.control.scenarios import ScenarioConfig, run_scenario

    model = humanlike.fit_swivel(max_epochs=2, seed=0)
    path = model.save(tmp_path / "dcnn.safetensors")
    r = run_scenario(arm, ScenarioConfig(name="teleop", duration=4.0, swivel_model=str(path)))
    m = r.metrics
    assert m["nan_count"] == 0 and m["joint_limit_violations"] == 0
    assert m["hand_pos_rmse_m"] <= 1.05 * m["without_swivel_hand_pos_rmse_m"]
    assert m["swivel_source_failures"] == 0


def test_adaptive_step_equals_direct_law(arm):
    """tau_F and W of step() (basis held between evaluations) follow the direct law
    W <- W exp(-dt Gamma sigma) + dt Gamma phi s (exact leakage, Euler learning term)."""
    cfg = AdaptiveConfig()
    ad = AdaptiveFuzzyCompensator(arm.lower, arm.upper, arm.effort_limit, cfg)
    W = np.zeros_like(ad.centres_q_)
    gamma = np.asarray(cfg.gamma)[:, None]
    rng = np.random.default_rng(1)
    mid = 0.5 * (arm.lower + arm.upper)
    dt, phi = 1e-3, None
    for k in range(2000):
        q_d = mid + 0.4 * np.sin(1e-3 * k * np.arange(1, 8))
        v_d = 0.3 * np.cos(1e-3 * k * np.arange(1, 8))
        e, e_dot = rng.normal(0, 1e-3, 7), rng.normal(0, 1e-2, 7)
        tau = ad.step(q_d, v_d, e, e_dot, dt)
        if k % cfg.basis_every == 0:
            phi = ad.basis(q_d, v_d)
        want = np.clip((W * phi).sum(axis=1), -ad.limit, ad.limit)
        np.testing.assert_allclose(tau, want, atol=1e-12)
        s = e_dot + cfg.lambda_ * e
        W = W * np.exp(-dt * gamma * cfg.sigma) + dt * gamma * phi * s[:, None]
    np.testing.assert_allclose(ad.weights_, W, atol=1e-12)
