"""What the scenarios, ``run_and_save``, ``humanlike simulate`` and ``load_robot(urdf=...)``
refuse or warn about (review of the control layer): a URDF arm's default home where the hand's
null space does not move the elbow, a copy of the LWR4's URDF on a rotated mount, a hand frame
that is not a name, the OP3 in ``run_and_save``, a run shorter than one control step, options of
another scenario, an unwrapped psi in the teleop start's message.
"""

from __future__ import annotations

import shutil
import warnings

import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner

import humanlike
from humanlike.cli import main
from humanlike.cli.simulate import ARM_ROBOTS
from humanlike.control.runner import run_and_save
from humanlike.control.scenarios import ScenarioConfig, run_scenario
from humanlike.control.teleop import start_configuration
from humanlike.exceptions import ControlError, InvalidInputError, RobotModelError
from humanlike.kinematics import Arm
from humanlike.kinematics.panda import PANDA_URDF
from humanlike.kinematics.resources import example_robot_data_path, robot_dir
from humanlike.kinematics.urdf_arm import HomeConfigurationWarning

PANDA_POINTS = dict(shoulder="panda_joint2", elbow="panda_joint4", wrist="panda_joint6")
LWR4_POINTS = dict(shoulder="lwr_a2", elbow="lwr_a4", wrist="lwr_a6", hand="lwr_flange")


@pytest.fixture(scope="module")
def panda_urdf():
    return example_robot_data_path(PANDA_URDF)


# ------------------------------------------------------------------ load_robot(urdf=...)
def test_default_home_on_aligned_axes_warns(panda_urdf):
    # the middle of the Panda's ranges has q2 = 0: axes 1 and 3 aligned, the null space of the
    # hand turns joints 1 and 3 against each other and leaves the elbow where it is (the
    # null-space scenario then saturated joints 1 and 3 in 1994 of 2000 steps)
    with pytest.warns(HomeConfigurationWarning) as rec:
        arm = humanlike.load_robot(urdf=panda_urdf, **PANDA_POINTS, hand="panda_hand_tcp")
    assert len(rec) == 1
    assert rec[0].filename == __file__  # the user's line, not load_robot's
    msg = str(rec[0].message)
    assert msg.startswith(
        "panda: the default home (the middle of the joint ranges, [ 0.     0.     0.    -1.571  "
        "0.     1.868  0.   ]) is singular for the swivel task: the hand's null space moves psi "
        "by "
    )
    assert msg.endswith(
        "rad/rad, expected at least 0.1 (two joint axes aligned, or the hand Jacobian singular: "
        "smallest singular value 0.146); the scenarios start there (hold the hand, sweep psi); "
        "pass home= a configuration away from aligned joint axes and the limits "
        "(robots/panda/README.md, 'The home configuration', says how the Panda's was chosen)"
    )
    assert np.allclose(arm.home, 0.5 * (arm.lower + arm.upper))


def test_default_home_with_psi_undefined_warns():
    # the middle of the LWR4's ranges is the stretched arm: psi undefined
    with pytest.warns(HomeConfigurationWarning, match=r"leaves psi undefined \(elbow on the"):
        humanlike.load_robot(urdf=robot_dir("kuka_lwr4") / "kuka_lwr4.urdf", **LWR4_POINTS)


def test_a_chosen_home_does_not_warn(panda_urdf):
    home = humanlike.load_robot("panda").home
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        humanlike.load_robot(urdf=panda_urdf, **PANDA_POINTS, hand="panda_hand_tcp", home=home)


def test_a_hand_frame_that_is_not_a_name_is_refused(panda_urdf):
    # was Boost.Python's ArgumentError from Model.existFrame(5)
    with pytest.raises(RobotModelError) as exc:
        humanlike.load_robot(urdf=panda_urdf, **PANDA_POINTS, hand=5)
    assert str(exc.value) == "panda: expected the hand frame named by a string, got 5"


# ------------------------------------------------------------------ teleop mounts
def test_a_copy_of_the_lwr4_urdf_named_kuka_lwr4_is_refused_on_a_rotated_mount(tmp_path):
    # was AttributeError 'Arm' object has no attribute 'geometry' (and, for an SRSArm, the
    # stock LWR4 silently rebuilt in place of the user's edited copy)
    copy = tmp_path / "kuka_lwr4.urdf"
    shutil.copy(robot_dir("kuka_lwr4") / "kuka_lwr4.urdf", copy)
    home = humanlike.load_robot("kuka_lwr4").home
    mine = humanlike.load_robot(urdf=copy, **LWR4_POINTS, home=home)
    assert mine.name == "kuka_lwr4"
    with pytest.raises(RobotModelError) as exc:
        run_scenario(mine, ScenarioConfig(name="teleop", teleop_mount="ceiling", duration=0.01))
    assert str(exc.value) == (
        "Expected the LWR4 (load_robot('kuka_lwr4')) for teleop_mount 'ceiling', got Arm "
        f"'kuka_lwr4' from {copy}: the rotated mounts rebuild the stock LWR4 "
        "(robots/kuka_lwr4/kuka_lwr4.urdf); use teleop_mount='upright' on this arm"
    )


def test_teleop_start_message_gives_a_wrapped_psi():
    # the last swivel angle tried is psi_hat - pi: -3 - pi was printed as -6.1416 rad
    arm = humanlike.load_robot("human_right_arm")
    M = arm.fk(arm.home)
    p, R = M.translation + np.array([0.0, 0.3, 0.0]), pin.utils.rpyToMatrix(0.0, np.pi / 2, 0.0)
    with pytest.raises(ControlError, match=r"psi=0\.1416 rad is within the joint limits"):
        start_configuration(arm, p, R, -3.0)


# ------------------------------------------------------------------ run_and_save, run_scenario
def test_run_and_save_refuses_the_op3_with_robot_model_error(tmp_path):
    # was a ControlError (the controller and run_scenario raise RobotModelError for it)
    with pytest.raises(RobotModelError) as exc:
        run_and_save(
            ScenarioConfig(name="nullspace"), tmp_path / "o", arm=humanlike.load_robot("op3")
        )
    assert str(exc.value) == (
        "Expected a 7-DoF arm (humanlike.kinematics.Arm, e.g. load_robot('kuka_lwr4') or "
        "load_robot('panda')) for scenario 'nullspace', got Op3Robot 'op3'"
    )
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("duration", [1e-9, 0.0009, float("nan")])
def test_run_scenario_refuses_a_run_shorter_than_one_step(duration):
    # 1e-9 s ran 0 steps and returned metrics full of NaN
    with pytest.raises(InvalidInputError) as exc:
        run_scenario(humanlike.load_robot("kuka_lwr4"), ScenarioConfig(duration=duration))
    assert str(exc.value) == (
        f"Expected ScenarioConfig.duration of at least one control step (0.001 s), got {duration}"
    )


def test_a_missing_swivel_model_fails_before_the_teleop_work(monkeypatch, tmp_path):
    import humanlike.control.scenarios as scenarios
    from humanlike.exceptions import ModelFileError

    def forbidden(*args, **kwargs):
        raise AssertionError("the trajectory was built before the model file was read")

    monkeypatch.setattr(scenarios, "teleop_trajectory", forbidden)
    cfg = ScenarioConfig(name="teleop", swivel_model=str(tmp_path / "none.safetensors"))
    with pytest.raises(ModelFileError, match="no such model file"):
        run_scenario(humanlike.load_robot("kuka_lwr4"), cfg)


# ------------------------------------------------------------------ humanlike simulate
def test_every_robot_choice_is_an_arm():
    assert "op3" not in ARM_ROBOTS
    assert ARM_ROBOTS
    for name in ARM_ROBOTS:
        assert isinstance(humanlike.load_robot(name), Arm), name


def _error_line(args):
    res = CliRunner().invoke(main, ["simulate", *map(str, args)])
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    assert "Traceback" not in res.output
    return res.output.strip().splitlines()[-1]


def test_simulate_refuses_a_duration_below_one_step(tmp_path):
    line = _error_line(["--duration", "1e-9", "--out", tmp_path / "s"])
    assert line == (
        "Error: Invalid value for '--duration': Expected --duration of at least one control "
        "step (0.001 s), got 1e-09"
    )
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--scenario", "nullspace", "--swivel-model", "/nonexistent.safetensors"],
            "Error: --swivel-model (teleop only) would be ignored with --scenario nullspace: "
            "leave it out",
        ),
        (
            [
                "--scenario",
                "nullspace",
                "--swivel-model",
                "/nonexistent.safetensors",
                "--force",
                "99",
            ],  # fmt: skip
            "Error: --force (impedance only), --swivel-model (teleop only) would be ignored "
            "with --scenario nullspace: leave them out",
        ),
        (
            ["--scenario", "teleop", "--force", "15"],
            "Error: --force (impedance only) would be ignored with --scenario teleop: leave it out",
        ),
        (
            [
                "--scenario",
                "impedance",
                "--teleop-mount",
                "upright",
                "--teleop-offset",
                "0",
                "0",
                "0",
            ],
            "Error: --teleop-mount (teleop only), --teleop-offset (teleop only) would be ignored "
            "with --scenario impedance: leave them out",
        ),
        (
            ["--swivel-std0", "inf"],
            "Error: --swivel-std0 (teleop only) would be ignored with --scenario nullspace: "
            "leave it out",
        ),
    ],
)
def test_simulate_refuses_options_of_another_scenario(tmp_path, args, message):
    assert _error_line([*args, "--out", tmp_path / "s"]) == message
    assert not (tmp_path / "s").exists()
