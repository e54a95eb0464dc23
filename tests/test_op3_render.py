import numpy as np
import pytest

from humanlike.exceptions import InvalidInputError
from humanlike.op3 import load_op3
from humanlike.op3.render import HeadCamera, Renderer
from humanlike.op3.scene import OBJECTS, PlacedObject, place_object

H, W = 90, 160


@pytest.fixture(scope="module")
def robot():
    return load_op3()


@pytest.fixture(scope="module")
def renderer(robot):
    return Renderer(robot, H, W)


def _ball():
    return PlacedObject(OBJECTS["ball"], np.array([0.19, 0.0, 0.03]))


def test_image_shape_and_dtype(renderer, robot):
    img = renderer.render(robot.symmetric_q(1.0, -1.0, 1.2), _ball())
    assert img.shape == (H, W, 3) and img.dtype == np.uint8


def test_deterministic(renderer, robot):
    q = robot.symmetric_q(1.0, -1.0, 1.2)
    a = renderer.render(q, _ball())
    b = renderer.render(q, _ball())
    c = Renderer(robot, H, W).render(q, _ball())
    assert np.array_equal(a, b) and np.array_equal(a, c)


def test_image_shows_the_arm_moving_with_the_shoulder(renderer, robot):
    q0 = robot.symmetric_q(1.0, -1.0, 1.2)
    base = renderer.render(q0, _ball())
    q1 = q0.copy()
    q1[robot.joint_index("r_sho_roll")] += 0.15  # right arm only
    moved = renderer.render(q1, _ball())
    diff = np.any(base != moved, axis=2)
    assert diff.sum() > 0.01 * H * W
    # the robot's right arm is on the right of its camera image (optical x = body -y)
    assert diff[:, W // 2 :].sum() > 10 * diff[:, : W // 2].sum()


def test_object_is_visible(renderer, robot):
    q = robot.symmetric_q(0.8, -1.2, 0.5)
    with_obj = renderer.render(q, _ball())
    without = renderer.render(q, None)
    assert np.any(with_obj != without, axis=2).sum() > 50


def test_camera_projection_of_object_centre_is_in_view(renderer, robot):
    q = robot.symmetric_q(0.8, -1.2, 0.5)
    obj = place_object("box", np.random.default_rng(0))
    col, row = renderer.camera.project(obj.center, robot.camera_pose(q))[0]
    assert 0 <= col < W and 0 <= row < H


def test_bad_camera_and_q(renderer):
    for h, got in ((0, "0"), (20.7, "20.7"), ("x", "'x'"), (True, "True"), (10**6, "1000000")):
        # 20.7 was cut to 20, True was 1, 'x' a raw ValueError, 10**6 a MemoryError
        with pytest.raises(InvalidInputError) as err:
            HeadCamera(h, 10)
        assert str(err.value) == f"Expected height an integer in 1..8192, got {got}"
    with pytest.raises(InvalidInputError, match="hfov"):
        HeadCamera(10, 10, hfov=4.0)
    with pytest.raises(InvalidInputError, match=r"shape \(8,\)"):
        renderer.render(np.zeros(6))


def _script_main(path):
    import runpy
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    return runpy.run_path(str(root / path), run_name="not_main")["main"]


def test_render_benchmark_keeps_explicit_sizes_with_quick_and_refuses_bad_ones(monkeypatch, capsys):
    main = _script_main("benchmarks/op3_render.py")
    monkeypatch.setattr("sys.argv", ["op3_render.py", "--quick", "--sizes", "24x32"])
    main()  # --quick replaced an explicit --sizes with 160x288 before
    assert capsys.readouterr().out.startswith("24x32: median")
    for args, message in (
        (["--repeats", "0"], "--repeats: expected a positive integer, got 0"),  # StatisticsError
        (["--sizes", "60"], "--sizes: expected HEIGHTxWIDTH like 240x426, got '60'"),
    ):
        monkeypatch.setattr("sys.argv", ["op3_render.py", *args])
        with pytest.raises(SystemExit) as err:
            main()
        assert err.value.code == 2 and message in capsys.readouterr().err
