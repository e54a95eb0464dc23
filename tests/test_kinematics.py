import re

import numpy as np
import pinocchio as pin
import pytest

import humanlike
from humanlike.exceptions import (
    DegenerateGeometryError,
    InvalidInputError,
    JointLimitError,
    UnknownRobotError,
    UnreachablePoseError,
)
from humanlike.swivel import angle_diff

SRS_ARMS = ["kuka_lwr4", "human_right_arm", "human_left_arm"]


def dh(a, alpha, d, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0, sa, ca, d],
            [0, 0, 0, 1],
        ]
    )


def lwr4_dh_fk(q):
    """Standard DH of the LWR4+ (SPEC.md section 4, d1 = 0.3105 as in our URDF)."""
    alpha = [np.pi / 2, -np.pi / 2, -np.pi / 2, np.pi / 2, np.pi / 2, -np.pi / 2, 0.0]
    d = [0.3105, 0.0, 0.40, 0.0, 0.39, 0.0, 0.078]
    T = np.eye(4)
    for i in range(7):
        T = T @ dh(0.0, alpha[i], d[i], q[i])
    return T


def test_lwr4_forward_kinematics_equals_dh(rng):
    arm = humanlike.load_robot("kuka_lwr4")
    for _ in range(200):
        q = arm.random_configuration(rng)
        assert np.allclose(arm.fk(q).homogeneous, lwr4_dh_fk(q), atol=1e-12)


def test_lwr4_published_numbers():
    arm = humanlike.load_robot("kuka_lwr4")
    assert np.allclose(arm.geometry.shoulder, [0, 0, 0.3105])
    assert arm.upper_arm_length == pytest.approx(0.40)
    assert arm.forearm_length == pytest.approx(0.39)
    assert np.allclose(np.degrees(arm.upper), [170, 120, 170, 120, 170, 120, 170])
    assert np.allclose(np.degrees(arm.velocity_limit), [110, 110, 128, 128, 204, 184, 184])
    assert np.allclose(arm.effort_limit, [176, 176, 100, 100, 100, 38, 38])


@pytest.mark.parametrize("name", SRS_ARMS)
def test_ik_round_trip(name, rng):
    arm = humanlike.load_robot(name)
    worst_pos = worst_rot = worst_psi = 0.0
    n = 0
    while n < 1000:
        q = arm.random_configuration(rng)
        try:
            psi = arm.swivel(q)
        except DegenerateGeometryError:
            continue  # psi undefined there (measure zero); such poses are tested below
        n += 1
        T = arm.fk(q)
        q2 = arm.ik(T, psi, q_seed=q)
        assert arm.within_limits(q2)
        T2 = arm.fk(q2)
        worst_pos = max(worst_pos, np.linalg.norm(T2.translation - T.translation))
        worst_rot = max(worst_rot, np.linalg.norm(pin.log3(T.rotation.T @ T2.rotation)))
        worst_psi = max(worst_psi, abs(angle_diff(arm.swivel(q2), psi)))
    assert worst_pos < 1e-9
    assert worst_rot < 1e-9
    assert worst_psi < 1e-9


@pytest.mark.parametrize("name", SRS_ARMS)
def test_ik_seed_picks_the_original_branch(name, rng):
    arm = humanlike.load_robot(name)
    q = np.clip(0.5 * (arm.lower + arm.upper) + 0.3, arm.lower, arm.upper)
    q2 = arm.ik(arm.fk(q), arm.swivel(q), q_seed=q)
    assert np.allclose(q2, q, atol=1e-8)


@pytest.mark.parametrize("name", SRS_ARMS)
def test_swivel_jacobian_matches_finite_differences(name, rng):
    arm = humanlike.load_robot(name)
    for _ in range(50):
        q = arm.random_configuration(rng)
        try:
            J = arm.swivel_jacobian(q)
        except DegenerateGeometryError:
            continue
        eps = 1e-6
        fd = np.array(
            [
                angle_diff(arm.swivel(q + eps * e), arm.swivel(q - eps * e)) / (2 * eps)
                for e in np.eye(7)
            ]
        )
        assert J.shape == (7,)
        assert np.allclose(J, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))


def test_swivel_and_jacobian_agree(rng):
    arm = humanlike.load_robot("kuka_lwr4")
    q = arm.random_configuration(rng)
    psi, J = arm.swivel_and_jacobian(q)
    assert psi == pytest.approx(arm.swivel(q))
    assert np.allclose(J, arm.swivel_jacobian(q))


def test_unreachable_pose():
    arm = humanlike.load_robot("kuka_lwr4")
    T = pin.SE3(np.eye(3), np.array([2.0, 0.0, 0.3]))
    with pytest.raises(UnreachablePoseError, match=r"expected a distance in"):
        arm.ik(T, 0.0)


def test_psi_that_violates_limits_raises_joint_limit_error():
    arm = humanlike.load_robot("human_right_arm")
    # Elbow flexion is limited to [0, 150 deg] and the wrist to +-90/+-45 deg: a hand pose that
    # needs a strongly twisted wrist for psi = pi has no solution within limits.
    q = np.array([0.0, 0.3, 0.0, 1.5, 0.0, 0.0, 0.0])
    T = arm.fk(q)
    bad = [p for p in np.linspace(-np.pi, np.pi, 73) if _raises(arm, T, p)]
    assert bad, "expected some swivel angles to be infeasible within the human joint limits"
    with pytest.raises(JointLimitError, match="within the joint limits"):
        arm.ik(T, bad[0])


def _raises(arm, T, psi):
    try:
        arm.ik(T, psi)
    except JointLimitError:
        return True
    return False


def _exactly(message: str):
    return pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$")


@pytest.mark.parametrize(
    "pose, message",
    [
        (
            np.eye(3),
            "Expected hand_pose to be a pinocchio.SE3 or a 4x4 homogeneous matrix, "
            "got shape (3, 3)",
        ),
        (np.full((4, 4), np.nan), "Expected hand_pose to be finite, got NaN/inf entries"),
        (
            np.diag([1.0, 1.0, -1.0, 1.0]),
            "Expected the rotation block of hand_pose to be a rotation matrix "
            "(R^T R = I, det = +1)",
        ),
        (
            "pose",
            "Expected hand_pose to be a pinocchio.SE3 or a 4x4 homogeneous matrix, got str",
        ),
    ],
)
def test_bad_hand_pose(pose, message):
    arm = humanlike.load_robot("kuka_lwr4")
    with _exactly(message):
        arm.ik(pose, 0.0)
    with _exactly(message):
        arm.ik_all(pose, 0.0)


def test_bad_psi_and_q():
    arm = humanlike.load_robot("kuka_lwr4")
    T = arm.fk(np.full(7, 0.3))
    with _exactly("Expected psi to be a finite scalar [rad], got nan"):
        arm.ik(T, np.nan)
    with _exactly("Expected psi to be a finite scalar [rad], got array([0., 0.])"):
        arm.ik_all(T, np.zeros(2))
    with _exactly("Expected q to have shape (7,) [rad] for kuka_lwr4, got shape (6,)"):
        arm.swivel(np.zeros(6))
    with _exactly(f"Expected q to be finite [rad] for kuka_lwr4, got {np.full(7, np.nan)}"):
        arm.swivel_jacobian(np.full(7, np.nan))
    with _exactly(f"Expected q_seed to be finite [rad] for kuka_lwr4, got {np.full(7, np.inf)}"):
        arm.ik(T, 0.3, q_seed=np.full(7, np.inf))
    # a huge but finite configuration is finite (a @ a would overflow to inf)
    assert np.all(arm.check_q(np.full(7, 1e200)) == 1e200)


def test_mounted_lwr4_checks_its_rotation():
    from humanlike.kinematics.lwr4 import load_kuka_lwr4

    with _exactly("Expected base_rotation to be a rotation matrix (R^T R = I, det = +1)"):
        load_kuka_lwr4(base_rotation=2.0 * np.eye(3))
    with _exactly(
        "Expected base_rotation to be a rotation matrix of shape (3, 3), got shape (4, 4)"
    ):
        load_kuka_lwr4(base_rotation=np.eye(4))


def test_degenerate_configuration_raises():
    arm = humanlike.load_robot("kuka_lwr4")
    with pytest.raises(DegenerateGeometryError):
        arm.swivel(np.zeros(7))  # arm stretched straight up


def test_unknown_robot_lists_known_names():
    with pytest.raises(UnknownRobotError, match="kuka_lwr4"):
        humanlike.load_robot("kuka_iiwa")


def test_parametric_human_arm():
    arm = humanlike.load_robot("human_right_arm", upper_arm=0.31, forearm=0.25, hand=0.09)
    assert arm.upper_arm_length == pytest.approx(0.31)
    assert arm.forearm_length == pytest.approx(0.25)
    q = np.zeros(7)
    S, E, W = arm.centres(q)
    assert np.allclose(S, 0.0)  # rooted at the shoulder centre
    assert np.allclose(W, [0, 0, -0.56])  # hangs down: z up in the arm frame
    assert np.allclose(arm.fk(q).translation, [0, 0, -0.65])
    with pytest.raises(InvalidInputError, match="upper_arm"):
        humanlike.load_robot("human_right_arm", upper_arm=-1.0)


def test_left_and_right_arms_mirror():
    right = humanlike.load_robot("human_right_arm")
    left = humanlike.load_robot("human_left_arm")
    q = np.array([0.4, 0.6, 0.3, 1.0, 0.2, 0.3, 0.2])
    pr = right.fk(q).translation
    pl = left.fk(q).translation
    # The source model mirrors the arms through the sagittal (x-z) plane.
    assert np.allclose(pr * [1, -1, 1], pl, atol=1e-12)


def test_all_eight_branches_reach_the_pose(rng):
    arm = humanlike.load_robot("kuka_lwr4")
    q = np.array([0.3, 0.8, 0.2, 1.2, 0.1, 0.4, 0.0])
    T, psi = arm.fk(q), arm.swivel(q)
    branches = arm.ik_all(T, psi)
    assert len(branches) == 8
    for b in branches:
        Tb = pin.SE3(lwr4_dh_fk(b))
        assert np.linalg.norm(Tb.translation - T.translation) < 1e-9
        assert np.linalg.norm(pin.log3(T.rotation.T @ Tb.rotation)) < 1e-9
        assert abs(angle_diff(humanlike.swivel_angle(*arm.centres(b)), psi)) < 1e-9
    assert len({tuple(np.round(b, 6)) for b in branches}) == 8


@pytest.mark.parametrize("name", SRS_ARMS)
def test_named_frames_are_the_centres(name, rng):
    arm = humanlike.load_robot(name)
    q = arm.random_configuration(rng)
    S, E, W = arm.centres(q)
    for frame, point in zip(arm.frames[:3], (S, E, W), strict=True):
        assert np.allclose(arm.frame_placement(q, frame).translation, point)
    assert arm.frame_placement(q, arm.frames.hand) == arm.fk(q)
    with pytest.raises(humanlike.HumanlikeError, match="frames are"):
        arm.frame_id("no_such_frame")


ARMS = [*SRS_ARMS, "panda"]


@pytest.mark.parametrize("name", ARMS)
def test_every_arm_is_an_arm_with_its_points_as_frames(name, rng):
    from humanlike.control.kinematics import ArmKinematics
    from humanlike.kinematics import Arm, SRSArm

    arm = humanlike.load_robot(name)
    assert isinstance(arm, Arm)
    assert arm.has_closed_form_ik == isinstance(arm, SRSArm)
    kin = ArmKinematics(arm)
    q = arm.random_configuration(rng)
    S, E, W = arm.centres(q)
    for frame, point in zip(arm.frames[:3], (S, E, W), strict=True):
        np.testing.assert_allclose(arm.frame_placement(q, frame).translation, point, atol=1e-14)
    st = kin.compute(q)
    psi, jac = arm.swivel_and_jacobian(q)
    assert st.psi == pytest.approx(psi, abs=1e-14)
    np.testing.assert_allclose(st.swivel_jacobian, jac, atol=1e-14)
    np.testing.assert_allclose((st.shoulder, st.elbow, st.wrist), (S, E, W), atol=1e-14)


def test_numeric_ik_agrees_with_the_closed_form_on_the_lwr4(rng):
    from humanlike.kinematics import Arm

    arm = humanlike.load_robot("kuka_lwr4")
    for _ in range(3):
        q = arm.random_configuration(rng)
        pose, psi = arm.fk(q), arm.swivel(q)
        qn = Arm.ik(arm, pose, psi, q_seed=q + 0.05)  # the base class's numeric solver
        back = arm.fk(qn)
        np.testing.assert_allclose(back.translation, pose.translation, atol=1e-8)
        np.testing.assert_allclose(back.rotation, pose.rotation, atol=1e-8)
        assert abs(angle_diff(arm.swivel(qn), psi)) < 1e-8
        assert arm.within_limits(qn)


def test_lwr4_home_is_the_scenario_pose():
    from humanlike.kinematics.lwr4 import LWR4_HOME_POSE, LWR4_HOME_PSI

    arm = humanlike.load_robot("kuka_lwr4")
    oMh = arm.fk(arm.home)
    np.testing.assert_allclose(oMh.translation, LWR4_HOME_POSE[0], atol=1e-12)
    np.testing.assert_allclose(oMh.rotation, LWR4_HOME_POSE[1], atol=1e-12)
    assert arm.swivel(arm.home) == pytest.approx(LWR4_HOME_PSI, abs=1e-12)


def _act_points_and_swivel(arm, q):
    """S, E, W as pinocchio places them (``oMi[j].act(offset)``) and psi, J_psi from them."""
    from humanlike.kinematics.arm import swivel_jacobian_kernel

    m = arm.model
    d = m.createData()
    J = pin.computeJointJacobians(m, d, q)
    pairs = zip(arm.point_joints, arm.point_offsets, strict=True)
    pts = [np.array(d.oMi[j].act(o)) for j, o in pairs]
    jac = np.empty(7)
    psi, _ = swivel_jacobian_kernel(J, *pts, arm.swivel_reference, *arm.point_columns, jac)
    return pts, psi, jac


def _offset_arms():
    lwr = humanlike.load_robot("kuka_lwr4")
    panda = humanlike.load_robot("panda")
    with_offsets = humanlike.load_robot(
        urdf=panda.urdf_path,
        shoulder=("panda_joint2", (0.013, 0.05, -0.021)),
        elbow=("panda_link4", (0.03, -0.02, 0.011)),
        wrist=("panda_joint6", (0.088, 0.001, -0.003)),
        hand="panda_hand_tcp",
        home=panda.home,
    )
    # a model that has frames of these names already (the LWR4's, at the joint origins): the
    # points are then not those frames
    from humanlike.kinematics import Arm

    taken = Arm(
        "lwr4_offsets",
        lwr.model.copy(),
        shoulder=("lwr_a2", (0.0, 0.05, 0.0)),
        elbow=("lwr_a4", (0.01, 0.0, 0.02)),
        wrist="lwr_a6",
        hand_frame=lwr.hand_frame,
        home=lwr.home,
    )
    return {"joints": lwr, "frames": with_offsets, "act": taken}


def test_points_and_swivel_are_pinocchios_placements_bit_for_bit(rng):
    from humanlike.swivel.geometry import swivel_scalar

    # Arm reads S, E, W from the joint placements (zero offsets), from its own point frames
    # (offsets) or places them itself (the names taken): the same numbers as SE3.act each way,
    # also after another data is assigned
    for source, arm in _offset_arms().items():
        assert arm._point_source == source
        for k in range(40):
            if k == 20:
                arm.data = arm.model.createData()
            q = arm.random_configuration(rng)
            pts, psi, jac = _act_points_and_swivel(arm, q)
            for got, want in zip(arm.centres(q), pts, strict=True):
                np.testing.assert_array_equal(got, want)
            psi_arm, jac_arm = arm.swivel_and_jacobian(q)
            assert psi_arm == psi
            np.testing.assert_array_equal(jac_arm, jac)
            # psi alone reads the same placements: psi of the placed points, to the bit
            assert arm.swivel(q) == swivel_scalar(*pts, arm.swivel_reference)
            assert abs(arm.swivel(q) - psi) < 1e-12
    # the frames' placements are the points (the offsets are in the frames)
    arm = _offset_arms()["frames"]
    q = arm.random_configuration(rng)
    for frame, point in zip(arm.frames[:3], arm.centres(q), strict=True):
        np.testing.assert_array_equal(arm.frame_placement(q, frame).translation, point)


def test_centres_are_fresh_arrays(rng):
    arm = humanlike.load_robot("kuka_lwr4")
    q = arm.random_configuration(rng)
    S, E, W = arm.centres(q)
    keep = (S.copy(), E.copy(), W.copy())
    arm.swivel_and_jacobian(arm.home)
    arm.centres(arm.home)
    np.testing.assert_array_equal((S, E, W), keep)
    S[:] = 7.0
    np.testing.assert_array_equal(arm.centres(q)[0], keep[0])


def test_as_pose_of_an_se3_is_check_pose_of_it(rng):
    from humanlike._checks import check_pose
    from humanlike.kinematics import as_pose

    arm = humanlike.load_robot("kuka_lwr4")
    T = arm.fk(arm.random_configuration(rng))
    R, p = as_pose(T)
    R0, p0 = check_pose(T, "hand_pose")
    np.testing.assert_array_equal(R, R0)
    np.testing.assert_array_equal(p, p0)
    R[0, 0] = 5.0  # a copy, not the pose's own memory
    p[0] = 5.0
    assert T.rotation[0, 0] != 5.0 and T.translation[0] != 5.0
    # an SE3 holds any matrix and NaN: refused with check_pose's messages
    bad = [
        (pin.SE3(np.diag([1.0, 1.0, -1.0]), np.zeros(3)), "rotation block of hand_pose"),
        (pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0])), "hand_pose to be finite"),
    ]
    for pose, message in bad:
        with pytest.raises(InvalidInputError, match=re.escape(message)):
            as_pose(pose)
        with pytest.raises(InvalidInputError, match=re.escape(message)):
            arm.ik(pose, 0.3)


def test_check_seed_bounds_are_the_ranges_widened_by_2_pi(rng):
    arm = humanlike.load_robot("kuka_lwr4")
    arm.lower, arm.upper = arm.lower.copy(), arm.upper.copy()
    arm.lower[1], arm.upper[4] = -np.inf, np.inf  # no limit there: |seed| up to 1e6 rad
    lo = np.where(np.isfinite(arm.lower), arm.lower - 2 * np.pi, -1e6)
    hi = np.where(np.isfinite(arm.upper), arm.upper + 2 * np.pi, 1e6)
    for _ in range(300):
        seed = rng.uniform(lo - 1.0, hi + 1.0)
        seed[1] = rng.choice([-1e6 - 1.0, -1e6, 0.0])
        seed[4] = rng.choice([1e6, 1e6 + 1.0, 0.0])
        out = np.flatnonzero((seed < lo) | (seed > hi))
        if out.size:
            with pytest.raises(InvalidInputError, match=f"got joint {out[0] + 1} = "):
                arm.check_seed(seed)
        else:
            assert arm.check_seed(seed) is seed
