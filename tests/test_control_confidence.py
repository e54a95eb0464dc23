"""The confidence-scaled swivel task: a psi_hat source may return (psi, std)."""

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from humanlike.control import ControllerConfig, HumanlikeController, SimulationConfig, simulate
from humanlike.control.controller import swivel_confidence_weight
from humanlike.control.plots import plot_run
from humanlike.control.teleop import HumanSwivelSource
from humanlike.exceptions import InvalidInputError

STD_MIN, STD0 = ControllerConfig().swivel_std_min, ControllerConfig().swivel_std0


def test_the_weight_law():
    w = swivel_confidence_weight
    assert w(0.0, STD_MIN, STD0) == 1.0
    assert w(STD_MIN, STD_MIN, STD0) == 1.0
    assert w(STD_MIN + STD0, STD_MIN, STD0) == pytest.approx(0.5, abs=1e-12)
    assert w(STD_MIN + 3 * STD0, STD_MIN, STD0) == pytest.approx(0.1, abs=1e-12)
    s = np.linspace(0.0, 1.0, 2001)
    ws = np.array([w(x, STD_MIN, STD0) for x in s])
    assert np.all(np.diff(ws) <= 0.0) and ws[-1] < 0.01  # falls monotonically toward 0
    # smooth: the slope is continuous at std_min (0 on both sides)
    h = 1e-9
    assert (w(STD_MIN + h, STD_MIN, STD0) - 1.0) / h == pytest.approx(0.0, abs=1e-5)
    # inf std0 turns the scaling off; a std that is no std gives no confidence
    assert w(10.0, STD_MIN, math.inf) == 1.0
    for bad in (math.nan, -0.1, math.inf):
        assert w(bad, STD_MIN, STD0) == 0.0


def _controller(arm, q0, source, **cfg):
    return HumanlikeController(arm, ControllerConfig(**cfg), swivel_source=source, q0=q0)


def _run(ctrl, arm, steps=30):
    q, v = ctrl.q_d.copy(), np.zeros(7)
    T = arm.fk(q)
    T.translation = T.translation + np.array([0.02, -0.01, 0.01])
    outs = []
    for _ in range(steps):
        out = ctrl.step(q, v, T)
        outs.append(out)
        q = out.q_d.copy()
    return outs


class _CountingHierarchy:
    """Counts the hierarchy solves of a controller."""

    def __init__(self, ctrl):
        self.n = 0
        solve = ctrl.hierarchy.solve

        def counted(*a, **k):
            self.n += 1
            return solve(*a, **k)

        ctrl.hierarchy.solve = counted


def test_a_bare_psi_and_a_confident_std_run_the_same_single_solve(arm, q0):
    """A bare psi: one solve per step, no std; a std <= std_min is bit-identical to it."""
    bare = _controller(arm, q0, lambda p, R: 1.2 + 0.5 * p[1])
    sure = _controller(arm, q0, lambda p, R: (1.2 + 0.5 * p[1], STD_MIN))
    counts = _CountingHierarchy(bare), _CountingHierarchy(sure)
    a, b = _run(bare, arm), _run(sure, arm)
    assert counts[0].n == counts[1].n == len(a)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.tau, y.tau) and np.array_equal(x.q_d, y.q_d)
        assert math.isnan(x.info.psi_std) and x.info.swivel_weight == 1.0
        assert y.info.psi_std == STD_MIN and y.info.swivel_weight == 1.0


@pytest.mark.parametrize("k", [1.0, 3.0])  # std = std_min + k std0: w = 1/2, 1/10
def test_an_unsure_psi_hat_blends_toward_the_solution_without_the_swivel_task(arm, q0, k):
    std = STD_MIN + k * STD0
    w = 1.0 / (1.0 + k * k)
    psi = lambda p, R: 1.6  # noqa: E731  (away from the current 1.25 rad: the task pulls)
    unsure = _controller(arm, q0, lambda p, R: (psi(p, R), std))
    on = _controller(arm, q0, psi)
    off = _controller(arm, q0, psi, use_swivel_task=False)
    counter = _CountingHierarchy(unsure)
    q, v = q0.copy(), np.zeros(7)
    T = arm.fk(q0)
    out = unsure.step(q, v, T)
    assert counter.n == 2 and out.info.swivel_weight == pytest.approx(w, abs=1e-12)
    v_on, v_off = on.step(q, v, T).v_d, off.step(q, v, T).v_d
    assert np.linalg.norm(v_on - v_off) > 1e-3  # the swivel task does something here
    np.testing.assert_allclose(out.v_d, w * v_on + (1 - w) * v_off, rtol=0, atol=1e-12)
    # the hand velocity is the same as with the swivel task alone: only the null space moves
    J = unsure.reference_state().hand_jacobian  # after the step: compare at the start state
    J0 = HumanlikeController(arm, q0=q0).reference_state().hand_jacobian
    np.testing.assert_allclose(J0 @ out.v_d, J0 @ v_on, rtol=0, atol=1e-8)
    assert J.shape == (6, 7)


def test_bad_std_from_a_source_is_a_source_failure(arm, q0):
    for bad in ((1.3, math.nan), (1.3, -0.2), (math.nan, 0.1)):
        ctrl = _controller(arm, q0, lambda p, R, b=bad: b)
        out = ctrl.step(ctrl.q_d.copy(), np.zeros(7), arm.fk(ctrl.q_d))
        assert out.info.swivel_source_failed and np.all(np.isfinite(out.tau))
        assert out.info.swivel_weight == 1.0  # held (the initial state)


def test_simulate_records_the_std_and_the_weight(arm, q0, tmp_path):
    ctrl = HumanlikeController(arm, q0=q0)
    st = ctrl.reference_state()
    p0, R0 = st.hand_position.copy(), st.hand_rotation.copy()

    def target(t):
        return p0, R0, np.zeros(6)

    cfg = SimulationConfig(duration=0.2)
    std = lambda t: STD_MIN + 2 * STD0 * t / 0.2  # noqa: E731  (w from 1 down to 1/5)
    res = simulate(ctrl, q0, target, cfg, lambda t: (1.4, std(t)))
    np.testing.assert_allclose(res.psi_std, [std(t) for t in res.t], rtol=0, atol=1e-15)
    want = [swivel_confidence_weight(std(t), STD_MIN, STD0) for t in res.t]
    np.testing.assert_allclose(res.swivel_weight, want, rtol=0, atol=1e-15)
    assert res.swivel_weight[0] == 1.0 and res.swivel_weight[-1] < 0.25
    # a confident std is the bare psi_hat, step for step
    a = simulate(ctrl, q0, target, cfg, lambda t: (1.4, 0.0))
    b = simulate(ctrl, q0, target, cfg, lambda t: 1.4)
    assert np.array_equal(a.q, b.q) and np.all(np.isnan(b.psi_std))
    paths = plot_run(res, tmp_path, title="std")
    assert (tmp_path / "swivel.png") in paths and (tmp_path / "swivel.png").stat().st_size > 0


def test_the_config_constants_are_validated():
    with pytest.raises(InvalidInputError, match="swivel_std0"):
        replace(ControllerConfig(), swivel_std0=-1.0)


@pytest.fixture(scope="module")
def human():
    import humanlike

    return humanlike.load_swivel("human")


def test_human_swivel_source_returns_the_std_of_a_model_that_has_one(human):
    S, w_in_hand = np.array([0.0, 0.0, 0.31]), np.array([0.0, 0.0, -0.078])
    args = (S, w_in_hand, 1.4, np.zeros(3), np.eye(3))
    p, R = np.array([0.5, -0.2, 0.1]), np.eye(3)
    psi, sd = HumanSwivelSource(human, *args)(p, R)  # has_std: the pair by default
    assert human.has_std and sd > 0.0
    assert HumanSwivelSource(human, *args, return_std=False)(p, R) == psi

    class Generic:  # no compiled path: the NumPy mapping, same numbers
        has_std = True

        def predict_pose(self, *a, **k):
            return human.predict_pose(*a, **k)

    assert HumanSwivelSource(Generic(), *args)(p, R) == pytest.approx((psi, sd), abs=1e-12)

    class NoStd:
        def predict_pose(self, position, rotation):
            return 0.3

    assert HumanSwivelSource(NoStd(), *args)(p, R) == 0.3
    with pytest.raises(InvalidInputError, match="uncertainty estimate"):
        HumanSwivelSource(NoStd(), *args, return_std=True)


CMU = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "cmu_mocap" / "right"


@pytest.mark.slow  # two teleop scenarios with the shipped ensemble and their plots: ~20 s
@pytest.mark.skipif(not (CMU / "03_04_R.csv").exists(), reason="needs ../shared/data/cmu_mocap")
def test_teleop_on_a_recording_the_model_is_unsure_of(tmp_path):
    """End to end (0.5 s of cmu_mocap 03_04, std > std_min almost everywhere): the scenario
    records the std and the weight, and ``swivel_std0=inf`` turns the scaling off.
    """
    from humanlike.control.runner import run_and_save
    from humanlike.control.scenarios import ScenarioConfig

    def run(std0, out):
        cfg = ScenarioConfig(
            name="teleop",
            teleop_data=str(CMU / "03_04_R.csv"),
            teleop_mount="shoulder",
            duration=0.5,
        )
        cfg.controller = replace(cfg.controller, swivel_std0=std0)
        return run_and_save(cfg, out)

    scaled, plain = run(STD0, tmp_path / "a"), run(math.inf, tmp_path / "b")
    assert scaled["psi_std_median_rad"] > STD_MIN == scaled["swivel_std_min_rad"]
    assert scaled["swivel_weight_mean"] < 0.9 and plain["swivel_weight_mean"] == 1.0
    assert scaled["psi_std_median_rad"] == plain["psi_std_median_rad"]  # the same targets
    assert scaled["with_swivel_confident_fraction"] < 0.5
    for m in (scaled, plain):
        assert m["nan_count"] == 0 and m["qp_failures"] == 0
    assert (tmp_path / "a" / "swivel.png").exists()
