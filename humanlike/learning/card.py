"""Model cards: what a saved swivel model was trained on, under which licences, how well it does.

:func:`write_model_card` writes a Markdown file beside a model file (``humanlike fit --card``):
the training data and the licence notices found beside it (a model trained on recordings keeps
their notices with it), the config, the training run, and, when given, a held-out evaluation of
the same recipe (:func:`humanlike.learning.run_comparison`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from humanlike._io import atomic_write_text
from humanlike._version import __version__
from humanlike.learning.swivel_model import SwivelModel

__all__ = ["find_licences", "write_model_card"]

_LICENCE_NAMES = ("LICENSE", "LICENSE.txt", "LICENSE.md", "LICENCE", "COPYING")


def find_licences(paths: Sequence[str | Path], levels: int = 3) -> dict[Path, str]:
    """Licence files of the data: in each path (a folder) or beside it, and up to ``levels`` up.

    Returns:
        ``{licence path: its text}``, each file once, in the order found.
    """
    out: dict[Path, str] = {}
    for p in paths:
        here = Path(p).resolve()
        folder = here if here.is_dir() else here.parent
        for _ in range(levels + 1):
            for name in _LICENCE_NAMES:
                f = folder / name
                if f.is_file() and f not in out:
                    out[f] = f.read_text(errors="replace")
            if any((folder / n).is_file() for n in _LICENCE_NAMES) or folder.parent == folder:
                break
            folder = folder.parent
    return out


def write_model_card(
    model: SwivelModel,
    path: str | Path,
    *,
    data: Sequence[str | Path] | None,
    evaluation: dict[str, Any] | None = None,
    title: str | None = None,
    notes: Sequence[str] = (),
) -> Path:
    """Write the model card of ``model`` to ``path`` (Markdown).

    Args:
        model: The fitted model.
        path: Card file to write.
        data: The recording files or folders it was trained on (None: the embedded synthetic
            data).
        evaluation: A :func:`~humanlike.learning.run_comparison` result of the same recipe
            (its protocol, pooled RMSE with interval, baselines and per-group numbers go in).
            With several runs it also holds their ensemble (``ensemble_of_runs`` of
            :mod:`humanlike.learning.evaluation`), which the card puts first: what an
            ``ensemble=runs`` model of the same seeds predicts.
        title: Heading (default from the model kind).
        notes: Extra paragraphs (limits, intended use).

    Returns:
        The path written.
    """
    path = Path(path)
    info = model.train_info_
    L = [f"# {title or f'Swivel-angle model ({model.kind.upper()})'}", ""]
    L += [
        f"Written by humanlike {__version__}. Model file: safetensors weights + JSON metadata "
        f"(`humanlike.load_swivel`). Kind `{model.kind}`, {model.n_params} parameters, "
        f"{model.n_features_}-D inputs "
        + (
            "(wrist position and hand orientation in the shoulder frame)."
            if model.n_features_ == 6
            else "(wrist position in the shoulder frame)."
        ),
        "",
        "## Training data",
        "",
    ]
    if data is None:
        L.append("The embedded **synthetic** demonstrations (`humanlike.datasets.synthetic`).")
    else:
        L += [f"- `{Path(d).as_posix()}`" for d in data]
    L += [
        "",
        f"{info.get('n_demos', '?')} recordings, {info.get('n_train', '?')} training frames "
        f"({_frames_used(model)}), {info.get('epochs', '?')} epochs, "
        f"{info.get('train_time_s', 0.0):.0f} s.",
        "",
        "## Config",
        "",
        "| field | value |",
        "|---|---|",
    ]
    for k, v in sorted(vars(model.config).items()):
        L.append(f"| `{k}` | {v} |")
    L.append("")
    unc = model.uncertainty_
    if unc is not None:
        c1, c2 = unc.get("coverage_1sd"), unc.get("coverage_2sd")
        L += [
            "## Uncertainty",
            "",
            f"`predict(x, return_std=True)`: std = sqrt((a s)^2 + b^2) of the members' spread "
            f"s, with a = {float(unc['a']):.3g}, b = {float(unc['b']):.3g} rad fitted on "
            f"out-of-fold errors ({unc.get('source', '?')}, by {unc.get('by', '?')}, "
            f"{unc.get('n_folds', '?')} folds, {unc.get('n_frames', '?')} frames, out-of-fold "
            f"RMSE {float(unc.get('rmse', float('nan'))):.4f} rad). Fraction of those errors "
            "inside 1 and 2 standard deviations: "
            + (f"{float(c1):.3f} and {float(c2):.3f}" if c1 is not None and c2 is not None
               else "not recorded")
            + " (a normal error would give 0.683 and 0.954). a and b were fitted to these "
            "errors, so this says the fit worked; held-out coverage on new people is measured "
            "in docs/learning.md, section 'Uncertainty'.",
            "",
        ]  # fmt: skip
    if model.base_ is not None:
        fi = model.base_.fit_info
        L += [
            "## Base: the comfort prior",
            "",
            "The networks learn the residual of this comfort prior (`humanlike.datasets."
            "ComfortPrior`), fitted to the same training recordings from the hand-chosen start "
            f"(training RMSE {fi.get('rmse_train', float('nan')):.4f} rad on "
            f"{fi.get('n_frames', '?')} frames); psi = prior + network.",
            "",
            "| weight | value |",
            "|---|---|",
            *[f"| `{k}` | {v:.4g} |" for k, v in model.base_.weights().items()],
            "",
        ]
    if evaluation is not None:
        L += _evaluation(evaluation, model.kind)
    if notes:
        L += ["## Notes", "", *[f"{n}\n" for n in notes]]
    lic = find_licences(list(data or []))
    L += ["## Licences of the training data", ""]
    if not lic:
        L.append("No licence file was found beside the training data.")
    for f, text in lic.items():
        L += [
            f"From `{f.parent.name}/{f.name}` (kept with this model because the model is "
            "derived from those recordings):",
            "",
            "```",
            text.strip(),
            "```",
            "",
        ]
    atomic_write_text(path, "\n".join(L).rstrip() + "\n")
    return path


def _frames_used(model: SwivelModel) -> str:
    """Which frames the training used: the counts where the model file records them."""
    cfg, info = model.config, model.train_info_
    what = "well-conditioned frames" if cfg.train_well_conditioned else "frames"
    kept, eligible = info.get("n_kept"), info.get("n_eligible")
    val = " less the validation frames" if cfg.early_stopping else ""
    if kept is not None and eligible is not None:
        if kept == eligible:
            return f"every one of the {eligible} {what}{val}"
        return (
            f"{kept} of the {eligible} {what}{val}, thinned to at most {cfg.train_rate_hz} "
            f"per second of each recording, at least {cfg.train_min_frames} in all"
        )
    if cfg.train_rate_hz is None:  # a model file without the counts: the rule
        return f"every one of the {what}{val}"
    return (
        f"the {what}{val}, thinned to at most {cfg.train_rate_hz} per second of each "
        f"recording but to no fewer than {cfg.train_min_frames} in all"
    )


def _evaluation(res: dict[str, Any], kind: str) -> list[str]:
    r = res.get(kind, {})
    split = res.get("split", "trajectory")
    L = [
        f"## Held-out evaluation (leave-one-{split}-out, {res.get('folds')} folds)",
        "",
        f"The same recipe, retrained {res.get('folds')} times, each time without the held-out "
        f"{split}; scored on {res.get('n_scored')} {res.get('scored', 'frames')} "
        f"(`humanlike compare --split {split}`).",
        "",
        "| predictor | RMSE [rad] | 95 % interval over groups [rad] |",
        "|---|---|---|",
    ]
    ens = r.get("ensemble") or {}
    head = (
        [
            (f"{kind.upper()} ensemble of {ens['members']} (the recipe's mean prediction)", ens),
            (f"{kind.upper()}, one network (mean over the {res.get('runs')} seeds)", r),
        ]
        if ens
        else [(kind.upper(), r)]
    )
    rows = head + [
        (name, res[key])
        for key, name in (
            ("baseline_mean", "training mean"),
            ("baseline_task_mean", "per-task training mean"),
            ("baseline_knn", "k-nearest neighbours"),
            ("baseline_prior", "comfort prior"),
        )
        if key in res
    ]
    for name, v in rows:
        if "rmse_pooled" in v:
            lo, hi = v["rmse_ci95"]
            L.append(f"| {name} | {v['rmse_pooled']:.4f} | {lo:.4f} - {hi:.4f} |")
    groups = (ens or r).get("groups", {})
    if groups:
        L += [
            "",
            f"Per held-out {res.get('group_by', split)}: "
            + ", ".join(f"{g} {v['rmse']:.3f}" for g, v in groups.items())
            + " rad.",
            "",
        ]
    return L
