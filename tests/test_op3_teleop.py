import numpy as np
import pytest

from humanlike.op3 import load_op3
from humanlike.op3.robot import HAND_RADIUS
from humanlike.op3.scene import OBJECTS, TRAIN_OBJECTS, place_object
from humanlike.op3.teleop import KEYMAP, ScriptedOperator, TeleopConfig, hand_ik


@pytest.fixture(scope="module")
def robot():
    return load_op3()


def _surface_distance(obj, p):
    """Distance [m] from point p to the object's surface (negative inside)."""
    local = obj.rotation.T @ (p - obj.center)
    s = obj.spec
    if s.shape == "sphere":
        return np.linalg.norm(local) - s.size[0]
    if s.shape == "cylinder":
        radial = np.hypot(local[0], local[1]) - s.size[0]
        return max(radial, abs(local[2]) - s.size[1] / 2)
    q = np.abs(local) - np.array(s.size) / 2
    return np.linalg.norm(np.maximum(q, 0)) + min(q.max(), 0)


def test_hand_ik_reaches_target(robot):
    target = np.array([0.19, -0.06, 0.03])
    arm, err = hand_ik(robot, target)
    assert err < 1e-3
    np.testing.assert_allclose(
        robot.arm_points(robot.symmetric_q(*arm))["r"].hand, target, atol=1e-3
    )


@pytest.mark.parametrize("name", TRAIN_OBJECTS)
def test_teleoperation_reaches_and_lifts_the_object(robot, name):
    rng = np.random.default_rng(7)
    obj = place_object(name, rng)
    z0 = obj.center[2]
    frames = ScriptedOperator(robot).run(obj, rng)
    phases = np.array([f.phase for f in frames])
    grasp = frames[np.nonzero(phases == 1)[0][-1]]
    grasp_obj = type(obj)(obj.spec, grasp.object_center, obj.yaw)
    pts = robot.arm_points(grasp.q)
    for side in ("r", "l"):
        d = _surface_distance(grasp_obj, pts[side].hand) - HAND_RADIUS
        assert abs(d) < 0.015, f"{name}: {side} hand {d:.4f} m from the surface"
    assert frames[-1].object_center[2] > z0 + 0.03  # lifted into the hands
    assert frames[-1].phase == 2


def test_each_frame_is_one_key_press(robot):
    rng = np.random.default_rng(3)
    cfg = TeleopConfig()
    frames = ScriptedOperator(robot, cfg).run(place_object("glass", rng), rng)
    right = [robot.joint_index("r_" + j) for j in ("sho_pitch", "sho_roll", "el")]
    left = [robot.joint_index("l_" + j) for j in ("sho_pitch", "sho_roll", "el")]
    for a, b in zip(frames[:-1], frames[1:], strict=True):
        assert b.key in KEYMAP
        dq = b.q[right] - a.q[right]
        changed = np.nonzero(np.abs(dq) > 1e-12)[0]
        assert len(changed) <= 1  # one joint per press (0 when pressed against a limit)
        if len(changed):
            assert abs(dq[changed[0]]) == pytest.approx(cfg.step)
            assert changed[0] == KEYMAP[b.key][0]
        np.testing.assert_allclose(b.q[left], -b.q[right])


def test_same_seed_same_episode(robot):
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(11)
        frames = ScriptedOperator(robot).run(place_object("sponge", rng), rng)
        runs.append(np.array([f.q for f in frames]))
    assert np.array_equal(*runs)


def test_objects_are_the_papers_five_plus_test_ball():
    assert set(TRAIN_OBJECTS) == {"storage_box", "sponge", "glass", "ball", "box"}
    assert "orange_ball" in OBJECTS and "orange_ball" not in TRAIN_OBJECTS
