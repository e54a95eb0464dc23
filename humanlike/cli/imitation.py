"""``humanlike imitate``: collect, train and evaluate SMIL / SMIL-LSTM indoors (issue 15).

``--algo A --model M`` is one run (:func:`humanlike.nav.imitation.run.run_imitation`); ``--algo
all`` runs the comparison (:func:`~humanlike.nav.imitation.run.run_comparison`: BC, DAgger, safe
imitation and HG-DAgger with SMIL and SMIL-LSTM, the per-task baseline on the BC data, the
expert). A rerun with the same ``--out`` resumes an interrupted run. Torch is imported inside
the command.
"""

from __future__ import annotations

import click

from humanlike._io import check_output_dir

__all__ = ["imitate"]

_ALGOS = ("bc", "dagger", "safe", "hg-dagger", "doubt", "all")
_MODELS = ("smil", "smil-lstm", "pertask", "pertask-lstm", "all")


@click.command()
@click.option(
    "--algo",
    type=click.Choice(_ALGOS),
    required=True,
    help="Collection algorithm; 'all' runs the comparison.",
)
@click.option(
    "--model",
    type=click.Choice(_MODELS),
    default="smil-lstm",
    show_default=True,
    help="Policy network; with --algo all, 'all' means SMIL and SMIL-LSTM.",
)
@click.option(
    "--preset",
    "preset_name",
    type=click.Choice(["reduced", "full", "smoke"]),
    default="reduced",
    show_default=True,
    help="Run size (docs/imitation.md).",
)
@click.option(
    "--encoder",
    type=click.Choice(["small", "resnet18"]),
    default=None,
    help="Override the preset's image encoder.",
)
@click.option("--seed", default=0, show_default=True, help="Seed of weights and collection.")
@click.option("--threads", default=1, show_default=True, help="torch threads.")
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Output folder.")
def imitate(
    algo: str, model: str, preset_name: str, encoder: str | None, seed: int, threads: int, out: str
) -> None:
    """Imitation learning of the four indoor tasks (SMIL, SMIL-LSTM; seeds/004)."""
    if algo != "all" and model == "all":
        raise click.BadParameter("expected one model with a single --algo", param_hint="--model")
    check_output_dir(out)
    import torch

    from humanlike.nav.imitation.run import preset, run_comparison, run_imitation

    torch.set_num_threads(max(1, threads))
    p = preset(preset_name, **({"encoder": encoder} if encoder else {}))
    if algo == "all":
        models = ("smil", "smil-lstm") if model == "all" else (model,)
        comp = run_comparison(out, p, models=models, seed=seed, log=click.echo)
        click.echo(f"wrote {out}/report.md ({len(comp['runs'])} runs)")
        return
    res = run_imitation(algo, model, out, p, seed, log=click.echo)
    ov = res["evaluation"]["overall"]
    lo, hi = ov["success_ci95"]
    click.echo(
        f"success {ov['success_rate']:.2f} ({lo:.2f}-{hi:.2f}), "
        f"{res['totals']['expert_labels']} expert labels; wrote {out}/report.md"
    )
