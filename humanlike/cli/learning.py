"""``humanlike compare`` and ``humanlike fit``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import fields
from pathlib import Path
from typing import Any

import click
from click.core import ParameterSource

from humanlike._io import check_output_dir, check_output_file
from humanlike.cli._backend import backend_options, check_scheduler
from humanlike.learning import MODEL_KINDS, fit_swivel, load_swivel, run_comparison
from humanlike.learning.card import write_model_card
from humanlike.learning.models import SwivelConfig
from humanlike.learning.training import resolve_data

__all__ = ["compare", "fit"]


def _models(value: str) -> list[str]:
    names = [v.strip().lower() for v in value.split(",") if v.strip()]
    bad = [n for n in names if n not in MODEL_KINDS]
    if bad or not names:
        raise click.BadParameter(
            f"expected a comma list of {', '.join(MODEL_KINDS)}, got {value!r}"
        )
    return names


# config fields whose values are words ("head", "base"): their text is kept as it is, so that
# `--set base=none` means the word, not None
_WORD_FIELDS = frozenset(f.name for f in fields(SwivelConfig) if isinstance(f.default, str))


def _value(text: str, key: str = "") -> Any:
    if key in _WORD_FIELDS:
        return text
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return {"true": True, "false": False, "none": None}.get(text.lower(), text)


def _parse_select(items: tuple[str, ...]) -> dict[str, Sequence[Any]] | None:
    out: dict[str, Sequence[Any]] = {}
    for item in items:
        key, sep, values = item.partition("=")
        vals = [v.strip() for v in values.split(",") if v.strip()]
        if not sep or not key.strip() or not vals:
            raise click.BadParameter(
                f"expected KEY=V1,V2 (for example head=angle,sincos), got {item!r}",
                param_hint="--select",
            )
        out[key.strip()] = [_value(v, key.strip()) for v in vals]
    return out or None


def _recording_options(f):
    """The options that say which recordings and how to read them: --data, --down, --side,
    --forward.
    """
    f = click.option(
        "--forward",
        default=None,
        help="Subject's forward direction in single-arm (arm CSV) files, e.g. 0,1,0 (default: the "
        "file's x axis made horizontal).",
    )(f)
    f = click.option(
        "--side",
        default="right",
        type=click.Choice(["right", "left", "both"]),
        show_default=True,
        help="Arm to read; both: each file's arm from its name (left arms mirrored).",
    )(f)
    f = click.option(
        "--down", default=None, help="Gravity direction in the files' frame, e.g. 0,0,-1."
    )(f)
    return click.option(
        "--data",
        "data",
        multiple=True,
        type=click.Path(exists=True),
        help="Recording file or folder (repeatable); default: the embedded synthetic data.",
    )(f)


@click.command()
@click.option(
    "--models",
    default=",".join(MODEL_KINDS),
    show_default=True,
    help="Comma-separated models to compare.",
)
@click.option("--runs", default=10, show_default=True, type=int, help="Seeds per fold.")
@click.option(
    "--folds",
    default=None,
    type=int,
    help="Segments of a single recording (default 5), or groups of recordings.",
)
@click.option(
    "--quick", is_flag=True, help="Smoke test: 2-5 epochs per model (QUICK_EPOCHS), 1 run."
)
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(file_okay=False),
    help="Output folder for report.md, results.json, results.csv, PNG plots.",
)
@_recording_options
@click.option(
    "--head",
    default=None,
    type=click.Choice(["angle", "sincos"]),
    help="Output head for every model (default: each config's default).",
)
@click.option(
    "--position-only", is_flag=True, help="Use 3-D position inputs even with orientations."
)
@click.option(
    "--split",
    default="trajectory",
    show_default=True,
    type=click.Choice(["trajectory", "subject", "task"]),
    help="What one fold leaves out (subject and task come from the file names).",
)
@click.option(
    "--test-data",
    multiple=True,
    type=click.Path(exists=True),
    help="Train on --data, test on this file or folder (repeatable) instead of folds.",
)
@click.option(
    "--set",
    "settings",
    multiple=True,
    metavar="KEY=VALUE",
    help="Any config field for every model, e.g. train_rate_hz=5 (repeatable).",
)
@click.option(
    "--select",
    "select",
    multiple=True,
    metavar="KEY=V1,V2",
    help="Nested model selection of a config field, e.g. head=angle,sincos (repeatable): "
    "picked per fold on inner folds of the training set only.",
)
@click.option(
    "--all-frames",
    is_flag=True,
    help="Score every held-out frame (default: only well-conditioned ones).",
)
@click.option(
    "--jobs",
    "n_jobs",
    default=None,
    type=click.IntRange(min=1),
    help="Worker processes of the local pool or of --scheduler local (default: cores).",
)
@backend_options
@click.option("--no-progress", is_flag=True, help="Hide the progress bar.")
def compare(
    data,
    models,
    runs,
    folds,
    quick,
    out,
    down,
    side,
    forward,
    head,
    position_only,
    split,
    test_data,
    settings,
    select,
    all_frames,
    n_jobs,
    backend,
    scheduler,
    no_progress,
) -> None:
    """Compare DCNN, FFNN, CFNN, LSTM by leave-one-group-out and write a report.

    The fits run in a local process pool, or with --backend dask on a Dask cluster
    (docs/cluster.md); the numbers do not depend on where they ran.
    """
    names = _models(models)
    scheduler = check_scheduler(backend, scheduler)
    config = {**_parse_set(settings), **({"head": head} if head else {})} or None
    selection = _parse_select(select)
    check_output_dir(out, "--out")  # before the work: a bad folder fails now, not at the end
    res = run_comparison(
        data=list(data) or None,
        models=names,
        runs=runs,
        folds=folds,
        quick=quick,
        out_dir=out,
        n_jobs=n_jobs,
        progress=not no_progress,
        down=down,
        side=None if side == "both" else side,
        forward=forward,
        config=config,
        use_orientation=False if position_only else None,
        split=split,
        test_data=list(test_data) or None,
        score_all=all_frames,
        select=selection,
        backend=backend,
        scheduler=scheduler,
    )
    click.echo(f"{'model':<6} {'RMSE [rad]':>18} {'predict [us]':>14} {'total [s]':>10}")
    for m in res["models"]:
        r = res[m]
        click.echo(
            f"{m:<6} {r['rmse_mean']:>9.4f} +- {r['rmse_std']:.4f} "
            f"{r['predict_us_mean']:>14.1f} {r['total_s_mean']:>10.2f}"
        )
    b = res["baseline_mean"]
    click.echo(f"{'mean':<6} {b['rmse_mean']:>9.4f} +- {b['rmse_std']:.4f}  (training-mean floor)")
    click.echo(f"pooled over {res['n_scored']} scored frames [rad]:")
    for name in [
        *res["models"],
        "baseline_mean",
        "baseline_task_mean",
        "baseline_knn",
        "baseline_prior",
    ]:
        r = res.get(name)
        if r and "rmse_pooled" in r:
            lo, hi = r["rmse_ci95"]
            click.echo(f"  {name:<20} {r['rmse_pooled']:.4f}  (95 % {lo:.4f} - {hi:.4f})")
    click.echo(f"wrote {out}/report.md, results.json, results.csv ({res['wall_s']:.0f} s)")


def _parse_set(items: tuple[str, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise click.BadParameter(
                f"expected KEY=VALUE (for example train_rate_hz=5), got {item!r}",
                param_hint="--set",
            )
        out[key.strip()] = _value(value.strip(), key.strip())
    return out


_NOT_WITH_INIT = ("model", "epochs", "head", "early_stopping", "settings", "ensemble", "card")
"""``fit`` options that --init (an adaptation of a trained model as it is) has no use for."""


def _refuse_ignored_fit_options(init: bool, card: bool) -> None:
    """A usage error for every given option this ``fit`` would ignore, before any work."""
    ctx = click.get_current_context()
    params = {p.name: p for p in ctx.command.params}

    def given(name: str) -> bool:
        return ctx.get_parameter_source(name) not in (None, ParameterSource.DEFAULT)

    def flag(name: str) -> str:
        return params[name].opts[0]

    if init:
        ignored = [flag(n) for n in _NOT_WITH_INIT if given(n)]
        if ignored:
            raise click.UsageError(
                f"--init adapts the given model as it is; {', '.join(ignored)} would be "
                "ignored: leave them out"
            )
    elif given("seconds"):
        raise click.UsageError(
            "--seconds is the motion budget of --init; without --init it would be ignored: "
            "leave it out"
        )
    if given("card_eval") and not card:
        raise click.UsageError(
            "--card-eval evaluates for the model card; without --card it would be ignored: "
            "give --card too"
        )


@click.command()
@click.option("--model", default="dcnn", show_default=True, type=click.Choice(list(MODEL_KINDS)))
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(dir_okay=False),
    help="Model file to write (.safetensors).",
)
@_recording_options
@click.option(
    "--epochs", default=None, type=click.IntRange(min=1), help="Override max_epochs (>= 1)."
)
@click.option("--head", default=None, type=click.Choice(["angle", "sincos"]))
@click.option("--seed", default=0, show_default=True, type=click.IntRange(min=0))
@click.option("--early-stopping", is_flag=True, help="Early stopping on a validation split.")
@click.option(
    "--set",
    "settings",
    multiple=True,
    metavar="KEY=VALUE",
    help="Any config field, e.g. train_rate_hz=5 (repeatable).",
)
@click.option(
    "--ensemble",
    default=1,
    show_default=True,
    type=click.IntRange(min=1),
    help="Networks in the model (seeds SEED..); more than 1 gives a calibrated std.",
)
@click.option(
    "--init",
    "init",
    default=None,
    help="Adapt this saved model (a path, or 'human' for the shipped one) to --data instead "
    "of training from scratch (SwivelModel.adapt: the first --seconds of the recordings).",
)
@click.option(
    "--seconds",
    default=30.0,
    show_default=True,
    type=float,
    help="With --init: seconds of the new person's motion to adapt on.",
)
@click.option(
    "--card",
    is_flag=True,
    help="Also write a model card (OUT with .md): data, licences, config, training run.",
)
@click.option(
    "--card-eval",
    default=None,
    type=click.Choice(["trajectory", "subject", "task"]),
    help="With --card: evaluate the same recipe leave-one-X-out first and put it in the card "
    "(with --ensemble N: N seeds per fold, scored one by one and as the ensemble).",
)
def fit(
    model,
    data,
    out,
    down,
    side,
    forward,
    epochs,
    head,
    seed,
    early_stopping,
    settings,
    ensemble,
    init,
    seconds,
    card,
    card_eval,
) -> None:
    """Train one swivel-angle model (or adapt one with --init) and save it."""
    _refuse_ignored_fit_options(init is not None, card)
    cfg: dict[str, Any] = {"seed": seed, **_parse_set(settings)}
    check_output_file(out, "--out")  # before the training: a bad folder fails now
    if card:
        check_output_file(Path(out).with_suffix(".md"), "--card")
    if epochs is not None:
        cfg["max_epochs"] = epochs
    if head:
        cfg["head"] = head
    if early_stopping:
        cfg["early_stopping"] = True
    sides = None if side == "both" else side
    if init is not None:
        if not data:
            raise click.UsageError("--init adapts a model to --data: give the recordings")
        base = load_swivel(init)
        demos = resolve_data(list(data), down=down, side=sides, forward=forward)
        adapted = base.adapt(demos, seconds=seconds, seed=seed)
        adapted.save(out)
        info = adapted.adaptation_ or {}
        click.echo(f"{adapted!r} adapted from {init}: {info} -> {out}")
        return
    evaluation = None
    if card and card_eval:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            evaluation = run_comparison(
                list(data) or None,
                models=[model],
                runs=max(1, ensemble),
                out_dir=tmp,
                progress=True,
                down=down,
                side=sides,
                forward=forward,
                config=cfg,
                split=card_eval,
                plots=False,
            )
    m = fit_swivel(
        list(data) or None,
        model,
        down=down,
        side=sides,
        forward=forward,
        ensemble=ensemble,
        **cfg,
    )
    m.save(out)
    if card:
        card_path = write_model_card(
            m, Path(out).with_suffix(".md"), data=list(data) or None, evaluation=evaluation
        )
    info = m.train_info_
    click.echo(
        f"{m!r}: {info['n_train']} samples, {info['epochs']} epochs, "
        f"{info['train_time_s']:.1f} s -> {out}"
    )
    if card:
        click.echo(f"model card -> {card_path}")
