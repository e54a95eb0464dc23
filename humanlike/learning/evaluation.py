"""The model comparison: leave-one-group-out x runs, in parallel, aggregated into results.

Protocols (``split``):

* ``"trajectory"`` (default; the paper's): fold ``k`` trains on every recording but the
  ``k``-th and tests on it. A single recording is first split into ``folds`` contiguous segments
  (default 5); with ``folds`` smaller than the number of recordings they are dealt round-robin.
* ``"subject"`` / ``"task"``: leave one subject (task) out, the labels parsed from the file names
  (:func:`humanlike.datasets.group_folds`); ``folds`` deals the labels into K groups.
* ``test_data`` given: one fold that trains on all of ``data`` and tests on ``test_data``.

Every (model, fold) pair is trained ``runs`` times with seeds ``s .. s + runs - 1`` (initial
weights, shuffling, dropout; ``s`` the config's ``seed``, default 0). Input statistics (Eq. 1)
come from the training folds only. With ``runs > 1`` the runs of a fold are also scored as one
ensemble (:func:`ensemble_of_runs`: the circular mean of their predictions, frame by frame),
which is what ``fit_swivel(..., ensemble=runs)`` with the same seeds predicts.

Scoring. Only well-conditioned held-out frames are scored
(:meth:`humanlike.datasets.Demonstration.well_conditioned`: elbow >= 3 cm off the
shoulder-wrist line, that line >= 18 deg from vertical); the counts scored and skipped are in
the results. ``score_all=True`` scores every frame. Errors are grouped by the held-out group
(subject, task, or recording; for ``test_data`` the test set's subjects where every recording
has one): per-group RMSE and MAE, the pooled RMSE over all scored frames, and a 95 % bootstrap
interval of the pooled RMSE over groups (groups resampled with replacement, 2000 draws, seed 0).

Baselines without learning, on the same folds and frames (:func:`baselines`): the circular mean
of the training psi (the floor any model must beat), the per-task circular mean where every
recording has a task (a held-out task falls back to the overall mean), k-nearest neighbours
on the standardised model inputs (the circular mean of the neighbours' psi), and the comfort
prior fitted on the training recordings (:class:`humanlike.datasets.ComfortPrior`).

Metrics per (model, fold, run), wrap-aware: RMSE ``sqrt(mean(wrap(psi_hat - psi)^2))``, MAE and
maximum absolute error [rad] over the scored held-out samples; the online prediction time per sample
[us] (the single-sample ``SwivelModel.predict`` called in a loop over held-out samples, the
compiled single-sample path, after one warm-up call); the training time and the total time
(training + online prediction of every held-out sample) [s]. The tables give mean +- std over
all (fold, run) pairs.

The parts, in the order :func:`run_comparison` uses them:
:func:`humanlike.datasets.group_folds` (the :class:`~humanlike.datasets.Fold` list: name,
training and test indices into the demonstrations), :func:`make_jobs`
(one job per model, fold and seed), :func:`run_jobs` (one record per job, farmed out by
:func:`humanlike.parallel.map_jobs` to a local process pool or a Dask cluster),
:func:`aggregate` (per-model summaries) and :func:`baselines` (the predictors without learning,
per fold). :mod:`humanlike.learning.report` writes the files.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shutil
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from humanlike._io import atomic_write_text, check_output_dir
from humanlike._version import __version__
from humanlike.datasets import ComfortPrior, Demonstration, Fold, group_folds
from humanlike.exceptions import HumanlikeError, InvalidInputError
from humanlike.learning.ensemble import circular_stats
from humanlike.learning.models import MODEL_KINDS
from humanlike.learning.report import PAPER_TABLE_I, write_report
from humanlike.learning.training import (
    BASE_PRIOR_FRAMES,
    _digest,
    cached_base_prior,
    check_base_inputs,
    circular_mean,
    fit_base_prior,
    make_config,
    remember_base_prior,
    resolve_base,
    resolve_data,
    train_swivel_model,
)
from humanlike.parallel import Backend, JobError, map_jobs
from humanlike.swivel import angle_diff, angle_mae, angle_rmse

__all__ = [
    "CACHE_DIR",
    "KNN_K",
    "candidate_configs",
    "select_config",
    "QUICK_EPOCHS",
    "SPLITS",
    "aggregate",
    "baselines",
    "demos_key",
    "ensemble_of_runs",
    "job_key",
    "make_jobs",
    "run_comparison",
    "run_jobs",
]

QUICK_EPOCHS = {"dcnn": 5, "ffnn": 4, "cfnn": 4, "lstm": 2}
"""Epochs per model under ``quick=True``: a third to a half of each model's default (15, 10, 10,
6), for a smoke run, not a result (``compare --quick`` on the synthetic data: 262 s against
427 s with the defaults' epochs, the two run side by side on a loaded 2-core machine)."""

SPLITS = ("trajectory", "subject", "task")
"""The split protocols of :func:`run_comparison`."""

KNN_K = 200
"""Neighbours of the k-nearest-neighbours baseline."""

_KNN_MAX_TRAIN = 20000  # training frames kept for the kNN baseline (evenly strided)
_BOOTSTRAP_DRAWS = 2000

_QUICK_TIMING_SAMPLES = 100
_TIMING_SAMPLES = 300


def group_label(demo: Demonstration, by: str) -> str:
    """The label of ``demo``'s held-out group under split ``by`` (the recording name by default)."""
    if by in ("subject", "task"):
        return str(getattr(demo, by)) or demo.name
    return demo.name


def score_mask(demo: Demonstration, score_all: bool = False) -> NDArray[np.bool_]:
    """The frames of ``demo`` that are scored, shape ``(n,)``: well conditioned, or all."""
    if score_all:
        return np.ones(len(demo), dtype=bool)
    return demo.well_conditioned()


def group_errors(
    pred: Sequence[NDArray[np.float64]],
    true: Sequence[NDArray[np.float64]],
    masks: Sequence[NDArray[np.bool_]],
    labels: Sequence[str],
) -> dict[str, list[float]]:
    """Error sums of scored frames per group:
    ``{label: [sum sq. error, sum abs. error, n, sum of signed errors]}`` [rad^2, rad, -, rad].

    Args:
        pred: Predicted psi per recording [rad], each shape ``(n_i,)``.
        true: Recorded psi per recording [rad], same shapes.
        masks: Scored frames per recording, same shapes.
        labels: Group label per recording.
    """
    out: dict[str, list[float]] = {}
    for p, y, m, lab in zip(pred, true, masks, labels, strict=True):
        e = np.asarray(angle_diff(np.asarray(p)[m], np.asarray(y)[m]), dtype=float)
        acc = out.setdefault(lab, [0.0, 0.0, 0.0, 0.0])
        acc[0] += float(np.sum(e * e))
        acc[1] += float(np.sum(np.abs(e)))
        acc[2] += float(e.size)
        acc[3] += float(np.sum(e))
    return out


def summarise_groups(per_run: Sequence[dict[str, list[float]]]) -> dict[str, Any]:
    """Pooled and per-group metrics of grouped error sums, one dict per run (all folds merged).

    Returns:
        ``rmse_pooled`` (RMSE over every scored frame, mean over runs) [rad],
        ``rmse_pooled_runs`` (that RMSE of each run, in run order) [rad], ``mae_pooled``,
        ``rmse_group_mean`` (mean over groups of the group RMSE), ``rmse_ci95`` (the 2.5 and
        97.5 percentiles of the pooled RMSE with groups resampled), ``rmse_offset_free`` (the
        pooled RMSE once each group's mean error is taken off: what is left when a constant
        per held-out person, task or recording is known; NaN for sums without the signed
        errors), ``groups`` (``{label: {"rmse", "mae", "n"}}``) and ``n_scored``.
    """
    labels = sorted(set().union(*[set(r) for r in per_run]))
    if not labels:
        return {}
    nan4 = [0.0, 0.0, 0.0, float("nan")]
    sums = np.array(
        [[(list(r[lab]) + [float("nan")])[:4] if lab in r else nan4 for lab in labels]
         for r in per_run]
    )  # fmt: skip
    mean = sums.mean(axis=0)  # (groups, 4): average over runs
    n = np.maximum(mean[:, 2], 1.0)
    rmse_g, mae_g = np.sqrt(mean[:, 0] / n), mean[:, 1] / n
    pooled = np.sqrt(sums[:, :, 0].sum(axis=1) / np.maximum(sums[:, :, 2].sum(axis=1), 1.0))
    rng = np.random.default_rng(0)
    draws = rng.integers(0, len(labels), size=(_BOOTSTRAP_DRAWS, len(labels)))
    boot = np.sqrt(mean[draws, 0].sum(axis=1) / np.maximum(mean[draws, 2].sum(axis=1), 1.0))
    n_run = np.maximum(sums[:, :, 2], 1.0)
    within = np.maximum(sums[:, :, 0] - sums[:, :, 3] ** 2 / n_run, 0.0)  # sse about the mean
    free = np.sqrt(within.sum(axis=1) / np.maximum(sums[:, :, 2].sum(axis=1), 1.0))
    return {
        "rmse_pooled": float(pooled.mean()),
        "rmse_pooled_runs": [float(v) for v in pooled],
        "rmse_offset_free": float(free.mean()),
        "mae_pooled": float(mean[:, 1].sum() / max(mean[:, 2].sum(), 1.0)),
        "rmse_group_mean": float(rmse_g.mean()),
        "rmse_ci95": [float(np.percentile(boot, 2.5)), float(np.percentile(boot, 97.5))],
        "groups": {
            lab: {"rmse": float(rmse_g[i]), "mae": float(mae_g[i]), "n": int(mean[i, 2])}
            for i, lab in enumerate(labels)
        },
        "n_scored": int(mean[:, 2].sum()),
    }


def _knn_predict(
    Xtr: NDArray[np.float64], ytr: NDArray[np.float64], Xte: NDArray[np.float64], k: int
) -> NDArray[np.float64]:
    from scipy.spatial import cKDTree

    if len(Xtr) > _KNN_MAX_TRAIN:
        step = int(np.ceil(len(Xtr) / _KNN_MAX_TRAIN))
        Xtr, ytr = Xtr[::step], ytr[::step]
    mu, sd = Xtr.mean(axis=0), Xtr.std(axis=0) + 1e-9
    k = int(min(k, len(Xtr)))
    _, idx = cKDTree((Xtr - mu) / sd).query((Xte - mu) / sd, k=k)
    idx = np.asarray(idx).reshape(len(Xte), k)
    nb = ytr[idx]
    return np.arctan2(np.sin(nb).mean(axis=1), np.cos(nb).mean(axis=1))


def baselines(
    demos: Sequence[Demonstration],
    folds: Sequence[Fold],
    *,
    by: str = "trajectory",
    score_all: bool = False,
    use_orientation: bool = True,
    knn_k: int = KNN_K,
    prior: bool = True,
    prior_frames: int = BASE_PRIOR_FRAMES,
) -> dict[str, dict[str, Any]]:
    """The predictors without learning, scored on every fold and frame like the models.

    Training statistics use the training recordings' scored frames only. The comfort prior
    (:class:`humanlike.datasets.ComfortPrior`, only where every recording has hand
    orientations) is fitted on each fold's training recordings, starting from the hand-chosen
    weights: its shipped defaults were fitted on ue_adl and would leak the held-out people.

    Returns:
        ``{"baseline_mean": ..., "baseline_task_mean": ..., "baseline_knn": ...}`` (the task
        mean only where every recording has a task), each with ``rmse_mean`` and ``rmse_std``
        over folds, ``folds`` (one RMSE [rad] per fold, in a list like the models' per-run
        lists) and the grouped metrics of :func:`summarise_groups`.
    """
    masks = [score_mask(d, score_all) for d in demos]
    psis = [d.target_psi() for d in demos]
    labels = [group_label(d, by) for d in demos]
    kinds = ["mean", "knn"]
    if all(d.task for d in demos):
        kinds.insert(1, "task_mean")
    if prior and use_orientation and all(d.has_orientation for d in demos):
        kinds.append("prior")
    feats: list[NDArray[np.float64]] = [d.features(use_orientation) for d in demos]
    fold_rmse: dict[str, list[float]] = {k: [] for k in kinds}
    grouped: dict[str, dict[str, list[float]]] = {k: {} for k in kinds}
    for fold in folds:
        ytr = np.concatenate([psis[i][masks[i]] for i in fold.train])
        c = circular_mean(ytr)
        task_mean = {}
        if "task_mean" in kinds:
            for t in {demos[i].task for i in fold.train}:
                task_mean[t] = circular_mean(
                    np.concatenate([psis[i][masks[i]] for i in fold.train if demos[i].task == t])
                )
        Xtr = np.concatenate([feats[i][masks[i]] for i in fold.train])
        true = [psis[i] for i in fold.test]
        tmask = [masks[i] for i in fold.test]
        tlab = [labels[i] for i in fold.test]
        for kind in kinds:
            if kind == "mean":
                pred = [np.full(len(psis[i]), c) for i in fold.test]
            elif kind == "task_mean":
                pred = [np.full(len(psis[i]), task_mean.get(demos[i].task, c)) for i in fold.test]
            elif kind == "prior":
                train = [demos[i] for i in fold.train]
                fitted = (  # the residual models' base where it is the same fit (remembered)
                    fit_base_prior(train)
                    if prior_frames == BASE_PRIOR_FRAMES
                    else ComfortPrior.hand_chosen().fit(train, max_frames=prior_frames)
                )
                pred = [fitted.predict_target(demos[i]) for i in fold.test]
            else:
                pred = [_knn_predict(Xtr, ytr, feats[i], knn_k) for i in fold.test]
            ge = group_errors(pred, true, tmask, tlab)
            for lab, v in ge.items():
                grouped[kind][lab] = v
            sse = sum(v[0] for v in ge.values())
            nn = sum(v[2] for v in ge.values())
            fold_rmse[kind].append(float(np.sqrt(sse / max(nn, 1.0))))
    out: dict[str, dict[str, Any]] = {}
    for kind in kinds:
        b = np.array(fold_rmse[kind])
        entry: dict[str, Any] = {
            "rmse_mean": float(b.mean()),
            "rmse_std": float(b.std()),
            "folds": [[v] for v in b.tolist()],
        }
        if kind == "knn":
            entry["k"] = knn_k
        entry.update(summarise_groups([grouped[kind]]))
        out[f"baseline_{kind}"] = entry
    return out


def make_jobs(
    models: Sequence[str],
    folds: Sequence[Fold],
    runs: int,
    *,
    quick: bool = False,
    config: dict[str, Any] | None = None,
    use_orientation: bool = True,
    by: str = "trajectory",
    score_all: bool = False,
    select: dict[str, Sequence[Any]] | None = None,
) -> list[dict[str, Any]]:
    """One job per (model, fold, seed ``s .. s + runs - 1``), the longest models first.

    ``s`` is ``config["seed"]`` (default 0): run ``r`` trains with seed ``s + r``, the seeds of
    the members of ``fit_swivel(..., seed=s, ensemble=runs)``.
    """
    jobs: list[dict[str, Any]] = []
    first_seed = int((config or {}).get("seed", 0))
    for m in models:
        for f, fold in enumerate(folds):
            for r in range(runs):
                cfg = dict(config or {})
                cfg["seed"] = first_seed + r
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
                        "by": by,
                        "score_all": score_all,
                        "select": dict(select) if select else None,
                        "timing_samples": _QUICK_TIMING_SAMPLES if quick else _TIMING_SAMPLES,
                    }
                )
    # longest jobs first keeps the workers busy until the end
    order = {"lstm": 0, "dcnn": 1, "cfnn": 2, "ffnn": 3}
    jobs.sort(key=lambda j: order[j["model"]])
    return jobs


def candidate_configs(select: dict[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Every combination of the ``select`` choices, e.g. ``{"head": ["angle", "sincos"]}``."""
    out: list[dict[str, Any]] = [{}]
    for key, values in select.items():
        if not values:
            raise InvalidInputError(f"Expected at least one value to select {key!r} from, got none")
        out = [dict(c, **{key: v}) for c in out for v in values]
    return out


def select_config(
    kind: str,
    train: Sequence[Demonstration],
    config: dict[str, Any],
    select: dict[str, Sequence[Any]],
    by: str,
    use_orientation: bool,
    inner_folds: int = 3,
) -> tuple[dict[str, Any], dict[str, float]]:
    """Nested model selection: pick the ``select`` choice best on folds of the training set.

    The training recordings are split by ``by`` (their subjects, tasks or recordings) into
    ``inner_folds`` groups (fewer where there are fewer); each candidate is trained on the
    others and scored on the held-out group's well-conditioned frames; the candidate with the
    lowest pooled RMSE wins. The outer fold's test recordings are never seen.

    Returns:
        The picked choice (``{key: value}``) and the inner pooled RMSE [rad] of every candidate
        (keyed by its description).
    """
    train = list(train)
    n_groups = len({group_label(d, by) for d in train}) if by != "trajectory" else len(train)
    k = min(inner_folds, n_groups)
    if k < 2:
        raise InvalidInputError(
            f"Expected at least 2 training {by} groups for nested selection, got {n_groups}"
        )
    folds = group_folds(train, by, k)
    scores: dict[str, float] = {}
    best: tuple[float, dict[str, Any]] = (np.inf, {})
    for cand in candidate_configs(select):
        cfg = make_config(kind, **dict(config, **cand))
        sums: dict[str, list[float]] = {}
        for fold in folds:
            model = train_swivel_model(kind, [train[i] for i in fold.train], cfg, use_orientation)
            held = [train[i] for i in fold.test]
            sums.update(
                group_errors(
                    [model.predict_demo(d) for d in held],
                    [d.psi() for d in held],
                    [score_mask(d) for d in held],
                    [f"{fold.name}/{d.name}" for d in held],
                )
            )
        sse = sum(v[0] for v in sums.values())
        n = sum(v[2] for v in sums.values())
        rmse = float(np.sqrt(sse / max(n, 1.0)))
        scores[", ".join(f"{k_}={v}" for k_, v in cand.items())] = rmse
        if rmse < best[0]:
            best = (rmse, cand)
    return best[1], scores


# ---------------------------------------------------------------------- worker side
def job_name(job: dict[str, Any]) -> str:
    """A job's identity, ``"dcnn/fold 2/run 0"``: its name in errors, and its seed."""
    return f"{job['model']}/fold {job['fold']}/run {job['run']}"


def _run_job(demos: list[Demonstration], job: dict[str, Any]) -> dict[str, Any]:
    """Train and test one job on ``demos`` (where it landed: any worker); plain data back."""
    warnings.filterwarnings("ignore", category=UserWarning)
    t0 = time.perf_counter()
    test = [demos[i] for i in job["test"]]
    train = [demos[i] for i in job["train"]]
    config = dict(job["config"])
    picked, inner = None, None
    if job.get("select"):
        picked, inner = select_config(
            job["model"], train, config, job["select"], job["by"], job["use_orientation"]
        )
        config.update(picked)
    cfg = make_config(job["model"], **config)
    shipped = job.get("base_prior")
    base = ComfortPrior.from_dict(shipped, where="the job's base prior") if shipped else None
    model = train_swivel_model(job["model"], train, cfg, job["use_orientation"], base=base)
    train_s = time.perf_counter() - t0
    preds = [model.predict_demo(d) for d in test]
    true = [d.psi() for d in test]
    masks = [score_mask(d, job["score_all"]) for d in test]
    p_all = np.concatenate([p[m] for p, m in zip(preds, masks, strict=True)])
    y_all = np.concatenate([y[m] for y, m in zip(true, masks, strict=True)])
    groups = group_errors(preds, true, masks, [group_label(d, job["by"]) for d in test])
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
    err = np.abs(np.asarray(angle_diff(p_all, y_all))) if len(p_all) else np.zeros(1)
    return {
        "model": job["model"],
        "fold": job["fold"],
        "run": job["run"],
        "rmse": angle_rmse(p_all, y_all) if len(p_all) else float("nan"),
        "mae": angle_mae(p_all, y_all) if len(p_all) else float("nan"),
        "max_error": float(err.max()),
        "predict_us_mean": float(times.mean() * 1e6),
        "predict_us_std": float(times.std() * 1e6),
        "predict_us_median": float(np.median(times) * 1e6),
        "train_s": train_s,
        "total_s": train_s + float(times.mean()) * len(X),
        "n_test": int(len(X)),
        "n_scored": int(len(p_all)),
        "groups": groups,
        "n_params": model.n_params,
        "epochs": model.train_info_.get("epochs"),
        "head": model.config.head,
        "psi_center": model.psi_center_,
        "picked": picked,
        "inner_rmse": inner,
        "preds": [p.tolist() for p in preds],  # run 0's for the plots, all for the ensemble
    }


CACHE_DIR = ".compare-cache"
"""Folder of :func:`run_comparison`'s finished fits, inside its output folder, while it runs."""


def demos_key(demos: Sequence[Demonstration]) -> str:
    """A digest of every recording's content, name, subject and task (what a job reads)."""
    h = hashlib.blake2b(digest_size=16)
    for d in demos:
        h.update(_digest(d).encode())
        h.update(json.dumps([d.name, d.subject, d.task]).encode())
    return h.hexdigest()


def job_key(job: dict[str, Any], data_key: str) -> str:
    """The cache name of a job: a digest of the job (model, fold indices, config, seed, ...),
    the data and the humanlike version.
    """
    text = json.dumps({"job": job, "data": data_key, "version": __version__}, sort_keys=True)
    return hashlib.blake2b(text.encode(), digest_size=16).hexdigest()


def _cached_record(path: Path, job: dict[str, Any]) -> dict[str, Any] | None:
    """The record a finished job left in ``path``, or None (absent, unreadable, another job)."""
    try:
        rec = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(rec, dict) or any(rec.get(k) != job[k] for k in ("model", "fold", "run")):
        return None
    return rec


def run_jobs(
    jobs: Sequence[dict[str, Any]],
    demos: list[Demonstration],
    n_jobs: int = 1,
    progress: bool = True,
    *,
    cache_dir: str | Path | None = None,
    backend: Backend | None = None,
) -> list[dict[str, Any]]:
    """Train and test every job of :func:`make_jobs` on ``demos``, in ``n_jobs`` processes.

    With ``cache_dir``, every finished job's record is written there (atomically, one JSON file
    named by :func:`job_key`) as soon as it comes back to this process, whichever backend ran
    it, and a job whose record is already there is not run again: an interrupted run resumes
    from the jobs it had finished. ``backend`` (default: a local pool of ``n_jobs`` processes,
    one torch thread each) says where the jobs run (:class:`humanlike.parallel.Backend`).

    Returns:
        One record per job (metrics, timings, run 0's held-out predictions), in the order of
        ``jobs`` (whatever order they finished in).

    Raises:
        humanlike.parallel.JobError: Jobs raised; the records of the others are in the cache.
        humanlike.parallel.SchedulerError: The Dask scheduler or its workers cannot be used.
    """
    from tqdm.auto import tqdm

    results: list[dict[str, Any] | None] = [None] * len(jobs)
    paths: list[Path | None] = [None] * len(jobs)
    todo = list(range(len(jobs)))
    if cache_dir is not None:
        folder = Path(cache_dir)
        folder.mkdir(exist_ok=True)
        data_key = demos_key(demos)
        paths = [folder / f"{job_key(j, data_key)}.json" for j in jobs]
        todo = []
        for i, (j, path) in enumerate(zip(jobs, paths, strict=True)):
            rec = _cached_record(path, j) if path is not None else None
            if rec is None:
                todo.append(i)
            else:
                results[i] = rec
        n_cached = len(jobs) - len(todo)
        if n_cached and progress:
            print(
                f"compare: resuming from {folder}: {n_cached} of {len(jobs)} fits done",
                file=sys.stderr,
            )

    bar = tqdm(total=len(jobs), initial=len(jobs) - len(todo), desc="compare", unit="fit",
               disable=not progress)  # fmt: skip

    def done(k: int, rec: dict[str, Any]) -> None:
        i = todo[k]
        path = paths[i]
        if path is not None:
            atomic_write_text(path, json.dumps(rec))
        results[i] = rec
        bar.update()

    backend = backend or Backend("local", workers=n_jobs)
    try:
        with backend.session() as live:
            bases = _base_priors([jobs[i] for i in todo], demos, live, progress)
            map_jobs(
                _run_job,
                [_with_base(jobs[i], bases) for i in todo],
                demos,
                backend=live,
                names=[job_name(jobs[i]) for i in todo],
                on_done=done,
            )
    finally:
        bar.close()
    return [r for r in results if r is not None]


def _needs_base(job: dict[str, Any]) -> bool:
    """Whether the job's model is a residual on the comfort prior of its training set."""
    if not job["use_orientation"] or (job.get("select") and "base" in job["select"]):
        return False
    try:
        cfg = make_config(job["model"], **job["config"])
    except HumanlikeError:  # the job itself raises it, named, when it runs
        return False
    return cfg.base in ("auto", "prior")


def _fit_base_job(demos: list[Demonstration], train: list[int]) -> dict[str, Any]:
    """:func:`fit_base_prior` of one training set, as plain data (where it landed)."""
    return fit_base_prior([demos[i] for i in train]).to_dict()


def _base_priors(
    jobs: list[dict[str, Any]], demos: list[Demonstration], backend: Backend, progress: bool
) -> dict[tuple[int, ...], dict[str, Any]]:
    """The comfort prior of every training set that residual jobs share, fitted once each.

    Before: each job fitted its own base prior (cached per process), so the workers of a pool
    or cluster fitted the same training set's prior once each. Now the priors are jobs of their
    own (``"prior/fold K"``), farmed out like the models, and sent with the model jobs; this
    process remembers them too (the baselines reuse them). A prior whose fit fails is left to
    its model jobs, which then fail with their own names.
    """
    from tqdm.auto import tqdm

    sets: dict[tuple[int, ...], str] = {}
    for j in jobs:
        key = tuple(int(i) for i in j["train"])
        if key not in sets and _needs_base(j):
            name = f"prior/fold {j['fold']}"
            sets[key] = name if name not in sets.values() else f"{name} (set {len(sets)})"
    out: dict[tuple[int, ...], dict[str, Any]] = {}
    for key in list(sets):
        known = cached_base_prior([demos[i] for i in key])
        if known is not None:
            out[key] = known.to_dict()
            del sets[key]
    if not sets:
        return out
    keys = list(sets)
    bar = tqdm(total=len(keys), desc="priors", unit="fit", disable=not progress)

    def done(k: int, content: dict[str, Any]) -> None:
        out[keys[k]] = content
        remember_base_prior([demos[i] for i in keys[k]], ComfortPrior.from_dict(content))
        bar.update()

    try:
        map_jobs(_fit_base_job, [list(k) for k in keys], demos, backend=backend,
                 names=[sets[k] for k in keys], on_done=done)  # fmt: skip
    except JobError:
        pass  # the model jobs of those folds fit (and fail) on their own
    finally:
        bar.close()
    return out


def _with_base(job: dict[str, Any], bases: dict[tuple[int, ...], dict[str, Any]]) -> dict[str, Any]:
    """The job with its training set's fitted base prior attached, where there is one (a model
    without a prior base ignores it).
    """
    base = bases.get(tuple(int(i) for i in job["train"]))
    return job if base is None else dict(job, base_prior=base)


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
        runs = sorted({r["run"] for r in rs})
        per_run: list[dict[str, list[float]]] = []
        for run in runs:
            merged: dict[str, list[float]] = {}
            for r in rs:
                if r["run"] == run:
                    merged.update(r.get("groups") or {})
            per_run.append(merged)
        out[m].update(summarise_groups(per_run))
    return out


def ensemble_of_runs(
    records: Sequence[dict[str, Any]],
    model: str,
    demos: Sequence[Demonstration],
    folds: Sequence[Fold],
    *,
    by: str,
    score_all: bool = False,
) -> dict[str, Any]:
    """Score each fold's runs of ``model`` as one ensemble: the circular mean of their psi.

    The runs differ only by their seed (same training data, so the same input statistics), as
    the members of ``fit_swivel(..., ensemble=runs)`` do, so this is the held-out error of that
    ensemble's mean prediction.

    Returns:
        :func:`summarise_groups` of the ensemble's errors (``rmse_pooled``, ``rmse_ci95``,
        ``groups``, ...) plus ``members`` (runs per fold); ``{}`` when a fold has fewer than two
        runs with predictions.
    """
    per_fold: list[list[dict[str, Any]]] = []
    for f in range(len(folds)):
        rs = [r for r in records if r["model"] == model and r["fold"] == f and r.get("preds")]
        if len(rs) < 2:
            return {}
        per_fold.append(sorted(rs, key=lambda r: r["run"]))
    merged: dict[str, list[float]] = {}
    for fold, rs in zip(folds, per_fold, strict=True):
        test = [demos[i] for i in fold.test]
        preds = [circular_stats([r["preds"][k] for r in rs])[0] for k in range(len(test))]
        errors = group_errors(
            preds,
            [d.psi() for d in test],
            [score_mask(d, score_all) for d in test],
            [group_label(d, by) for d in test],
        )
        for label, acc in errors.items():  # a group may span folds (K groups dealt into folds)
            tot = merged.setdefault(label, [0.0, 0.0, 0.0, 0.0])
            for j in range(4):
                tot[j] += acc[j]
    return {**summarise_groups([merged]), "members": len(per_fold[0])}


# ---------------------------------------------------------------------- driver
def _describe(data: Any, demos: list[Demonstration]) -> str:
    if data is None:
        return "embedded synthetic default data (humanlike.datasets.default_demonstrations(0))"
    if isinstance(data, (str, Path)):
        return str(data)
    if isinstance(data, Demonstration):
        return data.source or data.name
    if isinstance(data, Sequence) and all(isinstance(x, (str, Path)) for x in data):
        shown = ", ".join(str(x) for x in list(data)[:3])
        return shown + (" ..." if len(data) > 3 else "")
    return ", ".join(d.source or d.name for d in demos[:5]) + (" ..." if len(demos) > 5 else "")


def _check_test_inputs(
    train: Sequence[Demonstration], test: Sequence[Demonstration], use_orientation: bool | None
) -> None:
    """A test set must give the inputs the training set gives (6-D pose or 3-D position)."""
    if use_orientation is False:
        return
    tr6 = all(d.has_orientation for d in train)
    te6 = all(d.has_orientation for d in test)
    if tr6 and not te6:
        missing = [d.source_name for d in test if not d.has_orientation][:5]
        raise InvalidInputError(
            "Expected test recordings with hand orientations, as the training recordings have "
            f"(6-D pose inputs), got position-only recordings: {', '.join(missing)}. Pass "
            "use_orientation=False (--position-only) to compare on 3-D position inputs"
        )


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
    side: str | None = "right",
    forward: Any = None,
    config: dict[str, Any] | None = None,
    use_orientation: bool | None = None,
    plots: bool = True,
    split: str = "trajectory",
    test_data: Any = None,
    score_all: bool = False,
    select: dict[str, Sequence[Any]] | None = None,
    backend: str | Backend = "local",
    scheduler: Any = None,
) -> dict[str, Any]:
    """Compare swivel-angle models by leave-one-group-out and write a report.

    Args:
        data: Recording path(s), demonstration(s), or None for the embedded default data.
        models: Model kinds to compare (subset of ``dcnn, ffnn, cfnn, lstm``).
        runs: Seeds per (model, fold): ``config["seed"]`` (default 0) and the next
            ``runs - 1``. With more than one, each model's results also hold ``"ensemble"``,
            its runs scored as one ensemble (:func:`ensemble_of_runs`).
        folds: Number of folds: segments of a single recording (default 5), or groups of
            recordings, subjects or tasks (default: one per group).
        quick: Fewer epochs (:data:`QUICK_EPOCHS`), 1 run and shorter timing loops: a smoke
            run, not a result.
        out_dir: Folder for ``report.md``, ``results.json``, ``results.csv`` and the PNG plots.
            While the comparison runs, every finished fit is kept in its
            ``.compare-cache`` folder (:data:`CACHE_DIR`); after an interruption a rerun with
            the same arguments and ``out_dir`` resumes from those fits (a fit is recognised by
            a digest of its job, the data and the humanlike version), and the folder is removed
            once the report is written.
        n_jobs: Worker processes of the local pool or of a Dask ``LocalCluster`` (default: the
            number of CPU cores).
        progress: Show a tqdm progress bar.
        down: Gravity direction for files that need it.
        side: Arm side to read from files.
        forward: The subject's forward direction in single-arm files (arm CSV).
        config: Config overrides applied to every model (e.g. ``{"head": "sincos"}``).
        use_orientation: Force 6-D / 3-D inputs (default: 6-D when all recordings have
            orientations).
        plots: Write the PNG plots.
        split: ``"trajectory"``, ``"subject"`` or ``"task"``: what one fold leaves out.
        test_data: Recordings to test on (read like ``data``); then one fold trains on all of
            ``data`` and tests on these, and ``split`` only names the groups of the test set.
        score_all: Score every held-out frame, not only the well-conditioned ones.
        select: Nested model selection, e.g. ``{"head": ["angle", "sincos"],
            "max_epochs": [5, 15]}``: in every outer fold each combination is scored on inner
            folds of the training set only (:func:`select_config`) and the best one trained;
            the results say what each fold picked.
        backend: Where the fits run: ``"local"`` (a process pool), ``"dask"`` (a Dask cluster,
            see ``scheduler``), or a :class:`humanlike.parallel.Backend`. The results do not
            depend on it (each fit's seed comes from its model, fold and run, with one torch
            thread); ``results.json`` names it under ``backend``.
        scheduler: With ``backend="dask"``: a scheduler address (``tcp://host:8786``),
            ``"local"`` (the default: a ``LocalCluster`` of ``n_jobs`` worker processes on
            this machine) or a ``distributed.Client``.

    Returns:
        The content of ``results.json`` (see the module docstring and the report).

    Raises:
        InvalidInputError: Unknown models or split, ``runs < 1``, an impossible number of
            folds, a bad config option, an ``out_dir`` that cannot be written, or a test set
            whose inputs differ from the training set's (6-D / 3-D).
        MissingGroupKeyError: ``split`` is subject or task and some file names carry no such
            label.
        humanlike.parallel.SchedulerError: The Dask scheduler is unreachable or its workers
            cannot import this humanlike (before any fit).
        humanlike.parallel.JobError: Fits raised; it names them, and the finished fits stay in
            the cache for a rerun.
    """
    models = [m.strip().lower() for m in models]
    bad = [m for m in models if m not in MODEL_KINDS]
    if bad or not models:
        raise InvalidInputError(f"Expected models among {MODEL_KINDS}, got {list(models)}")
    if runs < 1:
        raise InvalidInputError(f"Expected runs >= 1, got {runs}")
    if split not in SPLITS:
        raise InvalidInputError(f"Expected split among {SPLITS}, got {split!r}")
    if not isinstance(backend, Backend):
        backend = Backend(str(backend), workers=n_jobs, scheduler=scheduler)
    elif scheduler is not None:
        raise InvalidInputError(
            f"Expected the scheduler inside the given Backend, got scheduler={scheduler!r} too"
        )
    t_start = time.perf_counter()
    demos = resolve_data(data, down=down, side=side, forward=forward)
    if test_data is not None:
        test = resolve_data(test_data, down=down, side=side, forward=forward)
        _check_test_inputs(demos, test, use_orientation)
        by = "subject" if split != "trajectory" or all(d.subject for d in test) else split
        fold_list = [
            Fold(
                _describe(test_data, test),
                list(range(len(demos))),
                list(range(len(demos), len(demos) + len(test))),
            )
        ]
        demos = demos + test
    else:
        by = split
        if len(demos) == 1 and split == "trajectory":
            demos = demos[0].split(int(folds or 5))
            folds = None
        fold_list = group_folds(demos, split, folds, name="folds")
    if quick:
        runs = 1
    if use_orientation is None:
        use_orientation = all(d.has_orientation for d in demos)
    jobs = make_jobs(
        models,
        fold_list,
        runs,
        quick=quick,
        config=config,
        use_orientation=use_orientation,
        by=by,
        score_all=score_all,
        select=select,
    )
    # every model's config with every selected choice, checked before any work: a bad option,
    # choice or combination (base='prior' on 3-D inputs) fails now, not in a worker
    choices = candidate_configs(select) if select else [{}]
    for job in {j["model"]: j for j in jobs}.values():
        for choice in choices:
            cfg = make_config(job["model"], **dict(job["config"], **choice))
            check_base_inputs(resolve_base(cfg, bool(use_orientation)), bool(use_orientation))
    out_dir = Path(out_dir)
    out_dir.absolute().parent.mkdir(parents=True, exist_ok=True)
    check_output_dir(out_dir, "out_dir")  # before the work: a bad folder fails now
    n_jobs = int(n_jobs or os.cpu_count() or 1)
    cache = out_dir / CACHE_DIR
    records = run_jobs(jobs, demos, n_jobs, progress, cache_dir=cache, backend=backend)
    out: dict[str, Any] = {
        "data": _describe(data, demos),
        "synthetic": data is None,
        "n_samples": int(sum(len(d) for d in demos)),
        "n_recordings": len(demos),
        "inputs": "6-D pose" if use_orientation else "3-D position",
        "runs": runs,
        "folds": len(fold_list),
        "fold_names": [f.name for f in fold_list],
        "split": split,
        "test_data": None if test_data is None else _describe(test_data, demos[-1:]),
        "group_by": by,
        "scored": "all frames" if score_all else "well-conditioned frames",
        "n_scored": int(
            sum(int(score_mask(demos[i], score_all).sum()) for f in fold_list for i in f.test)
        ),
        "n_test_frames": int(sum(len(demos[i]) for f in fold_list for i in f.test)),
        "version": __version__,
        "quick": bool(quick),
        "n_jobs": n_jobs,
        "backend": backend.describe(),
        "wall_s": time.perf_counter() - t_start,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"{platform.system()} {platform.release()}, Python {platform.python_version()}",
        "models": list(models),
    }
    out.update(aggregate(records, models, len(fold_list)))
    if runs > 1:
        for m in models:
            ens = ensemble_of_runs(records, m, demos, fold_list, by=by, score_all=score_all)
            if ens:
                out[m]["ensemble"] = ens
    if select:
        out["select"] = {k: list(v) for k, v in select.items()}
        for m in models:
            out[m]["picked"] = [
                {"fold": fold_list[r["fold"]].name, "run": r["run"], **(r["picked"] or {})}
                for r in sorted(records, key=lambda r: (r["fold"], r["run"]))
                if r["model"] == m
            ]
    out.update(
        baselines(
            demos,
            fold_list,
            by=by,
            score_all=score_all,
            use_orientation=bool(use_orientation),
            prior_frames=1000 if quick else BASE_PRIOR_FRAMES,
        )
    )
    out["paper_table_i"] = PAPER_TABLE_I
    write_report(out, records, demos, fold_list, out_dir, plots=plots)
    shutil.rmtree(cache, ignore_errors=True)  # the report holds it all now
    return out
