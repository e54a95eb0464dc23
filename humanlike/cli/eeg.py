"""``humanlike eeg ...``: decoder comparison and the closed-loop gripper episode.

Options over :func:`humanlike.eeg.compare.compare` and :func:`humanlike.eeg.episode.run_episode`;
MNE, torch and the decoders are imported inside the commands.
"""

from __future__ import annotations

import os
from pathlib import Path

import click

from humanlike._io import check_output_dir, check_output_file

__all__ = ["eeg"]

_DECODER_NAMES = ("cnn_lstm", "eegnet", "csp_lda", "tangent_space")
_SPLIT_NAMES = ("leave_one_run_out", "grouped_by_trial", "random_windows")
_SUBJECT = click.IntRange(0, 999)  # S###: what the file names can hold (runs.SUBJECT_RANGE)


def _parse_names(text: str, allowed: tuple[str, ...], what: str) -> tuple[str, ...]:
    names = tuple(t.strip() for t in text.split(",") if t.strip())
    bad = [n for n in names if n not in allowed]
    if not names or bad:
        raise click.BadParameter(f"expected comma-separated {what} from {allowed}, got {text!r}")
    return names


@click.group()
def eeg() -> None:
    """EEG motor imagery (PhysioNet EEGMMIDB): decoders, evaluation, gripper control."""


@eeg.command()
@click.option(
    "--data",
    "data",
    required=True,
    type=click.Path(path_type=Path),
    help="Folder in the PhysioNet layout (S###/S###R##.edf).",
)
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(path_type=Path),
    help="Report folder (report.md, results.json, results.csv, plots).",
)
@click.option("--decoders", "decoders_text", default=",".join(_DECODER_NAMES), show_default=True)
@click.option(
    "--splits",
    "splits_text",
    default=",".join(_SPLIT_NAMES),
    show_default=True,
    help="Splits to evaluate (leave_one_run_out needs two imagined runs).",
)
@click.option("--subject", type=_SUBJECT, default=None, help="Subject number (default: the first).")
@click.option(
    "--folds",
    type=click.IntRange(2),
    default=None,
    help="Folds of the grouped-by-trial and random-window splits (5).",
)
@click.option(
    "--epochs", type=click.IntRange(1), default=None, help="Epochs of the PyTorch decoders (20)."
)
@click.option("--no-transfer", is_flag=True, help="Skip the executed -> imagined transfer.")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.option(
    "--jobs",
    type=click.IntRange(1),
    default=os.cpu_count() or 1,
    show_default=True,
    help="Processes for the fits (the numbers do not depend on it).",
)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def compare(
    data,
    out,
    decoders_text,
    splits_text,
    subject,
    folds,
    epochs,
    no_transfer,
    seed,
    jobs,
    no_progress,
):
    """Compare the decoders on honest splits and on the leaky random window split.

    Uses the subject's imagined runs (4, 8, 12) and, for the transfer, executed runs (3, 7,
    11) that --data holds; leaving one run out needs two imagined runs, the transfer an
    executed run too.
    """
    from humanlike.eeg.compare import CompareConfig, subject_runs
    from humanlike.eeg.compare import compare as run_compare
    from humanlike.eeg.report import write_report

    decoders = _parse_names(decoders_text, _DECODER_NAMES, "decoders")
    splits = _parse_names(splits_text, _SPLIT_NAMES, "splits")
    cfg = CompareConfig(
        decoders=decoders,
        splits=splits,
        folds=folds,
        transfer=not no_transfer,
        subject=subject,
        epochs=epochs,
        seed=seed,
        jobs=jobs,
    )
    subject_runs(data, cfg)  # too few runs refused before --out is made
    check_output_dir(out, "--out")
    res = run_compare(data, cfg, progress=not no_progress)
    path = write_report(res, out)
    d = res["data"]
    click.echo(
        f"wrote {path} (subject S{d['subject']:03d}, imagined runs {d['imagined_runs']}"
        + (f", executed runs {d['executed_runs']}" if cfg.transfer else "")
        + f"; {res['timing']['wall_seconds']:.0f} s)"
    )


@eeg.command()
@click.option(
    "--data",
    "data",
    required=True,
    type=click.Path(path_type=Path),
    help="Folder in the PhysioNet layout (S###/S###R##.edf).",
)
@click.option(
    "--run",
    "run",
    type=click.Choice(("4", "8", "12")),
    default="12",
    show_default=True,
    help="Held-out imagined run streamed into the gripper.",
)
@click.option(
    "--out",
    "out",
    type=click.Path(path_type=Path),
    default=None,
    help="Folder for episode.json, episode.md and the plots (default: beside --html, "
    "else eeg_episode).",
)
@click.option(
    "--html",
    "html",
    type=click.Path(path_type=Path),
    default=None,
    help="Write the meshcat animation here.",
)
@click.option(
    "--decoder", type=click.Choice(_DECODER_NAMES), default="tangent_space", show_default=True
)
@click.option(
    "--threshold",
    type=float,
    default=None,
    help="Decision threshold (default: chosen on the training runs, as the next three).",
)
@click.option("--dwell", type=float, default=None, help="Evidence before a change [s].")
@click.option("--hysteresis", type=float, default=None)
@click.option("--refractory", type=float, default=None, help="No change after a change [s].")
@click.option(
    "--min-correct",
    type=click.FloatRange(0),
    default=None,
    help="The rule's selection on the training runs: fewest false actions/min among the "
    "settings with at least this many correct actions/min there (2).",
)
@click.option(
    "--gate",
    type=click.Choice(("cue", "none")),
    default="cue",
    show_default=True,
    help="cue: decide only while a cue is shown; none: all the time.",
)
@click.option(
    "--duration",
    type=click.FloatRange(0, min_open=True),
    default=None,
    help="Stream only the first seconds.",
)
@click.option("--subject", type=_SUBJECT, default=None, help="Subject number (default: the first).")
@click.option("--seed", type=click.IntRange(0), default=0, show_default=True)
@click.option("--no-progress", is_flag=True, help="No progress bar.")
def run(
    data,
    run,
    out,
    html,
    decoder,
    threshold,
    dwell,
    hysteresis,
    refractory,
    min_correct,
    gate,
    duration,
    subject,
    seed,
    no_progress,
):
    """Stream a held-out run into the Panda's gripper while the arm reaches an object."""
    from humanlike.eeg.episode import EpisodeConfig, run_episode
    from humanlike.eeg.episode_report import write_episode

    cfg = EpisodeConfig(  # refuses bad values before any folder is made
        run=int(run),
        decoder=decoder,
        threshold=threshold,
        dwell=dwell,
        hysteresis=hysteresis,
        refractory=refractory,
        min_correct_per_min=min_correct,
        gate=gate,
        duration=duration,
        subject=subject,
        seed=seed,
    )
    if html is not None:  # before --out, which is created and may be derived from --html
        check_output_file(html, "--html")
    if out is None:
        out = html.parent / (html.stem + "_files") if html is not None else Path("eeg_episode")
    check_output_dir(out, "--out")
    res = run_episode(data, cfg, progress=not no_progress)
    paths = write_episode(res, out, html)
    m, r = res["metrics"], res["rule"]
    click.echo(
        f"run {res['test_run']}: threshold {r['threshold']:g}, dwell {r['dwell']:g} s, "
        f"hysteresis {r['hysteresis']:g}, refractory {r['refractory']:g} s; correct "
        f"{m['correct_per_min']:.2f}"
        f"/min, false {m['false_per_min']:.2f}/min, grasp success "
        f"{m.get('grasp_success_fraction')}; wrote {out}"
        + (f" and {paths.get('html')}" if html is not None else "")
    )


@eeg.command()
@click.option(
    "--results",
    "results",
    required=True,
    type=click.Path(path_type=Path),
    help="results.json of humanlike eeg compare.",
)
@click.option(
    "--out",
    "out",
    required=True,
    type=click.Path(path_type=Path),
    help="Folder for report.md, results.json, results.csv and the plots.",
)
def report(results, out):
    """Write the comparison's report again from its results.json (no fitting)."""
    from humanlike.eeg.report import read_results, write_report

    res = read_results(results)
    check_output_dir(out, "--out")
    click.echo(f"wrote {write_report(res, out)}")
