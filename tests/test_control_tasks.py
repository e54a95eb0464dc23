"""Tasks, kinematics and the strict QP hierarchy of humanlike.control."""

import re

import numpy as np
import pinocchio as pin
import pytest

import humanlike
from humanlike.control.hierarchy import TaskHierarchy
from humanlike.control.kinematics import ArmKinematics
from humanlike.control.limits import LimitConfig, velocity_box
from humanlike.control.solvers import available_solvers, make_backend
from humanlike.control.tasks import HandPoseTask, PostureTask, SwivelTask, Task, as_target_pose
from humanlike.exceptions import InvalidInputError


@pytest.fixture(scope="module")
def kin(arm):
    return ArmKinematics(arm)


def _q(arm, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.6 * arm.lower, 0.6 * arm.upper)


def _tasks(arm, q):
    hand = HandPoseTask(gain=2.0)
    R = pin.utils.rpyToMatrix(0.1, 1.2, -0.3)
    hand.set_target(pin.SE3(R, np.array([0.4, 0.1, 0.5])))
    sw = SwivelTask()
    sw.set_target(0.7)
    post = PostureTask(np.zeros(7))
    return hand, sw, post


def test_swivel_matches_foundation(arm, kin):
    for seed in range(20):
        q = _q(arm, seed)
        st = kin.compute(q)
        psi, J = arm.swivel_and_jacobian(q)
        assert st.psi == pytest.approx(psi, abs=1e-12)
        np.testing.assert_allclose(st.swivel_jacobian, J, atol=1e-10)


@pytest.mark.parametrize("which", [0, 1, 2])
def test_task_jacobians_finite_differences(arm, kin, which):
    eps = 1e-6
    for seed in range(5):
        q = _q(arm, seed)
        task = _tasks(arm, q)[which]
        J = task.compute_jacobian(kin.compute(q))
        Jfd = np.zeros_like(J)
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = eps
            ep = task.compute_error(kin.compute(q + dq))
            em = task.compute_error(kin.compute(q - dq))
            Jfd[:, i] = (ep - em) / (2 * eps)
        np.testing.assert_allclose(J, Jfd, atol=1e-6)


def test_hand_rows_fused_equal_generic(arm, kin):
    q = _q(arm, 3)
    hand = _tasks(arm, q)[0]
    st = kin.compute(q)
    A, b = hand.compute_task_rows(st)
    w = np.sqrt(hand.cost)
    np.testing.assert_allclose(A, w[:, None] * hand.compute_jacobian(st), atol=1e-12)
    np.testing.assert_allclose(b, w * hand.compute_velocity_target(st), atol=1e-12)


def _exactly(message: str):
    return pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$")


def test_target_validation_messages():
    with _exactly(
        "Expected target to be a pinocchio.SE3 or a 4x4 homogeneous matrix, got shape (3, 3)"
    ):
        as_target_pose(np.eye(3))
    T = np.eye(4)
    T[0, 3] = np.nan
    with _exactly("Expected target to be finite, got NaN/inf entries"):
        as_target_pose(T)
    T = np.eye(4)
    T[:3, :3] *= 2
    with _exactly(
        "Expected the rotation block of target to be a rotation matrix (R^T R = I, det = +1)"
    ):
        as_target_pose(T)
    with _exactly("Expected psi_hat to be a finite scalar [rad], got nan"):
        SwivelTask().set_target(float("nan"))
    with _exactly("Expected psi_hat rate to be a finite scalar [rad/s], got inf"):
        SwivelTask().set_target(0.0, float("inf"))
    with _exactly("Expected target posture to have shape (n,) [rad], got shape (2, 2)"):
        PostureTask(np.zeros((2, 2)))
    with _exactly("Expected twist to have shape (6,) [m/s, rad/s], got shape (3,)"):
        HandPoseTask().set_target(np.eye(4), np.zeros(3))


def _box(arm, q):
    return velocity_box(q, arm.lower, arm.upper, arm.velocity_limit, LimitConfig(), 1e-3)


@pytest.mark.parametrize("solver", available_solvers())
def test_priority_main_task_unaffected(arm, kin, solver):
    """With conflicting tasks, the hand task's velocity (hence its error) is that of it alone."""
    for seed in range(10):
        q = _q(arm, seed)
        hand, sw, post = _tasks(arm, q)
        sw.set_target(float(humanlike.wrap_angle(kin.compute(q).psi + 2.0)))  # conflicts
        st = kin.compute(q)
        lb, ub = _box(arm, q)
        alone = TaskHierarchy([[hand]], solver=solver).solve(st, lb, ub)
        both = TaskHierarchy([[hand], [sw], [post]], solver=solver).solve(st, lb, ub)
        J = hand.compute_jacobian(st)
        np.testing.assert_allclose(J @ both.v, J @ alone.v, atol=1e-5)
        assert not both.qp_failed
        assert np.all(both.v >= lb - 1e-7) and np.all(both.v <= ub + 1e-7)
        # the weighted mode does not give that guarantee: the swivel task disturbs the hand
        weighted = TaskHierarchy(
            [[hand], [sw]], solver=solver, priority="weighted", level_weights=[1.0, 1.0]
        ).solve(st, lb, ub)
        assert np.linalg.norm(J @ weighted.v - J @ alone.v) > 1e-6


def test_priority_over_a_trajectory(arm, kin):
    """Integrated kinematically, the hand error with the swivel task equals the one without."""
    q0 = arm.ik(pin.SE3(pin.utils.rpyToMatrix(0, np.pi / 2, 0), np.array([0.55, 0, 0.5])), 1.2)
    target = pin.SE3(pin.utils.rpyToMatrix(0.2, 1.4, 0.1), np.array([0.5, 0.1, 0.45]))
    errs = []
    for with_swivel in (False, True):
        hand = HandPoseTask()
        hand.set_target(target)
        sw = SwivelTask()
        sw.set_target(2.0)
        levels = [[hand], [sw]] if with_swivel else [[hand]]
        h = TaskHierarchy(levels)
        q = q0.copy()
        e = []
        for _ in range(300):
            st = kin.compute(q)
            e.append(np.linalg.norm(hand.compute_error(st)[:3]))
            q = q + h.solve(st, *_box(arm, q)).v * 1e-3
        errs.append(np.array(e))
        if with_swivel:
            assert abs(kin.compute(q).psi - 2.0) < abs(kin.compute(q0).psi - 2.0)
    np.testing.assert_allclose(errs[1], errs[0], atol=2e-5)


def test_limits_box_contains_return_motion(arm):
    q = arm.upper + 0.1
    lb, ub = _box(arm, q)
    assert np.all(lb <= ub)
    assert np.all(lb < 0)


def test_backends_agree(arm, kin):
    q = _q(arm, 1)
    hand = _tasks(arm, q)[0]
    st = kin.compute(q)
    A, b = hand.compute_task_rows(st)
    H = A.T @ A + 1e-6 * np.eye(7)
    c = -(A.T @ b)
    lb, ub = -0.2 * np.ones(7), 0.2 * np.ones(7)
    sols = [make_backend(s).solve(H, c, None, lb, ub) for s in available_solvers()]
    for x in sols[1:]:
        np.testing.assert_allclose(x, sols[0], atol=1e-4)
    with pytest.raises(humanlike.control.exceptions.UnknownSolverError, match="expected one of"):
        make_backend("nope")


@pytest.mark.parametrize("twist", [None, np.array([0.1, -0.2, 0.05, 0.3, -0.1, 0.2])])
@pytest.mark.parametrize("cost", [(1.0, 0.5), ([1.0, 2.0, 0.5], [0.5, 0.2, 1.0])])
def test_in_place_rows_match_generic_rows(arm, kin, twist, cost):
    """write_task_rows (the control loop's path) gives the rows of compute_task_rows and of
    the generic definition sqrt(W) (J, b)."""
    q = _q(arm, 4)
    hand, sw, post = _tasks(arm, q)
    hand.cost = np.concatenate([np.broadcast_to(cost[0], 3), np.broadcast_to(cost[1], 3)])
    st = kin.compute(q)
    p, R = as_target_pose(pin.SE3(pin.utils.rpyToMatrix(0.3, 1.0, -0.2), np.array([0.4, 0, 0.5])))
    hand.set_target_trusted(p, R, twist)
    for task in (hand, sw, post):
        A, b = task.compute_task_rows(st)
        A2, b2 = np.full_like(A, np.nan), np.full_like(b, np.nan)
        task.write_task_rows(st, A2, b2)
        A3, b3 = Task.compute_task_rows(task, st)
        np.testing.assert_allclose(A, A3, atol=1e-12)
        np.testing.assert_allclose(b, b3, atol=1e-12)
        np.testing.assert_allclose(A2, A, atol=1e-12)
        np.testing.assert_allclose(b2, b, atol=1e-12)


def test_daqp_in_place_hierarchy_equals_stacked(arm, kin):
    """The buffered daqp path gives the solution of the stacked (generic) call, with the
    joint-range level, with the swivel task active or switched off."""
    h = TaskHierarchy([], solver="daqp")
    for seed in range(30):
        q = _q(arm, seed)
        hand, sw, post = _tasks(arm, q)
        sw.active = seed % 3 != 0
        sw.set_target(float(humanlike.wrap_angle(kin.compute(q).psi + 1.0)))
        h.levels = [[hand], [sw], [post]]
        h._layout_cache.clear()
        h._stacked_cache.clear()
        h._flat_tasks = None
        st = kin.compute(q)
        lb, ub = _box(arm, q)
        slb, sub = 0.5 * lb, 0.5 * ub
        for soft in ((None, None), (slb, sub)):
            a = h._solve_daqp_hqp(st, lb, ub, *soft)
            b = h._solve_daqp_hqp_generic(st, lb, ub, *soft)
            assert a is not None and b is not None
            np.testing.assert_allclose(a.v, b.v, atol=1e-9)
            np.testing.assert_allclose(a.residuals, b.residuals, atol=1e-9)
            assert a.min_singular == pytest.approx(b.min_singular, rel=1e-9)


def test_box_pair_equals_two_boxes(arm):
    from humanlike.control.limits import VelocityBox, VelocityBoxPair

    cfg = LimitConfig()
    for elbow in (None, (3, 0.0)):
        hard = VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg, 1e-3, elbow=elbow)
        soft = VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg, 1e-3, True)
        pair = VelocityBoxPair(hard, soft)
        rng = np.random.default_rng(0)
        for k in range(200):
            q = rng.uniform(arm.lower - 0.1, arm.upper + 0.1)
            if k % 2:
                q[3] = rng.uniform(-0.3, 0.3)  # near the stretched elbow
            v = rng.uniform(-2.0, 2.0, 7)
            for vp in (None, v):
                got = pair(q, vp)
                want = (*hard(q, vp), *soft(q))
                for a, b in zip(got, want, strict=True):
                    np.testing.assert_array_equal(a, b)


def test_the_hard_box_keeps_the_elbow_off_straight_on_its_side(arm):
    """With the stretched-elbow bound (joint 4 straight at 0, margin 0.1 rad) a step of the box
    never ends closer than the margin to 0 from outside, pushes out from inside, and never
    crosses 0; the other joints keep the plain box."""
    from humanlike.control.limits import VelocityBox

    cfg, dt = LimitConfig(), 1e-3
    plain = VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg, dt)
    guard = VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg, dt, elbow=(3, 0.0))
    q = 0.5 * (arm.lower + arm.upper)
    for x in np.linspace(-0.4, 0.4, 81):
        q[3] = x
        lb, ub = guard(q)
        lb0, ub0 = plain(q)
        np.testing.assert_array_equal(np.delete(lb, 3), np.delete(lb0, 3))
        np.testing.assert_array_equal(np.delete(ub, 3), np.delete(ub0, 3))
        assert lb[3] <= ub[3]
        lo_end, hi_end = x + lb[3] * dt, x + ub[3] * dt  # where one step can take joint 4
        if x >= 0.0:
            assert lo_end >= min(x, 0.1) - 1e-12 and lo_end >= 0.0
            if x < 0.1:
                assert lb[3] > 0.0  # pushed out of the margin
        else:
            assert hi_end <= max(x, -0.1) + 1e-12 and hi_end < 0.0
            if x > -0.1:
                assert ub[3] < 0.0
