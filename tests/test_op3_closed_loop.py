import numpy as np
import pytest
import torch

from humanlike.exceptions import InvalidInputError
from humanlike.op3 import load_op3
from humanlike.op3.closed_loop import run_closed_loop
from humanlike.op3.models import build_model
from humanlike.op3.scene import TEST_OBJECT, place_object
from humanlike.op3.teleop import ScriptedOperator


def test_closed_loop_model_drives_the_roll():
    torch.set_num_threads(1)
    torch.manual_seed(0)
    robot = load_op3()
    net = build_model(5, (3, 160, 288)).eval()
    net.set_label_stats(-0.9, 0.1)
    res = run_closed_loop({"roll": net}, robot, max_frames=30)
    n = len(res.reference)
    # the reference is the scripted operator's test manipulation (seed 10000), cut to 30 frames
    rng = np.random.default_rng(10_000)
    episode = ScriptedOperator(robot).run(place_object(TEST_OBJECT, rng), rng)
    assert n == 30 < len(episode)
    np.testing.assert_array_equal(res.reference, [f.q for f in episode[:n]])
    # a shorter cut is the same run's beginning
    short = run_closed_loop({"roll": net}, robot, max_frames=10)
    np.testing.assert_array_equal(short.q, res.q[:10])
    np.testing.assert_array_equal(short.predicted["roll"], res.predicted["roll"][:10])
    assert res.q.shape == (n, 8) and res.predicted["roll"].shape == (n,)
    roll = robot.joint_index("r_sho_roll")
    # after the first frame the roll follows the model's (mirrored) prediction, within the servo
    step = np.abs(np.diff(res.q[:, roll]))
    assert np.all(step <= 0.1 + 1e-12)
    np.testing.assert_allclose(res.q[:, robot.joint_index("l_sho_roll")], -res.q[:, roll])
    # joints without a model follow the teleoperated reference
    el = robot.joint_index("r_el")
    np.testing.assert_allclose(res.q[1:, el], res.reference[1:, el], atol=1e-12)
    assert res.rms["el"] == pytest.approx(0.0, abs=1e-12)


def test_closed_loop_bad_models():
    with pytest.raises(InvalidInputError, match="at least one model"):
        run_closed_loop({})
    with pytest.raises(InvalidInputError, match="'roll'/'pitch'"):
        run_closed_loop({"yaw": build_model(2, (3, 160, 288))})
    with pytest.raises(InvalidInputError, match=r"expected max_frames >= 1 or None, got 0"):
        run_closed_loop({"roll": build_model(2, (3, 160, 288))}, max_frames=0)


def test_manipulation_example_checks_its_options_before_training(tmp_path, capsys):
    import runpy
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    main = runpy.run_path(str(root / "examples/op3_manipulation.py"), run_name="x")["main"]
    (tmp_path / "file").write_text("x")
    for args, message in (
        # a FileExistsError after the training and the run before
        (["--out", str(tmp_path / "file")], "--out: expected a folder (or a new path), got"),
        (["--model", "7"], "argument --model: invalid choice: 7"),  # InvalidInputError trace
        (["--run", str(tmp_path)], "--run: expected the --out folder of `humanlike op3 train`"),
    ):
        with pytest.raises(SystemExit) as err:
            main([*args, "--quick"])
        assert err.value.code == 2 and message in capsys.readouterr().err
