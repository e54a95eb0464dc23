"""Training of Models 1-6 on rendered OP3 demonstrations, and the report of Tables 7/8.

``run_training(preset("small", joint="roll"), "out/")`` generates (or reuses) the demonstrations
and the held-out orange-ball test manipulation, trains each model with Adam on the MSE loss
(batch 8), and writes ``results.json``, ``report.md``, ``loss_curves.png`` and
``test_predictions.png`` (see :mod:`humanlike.op3.report`). With ``checkpoint=True`` each model's
state is saved after every epoch (weights, optimiser, and every random generator's state) and
a rerun of the same command resumes where it stopped, to the numbers an uninterrupted run gives.

Each model is one job of :func:`humanlike.parallel.map_jobs` (``backend=``): by default they run
one after the other in this process, as before; ``Backend(workers=N)`` trains N at a time in a
local process pool, ``Backend("dask", ...)`` on a Dask cluster. A job reads the demonstrations
from ``out/data`` (written here first: Dask workers on other machines need ``out`` on a shared
file system, as the checkpoints do) and returns plain data (losses, the weights as arrays, the
test predictions); the model files and the report are written here.

``device`` (``"cpu"``, ``"cuda"``, ``"cuda:N"`` or ``"auto"``: CUDA where torch sees one) places
the training; ``amp`` its mixed precision: ``"auto"`` is float16 autocast with gradient scaling
on CUDA (the paper's Titan X class of GPU runs convolutions in half precision much faster) and
full float32 on the CPU (where float16 is slower); ``"fp16"``, ``"bf16"`` or ``"off"`` force
one. Augmentation and batch order are drawn on the CPU in every case, so a CUDA run sees the
same batches as a CPU run.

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

from humanlike._checks import check_int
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
    LABEL_JOINTS,
    Op3Dataset,
    generate_dataset,
    load_dataset,
    save_dataset,
)
from humanlike.op3.exceptions import CheckpointError, ImageShapeError
from humanlike.op3.models import Op3Net, build_model, check_state, model_config, save_model
from humanlike.op3.paper import (
    PAPER_BATCH_SIZE,
    PAPER_EPOCHS,
    PAPER_N_IMAGES,
    PAPER_RESOLUTION,
)
from humanlike.op3.report import write_report
from humanlike.op3.scene import TEST_OBJECT, TRAIN_OBJECTS
from humanlike.parallel import Backend, map_jobs

__all__ = [
    "AMP_MODES",
    "DEVICES",
    "MAX_SEED",
    "Op3TrainConfig",
    "PRESETS",
    "amp_dtype",
    "preset",
    "resolve_device",
    "run_training",
    "to_tensor",
    "predict",
]

DEVICES = ("cpu", "cuda", "auto")
"""The ``device`` choices (``"cuda:N"`` names one GPU)."""

MAX_SEED = 2**32 - 1
"""The largest training seed (its generators are seeded with ``seed * 1000 + model``)."""

AMP_MODES = ("auto", "off", "fp16", "bf16")
"""The ``amp`` choices: auto (float16 on CUDA, off on the CPU), off, float16, bfloat16."""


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
        seed: Seed of data generation, split, initialisation and augmentation, in
            ``0..MAX_SEED``.
        augment: Augmentation settings.
        checkpoint: Save each model after every epoch and resume from it.
        threads: ``torch.set_num_threads`` for the run (None: leave torch's default).
        progress: Show tqdm progress bars (rendering, and per model the batches; with
            models trained in parallel, one bar over the models as they finish).
        preset: Name of the preset this config came from (report only).
        lookahead: 0 (the paper): label = the joint position recorded with the image; k > 0
            (ours, for the closed loop): the position k key presses later.
        device: ``"cpu"``, ``"cuda"``, ``"cuda:N"`` or ``"auto"`` (CUDA where available).
        amp: Mixed precision: ``"auto"`` (float16 autocast and gradient scaling on CUDA, off on
            the CPU), ``"off"``, ``"fp16"`` or ``"bf16"``.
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
    device: str = "cpu"
    amp: str = "auto"

    def validate(self) -> None:
        """Raise :class:`InvalidInputError` for an impossible configuration.

        Everything that would fail only after the demonstrations were rendered (minutes to an
        hour) is checked here first: the types of the numbers, the seed's range, each model
        once, and that every model accepts ``height x width`` images.
        """
        if self.joint not in ("roll", "pitch"):
            raise InvalidInputError(f"expected joint 'roll' or 'pitch', got {self.joint!r}")
        models = self.models
        if (
            not isinstance(models, (tuple, list))
            or not models
            or any(
                isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m not in range(1, 7)
                for m in models
            )
        ):
            raise InvalidInputError(
                f"expected models as a tuple of model numbers from 1..6, got {models!r}"
            )
        if len(set(models)) != len(models):
            raise InvalidInputError(f"expected each model once, got {tuple(models)}")
        optional = ("n_test_images", "threads")
        for name in ("n_images", "epochs", "batch_size", "height", "width", "seed", "lookahead",
                     *optional):  # fmt: skip
            v = getattr(self, name)
            if v is None and name in optional:
                continue
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
                what = "an integer or None" if name in optional else "an integer"
                raise InvalidInputError(f"expected {name} {what}, got {v!r}")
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
        lr = self.lr
        if isinstance(lr, bool) or not isinstance(lr, (int, float, np.floating, np.integer)):
            raise InvalidInputError(f"expected lr > 0, got {lr!r}")
        if not (math.isfinite(lr) and lr > 0):
            raise InvalidInputError(f"expected lr > 0, got {lr}")
        if self.seed < 0:
            raise InvalidInputError(f"expected seed >= 0, got {self.seed}")
        if self.seed > MAX_SEED:
            # the generators are seeded with seed * 1000 + model, which torch takes up to 2**64
            raise InvalidInputError(f"expected seed <= {MAX_SEED} (2**32 - 1), got {self.seed}")
        if self.threads is not None and self.threads < 1:
            raise InvalidInputError(f"expected threads >= 1 or None, got {self.threads}")
        if not isinstance(self.augment, AugmentConfig):
            raise InvalidInputError(
                f"expected augment an AugmentConfig, got {type(self.augment).__name__}"
            )
        for m in models:  # an input too small for a model: refused before any rendering
            model_config(int(m), (3, int(self.height), int(self.width)))
        dev = str(self.device)
        if dev not in DEVICES and not (dev.startswith("cuda:") and dev[5:].isdigit()):
            raise InvalidInputError(
                f"expected device among {DEVICES} or 'cuda:N', got {self.device!r}"
            )
        if self.amp not in AMP_MODES:
            raise InvalidInputError(f"expected amp among {AMP_MODES}, got {self.amp!r}")


def resolve_device(name: str) -> torch.device:
    """The torch device of a ``device`` choice; ``"auto"`` is CUDA where torch sees one.

    Raises:
        InvalidInputError: A CUDA device was asked for and torch sees none (or not that one).
    """
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    dev = torch.device(name)
    if dev.type == "cuda":
        n = torch.cuda.device_count() if torch.cuda.is_available() else 0
        if n == 0 or (dev.index or 0) >= n:
            raise InvalidInputError(
                f"expected a CUDA device for device {name!r}, got {n} visible to torch "
                f"{torch.__version__}; use device 'auto' or 'cpu'"
            )
    return dev


def amp_dtype(amp: str, device: torch.device) -> torch.dtype | None:
    """The autocast dtype of an ``amp`` choice on ``device`` (None: full float32)."""
    if amp == "auto":
        return torch.float16 if device.type == "cuda" else None
    return {"off": None, "fp16": torch.float16, "bf16": torch.bfloat16}[amp]


PRESETS: dict[str, dict[str, Any]] = {
    # The paper's resolution, data size and 20 epochs: hours on a CPU, hence checkpoints.
    "paper": {
        "height": PAPER_RESOLUTION[0],
        "width": PAPER_RESOLUTION[1],
        "n_images": PAPER_N_IMAGES,
        "epochs": PAPER_EPOCHS,
        "checkpoint": True,
    },
    # 27 min wall for six models with one torch thread on a shared 2-core machine (docs/op3.md).
    "small": {"height": 240, "width": 426, "n_images": 1200, "epochs": 12, "checkpoint": True},
    # Under a minute with the rendering (49 s for six models, docs/op3.md): for tests and a
    # first look. Not meaningful numbers.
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


def _check_images(images: object) -> np.ndarray:
    a = np.asarray(images)
    if a.dtype != np.uint8 or a.ndim != 4 or a.shape[3] != 3:
        raise ImageShapeError(
            f"expected images uint8 of shape (N, H, W, 3), got {a.dtype} {a.shape}"
        )
    return a


def to_tensor(images: np.ndarray) -> torch.Tensor:
    """``uint8`` images ``(N, H, W, 3)`` -> float tensor ``(N, 3, H, W)`` in [0, 1].

    Raises:
        ImageShapeError: The images are not ``uint8`` of shape ``(N, H, W, 3)`` (float images
            would be scaled by 1/255 a second time).
    """
    images = _check_images(images)
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0


@torch.no_grad()
def predict(net: Op3Net, images: np.ndarray, batch_size: int = 32) -> np.ndarray:
    """Joint positions [rad], shape ``(N,)``, predicted from ``uint8`` images ``(N, H, W, 3)``.

    Runs in float32 on the device of ``net``'s weights.

    Args:
        net: A model of :func:`~humanlike.op3.models.build_model` or ``load_model``.
        images: RGB images, ``uint8``, shape ``(N, H, W, 3)`` with ``(H, W)`` the model's.
        batch_size: Images per forward pass (>= 1).

    Raises:
        ImageShapeError: The images are not ``uint8`` of shape ``(N, H, W, 3)`` (float images
            would be scaled by 1/255 a second time) or do not match the model's input size.
        InvalidInputError: ``net`` is not an OP3 model or ``batch_size`` is not an integer >= 1.
    """
    if not isinstance(net, Op3Net):
        raise InvalidInputError(f"Expected net as an OP3 model (Op3Net), got {type(net).__name__}")
    batch_size = check_int(batch_size, "batch_size", 1)
    images = _check_images(images)
    was = net.training
    net.eval()
    dev = next(net.parameters()).device
    out = [
        net(to_tensor(images[i : i + batch_size]).to(dev)).float().cpu().numpy()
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
    for k in ("models", "threads", "progress", "checkpoint", "device", "amp"):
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
    scaler: torch.amp.GradScaler | None = None,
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
        state = torch.load(ckpt, weights_only=True, map_location="cpu")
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
    check_state(state["net"], net.state_dict(), f"checkpoint {ckpt}")  # dtypes, shapes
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
        dev = next(net.parameters()).device
        if "cuda_rng" in state and dev.type == "cuda":  # ... on CUDA from the device's one
            torch.cuda.set_rng_state(state["cuda_rng"], dev)
        if scaler is not None and state.get("scaler"):
            scaler.load_state_dict(state["scaler"])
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
    device = resolve_device(cfg.device)
    net = build_model(m, (3, cfg.height, cfg.width))
    net.set_label_stats(float(y_all[tr_idx].mean()), float(max(y_all[tr_idx].std(), 1e-3)))
    net.to(device)
    if device.type == "cuda":
        torch.cuda.manual_seed(cfg.seed + m)  # dropout on the device draws from its generator
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr)
    dtype = amp_dtype(cfg.amp, device)
    # gradient scaling keeps float16 gradients from underflowing; bfloat16 needs none
    scaler = torch.amp.GradScaler(device.type, enabled=dtype == torch.float16)
    gen = torch.Generator().manual_seed(cfg.seed * 1000 + m)
    order_rng = np.random.default_rng(cfg.seed * 1000 + m)
    hist: dict[str, list[float]] = {"train": [], "val": []}
    train_s, start_epoch = 0.0, 0
    ckpt = out / "checkpoints" / f"model{m}_{cfg.joint}.pt"
    key = _config_key(cfg, m)
    if cfg.checkpoint and (ckpt.exists() or ckpt.is_symlink()):
        hist, train_s, start_epoch = _resume(ckpt, key, cfg, net, opt, gen, order_rng, scaler)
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
            x, y = x.to(device), y.to(device)  # drawn on the CPU: the same batches anywhere
            opt.zero_grad()
            with torch.autocast(
                device.type, dtype=dtype or torch.float32, enabled=dtype is not None
            ):
                pred = net(x)
            loss = torch.mean((pred.float() - y) ** 2)
            scaler.scale(loss).backward()
            scaler.step(opt)
            scaler.update()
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
                        **(
                            {"cuda_rng": torch.cuda.get_rng_state(device)}
                            if device.type == "cuda"
                            else {}
                        ),
                        "scaler": scaler.state_dict() if scaler.is_enabled() else {},
                        "hist": hist,
                        "train_s": train_s,
                        "epoch": epoch + 1,
                    },
                    tmp,
                )
    if bar is not None:
        bar.close()
    net.to("cpu")
    return {
        "net": net,
        "hist": hist,
        "train_s": train_s,
        "n_train": int(len(over)),
        "n_val": int(len(va_idx)),
        "label_mean": float(net.label_mean),
        "label_std": float(net.label_std),
    }


_JOB_DATA: dict[str, tuple[Op3Dataset, Op3Dataset]] = {}  # per process: data of a run folder


def _data_key(cfg: Op3TrainConfig, out: Path) -> str:
    return f"{out.resolve()}|{cfg.height}x{cfg.width}|{cfg.n_images}|{cfg.n_test_images}|{cfg.seed}"


def _model_job(shared: dict[str, Any], m: int) -> dict[str, Any]:
    """Train model ``m`` where it landed and test it: plain data back (weights as arrays)."""
    cfg: Op3TrainConfig = shared["cfg"]
    out = Path(shared["out"])
    key = _data_key(cfg, out)
    if key not in _JOB_DATA:
        _JOB_DATA.clear()
        _JOB_DATA[key] = _data(cfg, out)  # written by run_training: here it is read
    train, test = _JOB_DATA[key]
    r = _train_one(cfg, m, train, out)
    net = r.pop("net")
    t0 = time.perf_counter()
    pred = predict(net, test.images)
    r["test_s"] = time.perf_counter() - t0
    r["pred"] = pred.tolist()
    r["n_params"] = net.n_params()
    r["state"] = {k: v.detach().cpu().numpy() for k, v in net.state_dict().items()}
    r["torch_threads"] = torch.get_num_threads()
    return r


def run_training(
    cfg: Op3TrainConfig, out: str | Path, *, backend: Backend | None = None
) -> dict[str, Any]:
    """Train ``cfg.models`` and write the report into ``out``.

    Args:
        cfg: The run (see :func:`preset`).
        out: Output folder (created).
        backend: Where the models train, one job each (:class:`humanlike.parallel.Backend`);
            default: one after the other in this process with ``cfg.threads`` torch threads,
            as before. A local pool or Dask ``LocalCluster`` without ``cfg.threads`` gives each
            job the cores divided by the workers. The numbers do not depend on it at equal
            threads (each model seeds its own generators).

    Returns:
        The content of ``results.json``: ``{"config", "resolution", "models": {"<m>":
        {"train_loss", "val_loss", "n_params", "train_s", "test_s", ...}}, ...}``.

    Raises:
        InvalidInputError: A CUDA device asked for where torch sees none (before any work), or
            training labels that are all equal (a lookahead past every episode's end; after
            the rendering, whose files are kept, before any training).
        humanlike.parallel.JobError: Models whose training raised (the others are saved).
    """
    cfg.validate()
    resolve_device(cfg.device)  # a missing GPU fails now, not in a worker
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if backend is None:
        backend = Backend(workers=1, threads=cfg.threads)
    elif backend.threads == 1 and cfg.threads is None and backend.kind == "local":
        n = max(1, (os.cpu_count() or 1) // max(1, min(backend.n_workers(), len(cfg.models))))
        backend = replace(backend, threads=n)
    elif cfg.threads is not None:
        backend = replace(backend, threads=cfg.threads)
    inline = backend.kind == "local" and (backend.n_workers() == 1 or len(cfg.models) == 1)
    if cfg.threads and inline:
        torch.set_num_threads(int(cfg.threads))
    train, test = _data(cfg, out)
    y_all = train.labels(cfg.joint, cfg.lookahead)
    if np.ptp(y_all) == 0.0:  # nothing to learn: a lookahead past every episode's end, say
        longest = int(np.bincount(train.episode).max())
        raise InvalidInputError(
            f"expected {LABEL_JOINTS[cfg.joint]} labels that vary, got all {len(y_all)} equal "
            f"to {y_all[0]:.4f} rad (lookahead {cfg.lookahead}; the longest episode here has "
            f"{longest} frames)"
        )
    y_test = test.labels(cfg.joint, cfg.lookahead)
    job_cfg = cfg if inline else replace(cfg, progress=False)  # no bars from the workers
    shared = {"cfg": job_cfg, "out": str(out)}
    if inline:  # the data just read serve the jobs run here
        _JOB_DATA.clear()
        _JOB_DATA[_data_key(cfg, out)] = (train, test)
    results: dict[str, Any] = {
        "config": asdict(cfg),
        "joint": cfg.joint,
        "resolution": [cfg.height, cfg.width],
        "n_images": len(train),
        "n_test_images": len(test),
        "test_object": TEST_OBJECT,
        "torch_threads": torch.get_num_threads(),
        "torch_version": torch.__version__,
        "device": str(resolve_device(cfg.device)),
        "amp": str(amp_dtype(cfg.amp, resolve_device(cfg.device)) or "off").replace("torch.", ""),
        "backend": backend.describe(),
        "load_avg_start": _load_avg(),
        "models": {},
        "test": {"real": y_test.tolist(), "pred": {}},
    }

    def done(i: int, r: dict[str, Any]) -> None:
        m = cfg.models[i]
        net = build_model(m, (3, cfg.height, cfg.width))
        net.load_state_dict({k: torch.from_numpy(v) for k, v in r["state"].items()})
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
        results["torch_threads"] = r["torch_threads"]
        results["models"][str(m)] = {
            "kind": "CNN-LSTM" if m >= 4 else "CNN",
            "train_loss": r["hist"]["train"][-1],
            "val_loss": r["hist"]["val"][-1],
            "n_params": r["n_params"],
            "train_s": r["train_s"],
            "test_s": r["test_s"],
            "test_mse": float(np.mean((np.asarray(r["pred"]) - y_test) ** 2)),
            "history": r["hist"],
            "n_train": r["n_train"],
            "n_val": r["n_val"],
        }
        results["test"]["pred"][str(m)] = r["pred"]
        results["load_avg_end"] = _load_avg()
        # in the models' order, whichever finished first
        results["models"] = {str(k): results["models"][str(k)] for k in cfg.models
                             if str(k) in results["models"]}  # fmt: skip
        results["test"]["pred"] = {str(k): results["test"]["pred"][str(k)] for k in cfg.models
                                   if str(k) in results["test"]["pred"]}  # fmt: skip
        atomic_write_text(out / "results.json", json.dumps(results, indent=1))

    bar = None
    if cfg.progress and not inline:  # the workers show no bars: one step per finished model
        from tqdm import tqdm

        bar = tqdm(total=len(cfg.models), desc=f"models [{cfg.joint}]", unit="model")

    def done_and_shown(i: int, r: dict[str, Any]) -> None:
        done(i, r)
        if bar is not None:
            bar.set_postfix_str(f"model {cfg.models[i]} val {r['hist']['val'][-1]:.4g}")
            bar.update(1)

    try:
        map_jobs(
            _model_job,
            list(cfg.models),
            shared,
            backend=backend,
            names=[f"op3 model {m} [{cfg.joint}]" for m in cfg.models],
            on_done=done_and_shown,
        )
    finally:
        if bar is not None:
            bar.close()
    write_report(results, out)
    return results
