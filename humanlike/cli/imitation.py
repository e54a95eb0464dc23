"""``humanlike nav imitate``: collect, train and evaluate SMIL / SMIL-LSTM indoors (issue 15).

``--algo A --model M`` is one run (:func:`humanlike.nav.imitation.run.run_imitation`); ``--algo
all`` runs the comparison (:func:`~humanlike.nav.imitation.run.run_comparison`: BC, DAgger, safe
imitation and HG-DAgger with SMIL and SMIL-LSTM, the per-task baseline on the BC data, the
expert), whose runs are independent jobs (``--jobs``, ``--backend``, ``--scheduler``, as in
``humanlike compare``; :mod:`humanlike.parallel`). A rerun with the same ``--out`` resumes an
interrupted run. Torch is imported inside the command.

The command sits in the ``nav`` group (:mod:`.nav` registers it); the top-level ``humanlike
imitate`` of earlier versions is a hidden alias (:data:`imitate_deprecated`) that says so.
"""

from __future__ import annotations

import click

from humanlike._io import check_output_dir
from humanlike.cli._backend import backend_options, check_scheduler

__all__ = ["imitate", "imitate_deprecated"]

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
@click.option(
    "--speed-input",
    is_flag=True,
    help="The policy also sees its forward speed (a second image channel; docs/imitation.md).",
)
@click.option(
    "--seed",
    type=click.IntRange(min=0),
    default=0,
    show_default=True,
    help="Seed of weights and collection.",
)
@click.option(
    "--threads", default=1, show_default=True, type=click.IntRange(min=1), help="torch threads."
)
@click.option(
    "--jobs",
    "n_jobs",
    default=1,
    show_default=True,
    type=click.IntRange(min=1),
    help="With --algo all: runs at the same time (local pool, or --scheduler local workers).",
)
@backend_options
@click.option("--out", required=True, type=click.Path(file_okay=False), help="Output folder.")
def imitate(
    algo: str,
    model: str,
    preset_name: str,
    encoder: str | None,
    speed_input: bool,
    seed: int,
    threads: int,
    n_jobs: int,
    backend: str,
    scheduler: str | None,
    out: str,
) -> None:
    """Imitation learning of the four indoor tasks (SMIL, SMIL-LSTM; seeds/004).

    With --algo all the runs are independent jobs: --jobs N runs N at a time, --backend dask
    sends them to a Dask cluster (docs/cluster.md; --out must then be on a file system the
    workers share); the numbers do not depend on where they ran.
    """
    if algo != "all" and model == "all":
        raise click.BadParameter("expected one model with a single --algo", param_hint="--model")
    scheduler = check_scheduler(backend, scheduler)
    if algo != "all" and (n_jobs != 1 or backend != "local"):
        raise click.BadParameter(
            f"expected --jobs and --backend only with --algo all (one run is one job), got "
            f"--algo {algo} with --jobs {n_jobs} --backend {backend}",
            param_hint="--jobs/--backend",
        )
    check_output_dir(out)
    import torch

    from humanlike.nav.imitation.run import preset, run_comparison, run_imitation
    from humanlike.parallel import Backend

    torch.set_num_threads(max(1, threads))
    changes: dict = {"encoder": encoder} if encoder else {}
    if speed_input:
        changes["speed_input"] = True
    p = preset(preset_name, **changes)
    if algo == "all":
        models = ("smil", "smil-lstm") if model == "all" else (model,)
        be = Backend(backend, workers=n_jobs, scheduler=scheduler, threads=threads)
        comp = run_comparison(out, p, models=models, seed=seed, log=click.echo, backend=be)
        click.echo(f"wrote {out}/report.md ({len(comp['runs'])} runs, {be.describe()})")
        return
    res = run_imitation(algo, model, out, p, seed, log=click.echo)
    ov = res["evaluation"]["overall"]
    lo, hi = ov["success_ci95"]
    click.echo(
        f"success {ov['success_rate']:.2f} ({lo:.2f}-{hi:.2f}), "
        f"{res['totals']['expert_labels']} expert labels; wrote {out}/report.md"
    )


@click.pass_context
def _moved(ctx: click.Context, **kwargs: object) -> None:
    click.echo(
        "Warning: 'humanlike imitate' is deprecated and will go; use 'humanlike nav imitate' "
        "(the same options).",
        err=True,
    )
    ctx.invoke(imitate, **kwargs)


imitate_deprecated = click.Command(
    "imitate",
    params=list(imitate.params),
    callback=_moved,
    hidden=True,
    help="Deprecated: use 'humanlike nav imitate'.",
)
"""The top-level ``humanlike imitate`` of earlier versions: runs ``humanlike nav imitate`` after
a warning on stderr; not listed in ``humanlike --help``."""
