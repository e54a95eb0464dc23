"""Uncertainty and personalisation of the swivel models: ensembles, calibration, adaptation.

* **Ensembles.** :func:`fit_members` trains ``n`` members that differ only by their seed (same
  data, so the same input normalisation); an ensemble predicts the circular mean of its members'
  psi and their circular spread ``s = sqrt(-2 ln R)`` [rad] (``R`` the mean resultant length,
  :func:`circular_stats`).
* **Calibration.** The spread of members trained on the same people says little about the error
  on a new person (whose own psi offset no member has seen), so the standard deviation the model
  reports is ``sigma = sqrt((a s)^2 + b^2)`` [rad] (:func:`calibrated_std`), with ``a`` and ``b``
  fitted on *out-of-fold* errors (:func:`fit_calibration`): the training recordings are split in
  groups (by subject where every recording has a subject label, else by recording,
  :func:`calibration_groups`), dealt into at most ``folds`` folds; for each fold an ensemble
  trained on the other folds predicts the held-out one's well-conditioned frames.
* **Adaptation.** :func:`adaptation_frames` picks the first ``seconds`` of a new person's motion
  (well-conditioned frames, at most ``rate`` Hz); :func:`shift_output` adds a constant psi offset
  to a network exactly (a rotation of its ``(sin, cos)`` output, or a bias shift of the angle
  head); :func:`finetune` trains a copy of a network briefly on them, pulled toward its original
  weights. :meth:`humanlike.learning.SwivelModel.adapt` puts them together.
"""

from __future__ import annotations

import copy
import math
import os
from collections.abc import Callable, Iterable, Sequence
from typing import Any, NamedTuple

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from humanlike.datasets import Demonstration
from humanlike.exceptions import InvalidInputError
from humanlike.swivel.angles import angle_diff

__all__ = [
    "ADAPT_METHODS",
    "CALIBRATION_METHODS",
    "AdaptationBlock",
    "adaptation_frames",
    "calibrated_std",
    "calibration_groups",
    "circular_stats",
    "coverage",
    "finetune",
    "fit_calibration",
    "fit_members",
    "out_of_fold",
    "shift_output",
    "uncertainty_info",
]

ADAPT_METHODS = ("offset", "finetune", "offset+finetune")
CALIBRATION_METHODS = ("coverage", "ml")
_OUTPUT_LAYERS = {"dcnn": ("fc",), "ffnn": ("out",), "cfnn": ("out", "direct"), "lstm": ("out",)}


# ---------------------------------------------------------------------- circular statistics
def circular_stats(P: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Circular mean and circular spread of member predictions.

    Args:
        P: Angles [rad], shape ``(M, n)`` (``M`` members, ``n`` samples).

    Returns:
        ``(mean, spread)``, each shape ``(n,)`` [rad]: ``atan2(sum sin, sum cos)`` and
        ``sqrt(-2 ln R)`` with ``R = |sum exp(i P)| / M`` (0 for one member, inf for members
        that cancel exactly).
    """
    A = np.asarray(P, dtype=np.float64)
    s, c = np.sin(A).sum(axis=0), np.cos(A).sum(axis=0)
    if A.shape[0] == 1:  # exactly 0 (hypot(sin, cos) is 1 only to rounding)
        return np.arctan2(s, c), np.zeros(A.shape[1:])
    r = np.clip(np.hypot(s, c) / A.shape[0], 0.0, 1.0)
    with np.errstate(divide="ignore"):
        spread = np.sqrt(-2.0 * np.log(r))
    return np.arctan2(s, c), spread


def calibrated_std(spread: ArrayLike, a: float, b: float) -> NDArray[np.float64]:
    """``sqrt((a spread)^2 + b^2)`` [rad], the shape of ``spread``."""
    s = np.asarray(spread, dtype=np.float64)
    if a == 0.0:  # the constant b, also where members cancel exactly (spread inf)
        return np.full(s.shape, abs(b))
    return np.sqrt((a * s) ** 2 + b * b)


def coverage(errors: ArrayLike, std: ArrayLike, k: float = 1.0) -> float:
    """Fraction of ``|errors| <= k std`` (Gaussian: 0.683 for k = 1, 0.954 for k = 2)."""
    e, s = np.abs(np.asarray(errors, float)), np.asarray(std, float)
    return float(np.mean(e <= k * s)) if e.size else math.nan


def _nll(e2: NDArray[np.float64], var: NDArray[np.float64]) -> float:
    return float(0.5 * np.sum(np.log(var) + e2 / var))


def fit_calibration(
    errors: ArrayLike,
    spreads: ArrayLike,
    *,
    a: float | None = None,
    method: str = "coverage",
) -> tuple[float, float]:
    """``(a, b)`` of ``sigma^2 = (a s)^2 + b^2`` fitted on held-out errors.

    Args:
        errors: Wrapped held-out errors [rad], shape ``(n,)``.
        spreads: The ensemble spread ``s`` [rad] of each error, shape ``(n,)`` (zeros for a
            single model: then only ``b`` is fitted, ``a = 1``).
        a: Keep this ``a`` and fit ``b`` only (used after an adaptation, whose few held-out
            errors cannot tell ``a`` from ``b``).
        method: ``"coverage"``: the fractions of ``|e| <= sigma`` and ``|e| <= 2 sigma`` as close
            as possible (least squares) to the Gaussian 0.683 and 0.954; ``"ml"``: Gaussian
            maximum likelihood (``sigma`` near the RMS error: too wide at 1 sigma when the
            errors are heavy-tailed, as they are across people).

    Returns:
        ``(a, b)``, both ``>= 0``; ``a`` [-] scales the spread, ``b`` [rad] is the floor. The
        ratio ``r = a / b`` is searched on a grid (and ``b = 0``); for each ratio the scale is
        closed-form (``ml``) or searched over the error quantiles (``coverage``).

    Raises:
        InvalidInputError: No errors, shapes that differ, non-finite values, or an unknown
            method.
    """
    if method not in CALIBRATION_METHODS:
        raise InvalidInputError(f"Expected method in {CALIBRATION_METHODS}, got {method!r}")
    e = np.asarray(errors, dtype=np.float64).ravel()
    s = np.asarray(spreads, dtype=np.float64).ravel()
    if e.size == 0 or e.shape != s.shape:
        raise InvalidInputError(
            f"Expected errors and spreads of one non-empty shape, got {e.shape} and {s.shape}"
        )
    if not (np.all(np.isfinite(e)) and np.all(np.isfinite(s))):
        raise InvalidInputError("Expected finite errors and spreads, got NaN/inf")
    e2 = np.maximum(e * e, 1e-18)
    s2 = s * s
    ratios: list[tuple[float | None, float]] = []  # (fixed a or None, ratio r = a / b)
    if a is not None:
        ratios.append((float(a), math.nan))
    elif not np.any(s2 > 0.0):
        ratios.append((1.0, math.nan))
    else:
        scale = 1.0 / max(float(np.median(s[s > 0])), 1e-9)
        grid = np.concatenate([[0.0], scale * np.logspace(-3, 3, 121)])
        ratios += [(None, float(r)) for r in grid]
        if np.all(s2 > 0.0):
            ratios.append((None, math.inf))  # b = 0: sigma = a s
    fit = _fit_coverage if method == "coverage" else _fit_ml
    best = (math.inf, 1.0, 0.0)
    for a_fix, r in ratios:
        cand = fit(e2, s2, a_fix, r)
        if cand[0] < best[0]:
            best = cand
    return float(best[1]), float(best[2])


def _unit_var(s2, a_fix, r, b):
    """``sigma^2`` for a fixed ``a`` and floor ``b``, or ``u`` with ``sigma^2 = b^2 u``."""
    if a_fix is not None:
        return a_fix * a_fix * s2 + b * b
    if math.isinf(r):
        return s2
    return 1.0 + r * r * s2


def _fit_ml(e2, s2, a_fix, r):
    """(score, a, b) of the best Gaussian likelihood for one ratio (or one fixed a)."""
    tiny = 1e-12
    if a_fix is not None:
        # NLL(b) is smooth in log b: golden-section search on [1e-6, 10] rad
        lo, hi = math.log(1e-6), math.log(10.0)
        g = (math.sqrt(5.0) - 1.0) / 2.0

        def f(lb: float) -> float:
            return _nll(e2, _unit_var(s2, a_fix, None, math.exp(lb)) + tiny)

        x1, x2 = hi - g * (hi - lo), lo + g * (hi - lo)
        f1, f2 = f(x1), f(x2)
        for _ in range(80):
            if f1 < f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - g * (hi - lo)
                f1 = f(x1)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + g * (hi - lo)
                f2 = f(x2)
        b = math.exp(0.5 * (lo + hi))
        return f(math.log(b)), a_fix, b
    u = _unit_var(s2, None, r, 0.0)
    k2 = float(np.mean(e2 / u))
    nll = _nll(e2, k2 * u + tiny)
    if math.isinf(r):
        return nll, math.sqrt(k2), 0.0
    return nll, r * math.sqrt(k2), math.sqrt(k2)


_TARGETS = (0.6827, 0.9545)


def _fit_coverage(e2, s2, a_fix, r):
    """(score, a, b): coverage at 1 and 2 sigma closest to the Gaussian, for one ratio."""
    ae = np.sqrt(e2)
    if a_fix is not None:
        cands = np.quantile(ae, np.linspace(0.02, 0.995, 300))
        best = (math.inf, a_fix, 0.0)
        for b in cands:
            sig = np.sqrt(_unit_var(s2, a_fix, None, float(b)))
            c1, c2 = np.mean(ae <= sig), np.mean(ae <= 2.0 * sig)
            sc = (c1 - _TARGETS[0]) ** 2 + (c2 - _TARGETS[1]) ** 2
            if sc < best[0]:
                best = (float(sc), a_fix, float(b))
        return best
    z = np.sort(ae / np.sqrt(_unit_var(s2, None, r, 0.0)))
    n = z.size
    ks = np.quantile(z, np.linspace(0.3, 0.9, 241))  # candidate scales (1-sigma quantiles)
    c1 = np.searchsorted(z, ks, side="right") / n
    c2 = np.searchsorted(z, 2.0 * ks, side="right") / n
    sc = (c1 - _TARGETS[0]) ** 2 + (c2 - _TARGETS[1]) ** 2
    i = int(np.argmin(sc))
    k = float(ks[i])
    if math.isinf(r):
        return float(sc[i]), k, 0.0
    return float(sc[i]), r * k, k


# ---------------------------------------------------------------------- ensembles
def calibration_groups(demos: Sequence[Demonstration]) -> tuple[list[str], str]:
    """Group label of every recording for out-of-fold calibration, and what it groups by.

    Returns:
        ``(labels, by)``: the subjects and ``"subject"`` when every recording has a subject
        label and there are at least two subjects; else one group per recording and
        ``"recording"``.
    """
    subjects = [d.subject for d in demos]
    if all(subjects) and len(set(subjects)) >= 2:
        return subjects, "subject"
    return [f"{i}:{d.name}" for i, d in enumerate(demos)], "recording"


def _member_predictions(members: Sequence[Any], demo: Demonstration) -> NDArray[np.float64]:
    """``(M, n)`` geometric psi of every member on a demonstration (``predict_demo``)."""
    return np.stack([np.asarray(m.predict_demo(demo)) for m in members])


def out_of_fold(
    train: Callable[[list[Demonstration], int], Any],
    demos: Sequence[Demonstration],
    n_members: int,
    *,
    seed: int = 0,
    folds: int = 5,
) -> tuple[NDArray[np.float64], NDArray[np.float64], dict[str, Any]]:
    """Out-of-fold errors and spreads of ensembles trained like ``train`` (see the module doc).

    Args:
        train: ``train(demos, seed) -> SwivelModel``, one member.
        demos: Training demonstrations.
        n_members: Members ``M`` of each fold's ensemble (seeds ``seed .. seed + M - 1``).
        seed: Seed of the first member.
        folds: Most folds; the groups of :func:`calibration_groups` are dealt into
            ``min(folds, n_groups)`` folds in sorted order.

    Returns:
        ``(errors, spreads, info)``: wrapped errors [rad] of the fold ensembles' circular mean
        and their spread [rad] on every well-conditioned frame of the held-out recordings,
        shape ``(n,)`` each, and ``{"by", "n_folds"}``.

    Raises:
        InvalidInputError: ``folds < 2``, or fewer than two groups, or no well-conditioned
            held-out frame.
    """
    if int(folds) < 2:
        raise InvalidInputError(f"Expected at least 2 calibration folds, got {folds}")
    demos = list(demos)
    labels, by = calibration_groups(demos)
    groups = sorted(set(labels))
    if len(groups) < 2:
        raise InvalidInputError(
            f"Expected at least 2 recordings or subjects to calibrate the standard deviation "
            f"on (out of fold), got {len(groups)}"
        )
    k = min(int(folds), len(groups))
    fold_of = {g: i % k for i, g in enumerate(groups)}
    errs, spreads = [], []
    for f in range(k):
        tr = [d for d, g in zip(demos, labels, strict=True) if fold_of[g] != f]
        te = [d for d, g in zip(demos, labels, strict=True) if fold_of[g] == f]
        fold_members = [train(tr, seed + j) for j in range(n_members)]
        for d in te:
            wc = d.well_conditioned()
            if not wc.any():
                continue
            mu, sp = circular_stats(_member_predictions(fold_members, d)[:, wc])
            errs.append(np.asarray(angle_diff(mu, d.psi()[wc])))
            spreads.append(sp)
    if not errs:
        raise InvalidInputError(
            "Expected well-conditioned frames in the held-out recordings to calibrate on, got none"
        )
    e, s = np.concatenate(errs), np.concatenate(spreads)
    return e, np.where(np.isfinite(s), s, np.pi), {"by": by, "n_folds": k}


def uncertainty_info(
    errors: NDArray[np.float64],
    spreads: NDArray[np.float64],
    *,
    a: float | None = None,
    method: str = "coverage",
    **extra: Any,
) -> dict[str, Any]:
    """The ``uncertainty_`` dict of a model calibrated on these held-out errors.

    ``a``, ``b`` from :func:`fit_calibration`, then ``method``, ``n_frames``, the held-out
    ``rmse`` [rad], ``median_spread`` [rad], ``coverage_1sd``, ``coverage_2sd`` (on the same
    errors, so in-sample for the two parameters) and ``extra``.
    """
    a_, b_ = fit_calibration(errors, spreads, a=a, method=method)
    sig = calibrated_std(spreads, a_, b_)
    return {
        "a": a_,
        "b": b_,
        "method": method,
        **extra,
        "n_frames": int(errors.size),
        "rmse": float(np.sqrt(np.mean(errors**2))),
        "median_spread": float(np.median(spreads)),
        "coverage_1sd": coverage(errors, sig, 1.0),
        "coverage_2sd": coverage(errors, sig, 2.0),
    }


def fit_members(
    train: Callable[[list[Demonstration], int], Any],
    demos: Sequence[Demonstration],
    n_members: int,
    *,
    seed: int = 0,
    calibrate: bool = True,
    folds: int = 5,
    method: str = "coverage",
) -> tuple[list[Any], dict[str, Any] | None]:
    """Train an ensemble's members and, optionally, calibrate its standard deviation.

    Args:
        train: ``train(demos, seed) -> SwivelModel``, one member.
        demos: Training demonstrations.
        n_members: Members ``M >= 1``; member ``k`` is trained with seed ``seed + k``.
        seed: Seed of the first member.
        calibrate: Fit ``(a, b)`` of :func:`calibrated_std` on out-of-fold errors
            (:func:`out_of_fold`: ``min(folds, n_groups)`` more ensembles of ``M`` members).
        folds: Most folds of the calibration.
        method: Calibration method of :func:`fit_calibration`.

    Returns:
        ``(members, uncertainty)``: the ``M`` trained models and None (``calibrate=False``) or
        the dict of :func:`uncertainty_info` (``source`` ``"out-of-fold"``, ``by``,
        ``n_folds``).

    Raises:
        InvalidInputError: ``n_members < 1``, or the errors of :func:`out_of_fold`.
    """
    n_members = int(n_members)
    if n_members < 1:
        raise InvalidInputError(f"Expected an ensemble of at least 1 member, got {n_members}")
    if method not in CALIBRATION_METHODS:
        raise InvalidInputError(f"Expected method in {CALIBRATION_METHODS}, got {method!r}")
    demos = list(demos)
    members = [train(demos, seed + k) for k in range(n_members)]
    if not calibrate:
        return members, None
    e, s, where = out_of_fold(train, demos, n_members, seed=seed, folds=folds)
    if n_members == 1:  # no spread to scale: the std is the floor b alone (a = 0 stored)
        s = np.zeros_like(s)
        return members, uncertainty_info(e, s, a=0.0, method=method, source="out-of-fold", **where)
    return members, uncertainty_info(e, s, method=method, source="out-of-fold", **where)


# ---------------------------------------------------------------------- adaptation
class AdaptationBlock(NamedTuple):
    """The frames of one recording used for an adaptation.

    Attributes:
        demo: The recording.
        n_window: Frames ``0 .. n_window - 1`` lie in the first ``seconds`` of motion.
        idx: The adaptation frames (well-conditioned, at most ``rate`` Hz), shape ``(k,)``,
            indices below ``n_window``.
    """

    demo: Demonstration
    n_window: int
    idx: NDArray[np.int64]


def _frame_interval(d: Demonstration) -> float:
    return float(np.median(np.diff(d.t)))


def adaptation_frames(
    demos: Demonstration | Sequence[Demonstration],
    *,
    seconds: float = 30.0,
    min_seconds: float = 3.0,
    rate: float = 25.0,
) -> tuple[list[AdaptationBlock], dict[str, Any]]:
    """The first ``seconds`` of motion of ``demos`` (in the order given), for an adaptation.

    A recording's motion time is its frame count times its median frame interval; recordings
    are taken whole until the budget is spent, the last one cut. Of those frames, the
    well-conditioned ones (:meth:`~humanlike.datasets.Demonstration.well_conditioned`) are used,
    every ``round(1 / (rate dt))``-th.

    Args:
        demos: One demonstration or several (the new person's motion).
        seconds: Motion budget [s], ``> 0``.
        min_seconds: Least well-conditioned motion [s] inside the budget.
        rate: Highest frame rate of the frames used [Hz] (consecutive 100 Hz frames are nearly
            identical).

    Returns:
        ``(blocks, info)``: one :class:`AdaptationBlock` per recording that contributes frames,
        and a dict (``seconds_used``, ``well_conditioned_seconds``, ``n_frames``, ``recordings``).

    Raises:
        InvalidInputError: Not demonstrations, a bad budget, or fewer than ``min_seconds`` of
            well-conditioned motion.
    """
    if isinstance(demos, Demonstration):
        demos = [demos]
    if isinstance(demos, (str, bytes, os.PathLike)) or not isinstance(demos, Iterable):
        raise InvalidInputError(
            "Expected one or more Demonstration objects to adapt to (read files with "
            f"humanlike.datasets.load_demonstrations), got {type(demos).__name__}"
        )
    demos = list(demos)
    if not demos or not all(isinstance(d, Demonstration) for d in demos):
        raise InvalidInputError(
            "Expected one or more Demonstration objects to adapt to, got "
            f"{[type(d).__name__ for d in demos] or 'none'}"
        )
    for name, v in (("seconds", seconds), ("rate", rate)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise InvalidInputError(f"Expected {name} > 0, got {v!r}")
    if not (isinstance(min_seconds, (int, float)) and math.isfinite(min_seconds)):
        raise InvalidInputError(f"Expected min_seconds >= 0, got {min_seconds!r}")
    blocks: list[AdaptationBlock] = []
    left, used, wc_s, n_seen, n_wc, n_rec = float(seconds), 0.0, 0.0, 0, 0, 0
    for d in demos:
        if left <= 1e-9:
            break
        dt = _frame_interval(d)
        n_win = min(len(d), int(math.floor(left / dt + 1e-9)))
        if n_win < 1:
            break
        n_rec += 1
        left -= n_win * dt
        used += n_win * dt
        n_seen += n_win
        wc = d.well_conditioned()[:n_win]
        wc_s += float(wc.sum()) * dt
        n_wc += int(wc.sum())
        step = max(1, int(round(1.0 / (rate * dt))))
        idx = np.arange(0, n_win, step)
        idx = idx[wc[idx]]
        if idx.size:
            blocks.append(AdaptationBlock(d, n_win, idx.astype(np.int64)))
    if wc_s < min_seconds or not blocks:
        raise InvalidInputError(
            f"Expected at least {min_seconds:g} s of well-conditioned motion to adapt to, got "
            f"{wc_s:.2f} s ({n_wc} well-conditioned of {n_seen} frames in the first {used:.2f} s "
            f"of {n_rec} recording(s))"
        )
    info = {
        "seconds": float(seconds),
        "seconds_used": used,
        "well_conditioned_seconds": wc_s,
        "n_frames": int(sum(b.idx.size for b in blocks)),
        "recordings": [b.demo.name for b in blocks],
    }
    return blocks, info


def _output_layers(module: torch.nn.Module, kind: str) -> list[torch.nn.Linear]:
    return [getattr(module, n) for n in _OUTPUT_LAYERS[kind]]


@torch.no_grad()
def shift_output(module: torch.nn.Module, kind: str, head: str, delta: float) -> None:
    """Add ``delta`` [rad] to every psi the network predicts (in place, exact).

    ``head="sincos"``: the output layer(s) are rotated, ``(sin, cos)(psi) -> (sin, cos)(psi +
    delta)``; ``head="angle"``: ``delta`` is added to the output bias.
    """
    layers = _output_layers(module, kind)
    if head == "angle":
        layers[0].bias.add_(delta)
        return
    c, s = math.cos(delta), math.sin(delta)
    rot = torch.tensor([[c, s], [-s, c]], dtype=layers[0].weight.dtype)
    for lin in layers:
        lin.weight.copy_(rot @ lin.weight)
        if lin.bias is not None:
            lin.bias.copy_(rot @ lin.bias)


def finetune(
    module: torch.nn.Module,
    kind: str,
    inputs: NDArray[np.float64],
    targets: NDArray[np.float64],
    head: str,
    *,
    epochs: int = 30,
    lr: float = 1e-3,
    anchor: float = 0.0,
    layers: str = "all",
    batch_size: int = 50,
    seed: int = 0,
) -> torch.nn.Module:
    """A copy of ``module`` trained briefly on adaptation data (the original is not changed).

    The copy stays in eval mode (BatchNorm statistics and dropout fixed, as at prediction), and
    Adam minimises the head's loss plus ``anchor * sum ||w - w_0||^2`` over the trained weights
    (a pull toward the original network ``w_0``).

    Args:
        module: The network (eval mode).
        kind: Its kind (``"dcnn"``, ``"ffnn"``, ``"cfnn"``, ``"lstm"``).
        inputs: Network inputs (:func:`humanlike.learning.inputs.network_input`), ``(n, ...)``.
        targets: ``(n, 2)`` ``(sin psi, cos psi)`` for ``head="sincos"``, ``(n, 1)`` wrapped
            offsets from ``psi_center`` [rad] for ``head="angle"``.
        head: ``"sincos"`` or ``"angle"``.
        epochs: Passes over the data.
        lr: Adam learning rate.
        anchor: Weight of the pull toward the original weights [1 / rad^2 per weight^2].
        layers: ``"all"`` or ``"last"`` (the output layer(s) only).
        batch_size: Mini-batch size.
        seed: Seed of the shuffling.
    """
    mod = copy.deepcopy(module).eval()
    if layers == "last":
        params = [p for lin in _output_layers(mod, kind) for p in lin.parameters()]
    else:
        params = list(mod.parameters())
    ref = [p.detach().clone() for p in params]
    xt = torch.as_tensor(inputs, dtype=torch.float32)
    yt = torch.as_tensor(targets, dtype=torch.float32)
    n = xt.shape[0]
    if epochs <= 0 or n == 0:
        return mod
    gen = torch.Generator().manual_seed(int(seed))
    opt = torch.optim.Adam(params, lr=lr)
    for _ in range(int(epochs)):
        perm = torch.randperm(n, generator=gen)
        for i in range(0, n, batch_size):
            b = perm[i : i + batch_size]
            opt.zero_grad(set_to_none=True)
            out = mod(xt[b])
            if head == "angle":
                d = out - yt[b]
                loss = torch.mean(torch.atan2(torch.sin(d), torch.cos(d)) ** 2)
            else:
                loss = torch.nn.functional.mse_loss(out, yt[b])
            if anchor > 0.0:
                pull = torch.stack([((p - r) ** 2).sum() for p, r in zip(params, ref, strict=True)])
                loss = loss + anchor * pull.sum()
            loss.backward()
            opt.step()
    return mod.eval()
