"""``humanlike simulate``: run a control scenario and write metrics.json, plots and an animation."""

from __future__ import annotations

import math
from pathlib import Path

import click

from humanlike._checks import check_range
from humanlike.exceptions import InvalidInputError
from humanlike.robots import available_robots

__all__ = ["simulate"]

_ONLY = {  # option -> (parameter name, the scenario it applies to)
    "--force": ("force", "impedance"),
    "--swivel-model": ("swivel_model", "teleop"),
    "--swivel-std-min": ("swivel_std_min", "teleop"),
    "--swivel-std0": ("swivel_std0", "teleop"),
    "--teleop-mount": ("teleop_mount", "teleop"),
    "--teleop-data": ("teleop_data", "teleop"),
    "--teleop-side": ("teleop_side", "teleop"),
    "--teleop-offset": ("teleop_offset", "teleop"),
}


def _check_applies(ctx: click.Context, scenario: str) -> None:
    """Refuse an option given for a scenario that would ignore it (as the other verbs do)."""
    from click.core import ParameterSource

    given = (ParameterSource.COMMANDLINE, ParameterSource.ENVIRONMENT)
    ignored = [
        f"{opt} ({only} only)"
        for opt, (param, only) in _ONLY.items()
        if only != scenario and ctx.get_parameter_source(param) in given
    ]
    if ignored:
        raise click.UsageError(
            f"{', '.join(ignored)} would be ignored with --scenario {scenario}: leave "
            f"{'it' if len(ignored) == 1 else 'them'} out"
        )


ARM_ROBOTS = [name for name in available_robots() if name != "op3"]
"""The ``--robot`` choices: the 7-DoF arms of :func:`humanlike.load_robot` (the OP3 upper body
is not one; ``run_and_save`` refuses it)."""


def _number(low: float | None = None, strict: bool = False, allow_inf: bool = False):
    """A click callback: the value (each of a tuple) finite and in range
    (:func:`humanlike._checks.check_range`), else a one-line usage error.
    """

    def check(ctx, param, value):
        if value is None:
            return value
        for x in value if isinstance(value, tuple) else (value,):
            if allow_inf and x == math.inf:
                continue
            try:
                check_range(x, param.opts[0], low, None, lo_open=strict)
            except InvalidInputError as exc:
                raise click.BadParameter(str(exc)) from None
        return value

    return check


@click.command()
@click.option(
    "--robot",
    type=click.Choice(ARM_ROBOTS),
    default="kuka_lwr4",
    show_default=True,
    help="The arm to control (humanlike.load_robot(NAME); a 7-DoF arm).",
)
@click.option(
    "--scenario",
    type=click.Choice(["impedance", "nullspace", "teleop"]),
    default="nullspace",
    show_default=True,
    help="Which scenario to run.",
)
@click.option(
    "--swivel-model",
    default="human",
    show_default=True,
    help="Teleop psi_hat: 'human' (the shipped model trained on real people), a saved "
    "model's path, or 'recorded' (the recording's own psi, an oracle).",
)
@click.option(
    "--adaptive/--no-adaptive",
    default=True,
    show_default=True,
    help="Adaptive fuzzy term tau_F on or off.",
)
@click.option(
    "--swivel-std-min",
    type=float,
    default=None,
    callback=_number(low=0.0),
    help="psi_hat std [rad] up to which the swivel task keeps full weight (a model with an "
    "uncertainty estimate); default ControllerConfig.swivel_std_min.",
)
@click.option(
    "--swivel-std0",
    type=float,
    default=None,
    callback=_number(low=0.0, strict=True, allow_inf=True),
    help="Swivel weight 1/2 at std = swivel-std-min + this [rad]; 'inf' turns the confidence "
    "scaling off; default ControllerConfig.swivel_std0.",
)
@click.option(
    "--force",
    type=float,
    default=15.0,
    show_default=True,
    callback=_number(),
    help="Impedance scenario: unknown push on the hand [N].",
)
@click.option(
    "--teleop-mount",
    type=click.Choice(["upright", "ceiling", "shoulder"]),
    default="upright",
    show_default=True,
    help="Teleop scenario: base mounting (ceiling: base z down, the arm hangs from the shoulder; "
    "shoulder: base z out to the side and 45 deg down, like a human shoulder).",
)
@click.option(
    "--teleop-data",
    type=click.Path(exists=True, dir_okay=False),
    default=None,
    help="Teleop scenario: play this recording (arm CSV, Kinect CSV, human-assembly text) "
    "instead of the embedded 'pour' demonstration.",
)
@click.option(
    "--teleop-side",
    type=click.Choice(["right", "left"]),
    default="right",
    show_default=True,
    help="Teleop scenario: which arm of the recording to play (a left arm is mirrored).",
)
@click.option(
    "--teleop-offset",
    type=float,
    nargs=3,
    default=None,
    metavar="X Y Z",
    callback=_number(),
    help="Teleop scenario: workspace shift of the scaled human wrist [m] (world frame); default "
    "the mount's shift, or for --teleop-data the one that centres the recording where the "
    "embedded demonstration is on average.",
)
@click.option(
    "--duration",
    type=float,
    default=None,
    callback=_number(low=0.0, strict=True),
    help="Simulated time [s].",
)
@click.option("--full", is_flag=True, help="Full-length run (default: the fast one).")
@click.option("--solver", default=None, help="QP backend (daqp, proxqp, osqp, quadprog).")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option("--viewer", is_flag=True, help="Open a meshcat viewer with the animation.")
@click.option("--html", is_flag=True, help="Write the meshcat animation as animation.html.")
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Output folder.")
@click.pass_context
def simulate(
    ctx,
    robot,
    scenario,
    swivel_model,
    adaptive,
    swivel_std_min,
    swivel_std0,
    force,
    teleop_mount,
    teleop_data,
    teleop_side,
    teleop_offset,
    duration,
    full,
    solver,
    seed,
    viewer,
    html,
    out,
) -> None:
    """Simulate the human-like controller on a 7-DoF arm at 1 kHz; write metrics.json + plots.

    An option of another scenario than --scenario (--force: impedance; --swivel-model,
    --swivel-std-min, --swivel-std0, --teleop-*: teleop) is refused: it would be ignored.
    """
    from dataclasses import replace

    from humanlike._io import check_output_dir
    from humanlike.cli import HumanlikeCliError
    from humanlike.control.runner import run_and_save
    from humanlike.control.scenarios import ScenarioConfig
    from humanlike.exceptions import HumanlikeError
    from humanlike.robots import load_robot

    cfg = ScenarioConfig(
        name=scenario,
        full=full,
        duration=duration,
        adaptive=adaptive,
        force=force,
        swivel_model=swivel_model,
        seed=seed,
        teleop_mount=teleop_mount,
        teleop_data=teleop_data,
        teleop_side=teleop_side,
        teleop_offset=tuple(teleop_offset) if teleop_offset else None,
    )
    try:  # one line and exit code 2, as under the main group, also when called on its own
        ctrl = {}
        if solver:
            ctrl["solver"] = solver
        if swivel_std_min is not None:
            ctrl["swivel_std_min"] = swivel_std_min
        if swivel_std0 is not None:
            ctrl["swivel_std0"] = swivel_std0
        if ctrl:
            cfg.controller = replace(cfg.controller, **ctrl)  # validated
        _check_applies(ctx, scenario)
        if duration is not None and duration < cfg.controller.dt:
            raise click.BadParameter(
                f"Expected --duration of at least one control step ({cfg.controller.dt} s), "
                f"got {duration}",
                param_hint="'--duration'",
            )
        arm = load_robot(robot)
        check_output_dir(out, parents=True)  # after the options, before the work
        m = run_and_save(cfg, out, viewer=viewer, html=html, arm=arm)
    except HumanlikeError as exc:
        raise HumanlikeCliError(exc) from exc
    keys = (
        "hand_pos_rmse_m",
        "hand_rot_rmse_rad",
        "swivel_rmse_rad",
        "max_abs_torque_ratio",
        "joint_limit_violations",
        "nan_count",
        "qp_failures",
        "step_us_median",
    )
    for k in keys:
        click.echo(f"{k:>24}: {m[k]}")
    for k in (
        "adaptive_on_hand_pos_rmse_m",
        "adaptive_off_hand_pos_rmse_m",
        "adaptive_rmse_reduction",
        "without_swivel_hand_pos_rmse_m",
        "hand_error_ratio_with_vs_without",
        "swivel_weight_mean",
        "swivel_vs_recorded_rmse_rad",
        "with_swivel_swivel_vs_recorded_confident_rmse_rad",
        "with_swivel_swivel_vs_recorded_unsure_rmse_rad",
    ):
        if k in m:
            click.echo(f"{k:>24}: {m[k]}")
    click.echo(f"wrote {Path(out) / 'metrics.json'}")
