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
from typing import NoReturn

import numpy as np

from humanlike._io import atomic_write_bytes, atomic_write_text
from humanlike.eeg.metrics import METRICS
from humanlike.eeg.runs import SUBJECT_RANGE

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


def _png(fig) -> bytes:
    """The figure as PNG bytes (rendered in memory; the figure is closed)."""
    buf = io.BytesIO()
    try:
        fig.savefig(buf, format="png", dpi=110)
    finally:
        _plt().close(fig)
    return buf.getvalue()


def _fmt(x: float | None, ci: tuple[float, float] | None = None, digits: int = 3) -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    s = f"{x:.{digits}f}"
    if ci is not None and all(math.isfinite(c) for c in ci):
        s += f" ({ci[0]:.{digits}f}-{ci[1]:.{digits}f})"
    return s


def _plot_confusions(results: list[dict]):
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
    return fig


def _plot_folds(results: list[dict]):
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
    return fig


def _plot_leak(results: list[dict]):
    plt = _plt()
    decoders = list(dict.fromkeys(r["decoder"] for r in results))
    splits = list(dict.fromkeys(r["split"] for r in results))
    fig, ax = plt.subplots(figsize=(1.6 + 1.5 * len(decoders), 3.6))
    width = 0.8 / max(len(splits), 1)
    for j, split in enumerate(splits):
        vals, lo, hi = [], [], []
        for d in decoders:
            r = next((x for x in results if x["decoder"] == d and x["split"] == split), None)
            ci = r["window_ci"]["accuracy"] if r else (np.nan, np.nan)
            vals.append(r["window"]["accuracy"] if r else np.nan)
            lo.append(ci[0])
            hi.append(ci[1])
        x = np.arange(len(decoders)) + j * width
        ax.bar(x, vals, width, label=_SPLIT_TEXT.get(split, split))
        # the interval from its ends: a percentile interval need not hold the estimate (a
        # negative error bar, which matplotlib refuses)
        ax.vlines(x, lo, hi, color="k", lw=1)
    ax.axhline(PAPER_ACCURACY["after"], color="r", lw=1, ls="--", label="paper 93.5 %")
    ax.axhline(0.5, color="k", lw=0.8, ls=":")
    ax.set_xticks(np.arange(len(decoders)) + 0.4 - width / 2, decoders, fontsize=8)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("window accuracy (95 % CI over trials)")
    ax.set_title("the leak: random window split against the honest splits", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return fig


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


def _absent(protocol, used) -> str:
    """`` (run 4 not in the folder)`` for the protocol's runs that were not used, else ``""``."""
    missing = [r for r in (protocol or []) if r not in used]
    if not missing:
        return ""
    runs = ", ".join(str(r) for r in missing)
    return f" (run{'s' if len(missing) > 1 else ''} {runs} not in the folder)"


def _markdown(res: dict) -> str:
    d, cfg, tm = res["data"], res["config"], res["timing"]
    lines = [
        "# EEG motor imagery: decoder comparison",
        "",
        f"Subject S{d['subject']:03d}, imagined left/right fist runs {d['imagined_runs']}"
        f"{_absent(cfg.get('imagined_runs'), d['imagined_runs'])}: "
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
            f"Executed left/right fist runs {d['executed_runs']}"
            f"{_absent(cfg.get('executed_runs'), d['executed_runs'])}.",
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


_NUMBER = "a finite number"
_BLOCK_FIELDS = ("window", "window_ci", "trial", "trial_ci", "n_windows", "n_trials", "folds")


def _show(x: object) -> str:
    """How a JSON value is named in a message: its type for a container, else its value."""
    if isinstance(x, list):
        return f"a list of {len(x)}"
    if isinstance(x, dict):
        return "an object"
    if isinstance(x, str):
        return f"the string {x[:40]!r}"
    return "null" if x is None else repr(x)


def _fail(p: Path, where: str, expected: str, got: object) -> NoReturn:
    from humanlike.exceptions import DataFormatError

    raise DataFormatError(f"{p}: expected {where} to be {expected}, got {_show(got)}")


def _need(p: Path, obj: object, where: str, keys: tuple[str, ...]) -> dict:
    if not isinstance(obj, dict):
        _fail(p, where, "an object", obj)
    missing = [k for k in keys if k not in obj]
    if missing:
        from humanlike.exceptions import DataFormatError

        raise DataFormatError(
            f"{p}: expected {where} to have the fields {list(keys)}, got no {missing}"
        )
    return obj


def _number(p: Path, x: object, where: str, nullable: bool = False) -> float:
    """A finite JSON number (``null`` for a non-finite one where ``nullable``: returned as NaN;
    the ``NaN`` and ``Infinity`` that Python's json reads are refused: the comparison writes
    none).
    """
    if x is None and nullable:
        return math.nan
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
        _fail(p, where, _NUMBER + (" or null" if nullable else ""), x)
    return float(x)


def _integer(p: Path, x: object, where: str, lo: int = 0, hi: int | None = None) -> int:
    """A JSON integer in ``lo..hi`` (a count, a subject or a run number)."""
    if isinstance(x, bool) or not isinstance(x, int) or x < lo or (hi is not None and x > hi):
        _fail(p, where, f"an integer {f'in {lo}..{hi}' if hi is not None else f'>= {lo}'}", x)
    return x


def _runs(p: Path, x: object, where: str) -> None:
    """A list of run numbers 1..14."""
    for i, r in enumerate(_list(p, x, where)):
        _integer(p, r, f"{where}[{i}]", 1, 14)


def _list(p: Path, x: object, where: str, n: int | None = None, nonempty: bool = False) -> list:
    if not isinstance(x, list) or (n is not None and len(x) != n) or (nonempty and not x):
        what = f"a list of {n}" if n is not None else "a non-empty list" if nonempty else "a list"
        _fail(p, where, what, x)
    return x


def _check_block(p: Path, r: object, where: str, keys: tuple[str, ...]) -> None:
    """One row of ``results`` or ``transfer``; metric values of ``null`` become NaN."""
    row = _need(p, r, where, keys + _BLOCK_FIELDS)
    for k in ("decoder", "split", "variant", "method"):
        if k in keys and not isinstance(row[k], str):
            _fail(p, f"{where}.{k}", "a string", row[k])
    for level in ("window", "trial"):
        vals = _need(p, row[level], f"{where}.{level}", METRICS)
        cis = _need(p, row[f"{level}_ci"], f"{where}.{level}_ci", METRICS)
        for m in METRICS:
            vals[m] = _number(p, vals[m], f"{where}.{level}.{m}", nullable=True)
            ci = _list(p, cis[m], f"{where}.{level}_ci.{m}", 2)
            cis[m] = [_number(p, c, f"{where}.{level}_ci.{m}[{i}]", True) for i, c in enumerate(ci)]
        _integer(p, row[f"n_{level}s"], f"{where}.n_{level}s")
    for i, f in enumerate(_list(p, row["folds"], f"{where}.folds", nonempty=True)):
        fold = _need(p, f, f"{where}.folds[{i}]", ("fold", "accuracy"))
        if not isinstance(fold["fold"], str):
            _fail(p, f"{where}.folds[{i}].fold", "a string", fold["fold"])
        fold["accuracy"] = _number(p, fold["accuracy"], f"{where}.folds[{i}].accuracy", True)
    if "confusion_trial" in keys:
        cm = _list(p, row["confusion_trial"], f"{where}.confusion_trial", 2)
        for i, line in enumerate(cm):
            for j, c in enumerate(_list(p, line, f"{where}.confusion_trial[{i}]", 2)):
                _integer(p, c, f"{where}.confusion_trial[{i}][{j}]")
    if "fit_seconds" in keys:
        _number(p, row["fit_seconds"], f"{where}.fit_seconds")


def _check_results(p: Path, res: object) -> dict:
    """``res`` if every field the report reads is there and of its type.

    Raises:
        DataFormatError: Naming the first field that is not (``results[0].window.kappa``).
    """
    top = _need(p, res, "the file", ("config", "data", "results", "transfer", "timing"))
    cfg = _need(p, top["config"], "config", ("window", "step", "band", "notch", "trial_seconds"))
    for k in ("window", "step", "trial_seconds"):
        _number(p, cfg[k], f"config.{k}")
    for i, b in enumerate(_list(p, cfg["band"], "config.band", 2)):
        _number(p, b, f"config.band[{i}]")
    if cfg["notch"] is not None:
        _number(p, cfg["notch"], "config.notch")
    for k in ("imagined_runs", "executed_runs"):  # the protocol's runs (older files: absent)
        if k in cfg:
            _runs(p, cfg[k], f"config.{k}")
    data = _need(
        p,
        top["data"],
        "data",
        ("subject", "imagined_runs", "executed_runs", "n_trials", "n_windows"),
    )
    _integer(p, data["subject"], "data.subject", *SUBJECT_RANGE)
    _runs(p, data["imagined_runs"], "data.imagined_runs")
    _runs(p, data["executed_runs"], "data.executed_runs")
    for k in ("n_trials", "n_windows"):
        _integer(p, data[k], f"data.{k}")
    row_keys = ("decoder", "split", "confusion_trial", "fit_seconds")
    for i, r in enumerate(_list(p, top["results"], "results", nonempty=True)):
        _check_block(p, r, f"results[{i}]", row_keys)
    for i, r in enumerate(_list(p, top["transfer"], "transfer")):
        _check_block(p, r, f"transfer[{i}]", ("decoder", "variant", "method"))
    tm = _need(
        p,
        top["timing"],
        "timing",
        ("wall_seconds", "cpu_seconds", "cpu_count", "load_average_start", "load_average_end"),
    )
    for k in ("wall_seconds", "cpu_seconds"):
        _number(p, tm[k], f"timing.{k}")
    if tm["cpu_count"] is not None:  # os.cpu_count() may be None
        _integer(p, tm["cpu_count"], "timing.cpu_count", 1)
    if "jobs" in tm:  # older files: absent
        _integer(p, tm["jobs"], "timing.jobs", 1)
    if "cpu_scope" in tm and not isinstance(tm["cpu_scope"], str):
        _fail(p, "timing.cpu_scope", "a string", tm["cpu_scope"])
    for k in ("load_average_start", "load_average_end"):
        _number(p, _list(p, tm[k], f"timing.{k}", nonempty=True)[0], f"timing.{k}[0]")
    return top


def read_results(path: str | Path) -> dict:
    """The ``results.json`` of a comparison, checked for every field the report reads.

    Metric values and interval ends stored as ``null`` (a NaN in the comparison, such as an
    undefined kappa) come back as NaN, so the report is written as from the comparison.

    Every number the report reads must be finite (``NaN`` and ``Infinity``, which Python's
    json reads, are refused; the comparison writes ``null``), counts (trials, windows, the
    confusion matrices), the subject and the run numbers integers in their ranges.

    Raises:
        DataFormatError: Missing, unreadable, not JSON, or a field the report reads missing or
            of another type (named, such as ``results[0].window.kappa``): ``results.json:
            expected results to be a non-empty list, got a list of 0``.
    """
    from humanlike._io import check_regular_file
    from humanlike.exceptions import DataFormatError

    p = Path(path)
    check_regular_file(p, "results.json of humanlike eeg compare", DataFormatError)
    try:
        res = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:  # permissions, an I/O error
        raise DataFormatError(f"{p}: cannot read the file: {exc.strerror or exc}") from None
    except (ValueError, UnicodeDecodeError):
        raise DataFormatError(
            f"{p}: expected the JSON written by humanlike eeg compare, got invalid JSON"
        ) from None
    except RecursionError:  # arrays or objects nested deeper than the parser's stack
        raise DataFormatError(
            f"{p}: expected the JSON written by humanlike eeg compare, got JSON nested too "
            f"deep to read"
        ) from None
    return _check_results(p, res)


def write_report(res: dict, out: str | Path) -> Path:
    """Write ``report.md``, ``results.json``, ``results.csv``, ``confusion.png``,
    ``accuracy_per_fold.png`` and ``leak.png`` into the folder ``out``; returns report.md.

    Everything is rendered in memory first: a results dictionary the report cannot be made
    from leaves no file behind (each file is then written atomically).
    """
    files: dict[str, str | bytes] = {
        "results.json": json.dumps(_jsonable(res), indent=1) + "\n",
        "results.csv": _csv(res),
        "confusion.png": _png(_plot_confusions(res["results"])),
        "accuracy_per_fold.png": _png(_plot_folds(res["results"])),
        "leak.png": _png(_plot_leak(res["results"])),
        "report.md": _markdown(res),
    }
    o = Path(out)
    o.mkdir(parents=True, exist_ok=True)
    for name, content in files.items():
        if isinstance(content, bytes):
            atomic_write_bytes(o / name, content)
        else:
            atomic_write_text(o / name, content)
    return o / "report.md"
