"""Train/test splits of EEG windows: two honest ones and the leaky one, for showing the leak.

* :func:`leave_one_run_out`: test on one whole run, train on the others (3 folds for runs 4,
  8, 12). The honest split closest to use: a decoder is calibrated on earlier runs and used on
  a new one.
* :func:`grouped_by_trial`: k folds over trials, every window of a trial on the same side,
  classes balanced per fold. Runs are mixed, so it is a little optimistic against the run
  split (slow drifts within a run are shared).
* :func:`random_windows`: k folds over windows, ignoring the trial. Windows of one trial
  overlap (2 s windows every 0.5 s) and share the trial's state, so a test window has near
  copies in training: this split **leaks** and is reported only to show by how much.

Each split is a list of :class:`Fold` (indices into the :class:`~humanlike.eeg.preprocessing.
Windows`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_int
from humanlike.exceptions import InvalidInputError

__all__ = [
    "Fold",
    "SPLITS",
    "leave_one_run_out",
    "grouped_by_trial",
    "random_windows",
    "make_split",
]

SPLITS = ("leave_one_run_out", "grouped_by_trial", "random_windows")
"""Split names; the last one leaks."""


class Fold(NamedTuple):
    """One fold: ``train`` and ``test`` window indices and a ``name`` (e.g. ``run 4``)."""

    train: NDArray[np.int64]
    test: NDArray[np.int64]
    name: str


def leave_one_run_out(run: NDArray) -> list[Fold]:
    """One fold per run: its windows are the test set.

    Raises:
        InvalidInputError: Fewer than two runs.
    """
    r = np.asarray(run)
    runs = sorted(set(r.tolist()))
    if len(runs) < 2:
        raise InvalidInputError(f"Expected windows of at least 2 runs to leave one out, got {runs}")
    idx = np.arange(r.size)
    return [Fold(idx[r != k], idx[r == k], f"run {k}") for k in runs]


def grouped_by_trial(trial: NDArray, y: NDArray, k: int = 5, seed: int = 0) -> list[Fold]:
    """``k`` folds over trials (a trial's windows stay together), classes dealt out in turn.

    Raises:
        InvalidInputError: ``k`` not an integer >= 2 (one fold has nothing to train on),
            a ``seed`` not an integer >= 0, ``trial`` and ``y`` of other shapes, or fewer
            trials of a class than folds.
    """
    k = check_int(k, "k", 2)
    seed = check_int(seed, "seed", 0)
    t, lab = np.asarray(trial), np.asarray(y)
    if t.shape != lab.shape or t.ndim != 1:
        raise InvalidInputError(
            f"Expected trial ids and labels of one shape (n,), got {t.shape}, {lab.shape}"
        )
    rng = np.random.default_rng(seed)
    fold_of: dict[int, int] = {}
    for c in (0, 1):
        trials = np.unique(t[lab == c])
        if trials.size < k:
            raise InvalidInputError(
                f"Expected at least {k} trials of class {c} for {k} folds, got {trials.size}"
            )
        for i, tr in enumerate(rng.permutation(trials)):
            fold_of[int(tr)] = (i + (c * k) // 2) % k
    f = np.array([fold_of[int(x)] for x in t])
    idx = np.arange(t.size)
    return [Fold(idx[f != j], idx[f == j], f"trials {j + 1}/{k}") for j in range(k)]


def random_windows(n: int, k: int = 5, seed: int = 0) -> list[Fold]:
    """``k`` folds over shuffled windows, trials ignored (**leaks**, see the module doc).

    Raises:
        InvalidInputError: ``k`` not an integer >= 2, ``seed`` not one >= 0, or fewer than
            ``k`` windows.
    """
    k = check_int(k, "k", 2)
    seed = check_int(seed, "seed", 0)
    n = check_int(n, "n", 0)
    if n < k:
        raise InvalidInputError(f"Expected at least {k} windows for {k} folds, got {n}")
    perm = np.random.default_rng(seed).permutation(n)
    parts = np.array_split(perm, k)
    return [
        Fold(
            np.sort(np.concatenate(parts[:j] + parts[j + 1 :])),
            np.sort(parts[j]),
            f"windows {j + 1}/{k}",
        )
        for j in range(k)
    ]


def make_split(name: str, windows, k: int = 5, seed: int = 0) -> list[Fold]:
    """The split ``name`` (one of :data:`SPLITS`) of a :class:`Windows` set."""
    if name == "leave_one_run_out":
        return leave_one_run_out(windows.run)
    if name == "grouped_by_trial":
        return grouped_by_trial(windows.trial, windows.y, k, seed)
    if name == "random_windows":
        return random_windows(len(windows.y), k, seed)
    raise InvalidInputError(f"Expected a split in {SPLITS}, got {name!r}")
