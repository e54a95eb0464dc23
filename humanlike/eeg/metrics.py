"""Scores of a binary decoder with 95 % intervals that respect the trials.

* accuracy, balanced accuracy, Cohen's kappa (agreement beyond chance: 0 chance, 1 perfect),
  ROC AUC of the probability of class 1, and the information transfer rate (Wolpaw et al.
  2002)::

      B = log2 N + P log2 P + (1 - P) log2((1 - P) / (N - 1))   [bits per decision]
      ITR = B x 60 / T                                          [bits/min]

  with N = 2 classes, P the accuracy (B = 0 at or below chance) and T the time one decision
  takes: the trial length (4.1 s in EEGMMIDB) for trial decisions, the window length for
  window decisions.
* **Intervals.** Windows of one trial are not independent, so every 95 % interval comes from a
  bootstrap over *trials* (all windows of a drawn trial go in together; 2000 draws, percentile
  interval). 45 trials are few: an accuracy of 0.70 on 45 trials has an interval about
  +-0.13 wide, so differences of a few points between decoders are not resolved.
* **Trial decisions.** A trial's probability is the mean over its windows; the trial-level
  accuracy counts each of the 45 trials once.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_int
from humanlike.exceptions import InvalidInputError

__all__ = [
    "itr_bits_per_min",
    "scores",
    "bootstrap_intervals",
    "trial_probabilities",
    "confusion",
    "METRICS",
]

METRICS = ("accuracy", "balanced_accuracy", "kappa", "auc", "itr_bits_per_min")


def itr_bits_per_min(accuracy: float, seconds: float, n_classes: int = 2) -> float:
    """Wolpaw information transfer rate [bits/min] of decisions taking ``seconds`` each."""
    if not seconds > 0:
        raise InvalidInputError(f"Expected a decision time > 0 [s], got {seconds}")
    n, p = n_classes, float(accuracy)
    if p <= 1.0 / n:
        return 0.0
    bits = math.log2(n) + p * math.log2(p)
    if p < 1.0:
        bits += (1 - p) * math.log2((1 - p) / (n - 1))
    return bits * 60.0 / seconds


def confusion(y: NDArray, pred: NDArray) -> NDArray[np.int64]:
    """2 x 2 confusion matrix, rows true class, columns predicted."""
    m = np.zeros((2, 2), dtype=np.int64)
    np.add.at(m, (np.asarray(y, dtype=int), np.asarray(pred, dtype=int)), 1)
    return m


def _auc(y: NDArray, p: NDArray) -> float:
    """ROC AUC by the Mann-Whitney statistic (ties count one half)."""
    from scipy.stats import rankdata

    n1 = int(np.sum(y == 1))
    n0 = y.size - n1
    if n1 == 0 or n0 == 0:
        return float("nan")
    ranks = rankdata(p)
    return float((ranks[y == 1].sum() - n1 * (n1 + 1) / 2) / (n1 * n0))


def _labels_and_probabilities(y: NDArray, p1: NDArray) -> tuple[NDArray, NDArray]:
    """``y`` as 0/1 labels and ``p1`` as probabilities in [0, 1], of one shape ``(n > 0,)``.

    Raises:
        InvalidInputError: Other shapes, labels other than 0 and 1 (a 2 was scored as a class
            of its own, 0.7 as 0), or probabilities outside [0, 1] or NaN (a NaN was a
            prediction of class 0).
    """
    ya, pp = np.asarray(y), np.asarray(p1, dtype=float)
    if ya.shape != pp.shape or ya.ndim != 1 or ya.size == 0:
        raise InvalidInputError(
            f"Expected labels and probabilities of the same shape (n,), got {ya.shape}, {pp.shape}"
        )
    if not np.all((ya == 0) | (ya == 1)):
        bad = ya[~((ya == 0) | (ya == 1))]
        raise InvalidInputError(f"Expected labels 0 and 1, got {bad[0].item()!r}")
    out = np.flatnonzero(~((pp >= 0.0) & (pp <= 1.0)))
    if out.size:
        raise InvalidInputError(
            f"Expected probabilities in [0, 1], got {pp[out[0]]} at index {out[0]}"
        )
    return ya.astype(int), pp


def scores(y: NDArray, p1: NDArray, seconds: float) -> dict[str, float]:
    """The metrics of :data:`METRICS` for labels ``y`` (0/1) and probabilities of class 1.

    Args:
        y: True classes ``(n,)``.
        p1: Probability of class 1 ``(n,)``.
        seconds: Time of one decision [s] (for the ITR).

    Raises:
        InvalidInputError: ``y`` and ``p1`` not of one shape ``(n > 0,)``, labels other than
            0 and 1, probabilities outside [0, 1] or NaN, or ``seconds`` not > 0.
    """
    yy, pp = _labels_and_probabilities(y, p1)
    pred = (pp >= 0.5).astype(int)
    acc = float(np.mean(pred == yy))
    recalls = [float(np.mean(pred[yy == c] == c)) for c in (0, 1) if np.any(yy == c)]
    bal = float(np.mean(recalls))
    pe = sum(float(np.mean(yy == c)) * float(np.mean(pred == c)) for c in (0, 1))
    kappa = (acc - pe) / (1 - pe) if pe < 1 else 0.0
    return {
        "accuracy": acc,
        "balanced_accuracy": bal,
        "kappa": float(kappa),
        "auc": _auc(yy, pp),
        "itr_bits_per_min": itr_bits_per_min(acc, seconds),
    }


def bootstrap_intervals(
    y: NDArray,
    p1: NDArray,
    groups: NDArray,
    seconds: float,
    n_boot: int = 2000,
    seed: int = 0,
) -> dict[str, tuple[float, float]]:
    """95 % percentile intervals of :func:`scores`, resampling whole ``groups`` (trials).

    A draw picks ``n_groups`` groups with replacement; a draw with one class only is skipped.
    The draws are scored at once: a group drawn ``k`` times weighs its windows by ``k``, which
    gives the scores of the resampled windows exactly (the ROC AUC as the weighted
    Mann-Whitney count over the (class 1, class 0) pairs, ties one half), without building
    each resample.

    Raises:
        InvalidInputError: The checks of :func:`scores`, ``groups`` of another shape, or an
            ``n_boot`` that is not an integer >= 1.
    """
    yy, pp = _labels_and_probabilities(y, p1)
    gg = np.asarray(groups)
    if gg.shape != yy.shape:
        raise InvalidInputError(
            f"Expected groups of the shape of the labels {yy.shape}, got {gg.shape}"
        )
    n_boot = check_int(n_boot, "n_boot", 1)
    uniq, inv = np.unique(gg, return_inverse=True)
    rng = np.random.default_rng(seed)
    counts = np.zeros((n_boot, uniq.size))
    for b in range(n_boot):  # one call per draw: the generator's stream of the loop it replaced
        counts[b] = np.bincount(rng.integers(0, uniq.size, uniq.size), minlength=uniq.size)
    w = counts[:, inv]  # (n_boot, n_windows): how often each window is in the draw
    pos, neg = yy == 1, yy == 0
    n1, n0 = w[:, pos].sum(axis=1), w[:, neg].sum(axis=1)
    keep = (n1 > 0) & (n0 > 0)
    w, n1, n0 = w[keep], n1[keep], n0[keep]
    n = n1 + n0
    pred = (pp >= 0.5).astype(int)
    hit = (pred == yy).astype(float)
    acc = (w @ hit) / n
    rec1 = (w[:, pos] @ hit[pos]) / n1
    rec0 = (w[:, neg] @ hit[neg]) / n0
    bal = (rec0 + rec1) / 2
    m1 = w @ (pred == 1).astype(float) / n
    pe = (n0 / n) * (1 - m1) + (n1 / n) * m1
    kappa = np.where(pe < 1, (acc - pe) / np.where(pe < 1, 1 - pe, 1.0), 0.0)
    a, b = pp[pos][:, None], pp[neg][None, :]
    pair = (a > b) + 0.5 * (a == b)  # (n_pos, n_neg)
    auc = np.einsum("ip,pq,iq->i", w[:, pos], pair, w[:, neg]) / (n1 * n0)
    itr = np.array([itr_bits_per_min(x, seconds) for x in acc])
    draws = {
        "accuracy": acc,
        "balanced_accuracy": bal,
        "kappa": kappa,
        "auc": auc,
        "itr_bits_per_min": itr,
    }
    return {
        m: (float(np.nanpercentile(v, 2.5)), float(np.nanpercentile(v, 97.5)))
        for m, v in draws.items()
    }


def _bootstrap_by_resampling(y, p1, groups, seconds, n_boot=2000, seed=0):
    """The resampling loop :func:`bootstrap_intervals` replaced (kept for its test)."""
    yy, pp, gg = np.asarray(y), np.asarray(p1), np.asarray(groups)
    uniq, inv = np.unique(gg, return_inverse=True)
    members = [np.flatnonzero(inv == i) for i in range(uniq.size)]
    rng = np.random.default_rng(seed)
    draws: dict[str, list[float]] = {m: [] for m in METRICS}
    for _ in range(n_boot):
        pick = rng.integers(0, uniq.size, uniq.size)
        idx = np.concatenate([members[i] for i in pick])
        if np.unique(yy[idx]).size < 2:
            continue
        s = scores(yy[idx], pp[idx], seconds)
        for m in METRICS:
            draws[m].append(s[m])
    return {
        m: (float(np.nanpercentile(v, 2.5)), float(np.nanpercentile(v, 97.5)))
        for m, v in draws.items()
    }


def trial_probabilities(
    y: NDArray, p1: NDArray, trial: NDArray
) -> tuple[NDArray[np.int64], NDArray[np.float64], NDArray[np.int64]]:
    """Per trial: ``(label, mean probability of class 1 over its windows, trial id)``.

    Raises:
        InvalidInputError: The checks of :func:`scores`, ``trial`` of another shape, or a
            trial whose windows have two labels (its first window's label was taken).
    """
    yy, pp = _labels_and_probabilities(y, p1)
    t = np.asarray(trial)
    if t.shape != yy.shape:
        raise InvalidInputError(
            f"Expected trial ids of the shape of the labels {yy.shape}, got {t.shape}"
        )
    ids = np.unique(t)
    lab = np.empty(ids.size, dtype=np.int64)
    for k, i in enumerate(ids):
        of = yy[t == i]
        if np.any(of != of[0]):
            raise InvalidInputError(f"Expected one label per trial, got both in trial {i.item()!r}")
        lab[k] = of[0]
    prob = np.array([float(np.mean(pp[t == i])) for i in ids])
    return lab, prob, ids
