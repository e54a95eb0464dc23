"""``report.md``, ``results.json``, ``results.csv`` and plots of ``humanlike eeg compare``.

The report is written from the results dictionary of :func:`~humanlike.eeg.compare.compare`
only: the numbers in the text are those of the JSON beside it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from humanlike._io import atomic_path, atomic_write_text
from humanlike.eeg.metrics import METRICS

__all__ = ["write_report", "read_results", "PAPER_ACCURACY"]

PAPER_ACCURACY = {"before": 0.75, "after": 0.935}
"""Validation accuracy of seeds/003 before and after its anti-overfitting measures."""

_SPLIT_TEXT = {
    "leave_one_run_out": "leave one run out",
    "grouped_by_trial": "grouped by trial",
    "random_windows": "random windows (leaks)",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    _plt().close(fig)


def _fmt(x: float | None, ci: tuple[float, float] | None = None, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    s = f"{x:.{digits}f}"
    if ci is not None and all(math.isfinite(c) for c in ci):
        s += f" ({ci[0]:.{digits}f}-{ci[1]:.{digits}f})"
    return s


def _plot_confusions(results: list[dict], path: Path) -> None:
    plt = _plt()
    decoders = list(dict.fromkeys(r["decoder"] for r in results))
    splits = list(dict.fromkeys(r["split"] for r in results))
    fig, axes = plt.subplots(
        len(decoders), len(splits), figsize=(3.0 * len(splits), 2.8 * len(decoders)), squeeze=False
    )
    for r in results:
        ax = axes[decoders.index(r["decoder"])][splits.index(r["split"])]
        m = np.asarray(r["confusion_trial"], dtype=float)
        ax.imshow(m / max(m.sum(axis=1, keepdims=True).max(), 1), cmap="Blues", vmin=0, vmax=1)
        for i in range(2):
            for j in range(2):
                ax.text(j, i, f"{int(m[i, j])}", ha="center", va="center", fontsize=11)
        ax.set_xticks([0, 1], ["left", "right"])
        ax.set_yticks([0, 1], ["left", "right"])
        ax.set_title(f"{r['decoder']}\n{_SPLIT_TEXT.get(r['split'], r['split'])}", fontsize=8)
        ax.set_xlabel("predicted (trial)", fontsize=8)
        ax.set_ylabel("true", fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _plot_folds(results: list[dict], path: Path) -> None:
    plt = _plt()
    splits = list(dict.fromkeys(r["split"] for r in results))
    fig, axes = plt.subplots(1, len(splits), figsize=(4.2 * len(splits), 3.4), squeeze=False)
    for k, split in enumerate(splits):
        ax = axes[0][k]
        rows = [r for r in results if r["split"] == split]
        width = 0.8 / max(len(rows), 1)
        for i, r in enumerate(rows):
            acc = [f["accuracy"] for f in r["folds"]]
            ax.bar(np.arange(len(acc)) + i * width, acc, width, label=r["decoder"])
        if rows:
            ax.set_xticks(
                np.arange(len(rows[0]["folds"])) + 0.4 - width / 2,
                [f["fold"] for f in rows[0]["folds"]],
                fontsize=7,
                rotation=20,
            )
        ax.axhline(0.5, color="k", lw=0.8, ls=":")
        ax.set_ylim(0, 1)
        ax.set_title(_SPLIT_TEXT.get(split, split), fontsize=9)
        ax.set_ylabel("window accuracy")
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def _plot_leak(results: list[dict], path: Path) -> None:
    plt = _plt()
    decoders = list(dict.fromkeys(r["decoder"] for r in results))
    splits = list(dict.fromkeys(r["split"] for r in results))
    fig, ax = plt.subplots(figsize=(1.6 + 1.5 * len(decoders), 3.6))
    width = 0.8 / max(len(splits), 1)
    for j, split in enumerate(splits):
        vals, lo, hi = [], [], []
        for d in decoders:
            r = next((x for x in results if x["decoder"] == d and x["split"] == split), None)
            a = r["window"]["accuracy"] if r else np.nan
            ci = r["window_ci"]["accuracy"] if r else (np.nan, np.nan)
            vals.append(a)
            lo.append(a - ci[0])
            hi.append(ci[1] - a)
        ax.bar(
            np.arange(len(decoders)) + j * width,
            vals,
            width,
            yerr=[lo, hi],
            capsize=3,
            label=_SPLIT_TEXT.get(split, split),
        )
    ax.axhline(PAPER_ACCURACY["after"], color="r", lw=1, ls="--", label="paper 93.5 %")
    ax.axhline(0.5, color="k", lw=0.8, ls=":")
    ax.set_xticks(np.arange(len(decoders)) + 0.4 - width / 2, decoders, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("window accuracy (95 % CI over trials)")
    ax.set_title("the leak: random window split against the honest splits", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    _save(fig, path)


def _csv(res: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    head = ["decoder", "split", "level"]
    for m in METRICS:
        head += [m, f"{m}_lo", f"{m}_hi"]
    w.writerow(head + ["n"])
    rows = [(r["decoder"], r["split"], r) for r in res["results"]]
    rows += [(r["decoder"], f"transfer:{r['variant']}", r) for r in res["transfer"]]
    for dec, split, r in rows:
        for level in ("window", "trial"):
            row: list = [dec, split, level]
            for m in METRICS:
                ci = r[f"{level}_ci"][m]
                row += [f"{r[level][m]:.4f}", f"{ci[0]:.4f}", f"{ci[1]:.4f}"]
            w.writerow(row + [r[f"n_{level}s"]])
    return buf.getvalue()


def _leak_sentence(results: list[dict]) -> str:
    def acc(dec: str, split: str) -> float | None:
        r = next((x for x in results if x["decoder"] == dec and x["split"] == split), None)
        return None if r is None else r["window"]["accuracy"]

    pairs = [
        (d, acc(d, "random_windows"), acc(d, "leave_one_run_out"))
        for d in dict.fromkeys(r["decoder"] for r in results)
    ]
    full = [(d, a, b) for d, a, b in pairs if a is not None and b is not None]
    if not full:
        return ""
    d, leak, honest = max(full, key=lambda p: p[1] - p[2])
    return (
        f" Here the random split lifts {d} from {honest:.3f} (leave one run out) to "
        f"{leak:.3f}: a number like the paper's 93.5 % is what such a split gives a decoder "
        "that can match a test window to its neighbours, not what it does on a new trial or run."
    )


def _markdown(res: dict) -> str:
    d, cfg, tm = res["data"], res["config"], res["timing"]
    lines = [
        "# EEG motor imagery: decoder comparison",
        "",
        f"Subject S{d['subject']:03d}, imagined left/right fist runs {d['imagined_runs']}: "
        f"{d['n_trials']} trials, {d['n_windows']} windows of {cfg['window']:g} s every "
        f"{cfg['step']:g} s inside the trials; causal band-pass {cfg['band'][0]:g}-"
        f"{cfg['band'][1]:g} Hz, notch {cfg['notch']} Hz (mains in the USA), per-window "
        "normalisation. Written by `humanlike eeg compare` (humanlike.eeg.compare).",
        "",
        f"**{d['n_trials']} trials are few.** Every interval is a 95 % bootstrap over trials "
        "(a trial's windows are drawn together); differences inside the intervals are not "
        "resolved by this subject's data.",
        "",
        "## Trial decisions (mean window probability per trial)",
        "",
        "| decoder | split | accuracy | balanced acc. | kappa | ROC AUC | ITR [bits/min] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in res["results"]:
        t, ci = r["trial"], r["trial_ci"]
        lines.append(
            f"| {r['decoder']} | {_SPLIT_TEXT.get(r['split'], r['split'])} | "
            + " | ".join(_fmt(t[m], ci[m], 2 if m == "itr_bits_per_min" else 3) for m in METRICS)
            + " |"
        )
    lines += [
        "",
        f"ITR with {cfg['trial_seconds']:g} s per trial decision (the cue length).",
        "",
        "## Window decisions",
        "",
        "| decoder | split | accuracy | balanced acc. | kappa | ROC AUC | ITR [bits/min] "
        "| fit [s] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in res["results"]:
        t, ci = r["window"], r["window_ci"]
        lines.append(
            f"| {r['decoder']} | {_SPLIT_TEXT.get(r['split'], r['split'])} | "
            + " | ".join(_fmt(t[m], ci[m], 2 if m == "itr_bits_per_min" else 3) for m in METRICS)
            + f" | {r['fit_seconds']:.1f} |"
        )
    lines += [
        "",
        f"ITR with {cfg['window']:g} s per window decision.",
        "",
        "## The leak",
        "",
        "Windows cut from one trial overlap and share its state; the random window split puts "
        "near copies of each test window into training. The paper (seeds/003) does not say how "
        "it split." + _leak_sentence(res["results"]),
        "",
        "| decoder | random windows | grouped by trial | leave one run out |",
        "|---|---|---|---|",
    ]
    for dec in dict.fromkeys(r["decoder"] for r in res["results"]):
        cells = []
        for split in ("random_windows", "grouped_by_trial", "leave_one_run_out"):
            r = next(
                (x for x in res["results"] if x["decoder"] == dec and x["split"] == split), None
            )
            cells.append(_fmt(r["window"]["accuracy"], r["window_ci"]["accuracy"]) if r else "-")
        lines.append(f"| {dec} | " + " | ".join(cells) + " |")
    lines += ["", "![leak](leak.png)", "", "![folds](accuracy_per_fold.png)", ""]
    lines += ["![confusion matrices](confusion.png)", ""]
    honest = [r for r in res["results"] if r["split"] == "leave_one_run_out"]
    if honest:
        top = max(r["trial"]["accuracy"] for r in honest)
        best = [r["decoder"] for r in honest if r["trial"]["accuracy"] == top]
        classical = [r for r in honest if r["decoder"] in ("csp_lda", "tangent_space")]
        cnn = next((r for r in honest if r["decoder"] == "cnn_lstm"), None)
        lines += ["## Target: the CNN-LSTM against the best classical baseline", ""]
        if classical and cnn:
            bc = max(classical, key=lambda r: r["window"]["accuracy"])
            verdict = (
                "at least as accurate as"
                if cnn["window"]["accuracy"] >= bc["window"]["accuracy"]
                else "less accurate than"
            )
            lines.append(
                f"Leave one run out, window accuracy: cnn_lstm {_fmt(cnn['window']['accuracy'])} "
                f"is {verdict} the best classical baseline, {bc['decoder']} "
                f"{_fmt(bc['window']['accuracy'])} (trial level "
                f"{_fmt(cnn['trial']['accuracy'])} against {_fmt(bc['trial']['accuracy'])}). "
                f"Best on this split at the trial level: {', '.join(best)}."
            )
            lines.append("")
    if res["transfer"]:
        lines += [
            "## Transfer from executed to imagined movement (leave one imagined run out)",
            "",
            "| decoder | training | method | window accuracy | trial accuracy |",
            "|---|---|---|---|---|",
        ]
        base = {r["decoder"]: r for r in honest}
        for r in res["transfer"]:
            lines.append(
                f"| {r['decoder']} | {r['variant'].replace('_', ' ')} | {r['method']} | "
                f"{_fmt(r['window']['accuracy'], r['window_ci']['accuracy'])} | "
                f"{_fmt(r['trial']['accuracy'], r['trial_ci']['accuracy'])} |"
            )
        for dec, r in base.items():
            lines.append(
                f"| {dec} | imagined only | (leave one run out above) | "
                f"{_fmt(r['window']['accuracy'], r['window_ci']['accuracy'])} | "
                f"{_fmt(r['trial']['accuracy'], r['trial_ci']['accuracy'])} |"
            )
        lines.append("")
    lines += [
        "## Run",
        "",
        f"Wall time {tm['wall_seconds']:.0f} s with {tm.get('jobs', 1)} job process(es), CPU "
        f"time {tm['cpu_seconds']:.0f} s ({tm.get('cpu_scope', 'the main process only')}) on "
        f"{tm['cpu_count']} cores; load average {tm['load_average_start'][0]:.1f} at the start "
        f"and {tm['load_average_end'][0]:.1f} at the end (the machine is shared).",
        "",
    ]
    return "\n".join(lines)


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if hasattr(x, "item"):
        return _jsonable(x.item())
    return x


def read_results(path: str | Path) -> dict:
    """The ``results.json`` of a comparison, checked for the fields the report needs.

    Raises:
        DataFormatError: Missing, not JSON, or without ``config``, ``data``, ``results``,
            ``transfer`` and ``timing``.
    """
    from humanlike._io import check_regular_file
    from humanlike.exceptions import DataFormatError

    p = Path(path)
    check_regular_file(p, "results.json of humanlike eeg compare", DataFormatError)
    try:
        res = json.loads(p.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError):
        raise DataFormatError(
            f"{p}: expected the JSON written by humanlike eeg compare, got invalid JSON"
        ) from None
    missing = [k for k in ("config", "data", "results", "transfer", "timing") if k not in res]
    if not isinstance(res, dict) or missing:
        raise DataFormatError(
            f"{p}: expected the fields config, data, results, transfer, timing, got no {missing}"
        )
    return res


def write_report(res: dict, out: str | Path) -> Path:
    """Write ``report.md``, ``results.json``, ``results.csv``, ``confusion.png``,
    ``accuracy_per_fold.png`` and ``leak.png`` into the folder ``out``; returns report.md.
    """
    o = Path(out)
    o.mkdir(parents=True, exist_ok=True)
    atomic_write_text(o / "results.json", json.dumps(_jsonable(res), indent=1) + "\n")
    atomic_write_text(o / "results.csv", _csv(res))
    _plot_confusions(res["results"], o / "confusion.png")
    _plot_folds(res["results"], o / "accuracy_per_fold.png")
    _plot_leak(res["results"], o / "leak.png")
    return atomic_write_text(o / "report.md", _markdown(res))
