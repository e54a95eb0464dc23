"""Models 1-6 of the OP3 paper: CNN and CNN-LSTM regressors of one shoulder joint from an image.

The architecture follows the table of SPEC.md section 2 exactly: four stride-2 convolutions with
12, 24, 36, 48 maps (ReLU after each), a 2x2/stride-2 max-pool after the second and the fourth,
dropout after the second pool, then either a flatten (Models 1-3) or an LSTM of 36 units over the
rows of the last feature map (Models 4-6, "TimeDistributed flatten": each of the ``H`` rows is one
time step of ``W * 48`` features), and the dense head 100-50-30-1 (ReLU after each hidden layer,
linear output). Convolutions use no padding. The numbers are those of :mod:`humanlike.op3.paper`;
at the paper's input 3 x 360 x 640 the parameter counts equal its ``PAPER_PARAMS``.

The input size is configurable (``Op3ModelConfig.input_shape``): the convolution weights do not
depend on it, but the feature map after pool 2, hence the flatten width (Models 1-3), the LSTM's
input width and number of time steps (Models 4-6) and the parameter count, do. Inputs smaller
than the receptive chain allows (about 145 px on each side for the 5x5 models) are refused.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from humanlike._checks import check_int, check_range
from humanlike._io import as_path, atomic_path, check_regular_file, make_output_file
from humanlike.exceptions import InvalidInputError
from humanlike.op3.exceptions import CheckpointError, ImageShapeError
from humanlike.op3.paper import (
    PAPER_DENSE,
    PAPER_INPUT,
    PAPER_KERNELS,
    PAPER_LSTM_HIDDEN,
    PAPER_MAPS,
    PAPER_PARAMS,
)
from humanlike.op3.render import MAX_IMAGE_SIDE

__all__ = [
    "Op3ModelConfig",
    "Op3Net",
    "model_config",
    "build_model",
    "summarize",
    "save_model",
    "load_model",
    "check_state",
    "MAX_IMAGE_SIDE",
]

_OVERRIDABLE = ("maps", "stride", "pool", "dropout", "lstm_hidden", "dense")

_FORMAT = "humanlike.op3.model/2"  # 2: label_mean/label_std buffers


@dataclass
class Op3ModelConfig:
    """Configuration of one of the six models (defaults: Model 1 at the paper's input).

    Attributes:
        model: Model number 1-6 of the paper (4-6 are the CNN-LSTM versions of 1-3).
        input_shape: ``(3, height, width)`` of the input image [px].
        maps: Feature maps of the four convolutions.
        kernels: ``(kh, kw)`` of the four convolutions.
        stride: Stride of every convolution.
        pool: Size and stride of both max-pools.
        dropout: Dropout probability after pool 2 (the paper does not give it; 0.25 is ours).
        lstm: Whether an LSTM over the feature-map rows replaces the flatten.
        lstm_hidden: LSTM units.
        dense: Hidden widths of the dense head (the output layer of width 1 follows).
    """

    model: int = 1
    input_shape: tuple[int, int, int] = PAPER_INPUT
    maps: tuple[int, int, int, int] = PAPER_MAPS
    kernels: tuple[tuple[int, int], ...] = field(default_factory=lambda: PAPER_KERNELS[1])
    stride: int = 2
    pool: int = 2
    dropout: float = 0.25
    lstm: bool = False
    lstm_hidden: int = PAPER_LSTM_HIDDEN
    dense: tuple[int, ...] = PAPER_DENSE

    def feature_shape(self) -> tuple[int, int, int]:
        """``(channels, rows, cols)`` after pool 2 for ``input_shape``.

        Raises:
            InvalidInputError: The input is too small for the convolution chain.
        """
        _, h, w = self.input_shape
        shapes = []
        for i, (kh, kw) in enumerate(self.kernels):
            h = (h - kh) // self.stride + 1
            w = (w - kw) // self.stride + 1
            if i in (1, 3):
                h, w = h // self.pool, w // self.pool
            shapes.append((h, w))
            if h < 1 or w < 1:
                raise InvalidInputError(
                    f"input_shape {self.input_shape} is too small for Model {self.model}: the "
                    f"feature map vanishes after layer {i + 1} (sizes {shapes}); expected at "
                    f"least about 145 x 145 px for 5x5 kernels"
                )
        return self.maps[3], h, w


def model_config(
    model: int, input_shape: tuple[int, int, int] = PAPER_INPUT, **kw: Any
) -> Op3ModelConfig:
    """The configuration of Model ``model`` (1-6) of the paper at ``input_shape``.

    Args:
        model: Model number 1-6.
        input_shape: ``(3, height, width)`` [px], each side in ``1..MAX_IMAGE_SIDE``.
        **kw: Other :class:`Op3ModelConfig` fields (``maps``, ``stride``, ``pool``,
            ``dropout``, ``lstm_hidden``, ``dense``); the kernels and ``lstm`` follow from
            ``model``.

    Raises:
        InvalidInputError: ``model`` is not 1-6, ``input_shape`` is not ``(3, H, W)`` with
            sides in ``1..MAX_IMAGE_SIDE`` or is too small for the convolutions, or a keyword
            is unknown, fixed by ``model`` or out of its range.
    """
    if (
        isinstance(model, bool)
        or not isinstance(model, (int, np.integer))
        or model not in PAPER_PARAMS
    ):
        raise InvalidInputError(f"expected a model number in 1..6, got {model!r}")
    model = int(model)
    try:
        items = list(input_shape)
    except TypeError:
        items = []
    if (
        len(items) != 3
        or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) for s in items)
        or int(items[0]) != 3
        or min(int(s) for s in items) < 1
    ):
        raise InvalidInputError(f"expected input_shape (3, height, width), got {input_shape!r}")
    if max(int(s) for s in items[1:]) > MAX_IMAGE_SIDE:
        raise InvalidInputError(
            f"expected input_shape (3, height, width) with sides of at most {MAX_IMAGE_SIDE} px, "
            f"got {input_shape!r}"
        )
    shape = (int(items[0]), int(items[1]), int(items[2]))
    unknown = sorted(set(kw) - set(_OVERRIDABLE))
    if unknown:
        raise InvalidInputError(
            f"expected model options among {list(_OVERRIDABLE)} (model {model} fixes the "
            f"kernels and the LSTM), got {unknown}"
        )
    kw = dict(kw)
    if "dropout" in kw:
        kw["dropout"] = check_range(kw["dropout"], "dropout", 0.0, 1.0, hi_open=True)
    for name in ("stride", "pool"):
        if name in kw:
            kw[name] = check_int(kw[name], name, 1, 16)
    if "lstm_hidden" in kw:
        kw["lstm_hidden"] = check_int(kw["lstm_hidden"], "lstm_hidden", 1, 4096)
    for name, n, hi in (("maps", 4, 4096), ("dense", None, 65536)):
        if name in kw:
            v = kw[name]
            ok = isinstance(v, (tuple, list)) and (n is None or len(v) == n) and len(v) <= 16
            if not ok or any(
                isinstance(x, bool) or not isinstance(x, (int, np.integer)) or not 1 <= x <= hi
                for x in v
            ):
                size = f"{n} " if n is not None else "up to 16 "
                raise InvalidInputError(
                    f"Expected {name} as a sequence of {size}integers in 1..{hi}, got {v!r}"
                )
            kw[name] = tuple(int(x) for x in v)
    base = (model - 1) % 3 + 1
    cfg = Op3ModelConfig(
        model=model, input_shape=shape, kernels=PAPER_KERNELS[base], lstm=model >= 4, **kw
    )
    cfg.feature_shape()  # validates the size
    return cfg


class Op3Net(nn.Module):
    """One of Models 1-6: images ``(N, 3, H, W)`` in [0, 1] -> joint position [rad] ``(N,)``.

    Inside, the image is centred (``x - 0.5``) and the head's output is scaled by the training
    labels' standard deviation and mean (:meth:`set_label_stats`); neither adds parameters.
    """

    def __init__(self, cfg: Op3ModelConfig) -> None:
        super().__init__()
        self.cfg = cfg
        c, h, w = cfg.feature_shape()
        m, k, s = cfg.maps, cfg.kernels, cfg.stride
        self.conv1 = nn.Conv2d(3, m[0], k[0], stride=s)
        self.conv2 = nn.Conv2d(m[0], m[1], k[1], stride=s)
        self.pool1 = nn.MaxPool2d(cfg.pool, stride=cfg.pool)
        self.conv3 = nn.Conv2d(m[1], m[2], k[2], stride=s)
        self.conv4 = nn.Conv2d(m[2], m[3], k[3], stride=s)
        self.pool2 = nn.MaxPool2d(cfg.pool, stride=cfg.pool)
        self.dropout = nn.Dropout(cfg.dropout)
        self.lstm: nn.LSTM | None = None
        if cfg.lstm:
            self.lstm = nn.LSTM(w * c, cfg.lstm_hidden, batch_first=True)
            width = cfg.lstm_hidden
        else:
            width = c * h * w
        layers: list[nn.Module] = []
        for n in cfg.dense:
            layers += [nn.Linear(width, n), nn.ReLU()]
            width = n
        layers.append(nn.Linear(width, 1))
        self.head = nn.Sequential(*layers)
        # Label normalisation (buffers, not parameters: saved with the weights, not counted).
        self.label_mean: torch.Tensor
        self.label_std: torch.Tensor
        self.register_buffer("label_mean", torch.zeros(()))
        self.register_buffer("label_std", torch.ones(()))

    def set_label_stats(self, mean: float, std: float) -> None:
        """Output scaling: the head predicts ``(y - mean) / std``; ``forward`` returns ``y``.

        Args:
            mean: Mean training label [rad].
            std: Standard deviation of the training labels [rad] (> 0).
        """
        if not (math.isfinite(float(mean)) and math.isfinite(float(std)) and std > 0):
            raise InvalidInputError(
                f"expected a finite label mean and a finite positive label std [rad], got "
                f"{mean}, {std}"
            )
        self.label_mean.fill_(float(mean))
        self.label_std.fill_(float(std))

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """Feature map after dropout, ``(N, 48, rows, cols)``."""
        x = torch.relu(self.conv2(torch.relu(self.conv1(x - 0.5))))  # centre the [0, 1] input
        x = self.pool1(x)
        x = torch.relu(self.conv4(torch.relu(self.conv3(x))))
        return self.dropout(self.pool2(x))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Predict the joint position [rad], shape ``(N,)``, from images ``(N, 3, H, W)``.

        Args:
            x: Float images in [0, 1] (a float64 tensor is cast to the weights' dtype).

        Raises:
            ImageShapeError: ``x`` is not a float tensor (a uint8 one would be read as values
                up to 255) or not ``(N, *input_shape)``.
            InvalidInputError: NaN/inf entries.
        """
        if not isinstance(x, torch.Tensor) or not x.is_floating_point():
            what = f"a {x.dtype} tensor" if isinstance(x, torch.Tensor) else type(x).__name__
            raise ImageShapeError(
                f"expected a float image tensor in [0, 1] of shape (N, 3, H, W), got {what}; "
                f"uint8 images (N, H, W, 3) go through humanlike.op3.train.predict or to_tensor"
            )
        if x.dim() != 4 or tuple(x.shape[1:]) != tuple(self.cfg.input_shape):
            raise ImageShapeError(
                f"expected image batch of shape (N, {', '.join(map(str, self.cfg.input_shape))}),"
                f" got {tuple(x.shape)}"
            )
        if not bool(torch.isfinite(x).all()):
            raise InvalidInputError("expected finite image values in [0, 1], got NaN/inf entries")
        x = x.to(self.conv1.weight.dtype)  # float64 images against float32 weights
        f = self.features(x)
        if self.lstm is not None:
            n, c, h, w = f.shape
            seq = f.permute(0, 2, 3, 1).reshape(n, h, w * c)  # rows are the time steps
            out, _ = self.lstm(seq)
            z = out[:, -1]
        else:
            z = f.flatten(1)
        return self.head(z).squeeze(1) * self.label_std + self.label_mean

    def n_params(self) -> int:
        """Number of trainable parameters."""
        return sum(p.numel() for p in self.parameters() if p.requires_grad)


def build_model(model: int, input_shape: tuple[int, int, int] = PAPER_INPUT, **kw: Any) -> Op3Net:
    """Build Model ``model`` (1-6) at ``input_shape``; see :func:`model_config`."""
    return Op3Net(model_config(model, input_shape, **kw))


def summarize(net: Op3Net) -> dict[str, Any]:
    """Layer output shapes and parameter counts of a model (runs one zero image through it).

    Returns:
        ``{"model", "input_shape", "n_params", "layers": [{"name", "output", "params"}, ...]}``
        where ``output`` is the shape without the batch dimension.
    """
    rows: list[dict[str, Any]] = []
    hooks = []
    names = ["conv1", "conv2", "pool1", "conv3", "conv4", "pool2", "dropout"]
    for name in names:
        mod = getattr(net, name)

        def hook(_m, _i, o, name=name, mod=mod):
            rows.append(
                {
                    "name": name,
                    "output": list(o.shape[1:]),
                    "params": sum(p.numel() for p in mod.parameters()),
                }
            )

        hooks.append(mod.register_forward_hook(hook))
    was_training = net.training
    net.eval()
    with torch.no_grad():
        f = net.features(torch.zeros(1, *net.cfg.input_shape))
    for h in hooks:
        h.remove()
    net.train(was_training)
    _, c, h, w = f.shape
    if net.lstm is not None:
        rows.append({"name": "time_distributed_flatten", "output": [h, w * c], "params": 0})
        rows.append(
            {
                "name": "lstm",
                "output": [net.cfg.lstm_hidden],
                "params": sum(p.numel() for p in net.lstm.parameters()),
            }
        )
    else:
        rows.append({"name": "flatten", "output": [c * h * w], "params": 0})
    dense = [m for m in net.head if isinstance(m, nn.Linear)]
    for i, lin in enumerate(dense):
        rows.append(
            {
                "name": f"dense{i + 1}",
                "output": [lin.out_features],
                "params": sum(p.numel() for p in lin.parameters()),
            }
        )
    return {
        "model": net.cfg.model,
        "kind": "CNN-LSTM" if net.cfg.lstm else "CNN",
        "input_shape": list(net.cfg.input_shape),
        "n_params": net.n_params(),
        "layers": rows,
    }


def save_model(net: Op3Net, path: str | Path, meta: dict[str, Any] | None = None) -> Path:
    """Save weights and config (safetensors + JSON metadata) for :func:`load_model`, atomically.

    Args:
        net: The model.
        path: Target file, conventionally ``*.safetensors``.
        meta: Extra JSON-serialisable facts (joint, label normalisation, library version).

    Raises:
        InvalidInputError: ``net`` is not an OP3 model, or ``path`` is not a path, is a folder,
            lies under a file or in a folder that cannot be made or written (checked first).
    """
    from safetensors.torch import save_file

    if not isinstance(net, Op3Net):
        raise InvalidInputError(f"Expected net as an OP3 model (Op3Net), got {type(net).__name__}")
    p = make_output_file(path, "path")
    info = {
        "format": _FORMAT,
        "config": json.dumps(asdict(net.cfg)),
        "meta": json.dumps(meta or {}),
    }
    state = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
    with atomic_path(p) as tmp:
        save_file(state, str(tmp), info)
    return p


def _int_in(raw: dict[str, Any], key: str, lo: int, hi: int, src: str) -> int:
    v = raw[key]
    if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
        raise CheckpointError(f"{src}: expected config {key} an integer in {lo}..{hi}, got {v!r}")
    return v


def _ints(raw: dict[str, Any], key: str, n: int | None, lo: int, hi: int, src: str) -> tuple:
    v = raw[key]
    ok = isinstance(v, list) and (n is None or len(v) == n) and len(v) <= 16
    ok = ok and all(not isinstance(x, bool) and isinstance(x, int) and lo <= x <= hi for x in v)
    if not ok:
        size = f"{n} " if n is not None else "up to 16 "
        raise CheckpointError(
            f"{src}: expected config {key} as a list of {size}integers in {lo}..{hi}, got {v!r}"
        )
    return tuple(v)


def _config_from_json(text: object, src: str) -> Op3ModelConfig:
    """The stored config, every field checked for type and range before any tensor is built."""
    if not isinstance(text, str):
        raise CheckpointError(f"{src}: expected a stored config (JSON text), got none")
    try:
        raw = json.loads(text)
    except ValueError:
        raise CheckpointError(
            f"{src}: expected the stored config as JSON, got invalid JSON"
        ) from None
    if not isinstance(raw, dict):
        raise CheckpointError(f"{src}: expected the stored config as a JSON object, got {raw!r}")
    fields = set(Op3ModelConfig.__dataclass_fields__)
    if set(raw) != fields:
        raise CheckpointError(
            f"{src}: expected config fields {sorted(fields)}, missing "
            f"{sorted(fields - set(raw))}, unknown {sorted(set(raw) - fields)}"
        )
    shape = _ints(raw, "input_shape", 3, 1, MAX_IMAGE_SIDE, src)
    if shape[0] != 3:
        raise CheckpointError(f"{src}: expected config input_shape (3, H, W), got {list(shape)}")
    kernels = raw["kernels"]
    if not (
        isinstance(kernels, list)
        and len(kernels) == 4
        and all(
            isinstance(k, list)
            and len(k) == 2
            and all(not isinstance(x, bool) and isinstance(x, int) and 1 <= x <= 64 for x in k)
            for k in kernels
        )
    ):
        raise CheckpointError(
            f"{src}: expected config kernels as 4 pairs of integers in 1..64, got {kernels!r}"
        )
    dropout = raw["dropout"]
    if (
        isinstance(dropout, bool)
        or not isinstance(dropout, (int, float))
        or not 0.0 <= dropout < 1.0
    ):
        raise CheckpointError(f"{src}: expected config dropout in [0, 1), got {dropout!r}")
    if not isinstance(raw["lstm"], bool):
        raise CheckpointError(f"{src}: expected config lstm true or false, got {raw['lstm']!r}")
    cfg = Op3ModelConfig(
        model=_int_in(raw, "model", 1, 6, src),
        input_shape=shape,  # type: ignore[arg-type]
        maps=_ints(raw, "maps", 4, 1, 4096, src),  # type: ignore[arg-type]
        kernels=tuple(tuple(k) for k in kernels),
        stride=_int_in(raw, "stride", 1, 16, src),
        pool=_int_in(raw, "pool", 1, 16, src),
        dropout=float(dropout),
        lstm=raw["lstm"],
        lstm_hidden=_int_in(raw, "lstm_hidden", 1, 4096, src),
        dense=_ints(raw, "dense", None, 1, 65536, src),
    )
    try:
        cfg.feature_shape()
    except InvalidInputError as exc:
        raise CheckpointError(f"{src}: stored config does not make a model: {exc}") from None
    return cfg


def check_state(
    tensors: dict[str, torch.Tensor], expected: dict[str, torch.Tensor], src: str
) -> None:
    """Check stored tensors against a model's own state: names, shapes, dtypes, finiteness.

    Raises:
        CheckpointError: A missing or unknown tensor, or one of another shape or dtype, or with
            NaN/inf entries; the message names the tensor.
    """
    missing = sorted(set(expected) - set(tensors))
    unknown = sorted(set(tensors) - set(expected))
    if missing or unknown:
        raise CheckpointError(
            f"{src}: weights do not fit the stored config: missing tensors {missing[:8]}, "
            f"unknown tensors {unknown[:8]}"
        )
    for k, ref in expected.items():
        t = tensors[k]
        if not isinstance(t, torch.Tensor):
            raise CheckpointError(f"{src}: expected tensor {k}, got {type(t).__name__}")
        if t.dtype != ref.dtype or tuple(t.shape) != tuple(ref.shape):
            raise CheckpointError(
                f"{src}: expected tensor {k} {ref.dtype} of shape {tuple(ref.shape)}, got "
                f"{t.dtype} {tuple(t.shape)}"
            )
        if t.is_floating_point() and not bool(torch.isfinite(t).all()):
            raise CheckpointError(f"{src}: expected finite values in tensor {k}, got NaN/inf")


def load_model(path: str | Path) -> tuple[Op3Net, dict[str, Any]]:
    """Load a model saved by :func:`save_model`.

    Every stored config value is checked for type and range, and every tensor for its name,
    shape, dtype and finiteness, before the model is used.

    Returns:
        ``(net, meta)`` with ``net`` in eval mode.

    Raises:
        CheckpointError: Missing, not a regular file, corrupt, not an OP3 model file, a missing
            or out-of-range config value, a tensor of the wrong shape or dtype or with NaN/inf,
            a label std that is not positive, or metadata that is not a JSON object.
    """
    from safetensors import safe_open

    p = as_path(path, "OP3 model file", CheckpointError)
    check_regular_file(p, "OP3 model file", CheckpointError)
    try:
        with safe_open(str(p), framework="pt") as f:
            info = f.metadata() or {}
            tensors = {k: f.get_tensor(k) for k in f.keys()}
    except Exception as exc:
        raise CheckpointError(
            f"cannot read OP3 model file {p}: {exc}; expected a safetensors "
            f"file written by humanlike.op3.save_model"
        ) from None
    if info.get("format") != _FORMAT:
        raise CheckpointError(f"{p}: expected format {_FORMAT!r}, got {info.get('format')!r}")
    cfg = _config_from_json(info.get("config"), str(p))
    try:
        meta = json.loads(info.get("meta", "{}"))
    except ValueError:
        meta = None
    if not isinstance(meta, dict):
        raise CheckpointError(f"{p}: expected the stored meta as a JSON object")
    net = Op3Net(cfg)
    check_state(tensors, net.state_dict(), str(p))
    if not float(tensors["label_std"]) > 0.0:
        raise CheckpointError(
            f"{p}: expected a positive label_std [rad], got {float(tensors['label_std'])}"
        )
    net.load_state_dict(tensors)
    net.eval()
    return net, meta
