"""The Franka Panda (example-robot-data) and user URDF arms: any 7-DoF arm, not only S-R-S."""

import numpy as np
import pinocchio as pin
import pytest

import humanlike
from humanlike.control.controller import HumanlikeController
from humanlike.control.kinematics import ArmKinematics
from humanlike.control.scenarios import ScenarioConfig, run_scenario, scenario_start
from humanlike.exceptions import HumanlikeError, IKError, InvalidInputError, RobotModelError
from humanlike.kinematics import Arm, SRSArm
from humanlike.kinematics.panda import PANDA_HOME_POSE, PANDA_HOME_PSI, PANDA_URDF
from humanlike.kinematics.resources import example_robot_data_path
from humanlike.swivel import angle_diff


@pytest.fixture(scope="module")
def panda():
    return humanlike.load_robot("panda")


def _dh_modified(a, d, alpha, theta):
    """Craig's modified DH: RotX(alpha) TransX(a) RotZ(theta) TransZ(d)."""
    return (
        pin.SE3(pin.utils.rotate("x", alpha), np.zeros(3))
        * pin.SE3(np.eye(3), np.array([a, 0.0, 0.0]))
        * pin.SE3(pin.utils.rotate("z", theta), np.zeros(3))
        * pin.SE3(np.eye(3), np.array([0.0, 0.0, d]))
    )


def test_panda_is_a_7dof_arm_from_the_installed_package(panda):
    assert isinstance(panda, Arm) and not isinstance(panda, SRSArm)
    assert panda.nq == panda.nv == 7
    assert panda.joint_names == [f"panda_joint{i}" for i in range(1, 8)]
    assert panda.urdf_path == example_robot_data_path(PANDA_URDF)
    assert "site-packages" in str(panda.urdf_path)  # read from the package, never copied
    assert panda.hand_frame == "panda_hand_tcp"
    assert not panda.has_closed_form_ik
    np.testing.assert_allclose(panda.effort_limit, [87] * 4 + [12] * 3)


def test_panda_forward_kinematics_equals_franka_dh(panda, rng):
    # Franka's published modified-DH table (a, d, alpha) of joints 1-7 and the flange
    dh = [
        (0.0, 0.333, 0.0),
        (0.0, 0.0, -np.pi / 2),
        (0.0, 0.316, np.pi / 2),
        (0.0825, 0.0, np.pi / 2),
        (-0.0825, 0.384, -np.pi / 2),
        (0.0, 0.0, np.pi / 2),
        (0.088, 0.0, np.pi / 2),
    ]
    for _ in range(5):
        q = panda.random_configuration(rng)
        T = pin.SE3.Identity()
        for (a, d, alpha), th in zip(dh, q, strict=True):
            T = T * _dh_modified(a, d, alpha, th)
        flange = T * pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.107]))
        got = panda.frame_placement(q, "panda_link8")
        np.testing.assert_allclose(got.translation, flange.translation, atol=1e-9)
        np.testing.assert_allclose(got.rotation, flange.rotation, atol=1e-9)


def test_panda_points_and_constant_segment_lengths(panda, rng):
    # S on axes 1-3 (fixed), E on axis 4, W where axes 5 and 6 meet: |E-S| and |W-E| constant
    assert panda.point_columns == (0, 4, 6)
    np.testing.assert_allclose(panda.shoulder, [0.0, 0.0, 0.333], atol=1e-12)
    assert panda.upper_arm_length == pytest.approx(np.hypot(0.316, 0.0825))
    assert panda.forearm_length == pytest.approx(np.hypot(0.384, 0.0825))
    for _ in range(20):
        S, E, W = panda.centres(panda.random_configuration(rng))
        np.testing.assert_allclose(S, [0.0, 0.0, 0.333], atol=1e-12)
        assert np.linalg.norm(E - S) == pytest.approx(panda.upper_arm_length, abs=1e-12)
        assert np.linalg.norm(W - E) == pytest.approx(panda.forearm_length, abs=1e-12)


def test_wrist_in_hand_is_fixed_in_the_hand_and_within_reach(panda, rng):
    assert panda.reach == pytest.approx(panda.upper_arm_length + panda.forearm_length + 0.088)
    for _ in range(20):
        q = panda.random_configuration(rng)
        oMh = panda.fk(q)
        w = oMh.act(panda.wrist_in_hand)
        # the origin of joint 7, whatever q7
        np.testing.assert_allclose(
            w, panda.frame_placement(q, "panda_link7").translation, atol=1e-12
        )
        assert np.linalg.norm(w - panda.shoulder) <= panda.reach
    lwr4 = humanlike.load_robot("kuka_lwr4")
    q = lwr4.random_configuration(rng)
    np.testing.assert_allclose(lwr4.fk(q).act(lwr4.wrist_in_hand), lwr4.centres(q)[2], atol=1e-12)
    assert lwr4.reach == pytest.approx(lwr4.upper_arm_length + lwr4.forearm_length)


def test_panda_swivel_jacobian_matches_finite_differences(panda, rng):
    h = 1e-6
    checked = 0
    while checked < 10:
        q = panda.random_configuration(rng)
        try:
            J = panda.swivel_jacobian(q)
        except HumanlikeError:
            continue
        fd = np.array(
            [
                angle_diff(panda.swivel(q + h * e), panda.swivel(q - h * e)) / (2 * h)
                for e in np.eye(7)
            ]
        )
        np.testing.assert_allclose(J, fd, atol=1e-6)
        checked += 1


def test_arm_kinematics_state_matches_the_arm(panda, rng):
    kin = ArmKinematics(panda)
    for _ in range(5):
        q = panda.random_configuration(rng)
        st = kin.compute(q)
        S, E, W = panda.centres(q)
        np.testing.assert_allclose(st.shoulder, S, atol=1e-14)
        np.testing.assert_allclose(st.elbow, E, atol=1e-14)
        np.testing.assert_allclose(st.wrist, W, atol=1e-14)
        np.testing.assert_allclose(st.hand_position, panda.fk(q).translation, atol=1e-14)
        psi, jac = panda.swivel_and_jacobian(q)
        assert st.psi == pytest.approx(psi, abs=1e-14)
        np.testing.assert_allclose(st.swivel_jacobian, jac, atol=1e-14)


def test_numeric_ik_round_trip(panda, rng):
    q0 = panda.home
    for _ in range(5):
        q = np.clip(q0 + rng.uniform(-0.4, 0.4, 7), panda.lower, panda.upper)
        pose, psi = panda.fk(q), panda.swivel(q)
        q2 = panda.ik(pose, psi, q_seed=q0)
        assert panda.within_limits(q2)
        back = panda.fk(q2)
        np.testing.assert_allclose(back.translation, pose.translation, atol=1e-8)
        np.testing.assert_allclose(back.rotation, pose.rotation, atol=1e-8)
        assert abs(angle_diff(panda.swivel(q2), psi)) < 1e-8


def test_home_is_the_documented_pose_far_from_limits(panda):
    q0, p0, R0, psi0 = scenario_start(panda)
    np.testing.assert_array_equal(q0, panda.home)
    np.testing.assert_allclose(p0, PANDA_HOME_POSE[0], atol=5e-4)
    np.testing.assert_allclose(R0, PANDA_HOME_POSE[1], atol=1e-3)
    assert psi0 == pytest.approx(PANDA_HOME_PSI, abs=1e-3)
    # more than the controller's secondary limit margin (0.5 rad) from every limit
    assert np.min(np.minimum(q0 - panda.lower, panda.upper - q0)) > 0.8


def test_unreachable_pose_raises_ik_error_and_no_branches(panda):
    far = pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.5]))
    with pytest.raises(IKError, match=r"expected numeric IK to reach the hand pose"):
        panda.ik(far, 0.0)
    with pytest.raises(IKError, match=r"expected an S-R-S arm for closed-form IK branches"):
        panda.ik_all(panda.fk(panda.home), 0.0)


def test_controller_runs_on_the_panda(panda):
    q0, p0, R0, psi0 = scenario_start(panda)
    ctrl = HumanlikeController(panda, q0=q0)
    out = ctrl.step(q0, np.zeros(7), pin.SE3(R0, p0), psi_hat=psi0 + 0.1)
    assert np.all(np.isfinite(out.tau)) and not out.info.qp_failed
    assert np.all(np.abs(out.tau) <= panda.effort_limit + 1e-9)


def test_load_robot_urdf_gives_the_same_arm(panda):
    arm = humanlike.load_robot(
        urdf=panda.urdf_path,
        shoulder="panda_joint2",
        elbow="panda_joint4",
        wrist="panda_joint6",
        hand="panda_hand_tcp",
        home=panda.home,
        robot_name="my_panda",
    )
    assert isinstance(arm, Arm) and arm.nq == 7 and arm.name == "my_panda"
    assert arm.point_columns == panda.point_columns
    assert arm.swivel(panda.home) == pytest.approx(panda.swivel(panda.home), abs=1e-14)


def test_load_robot_urdf_point_offsets(panda, rng):
    # the wrist 0.088 m along joint 6's x axis is the origin of joint 7: same point either way
    a = humanlike.load_robot(
        urdf=panda.urdf_path,
        shoulder="panda_joint2",
        elbow="panda_joint4",
        wrist=("panda_joint6", (0.088, 0.0, 0.0)),
        hand="panda_hand_tcp",
        home=panda.home,
    )
    b = humanlike.load_robot(
        urdf=panda.urdf_path,
        shoulder="panda_joint2",
        elbow="panda_joint4",
        wrist="panda_joint7",
        hand="panda_hand_tcp",
        home=panda.home,
    )
    q = panda.random_configuration(rng)
    np.testing.assert_allclose(a.centres(q)[2], b.centres(q)[2], atol=1e-12)
    # a moving shoulder (offset off the axes of joints 1 and 2) is carried by its columns
    c = humanlike.load_robot(
        urdf=panda.urdf_path,
        shoulder=("panda_joint2", (0.0, 0.05, 0.0)),
        elbow="panda_joint4",
        wrist="panda_joint6",
        hand="panda_hand_tcp",
        home=panda.home,
    )
    assert c.point_columns[0] == 2
    h = 1e-6
    J = c.swivel_jacobian(q)
    fd = [angle_diff(c.swivel(q + h * e), c.swivel(q - h * e)) / (2 * h) for e in np.eye(7)]
    np.testing.assert_allclose(J, fd, atol=1e-6)
    np.testing.assert_allclose(ArmKinematics(c).compute(q).swivel_jacobian, J, atol=1e-14)


def test_non_arms_are_refused_with_a_clear_error(panda):
    with pytest.raises(RobotModelError, match=r"expected a 7-DoF arm \(a serial chain of 7"):
        humanlike.load_robot(
            urdf=humanlike.load_robot("op3").urdf_path,
            shoulder="r_sho_pitch",
            elbow="r_el",
            wrist="r_el",
            hand="r_hand",
        )
    # a 6-DoF arm: the Panda cut at link 6
    with pytest.raises(RobotModelError, match=r"got nq = 6, nv = 6"):
        humanlike.load_robot(
            urdf=panda.urdf_path,
            shoulder="panda_joint2",
            elbow="panda_joint4",
            wrist="panda_joint6",
            hand="panda_link6",
        )
    op3 = humanlike.load_robot("op3")
    with pytest.raises(RobotModelError, match=r"Expected a 7-DoF arm .* got Op3Robot 'op3'"):
        HumanlikeController(op3)
    with pytest.raises(RobotModelError, match=r"Expected a 7-DoF arm .* got Op3Robot 'op3'"):
        run_scenario(op3, ScenarioConfig(name="nullspace"))
    # teleop runs upright on any arm; the rotated mounts rebuild the LWR4
    with pytest.raises(
        RobotModelError,
        match=r"^Expected the LWR4 \(load_robot\('kuka_lwr4'\)\) for teleop_mount 'shoulder', got "
        r"Arm 'panda' from .*panda\.urdf: the rotated mounts rebuild the stock LWR4 "
        r"\(robots/kuka_lwr4/kuka_lwr4\.urdf\); use teleop_mount='upright' on this arm$",
    ):
        run_scenario(panda, ScenarioConfig(name="teleop", teleop_mount="shoulder"))


def test_teleop_on_the_panda(panda):
    """Teleop (upright, the recorded psi) on an arm without closed-form IK: the numeric IK
    finds the start, the hand follows (< 1 mm RMS), no NaN, QP failure or limit violation.
    The Panda starts with joints 2 and 5 inside the 0.5 rad joint-range margin, so the
    joint-range level takes the hand's null space and the swivel task changes nothing there
    (docs/control.md, "Any 7-DoF arm")."""
    res = run_scenario(panda, ScenarioConfig(name="teleop", duration=0.5, swivel_model="recorded"))
    m = res.metrics
    assert m["hand_pos_rmse_m"] < 1e-3
    assert m["nan_count"] == m["qp_failures"] == m["joint_limit_violations"] == 0
    assert m["swivel_rmse_rad"] == pytest.approx(m["without_swivel_swivel_rmse_rad"], abs=1e-9)


def test_load_robot_urdf_argument_errors(panda):
    with pytest.raises(InvalidInputError, match=r"missing \['elbow', 'hand'\]"):
        humanlike.load_robot(urdf=panda.urdf_path, shoulder="panda_joint2", wrist="panda_joint6")
    with pytest.raises(InvalidInputError, match="got both"):
        humanlike.load_robot("panda", urdf=panda.urdf_path)
    with pytest.raises(InvalidInputError, match="got neither"):
        humanlike.load_robot()
    with pytest.raises(RobotModelError, match=r"elbow_center point 'nope' is neither a joint"):
        humanlike.load_robot(
            urdf=panda.urdf_path,
            shoulder="panda_joint2",
            elbow="nope",
            wrist="panda_joint6",
            hand="panda_hand_tcp",
        )
    with pytest.raises(RobotModelError, match=r"in chain order"):
        humanlike.load_robot(
            urdf=panda.urdf_path,
            shoulder="panda_joint4",
            elbow="panda_joint2",
            wrist="panda_joint6",
            hand="panda_hand_tcp",
        )


def _check_common(m):
    assert m["nan_count"] == 0
    assert m["joint_limit_violations"] == 0
    assert m["qp_failures"] == 0
    assert m["robot"] == "panda"


def test_panda_nullspace_scenario_fast(panda):
    m = run_scenario(panda, ScenarioConfig(name="nullspace")).metrics
    _check_common(m)
    assert m["hand_pos_rmse_m"] < 1e-3
    assert m["swivel_rmse_rad"] < 0.05


def test_panda_impedance_scenario_fast(panda):
    m = run_scenario(panda, ScenarioConfig(name="impedance")).metrics
    _check_common(m)
    assert m["force_n"] == 15.0
    assert m["adaptive_rmse_reduction"] >= 0.5


@pytest.mark.slow
@pytest.mark.parametrize("name", ["nullspace", "impedance"])
def test_panda_scenarios_full(panda, name):
    m = run_scenario(panda, ScenarioConfig(name=name, full=True)).metrics
    _check_common(m)
    if name == "nullspace":
        assert m["hand_pos_rmse_m"] < 1e-3 and m["swivel_rmse_rad"] < 0.05
    else:
        assert m["adaptive_rmse_reduction"] >= 0.5
