"""Training of the swivel-angle models: `fit_swivel` and its parts (data, configs, loss, loop)."""

from __future__ import annotations

import hashlib
import time
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_int
from humanlike.datasets import (
    ComfortPrior,
    Demonstration,
    default_demonstrations,
    load_demonstrations,
)
from humanlike.exceptions import InvalidInputError
from humanlike.learning.ensemble import fit_members
from humanlike.learning.inputs import network_input
from humanlike.learning.models import (
    MODEL_KINDS,
    SwivelConfig,
    build_module,
    check_config,
    config_class,
)
from humanlike.learning.swivel_model import SwivelModel
from humanlike.swivel import wrap_angle

__all__ = [
    "circular_mean",
    "wrapped_mse",
    "make_config",
    "train_swivel_model",
    "resolve_data",
    "fit_swivel",
    "fit_ensemble",
    "cached_base_prior",
    "clear_base_priors",
    "fit_base_prior",
    "remember_base_prior",
]


def circular_mean(psi: NDArray[np.float64]) -> float:
    """Circular mean of angles [rad]."""
    return float(np.arctan2(np.mean(np.sin(psi)), np.mean(np.cos(psi))))


def wrapped_mse(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Wrap-aware least squares ``mean(wrap(pred - target)^2)`` [rad^2]."""
    d = pred - target
    return torch.mean(torch.atan2(torch.sin(d), torch.cos(d)) ** 2)


def make_config(kind: str, **config) -> SwivelConfig:
    """The config dataclass of ``kind`` with overrides, every field checked.

    Raises:
        InvalidInputError: An unknown model or option (the message lists the valid ones), or a
            value of the wrong type or out of range, named with what was expected
            (:func:`humanlike.learning.models.check_config`).
    """
    if kind not in MODEL_KINDS:
        raise InvalidInputError(f"Expected model in {MODEL_KINDS}, got {kind!r}")
    cls = config_class(kind)
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(config) - names)
    if unknown:
        raise InvalidInputError(
            f"Unknown {kind} config option(s) {unknown}; expected some of {sorted(names)}"
        )
    return check_config(cls(**config))


def _split_demo(X, y, sel, frac):
    n = X.shape[0]
    k = max(1, int(round(n * (1.0 - frac))))
    return (X[:k], y[:k], sel[:k]), (X[k:], y[k:], sel[k:])


def training_rows(demos: Sequence[Demonstration], cfg: SwivelConfig) -> list[NDArray[np.bool_]]:
    """The frames of each demonstration that training uses, one mask of shape ``(n_i,)`` each.

    Well-conditioned frames (with ``cfg.train_well_conditioned``), thinned to at most
    ``cfg.train_rate_hz`` frames per second (every k-th frame of each recording), but never to
    fewer than ``cfg.train_min_frames`` in all: a small set (one short recording) keeps more.
    """
    return _thinned(demos, cfg, _eligible_rows(demos, cfg))


def _eligible_rows(demos: Sequence[Demonstration], cfg: SwivelConfig) -> list[NDArray[np.bool_]]:
    """The frames training may use before the thinning, one mask ``(n_i,)`` each.

    The well-conditioned frames with ``cfg.train_well_conditioned``, else every frame.
    """
    return [
        d.well_conditioned() if cfg.train_well_conditioned else np.ones(len(d), dtype=bool)
        for d in demos
    ]


def _thinned(
    demos: Sequence[Demonstration], cfg: SwivelConfig, wc: list[NDArray[np.bool_]]
) -> list[NDArray[np.bool_]]:
    """:func:`training_rows` from the masks ``wc`` of :func:`_eligible_rows`."""
    rate = cfg.train_rate_hz
    if rate is not None and not (isinstance(rate, (int, float)) and np.isfinite(rate) and rate > 0):
        raise InvalidInputError(f"Expected train_rate_hz > 0 [Hz] or None, got {rate!r}")
    if rate is None:
        return wc
    steps = []
    for d in demos:
        dt = float(np.median(np.diff(d.t))) if len(d) > 1 else 0.0
        steps.append(max(1, int(round(1.0 / (dt * rate)))) if dt > 0 else 1)
    total = int(sum(int(m.sum()) for m in wc))
    floor = max(1, int(cfg.train_min_frames))
    # the largest step that keeps train_min_frames of the well-conditioned frames
    cap = max(1, total // floor)
    return [
        m & (np.arange(len(m)) % min(step, cap) == 0) for m, step in zip(wc, steps, strict=True)
    ]


BASE_PRIOR_FRAMES = 4000
"""Frames the base prior of a residual model is fitted on (:func:`fit_base_prior`)."""

_BASE_CACHE: OrderedDict[tuple[str, ...], ComfortPrior] = OrderedDict()
_BASE_CACHE_SIZE = 16


def _digest(d: Demonstration) -> str:
    """A digest of everything of a recording that a prior fit reads."""
    h = hashlib.blake2b(digest_size=16)
    for a in (d.t, d.shoulder, d.elbow, d.wrist, d.hand_quat, d.down, d.left, d.forward):
        h.update(b"-" if a is None else np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(d.side.encode())
    return h.hexdigest()


def fit_base_prior(demos: Sequence[Demonstration]) -> ComfortPrior:
    """The comfort prior of a residual model, fitted to its training recordings.

    Starts from :meth:`ComfortPrior.hand_chosen` (no data behind it), so that a model tested on
    people or tasks outside ``demos`` owes nothing to them; the fit's defaults (one random
    start) on :data:`BASE_PRIOR_FRAMES` frames. A few seconds on all of ue_adl. The fit is
    deterministic, so the last few are remembered by the recordings' content (an ensemble,
    several models or runs on one training set fit it once per process;
    :func:`remember_base_prior` hands one over that was fitted elsewhere).
    """
    prior = cached_base_prior(demos)
    if prior is None:
        prior = ComfortPrior.hand_chosen().fit(demos, max_frames=BASE_PRIOR_FRAMES)
        remember_base_prior(demos, prior)
    return prior


def _base_key(demos: Sequence[Demonstration]) -> tuple[str, ...]:
    return tuple(_digest(d) for d in demos)


def cached_base_prior(demos: Sequence[Demonstration]) -> ComfortPrior | None:
    """The :func:`fit_base_prior` of ``demos`` if this process has it, else None."""
    key = _base_key(demos)
    prior = _BASE_CACHE.get(key)
    if prior is not None:
        _BASE_CACHE.move_to_end(key)
    return prior


def remember_base_prior(demos: Sequence[Demonstration], prior: ComfortPrior) -> None:
    """Keep ``prior`` as :func:`fit_base_prior` of ``demos`` (it must be that fit, e.g. from
    another process: :func:`humanlike.learning.evaluation.run_jobs` fits each training set's
    prior once, as a job of its own, and sends it with the model jobs).
    """
    key = _base_key(demos)
    _BASE_CACHE[key] = prior
    _BASE_CACHE.move_to_end(key)
    while len(_BASE_CACHE) > _BASE_CACHE_SIZE:
        _BASE_CACHE.popitem(last=False)


def clear_base_priors() -> None:
    """Forget the remembered :func:`fit_base_prior` results of this process (benchmarks)."""
    _BASE_CACHE.clear()


def resolve_base(cfg: SwivelConfig, use_orientation: bool) -> SwivelConfig:
    """``cfg`` with ``base="auto"`` made ``"prior"`` (6-D inputs) or ``"none"`` (3-D)."""
    if cfg.base == "auto":
        return replace(cfg, base="prior" if use_orientation else "none")
    return cfg


def check_base_inputs(cfg: SwivelConfig, use_orientation: bool) -> None:
    """Refuse ``base="prior"`` on position-only inputs (the prior needs the orientation)."""
    if cfg.base == "prior" and not use_orientation:
        raise InvalidInputError(
            "Expected 6-D pose inputs for base='prior' (the comfort prior needs the hand "
            "orientation), got position-only inputs"
        )


def train_swivel_model(
    kind: str,
    demos: Sequence[Demonstration],
    cfg: SwivelConfig,
    use_orientation: bool | None = None,
    *,
    base: ComfortPrior | None = None,
):
    """Train one model on demonstrations; the core of :func:`humanlike.learning.fit_swivel`.

    Args:
        kind: ``"dcnn"``, ``"ffnn"``, ``"cfnn"`` or ``"lstm"``.
        demos: Training demonstrations.
        cfg: Model config (see :mod:`humanlike.learning.models`).
        use_orientation: 6-D inputs (True) or 3-D (False); None: 6-D when every demonstration has
            orientations.
        base: The comfort prior of a residual model (``cfg.base == "prior"``), already fitted;
            None fits one on ``demos`` (:func:`fit_base_prior`). Ignored when ``cfg.base`` is
            ``"none"``.

    Returns:
        A fitted :class:`~humanlike.learning.swivel_model.SwivelModel`.
    """
    if len(demos) == 0:
        raise InvalidInputError("Expected at least one training demonstration, got none")
    check_config(cfg)
    if use_orientation is None:
        use_orientation = all(d.has_orientation for d in demos)
    t0 = time.perf_counter()
    cfg = resolve_base(cfg, use_orientation)
    check_base_inputs(cfg, use_orientation)
    if cfg.base == "prior":
        if base is None:
            base = fit_base_prior(demos)
    else:
        base = None
    eligible = _eligible_rows(demos, cfg)
    rows = _thinned(demos, cfg, eligible)
    parts = []
    for d, r in zip(demos, rows, strict=True):
        X, y = d.features(use_orientation), d.target_psi()
        if base is not None:  # the network learns what the prior leaves
            y = np.asarray(wrap_angle(y - base.predict(X)))
        parts.append((X, y, r))
    if cfg.early_stopping:
        split = [_split_demo(X, y, sel, cfg.val_fraction) for X, y, sel in parts]
        train_parts = [s[0] for s in split]
        val_parts = [s[1] for s in split if s[1][2].any()]
    else:
        train_parts, val_parts = parts, []
    if not any(p[2].any() for p in train_parts):
        raise InvalidInputError(
            f"Expected well-conditioned training frames in {len(demos)} demonstration(s), got "
            "none (every frame has the arm straight or the shoulder-wrist line near vertical); "
            "pass train_well_conditioned=False to train on them anyway"
        )
    Xtr = np.concatenate([p[0][p[2]] for p in train_parts])
    ytr = np.concatenate([p[1][p[2]] for p in train_parts])
    mean = Xtr.mean(axis=0)
    std = Xtr.std(axis=0)
    std = np.where(std > 1e-9, std, 1.0)
    center = circular_mean(ytr)
    span = Xtr.max(axis=0) - Xtr.min(axis=0)
    x_range = (Xtr.min(axis=0) - 0.05 * span, Xtr.max(axis=0) + 0.05 * span)
    window = getattr(cfg, "window", 1)

    def inputs(parts_):
        return np.concatenate(
            [network_input(kind, X, mean, std, window)[sel] for X, _, sel in parts_]
        )

    def targets(parts_):
        y = np.concatenate([p[1][p[2]] for p in parts_])
        if cfg.head == "angle":
            return np.asarray(wrap_angle(y - center))[:, None]
        return np.stack([np.sin(y), np.cos(y)], axis=1)

    xt = torch.as_tensor(inputs(train_parts), dtype=torch.float32)
    yt = torch.as_tensor(targets(train_parts), dtype=torch.float32)
    if val_parts:
        xv = torch.as_tensor(inputs(val_parts), dtype=torch.float32)
        yv = torch.as_tensor(targets(val_parts), dtype=torch.float32)
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    d = Xtr.shape[1]
    module = build_module(kind, d, cfg)
    opt = torch.optim.Adam(module.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    sched = torch.optim.lr_scheduler.StepLR(opt, cfg.lr_drop_period, cfg.lr_drop_factor)
    loss_fn = wrapped_mse if cfg.head == "angle" else torch.nn.functional.mse_loss
    n = xt.shape[0]
    bs = int(cfg.batch_size)
    history: list[float] = []
    val_history: list[float] = []
    best: tuple[float, dict[str, torch.Tensor] | None, int] = (np.inf, None, 0)
    stale = 0
    epochs = 0
    for _epoch in range(cfg.max_epochs):
        module.train()
        perm = torch.randperm(n, generator=gen)
        total = 0.0
        for s in range(0, n, bs):
            idx = perm[s : s + bs]
            if idx.numel() < 2 and kind == "dcnn":
                continue  # BatchNorm needs two samples
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(module(xt[idx]), yt[idx])
            loss.backward()
            opt.step()
            total += float(loss.detach()) * idx.numel()
        sched.step()
        epochs += 1
        history.append(total / n)
        if val_parts:
            module.eval()
            with torch.no_grad():
                vl = float(loss_fn(module(xv), yv))
            val_history.append(vl)
            if vl < best[0] - 1e-7:
                best = (vl, {k: v.clone() for k, v in module.state_dict().items()}, epochs)
                stale = 0
            else:
                stale += 1
                if stale >= cfg.patience:
                    break
    if val_parts and best[1] is not None:
        module.load_state_dict(best[1])
    module.eval()
    info = {
        "epochs": epochs,
        "best_epoch": best[2] if val_parts else epochs,
        "train_loss": history,
        "val_loss": val_history,
        "n_train": int(n),
        "n_kept": int(sum(int(r.sum()) for r in rows)),  # n_train + validation frames
        "n_eligible": int(sum(int(m.sum()) for m in eligible)),  # before the thinning
        "n_demos": len(demos),
        "train_time_s": time.perf_counter() - t0,
    }
    return SwivelModel(kind, cfg, module, mean, std, center, info, x_range=x_range, base=base)


def fit_ensemble(
    kind: str,
    demos: Sequence[Demonstration],
    cfg: SwivelConfig,
    n_members: int = 5,
    *,
    use_orientation: bool | None = None,
    calibrate: bool = True,
    folds: int = 5,
) -> SwivelModel:
    """Train ``n_members`` models with seeds ``cfg.seed ..`` and calibrate their std.

    The members share the data and so the input normalisation; see
    :func:`humanlike.learning.ensemble.fit_members` for the out-of-fold calibration (``folds``
    more ensembles, grouped by subject where every recording has one, else by recording).

    Returns:
        A :class:`~humanlike.learning.swivel_model.SwivelModel` of ``n_members`` networks.
    """
    if use_orientation is None:
        use_orientation = all(d.has_orientation for d in demos)
    cfg = resolve_base(cfg, use_orientation)

    def train(ds: list[Demonstration], seed: int) -> SwivelModel:
        return train_swivel_model(kind, ds, replace(cfg, seed=seed), use_orientation)

    members, unc = fit_members(
        train, demos, n_members, seed=cfg.seed, calibrate=calibrate, folds=folds
    )
    return SwivelModel.from_members(members, unc)


def resolve_data(
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration] | None,
    *,
    down: ArrayLike | str | None = None,
    side: str | None = "right",
    bad_rows: str = "drop",
    segments: int | None = None,
    forward: ArrayLike | str | None = None,
) -> list[Demonstration]:
    """Demonstrations from ``data`` (None: the embedded default), optionally split in segments.

    Args:
        data: Path(s), demonstration(s), or None for the embedded default data
        down: Gravity direction for files that need it.
        side: Arm side to read from files.
        bad_rows: Bad-row policy of the readers.
        segments: Split a single recording into this many contiguous segments.
        forward: The subject's forward direction for single-arm files (arm CSV); default the
            file's x axis made horizontal.
    """
    demos = (
        default_demonstrations()
        if data is None
        else load_demonstrations(data, down=down, side=side, bad_rows=bad_rows, forward=forward)
    )
    if segments:
        if len(demos) != 1:
            raise InvalidInputError(
                f"Expected one recording to split into {segments} segments, got {len(demos)}"
            )
        demos = demos[0].split(int(segments))
    return demos


def _check_fit_options(ensemble: object, calibrate: object, use_orientation: object) -> None:
    """The options of :func:`fit_swivel` beside the config (``calibration_folds``: by
    :func:`~humanlike.learning.ensemble.fit_members`): types and ranges.
    """
    check_int(ensemble, "ensemble")  # >= 1: fit_members says so
    for name, v in (("calibrate", calibrate), ("use_orientation", use_orientation)):
        if v is not None and not isinstance(v, bool):
            raise InvalidInputError(f"Expected {name} True, False or None, got {v!r}")


_PRIOR_OPTIONS = ("max_frames", "n_random_starts", "maxiter", "weight_decay", "seed", "progress")


@overload
def fit_swivel(
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration] | None = ...,
    model: Literal["prior"] = ...,
    **kwargs: Any,
) -> ComfortPrior: ...


@overload
def fit_swivel(
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration] | None = ...,
    model: str = ...,
    **kwargs: Any,
) -> SwivelModel: ...


def fit_swivel(  # type: ignore[misc]
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration] | None = None,
    model: str = "dcnn",
    *,
    down: ArrayLike | str | None = None,
    side: str | None = "right",
    forward: ArrayLike | str | None = None,
    use_orientation: bool | None = None,
    ensemble: int = 1,
    calibrate: bool | None = None,
    calibration_folds: int = 5,
    **config,
) -> SwivelModel | ComfortPrior:
    """Fit a swivel-angle model on demonstrations.

    ``model="prior"`` fits the comfort prior alone (:class:`~humanlike.datasets.ComfortPrior`,
    no network: six numbers by inverse optimisation, starting from the default prior fitted on
    ue_adl) and returns it; it has the same ``predict`` / ``predict_pose`` / ``pose_predictor``
    calls and needs hand orientations. ``config`` then takes the fit's options
    (``max_frames``, ``n_random_starts``, ``maxiter``, ``weight_decay``, ``seed``,
    ``progress``; see :meth:`ComfortPrior.fit`).

    Args:
        data: A recording file, a folder, a :class:`~humanlike.datasets.Demonstration`, a list of
            these, or None for the embedded synthetic default data (5 tasks).
        model: ``"dcnn"`` (default), ``"ffnn"``, ``"cfnn"``, ``"lstm"`` or ``"prior"``.
        down: Gravity direction in the files' frame (e.g. ``"0,0,-1"``); default per format.
        side: Arm side to read from files.
        forward: The subject's forward direction in single-arm files (arm CSV), e.g.
            ``"0,1,0"`` (the file's y axis); default the file's x axis made horizontal.
        use_orientation: Force 6-D (True) or 3-D position-only (False) inputs; default 6-D when
            every demonstration has hand orientations.
        ensemble: Number of networks (seeds ``seed .. seed + ensemble - 1``); more than 1 gives
            an ensemble whose ``predict(..., return_std=True)`` reports a standard deviation.
        calibrate: Fit that standard deviation on out-of-fold errors (:func:`fit_ensemble`);
            default True for an ensemble, False for one network (True: a constant std).
        calibration_folds: Most folds of that calibration (each trains one more ensemble).
        **config: Fields of the model's config dataclass (:class:`DCNNConfig`,
            :class:`FFNNConfig`, :class:`CFNNConfig`, :class:`LSTMConfig`), e.g.
            ``max_epochs=40, head="sincos", early_stopping=True, seed=1``; ``base="prior"``
            makes a residual model on the comfort prior.

    Returns:
        The fitted :class:`SwivelModel` (a :class:`ComfortPrior` for ``model="prior"``).

    Raises:
        InvalidInputError: Unknown model or config option, a config value of the wrong type or
            out of range (``lr`` NaN or <= 0, ``hidden`` 0 or 2.5, ``window`` 0, ``seed``
            negative or >= 2**63, ``batch_size`` "50", ``val_fraction`` outside (0, 1), ...; see
            :func:`humanlike.learning.models.check_config`), ``ensemble`` < 1,
            ``calibration_folds`` < 2 (with calibration), or 6-D inputs without orientations.
        DataFormatError: A malformed recording.
    """
    if model not in (*MODEL_KINDS, "prior"):
        raise InvalidInputError(f"Expected model in {(*MODEL_KINDS, 'prior')}, got {model!r}")
    if model == "prior":
        unknown = sorted(set(config) - set(_PRIOR_OPTIONS))
        if unknown:
            raise InvalidInputError(
                f"Unknown prior option(s) {unknown}; expected some of {list(_PRIOR_OPTIONS)}"
            )
        if ensemble != 1 or calibrate or use_orientation is False:
            raise InvalidInputError(
                "Expected ensemble=1, no calibration and 6-D inputs for model='prior' (one "
                f"deterministic prior), got ensemble={ensemble!r}, calibrate={calibrate!r}, "
                f"use_orientation={use_orientation!r}"
            )
        demos = resolve_data(data, down=down, side=side, forward=forward)
        return ComfortPrior().fit(demos, **config)
    cfg = make_config(model, **config)
    _check_fit_options(ensemble, calibrate, use_orientation)
    demos = resolve_data(data, down=down, side=side, forward=forward)
    if calibrate is None:
        calibrate = ensemble > 1
    if ensemble == 1 and not calibrate:
        return train_swivel_model(model, demos, cfg, use_orientation)
    return fit_ensemble(
        model, demos, cfg, ensemble, use_orientation=use_orientation, calibrate=calibrate,
        folds=calibration_folds,
    )  # fmt: skip
