"""``humanlike demo``: the main job on the embedded default data, written as one report."""

from __future__ import annotations

import json
from pathlib import Path

import click

from humanlike._io import check_output_dir

__all__ = ["demo"]


@click.command()
@click.option(
    "--out",
    type=click.Path(file_okay=False),
    default="report",
    show_default=True,
    help="Output folder.",
)
@click.option(
    "--full",
    is_flag=True,
    help="Full comparison (4 models x 5 folds x 10 runs, paper schedules) instead of the "
    "quick one.",
)
@click.option("--html", is_flag=True, help="Also write meshcat animations of the scenarios.")
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def demo(out: str, full: bool, html: bool, no_progress: bool) -> None:
    """Run the main job on the embedded default data and write a report."""
    from humanlike.demo import run_demo

    check_output_dir(out, "--out")  # before the work: a bad folder fails now, not at the end
    run_demo(out, full=full, html=html, progress=not no_progress)
    data = json.loads((Path(out) / "swivel" / "results.json").read_text())
    best = min(data["models"], key=lambda name: data[name]["rmse_mean"])
    click.echo(f"lowest held-out RMSE: {best} ({data[best]['rmse_mean']:.4f} rad)")
