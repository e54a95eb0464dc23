"""Closed-loop behaviour of humanlike.control: the judged scenario properties, on short runs."""

import json
from pathlib import Path

import numpy as np
import pytest

from humanlike.control.scenarios import ScenarioConfig, run_scenario


def _safe(m):
    assert m["nan_count"] == 0
    assert m["joint_limit_violations"] == 0
    assert m["max_abs_torque_ratio"] <= 1.0
    assert m["qp_failures"] == 0


def test_nullspace_hand_holds_while_elbow_sweeps(arm):
    r = run_scenario(arm, ScenarioConfig(name="nullspace", duration=3.0))
    m = r.metrics
    assert m["hand_pos_rmse_m"] < 1e-3
    assert m["swivel_rmse_rad"] < 0.05
    # the elbow really moved: psi covered most of the +-0.45 rad sweep
    psi = r.runs["main"].psi
    assert np.ptp(psi) > 0.7
    _safe(m)


def test_adaptive_halves_error_under_unknown_push(arm):
    r = run_scenario(arm, ScenarioConfig(name="impedance", duration=4.0, force=15.0))
    m = r.metrics
    assert m["adaptive_on_hand_pos_rmse_m"] <= 0.5 * m["adaptive_off_hand_pos_rmse_m"]
    for key in ("adaptive_on", "adaptive_off"):
        res = r.runs[key]
        assert np.all(np.isfinite(res.tau))
        assert np.all(np.abs(res.tau) <= res.effort_limit + 1e-9)
    _safe(m)


def test_adaptive_off_means_zero_tau_f(arm):
    r = run_scenario(arm, ScenarioConfig(name="impedance", duration=0.3, adaptive=False))
    assert np.all(r.runs["adaptive_off"].tau_F == 0.0)
    assert r.metrics["adaptive"] is False


def test_teleop_swivel_task_costs_the_hand_nothing(arm):
    r = run_scenario(arm, ScenarioConfig(name="teleop", duration=6.0))
    m = r.metrics
    assert m["hand_pos_rmse_m"] <= 1.05 * m["without_swivel_hand_pos_rmse_m"]
    assert m["swivel_rmse_rad"] < m["without_swivel_swivel_rmse_rad"]
    _safe(m)


@pytest.mark.parametrize("scenario", ["impedance", "nullspace", "teleop"])
def test_cli_writes_metrics_and_plots(tmp_path, scenario):
    from click.testing import CliRunner

    from humanlike.cli.simulate import simulate

    out = tmp_path / scenario
    res = CliRunner().invoke(
        simulate, ["--scenario", scenario, "--duration", "0.3", "--out", str(out)]
    )
    assert res.exit_code == 0, res.output
    m = json.loads((out / "metrics.json").read_text())
    for k in (
        "hand_pos_rmse_m",
        "hand_rot_rmse_rad",
        "swivel_rmse_rad",
        "max_abs_torque_ratio",
        "joint_limit_violations",
        "nan_count",
        "qp_failures",
        "step_us_median",
    ):
        assert k in m
    for png in ("hand_error.png", "swivel.png", "torques.png"):
        assert (out / png).stat().st_size > 1000


def test_cli_rejects_unknown_scenario(tmp_path):
    from click.testing import CliRunner

    from humanlike.cli.simulate import simulate

    res = CliRunner().invoke(simulate, ["--scenario", "dance", "--out", str(tmp_path)])
    assert res.exit_code != 0
    assert "dance" in res.output


def test_cli_unknown_solver_is_a_clean_error(tmp_path):
    from click.testing import CliRunner

    from humanlike.cli.simulate import simulate

    res = CliRunner().invoke(
        simulate, ["--duration", "0.1", "--solver", "nope", "--out", str(tmp_path)]
    )
    assert res.exit_code != 0
    assert "Unknown QP solver 'nope'" in res.output


def test_mounted_arm_keeps_shoulder_gravity_and_psi(arm):
    """A rotated base: the shoulder stays on its world point, gravity and psi are the world's."""
    import pinocchio as pin

    from humanlike.control.teleop import TELEOP_MOUNTS, mounted_lwr4
    from humanlike.swivel.geometry import swivel_gradient_conditioned

    R_m = pin.utils.rpyToMatrix(*TELEOP_MOUNTS["ceiling"])
    a, p_m = mounted_lwr4(arm, R_m)
    np.testing.assert_allclose(R_m @ a.geometry.shoulder + p_m, arm.geometry.shoulder, atol=1e-12)
    np.testing.assert_allclose(R_m @ a.model.gravity.linear, [0, 0, -9.81], atol=1e-9)
    q = 0.5 * (a.lower + a.upper) + 0.3
    S, E, W = (R_m @ c + p_m for c in a.centres(q))
    psi_world = swivel_gradient_conditioned(S, E, W, [0.0, 0.0, -1.0])[0]
    assert a.swivel(q) == pytest.approx(psi_world, abs=1e-9)


def test_teleop_ceiling_mount_runs_safely(arm):
    r = run_scenario(arm, ScenarioConfig(name="teleop", duration=1.5, teleop_mount="ceiling"))
    m = r.metrics
    assert m["mount"] == "ceiling"
    assert np.isfinite(m["hand_pos_rmse_m"])
    _safe(m)  # the hanging arm starts with joint 2 at -0.39 rad, near the a1/a3 alignment


def test_teleop_shoulder_mount_follows_the_human_elbow(arm):
    """Base z out to the side and 45 deg down: the elbow reaches the elbow-down human psi."""
    r = run_scenario(arm, ScenarioConfig(name="teleop", duration=2.0, teleop_mount="shoulder"))
    m = r.metrics
    assert m["mount"] == "shoulder"
    assert m["swivel_rmse_rad"] < 0.1  # upright: about 1.9 rad on the same 2 s
    assert m["swivel_rmse_rad"] < m["without_swivel_swivel_rmse_rad"]
    assert m["hand_pos_rmse_m"] <= 1.05 * m["without_swivel_hand_pos_rmse_m"]
    assert m["torque_saturation_steps"] == 0
    # the start is away from the a1/a3 and a5/a7 alignments (with the generator calibrated to
    # real people the embedded 'pour' starts with the elbow further out: q0[1] = 0.49 rad and
    # q0[5] = 0.32 rad, against 0.5+ before; the tracking asserts above still hold)
    q0 = r.runs["main"].q[0]
    assert abs(q0[1]) > 0.3 and abs(q0[5]) > 0.3
    _safe(m)


ASSEMBLY = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "human_assembly"
needs_assembly = pytest.mark.skipif(
    not ASSEMBLY.is_dir(), reason=f"real human_assembly recordings not found at {ASSEMBLY}"
)


@needs_assembly
def test_teleop_plays_a_real_recording(arm):
    """A RealSense/OpenPose recording (position only) on the shoulder mount: hand and elbow."""
    cfg = ScenarioConfig(
        name="teleop",
        duration=2.0,
        teleop_mount="shoulder",
        teleop_data=str(ASSEMBLY / "Task1_Human1_trial1.txt"),
        swivel_model="recorded",  # position only: the 6-D human model is refused
    )
    m = run_scenario(arm, cfg).metrics
    assert m["demonstration"].endswith("Task1_Human1_trial1.txt")
    assert m["hand_pos_rmse_m"] < 1e-3
    assert m["hand_pos_rmse_m"] <= 1.05 * m["without_swivel_hand_pos_rmse_m"]
    assert m["swivel_rmse_rad"] < 0.1
    assert m["swivel_rmse_rad"] < m["without_swivel_swivel_rmse_rad"]
    _safe(m)


@needs_assembly
def test_teleop_recording_left_arm_runs_safely(arm):
    from humanlike.control.teleop import teleop_trajectory

    f = str(ASSEMBLY / "Task4_Human1_trial2.txt")
    right = teleop_trajectory(arm, ScenarioConfig(name="teleop", teleop_data=f), 2.0)
    left = teleop_trajectory(
        arm, ScenarioConfig(name="teleop", teleop_data=f, teleop_side="left"), 2.0
    )
    # different arms of one recording: different wrist paths, both in front of the robot
    p_r, p_l = right[0](1.0)[0], left[0](1.0)[0]
    assert np.linalg.norm(p_r - p_l) > 1e-3
    assert p_r[0] > 0.2 and p_l[0] > 0.2
    m = run_scenario(
        arm,
        ScenarioConfig(
            name="teleop",
            duration=1.0,
            teleop_mount="shoulder",
            teleop_data=f,
            teleop_side="left",
            swivel_model="recorded",
        ),
    ).metrics
    _safe(m)


def test_teleop_data_must_be_one_recording(arm, tmp_path):
    from humanlike.exceptions import HumanlikeError

    with pytest.raises(HumanlikeError):
        run_scenario(arm, ScenarioConfig(name="teleop", teleop_data=str(tmp_path / "none.csv")))


def test_teleop_holds_the_last_pose_of_a_short_recording(arm, tmp_path):
    """A run longer than the recording holds its end: no spline extrapolation (it diverged)."""
    from humanlike.control.teleop import teleop_trajectory
    from humanlike.datasets import default_demonstrations, write_arm_csv

    pour = next(d for d in default_demonstrations(seed=0) if d.task == "pour")
    n = 90  # 3 s at 30 Hz
    short = type(pour)(
        t=pour.t[:n],
        shoulder=pour.shoulder[:n],
        elbow=pour.elbow[:n],
        wrist=pour.wrist[:n],
        hand_quat=pour.hand_quat[:n],
        side="right",
    )
    path = write_arm_csv(short, tmp_path / "short.csv")
    cfg = ScenarioConfig(name="teleop", teleop_data=str(path))
    target, psi_rec, mp = teleop_trajectory(arm, cfg, 20.0)
    assert mp["recording_played_s"] == pytest.approx(float(short.t[-1] - short.t[0]))
    p1, R1, tw1 = target(12.0)
    p2, R2, tw2 = target(19.0)
    np.testing.assert_allclose(p1, p2, atol=1e-12)
    np.testing.assert_allclose(R1, R2, atol=1e-12)
    np.testing.assert_array_equal(tw2, np.zeros(6))
    assert psi_rec(12.0) == psi_rec(19.0)
    m = run_scenario(arm, ScenarioConfig(name="teleop", teleop_data=str(path), duration=6.0))
    assert m.metrics["hand_pos_rmse_m"] < 2e-3
    _safe(m.metrics)
