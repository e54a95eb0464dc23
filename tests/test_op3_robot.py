import runpy
import shutil
from pathlib import Path

import numpy as np
import pytest

import humanlike
from humanlike.exceptions import InvalidInputError
from humanlike.op3.paper import HEAD_TILT
from humanlike.op3.robot import Op3Robot

OP3_DIR = Path(__file__).resolve().parents[1] / "robots" / "op3"


@pytest.fixture(scope="module")
def robot():
    return humanlike.load_robot("op3")


def test_load_robot_op3(robot):
    assert isinstance(robot, Op3Robot)
    assert robot.nq == 8
    assert set(robot.joint_names) == {
        "head_pan",
        "head_tilt",
        "r_sho_pitch",
        "r_sho_roll",
        "r_el",
        "l_sho_pitch",
        "l_sho_roll",
        "l_el",
    }
    for frame in ("r_hand", "l_hand", "cam_optical"):
        robot.frame_id(frame)


def test_spec_limits(robot):
    i = robot.joint_index
    assert robot.lower[i("r_sho_roll")] == pytest.approx(-0.5 * np.pi)
    assert robot.upper[i("r_sho_roll")] == pytest.approx(0.3 * np.pi)
    assert robot.lower[i("l_sho_roll")] == pytest.approx(-0.3 * np.pi)
    assert robot.upper[i("l_el")] == pytest.approx(0.5 * np.pi)


def test_zero_pose_matches_spec_offsets(robot):
    pts = robot.arm_points(np.zeros(8))
    # shoulder roll joint: body -> pitch (-0.001, -0.060, 0.111) + (0.019, -0.0285, -0.010)
    np.testing.assert_allclose(pts["r"].shoulder, [0.018, -0.0885, 0.101], atol=1e-12)
    np.testing.assert_allclose(pts["r"].hand - pts["r"].elbow, [0, -0.15, 0], atol=1e-12)


def test_left_arm_mirrors_right(robot, rng):
    for _ in range(5):
        q = robot.symmetric_q(*rng.uniform(-1.0, 0.9, 3))
        pts = robot.arm_points(q)
        for a, b in zip(pts["r"], pts["l"], strict=True):
            np.testing.assert_allclose(a * [1, -1, 1], b, atol=1e-12)


def test_camera_looks_down_at_demo_tilt(robot):
    pose = robot.camera_pose(robot.symmetric_q(0, -1.3, 0))
    z = pose.rotation[:, 2]  # optical axis in the body frame
    assert z[0] > 0 and z[2] < 0
    assert np.arcsin(-z[2]) == pytest.approx(-HEAD_TILT, abs=1e-6)


def test_bad_joint_and_options(robot):
    with pytest.raises(InvalidInputError, match="unknown OP3 joint"):
        robot.joint_index("r_knee")
    with pytest.raises(InvalidInputError, match=r"load_robot\('op3'\) among \[\], got unknown"):
        humanlike.load_robot("op3", scale=2)


def test_urdf_is_up_to_date_with_its_generator(tmp_path):
    shutil.copy(OP3_DIR / "generate_urdf.py", tmp_path / "generate_urdf.py")
    runpy.run_path(str(tmp_path / "generate_urdf.py"), run_name="__main__")
    assert (tmp_path / "op3.urdf").read_text() == (OP3_DIR / "op3.urdf").read_text()


def test_readme_and_licence():
    licence = (OP3_DIR / "LICENSE").read_text()
    assert "BSD 3-Clause" in licence and "the humanlike developers" in licence
    assert "Apache" in licence
    readme = (OP3_DIR / "README.md").read_text()
    for number in ("0.111", "0.0285", "0.0904", "0.1365", "0.04975", "1.0123", "1.34928"):
        assert number in readme
