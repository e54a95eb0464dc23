"""``humanlike op3 ...``: model summary, demonstration generation, training and report.

The model and training modules are imported inside their commands: they load torch, which
``generate`` and ``report`` do not need.
"""

from __future__ import annotations

import json
from pathlib import Path

import click

from humanlike._io import check_output_dir, check_output_file
from humanlike.cli._backend import backend_options, check_scheduler
from humanlike.exceptions import DataFormatError
from humanlike.op3.dataset import generate_dataset, save_dataset
from humanlike.op3.paper import PAPER_INPUT, PAPER_N_IMAGES, PAPER_PARAMS, PAPER_RESOLUTION
from humanlike.op3.report import read_results, write_report
from humanlike.op3.scene import TEST_OBJECT, TRAIN_OBJECTS

__all__ = ["op3"]

MAX_SEED = 2**32 - 1  # humanlike.op3.train.MAX_SEED, written here to keep torch out (tested)


def _parse_models(text: str) -> tuple[int, ...]:
    try:
        models = tuple(int(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise click.BadParameter(
            f"expected comma-separated model numbers like 1,4, got {text!r}"
        ) from None
    if not models or any(m not in range(1, 7) for m in models):
        raise click.BadParameter(f"expected model numbers from 1..6, got {text!r}")
    if len(set(models)) != len(models):
        raise click.BadParameter(f"expected each model number once, got {text!r}")
    return models


@click.group()
def op3() -> None:
    """OP3 shoulder regression from head-camera images (Models 1-6 of the paper)."""


@op3.command()
@click.option("--json", "as_json", is_flag=True, help="Print machine-readable JSON.")
@click.option("--height", default=PAPER_RESOLUTION[0], show_default=True, help="Input height [px].")
@click.option("--width", default=PAPER_RESOLUTION[1], show_default=True, help="Input width [px].")
@click.option("--models", "models_text", default="1,2,3,4,5,6", show_default=True)
def summary(as_json: bool, height: int, width: int, models_text: str) -> None:
    """Layer output shapes and parameter counts of each model."""
    from humanlike.op3.models import build_model, summarize

    infos = [summarize(build_model(m, (3, height, width))) for m in _parse_models(models_text)]
    if as_json:
        click.echo(json.dumps(infos, indent=2))
        return
    for info in infos:
        m = info["model"]
        paper = (
            f" (paper at {'x'.join(map(str, PAPER_INPUT))}: {PAPER_PARAMS[m]:,})"
            if (height, width) == PAPER_RESOLUTION
            else ""
        )
        click.echo(
            f"Model {m} {info['kind']}  input {tuple(info['input_shape'])}  "
            f"parameters {info['n_params']:,}{paper}"
        )
        for row in info["layers"]:
            click.echo(f"  {row['name']:<26} {str(tuple(row['output'])):<16} {row['params']:>8,}")


@op3.command()
@click.option(
    "--n-images",
    default=PAPER_N_IMAGES,
    show_default=True,
    type=click.IntRange(min=1),
    help="Frames to record.",
)
@click.option(
    "--height",
    default=PAPER_RESOLUTION[0],
    show_default=True,
    type=click.IntRange(min=1),
    help="Image height [px].",
)
@click.option(
    "--width",
    default=PAPER_RESOLUTION[1],
    show_default=True,
    type=click.IntRange(min=1),
    help="Image width [px].",
)
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option(
    "--test",
    "test_episode",
    is_flag=True,
    help="Record the held-out orange-ball manipulation (one episode) instead.",
)
@click.option(
    "--out", "out", required=True, type=click.Path(dir_okay=False), help="Target .npz file."
)
def generate(
    n_images: int, height: int, width: int, seed: int, test_episode: bool, out: str
) -> None:
    """Teleoperate and render demonstrations into an .npz file (format: docs/op3.md)."""
    check_output_file(out, "--out")  # before the rendering: a bad folder fails now
    objects = (TEST_OBJECT,) if test_episode else TRAIN_OBJECTS
    ds = generate_dataset(
        n_images,
        height,
        width,
        objects,
        seed,
        progress=True,
        n_episodes=1 if test_episode else None,
    )
    save_dataset(ds, out)
    click.echo(
        f"wrote {len(ds)} frames ({height}x{width}, {ds.meta['n_episodes']} episodes) to {out}"
    )


@op3.command()
@click.option("--joint", type=click.Choice(["roll", "pitch"]), default="roll", show_default=True)
@click.option(
    "--models",
    "models_text",
    default="1,2,3,4,5,6",
    show_default=True,
    help="Comma-separated model numbers.",
)
@click.option(
    "--preset",
    "preset_name",
    type=click.Choice(["paper", "small", "quick"]),
    default="small",
    show_default=True,
)
@click.option("--out", "out", required=True, type=click.Path(file_okay=False))
@click.option(
    "--epochs", type=click.IntRange(min=1), default=None, help="Override the preset's epochs."
)
@click.option(
    "--n-images", type=click.IntRange(min=10), default=None, help="Override the preset's data size."
)
@click.option(
    "--threads", type=click.IntRange(min=1), default=None, help="torch threads (default: torch's)."
)
@click.option(
    "--seed",
    type=click.IntRange(min=0, max=MAX_SEED),
    default=None,
    help="Seed of data, split, initialisation and augmentation (default 0).",
)
@click.option("--no-progress", is_flag=True, help="No progress bars.")
@click.option(
    "--lookahead",
    type=click.IntRange(min=0),
    default=None,
    help="Label = joint position K key presses later (0, the default: the paper's).",
)
@click.option(
    "--device",
    type=click.Choice(["cpu", "cuda", "auto"]),
    default="cpu",
    show_default=True,
    help="Where to train: auto takes CUDA where torch sees a GPU, else the CPU.",
)
@click.option(
    "--amp",
    type=click.Choice(["auto", "off", "fp16", "bf16"]),
    default="auto",
    show_default=True,
    help="Mixed precision: auto is float16 with gradient scaling on CUDA, off on the CPU.",
)
@click.option(
    "--jobs",
    "n_jobs",
    type=click.IntRange(min=1),
    default=None,
    help="Models trained at once (one process each; default 1, or --scheduler local's cores).",
)
@backend_options
def train(
    joint: str,
    models_text: str,
    preset_name: str,
    out: str,
    epochs: int | None,
    n_images: int | None,
    threads: int | None,
    seed: int | None,
    no_progress: bool,
    lookahead: int | None,
    device: str,
    amp: str,
    n_jobs: int | None,
    backend: str,
    scheduler: str | None,
) -> None:
    """Train the models and write report.md, results.json and plots into OUT.

    Presets: paper (360x640, 5102 frames, 20 epochs: hours on a CPU, resumable: rerun the same
    command), small (240x426, 1200 frames, 12 epochs: 27 min measured on a shared 2-core machine,
    docs/op3.md), quick (under a minute with its rendering: tests, a first look).
    Each model is one job: --jobs N trains N at a time, --backend dask on a Dask cluster
    (docs/cluster.md); --device cuda (or auto) on a GPU with mixed precision.
    """
    from humanlike.op3.train import preset, run_training
    from humanlike.parallel import Backend

    scheduler = check_scheduler(backend, scheduler)

    cfg = preset(
        preset_name,
        joint=joint,
        models=_parse_models(models_text),
        epochs=epochs,
        n_images=n_images,
        threads=threads,
        seed=seed,
        progress=not no_progress,
        lookahead=lookahead,
        device=device,
        amp=amp,
    )
    check_output_dir(out, "--out")  # before the training: a bad folder fails now
    if backend == "local" and not n_jobs:
        where = None  # one model after the other in this process, as before
    else:
        where = Backend(backend, workers=n_jobs, scheduler=scheduler, threads=1)
    results = run_training(cfg, out, backend=where)
    for m, r in results["models"].items():
        click.echo(
            f"Model {m}: train {r['train_loss']:.5f}  val {r['val_loss']:.5f}  "
            f"params {r['n_params']:,}  train {r['train_s']:.1f} s  "
            f"test {r['test_s']:.2f} s"
        )
    click.echo(
        f"report: {Path(out) / 'report.md'} ({results['backend']}, {results['device']}, "
        f"mixed precision {results['amp']})"
    )


@op3.command()
@click.argument("out", type=click.Path(file_okay=False, exists=True))
def report(out: str) -> None:
    """Rewrite report.md and the plots of a finished run from its results.json."""
    p = Path(out) / "results.json"
    if not p.is_file():
        raise DataFormatError(f"{p} not found; expected the folder of a training run")
    results = read_results(p)
    check_output_dir(out, "OUT")
    click.echo(f"wrote {write_report(results, out)}")
