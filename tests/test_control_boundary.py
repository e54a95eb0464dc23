"""The control layer's public boundary: every config field, every value a simulate callable
returns and every CLI number is refused with an InvalidInputError that names it.
"""

# ruff: noqa: E501  (the tables hold each exact message on one line, as it is printed)

import math
from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.control import (
    AdaptiveConfig,
    ControllerConfig,
    HumanlikeController,
    ImpedanceConfig,
    LimitConfig,
    SimulationConfig,
    simulate,
)
from humanlike.control.simulation import ConstantWrench, SinusoidWrench, StepWrench
from humanlike.exceptions import ControlError, InvalidInputError

NAN = math.nan


def _raises_exactly(fn, message):
    with pytest.raises(InvalidInputError) as exc:
        fn()
    assert type(exc.value) is InvalidInputError
    assert str(exc.value) == message


CONTROLLER_BAD = [
    ("conditioning_every", 0, "Expected ControllerConfig.conditioning_every an integer >= 1, got 0"),
    ("conditioning_every", 2.5, "Expected ControllerConfig.conditioning_every an integer >= 1, got 2.5"),
    ("acceleration_filter", -1.0, "Expected ControllerConfig.acceleration_filter in [0, inf) [s], got -1.0"),
    ("swivel_rate_filter", -0.001, "Expected ControllerConfig.swivel_rate_filter in [0, inf) [s], got -0.001"),
    ("hand_gain", NAN, "Expected ControllerConfig.hand_gain to be a finite scalar [1/s], got nan"),
    ("hand_gain", 0.0, "Expected ControllerConfig.hand_gain in (0, inf) [1/s], got 0.0"),
    ("damping", NAN, "Expected ControllerConfig.damping to be a finite scalar [-], got nan"),
    ("damping", -1e-6, "Expected ControllerConfig.damping in [0, inf) [-], got -1e-06"),
    ("dt", 0.0, "Expected ControllerConfig.dt in (0, inf) [s], got 0.0"),
    ("dt", math.inf, "Expected ControllerConfig.dt to be a finite scalar [s], got inf"),
    ("priority", "lexicographic", "Expected ControllerConfig.priority to be one of ('strict', 'weighted'), got 'lexicographic'"),
    ("use_swivel_task", "yes", "Expected ControllerConfig.use_swivel_task to be True or False, got 'yes'"),
    ("hand_position_cost", -1.0, "Expected ControllerConfig.hand_position_cost in [0, inf) [-], got -1.0"),
    ("swivel_gain", math.inf, "Expected ControllerConfig.swivel_gain to be a finite scalar [1/s], got inf"),
    ("swivel_min_conditioning", 1.5, "Expected ControllerConfig.swivel_min_conditioning in [0, 1] [-], got 1.5"),
    ("swivel_rate_max", -2.0, "Expected ControllerConfig.swivel_rate_max in [0, inf) [rad/s], got -2.0"),
    ("swivel_std_min", NAN, "Expected ControllerConfig.swivel_std_min to be a finite scalar [rad], got nan"),
    ("swivel_std0", 0.0, "Expected ControllerConfig.swivel_std0 in (0, inf) [rad], got 0.0"),
    ("posture_gain", "1", "Expected ControllerConfig.posture_gain to be a finite scalar [1/s], got '1'"),
    ("singular_threshold", -0.1, "Expected ControllerConfig.singular_threshold in [0, inf) [-], got -0.1"),
    ("limits", None, "Expected ControllerConfig.limits to be a LimitConfig, got NoneType"),
    ("impedance", {}, "Expected ControllerConfig.impedance to be a ImpedanceConfig, got dict"),
]  # fmt: skip


@pytest.mark.parametrize("field, value, message", CONTROLLER_BAD)
def test_controller_config_refuses_each_bad_field(field, value, message):
    _raises_exactly(lambda: ControllerConfig(**{field: value}), message)
    _raises_exactly(lambda: replace(ControllerConfig(), **{field: value}), message)


def test_a_field_assigned_after_construction_is_caught_by_the_controller(arm, q0):
    cfg = ControllerConfig()
    cfg.conditioning_every = 0  # used to divide by zero on the first step
    _raises_exactly(
        lambda: HumanlikeController(arm, cfg, q0=q0),
        "Expected ControllerConfig.conditioning_every an integer >= 1, got 0",
    )
    cfg = ControllerConfig()
    cfg.impedance.damping_ratio = NAN
    _raises_exactly(
        lambda: HumanlikeController(arm, cfg, q0=q0),
        "Expected ImpedanceConfig.damping_ratio to be a finite scalar [-], got nan",
    )


def test_inf_swivel_std0_is_the_documented_off_value():
    assert ControllerConfig(swivel_std0=math.inf).swivel_std0 == math.inf


SUB_BAD = [
    (ImpedanceConfig, "damping_ratio", -0.1, "Expected ImpedanceConfig.damping_ratio in [0, inf) [-], got -0.1"),
    (ImpedanceConfig, "stiffness", (1.0, NAN), "Expected ImpedanceConfig.stiffness to be finite [N m/rad], got [ 1. nan]"),
    (ImpedanceConfig, "stiffness", (100.0, -1.0), "Expected ImpedanceConfig.stiffness in [0, inf) [N m/rad], got (100.0, -1.0)"),
    (ImpedanceConfig, "damping_update_every", 0, "Expected ImpedanceConfig.damping_update_every an integer >= 1, got 0"),
    (ImpedanceConfig, "torque_limit_scale", 0.0, "Expected ImpedanceConfig.torque_limit_scale in (0, 1] [-], got 0.0"),
    (ImpedanceConfig, "torque_limit_scale", 1.2, "Expected ImpedanceConfig.torque_limit_scale in (0, 1] [-], got 1.2"),
    (ImpedanceConfig, "extra_damping", (-1.0,) * 7, "Expected ImpedanceConfig.extra_damping in [0, inf) [N m s/rad], got (-1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0)"),
    (ImpedanceConfig, "inertia_feedforward", 1, "Expected ImpedanceConfig.inertia_feedforward to be True or False, got 1"),
    (AdaptiveConfig, "v_c", 0.0, "Expected AdaptiveConfig.v_c in (0, inf) [rad/s], got 0.0"),
    (AdaptiveConfig, "position_rules", 0, "Expected AdaptiveConfig.position_rules an integer >= 1, got 0"),
    (AdaptiveConfig, "sigma", NAN, "Expected AdaptiveConfig.sigma to be a finite scalar [-], got nan"),
    (AdaptiveConfig, "max_torque_fraction", 2.0, "Expected AdaptiveConfig.max_torque_fraction in [0, 1] [-], got 2.0"),
    (AdaptiveConfig, "basis_every", -1, "Expected AdaptiveConfig.basis_every an integer >= 1, got -1"),
    (AdaptiveConfig, "enabled", None, "Expected AdaptiveConfig.enabled to be True or False, got None"),
    (LimitConfig, "position_gain", 0.0, "Expected LimitConfig.position_gain in (0, inf) [1/s], got 0.0"),
    (LimitConfig, "velocity_scale", 1.5, "Expected LimitConfig.velocity_scale in (0, 1] [-], got 1.5"),
    (LimitConfig, "position_margin", -0.01, "Expected LimitConfig.position_margin in [0, inf) [rad], got -0.01"),
    (LimitConfig, "acceleration_limit", NAN, "Expected LimitConfig.acceleration_limit to be a finite scalar [rad/s^2], got nan"),
]  # fmt: skip


@pytest.mark.parametrize("cls, field, value, message", SUB_BAD)
def test_sub_configs_refuse_each_bad_field(cls, field, value, message):
    _raises_exactly(lambda: cls(**{field: value}), message)


SIM_BAD = [
    ("duration", -1.0, "Expected SimulationConfig.duration in (0, inf) [s], got -1.0"),
    ("duration", 0.0, "Expected SimulationConfig.duration in (0, inf) [s], got 0.0"),
    ("duration", NAN, "Expected SimulationConfig.duration to be a finite scalar [s], got nan"),
    ("duration", math.inf, "Expected SimulationConfig.duration to be a finite scalar [s], got inf"),
    ("payload_mass", -0.5, "Expected SimulationConfig.payload_mass in [0, inf) [kg], got -0.5"),
    ("noise_q", -1e-4, "Expected SimulationConfig.noise_q in [0, inf) [rad], got -0.0001"),
    ("noise_v", NAN, "Expected SimulationConfig.noise_v to be a finite scalar [rad/s], got nan"),
    ("seed", -1, "Expected SimulationConfig.seed an integer >= 0, got -1"),
    ("record_every", 0, "Expected SimulationConfig.record_every an integer >= 1, got 0"),
    ("payload_offset", (0.0, 0.0), "Expected SimulationConfig.payload_offset to have shape (3,) [m], got shape (2,)"),
]  # fmt: skip


@pytest.mark.parametrize("field, value, message", SIM_BAD)
def test_simulation_config_refuses_each_bad_field(field, value, message):
    _raises_exactly(lambda: SimulationConfig(**{field: value}), message)


@pytest.fixture
def short_run(arm, q0):
    """``run(target=..., psi_hat=..., wrench=..., config=...)``: 10 ms of the closed loop."""
    ctrl = HumanlikeController(arm, q0=q0)
    st = ctrl.reference_state()
    p0, R0 = st.hand_position.copy(), st.hand_rotation.copy()
    good_target = lambda t: (p0, R0, np.zeros(6))  # noqa: E731

    def run(target=good_target, psi_hat=None, wrench=None, config=None):
        cfg = config or SimulationConfig(duration=0.01)
        return simulate(ctrl, q0, target, cfg, psi_hat, wrench)

    run.p0, run.R0 = p0, R0
    return run


def test_a_good_short_run_passes_the_checks(short_run):
    res = short_run(psi_hat=lambda t: (1.25, 0.1), wrench=ConstantWrench([0.0, 1.0, 0.0]))
    assert res.t.size == 10 and np.all(res.psi_std == 0.1)


def test_simulate_refuses_bad_callable_outputs(short_run):
    p0, R0 = short_run.p0, short_run.R0
    z6 = np.zeros(6)
    nan_p = p0 + np.array([NAN, 0.0, 0.0])
    shear = R0.copy()
    shear[0, 1] += 0.1
    cases = [
        # NaN psi_hat: was numpy's LinAlgError
        (dict(psi_hat=lambda t: NAN), "Expected psi_hat at t=0 s to be a finite scalar [rad], got nan"),
        (dict(psi_hat=lambda t: (1.2, -0.1)), "Expected psi_hat std at t=0 s in [0, inf) [rad], got -0.1"),
        (dict(psi_hat=lambda t: (1.2, NAN)), "Expected psi_hat std at t=0 s to be a finite scalar [rad], got nan"),
        (dict(psi_hat=lambda t: (1.2, 0.1, 3)), "Expected psi_hat(t) to return psi or (psi, std), got a tuple of 3 at t=0 s"),
        # NaN target: was 200 silent QP failures
        (dict(target=lambda t: (nan_p, R0, z6)), f"Expected target position at t=0 s to be finite [m], got {nan_p}"),
        (dict(target=lambda t: (p0, shear, z6)), "Expected target rotation at t=0 s to be a rotation matrix (R^T R = I, det = +1)"),
        (dict(target=lambda t: (p0, R0, np.zeros(3))), "Expected target twist at t=0 s to have shape (6,) [m/s, rad/s], got shape (3,)"),
        (dict(target=lambda t: (p0, R0)), "Expected target(t) to return (position (3,), rotation (3, 3), twist (6,)), got tuple at t=0 s"),
        (dict(wrench=lambda t: np.full(6, NAN)), "Expected wrench at t=0 s to be finite, got [nan nan nan nan nan nan]"),
        (dict(wrench=5.0), "Expected wrench to be a callable of t [s] or None, got float"),
        (dict(target=None), "Expected target to be a callable of t [s], got NoneType"),
    ]  # fmt: skip
    for kwargs, message in cases:
        _raises_exactly(lambda kw=kwargs: short_run(**kw), message)


def test_simulate_checks_a_config_field_assigned_later(short_run):
    cfg = SimulationConfig(duration=0.01)
    cfg.payload_mass = -1.0  # was accepted
    _raises_exactly(
        lambda: short_run(config=cfg),
        "Expected SimulationConfig.payload_mass in [0, inf) [kg], got -1.0",
    )


WRENCH_BAD = [
    # a NaN frequency recorded 0 samples
    (lambda: SinusoidWrench([1.0, 0.0, 0.0], NAN), "Expected SinusoidWrench frequency to be a finite scalar [Hz], got nan"),
    (lambda: SinusoidWrench([1.0, 0.0, 0.0], -1.0), "Expected SinusoidWrench frequency in [0, inf) [Hz], got -1.0"),
    (lambda: SinusoidWrench([1.0, 0.0, 0.0], 1.0, phase=math.inf), "Expected SinusoidWrench phase to be a finite scalar [rad], got inf"),
    (lambda: StepWrench([1.0, 0.0, 0.0], start=NAN), "Expected StepWrench start to be a finite scalar [s], got nan"),
    (lambda: StepWrench([1.0, 0.0, 0.0], start=2.0, stop=1.0), "Expected StepWrench stop in [2, inf) [s], got 1.0"),
    (lambda: ConstantWrench([NAN, 0.0, 0.0]), "Expected wrench to be finite [N] or [N, N m], got [nan  0.  0.]"),
    (lambda: ConstantWrench([1.0, 2.0]), "Expected wrench as a force (3,) [N] or wrench (6,) [N, N m], got shape (2,)"),
]  # fmt: skip


@pytest.mark.parametrize("make, message", WRENCH_BAD)
def test_wrench_parameters_are_validated(make, message):
    _raises_exactly(make, message)


def test_step_wrench_may_last_forever():
    w = StepWrench([0.0, 15.0, 0.0], start=1.0)
    assert w.stop == math.inf and w(5.0)[1] == 15.0


@pytest.mark.parametrize(
    "args, option",
    [
        (["--seed", "-1"], "--seed"),
        (["--duration", "-1"], "--duration"),
        (["--duration", "nan"], "--duration"),
        (["--duration", "0"], "--duration"),
        (["--teleop-offset", "nan", "0", "0"], "--teleop-offset"),
        (["--force", "inf"], "--force"),
        (["--swivel-std0", "-1"], "--swivel-std0"),
        (["--swivel-std-min", "nan"], "--swivel-std-min"),
        (["--robot", "nope"], "--robot"),
    ],
)
def test_simulate_cli_refuses_bad_numbers_in_one_line(tmp_path, args, option):
    res = CliRunner().invoke(main, ["simulate", "--out", str(tmp_path), *args])
    assert res.exit_code == 2
    error_lines = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
    assert len(error_lines) == 1 and option in error_lines[0], res.output
    assert not (tmp_path / "metrics.json").exists()


def test_simulate_cli_does_not_offer_a_robot_that_is_not_an_arm(tmp_path):
    # the OP3 upper body always failed (run_and_save's RobotModelError): not a --robot choice
    res = CliRunner().invoke(main, ["simulate", "--robot", "op3", "--out", str(tmp_path)])
    assert res.exit_code == 2
    assert res.output.strip().splitlines()[-1] == (
        "Error: Invalid value for '--robot': 'op3' is not one of 'kuka_lwr4', "
        "'human_right_arm', 'human_left_arm', 'panda'."
    )


def test_simulate_cli_robot_option_reaches_the_scenario(tmp_path, monkeypatch):
    import humanlike.control.runner as runner

    seen = {}

    def fake_run_scenario(arm, cfg):
        seen["arm"] = arm
        raise ControlError("stop here")

    monkeypatch.setattr(runner, "run_scenario", fake_run_scenario)
    res = CliRunner().invoke(
        main, ["simulate", "--robot", "human_right_arm", "--out", str(tmp_path)]
    )
    assert res.exit_code == 2 and "stop here" in res.output
    assert seen["arm"].name == "human_right_arm"


def test_nan_target_pose_object_is_refused_by_step(arm, q0):
    ctrl = HumanlikeController(arm, q0=q0)
    T = pin.SE3(np.eye(3), np.array([NAN, 0.0, 0.5]))
    _raises_exactly(
        lambda: ctrl.step(q0, np.zeros(7), T), "Expected target to be finite, got NaN/inf entries"
    )
    _raises_exactly(
        lambda: ctrl.step(q0, np.zeros(7), arm.fk(q0), psi_std=0.1),
        "Expected psi_hat together with psi_std, got psi_std alone",
    )
    _raises_exactly(
        lambda: ctrl.step(q0, np.zeros(7), arm.fk(q0), psi_hat=1.0, psi_std=-1.0),
        "Expected psi_std in [0, inf) [rad], got -1.0",
    )


def test_no_deliberate_error_is_a_bare_builtin_exception():
    """Every ``raise`` of humanlike raises a HumanlikeError (or re-raises, or asserts an
    internal invariant with AssertionError / NotImplementedError), never a bare ValueError.
    """
    import ast
    from pathlib import Path

    import humanlike

    bare = {"ValueError", "TypeError", "KeyError", "IndexError", "RuntimeError", "Exception"}
    found = []
    for path in sorted(Path(humanlike.__file__).parent.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Raise) and node.exc is not None:
                exc = node.exc.func if isinstance(node.exc, ast.Call) else node.exc
                if isinstance(exc, ast.Name) and exc.id in bare:
                    found.append(f"{path.name}:{node.lineno} raise {exc.id}")
    assert not found, found
