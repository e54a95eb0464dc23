"""The model comparison: leave-one-trajectory-out x runs, in parallel, with a Table I-style report.

Protocol. Fold ``k`` trains on every demonstration but the ``k``-th and tests on it (the paper's
leave-one-out over its 5 trajectories). With a single recording it is first split into ``folds``
contiguous segments (default 5); with ``folds`` smaller than the number of recordings the
recordings are dealt round-robin into ``folds`` groups. Every (model, fold) pair is trained
``runs`` times with seeds ``0 .. runs-1`` (initial weights, shuffling, dropout). Input statistics
(Eq. 1) come from the training folds only.

Metrics per (model, fold, run), wrap-aware: RMSE ``sqrt(mean(wrap(psi_hat - psi)^2))``, MAE and
maximum absolute error [rad] over the held-out samples; the online prediction time per sample
[us] (the single-sample ``SwivelModel.predict`` called in a loop over held-out samples, the
compiled single-sample path, after one warm-up call); the training time and the total time
(training + online prediction of every held-out sample) [s]. The tables give mean +- std over
all (fold, run) pairs. A "training mean" row (the circular mean of the training psi) is the
floor any model must beat.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from humanlike._version import __version__
from humanlike.datasets import Demonstration
from humanlike.exceptions import InvalidInputError
from humanlike.learning.models import MODEL_KINDS
from humanlike.swivel import angle_diff, angle_mae, angle_rmse

__all__ = ["run_comparison", "QUICK_EPOCHS", "PAPER_TABLE_I", "make_folds"]

QUICK_EPOCHS = {"dcnn": 6, "ffnn": 12, "cfnn": 12, "lstm": 2}
"""Epochs per model under ``quick=True`` (about a minute for the whole comparison)."""

_QUICK_TIMING_SAMPLES = 100
_TIMING_SAMPLES = 300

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


def make_folds(demos: list[Demonstration], folds: int | None) -> list[tuple[str, list[int]]]:
    """Test groups of a comparison: ``[(name, [demo indices]), ...]`` (see the module doc)."""
    n = len(demos)
    k = n if folds is None else int(folds)
    if k < 2 or k > n:
        raise InvalidInputError(f"Expected 2 <= folds <= {n} recordings, got {folds!r}")
    groups = [list(range(i, n, k)) for i in range(k)]
    names = [
        "+".join(demos[j].name for j in g) if len(g) <= 2 else f"{demos[g[0]].name}+{len(g) - 1}"
        for g in groups
    ]
    return list(zip(names, groups, strict=True))


# ---------------------------------------------------------------------- worker side
_WORKER_DEMOS: list[Demonstration] | None = None


def _init_worker(demos: list[Demonstration]) -> None:
    global _WORKER_DEMOS
    import torch

    torch.set_num_threads(1)
    _WORKER_DEMOS = demos


def _run_job(job: dict[str, Any]) -> dict[str, Any]:
    import warnings

    from humanlike.learning.training import make_config, train_swivel_model

    warnings.filterwarnings("ignore", category=UserWarning)
    demos = _WORKER_DEMOS
    assert demos is not None
    t0 = time.perf_counter()
    test = [demos[i] for i in job["test"]]
    train = [d for i, d in enumerate(demos) if i not in set(job["test"])]
    cfg = make_config(job["model"], **job["config"])
    model = train_swivel_model(job["model"], train, cfg, job["use_orientation"])
    train_s = time.perf_counter() - t0
    preds = [model.predict_demo(d) for d in test]
    true = [d.psi() for d in test]
    p_all, y_all = np.concatenate(preds), np.concatenate(true)
    # online prediction time: the public single-sample predict() in a loop
    X = np.concatenate([d.features(model.n_features_ == 6) for d in test])
    k = min(len(X), job["timing_samples"])
    model.predict(X[0])  # warm-up: the first call of a process compiles (or loads) its kernels
    model.reset()
    times = np.empty(k)
    for i in range(k):
        xi = X[i]
        t = time.perf_counter()
        model.predict(xi)
        times[i] = time.perf_counter() - t
    err = np.abs(np.asarray(angle_diff(p_all, y_all)))
    return {
        "model": job["model"],
        "fold": job["fold"],
        "run": job["run"],
        "rmse": angle_rmse(p_all, y_all),
        "mae": angle_mae(p_all, y_all),
        "max_error": float(err.max()),
        "predict_us_mean": float(times.mean() * 1e6),
        "predict_us_std": float(times.std() * 1e6),
        "predict_us_median": float(np.median(times) * 1e6),
        "train_s": train_s,
        "total_s": train_s + float(times.mean()) * len(X),
        "n_test": int(len(X)),
        "n_params": model.n_params,
        "epochs": model.train_info_.get("epochs"),
        "head": model.config.head,
        "psi_center": model.psi_center_,
        "preds": [p.tolist() for p in preds] if job["run"] == 0 else None,
    }


# ---------------------------------------------------------------------- driver
def _describe(data: Any, demos: list[Demonstration]) -> str:
    if data is None:
        return "embedded synthetic default data (humanlike.datasets.default_demonstrations(0))"
    if isinstance(data, (str, Path)):
        return str(data)
    if isinstance(data, Demonstration):
        return data.source or data.name
    return ", ".join(d.source or d.name for d in demos[:5]) + (" ..." if len(demos) > 5 else "")


def run_comparison(
    data: Any = None,
    models: Sequence[str] = MODEL_KINDS,
    runs: int = 10,
    folds: int | None = None,
    quick: bool = False,
    out_dir: str | Path = "swivel_report",
    n_jobs: int | None = None,
    progress: bool = True,
    *,
    down: Any = None,
    side: str = "right",
    forward: Any = None,
    config: dict[str, Any] | None = None,
    use_orientation: bool | None = None,
    plots: bool = True,
) -> dict[str, Any]:
    """Compare swivel-angle models by leave-one-trajectory-out and write a report.

    Args:
        data: Recording path(s), demonstration(s), or None for the embedded default data.
        models: Model kinds to compare (subset of ``dcnn, ffnn, cfnn, lstm``).
        runs: Seeds per (model, fold).
        folds: Number of folds: segments of a single recording (default 5), or groups of
            recordings (default: one per recording).
        quick: Fewer epochs (:data:`QUICK_EPOCHS`), 1 run and shorter timing loops (about a
            minute): a smoke run, not a result.
        out_dir: Folder for ``report.md``, ``results.json``, ``results.csv`` and the PNG plots.
        n_jobs: Worker processes (default: the number of CPU cores).
        progress: Show a tqdm progress bar.
        down: Gravity direction for files that need it.
        side: Arm side to read from files.
        forward: The subject's forward direction in single-arm files (arm CSV).
        config: Config overrides applied to every model (e.g. ``{"head": "sincos"}``).
        use_orientation: Force 6-D / 3-D inputs (default: 6-D when all recordings have
            orientations).
        plots: Write the PNG plots.

    Returns:
        The content of ``results.json`` (see the module docstring and the report).
    """
    from humanlike.learning.training import resolve_data

    models = [m.strip().lower() for m in models]
    bad = [m for m in models if m not in MODEL_KINDS]
    if bad or not models:
        raise InvalidInputError(f"Expected models among {MODEL_KINDS}, got {list(models)}")
    if runs < 1:
        raise InvalidInputError(f"Expected runs >= 1, got {runs}")
    t_start = time.perf_counter()
    demos = resolve_data(data, down=down, side=side, forward=forward)
    if len(demos) == 1:
        demos = demos[0].split(int(folds or 5))
        folds = None
    fold_list = make_folds(demos, folds)
    if quick:
        runs = 1
    if use_orientation is None:
        use_orientation = all(d.has_orientation for d in demos)
    jobs: list[dict[str, Any]] = []
    for m in models:
        for f, (_, test) in enumerate(fold_list):
            for r in range(runs):
                cfg = dict(config or {})
                cfg["seed"] = r
                if quick:
                    cfg.setdefault("max_epochs", QUICK_EPOCHS[m])
                jobs.append(
                    {
                        "model": m,
                        "fold": f,
                        "run": r,
                        "test": test,
                        "config": cfg,
                        "use_orientation": use_orientation,
                        "timing_samples": _QUICK_TIMING_SAMPLES if quick else _TIMING_SAMPLES,
                    }
                )
    # longest jobs first keeps the workers busy until the end
    order = {"lstm": 0, "dcnn": 1, "cfnn": 2, "ffnn": 3}
    jobs.sort(key=lambda j: order[j["model"]])
    n_jobs = int(n_jobs or os.cpu_count() or 1)
    results: list[dict[str, Any]] = []
    from tqdm.auto import tqdm

    bar = tqdm(total=len(jobs), desc="compare", unit="fit", disable=not progress)
    if n_jobs == 1:
        _init_worker(demos)
        for j in jobs:
            results.append(_run_job(j))
            bar.update()
    else:
        import multiprocessing as mp

        # fork where available: no re-import of the caller's __main__ (scripts without a main
        # guard work) and no second torch start-up; workers run torch with one thread.
        method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
        ctx = mp.get_context(method)
        with ProcessPoolExecutor(
            n_jobs, mp_context=ctx, initializer=_init_worker, initargs=(demos,)
        ) as pool:
            futs = [pool.submit(_run_job, j) for j in jobs]
            for fut in as_completed(futs):
                results.append(fut.result())
                bar.update()
    bar.close()
    wall = time.perf_counter() - t_start
    out = _aggregate(
        results, models, fold_list, demos, runs, data, quick, n_jobs, wall, use_orientation
    )
    _write_outputs(Path(out_dir), out, results, demos, fold_list, models, plots)
    return out


def _aggregate(results, models, fold_list, demos, runs, data, quick, n_jobs, wall, use_orient):
    out: dict[str, Any] = {
        "data": _describe(data, demos),
        "synthetic": data is None,
        "n_samples": int(sum(len(d) for d in demos)),
        "n_recordings": len(demos),
        "inputs": "6-D pose" if use_orient else "3-D position",
        "runs": runs,
        "folds": len(fold_list),
        "fold_names": [n for n, _ in fold_list],
        "version": __version__,
        "quick": bool(quick),
        "n_jobs": n_jobs,
        "wall_s": wall,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}",
        "models": list(models),
    }
    for m in models:
        rs = [r for r in results if r["model"] == m]

        def col(key, rs=rs):
            return np.array([r[key] for r in rs], dtype=float)

        per_fold = [
            [r["rmse"] for r in sorted((x for x in rs if x["fold"] == f), key=lambda x: x["run"])]
            for f in range(len(fold_list))
        ]
        out[m] = {
            "rmse_mean": float(col("rmse").mean()),
            "rmse_std": float(col("rmse").std()),
            "mae_mean": float(col("mae").mean()),
            "mae_std": float(col("mae").std()),
            "max_error_mean": float(col("max_error").mean()),
            "predict_us_mean": float(col("predict_us_mean").mean()),
            "predict_us_std": float(np.sqrt(np.mean(col("predict_us_std") ** 2))),
            # the mean carries the preemption of a shared machine; the median does not
            "predict_us_median": float(np.median(col("predict_us_median"))),
            "train_s_mean": float(col("train_s").mean()),
            "total_s_mean": float(col("total_s").mean()),
            "total_s_std": float(col("total_s").std()),
            "n_params": int(rs[0]["n_params"]),
            "head": rs[0]["head"],
            "epochs": rs[0]["epochs"],
            "folds": per_fold,
        }
    # the floor: predict the training set's circular mean
    base = []
    for _, test in fold_list:
        from humanlike.learning.training import circular_mean

        ytr = np.concatenate([d.target_psi() for i, d in enumerate(demos) if i not in test])
        c = circular_mean(ytr)
        yte = np.concatenate([d.target_psi() for i, d in enumerate(demos) if i in test])
        base.append(angle_rmse(np.full_like(yte, c), yte))
    out["baseline_mean"] = {
        "rmse_mean": float(np.mean(base)),
        "rmse_std": float(np.std(base)),
        "folds": [[b] for b in base],
    }
    out["paper_table_i"] = PAPER_TABLE_I
    return out


_NAMES = {"dcnn": "DCNN", "ffnn": "FFNN", "cfnn": "CFNN", "lstm": "LSTM"}


def _write_outputs(out_dir: Path, out, results, demos, fold_list, models, plots) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(json.dumps(out, indent=2) + "\n")
    cols = [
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
        "epochs",
    ]
    lines = [",".join(cols)]
    for r in sorted(results, key=lambda r: (models.index(r["model"]), r["fold"], r["run"])):
        row = dict(r, test=fold_list[r["fold"]][0])
        lines.append(
            ",".join(f"{row[c]:.6g}" if isinstance(row[c], float) else str(row[c]) for c in cols)
        )
    (out_dir / "results.csv").write_text("\n".join(lines) + "\n")
    figs: list[str] = []
    if plots:
        figs = _plots(out_dir, out, results, demos, fold_list, models)
    (out_dir / "report.md").write_text(_report(out, fold_list, models, figs))


def _plots(out_dir, out, results, demos, fold_list, models) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from humanlike.swivel import unwrap_angle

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
    fig.savefig(out_dir / "rmse.png", dpi=110)
    plt.close(fig)
    files.append("rmse.png")
    for f, (_name, test) in enumerate(fold_list):
        fig, axes = plt.subplots(len(test), 1, figsize=(8, 2.6 * len(test)), squeeze=False)
        for k, di in enumerate(test):
            d = demos[di]
            ax = axes[k, 0]
            true = d.psi()
            ax.plot(d.t, unwrap_angle(true), color="k", lw=1.2, label="true")
            for m in models:
                r = next(
                    (x for x in results if x["model"] == m and x["fold"] == f and x["run"] == 0),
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
        fig.savefig(out_dir / fname, dpi=90)
        plt.close(fig)
        files.append(fname)
    return files


def _report(out, fold_list, models, figs) -> str:
    L = []
    L.append("# Swivel-angle models: leave-one-out comparison\n")
    L.append(f"Produced by `humanlike compare` (humanlike {out['version']}).\n")
    syn = " **Synthetic data** (see `humanlike.datasets.synthetic`)." if out["synthetic"] else ""
    L.append(
        f"- Data: {out['data']}; {out['n_recordings']} recordings, {out['n_samples']} "
        f"samples, {out['inputs']} inputs.{syn}"
    )
    L.append(
        f"- Protocol: {out['folds']} folds (train on the others, test on the held-out one) "
        f"x {out['runs']} runs (seeds); mean +- std over all (fold, run) pairs."
        + (
            " **Quick mode: few epochs, 1 run - a smoke test, not a result.**"
            if out["quick"]
            else ""
        )
    )
    L.append(
        f"- Machine: {out['machine']}; {out['n_jobs']} worker processes, 1 torch thread "
        f"each; wall time {out['wall_s']:.0f} s.\n"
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
    b = out["baseline_mean"]
    L.append(
        f"| training mean (floor) | {b['rmse_mean']:.4f} +- {b['rmse_std']:.4f} | | | | | | 0 |"
    )
    L.append("")
    L.append(
        "Total time = training + online prediction of every held-out sample. Prediction "
        "time: the single-sample `SwivelModel.predict` (compiled path, input validation "
        "included, after one warm-up call); mean +- std over all timed calls, and the median, "
        "which a busy machine's preemptions do not inflate.\n"
    )
    L.append("## Per fold (RMSE [rad], mean +- std over runs)\n")
    L.append("| held out | " + " | ".join(_NAMES[m] for m in models) + " | training mean |")
    L.append("|---|" + "---|" * (len(models) + 1))
    for f, (name, _) in enumerate(fold_list):
        cells = []
        for m in models:
            v = np.array(out[m]["folds"][f])
            cells.append(f"{v.mean():.4f} +- {v.std():.4f}")
        cells.append(f"{out['baseline_mean']['folds'][f][0]:.4f}")
        L.append(f"| {name} | " + " | ".join(cells) + " |")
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
        for f in figs:
            L.append(f"![{f}]({f})\n")
    return "\n".join(L) + "\n"
