"""Training of Models 1-6 on rendered OP3 demonstrations, and the report of Tables 7/8.

``run_training(preset("small", joint="roll"), "out/")`` generates (or reuses) the demonstrations
and the held-out orange-ball test manipulation, trains each model with Adam on the MSE loss
(batch 8), and writes ``results.json``, ``report.md``, ``loss_curves.png`` and
``test_predictions.png`` (see :mod:`humanlike.op3.report`). With ``checkpoint=True`` each model's
state is saved after every epoch (weights, optimiser, and every random generator's state) and
a rerun of the same command resumes where it stopped, to the numbers an uninterrupted run gives.

Losses are mean squared errors of the joint position [rad^2], the unit of the paper's tables.
"""

from __future__ import annotations

import json
import math
import os
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from humanlike._io import atomic_path, atomic_write_text, check_regular_file
from humanlike.exceptions import InvalidInputError
from humanlike.op3.augment import (
    AugmentConfig,
    add_label_noise,
    augment_batch,
    oversample_rare,
    split_indices,
)
from humanlike.op3.dataset import (
    Op3Dataset,
    generate_dataset,
    load_dataset,
    save_dataset,
)
from humanlike.op3.exceptions import CheckpointError, ImageShapeError
from humanlike.op3.models import Op3Net, build_model, check_state, save_model
from humanlike.op3.paper import (
    PAPER_BATCH_SIZE,
    PAPER_EPOCHS,
    PAPER_N_IMAGES,
    PAPER_RESOLUTION,
)
from humanlike.op3.report import write_report
from humanlike.op3.scene import TEST_OBJECT, TRAIN_OBJECTS

__all__ = [
    "Op3TrainConfig",
    "PRESETS",
    "preset",
    "run_training",
    "to_tensor",
    "predict",
]


@dataclass
class Op3TrainConfig:
    """One training run (all listed models, one joint).

    Attributes:
        joint: ``"roll"`` (``r_sho_roll``) or ``"pitch"`` (``r_sho_pitch``).
        models: Model numbers to train, from 1-6.
        height: Image height [px] (paper: 360).
        width: Image width [px] (paper: 640).
        n_images: Demonstration frames (paper: 5102), split 80/20 into train/validation.
        n_test_images: Cap on the frames of the held-out orange-ball manipulation (None: the
            whole episode).
        epochs: Training epochs (paper: 20).
        batch_size: Mini-batch size (paper: 8).
        lr: Adam learning rate (ours: the paper does not give one; 1e-3 learnt much slower in
            our trials at 240 x 426 px).
        seed: Seed of data generation, split, initialisation and augmentation.
        augment: Augmentation settings.
        checkpoint: Save each model after every epoch and resume from it.
        threads: ``torch.set_num_threads`` for the run (None: leave torch's default).
        progress: Show tqdm progress bars.
        preset: Name of the preset this config came from (report only).
        lookahead: 0 (the paper): label = the joint position recorded with the image; k > 0
            (ours, for the closed loop): the position k key presses later.
    """

    joint: str = "roll"
    models: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    height: int = PAPER_RESOLUTION[0]
    width: int = PAPER_RESOLUTION[1]
    n_images: int = PAPER_N_IMAGES
    n_test_images: int | None = None
    epochs: int = PAPER_EPOCHS
    batch_size: int = PAPER_BATCH_SIZE
    lr: float = 3e-4
    seed: int = 0
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    checkpoint: bool = False
    threads: int | None = None
    progress: bool = True
    preset: str = "custom"
    lookahead: int = 0

    def validate(self) -> None:
        """Raise :class:`InvalidInputError` for an impossible configuration."""
        if self.joint not in ("roll", "pitch"):
            raise InvalidInputError(f"expected joint 'roll' or 'pitch', got {self.joint!r}")
        if not self.models or any(m not in range(1, 7) for m in self.models):
            raise InvalidInputError(f"expected models from 1..6, got {self.models}")
        if self.n_images < 10:
            raise InvalidInputError(f"expected n_images >= 10, got {self.n_images}")
        if self.lookahead < 0:
            raise InvalidInputError(f"expected lookahead >= 0 frames, got {self.lookahead}")
        if self.epochs < 1 or self.batch_size < 1:
            raise InvalidInputError(
                f"expected epochs, batch_size >= 1, got {self.epochs}, {self.batch_size}"
            )
        for name in ("height", "width"):
            if getattr(self, name) < 1:
                raise InvalidInputError(f"expected {name} >= 1 [px], got {getattr(self, name)}")
        if self.n_test_images is not None and self.n_test_images < 1:
            raise InvalidInputError(
                f"expected n_test_images >= 1 or None, got {self.n_test_images}"
            )
        if not (math.isfinite(self.lr) and self.lr > 0):
            raise InvalidInputError(f"expected lr > 0, got {self.lr}")
        if self.seed < 0:
            raise InvalidInputError(f"expected seed >= 0, got {self.seed}")
        if self.threads is not None and self.threads < 1:
            raise InvalidInputError(f"expected threads >= 1 or None, got {self.threads}")


PRESETS: dict[str, dict[str, Any]] = {
    # The paper's resolution, data size and 20 epochs: hours on a CPU, hence checkpoints.
    "paper": {
        "height": PAPER_RESOLUTION[0],
        "width": PAPER_RESOLUTION[1],
        "n_images": PAPER_N_IMAGES,
        "epochs": PAPER_EPOCHS,
        "checkpoint": True,
    },
    # About 20 minutes for six models on one CPU core (measured: docs/op3.md).
    "small": {"height": 240, "width": 426, "n_images": 1200, "epochs": 12, "checkpoint": True},
    # Seconds: for tests and a first look. Not meaningful numbers.
    "quick": {"height": 160, "width": 288, "n_images": 40, "n_test_images": 16, "epochs": 2},
}


def preset(name: str, **overrides: Any) -> Op3TrainConfig:
    """The :class:`Op3TrainConfig` of preset ``name`` (``paper``, ``small``, ``quick``) with
    ``overrides`` applied.

    Raises:
        InvalidInputError: Unknown preset or option.
    """
    if name not in PRESETS:
        raise InvalidInputError(f"unknown preset {name!r}; expected one of {sorted(PRESETS)}")
    try:
        cfg = replace(Op3TrainConfig(), preset=name, **PRESETS[name])
        cfg = replace(cfg, **{k: v for k, v in overrides.items() if v is not None})
    except TypeError as exc:
        raise InvalidInputError(f"bad training option: {exc}") from exc
    cfg.validate()
    return cfg


def to_tensor(images: np.ndarray) -> torch.Tensor:
    """``uint8`` images ``(N, H, W, 3)`` -> float tensor ``(N, 3, H, W)`` in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0


@torch.no_grad()
def predict(net: Op3Net, images: np.ndarray, batch_size: int = 32) -> np.ndarray:
    """Joint positions [rad], shape ``(N,)``, predicted from ``uint8`` images ``(N, H, W, 3)``.

    Raises:
        ImageShapeError: The images are not ``uint8`` of shape ``(N, H, W, 3)`` (float images
            would be scaled by 1/255 a second time) or do not match the model's input size.
    """
    images = np.asarray(images)
    if images.dtype != np.uint8 or images.ndim != 4 or images.shape[3] != 3:
        raise ImageShapeError(
            f"expected images uint8 of shape (N, H, W, 3), got {images.dtype} {images.shape}"
        )
    was = net.training
    net.eval()
    out = [
        net(to_tensor(images[i : i + batch_size])).numpy()
        for i in range(0, len(images), batch_size)
    ]
    net.train(was)
    return np.concatenate(out) if out else np.zeros(0)


def _data(cfg: Op3TrainConfig, out: Path) -> tuple[Op3Dataset, Op3Dataset]:
    """Demonstrations and the test manipulation, generated once and cached under out/data."""
    d = out / "data"
    train_p = d / f"demos_{cfg.height}x{cfg.width}_n{cfg.n_images}_s{cfg.seed}.npz"
    test_p = d / f"test_{TEST_OBJECT}_{cfg.height}x{cfg.width}_n{cfg.n_test_images}_s{cfg.seed}.npz"
    if train_p.is_file():
        train = load_dataset(train_p, (cfg.height, cfg.width))
    else:
        train = generate_dataset(
            cfg.n_images, cfg.height, cfg.width, TRAIN_OBJECTS, cfg.seed, progress=cfg.progress
        )
        save_dataset(train, train_p)
    if test_p.is_file():
        test = load_dataset(test_p, (cfg.height, cfg.width))
    else:
        cap = cfg.n_test_images or 10_000
        test = generate_dataset(
            cap,
            cfg.height,
            cfg.width,
            (TEST_OBJECT,),
            cfg.seed + 10_000,
            progress=cfg.progress,
            n_episodes=1,
        )
        save_dataset(test, test_p)
    return train, test


def _load_avg() -> float | None:
    """1-minute load average of the machine (timings depend on it), None where unknown."""
    try:
        return round(os.getloadavg()[0], 2)
    except (AttributeError, OSError):
        return None


def _config_key(cfg: Op3TrainConfig, model: int) -> str:
    d = asdict(cfg)
    for k in ("models", "threads", "progress", "checkpoint"):
        d.pop(k)
    d["model"] = model
    return json.dumps(d, sort_keys=True)


def _mse(net: Op3Net, x: np.ndarray, y: np.ndarray, batch_size: int = 32) -> float:
    p = predict(net, x, batch_size)
    return float(np.mean((p - y) ** 2))


_CKPT_KEYS = ("key", "net", "opt", "gen", "order_rng", "hist", "train_s", "epoch")


def _resume(
    ckpt: Path,
    key: str,
    cfg: Op3TrainConfig,
    net: Op3Net,
    opt: torch.optim.Optimizer,
    gen: torch.Generator,
    order_rng: np.random.Generator,
) -> tuple[dict[str, list[float]], float, int]:
    """Restore a checkpoint into ``net``, ``opt`` and the generators; ``(hist, train_s, epoch)``.

    Everything is checked before it is used: the file is a regular file that ``torch.load``
    reads with ``weights_only=True`` (no pickle of code), every entry is present with its type,
    the weights fit the model (names, shapes, dtypes) and are finite, the optimiser's state is
    finite, and the history has one finite loss per epoch done.

    Raises:
        CheckpointError: Any of these fails; the message names the file and says to delete it
            to start the model afresh.
    """
    fix = "; delete it to start this model afresh"
    check_regular_file(ckpt, "checkpoint", CheckpointError)
    try:
        state = torch.load(ckpt, weights_only=True)
    except Exception as exc:
        raise CheckpointError(
            f"cannot read checkpoint {ckpt} ({type(exc).__name__}): expected a checkpoint "
            f"written by humanlike op3 train{fix}"
        ) from None
    if not isinstance(state, dict) or any(k not in state for k in _CKPT_KEYS):
        got = sorted(state) if isinstance(state, dict) else type(state).__name__
        raise CheckpointError(
            f"checkpoint {ckpt}: expected the entries {list(_CKPT_KEYS)}, got {got}{fix}"
        )
    if state["key"] != key:
        raise CheckpointError(
            f"checkpoint {ckpt} belongs to another configuration; use another --out or delete it"
        )
    epoch, train_s, hist = state["epoch"], state["train_s"], state["hist"]
    if isinstance(epoch, bool) or not isinstance(epoch, int) or not 0 <= epoch <= cfg.epochs:
        raise CheckpointError(
            f"checkpoint {ckpt}: expected epoch in 0..{cfg.epochs}, got {epoch!r}{fix}"
        )
    if not isinstance(train_s, (int, float)) or not (math.isfinite(train_s) and train_s >= 0):
        raise CheckpointError(f"checkpoint {ckpt}: expected train_s >= 0 [s], got {train_s!r}{fix}")
    ok_hist = isinstance(hist, dict) and set(hist) == {"train", "val"}
    ok_hist = ok_hist and all(
        isinstance(h, list)
        and len(h) == epoch
        and all(isinstance(v, (int, float)) and math.isfinite(v) for v in h)
        for h in hist.values()
    )
    if not ok_hist:
        raise CheckpointError(
            f"checkpoint {ckpt}: expected a history of {epoch} finite train and val losses{fix}"
        )
    if not isinstance(state["net"], dict):
        raise CheckpointError(f"checkpoint {ckpt}: expected the weights as a dict{fix}")
    check_state(state["net"], net.state_dict(), f"checkpoint {ckpt}")
    opt_tensors = [
        v
        for s in (state["opt"].get("state", {}) if isinstance(state["opt"], dict) else {}).values()
        if isinstance(s, dict)
        for v in s.values()
        if isinstance(v, torch.Tensor)
    ]
    if any(t.is_floating_point() and not bool(torch.isfinite(t).all()) for t in opt_tensors):
        raise CheckpointError(f"checkpoint {ckpt}: expected a finite optimiser state{fix}")
    try:
        net.load_state_dict(state["net"])
        opt.load_state_dict(state["opt"])
        gen.set_state(state["gen"])
        order_rng.bit_generator.state = state["order_rng"]
        if "torch_rng" in state:  # dropout draws from torch's global generator
            torch.set_rng_state(state["torch_rng"])
    except (RuntimeError, ValueError, TypeError, KeyError, IndexError) as exc:
        raise CheckpointError(
            f"checkpoint {ckpt}: optimiser or generator state does not fit this run "
            f"({type(exc).__name__}){fix}"
        ) from None
    return hist, float(train_s), epoch


def _train_one(cfg: Op3TrainConfig, m: int, train: Op3Dataset, out: Path) -> dict[str, Any]:
    """Train model ``m``; resumes from ``out/checkpoints/model{m}_{joint}.pt`` if present."""
    y_all = train.labels(cfg.joint, cfg.lookahead)
    rng = np.random.default_rng(cfg.seed)
    tr_idx, va_idx = split_indices(len(train), cfg.augment.val_fraction, rng)
    over = tr_idx[
        oversample_rare(
            y_all[tr_idx], cfg.augment.oversample_bins, cfg.augment.oversample_fraction, rng
        )
    ]
    torch.manual_seed(cfg.seed + m)
    net = build_model(m, (3, cfg.height, cfg.width))
    net.set_label_stats(float(y_all[tr_idx].mean()), float(max(y_all[tr_idx].std(), 1e-3)))
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    gen = torch.Generator().manual_seed(cfg.seed * 1000 + m)
    order_rng = np.random.default_rng(cfg.seed * 1000 + m)
    hist: dict[str, list[float]] = {"train": [], "val": []}
    train_s, start_epoch = 0.0, 0
    ckpt = out / "checkpoints" / f"model{m}_{cfg.joint}.pt"
    key = _config_key(cfg, m)
    if cfg.checkpoint and (ckpt.exists() or ckpt.is_symlink()):
        hist, train_s, start_epoch = _resume(ckpt, key, cfg, net, opt, gen, order_rng)
    n_batches = math.ceil(len(over) / cfg.batch_size)
    bar = None
    if cfg.progress:
        from tqdm import tqdm

        bar = tqdm(
            total=cfg.epochs * n_batches,
            initial=start_epoch * n_batches,
            desc=f"model {m} [{cfg.joint}]",
            unit="batch",
        )
    for epoch in range(start_epoch, cfg.epochs):
        t0 = time.perf_counter()
        net.train()
        perm = over[order_rng.permutation(len(over))]
        total, count = 0.0, 0
        for b in range(n_batches):
            idx = np.sort(perm[b * cfg.batch_size : (b + 1) * cfg.batch_size])
            x = augment_batch(to_tensor(train.images[idx]), cfg.augment, gen)
            y = add_label_noise(torch.from_numpy(y_all[idx]).float(), cfg.augment.label_noise, gen)
            opt.zero_grad()
            loss = torch.mean((net(x) - y) ** 2)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
            count += len(idx)
            if bar is not None:
                bar.update(1)
                bar.set_postfix(loss=f"{total / count:.4g}")
        hist["train"].append(total / count)
        hist["val"].append(_mse(net, train.images[va_idx], y_all[va_idx]))
        train_s += time.perf_counter() - t0
        if cfg.checkpoint:
            ckpt.parent.mkdir(parents=True, exist_ok=True)
            with atomic_path(ckpt) as tmp:
                torch.save(
                    {
                        "key": key,
                        "net": net.state_dict(),
                        "opt": opt.state_dict(),
                        "gen": gen.get_state(),
                        "order_rng": order_rng.bit_generator.state,
                        "torch_rng": torch.get_rng_state(),
                        "hist": hist,
                        "train_s": train_s,
                        "epoch": epoch + 1,
                    },
                    tmp,
                )
    if bar is not None:
        bar.close()
    return {
        "net": net,
        "hist": hist,
        "train_s": train_s,
        "n_train": int(len(over)),
        "n_val": int(len(va_idx)),
        "label_mean": float(net.label_mean),
        "label_std": float(net.label_std),
    }


def run_training(cfg: Op3TrainConfig, out: str | Path) -> dict[str, Any]:
    """Train ``cfg.models`` and write the report into ``out``.

    Args:
        cfg: The run (see :func:`preset`).
        out: Output folder (created).

    Returns:
        The content of ``results.json``: ``{"config", "resolution", "models": {"<m>":
        {"train_loss", "val_loss", "n_params", "train_s", "test_s", ...}}, ...}``.
    """
    cfg.validate()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if cfg.threads:
        torch.set_num_threads(int(cfg.threads))
    train, test = _data(cfg, out)
    y_test = test.labels(cfg.joint, cfg.lookahead)
    results: dict[str, Any] = {
        "config": asdict(cfg),
        "joint": cfg.joint,
        "resolution": [cfg.height, cfg.width],
        "n_images": len(train),
        "n_test_images": len(test),
        "test_object": TEST_OBJECT,
        "torch_threads": torch.get_num_threads(),
        "torch_version": torch.__version__,
        "load_avg_start": _load_avg(),
        "models": {},
        "test": {"real": y_test.tolist(), "pred": {}},
    }
    for m in cfg.models:
        r = _train_one(cfg, m, train, out)
        net = r["net"]
        t0 = time.perf_counter()
        pred = predict(net, test.images)
        test_s = time.perf_counter() - t0
        save_model(
            net,
            out / "models" / f"model{m}_{cfg.joint}.safetensors",
            {
                "joint": cfg.joint,
                "resolution": [cfg.height, cfg.width],
                "label_mean": r["label_mean"],
                "label_std": r["label_std"],
                "preset": cfg.preset,
                "lookahead": cfg.lookahead,
            },
        )
        results["models"][str(m)] = {
            "kind": "CNN-LSTM" if m >= 4 else "CNN",
            "train_loss": r["hist"]["train"][-1],
            "val_loss": r["hist"]["val"][-1],
            "n_params": net.n_params(),
            "train_s": r["train_s"],
            "test_s": test_s,
            "test_mse": float(np.mean((pred - y_test) ** 2)),
            "history": r["hist"],
            "n_train": r["n_train"],
            "n_val": r["n_val"],
        }
        results["test"]["pred"][str(m)] = pred.tolist()
        results["load_avg_end"] = _load_avg()
        atomic_write_text(out / "results.json", json.dumps(results, indent=1))
    write_report(results, out)
    return results
