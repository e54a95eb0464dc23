"""psi_hat moved into the swivel interval the arm reaches within its joint ranges
(humanlike.control.swivel_range) before the swivel task follows it."""

import math
from dataclasses import replace

import numpy as np
import pytest

import humanlike
from humanlike.control import ControllerConfig, HumanlikeController
from humanlike.control.scenarios import ScenarioConfig, run_scenario
from humanlike.control.swivel_range import BRANCH_JUMP, SwivelRange
from humanlike.exceptions import HumanlikeError, InvalidInputError
from humanlike.kinematics.srs_ik import solve_srs_ik
from humanlike.swivel import wrap_angle


@pytest.fixture(scope="module")
def home(arm):
    q0 = np.array(arm.home, dtype=float)
    T = arm.fk(q0)
    return q0, np.array(T.translation), np.array(T.rotation), arm.swivel(q0)


def _solve(arm, q_seed, p, R, psi, margin):
    """The IK branch nearest ``q_seed`` within the ranges shrunk by ``margin``, or None."""
    g = arm.geometry
    geo = replace(g, lower=g.lower + margin, upper=g.upper - margin)
    try:
        return solve_srs_ik(geo, R, p, psi, q_seed)
    except HumanlikeError:
        return None


def test_a_reachable_psi_hat_passes_unchanged(arm, home):
    q0, p, R, psi0 = home
    sr = SwivelRange(arm, 0.15, 0.1, 1)
    for d in (0.0, 0.05, -0.3, 0.7):
        assert sr.project(q0, p, R, psi0 + d) == pytest.approx(wrap_angle(psi0 + d), abs=1e-12)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_an_unreachable_psi_hat_stops_at_the_edge_of_the_margin(arm, home, side):
    """At the LWR4's home pose the arm reaches psi on its branch within 0.15 rad of every limit
    from about psi_0 - 1.3 to psi_0 + 1.1 rad; a psi_hat 3 rad away becomes the last angle of
    the scan, at most one step short of where the margin or the branch ends."""
    q0, p, R, psi0 = home
    margin, step = 0.15, 0.1
    sr = SwivelRange(arm, margin, step, 1)
    out = sr.project(q0, p, R, psi0 + side * 3.0)
    moved = float(wrap_angle(out - psi0)) * side
    assert 0.5 < moved < 2.0  # toward psi_hat, short of it
    # the edge by fine continuation (0.005 rad steps, each seeded by the last): the scan stops
    # within one of its steps short of it, never past it
    q, edge = q0, 0.0
    while edge < 3.0:
        nxt = _solve(arm, q, p, R, psi0 + side * (edge + 0.005), margin)
        if nxt is None or np.max(np.abs(nxt - q)) > BRANCH_JUMP:
            break
        q, edge = nxt, edge + 0.005
    assert edge - step - 1e-9 <= moved <= edge + 1e-9
    # without the margin the same scan goes further: the margin is what stopped it
    wide = SwivelRange(arm, 0.0, step, 1).project(q0, p, R, psi0 + side * 3.0)
    assert float(wrap_angle(wide - psi0)) * side > moved


def test_near_the_wrist_alignment_a_close_psi_hat_still_passes(arm, monkeypatch):
    """Joint 6 at -0.05 rad (axes 5 and 7 nearly aligned): a 0.1 rad psi step turns joints 5
    and 7 by more than BRANCH_JUMP on the same branch; halving the step tells that from a
    branch change (without it the scan stopped at psi_0 and froze the target there: the
    human_assembly teleop run of tests/test_cli.py)."""
    q = np.array([-1.39, -0.81, -0.62, 1.42, -0.66, -0.05, -1.33])
    T = arm.fk(q)
    p, R, psi0 = np.array(T.translation), np.array(T.rotation), arm.swivel(q)
    sr = SwivelRange(arm, 0.15, 0.1, 1)
    for d in (-0.01, 0.01, 0.3):
        assert sr.project(q, p, R, psi0 + d) == pytest.approx(wrap_angle(psi0 + d), abs=1e-12)
    monkeypatch.setattr("humanlike.control.swivel_range.REFINE", 0)
    assert sr.project(q, p, R, psi0 + 0.01) == pytest.approx(psi0, abs=1e-12)


def test_the_scan_is_reused_between_scans(arm, home):
    q0, p, R, psi0 = home
    sr = SwivelRange(arm, 0.15, 0.1, 5)
    first = sr.project(q0, p, R, psi0 + 3.0)
    scanned = sr.bounds()
    for _ in range(4):  # calls 2-5 reuse the first scan, even for another q_ref
        assert sr.project(q0 + 0.01, p, R, psi0 + 3.0) == first
        assert sr.bounds() == scanned
    sr.project(q0 + 0.01, p, R, psi0 + 3.0)  # the 6th call scans again from the new q_ref
    assert sr.bounds()[0] == pytest.approx(arm.swivel(q0 + 0.01))


def test_inside_the_margin_or_stretched_psi_hat_passes(arm, home):
    q0, p, R, psi0 = home
    sr = SwivelRange(arm, 0.15, 0.1, 1)
    q_in = q0.copy()
    q_in[1] = arm.lower[1] + 0.05  # joint 2 inside the margin: no scan can start there
    assert sr.project(q_in, p, R, psi0 + 3.0) == pytest.approx(wrap_angle(psi0 + 3.0))
    assert sr.bounds() is None
    q_str = q0.copy()
    q_str[3] = 0.0  # the elbow straight: psi undefined at q_ref
    assert sr.project(q_str, p, R, psi0 + 3.0) == pytest.approx(wrap_angle(psi0 + 3.0))
    assert sr.bounds() is None


def test_refusals(arm):
    panda = humanlike.load_robot("panda")
    with pytest.raises(InvalidInputError, match="closed-form IK"):
        SwivelRange(panda, 0.15, 0.1, 1)
    for bad in (-0.1, 2.1, math.nan, "0.1", True, None):
        with pytest.raises(InvalidInputError, match="swivel range margin"):
            SwivelRange(arm, bad, 0.1, 1)
    for bad in (0.0, -1.0, math.inf, "x"):
        with pytest.raises(InvalidInputError, match="swivel range step"):
            SwivelRange(arm, 0.15, bad, 1)
    for bad in (0, 1.5, "2", True):
        with pytest.raises(InvalidInputError, match="swivel range every"):
            SwivelRange(arm, 0.15, 0.1, bad)
    with pytest.raises(InvalidInputError, match="swivel_range_margin"):
        ControllerConfig(swivel_range_margin=-0.1)
    with pytest.raises(InvalidInputError, match="swivel_range_every"):
        ControllerConfig(swivel_range_every=0)
    with pytest.raises(InvalidInputError, match="swivel range margin"):
        HumanlikeController(arm, ControllerConfig(swivel_range_margin=2.5))


def test_the_controller_has_a_range_only_where_it_can_scan(arm):
    panda = humanlike.load_robot("panda")
    assert HumanlikeController(arm).swivel_range is not None
    assert HumanlikeController(panda).swivel_range is None  # no closed-form IK
    off = ControllerConfig(swivel_range_margin=None)
    assert HumanlikeController(arm, off).swivel_range is None
    assert HumanlikeController(arm, ControllerConfig(use_swivel_task=False)).swivel_range is None


def test_the_swivel_task_follows_the_projected_target(arm, home):
    """StepInfo keeps the psi_hat asked for and gives the target the task followed."""
    q0, p, R, psi0 = home
    ctrl = HumanlikeController(arm, q0=q0)
    T = arm.fk(q0)
    out = ctrl.step(q0, np.zeros(7), T, psi_hat=psi0 + 0.2)
    assert out.info.psi_target == pytest.approx(out.info.psi_hat)
    assert ctrl.psi_target == pytest.approx(ctrl.psi_hat)
    out = ctrl.step(out.q_d, out.v_d, T, psi_hat=psi0 + 3.0)
    assert out.info.psi_hat == pytest.approx(wrap_angle(psi0 + 3.0))
    assert abs(float(wrap_angle(out.info.psi_target - psi0))) < 1.5  # moved into reach
    assert ctrl.swivel_task.target == pytest.approx(out.info.psi_target)


@pytest.mark.slow
def test_upright_teleop_seed_1_keeps_the_hand_on_its_path(arm):
    """Upright teleop, seed 1, 30 s: following psi_hat as given carried joints 2 and 3 onto
    their limits from 15.5 s and the hand went 185 mm off its path (docs/control.md); with
    psi_hat moved into the reachable interval it stays within about 10 mm."""
    on = run_scenario(arm, ScenarioConfig(name="teleop", full=True, seed=1)).metrics
    assert on["hand_pos_max_m"] < 0.03
    assert on["swivel_projected_steps"] > 0
    assert on["joint_limit_violations"] == 0 and on["nan_count"] == 0
    off_cfg = ControllerConfig(swivel_range_margin=None)
    off = run_scenario(
        arm, ScenarioConfig(name="teleop", full=True, seed=1, controller=off_cfg)
    ).metrics
    assert off["swivel_projected_steps"] == 0
    assert off["hand_pos_max_m"] > 3 * on["hand_pos_max_m"]
