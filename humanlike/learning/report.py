"""The files of a swivel-model comparison: results.json, results.csv, PNG plots, report.md.

Written from what :func:`humanlike.learning.evaluation.run_comparison` computed (the results
dict and the per-job records); nothing here trains or scores a model.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from humanlike._io import atomic_path, atomic_write_text
from humanlike.datasets import Demonstration, Fold
from humanlike.swivel import angle_diff, unwrap_angle

__all__ = ["PAPER_TABLE_I", "write_report"]

PAPER_TABLE_I = {
    "dcnn": {"rmse": "0.0791 +- 0.0056", "predict_s": "0.08 +- 0.006", "total_s": "162.11 +- 2.71"},
    "lstm": {
        "rmse": "0.3114 +- 0.0835",
        "predict_s": "0.71 +- 0.069",
        "total_s": "1328.21 +- 9.16",
    },
    "ffnn": {"rmse": "0.1848 +- 0.0677", "predict_s": "0.09 +- 0.005", "total_s": "198.70 +- 3.40"},
    "cfnn": {"rmse": "0.1948 +- 0.0913", "predict_s": "0.11 +- 0.007", "total_s": "204.81 +- 3.22"},
}
"""Table I of the paper (MATLAB 2018b, 2.8 GHz i5), as printed."""

_NAMES = {"dcnn": "DCNN", "ffnn": "FFNN", "cfnn": "CFNN", "lstm": "LSTM"}

_CSV_COLUMNS = [
    "model",
    "fold",
    "test",
    "run",
    "rmse",
    "mae",
    "max_error",
    "predict_us_mean",
    "predict_us_std",
    "predict_us_median",
    "train_s",
    "total_s",
    "n_test",
    "n_scored",
    "epochs",
]

_BASELINES = {
    "baseline_mean": "training mean (floor)",
    "baseline_task_mean": "per-task training mean",
    "baseline_knn": "k-nearest neighbours",
    "baseline_prior": "comfort prior (fitted per fold)",
}
_PLOT_FOLDS = 6  # prediction plots for at most this many folds ...
_PLOT_RECORDINGS = 4  # ... and this many held-out recordings each


def write_report(
    out: dict[str, Any],
    records: Sequence[dict[str, Any]],
    demos: Sequence[Demonstration],
    folds: Sequence[Fold],
    out_dir: str | Path,
    *,
    plots: bool = True,
) -> Path:
    """Write ``results.json``, ``results.csv``, the PNG plots and ``report.md`` to ``out_dir``.

    Args:
        out: The results dict of :func:`~humanlike.learning.evaluation.run_comparison`.
        records: Its per-job records (one CSV row each; run 0's predictions for the plots).
        demos: The demonstrations the folds index.
        folds: The folds, :class:`~humanlike.datasets.Fold` ``(name, train, test)``.
        out_dir: Output folder (created).
        plots: Write the RMSE bar chart and the predicted-vs-true plots.

    Returns:
        The path of ``report.md``.
    """
    out_dir = Path(out_dir)
    models = list(out["models"])
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "results.json", json.dumps(out, indent=2) + "\n")
    lines = [",".join(_CSV_COLUMNS)]
    for r in sorted(records, key=lambda r: (models.index(r["model"]), r["fold"], r["run"])):
        row = dict(r, test=folds[r["fold"]].name)
        row.setdefault("n_scored", row["n_test"])
        lines.append(
            ",".join(
                f"{row[c]:.6g}" if isinstance(row[c], float) else str(row[c]) for c in _CSV_COLUMNS
            )
        )
    atomic_write_text(out_dir / "results.csv", "\n".join(lines) + "\n")
    figs: list[str] = []
    if plots:
        figs = _plots(out_dir, out, records, demos, folds, models)
    path = out_dir / "report.md"
    atomic_write_text(path, _markdown(out, folds, models, figs))
    return path


def _savefig(fig: Any, path: Path, dpi: int) -> None:
    """``fig.savefig`` to a temporary file beside ``path``, then renamed (no torn PNG)."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi)


def _plots(
    out_dir: Path,
    out: dict[str, Any],
    records: Sequence[dict[str, Any]],
    demos: Sequence[Demonstration],
    folds: Sequence[Fold],
    models: list[str],
) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    fig, ax = plt.subplots(figsize=(6, 3.5))
    names = [_NAMES[m] for m in models] + ["train mean"]
    means = [out[m]["rmse_mean"] for m in models] + [out["baseline_mean"]["rmse_mean"]]
    stds = [out[m]["rmse_std"] for m in models] + [out["baseline_mean"]["rmse_std"]]
    ax.bar(
        names, means, yerr=stds, capsize=4, color=["C0", "C1", "C2", "C3"][: len(models)] + ["0.6"]
    )
    ax.set_ylabel("held-out RMSE [rad]")
    ax.set_title(f"Swivel angle, leave-one-out ({out['folds']} folds x {out['runs']} runs)")
    fig.tight_layout()
    _savefig(fig, out_dir / "rmse.png", dpi=110)
    plt.close(fig)
    files.append("rmse.png")
    for f, fold in enumerate(folds[:_PLOT_FOLDS]):
        test = fold.test[:_PLOT_RECORDINGS]
        fig, axes = plt.subplots(len(test), 1, figsize=(8, 2.6 * len(test)), squeeze=False)
        for k, di in enumerate(test):
            d = demos[di]
            ax = axes[k, 0]
            true = d.psi()
            ax.plot(d.t, unwrap_angle(true), color="k", lw=1.2, label="recorded")
            for m in models:
                r = next(
                    (x for x in records if x["model"] == m and x["fold"] == f and x["run"] == 0),
                    None,
                )
                if r is None or r["preds"] is None:
                    continue
                p = np.asarray(r["preds"][k])
                # plot on the same branch as the true curve
                p = unwrap_angle(true) + np.asarray(angle_diff(p, true))
                ax.plot(d.t, p, lw=0.8, label=_NAMES[m], alpha=0.85)
            ax.set_ylabel("psi [rad]")
            ax.set_title(f"held out: {d.name}", fontsize=9)
        axes[-1, 0].set_xlabel("t [s]")
        axes[0, 0].legend(fontsize=7, ncol=5, loc="upper right")
        fig.tight_layout()
        fname = f"pred_fold{f + 1}.png"
        _savefig(fig, out_dir / fname, dpi=90)
        plt.close(fig)
        files.append(fname)
    return files


def _markdown(
    out: dict[str, Any], folds: Sequence[Fold], models: list[str], figs: list[str]
) -> str:
    L = []
    split = out.get("split", "trajectory")
    what = {"trajectory": "trajectory", "subject": "subject", "task": "task"}[split]
    title = (
        f"train on the data, test on {out['test_data']}"
        if out.get("test_data")
        else f"leave-one-{what}-out comparison"
    )
    L.append(f"# Swivel-angle models: {title}\n")
    L.append(f"Produced by `humanlike compare` (humanlike {out['version']}).\n")
    syn = " **Synthetic data** (see `humanlike.datasets.synthetic`)." if out["synthetic"] else ""
    L.append(
        f"- Data: {out['data']}; {out['n_recordings']} recordings, {out['n_samples']} "
        f"samples, {out['inputs']} inputs.{syn}"
    )
    L.append(
        f"- Protocol: {out['folds']} folds (train on the others, test on the held-out "
        f"{what} group) x {out['runs']} runs (seeds); the Table I columns are mean +- std over "
        "all (fold, run) pairs."
        + (
            " **Quick mode: few epochs, 1 run - a smoke test, not a result.**"
            if out["quick"]
            else ""
        )
    )
    L.append(
        f"- Machine: {out['machine']}; "
        f"{out.get('backend') or str(out['n_jobs']) + ' worker processes'}, 1 torch thread "
        f"a fit; wall time {out['wall_s']:.0f} s.\n"
    )
    if "n_scored" in out:
        n_all = out["n_test_frames"]
        L.append(
            f"- Scored: {out['scored']}, {out['n_scored']} of {n_all} held-out frames "
            f"({n_all - out['n_scored']} skipped: elbow within 3 cm of the shoulder-wrist line "
            "or that line within 18 deg of vertical).\n"
            if out["scored"] != "all frames"
            else f"- Scored: all {n_all} held-out frames.\n"
        )
    L.append("## Table I (ours)\n")
    L.append(
        "| Model | RMSE [rad] | MAE [rad] | max error [rad] | online prediction / sample [us] "
        "| median [us] | total time [s] | parameters |"
    )
    L.append("|---|---|---|---|---|---|---|---|")
    for m in models:
        r = out[m]
        L.append(
            f"| {_NAMES[m]} | {r['rmse_mean']:.4f} +- {r['rmse_std']:.4f} | "
            f"{r['mae_mean']:.4f} | {r['max_error_mean']:.3f} | "
            f"{r['predict_us_mean']:.1f} +- {r['predict_us_std']:.1f} | "
            f"{r['predict_us_median']:.1f} | "
            f"{r['total_s_mean']:.2f} +- {r['total_s_std']:.2f} | {r['n_params']} |"
        )
    for key, label in _BASELINES.items():
        if key in out:
            b = out[key]
            name = f"{label} (k={b['k']})" if "k" in b else label
            L.append(f"| {name} | {b['rmse_mean']:.4f} +- {b['rmse_std']:.4f} | | | | | | 0 |")
    L.append("")
    L += _pooled_table(out, models)
    L += _picked(out, models)
    L.append(
        "Total time = training + online prediction of every held-out sample. Prediction "
        "time: the single-sample `SwivelModel.predict` (compiled path, input validation "
        "included, after one warm-up call); mean +- std over all timed calls, and the median, "
        "which a busy machine's preemptions do not inflate.\n"
    )
    L.append("## Per fold (RMSE [rad], mean +- std over runs)\n")
    L.append("| held out | " + " | ".join(_NAMES[m] for m in models) + " | training mean |")
    L.append("|---|" + "---|" * (len(models) + 1))
    for f, fold in enumerate(folds):
        cells = []
        for m in models:
            v = np.array(out[m]["folds"][f])
            cells.append(f"{v.mean():.4f} +- {v.std():.4f}")
        cells.append(f"{out['baseline_mean']['folds'][f][0]:.4f}")
        L.append(f"| {fold.name} | " + " | ".join(cells) + " |")
    L += _group_table(out, models)
    L.append("")
    L.append("## The paper's Table I (MATLAB 2018b, 2.8 GHz i5, its own Kinect data)\n")
    L.append("| Model | RMSE [rad] | mean prediction time [s] | total time [s] |")
    L.append("|---|---|---|---|")
    for m in ("dcnn", "lstm", "ffnn", "cfnn"):
        p = PAPER_TABLE_I[m]
        L.append(f"| {_NAMES[m]} | {p['rmse']} | {p['predict_s']} | {p['total_s']} |")
    L.append("")
    L.append(
        "The paper's data are not public, so its numbers are not reproducible here; the "
        "units of its times are as printed.\n"
    )
    if figs:
        L.append("## Plots\n")
        for fig in figs:
            L.append(f"![{fig}]({fig})\n")
    return "\n".join(L) + "\n"


def _rows(out: dict[str, Any], models: list[str]) -> list[tuple[str, dict[str, Any]]]:
    rows = []
    for m in models:
        ens = out[m].get("ensemble")
        if ens:
            rows.append((f"{_NAMES[m]} (one network, mean over runs)", out[m]))
            rows.append((f"{_NAMES[m]}, ensemble of the {ens['members']} runs", ens))
        else:
            rows.append((_NAMES[m], out[m]))
    rows += [(label, out[key]) for key, label in _BASELINES.items() if key in out]
    return [(name, r) for name, r in rows if "rmse_pooled" in r]


def _pooled_table(out: dict[str, Any], models: list[str]) -> list[str]:
    rows = _rows(out, models)
    if not rows:
        return []
    floor = out["baseline_mean"].get("rmse_pooled")
    L = [
        "## Pooled over every scored frame, with a 95 % interval over groups\n",
        "| Model | RMSE [rad] | 95 % interval [rad] | MAE [rad] | mean of group RMSEs [rad] "
        "| vs training mean | RMSE less each group's offset [rad] |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in rows:
        lo, hi = r["rmse_ci95"]
        rel = f"{100 * (r['rmse_pooled'] / floor - 1):+.0f} %" if floor else ""
        free = r.get("rmse_offset_free", float("nan"))
        free_cell = f"{free:.4f}" if np.isfinite(free) else ""
        L.append(
            f"| {name} | {r['rmse_pooled']:.4f} | {lo:.4f} - {hi:.4f} | {r['mae_pooled']:.4f} "
            f"| {r['rmse_group_mean']:.4f} | {rel} | {free_cell} |"
        )
    L += [
        "",
        "The interval resamples the held-out groups with replacement (2000 draws): it says how "
        "much the number depends on which people (tasks, recordings) happened to be held out. "
        "The last column takes each held-out group's mean error off first: the gap between it "
        "and the RMSE is the part of the error that is one constant per group (for people: "
        "their own elbow placement, which the hand pose does not show).\n",
    ]
    per_run = [
        (m, out[m]["rmse_pooled_runs"])
        for m in models
        if len(out[m].get("rmse_pooled_runs", [])) > 1
    ]
    if per_run:
        L.append(
            "Pooled RMSE of each run (seed) [rad]: "
            + "; ".join(f"{_NAMES[m]} " + ", ".join(f"{v:.4f}" for v in vs) for m, vs in per_run)
            + ".\n"
        )
    return L


def _group_table(out: dict[str, Any], models: list[str]) -> list[str]:
    rows = _rows(out, models)
    if not rows:
        return []
    groups = list(rows[0][1]["groups"])
    L = [
        "",
        f"## Per held-out {out.get('group_by', 'group')} (RMSE [rad] on scored frames, "
        "mean over runs)\n",
        "| group | frames | " + " | ".join(name for name, _ in rows) + " |",
        "|---|---|" + "---|" * len(rows),
    ]
    for g in groups:
        n = rows[0][1]["groups"][g]["n"]
        cells = [f"{r['groups'][g]['rmse']:.4f}" if g in r["groups"] else "" for _, r in rows]
        L.append(f"| {g} | {n} | " + " | ".join(cells) + " |")
    L.append("")
    return L


def _picked(out: dict[str, Any], models: list[str]) -> list[str]:
    if not out.get("select"):
        return []
    keys = list(out["select"])
    L = [
        "## Nested model selection\n",
        "Chosen in every outer fold on inner folds of its training set only (the held-out "
        "group never seen): " + "; ".join(f"`{k}` from {out['select'][k]}" for k in keys) + ".\n",
        "| Model | " + " | ".join(f"picked {k}" for k in keys) + " |",
        "|---|" + "---|" * len(keys),
    ]
    for m in models:
        picks = out[m].get("picked", [])
        cells = []
        for k in keys:
            vals = [str(p.get(k)) for p in picks]
            counts = {v: vals.count(v) for v in dict.fromkeys(vals)}
            cells.append(", ".join(f"{v} ({c}x)" for v, c in counts.items()))
        L.append(f"| {_NAMES[m]} | " + " | ".join(cells) + " |")
    L.append("")
    return L
