"""``humanlike nav ...``: depth-image steering (seeds/002): worlds, training, evaluation.

``world`` writes a generated world file; ``train`` runs a training preset and writes the model;
``eval`` evaluates a model in unseen worlds and writes the report; ``imitate`` is the imitation
learning of the four indoor tasks (SMIL, SMIL-LSTM; seeds/004, :mod:`.imitation`). The torch
modules are imported inside ``train``, ``eval`` and ``imitate``.
"""

from __future__ import annotations

import time
from pathlib import Path

import click

from humanlike._io import check_output_dir, check_output_file
from humanlike.cli.imitation import imitate

__all__ = ["nav"]


def _log(text: str) -> None:
    click.echo(f"{time.strftime('%H:%M:%S')} {text}", err=True)


def _parse_worlds(text: str) -> tuple[int, ...]:
    """World seeds from ``100,101`` or ``100-111`` (a clear usage error otherwise)."""
    seeds: list[int] = []
    for part in text.split(","):
        a, sep, b = (x.strip() for x in part.partition("-"))
        if not (a.isdigit() and (b.isdigit() if sep else not b)) or (sep and int(b) < int(a)):
            raise click.BadParameter(
                f"expected world seeds as 100,101,102 or 100-111, got {text!r}",
                param_hint="--test-worlds",
            )
        seeds.extend(range(int(a), int(b if sep else a) + 1))
    if len(set(seeds)) != len(seeds) or not seeds:
        raise click.BadParameter(
            f"expected distinct world seeds, got {text!r}", param_hint="--test-worlds"
        )
    return tuple(seeds)


@click.group()
def nav() -> None:
    """Steering a mobile robot like a person from depth images (TaiNet, seeds/002), and
    imitation learning of indoor tasks (SMIL, seeds/004).
    """


nav.add_command(imitate)


@nav.command()
@click.option(
    "--seed", type=click.IntRange(min=0), default=0, show_default=True, help="World seed."
)
@click.option("--nx", type=int, default=4, show_default=True, help="Junction nodes along x.")
@click.option("--ny", type=int, default=3, show_default=True, help="Junction nodes along y.")
@click.option("--out", type=click.Path(path_type=Path), required=True, help="World file (.json).")
def world(seed: int, nx: int, ny: int, out: Path) -> None:
    """Generate a world and write its JSON world file."""
    from humanlike.nav.world import generate_world

    check_output_file(out)
    w = generate_world(seed, nx=nx, ny=ny)
    w.save(out)
    click.echo(
        f"{out}: {w.size[0]:g} x {w.size[1]:g} m, {len(w.obstacles)} solids, "
        f"{len(w.nodes)} nodes, {len(w.edges)} corridors, {len(w.rooms)} rooms"
    )


@nav.command()
@click.option(
    "--preset",
    type=click.Choice(["paper", "large", "quick"]),
    default="paper",
    show_default=True,
    help="paper: 1104 images, 750 train / 354 test; large: 10,000 of 24,000 frames, 8 worlds; "
    "quick: 200 frames of 2 worlds, 1 epoch (a smoke run).",
)
@click.option("--epochs", type=click.IntRange(1, 1000), default=None, help="Override the epochs.")
@click.option("--threads", type=click.IntRange(1, 64), default=1, show_default=True)
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True)
@click.option(
    "--no-flip",
    is_flag=True,
    help="No mirror augmentation (the paper had none; it applies only with --explore graph, "
    "the view explorer's data are never mirrored).",
)
@click.option(
    "--explore",
    type=click.Choice(["view", "graph"]),
    default="view",
    show_default=True,
    help="How the operator explores for the data: view (by the free space it sees, the "
    "paper's setting) or graph (the corridor-graph explorer of the first version).",
)
@click.option(
    "--train-worlds",
    type=click.IntRange(1, 100),  # 100 and above are the test worlds
    default=None,
    help="Override: train in worlds 0..N-1 (the unseen test worlds stay 100, 101, ...).",
)
@click.option(
    "--seconds",
    type=click.FloatRange(1.0, 36000.0),
    default=None,
    help="Override: operator driving time per training world [s].",
)
@click.option("--out", type=click.Path(path_type=Path), required=True, help="Output folder.")
def train(
    preset: str,
    epochs: int | None,
    threads: int,
    seed: int,
    no_flip: bool,
    explore: str,
    train_worlds: int | None,
    seconds: float | None,
    out: Path,
) -> None:
    """Train TaiNet: writes tainet.safetensors and train.json into --out."""
    from humanlike.nav.train import preset_with, run_training

    check_output_dir(out)
    changes: dict = {"threads": threads, "seed": seed, "flip": not no_flip, "explore": explore}
    if epochs is not None:
        changes["epochs"] = epochs
    if train_worlds is not None:
        changes["train_worlds"] = tuple(range(train_worlds))
    if seconds is not None:
        changes["seconds"] = seconds
    res = run_training(preset_with(preset, **changes), out, _log)
    for name in ("test_same_worlds", "unseen", "unseen_all"):
        if name in res:
            m = res[name]
            click.echo(
                f"{name:<17} n {m['n']:5d}  accuracy {m['accuracy']:.3f}  class mean "
                f"{m['class_mean_accuracy']:.3f}  left/right {m['left_right_confusions']}  "
                f"ECE {m['ece_uncalibrated']:.3f} -> {m['ece']:.3f}"
            )
    h = res["history"]
    click.echo(
        f"temperature {h['temperature']:.3f}, best epoch {h['best_epoch']}, training "
        f"{h['train_seconds']:.0f} s, total {res['total_seconds']:.0f} s -> {out}"
    )


@nav.command(name="eval")
@click.option(
    "--model",
    type=click.Path(path_type=Path, dir_okay=False),
    required=True,
    help="A tainet.safetensors written by humanlike nav train.",
)
@click.option(
    "--seconds",
    type=click.FloatRange(1.0, 3600.0),
    default=120.0,
    show_default=True,
    help="Length of each closed-loop exploration run [s].",
)
@click.option(
    "--test-worlds",
    default=None,
    help="Unseen world seeds, as 100,101,102 or 100-111 (default: the model's preset's).",
)
@click.option("--no-html", is_flag=True, help="Skip the meshcat animation.")
@click.option("--threads", type=click.IntRange(1, 64), default=1, show_default=True)
@click.option("--out", type=click.Path(path_type=Path), required=True, help="Output folder.")
def eval_(
    model: Path, seconds: float, test_worlds: str | None, no_html: bool, threads: int, out: Path
) -> None:
    """Evaluate a model in unseen worlds: report.md, results.json, plots, run.html."""
    from humanlike.nav.evaluate import run_evaluation

    worlds = None if test_worlds is None else _parse_worlds(test_worlds)
    check_output_dir(out)
    res = run_evaluation(
        model,
        out,
        explore_seconds=seconds,
        test_worlds=worlds,
        html=not no_html,
        log=_log,
        threads=threads,
    )
    b, r = res["unseen_balanced"], res["route"]
    click.echo(
        f"unseen balanced: accuracy {b['accuracy']:.3f}, class mean "
        f"{b['class_mean_accuracy']:.3f}; route MAD wta {r['mad_wta']:.4f}, confidence "
        f"{r['mad_confidence']:.4f} rad/s"
    )
    for c, e in res["explore"].items():
        click.echo(
            f"{c:<17} {e['distance_m']:7.1f} m  {e['collisions']:3d} collisions  "
            f"{e['collisions_per_100m']:5.2f} /100 m  coverage {e['coverage_mean']:.3f}"
        )
    click.echo(f"-> {out / 'report.md'}")
