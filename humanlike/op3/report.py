"""``report.md`` and plots of an OP3 training run, written from ``results.json`` only."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from humanlike._io import (
    as_path,
    atomic_path,
    atomic_write_text,
    check_output_dir,
    check_regular_file,
)
from humanlike.exceptions import DataFormatError
from humanlike.op3.paper import (
    PAPER_EPOCHS,
    PAPER_N_IMAGES,
    PAPER_RESOLUTION,
    PAPER_TABLES,
)

__all__ = ["write_report", "read_results", "lstm_vs_cnn"]

_PAIRS = ((1, 4), (2, 5), (3, 6))
_MODEL_NUMBERS = ("train_loss", "val_loss", "test_mse", "n_params", "train_s", "test_s")


def _fail(src: str, what: str, got: object) -> DataFormatError:
    text = repr(got)
    text = text if len(text) <= 60 else text[:57] + "..."
    return DataFormatError(f"{src}: expected {what}, got {text}")


def _number(v: object) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def read_results(path: str | Path) -> dict[str, Any]:
    """Read and check the ``results.json`` of a training run before a report is written from it.

    Args:
        path: The ``results.json`` file.

    Returns:
        Its content.

    Raises:
        DataFormatError: Missing, not a regular file, not JSON, or without the fields the
            report needs (joint, resolution, config, per-model losses and histories, test
            predictions) in their types; the message names the field.
    """
    p = as_path(path, "results.json of a training run", DataFormatError)
    check_regular_file(p, "results.json of a training run", DataFormatError)
    try:
        results = json.loads(p.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise DataFormatError(
            f"{p}: expected the JSON written by humanlike op3 train, got invalid JSON "
            f"({type(exc).__name__} at {getattr(exc, 'pos', '?')})"
        ) from None
    return _check_results(results, str(p))


def _check_results(results: object, src: str) -> dict[str, Any]:
    """``results`` if it holds every field the report reads in its type; else DataFormatError."""
    if not isinstance(results, dict):
        raise _fail(src, "a JSON object", results)
    for key in ("joint", "resolution", "config", "models", "test", "n_images", "n_test_images"):
        if key not in results:
            raise DataFormatError(f"{src}: expected the field {key!r}, missing")
    if results["joint"] not in PAPER_TABLES:
        raise _fail(src, "joint 'roll' or 'pitch'", results["joint"])
    res = results["resolution"]
    if not (isinstance(res, list) and len(res) == 2 and all(_number(v) and v >= 1 for v in res)):
        raise _fail(src, "resolution [height, width]", res)
    cfg = results["config"]
    need = {"preset": str, "epochs": int, "batch_size": int, "lr": float, "augment": dict}
    if not isinstance(cfg, dict) or any(k not in cfg for k in need):
        raise _fail(src, f"config with {sorted(need)}", cfg)
    aug = cfg["augment"]
    if not isinstance(aug, dict) or not _number(aug.get("val_fraction")):
        raise _fail(src, "config.augment.val_fraction a number", aug)
    models = results["models"]
    if not isinstance(models, dict) or not models:
        raise _fail(src, "models as an object {model number: results}", models)
    test = results["test"]
    if not (isinstance(test, dict) and isinstance(test.get("real"), list)):
        raise _fail(src, "test with a list 'real'", test)
    preds = test.get("pred")
    if not isinstance(preds, dict):
        raise _fail(src, "test.pred as an object {model number: predictions}", preds)
    for m, r in models.items():
        if m not in {str(i) for i in range(1, 7)}:
            raise _fail(src, "model numbers 1..6", m)
        if not isinstance(r, dict):
            raise _fail(src, f"models.{m} an object", r)
        for key in _MODEL_NUMBERS:
            if not _number(r.get(key)):
                raise _fail(src, f"models.{m}.{key} a finite number", r.get(key))
        if r.get("kind") not in ("CNN", "CNN-LSTM"):
            raise _fail(src, f"models.{m}.kind 'CNN' or 'CNN-LSTM'", r.get("kind"))
        h = r.get("history")
        if not (
            isinstance(h, dict)
            and all(isinstance(h.get(k), list) for k in ("train", "val"))
            and all(_number(v) for k in ("train", "val") for v in h[k])
        ):
            raise _fail(src, f"models.{m}.history with finite 'train' and 'val' lists", h)
        pred = preds.get(m)
        if not (isinstance(pred, list) and len(pred) == len(test["real"])):
            raise _fail(src, f"test.pred.{m} a list as long as test.real", pred)
    return results


def lstm_vs_cnn(results: dict[str, Any]) -> list[dict[str, Any]]:
    """For each trained CNN / CNN-LSTM pair (1/4, 2/5, 3/6): both validation losses, both test
    MSEs [rad^2] and whether the CNN-LSTM is better on each.

    Returns:
        One dict per pair with both models trained: ``cnn``, ``lstm`` (model numbers),
        ``cnn_val``, ``lstm_val``, ``cnn_test``, ``lstm_test``, ``lstm_better_val``,
        ``lstm_better_test``.
    """
    ms = results["models"]
    out = []
    for a, b in _PAIRS:
        if str(a) in ms and str(b) in ms:
            va, vb = ms[str(a)]["val_loss"], ms[str(b)]["val_loss"]
            ta, tb = ms[str(a)]["test_mse"], ms[str(b)]["test_mse"]
            out.append(
                {
                    "cnn": a,
                    "lstm": b,
                    "cnn_val": va,
                    "lstm_val": vb,
                    "cnn_test": ta,
                    "lstm_test": tb,
                    "lstm_better_val": vb < va,
                    "lstm_better_test": tb < ta,
                }
            )
    return out


def _plots(results: dict[str, Any], out: Path) -> tuple[str, str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ms = results["models"]
    names = sorted(ms, key=int)
    fig, axes = plt.subplots(2, 3, figsize=(12, 6), sharex=True, squeeze=False)
    for ax, m in zip(axes.flat, [str(i) for i in range(1, 7)], strict=True):
        if m in ms:
            h = ms[m]["history"]
            ep = np.arange(1, len(h["train"]) + 1)
            ax.plot(ep, h["train"], "o-", label="training")
            ax.plot(ep, h["val"], "s-", label="validation")
            ax.set_yscale("log")
            ax.legend(fontsize=8)
        ax.set_title(f"Model {m} ({'CNN-LSTM' if int(m) >= 4 else 'CNN'})")
        ax.set_xlabel("epoch")
        ax.set_ylabel("MSE [rad$^2$]")
    fig.suptitle(
        f"OP3 shoulder {results['joint']}: loss per epoch "
        f"({results['resolution'][0]}x{results['resolution'][1]} px)"
    )
    fig.tight_layout()
    loss_png = "loss_curves.png"
    with atomic_path(out / loss_png) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)

    real = np.asarray(results["test"]["real"])
    fig, axes = plt.subplots(
        len(names), 1, figsize=(9, 1.9 * len(names) + 0.5), sharex=True, squeeze=False
    )
    for ax, m in zip(axes[:, 0], names, strict=True):
        ax.plot(real, "k-", label="real (teleoperated)")
        ax.plot(results["test"]["pred"][m], "r.-", ms=3, label=f"Model {m}")
        ax.set_ylabel("[rad]")
        ax.legend(fontsize=8, loc="best")
    axes[-1, 0].set_xlabel(f"frame of the held-out {results['test_object']} manipulation")
    fig.suptitle(f"shoulder {results['joint']}: predicted vs real")
    fig.tight_layout()
    pred_png = "test_predictions.png"
    with atomic_path(out / pred_png) as tmp:
        fig.savefig(tmp, dpi=90, format="png")
    plt.close(fig)
    return loss_png, pred_png


def write_report(results: dict[str, Any], out: str | Path) -> Path:
    """Write ``report.md``, ``loss_curves.png`` and ``test_predictions.png`` into ``out``.

    Every number comes from ``results`` (the run's ``results.json``); the paper's values are
    those of its Tables 7 and 8 (:data:`~humanlike.op3.paper.PAPER_TABLES`).

    Args:
        results: The content of a run's ``results.json`` (:func:`read_results`).
        out: The run's folder (created if missing; its parent must exist).

    Returns:
        The path of ``report.md``.

    Raises:
        DataFormatError: ``results`` lacks a field the report reads, or has one of another
            type (checked as :func:`read_results` does; a raw KeyError before).
        InvalidInputError: ``out`` is a file or cannot be written.
    """
    _check_results(results, "results")
    out = check_output_dir(out, "out")
    loss_png, pred_png = _plots(results, out)
    cfg = results["config"]
    joint = results["joint"]
    table = 7 if joint == "roll" else 8
    h, w = results["resolution"]
    ph, pw = PAPER_RESOLUTION
    lines = [
        f"# OP3 shoulder {joint}: Models 1-6 (our run beside the paper's Table {table})",
        "",
        f"Preset `{cfg['preset']}`: images {h} x {w} px (paper {ph} x {pw}), "
        f"{results['n_images']} rendered demonstration frames (paper {PAPER_N_IMAGES} real "
        f"ones), {cfg['epochs']} epochs (paper {PAPER_EPOCHS}), batch {cfg['batch_size']}, "
        f"Adam lr {cfg['lr']}, MSE loss; torch {results['torch_version']} on "
        f"{_device_text(results)} with {results['torch_threads']} thread(s)"
        f"{_backend_text(results)} (paper: Titan X GPU). Test: one held-out "
        f"{results['test_object']} manipulation of {results['n_test_images']} frames.",
        "",
        *(
            [
                f"Machine load (1-min load average) at start / after the last model: "
                f"{results['load_avg_start']} / {results.get('load_avg_end')}; times are wall "
                "times and include other processes' load.",
                "",
            ]
            if results.get("load_avg_start") is not None
            else []
        ),
        "Losses are MSE [rad^2]; train loss is the mean over the last epoch's batches "
        f"(augmented, with dropout), validation loss is on the "
        f"{100 * cfg['augment']['val_fraction']:g} % held-out frames; "
        "train time is the wall time of all epochs (training and validation passes), test "
        "time the prediction of the whole test manipulation.",
        "",
        "| Model | kind | train loss | paper | val loss | paper | test MSE | parameters | paper "
        "| train time [s] | paper | test time [s] | paper |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in sorted(results["models"], key=int):
        r = results["models"][m]
        p = PAPER_TABLES[joint][int(m)]
        lines.append(
            f"| {m} | {r['kind']} | {r['train_loss']:.4f} | {p[0]:.4f} | {r['val_loss']:.4f} | "
            f"{p[1]:.4f} | {r['test_mse']:.4f} | {r['n_params']:,} | {p[2]:,} | "
            f"{r['train_s']:.1f} | {p[3]:.1f} | {r['test_s']:.2f} | {p[4]:.2f} |"
        )
    lines += ["", "## Do the CNN-LSTM models beat their CNN counterparts?", ""]
    pairs = lstm_vs_cnn(results)
    if not pairs:
        lines.append("No CNN / CNN-LSTM pair was trained in this run.")
    for pr in pairs:
        verdict_v = "yes" if pr["lstm_better_val"] else "no"
        verdict_t = "yes" if pr["lstm_better_test"] else "no"
        lines.append(
            f"- Model {pr['lstm']} (CNN-LSTM) vs Model {pr['cnn']} (CNN): validation "
            f"{pr['lstm_val']:.5f} vs {pr['cnn_val']:.5f} (CNN-LSTM better: {verdict_v}); test "
            f"{pr['lstm_test']:.5f} vs {pr['cnn_test']:.5f} (CNN-LSTM better: {verdict_t})."
        )
    if pairs:
        n_v = sum(p["lstm_better_val"] for p in pairs)
        paper = PAPER_TABLES[joint]
        n_paper = sum(paper[p["lstm"]][1] < paper[p["cnn"]][1] for p in pairs)
        lines += [
            "",
            f"In this run the CNN-LSTM model has the lower validation loss in {n_v} of "
            f"{len(pairs)} pairs (the paper: {n_paper} of {len(pairs)}).",
        ]
    if cfg.get("lookahead", 0):
        lines += [
            "",
            f"Labels look {cfg['lookahead']} key presses ahead (ours, not the paper's "
            "setting): the losses are not comparable with the paper's columns.",
        ]
    if cfg["preset"] == "quick":
        lines += [
            "",
            "The `quick` preset checks the pipeline in seconds; its numbers say nothing "
            "about the models.",
        ]
    if (h, w) != PAPER_RESOLUTION:
        lines += [
            "",
            f"Note: at {h} x {w} px the feature map after pool 2 is smaller than the "
            "paper's, so the flatten width, the LSTM's number of time steps (feature-map "
            "rows) and the parameter counts differ from the paper's (the counts above are "
            "those of the models trained here).",
        ]
    lines += [
        "",
        f"![loss curves]({loss_png})",
        "",
        f"![predicted vs real]({pred_png})",
        "",
        "Produced by `humanlike op3 train`; numbers in `results.json`.",
    ]
    path = out / "report.md"
    atomic_write_text(path, "\n".join(lines) + "\n")
    return path


def _device_text(results: dict[str, Any]) -> str:
    """``"the CPU, float32"`` or ``"cuda:0, float16 autocast"`` (results.json before the
    device was recorded: the CPU).
    """
    device = str(results.get("device", "cpu"))
    amp = str(results.get("amp", "off"))
    where = "the CPU" if device == "cpu" else device
    return f"{where}, " + ("float32" if amp == "off" else f"{amp} autocast")


def _backend_text(results: dict[str, Any]) -> str:
    backend = results.get("backend")
    return f", jobs on {backend}" if backend else ""
