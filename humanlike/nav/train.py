"""Training TaiNet on operator-labelled depth frames: the paper's protocol and a larger one.

**Presets** (:data:`PRESETS`; all seeded, worlds from :func:`~humanlike.nav.world.generate_world`):

* ``paper``: the paper's protocol. The operator explores 4 training worlds (seeds 0-3) for
  300 s each; from every second frame, 1104 images are drawn with the classes as equal as the
  pool allows and split 750 train / 354 test with the class proportions kept (the paper's
  test images came from the same recordings as its training images). Beyond the paper, a
  validation set of 354 balanced frames from other runs in the same worlds chooses the epoch
  and fits the temperature, and an **unseen-world** test set of 354 balanced frames comes from
  3 worlds never used for training (seeds 100-102).
* ``large``: 8 training worlds x 600 s (a pool of 24,000 frames), 10,000 frames drawn with the
  classes as equal as the pool allows, 8,500 for training and 1,500 held out for validation and
  the temperature, 3 epochs (sized to about 30 min on the shared 2-core machine); the same
  unseen worlds, 1,000 balanced frames.
* ``quick``: 2 worlds x 60 s, 200 frames, 1 epoch; for tests and a smoke run.

**Training.** Adam (lr 1e-3), cross-entropy, batches of 32, ``epochs`` passes. For the graph
explorer's data each batch is mirrored left-right with probability 0.5 (image columns
reversed, class ``k -> 4 - k``), a symmetry of that task the paper did not use (``flip=False``
turns it off); the operator exploring by sight has a habitual side, so its task is not mirror
symmetric and its data are never mirrored (:func:`mirror_symmetric`). The weights of the
epoch with the best validation accuracy are kept. One thread by default (``threads``). The
forward pass runs in bfloat16 autocast on CPUs with native bfloat16 (``bf16``; about 2.5x
faster on this machine's AMX cores), the weights and Adam stay float32.

The model file's meta holds the preset and the class counts of the training draw and of the
driven pool (``class_counts``), from which :func:`~humanlike.nav.decision.prior_shift` gives the
class-prior correction for frames of the driven mix.
"""

from __future__ import annotations

import copy
import time
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError
from humanlike.nav.dataset import Frames, balanced_subset, collect_frames, stratified_split
from humanlike.nav.decision import expected_calibration_error, fit_temperature, prior_shift
from humanlike.nav.operator import EXPLORE_MODES, OperatorConfig
from humanlike.nav.tainet import DEPTH_SCALE, TaiNet

__all__ = [
    "TrainPreset",
    "PRESETS",
    "Protocol",
    "build_protocol",
    "train_tainet",
    "predict_logits",
    "classification_metrics",
    "preset_with",
    "run_training",
    "unseen_frames",
    "native_bf16",
    "mirror_symmetric",
]


@dataclass(frozen=True)
class TrainPreset:
    """One training protocol (module docstring).

    Attributes:
        name: Preset name.
        train_worlds: Seeds of the training worlds.
        seconds: Operator driving time per world [s].
        every: Keep every ``every``-th step.
        n_images: Frames drawn from the pool (classes as equal as possible).
        n_train: Of those, frames for training; the rest are the same-world test set (``paper``)
            or the validation set (``large``, ``quick``).
        n_val: Balanced validation frames from separate runs (0: use the held-out rest).
        test_worlds: Seeds of the unseen test worlds.
        test_seconds: Driving time per test world [s].
        n_unseen: Balanced unseen-world test frames.
        epochs: Training epochs.
        batch: Batch size.
        lr: Adam learning rate.
        flip: Mirror augmentation.
        seed: Seed of the runs, the draws and the initial weights.
        threads: Torch threads.
        explore: How the operator explores (:class:`~humanlike.nav.operator.OperatorConfig`
            ``explore``: ``"view"`` or ``"graph"``).
        bf16: Run the forward pass of training in bfloat16 autocast where the CPU has native
            bfloat16 (AVX512-BF16 or AMX); weights, optimiser and evaluation stay float32.
    """

    name: str
    train_worlds: tuple[int, ...]
    seconds: float
    every: int
    n_images: int
    n_train: int
    n_val: int
    test_worlds: tuple[int, ...]
    test_seconds: float
    n_unseen: int
    epochs: int
    batch: int = 32
    lr: float = 1e-3
    flip: bool = True
    seed: int = 0
    threads: int = 1
    explore: str = "view"
    bf16: bool = True


PRESETS: dict[str, TrainPreset] = {
    "paper": TrainPreset(
        "paper", (0, 1, 2, 3), 300.0, 2, 1104, 750, 354, (100, 101, 102), 200.0, 354, epochs=15
    ),
    "large": TrainPreset(
        "large", tuple(range(8)), 600.0, 2, 10000, 8500, 0, (100, 101, 102), 300.0, 1000, epochs=3
    ),
    "quick": TrainPreset("quick", (0, 1), 60.0, 2, 200, 150, 0, (100,), 60.0, 100, epochs=1),
}


@dataclass
class Protocol:
    """The frames of one preset.

    Attributes:
        train: Training frames.
        test: Same-world test frames (``paper``) or None.
        val: Validation frames (epoch choice, temperature).
        unseen: Balanced frames from the unseen test worlds.
        unseen_all: Every kept frame of the unseen worlds' runs (natural class mix).
        seconds: Wall time of each part of the data [s] (``pool``, ``val_pool``, ``unseen``).
        pool_counts: Frames per class in the driven pool the training frames were drawn from.
    """

    train: Frames
    test: Frames | None
    val: Frames
    unseen: Frames
    unseen_all: Frames
    seconds: dict[str, float] = field(default_factory=dict)
    pool_counts: list[int] = field(default_factory=list)


def build_protocol(preset: TrainPreset, log: Any = None) -> Protocol:
    """Drive the operator and draw the frames of ``preset`` (deterministic in its seed)."""
    say = log or (lambda s: None)
    rng = np.random.default_rng([preset.seed, 11])
    op = OperatorConfig(explore=preset.explore)
    t0 = time.perf_counter()
    pool = collect_frames(
        list(preset.train_worlds), preset.seconds, preset.every, seed=preset.seed, operator=op
    )
    seconds = {"pool": time.perf_counter() - t0}
    say(
        f"pool: {len(pool)} frames from {len(preset.train_worlds)} worlds, classes "
        f"{pool.class_counts()} ({seconds['pool']:.0f} s)"
    )
    if len(pool) <= preset.n_train:
        raise InvalidInputError(
            f"Expected a pool of more than the preset's {preset.n_train} training frames from "
            f"{len(preset.train_worlds)} worlds x {preset.seconds:g} s, got {len(pool)} frames "
            "(drive longer or in more worlds: --seconds, --train-worlds)"
        )
    chosen = pool.take(balanced_subset(pool.label, min(preset.n_images, len(pool)), rng))
    a, b = stratified_split(chosen.label, preset.n_train, rng)
    train, rest = chosen.take(a), chosen.take(b)
    if preset.n_val > 0:
        t1 = time.perf_counter()
        vpool = collect_frames(
            list(preset.train_worlds),
            preset.seconds,
            preset.every,
            seed=preset.seed + 1,
            operator=op,
        )
        val = vpool.take(balanced_subset(vpool.label, min(preset.n_val, len(vpool)), rng))
        test: Frames | None = rest
        seconds["val_pool"] = time.perf_counter() - t1
    else:
        val, test = rest, None
    t1 = time.perf_counter()
    unseen, unseen_all = unseen_frames(preset)
    seconds["unseen"] = time.perf_counter() - t1
    say(
        f"train {train.class_counts()}, val {val.class_counts()}, "
        f"test {None if test is None else test.class_counts()}, unseen {unseen.class_counts()}"
        f" (data: {', '.join(f'{k} {v:.0f} s' for k, v in seconds.items())})"
    )
    return Protocol(train, test, val, unseen, unseen_all, seconds, pool.class_counts())


def unseen_frames(preset: TrainPreset) -> tuple[Frames, Frames]:
    """The unseen-world test frames of ``preset``: ``(balanced, all)`` (deterministic)."""
    every = collect_frames(
        list(preset.test_worlds),
        preset.test_seconds,
        preset.every,
        seed=preset.seed + 2,
        operator=OperatorConfig(explore=preset.explore),
    )
    rng = np.random.default_rng([preset.seed, 12])
    return every.take(balanced_subset(every.label, min(preset.n_unseen, len(every)), rng)), every


def _batches(frames: Frames, idx: NDArray[np.int64]) -> torch.Tensor:
    x = torch.from_numpy(frames.depth_mm[idx].astype(np.float32) / np.float32(1000.0 * DEPTH_SCALE))
    return x[:, None].contiguous(memory_format=torch.channels_last)


def predict_logits(net: TaiNet, frames: Frames, batch: int = 64) -> NDArray[np.float64]:
    """Class scores of every frame, shape ``(n, 5)`` (float32 network; run in the channels-last
    layout of the batches, a quarter faster on one thread; the network's layout is restored).
    """
    net.eval()
    out = []
    w = next(p for p in net.parameters() if p.dim() == 4 and p.shape[1] > 1)
    was_cl = not w.is_contiguous() and w.is_contiguous(memory_format=torch.channels_last)
    net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
    try:
        with torch.inference_mode():
            for s in range(0, len(frames), batch):
                idx = np.arange(s, min(s + batch, len(frames)))
                out.append(net(_batches(frames, idx)).double().numpy())
    finally:
        if not was_cl:
            net.to(memory_format=torch.contiguous_format)  # type: ignore[call-overload]
    return np.concatenate(out) if out else np.zeros((0, 5))


def classification_metrics(logits: NDArray, labels: NDArray, temperature: float = 1.0) -> dict:
    """Accuracy, class-mean accuracy, confusion matrix (rows true, columns predicted), the
    opposite-direction confusions (a left class for a right one or back) and the ECE.
    """
    y = np.asarray(labels)
    pred = np.argmax(logits, axis=1)
    cm = np.zeros((5, 5), dtype=np.int64)
    np.add.at(cm, (y, pred), 1)
    per_class = [float(cm[k, k] / cm[k].sum()) if cm[k].sum() else float("nan") for k in range(5)]
    z = logits / temperature
    conf = np.exp(z - z.max(axis=1, keepdims=True))
    conf /= conf.sum(axis=1, keepdims=True)
    right, left = [0, 1], [3, 4]
    opposite = int(cm[np.ix_(right, left)].sum() + cm[np.ix_(left, right)].sum())
    return {
        "n": int(len(y)),
        "accuracy": float(np.mean(pred == y)),
        "class_mean_accuracy": float(np.nanmean(per_class)),
        "per_class_accuracy": per_class,
        "confusion": cm.tolist(),
        "left_right_confusions": opposite,
        "ece": expected_calibration_error(conf, y),
    }


def train_tainet(
    train: Frames, val: Frames, preset: TrainPreset, log: Any = None
) -> tuple[TaiNet, dict]:
    """Train TaiNet (module docstring); fit its temperature on ``val``.

    Returns:
        ``(net, history)``: the network with the best validation epoch's weights and the fitted
        temperature, and a dict of per-epoch losses and accuracies, the chosen epoch, the
        temperature, the validation ECE before and after and the training time [s].
    """
    say = log or (lambda s: None)
    if len(train) == 0 or len(val) == 0:
        raise InvalidInputError(
            f"Expected training and validation frames, got {len(train)}, {len(val)}"
        )
    torch.set_num_threads(int(preset.threads))
    torch.manual_seed(preset.seed)
    bf16 = bool(preset.bf16) and native_bf16()
    flip = mirror_symmetric(preset)
    rng = np.random.default_rng([preset.seed, 13])
    net = TaiNet().to(memory_format=torch.channels_last)  # type: ignore[call-overload]
    opt = torch.optim.Adam(net.parameters(), lr=preset.lr)
    y_all = torch.from_numpy(train.label)
    hist: dict[str, Any] = {"loss": [], "train_accuracy": [], "val_accuracy": []}
    best = (-1.0, 0, copy.deepcopy(net.state_dict()))
    t0 = time.perf_counter()
    for ep in range(preset.epochs):
        net.train()
        order = rng.permutation(len(train))
        tot, hits = 0.0, 0
        for s in range(0, len(order), preset.batch):
            idx = order[s : s + preset.batch]
            x, y = _batches(train, idx), y_all[idx].clone()
            if flip:
                m = torch.from_numpy(rng.random(len(idx)) < 0.5)
                if bool(m.any()):
                    x = x.clone()
                    x[m] = torch.flip(x[m], dims=[3])
                    y[m] = 4 - y[m]
            opt.zero_grad()
            with torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                z = net(x)
            z = z.float()
            loss = torch.nn.functional.cross_entropy(z, y)
            loss.backward()
            opt.step()
            tot += float(loss.detach()) * len(idx)
            hits += int((z.argmax(1) == y).sum())
        val_acc = float(np.mean(predict_logits(net, val).argmax(1) == val.label))
        hist["loss"].append(tot / len(train))
        hist["train_accuracy"].append(hits / len(train))
        hist["val_accuracy"].append(val_acc)
        say(
            f"epoch {ep + 1}/{preset.epochs}: loss {tot / len(train):.4f}, train acc "
            f"{hits / len(train):.3f}, val acc {val_acc:.3f} ({time.perf_counter() - t0:.0f} s)"
        )
        if val_acc > best[0]:
            best = (val_acc, ep + 1, copy.deepcopy(net.state_dict()))
    net.load_state_dict(best[2])
    net = net.to(memory_format=torch.contiguous_format).eval()  # type: ignore[call-overload]
    train_s = time.perf_counter() - t0
    vz = predict_logits(net, val)
    T = fit_temperature(vz, val.label)
    net.temperature.fill_(T)
    hist.update(
        best_epoch=best[1],
        temperature=T,
        val_ece_before=classification_metrics(vz, val.label)["ece"],
        val_ece_after=classification_metrics(vz, val.label, T)["ece"],
        train_seconds=train_s,
        bf16=bf16,
        flip=flip,
        preset=asdict(preset),
    )
    return net, hist


def mirror_symmetric(preset: TrainPreset) -> bool:
    """Whether the mirror augmentation is used: ``preset.flip`` and an operator whose steering
    is mirror symmetric. The operator exploring by sight has a habitual side (it turns left at
    a symmetric T), so a mirrored frame with the mirrored class would teach the opposite of
    what it does; the graph explorer breaks its ties at random, with no side.
    """
    return bool(preset.flip) and preset.explore == "graph"


def native_bf16() -> bool:
    """True when this CPU computes bfloat16 natively (AVX512-BF16 or AMX tiles), so that
    autocast speeds training up instead of slowing it down.
    """
    cpu = getattr(torch, "cpu", None)
    checks = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(bool(getattr(cpu, c, lambda: False)()) for c in checks)


def preset_with(name: str, **changes: Any) -> TrainPreset:
    """A preset by name, with fields replaced (``epochs=2``)."""
    if name not in PRESETS:
        raise InvalidInputError(f"Expected a preset in {sorted(PRESETS)}, got {name!r}")
    if changes.get("explore", "view") not in EXPLORE_MODES:
        raise InvalidInputError(f"Expected explore in {EXPLORE_MODES}, got {changes['explore']!r}")
    return replace(PRESETS[name], **changes)


def run_training(preset: TrainPreset, out: Any, log: Any = None) -> dict:
    """Build the protocol, train, evaluate on the test sets, write ``tainet.safetensors`` and
    ``train.json`` into the folder ``out``; return the results (what ``train.json`` holds).
    """
    import json
    import os
    from pathlib import Path

    from humanlike._io import atomic_write_text
    from humanlike.nav.tainet import save_tainet

    say = log or (lambda s: None)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    proto = build_protocol(preset, say)
    data_s = time.perf_counter() - t0
    net, hist = train_tainet(proto.train, proto.val, preset, say)
    T = hist["temperature"]
    res: dict[str, Any] = {
        "preset": preset.name,
        "counts": {
            "pool": proto.pool_counts,
            "train": proto.train.class_counts(),
            "val": proto.val.class_counts(),
            "test_same_worlds": None if proto.test is None else proto.test.class_counts(),
            "unseen": proto.unseen.class_counts(),
            "unseen_all": proto.unseen_all.class_counts(),
        },
        "history": hist,
        "data_seconds": data_s,
        "data_seconds_parts": proto.seconds,
        "load_average_end": os.getloadavg()[0],
    }
    sets = {"unseen": proto.unseen, "unseen_all": proto.unseen_all}
    if proto.test is not None:
        sets["test_same_worlds"] = proto.test
    shift = prior_shift(proto.train.class_counts(), proto.pool_counts)
    for name, fr in sets.items():
        z = predict_logits(net, fr)
        m = classification_metrics(z, fr.label, T)
        m["ece_uncalibrated"] = classification_metrics(z, fr.label)["ece"]
        if name == "unseen_all":  # the driven mix: with the class prior of the driven pool
            m["with_prior"] = classification_metrics(z / T + shift, fr.label)
        res[name] = m
        if "with_prior" in m:
            mp = m["with_prior"]
            say(
                f"{name} with the driven pool's class prior: accuracy {mp['accuracy']:.3f}, "
                f"class mean {mp['class_mean_accuracy']:.3f}"
            )
        say(
            f"{name}: accuracy {m['accuracy']:.3f}, class mean {m['class_mean_accuracy']:.3f}, "
            f"left/right confusions {m['left_right_confusions']}, ECE {m['ece_uncalibrated']:.3f} "
            f"-> {m['ece']:.3f}"
        )
    res["total_seconds"] = time.perf_counter() - t0
    class_counts = {"train": proto.train.class_counts(), "pool": proto.pool_counts}
    save_tainet(
        net, out / "tainet.safetensors", {"preset": asdict(preset), "class_counts": class_counts}
    )
    atomic_write_text(out / "train.json", json.dumps(res, indent=1))
    return res
