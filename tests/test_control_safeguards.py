"""Configurations that used to break the controller silently: a leakage step that diverged, an
adaptive term that went NaN, the singular default start, gains and margins out of range, raw
exceptions for a wrong ``arm``, a swivel source flooding the log."""

import logging
import math
import re

import numpy as np
import pinocchio as pin
import pytest

import humanlike
from humanlike.control import ControllerConfig, HumanlikeController
from humanlike.control.adaptive import AdaptiveConfig, AdaptiveFuzzyCompensator
from humanlike.control.limits import LimitConfig
from humanlike.control.simulation import SimulationConfig, StepWrench, simulate
from humanlike.exceptions import InvalidInputError, RobotModelError

LOG = "humanlike.control.controller"


def exactly(cls, message: str):
    return pytest.raises(cls, match=f"^{re.escape(message)}$")


@pytest.fixture(scope="module")
def panda():
    return humanlike.load_robot("panda")


def test_large_leakage_decays_instead_of_diverging(arm):
    """dt Gamma sigma = 6 (sigma = 1 at 1 kHz): forward Euler multiplied W by -5 per cycle; the
    exact decay keeps W at the fixed point of W = W exp(-6) + dt Gamma phi s."""
    cfg = AdaptiveConfig(sigma=1.0)
    ad = AdaptiveFuzzyCompensator(arm.lower, arm.upper, arm.effort_limit, cfg)
    mid = 0.5 * (arm.lower + arm.upper)
    e = np.full(7, 1e-2)
    for _ in range(500):
        tau = ad.step(mid, np.zeros(7), e, np.zeros(7), 1e-3)
    phi = ad.basis(mid, np.zeros(7))
    g = 1e-3 * np.asarray(cfg.gamma)[:, None]
    fixed = g * phi * (cfg.lambda_ * e)[:, None] / (1.0 - np.exp(-g * cfg.sigma))
    np.testing.assert_allclose(ad.weights_, fixed, rtol=1e-9)
    assert np.all(np.abs(tau) <= ad.limit) and ad.resets_ == 0


def _push_run(arm, adaptive: AdaptiveConfig, duration: float = 1.5):
    """The impedance scenario's push (15 N from t = 0.5 s) while holding the start pose."""
    q0 = np.array(arm.home, dtype=float)
    T0 = arm.fk(q0)
    p0, R0 = T0.translation.copy(), T0.rotation.copy()
    ctrl = HumanlikeController(arm, ControllerConfig(adaptive=adaptive), q0=q0)
    res = simulate(
        ctrl,
        q0,
        lambda t: (p0, R0, np.zeros(6)),
        SimulationConfig(duration=duration),
        None,
        StepWrench([0.0, 15.0, 0.0], start=0.5),
    )
    return ctrl, res


def test_large_leakage_in_closed_loop_stays_near_the_plain_impedance(arm):
    _, off = _push_run(arm, AdaptiveConfig(enabled=False))
    _, leaky = _push_run(arm, AdaptiveConfig(sigma=1.0))
    rms_off = math.sqrt(np.mean(off.hand_pos_err**2))
    rms_leaky = math.sqrt(np.mean(leaky.hand_pos_err**2))
    assert rms_leaky <= 1.2 * rms_off  # (before: 0.66 m against 4 mm)
    assert int(np.asarray(leaky.limit_hits).sum()) == 0
    assert np.all(np.isfinite(leaky.tau)) and np.all(np.isfinite(leaky.tau_F))


def test_huge_adaptation_gain_never_gives_nan_torque(arm):
    ctrl, res = _push_run(arm, AdaptiveConfig(gamma=(1e9,) * 7), duration=1.0)
    assert np.all(np.isfinite(res.tau)) and np.all(np.isfinite(res.tau_F))
    assert np.all(np.abs(res.tau_F) <= 0.5 * arm.effort_limit + 1e-9)
    assert np.all(np.abs(res.tau) <= arm.effort_limit + 1e-9)
    assert np.all(np.isfinite(res.q))


def test_overflowed_weights_are_reset_and_only_that_tau_F_dropped(arm, q0, caplog):
    ctrl = HumanlikeController(arm, q0=q0)
    q, T = ctrl.q_d.copy(), arm.fk(q0)
    for _ in range(20):  # let the weights learn something
        out = ctrl.step(q + 1e-3, np.zeros(7), T)
    W_before = ctrl.adaptive.weights_.copy()
    assert np.all(W_before[:, :] != 0.0)
    with caplog.at_level(logging.WARNING, logger=LOG):
        ctrl.adaptive.weights_[2, 0] = np.inf  # what an overflow leaves
        out = ctrl.step(q + 1e-3, np.zeros(7), T)
        assert out.info.adaptive_reset and ctrl.adaptive_resets == 1
        assert out.tau_F[2] == 0.0 and np.all(out.tau_F[[0, 1, 3, 4, 5, 6]] != 0.0)
        assert np.all(np.isfinite(out.tau)) and np.all(np.isfinite(ctrl.adaptive.weights_))
        ctrl.adaptive.weights_[4, :] = np.nan
        out = ctrl.step(q + 1e-3, np.zeros(7), T)
        assert out.info.adaptive_reset and out.tau_F[4] == 0.0 and ctrl.adaptive_resets == 2
        out = ctrl.step(q + 1e-3, np.zeros(7), T)
        assert not out.info.adaptive_reset
    assert sum("adaptive term" in r.getMessage() for r in caplog.records) == 1  # logged once


def test_basis_is_finite_far_from_narrow_velocity_centres(arm):
    """v_c = 1 mrad/s with v_d = 2 rad/s: every membership used to underflow (0 / 0)."""
    ad = AdaptiveFuzzyCompensator(arm.lower, arm.upper, arm.effort_limit, AdaptiveConfig(v_c=1e-3))
    phi = ad.basis(0.5 * (arm.lower + arm.upper), np.full(7, 2.0))
    np.testing.assert_allclose(phi.sum(axis=1), 1.0)
    assert np.all(np.isfinite(phi))


def test_basis_equals_its_formula(arm):
    """_basis_kernel (shifted exponents) against exp(-dq^2/(2 w_q^2) - dv^2/(2 w_v^2)) / sum."""
    ad = AdaptiveFuzzyCompensator(arm.lower, arm.upper, arm.effort_limit, AdaptiveConfig())
    rng = np.random.default_rng(3)
    for _ in range(20):
        q_d, v_d = rng.uniform(arm.lower, arm.upper), rng.uniform(-1.0, 1.0, 7)
        dq = q_d[:, None] - ad.centres_q_
        dv = v_d[:, None] - ad.centres_v_[None, :]
        mu = np.exp(-(dq**2) / (2 * ad.width_q[:, None] ** 2) - dv**2 / (2 * ad.width_v**2))
        np.testing.assert_allclose(ad.basis(q_d, v_d), mu / mu.sum(axis=1, keepdims=True),
                                   rtol=1e-12, atol=1e-15)  # fmt: skip


def test_tiny_velocity_centre_range_is_refused():
    with exactly(
        InvalidInputError,
        "Expected AdaptiveConfig.v_c with a velocity membership width 2 v_c / "
        "(velocity_rules - 1) >= 1e-06 [rad/s], got v_c=1e-300 with velocity_rules=3 "
        "(width 1e-300)",
    ):
        AdaptiveConfig(v_c=1e-300)


@pytest.mark.parametrize("name", ["kuka_lwr4", "panda"])
def test_default_start_is_the_first_measured_q(name, arm, panda):
    robot = arm if name == "kuka_lwr4" else panda
    home = np.array(robot.home, dtype=float)
    ctrl = HumanlikeController(robot)
    np.testing.assert_array_equal(ctrl.q_d, home)  # before the first step
    out = ctrl.step(home, np.zeros(7), robot.fk(home))
    assert not out.info.saturated.any() and not out.info.singular
    assert np.max(np.abs(out.q_d - home)) < 1e-9
    # elsewhere: the reference starts at the measured q, not at home
    q = home + 0.1
    ctrl = HumanlikeController(robot)
    out = ctrl.step(q, np.zeros(7), robot.fk(q))
    assert np.max(np.abs(out.q_d - q)) < 1e-9 and not out.info.saturated.any()
    np.testing.assert_allclose(ctrl.posture_task.q_ref, q)  # the posture target too
    out = ctrl.step(home, np.zeros(7), robot.fk(q))  # only the first step restarts
    assert np.max(np.abs(out.q_d - q)) < 1e-6


def test_an_explicit_q0_is_kept(arm, q0):
    ctrl = HumanlikeController(arm, q0=q0)
    out = ctrl.step(q0 + 0.05, np.zeros(7), arm.fk(q0))
    assert np.max(np.abs(out.q_d - q0)) < 1e-3


@pytest.mark.parametrize(
    ("bad", "message"),
    [
        ("kuka_lwr4", "got str 'kuka_lwr4'"),
        (None, "got NoneType None"),
    ],
)
def test_an_arm_that_is_not_an_arm_is_refused(bad, message):
    with exactly(
        RobotModelError,
        "Expected a 7-DoF arm (humanlike.kinematics.Arm from humanlike.load_robot, e.g. "
        f"load_robot('kuka_lwr4')), {message}",
    ):
        HumanlikeController(bad)


@pytest.mark.parametrize(
    ("cfg", "message"),
    [
        (
            ControllerConfig(hand_gain=2000.0),
            "Expected ControllerConfig.hand_gain <= 1 / ControllerConfig.dt = 1000 [1/s], "
            "got 2000.0",
        ),
        (
            ControllerConfig(hand_gain=1e15),
            "Expected ControllerConfig.hand_gain <= 1 / ControllerConfig.dt = 1000 [1/s], "
            "got 1000000000000000.0",
        ),
        (
            ControllerConfig(dt=0.01, swivel_gain=200.0),
            "Expected ControllerConfig.swivel_gain <= 1 / ControllerConfig.dt = 100 [1/s], "
            "got 200.0",
        ),
        (
            ControllerConfig(limits=LimitConfig(position_gain=5000.0)),
            "Expected LimitConfig.position_gain <= 1 / ControllerConfig.dt = 1000 [1/s], "
            "got 5000.0",
        ),
        (
            ControllerConfig(limits=LimitConfig(position_margin=5.0)),
            "Expected LimitConfig.position_margin below half the smallest joint range of "
            "'kuka_lwr4' (2.094 rad, joint 2) [rad], got 5.0",
        ),
        (
            ControllerConfig(limits=LimitConfig(secondary_margin=2.5)),
            "Expected LimitConfig.secondary_margin below half the smallest joint range of "
            "'kuka_lwr4' (2.094 rad, joint 2) [rad], got 2.5",
        ),
        (
            ControllerConfig(limits=LimitConfig(elbow_margin=2.07)),
            "Expected LimitConfig.elbow_margin below the room between the stretched angle "
            "0 rad of joint 4 of 'kuka_lwr4' and its nearer limit (less the position "
            "margin), 2.064 rad, got 2.07",
        ),
    ],
)
def test_gains_and_margins_out_of_range_are_refused(arm, q0, cfg, message):
    with exactly(InvalidInputError, message):
        HumanlikeController(arm, cfg, q0=q0)


def test_a_hand_gain_too_large_for_the_acceleration_limit_warns(arm, q0, caplog):
    with caplog.at_level(logging.WARNING, logger=LOG):
        HumanlikeController(arm, ControllerConfig(hand_gain=500.0), q0=q0)
        HumanlikeController(arm, ControllerConfig(), q0=q0)
        HumanlikeController(
            arm, ControllerConfig(hand_gain=500.0, limits=LimitConfig(acceleration_limit=0.0)),
            q0=q0,
        )  # fmt: skip
    warned = [r.getMessage() for r in caplog.records if "hand_gain" in r.getMessage()]
    assert len(warned) == 1 and "hand_gain=500 /s" in warned[0]


def _hand_error_after_step(arm, hand_gain: float, steps: int = 2000):
    """Hand error [m] per cycle after a 5 cm step from home, perfect tracking (q = q_d)."""
    q = np.array(arm.home, dtype=float)
    T0 = arm.fk(q)
    target = pin.SE3(T0.rotation, T0.translation + np.array([0.05, 0.0, 0.0]))
    ctrl = HumanlikeController(arm, ControllerConfig(hand_gain=hand_gain), q0=q)
    errors = []
    for _ in range(steps):
        q = ctrl.step(q, np.zeros(7), target).q_d
        errors.append(np.linalg.norm(arm.fk(q).translation - target.translation))
    return np.array(errors)


def test_hand_settles_at_the_warning_gain_not_far_above(arm):
    """docs/control.md, Limits: under a_max = 30 rad/s^2 the LWR4's hand settles at 200 /s
    (the warning's threshold) and keeps oscillating at 500 /s."""
    assert _hand_error_after_step(arm, 200.0)[1000:].max() < 1e-8
    assert _hand_error_after_step(arm, 500.0)[1000:].max() > 1e-3


@pytest.mark.parametrize("kind", ["raises", "nan"])
def test_a_failing_swivel_source_is_logged_once_and_counted(arm, q0, caplog, kind):
    def raising(p, R):
        raise RuntimeError("model exploded")

    source = raising if kind == "raises" else (lambda p, R: math.nan)
    ctrl = HumanlikeController(arm, q0=q0, swivel_source=source)
    q, T = ctrl.q_d.copy(), arm.fk(q0)
    with caplog.at_level(logging.WARNING, logger=LOG):
        flags = [ctrl.step(q, np.zeros(7), T).info.swivel_source_failed for _ in range(30)]
    assert all(flags) and ctrl.swivel_source_failures == 30
    lines = [r.getMessage() for r in caplog.records if "swivel source" in r.getMessage()]
    assert len(lines) == 1
    assert ("model exploded" if kind == "raises" else "returned nan") in lines[0]


def test_far_target_moves_toward_it(arm, q0):
    """A target 1e3 m away still gives a velocity toward it (the box bounds it)."""
    ctrl = HumanlikeController(arm, q0=q0)
    T = arm.fk(q0)
    far = pin.SE3(T.rotation, T.translation + np.array([1e3, 0.0, 0.0]))
    out = ctrl.step(q0, np.zeros(7), far)
    assert out.info.unreachable and np.linalg.norm(out.v_d) > 0.0


def test_simulate_records_the_adaptive_resets_in_its_flags_and_metrics(arm):
    from humanlike.control.metrics import compute_metrics

    q0 = np.array(arm.home, dtype=float)
    T0 = arm.fk(q0)
    ctrl = HumanlikeController(arm, q0=q0)
    hit = []

    def wrench(t):  # an overflow of one weight at t = 0.1 s, injected through the wrench hook
        if t >= 0.1 and not hit:
            ctrl.adaptive.weights_[2, 0] = np.inf
            hit.append(t)
        return np.zeros(6)

    res = simulate(
        ctrl,
        q0,
        lambda t: (T0.translation, T0.rotation, np.zeros(6)),
        SimulationConfig(duration=0.2),
        None,
        wrench,
    )
    assert int(np.count_nonzero(res.adaptive_reset)) == 1
    assert compute_metrics(res)["adaptive_resets"] == 1
    assert compute_metrics(res)["nan_count"] == 0


def test_elbow_stretch_finds_the_straight_arm_angle(arm, panda):
    from humanlike.control.limits import elbow_stretch

    j, q_s = elbow_stretch(arm)
    assert j == 3 and abs(q_s) < 1e-6  # the LWR4 is straight at q4 = 0
    j, q_s = elbow_stretch(panda)
    q = panda.home.copy()
    reach = []
    for x in (q_s - 1e-3, q_s, q_s + 1e-3):
        q[3] = x
        S, _, W = panda.centres(q)
        reach.append(np.linalg.norm(W - S))
    assert j == 3 and reach[1] >= max(reach[0], reach[2])  # the maximum of |W - S|
    assert panda.lower[3] < q_s < panda.upper[3]  # inside the Panda's joint-4 range
    # the human elbow stops at 0, its stretched angle: the range keeps it on one side
    assert elbow_stretch(humanlike.load_robot("human_right_arm"), 0.03) is None


@pytest.mark.parametrize("margin", [0.1, 0.0])
def test_an_unreachable_target_leaves_the_elbow_bent_on_its_side(arm, q0, margin):
    """A target 0.5 m beyond reach stretches the arm toward it; the elbow (joint 4, straight
    at 0) stops elbow_margin short of straight and never changes side, so the elbow branch
    the arm came with is the one it goes back on. Without the bound it goes nearly straight.
    """
    cfg = ControllerConfig(limits=LimitConfig(elbow_margin=margin))
    ctrl = HumanlikeController(arm, cfg, q0=q0)
    T = arm.fk(q0)
    far = pin.SE3(T.rotation, T.translation + np.array([0.5, 0.0, 0.0]))
    q, v = q0.copy(), np.zeros(7)
    q4 = []
    for k in range(3000):
        out = ctrl.step(q, v, far if k < 2000 else T, psi_hat=-2.0)
        q, v = out.q_d, out.v_d  # kinematic loop: the arm follows its reference
        q4.append(q[3])
    bend = np.sign(q0[3]) * np.array(q4)  # > 0: the side the elbow started on
    assert abs(q0[3]) > 0.5 and np.all(np.isfinite(bend))
    if margin > 0:
        assert bend.min() >= margin - 1e-9
    else:
        assert bend.min() < 0.095  # the reach limit alone lets the elbow near straight
    assert np.linalg.norm(arm.fk(q).translation - T.translation) < 5e-3  # back at the start
