"""The model comparison: leave-one-trajectory-out x runs, in parallel, aggregated into results.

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

The parts, in the order :func:`run_comparison` uses them:
:func:`humanlike.datasets.group_folds` (the :class:`~humanlike.datasets.Fold` list: name,
training and test indices into the demonstrations), :func:`make_jobs`
(one job per model, fold and seed), :func:`run_jobs` (the process pool; one record per job),
:func:`aggregate` (per-model summaries) and :func:`baselines` (the predictors without learning,
per fold). :mod:`humanlike.learning.report` writes the files.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import platform
import time
import warnings
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np
import torch

from humanlike._version import __version__
from humanlike.datasets import Demonstration, Fold, group_folds
from humanlike.exceptions import InvalidInputError
from humanlike.learning.models import MODEL_KINDS
from humanlike.learning.report import PAPER_TABLE_I, write_report
from humanlike.learning.training import (
    circular_mean,
    make_config,
    resolve_data,
    train_swivel_model,
)
from humanlike.swivel import angle_diff, angle_mae, angle_rmse

__all__ = [
    "QUICK_EPOCHS",
    "aggregate",
    "baselines",
    "make_jobs",
    "run_comparison",
    "run_jobs",
]

QUICK_EPOCHS = {"dcnn": 6, "ffnn": 12, "cfnn": 12, "lstm": 2}
"""Epochs per model under ``quick=True`` (about a minute for the whole comparison)."""

_QUICK_TIMING_SAMPLES = 100
_TIMING_SAMPLES = 300


def baselines(demos: Sequence[Demonstration], folds: Sequence[Fold]) -> dict[str, dict[str, Any]]:
    """The predictors without learning, scored on every fold like the models.

    Returns:
        ``{"baseline_mean": {"rmse_mean", "rmse_std", "folds"}}``: the circular mean of the
        training psi predicted for every held-out sample; ``folds`` holds one RMSE [rad] per
        fold (in a list, like the models' per-run lists).
    """
    base = []
    for fold in folds:
        c = circular_mean(np.concatenate([demos[i].target_psi() for i in fold.train]))
        yte = np.concatenate([demos[i].target_psi() for i in fold.test])
        base.append(angle_rmse(np.full_like(yte, c), yte))
    return {
        "baseline_mean": {
            "rmse_mean": float(np.mean(base)),
            "rmse_std": float(np.std(base)),
            "folds": [[b] for b in base],
        }
    }


def make_jobs(
    models: Sequence[str],
    folds: Sequence[Fold],
    runs: int,
    *,
    quick: bool = False,
    config: dict[str, Any] | None = None,
    use_orientation: bool = True,
) -> list[dict[str, Any]]:
    """One job per (model, fold, seed ``0 .. runs-1``), the longest models first."""
    jobs: list[dict[str, Any]] = []
    for m in models:
        for f, fold in enumerate(folds):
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
                        "train": fold.train,
                        "test": fold.test,
                        "config": cfg,
                        "use_orientation": use_orientation,
                        "timing_samples": _QUICK_TIMING_SAMPLES if quick else _TIMING_SAMPLES,
                    }
                )
    # longest jobs first keeps the workers busy until the end
    order = {"lstm": 0, "dcnn": 1, "cfnn": 2, "ffnn": 3}
    jobs.sort(key=lambda j: order[j["model"]])
    return jobs


# ---------------------------------------------------------------------- worker side
_WORKER_DEMOS: list[Demonstration] | None = None


def _init_worker(demos: list[Demonstration]) -> None:
    global _WORKER_DEMOS
    torch.set_num_threads(1)
    _WORKER_DEMOS = demos


def _run_job(job: dict[str, Any]) -> dict[str, Any]:
    warnings.filterwarnings("ignore", category=UserWarning)
    demos = _WORKER_DEMOS
    assert demos is not None  # set by _init_worker in this process (for mypy)
    t0 = time.perf_counter()
    test = [demos[i] for i in job["test"]]
    train = [demos[i] for i in job["train"]]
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


def run_jobs(
    jobs: Sequence[dict[str, Any]],
    demos: list[Demonstration],
    n_jobs: int = 1,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Train and test every job of :func:`make_jobs` on ``demos``, in ``n_jobs`` processes.

    Returns:
        One record per job (metrics, timings, run 0's held-out predictions), in completion order.
    """
    from tqdm.auto import tqdm

    results: list[dict[str, Any]] = []
    bar = tqdm(total=len(jobs), desc="compare", unit="fit", disable=not progress)
    if n_jobs == 1:
        _init_worker(demos)
        for j in jobs:
            results.append(_run_job(j))
            bar.update()
    else:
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
    return results


def aggregate(
    records: Sequence[dict[str, Any]], models: Sequence[str], n_folds: int
) -> dict[str, dict[str, Any]]:
    """Per-model summaries of the job records: mean +- std over all (fold, run) pairs.

    Returns:
        ``{model: {"rmse_mean", "rmse_std", ..., "folds"}}``, ``folds`` holding the RMSEs [rad]
        of each fold's runs in seed order.
    """
    out: dict[str, dict[str, Any]] = {}
    for m in models:
        rs = [r for r in records if r["model"] == m]

        def col(key: str, rs: list[dict[str, Any]] = rs) -> np.ndarray:
            return np.array([r[key] for r in rs], dtype=float)

        per_fold = [
            [r["rmse"] for r in sorted((x for x in rs if x["fold"] == f), key=lambda x: x["run"])]
            for f in range(n_folds)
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
    return out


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

    Raises:
        InvalidInputError: Unknown models, ``runs < 1`` or an impossible number of folds.
    """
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
    fold_list = group_folds(demos, "trajectory", folds)
    if quick:
        runs = 1
    if use_orientation is None:
        use_orientation = all(d.has_orientation for d in demos)
    jobs = make_jobs(
        models, fold_list, runs, quick=quick, config=config, use_orientation=use_orientation
    )
    n_jobs = int(n_jobs or os.cpu_count() or 1)
    records = run_jobs(jobs, demos, n_jobs, progress)
    out: dict[str, Any] = {
        "data": _describe(data, demos),
        "synthetic": data is None,
        "n_samples": int(sum(len(d) for d in demos)),
        "n_recordings": len(demos),
        "inputs": "6-D pose" if use_orientation else "3-D position",
        "runs": runs,
        "folds": len(fold_list),
        "fold_names": [f.name for f in fold_list],
        "version": __version__,
        "quick": bool(quick),
        "n_jobs": n_jobs,
        "wall_s": time.perf_counter() - t_start,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}",
        "models": list(models),
    }
    out.update(aggregate(records, models, len(fold_list)))
    out.update(baselines(demos, fold_list))
    out["paper_table_i"] = PAPER_TABLE_I
    write_report(out, records, demos, fold_list, out_dir, plots=plots)
    return out
