"""The controller never crashes nor outputs NaN: random, unreachable, singular and NaN inputs."""

import re

import numpy as np
import pinocchio as pin
import pytest

from humanlike.control import ControllerConfig, HumanlikeController
from humanlike.control.solvers import QPBackend
from humanlike.exceptions import InvalidInputError


def _random_pose(rng):
    R = pin.exp3(rng.normal(size=3) * 2.0)
    p = rng.uniform(-1.5, 1.5, 3)  # many targets far beyond the 0.87 m reach
    return pin.SE3(R, p)


def test_thousands_of_random_targets(arm, q0):
    rng = np.random.default_rng(0)
    ctrl = HumanlikeController(arm, q0=q0, swivel_source=lambda p, R: float(p[1]))
    q, v = ctrl.q_d.copy(), np.zeros(7)
    n_nan = n_unreach = 0
    for i in range(3000):
        if i % 100 == 0:  # jump to a new random target now and then, hold it in between
            T = _random_pose(rng)
        target = T.homogeneous.copy()
        if rng.random() < 0.05:
            target[rng.integers(0, 3), rng.integers(0, 4)] = np.nan
            with pytest.raises(InvalidInputError, match="finite"):
                ctrl.step(q, v, target)
            n_nan += 1
            continue
        psi_hat = None if rng.random() < 0.5 else float(rng.uniform(-4, 4))
        out = ctrl.step(q, v, target, psi_hat=psi_hat)
        assert out.tau.shape == (7,)
        assert np.all(np.isfinite(out.tau))
        assert np.all(np.abs(out.tau) <= arm.effort_limit + 1e-9)
        assert np.all(out.q_d >= arm.lower - 1e-12) and np.all(out.q_d <= arm.upper + 1e-12)
        assert np.all(np.isfinite(out.v_d))
        n_unreach += out.info.unreachable
        q, v = out.q_d, out.v_d  # perfect tracking: the outer layer is exercised hard
    assert n_nan > 50 and n_unreach > 100


def test_singular_stretched_start_is_flagged_not_nan(arm):
    ctrl = HumanlikeController(arm, q0=np.zeros(7))
    target = arm.fk(np.zeros(7))
    flags = []
    for _ in range(50):
        out = ctrl.step(np.zeros(7), np.zeros(7), target, psi_hat=1.0)
        assert np.all(np.isfinite(out.tau))
        flags.append((out.info.singular, out.info.swivel_degenerate))
    assert flags[0] == (True, True)


def test_wrong_shapes_and_nans_raise_clear_errors(arm, q0):
    ctrl = HumanlikeController(arm, q0=q0)
    q, v = ctrl.q_d.copy(), np.zeros(7)
    T = arm.fk(q)

    def exactly(message: str):
        return pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$")

    with exactly("Expected q to have shape (7,) [rad], got shape (6,)"):
        ctrl.step(np.zeros(6), v, T)
    with exactly(f"Expected v to be finite [rad/s], got {np.full(7, np.nan)}"):
        ctrl.step(q, np.full(7, np.nan), T)
    with exactly("Expected q to be a numeric array of shape (7,) [rad], got str"):
        ctrl.step("q", v, T)
    with exactly(
        "Expected target to be a pinocchio.SE3 or a 4x4 homogeneous matrix, got shape (3, 3)"
    ):
        ctrl.step(q, v, np.eye(3))
    with exactly("Expected twist to have shape (6,) [m/s, rad/s], got shape (3,)"):
        ctrl.step(q, v, T, twist=np.zeros(3))
    with exactly("Expected psi_hat to be a finite scalar [rad], got nan"):
        ctrl.step(q, v, T, psi_hat=float("nan"))
    with exactly("Expected psi_hat to be a finite scalar [rad], got '1.0'"):
        ctrl.step(q, v, T, psi_hat="1.0")
    with pytest.raises(InvalidInputError, match="swivel_source"):
        HumanlikeController(arm, swivel_source=3.0)
    out = ctrl.step(q, v, T)  # still works after the errors
    assert np.all(np.isfinite(out.tau))


class _FailingBackend(QPBackend):
    name = "failing"

    def _solve(self, H, c, A, lower, upper):
        return None


def test_infeasible_qp_falls_back_and_flags(arm, q0):
    cfg = ControllerConfig()
    cfg.solver = _FailingBackend()
    ctrl = HumanlikeController(arm, cfg, q0=q0)
    q = ctrl.q_d.copy()
    T = arm.fk(q)
    T.translation += np.array([0.05, 0, 0])
    out = ctrl.step(q, np.zeros(7), T)
    assert out.info.qp_failed
    assert np.all(np.isfinite(out.tau)) and np.all(np.isfinite(out.v_d))
    assert np.linalg.norm(out.v_d) > 0  # the fallback still moves toward the target


def test_failing_swivel_source_is_flagged(arm, q0):
    def bad(p, R):
        raise RuntimeError("model exploded")

    ctrl = HumanlikeController(arm, q0=q0, swivel_source=bad)
    out = ctrl.step(ctrl.q_d.copy(), np.zeros(7), arm.fk(ctrl.q_d))
    assert out.info.swivel_source_failed
    assert np.all(np.isfinite(out.tau))
    ctrl2 = HumanlikeController(arm, q0=q0, swivel_source=lambda p, R: float("nan"))
    assert ctrl2.step(ctrl2.q_d.copy(), np.zeros(7), arm.fk(ctrl2.q_d)).info.swivel_source_failed


def test_joint_limits_hold_when_pushed_toward_them(arm, q0):
    from humanlike.control.simulation import ConstantWrench, SimulationConfig, simulate

    ctrl = HumanlikeController(arm, q0=q0)
    T = arm.fk(q0)
    p, R = T.translation.copy() + np.array([0.6, 0.0, 0.0]), T.rotation.copy()  # unreachable
    res = simulate(
        ctrl,
        q0,
        lambda t: (p, R, np.zeros(6)),
        SimulationConfig(duration=1.0),
        wrench=ConstantWrench([0.0, 0.0, -30.0]),
    )
    assert np.all(np.isfinite(res.tau))
    assert res.unreachable.any()
    assert np.all(res.q_d >= arm.lower) and np.all(res.q_d <= arm.upper)
