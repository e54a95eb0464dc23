"""The decoder comparison of ``humanlike eeg compare``: every decoder on every split, and transfer.

For one subject (the first in the folder unless chosen), on the runs of the protocol that the
folder holds (:func:`subject_runs`; the results name them):

1. the imagined left/right runs (4, 8, 12) are filtered, cut into 2 s windows every 0.5 s
   inside each trial and normalised (:func:`~humanlike.eeg.preprocessing.cut_windows`);
2. each decoder is fitted and tested on each split of :mod:`~humanlike.eeg.splits`
   (leave-one-run-out, grouped by trial, and the leaky random window split); every window is
   predicted once, by the fold that did not train on it, and the pooled predictions are scored
   (:mod:`~humanlike.eeg.metrics`) at the window and at the trial level;
3. transfer, leave-one-run-out over the imagined runs: a decoder trained on the executed runs
   (3, 7, 11) alone, and one that also uses the two imagined training runs, by fine-tuning the
   executed-run network (PyTorch decoders) or by pooling the runs (classical decoders).

The fits are independent jobs (:func:`humanlike.parallel.map_jobs`, ``jobs`` processes, one
thread each); every decoder is seeded by the configuration, so the numbers do not depend on
``jobs``. Nothing in a test fold is used for a choice: the epochs, sizes and regularisation
are fixed in advance (the modules' defaults), never picked on the test scores.
"""

from __future__ import annotations

import os
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from humanlike._checks import check_int, check_range
from humanlike.eeg.decoders import DECODERS, make_decoder
from humanlike.eeg.loader import EEGRun, find_runs, load_run, parse_name
from humanlike.eeg.metrics import bootstrap_intervals, confusion, scores, trial_probabilities
from humanlike.eeg.preprocessing import (
    BAND_HZ,
    STEP_S,
    WINDOW_S,
    Windows,
    cut_windows,
    preprocessing_sos,
)
from humanlike.eeg.runs import (
    EXECUTED_LEFT_RIGHT,
    IMAGINED_LEFT_RIGHT,
    MAINS_HZ,
    SFREQ,
    SUBJECT_RANGE,
)
from humanlike.eeg.splits import SPLITS, make_split
from humanlike.exceptions import InvalidInputError

__all__ = [
    "CompareConfig",
    "FOLDS",
    "FOLDED_SPLITS",
    "compare",
    "evaluate_split",
    "subject_runs",
    "TORCH_DECODERS",
]

TORCH_DECODERS = ("cnn_lstm", "eegnet")
FOLDED_SPLITS = ("grouped_by_trial", "random_windows")
"""The splits whose number of folds ``CompareConfig.folds`` sets."""
FOLDS = 5
"""Folds of :data:`FOLDED_SPLITS` where ``CompareConfig.folds`` is None."""


@dataclass
class CompareConfig:
    """Options of :func:`compare`.

    Raises:
        InvalidInputError: At construction (and again in :func:`compare`), for an unknown
            decoder or split name, ``folds`` that are not an integer >= 2 (or None), ``folds``
            given without a split of :data:`FOLDED_SPLITS` in ``splits``, ``epochs`` that are
            not an integer >= 1 (or None), ``epochs`` given without a PyTorch decoder
            (:data:`TORCH_DECODERS`) in ``decoders`` (both would be ignored), a ``seed`` that is
            not an integer >= 0, ``jobs`` or ``n_boot`` that are not an integer >= 1, a
            ``subject`` that is not an integer in 0..999 (or None), or ``imagined_runs`` /
            ``executed_runs`` that are not distinct runs of the imagined (4, 8, 12) / executed
            (3, 7, 11) left/right task, a ``window``, ``step`` or ``trial_seconds`` that is not
            a finite number > 0, or a ``band`` or ``notch`` the filters cannot be made of at
            160 Hz:
            ``Expected folds an integer >= 2, got 1``.
    """

    decoders: tuple[str, ...] = DECODERS
    splits: tuple[str, ...] = SPLITS
    folds: int | None = None  # folds of the grouped-by-trial and random splits (None: FOLDS)
    transfer: bool = True  # executed -> imagined transfer
    subject: int | None = None  # None: the first subject of the folder
    window: float = WINDOW_S  # [s]
    step: float = STEP_S  # [s]
    band: tuple[float, float] = BAND_HZ  # [Hz]
    notch: float | None = MAINS_HZ  # [Hz]
    epochs: int | None = None  # PyTorch decoders (None: 20, the paper's)
    seed: int = 0
    n_boot: int = 2000  # bootstrap draws of each interval
    trial_seconds: float = 4.1  # decision time of a trial decision [s] (ITR)
    imagined_runs: tuple[int, ...] = IMAGINED_LEFT_RIGHT
    executed_runs: tuple[int, ...] = EXECUTED_LEFT_RIGHT
    jobs: int = 1  # processes (humanlike.parallel's local pool); results do not depend on it
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.check()

    @property
    def n_folds(self) -> int:
        """The folds of :data:`FOLDED_SPLITS`: ``folds``, or :data:`FOLDS` where it is None."""
        return FOLDS if self.folds is None else self.folds

    def check(self) -> None:
        """Refuse the values :func:`compare` cannot use, before any file is read."""
        for d in self.decoders:
            if d not in DECODERS:
                raise InvalidInputError(f"Expected decoders from {DECODERS}, got {d!r}")
        for s in self.splits:
            if s not in SPLITS:
                raise InvalidInputError(f"Expected splits from {SPLITS}, got {s!r}")
        if self.folds is not None:
            check_int(self.folds, "folds", 2)
            _refuse_unused("folds", self.folds, "a split of", FOLDED_SPLITS, "splits", self.splits)
        if self.epochs is not None:
            check_int(self.epochs, "epochs", 1)
            _refuse_unused(
                "epochs",
                self.epochs,
                "a PyTorch decoder",
                TORCH_DECODERS,
                "decoders",
                self.decoders,
            )
        check_int(self.seed, "seed", 0)
        check_int(self.jobs, "jobs", 1)
        check_int(self.n_boot, "n_boot", 1)
        check_range(self.window, "window", 0.0, None, "[s]", lo_open=True)
        check_range(self.step, "step", 0.0, None, "[s]", lo_open=True)
        check_range(self.trial_seconds, "trial_seconds", 0.0, None, "[s]", lo_open=True)
        preprocessing_sos(SFREQ, self.band, self.notch)  # refuses a band or notch it cannot make
        if self.subject is not None:
            check_int(self.subject, "subject", *SUBJECT_RANGE)
        for name, runs, allowed, empty_ok in (
            ("imagined_runs", self.imagined_runs, IMAGINED_LEFT_RIGHT, False),
            ("executed_runs", self.executed_runs, EXECUTED_LEFT_RIGHT, True),
        ):
            runs = tuple(runs)
            if (
                (not runs and not empty_ok)
                or len(set(runs)) != len(runs)
                or any(r not in allowed for r in runs)
            ):
                raise InvalidInputError(
                    f"Expected {name} to be distinct runs from {allowed}, got {runs!r}"
                )


def _refuse_unused(name, value, what, needed, field_name, present) -> None:
    """Refuse option ``name`` given without any of ``needed`` in ``field_name``: it would be
    ignored (one message for the API and the CLI, whose option is ``--name``).
    """
    if not set(needed) & set(present):
        raise InvalidInputError(
            f"Expected {name} (--{name}) only with {what} {needed} in {field_name} "
            f"(--{field_name}), got {name} {value} with {field_name} {tuple(present)}; it would "
            "be ignored: leave it out"
        )


def _score_block(y, p1, trial, cfg: CompareConfig) -> dict:
    w = scores(y, p1, cfg.window)
    w_ci = bootstrap_intervals(y, p1, trial, cfg.window, cfg.n_boot, cfg.seed)
    ty, tp, tid = trial_probabilities(y, p1, trial)
    t = scores(ty, tp, cfg.trial_seconds)
    t_ci = bootstrap_intervals(ty, tp, tid, cfg.trial_seconds, cfg.n_boot, cfg.seed)
    return {
        "window": w,
        "window_ci": w_ci,
        "trial": t,
        "trial_ci": t_ci,
        "n_windows": int(len(y)),
        "n_trials": int(len(ty)),
        "confusion_window": confusion(y, p1 >= 0.5).tolist(),
        "confusion_trial": confusion(ty, tp >= 0.5).tolist(),
    }


def _fit_fold(name: str, windows: Windows, train, test, cfg: CompareConfig):
    dec = make_decoder(name, seed=cfg.seed, epochs=cfg.epochs)
    t0 = time.perf_counter()
    dec.fit(windows.X[train], windows.y[train])
    fit_s = time.perf_counter() - t0
    return dec.predict_proba(windows.X[test])[:, 1], fit_s


_MALLOC_SET = False


def _keep_freed_memory() -> None:
    """Ask glibc's malloc to keep freed memory for reuse in this (job) process.

    Training EEGNet allocates and frees activations of about 21 MB (32 windows x 8 filters x
    64 channels x 320 samples, float32) at every step. By default glibc serves such blocks by
    mmap and returns them at once, so each step page-faults them in anew: about a fifth of an
    EEGNet fit's CPU time was the kernel's (system time). With the mmap threshold at its
    maximum (32 MB) and trimming above 1 GB, they are reused from the heap; the numbers do not
    change. Linux with glibc only; elsewhere nothing is done.
    """
    global _MALLOC_SET
    if _MALLOC_SET:
        return
    _MALLOC_SET = True
    try:
        import ctypes

        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3  # glibc's malloc.h
        libc.mallopt(m_mmap_threshold, 32 * 2**20)
        libc.mallopt(m_trim_threshold, 2**30)
    except (OSError, AttributeError):  # not glibc
        pass


def _job(shared: tuple, job: tuple):
    """One unit of work: ``("fold", decoder, split, i)`` or ``("transfer", decoder)``."""
    imagined, executed, cfg = shared
    _keep_freed_memory()
    if job[0] == "fold":
        _, name, split, i = job
        f = make_split(split, imagined, cfg.n_folds, cfg.seed)[i]
        p, fit_s = _fit_fold(name, imagined, f.train, f.test, cfg)
        return p, fit_s
    return _transfer_predictions(job[1], imagined, executed, cfg)


_FIT_COST = {"eegnet": 1.0, "cnn_lstm": 1.0, "csp_lda": 0.15, "tangent_space": 0.1}
"""Rough CPU time of one decoder's fit per training window, relative to the CNN-LSTM's."""


def _job_cost(job: tuple, n_imagined: int, n_executed: int) -> float:
    """An estimate of a job's CPU time (windows trained on x the decoder's cost), to start
    the longest jobs first: the pool then does not end on one long job running alone. The
    results do not depend on the order (every fit is seeded by the configuration).
    """
    c = _FIT_COST.get(job[1], 1.0)
    if job[0] == "fold":
        return c * n_imagined * 0.8
    train = n_imagined * 2 / 3
    if job[1] in TORCH_DECODERS:  # pretrain once, fine-tune per imagined run
        return c * (n_executed + 3 * train)
    return c * (n_executed + 3 * (n_executed + train))


def _assemble(name: str, split: str, windows: Windows, parts: list, cfg: CompareConfig) -> dict:
    folds = make_split(split, windows, cfg.n_folds, cfg.seed)
    p1 = np.full(len(windows.y), np.nan)
    per_fold = []
    fit_s = 0.0
    for f, (p, s) in zip(folds, parts, strict=True):
        p1[f.test] = p
        fit_s += s
        per_fold.append(
            {"fold": f.name, "accuracy": float(np.mean((p >= 0.5) == windows.y[f.test]))}
        )
    out = _score_block(windows.y, p1, windows.trial, cfg)
    out.update(decoder=name, split=split, folds=per_fold, fit_seconds=fit_s)
    out["p1"] = p1.tolist()
    return out


def evaluate_split(name: str, windows: Windows, split: str, cfg: CompareConfig) -> dict:
    """Fit and test decoder ``name`` on every fold of ``split`` (in this process); pooled
    scores and per-fold accuracies.
    """
    folds = make_split(split, windows, cfg.n_folds, cfg.seed)
    parts = [_fit_fold(name, windows, f.train, f.test, cfg) for f in folds]
    return _assemble(name, split, windows, parts, cfg)


def _transfer_predictions(
    name: str, imagined: Windows, executed: Windows, cfg: CompareConfig
) -> dict:
    """Leave-one-imagined-run-out with executed-run training: executed only, and combined."""
    variants: dict[str, np.ndarray] = {
        "executed_only": np.full(len(imagined.y), np.nan),
        "executed_then_imagined": np.full(len(imagined.y), np.nan),
    }
    folds = make_split("leave_one_run_out", imagined)
    pre = None
    if name in TORCH_DECODERS:  # pretrain once: the executed runs hold no imagined test data
        pre = make_decoder(name, seed=cfg.seed, epochs=cfg.epochs).fit(executed.X, executed.y)
    per_fold: dict[str, list] = {k: [] for k in variants}
    base_all = (
        pre if pre is not None else make_decoder(name, seed=cfg.seed).fit(executed.X, executed.y)
    )
    for f in folds:
        if pre is not None:
            import copy

            tuned = copy.deepcopy(pre).fine_tune(  # type: ignore[attr-defined]
                imagined.X[f.train], imagined.y[f.train]
            )
        else:
            X = np.concatenate([executed.X, imagined.X[f.train]])
            y = np.concatenate([executed.y, imagined.y[f.train]])
            tuned = make_decoder(name, seed=cfg.seed).fit(X, y)
        for key, dec in (("executed_only", base_all), ("executed_then_imagined", tuned)):
            p = dec.predict_proba(imagined.X[f.test])[:, 1]
            variants[key][f.test] = p
            per_fold[key].append(
                {"fold": f.name, "accuracy": float(np.mean((p >= 0.5) == imagined.y[f.test]))}
            )
    return {
        "p1": variants,
        "folds": per_fold,
        "method": "pretrain + fine-tune" if pre is not None else "pooled training",
    }


def _transfer_blocks(name: str, imagined: Windows, pred: dict, cfg: CompareConfig) -> list[dict]:
    out = []
    for key, p1 in pred["p1"].items():
        block = _score_block(imagined.y, p1, imagined.trial, cfg)
        block.update(
            decoder=name,
            variant=key,
            method=pred["method"] if key != "executed_only" else "trained on executed runs only",
            folds=pred["folds"][key],
        )
        out.append(block)
    return out


def subject_runs(root, cfg: CompareConfig | None = None) -> tuple[int, list, list]:
    """The subject and the files :func:`compare` uses: ``(subject, imagined, executed)``.

    The subject is ``cfg.subject``, else the first of the folder; ``imagined`` are the files of
    its runs among ``cfg.imagined_runs`` that ``root`` holds, ``executed`` those among
    ``cfg.executed_runs`` (empty without the transfer). Only file names are read.

    Raises:
        EEGFileError: ``root`` is not a folder or holds no run (of the subject).
        InvalidInputError: Too few runs for the protocol: none of the imagined runs; one only
            while the leave-one-run-out split or the transfer (both leave one imagined run
            out) is asked for; no executed run while the transfer is. The message names the
            runs expected and found.
    """
    cfg = cfg or CompareConfig()
    cfg.check()
    subject = cfg.subject
    if subject is None:
        subject = parse_name(find_runs(root)[0])[0]
    files = {parse_name(f)[1]: f for f in find_runs(root, [subject])}
    held = sorted(files)
    imagined = [files[r] for r in sorted(cfg.imagined_runs) if r in files]
    executed = [files[r] for r in sorted(cfg.executed_runs) if r in files] if cfg.transfer else []
    got = [parse_name(f)[1] for f in imagined]
    who = f"subject S{subject:03d}"
    if not imagined:
        raise InvalidInputError(
            f"Expected imagined left/right runs from {tuple(cfg.imagined_runs)} of {who}, got "
            f"none (the folder holds its runs {held})"
        )
    need_two = ["the leave_one_run_out split"] if "leave_one_run_out" in cfg.splits else []
    need_two += ["the transfer"] if cfg.transfer else []
    if len(imagined) < 2 and need_two:
        raise InvalidInputError(
            f"Expected two or more imagined left/right runs from {tuple(cfg.imagined_runs)} of "
            f"{who} for {' and '.join(need_two)} (leaving one imagined run out), got runs "
            f"{got}; leave {'them' if len(need_two) > 1 else 'it'} out (splits without "
            f"leave_one_run_out, --splits; transfer=False, --no-transfer)"
        )
    if cfg.transfer and not executed:
        raise InvalidInputError(
            f"Expected one or more executed left/right runs from {tuple(cfg.executed_runs)} of "
            f"{who} for the transfer, got none (the folder holds its runs {held}); leave it "
            f"out (transfer=False, --no-transfer)"
        )
    return subject, imagined, executed


def compare(root, cfg: CompareConfig | None = None, progress: bool = False) -> dict:
    """Run the comparison on the EEGMMIDB folder ``root``; returns the results (JSON-ready).

    The subject's runs that ``root`` holds are used (:func:`subject_runs`): all three
    imagined runs are not needed, and ``results["data"]`` names those used.
    Runs on one core: PyTorch and the BLAS of NumPy are held to one thread.

    Raises:
        EEGFileError: A missing or bad recording (naming the file).
        InvalidInputError: The checks of :class:`CompareConfig`; too few runs for the splits
            and the transfer asked for (:func:`subject_runs`), before any recording is read.
    """
    cfg = cfg or CompareConfig()
    cfg.check()  # a field may have been changed since construction
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):  # one BLAS thread: the machine is small and shared
        return _compare(root, cfg, progress)


def _cpu_seconds() -> float:
    """CPU time of this process and of its finished child processes (the pool workers) [s]."""
    try:
        import resource

        me, kids = (
            resource.getrusage(resource.RUSAGE_SELF),
            resource.getrusage(resource.RUSAGE_CHILDREN),
        )
        return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    except ImportError:  # not POSIX: this process only
        return time.process_time()


def _compare(root, cfg: CompareConfig, progress: bool) -> dict:
    t_start = time.perf_counter()
    cpu_start = _cpu_seconds()
    load_start = os.getloadavg()
    subject, imagined_files, executed_files = subject_runs(root, cfg)
    imagined_runs: list[EEGRun] = [load_run(f) for f in imagined_files]
    imagined = cut_windows(imagined_runs, cfg.window, cfg.step, cfg.band, cfg.notch)
    executed = None
    if cfg.transfer:
        executed = cut_windows(
            [load_run(f) for f in executed_files], cfg.window, cfg.step, cfg.band, cfg.notch
        )
    jobs: list[tuple] = []
    for name in cfg.decoders:
        for split in cfg.splits:
            n = len(make_split(split, imagined, cfg.n_folds, cfg.seed))
            jobs += [("fold", name, split, i) for i in range(n)]
    if cfg.transfer and executed is not None:
        jobs += [("transfer", name) for name in cfg.decoders]
    jobs.sort(key=lambda j: -_job_cost(j, len(imagined.y), len(executed.y) if executed else 0))
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), desc="eeg compare", unit="job")

    def done(i: int, res) -> None:
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(" ".join(str(x) for x in jobs[i][1:3]))

    from humanlike.parallel import Backend, map_jobs

    outputs = map_jobs(
        _job,
        jobs,
        (imagined, executed, cfg),
        backend=Backend("local", workers=cfg.jobs, threads=1),
        names=["/".join(str(x) for x in j) for j in jobs],
        on_done=done,
    )
    if bar is not None:
        bar.close()
    by_job = dict(zip(jobs, outputs, strict=True))
    results = []
    for name in cfg.decoders:
        for split in cfg.splits:
            n = len(make_split(split, imagined, cfg.n_folds, cfg.seed))
            parts = [by_job[("fold", name, split, i)] for i in range(n)]
            results.append(_assemble(name, split, imagined, parts, cfg))
    transfer = []
    for name in cfg.decoders:
        if ("transfer", name) in by_job:
            transfer.extend(_transfer_blocks(name, imagined, by_job[("transfer", name)], cfg))
    config = asdict(cfg)
    # the folds used (None where no split of FOLDED_SPLITS ran)
    config["folds"] = cfg.n_folds if set(FOLDED_SPLITS) & set(cfg.splits) else None
    return {
        "config": config,
        "data": {
            "root": str(root),
            "subject": subject,
            "imagined_runs": sorted(set(imagined.run.tolist())),
            "executed_runs": sorted(set(executed.run.tolist())) if executed is not None else [],
            "n_trials": int(len(np.unique(imagined.trial))),
            "n_windows": int(len(imagined.y)),
            "window_samples": int(imagined.X.shape[2]),
            "files": [str(r.path) for r in imagined_runs],
            "trial": imagined.trial.tolist(),
            "y": imagined.y.tolist(),
        },
        "results": results,
        "transfer": transfer,
        "timing": {
            "wall_seconds": time.perf_counter() - t_start,
            "cpu_seconds": _cpu_seconds() - cpu_start,
            "cpu_scope": "this process and its workers",
            "load_average_start": list(load_start),
            "load_average_end": list(os.getloadavg()),
            "cpu_count": os.cpu_count(),
            "jobs": cfg.jobs,
        },
    }
