"""``humanlike simulate``: run a control scenario and write metrics.json, plots and an animation."""

from __future__ import annotations

from pathlib import Path

import click

__all__ = ["simulate"]


@click.command()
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
    "--force",
    type=float,
    default=15.0,
    show_default=True,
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
    help="Teleop scenario: workspace shift of the scaled human wrist [m] (world frame); default "
    "the mount's shift, or for --teleop-data the one that centres the recording where the "
    "embedded demonstration is on average.",
)
@click.option("--duration", type=float, default=None, help="Simulated time [s].")
@click.option("--full", is_flag=True, help="Full-length run (default: the fast one).")
@click.option("--solver", default=None, help="QP backend (daqp, proxqp, osqp, quadprog).")
@click.option("--seed", type=int, default=0, show_default=True)
@click.option("--viewer", is_flag=True, help="Open a meshcat viewer with the animation.")
@click.option("--html", is_flag=True, help="Write the meshcat animation as animation.html.")
@click.option("--out", type=click.Path(file_okay=False), required=True, help="Output folder.")
def simulate(
    scenario,
    swivel_model,
    adaptive,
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
    """Simulate the human-like controller on the LWR4 at 1 kHz and write metrics.json + plots."""
    from humanlike.control.runner import run_and_save
    from humanlike.control.scenarios import ScenarioConfig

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
    if solver:
        cfg.controller.solver = solver
    from humanlike.exceptions import HumanlikeError

    try:
        m = run_and_save(cfg, out, viewer=viewer, html=html)
    except HumanlikeError as exc:  # a clear one-line message, not a traceback
        raise click.ClickException(str(exc)) from exc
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
    ):
        if k in m:
            click.echo(f"{k:>24}: {m[k]}")
    click.echo(f"wrote {Path(out) / 'metrics.json'}")
