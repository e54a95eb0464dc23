"""The four model families of the comparison (PyTorch) and their dataclass configs.

* :class:`DCNN` - the paper's network (SPEC.md section 1, Fig. 4): the 6 x 3 homogeneous input of
  Eq. 1 -> Conv 2x2 x 5 ('same') -> BN(5) -> ReLU -> Conv 2x2 x 8 ('same') -> BN(8) -> ReLU ->
  Dropout(0.3) -> Linear(144 -> 1): 364 trainable parameters for 6-D inputs (angle head).
* :class:`FFNN` - one hidden layer of 20 tanh units.
* :class:`CFNN` - cascade-forward: the FFNN plus a direct linear input -> output path.
* :class:`LSTM` - 150 units over a window of the last ``window`` standardised hand poses (the
  current one last), dropout 0.3, linear output.

Every model maps standardised inputs to either one angle offset (``head="angle"``: psi =
wrap(output + psi_center), the paper's single output) or ``(sin psi, cos psi)``
(``head="sincos"``: psi = atan2; the DCNN then has 509 parameters instead of 364).

Defaults chosen on real people (docs/learning.md, "Defaults, chosen on real people";
``examples/select_swivel_defaults.py``, leave-one-subject-out on ue_adl): the sin/cos head, at
most 5 training frames per second of each recording (but at least 5000 frames in all),
well-conditioned frames only, DCNN 15 and FFNN/CFNN 10 epochs, and for 6-D inputs the networks
learn the residual of a comfort prior (``base``). ``head="angle", train_rate_hz=None,
base="none"`` is the paper's set-up.
Optimiser defaults follow the paper: Adam, mini-batch 50; DCNN lr 0.001 with a x0.001 drop
every 500 epochs; LSTM lr 0.01 with a x0.02 drop every 5 epochs (MATLAB piecewise schedules, in
epochs). The paper gives no settings for FFNN/CFNN (MATLAB trains them with Levenberg-Marquardt);
ours are Adam lr 0.01 with a x0.1 drop every 40 epochs.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import torch
from torch import nn

from humanlike._checks import check_int, check_range
from humanlike.exceptions import InvalidInputError

__all__ = [
    "SwivelConfig",
    "DCNNConfig",
    "FFNNConfig",
    "CFNNConfig",
    "LSTMConfig",
    "DCNN",
    "FFNN",
    "CFNN",
    "LSTM",
    "MODEL_KINDS",
    "config_class",
    "build_module",
    "check_config",
]

HEADS = ("angle", "sincos")
BASES = ("auto", "none", "prior")


@dataclass
class SwivelConfig:
    """The settings every swivel model's config shares (the base of ``DCNNConfig`` ...).

    Output head, optimiser, schedule, early stopping, seed and input clipping; each model's
    config adds its architecture. A saved model stores these fields by name in its JSON (with
    its ``kind``, which picks the config class), never the class name.

    Attributes:
        head: ``"sincos"`` (two outputs, squared error on ``(sin psi, cos psi)``; the default,
            better on real people, most on new tasks) or ``"angle"`` (one output, wrap-aware
            squared error; the paper's).
        lr: Adam learning rate.
        batch_size: Mini-batch size.
        lr_drop_factor: Multiply the learning rate by this every ``lr_drop_period`` epochs.
        lr_drop_period: Epochs between learning-rate drops.
        max_epochs: Epochs of training (fewer with early stopping).
        early_stopping: Hold out the last ``val_fraction`` of every training demonstration and
            keep the weights of the best validation epoch; stop after ``patience`` epochs
            without improvement.
        val_fraction: Fraction of each demonstration used for validation (early stopping).
        patience: Epochs without validation improvement before stopping.
        weight_decay: Adam weight decay.
        seed: Seed of the initial weights, shuffling and dropout.
        clip_inputs: At prediction, clip every input feature to the training range (widened by
            5 % on each side): a pose outside what the model has seen gets the prediction of
            the nearest seen one instead of an unbounded extrapolation.
        train_rate_hz: Train on at most this many frames per second of each recording (every
            k-th frame, k from the recording's median sample period; the LSTM's windows keep the
            recording's own rate); None trains on every frame. Psi changes slowly: a 100 Hz
            recording is very redundant, and thinning it costs nothing in accuracy and saves
            the time of the epochs.
        train_min_frames: The thinning keeps at least this many training frames in all (a
            single short recording at 5 Hz would leave a network too few): the step is capped
            at ``n_well_conditioned // train_min_frames``.
        train_well_conditioned: Train only on frames where psi is well conditioned
            (:meth:`humanlike.datasets.Demonstration.well_conditioned`); the others carry
            noise, not information.
        base: ``"prior"`` (a residual model: a :class:`~humanlike.datasets.ComfortPrior` is
            fitted to the training recordings, from
            :meth:`~humanlike.datasets.ComfortPrior.hand_chosen`, and the network learns
            ``psi - prior(x)``; 6-D inputs only), ``"none"`` (the network predicts psi; the
            paper's) or ``"auto"`` (the default: ``"prior"`` for 6-D inputs, ``"none"`` for
            position-only ones; a trained model's config holds what was used).
    """

    head: str = "sincos"
    lr: float = 1e-3
    batch_size: int = 50
    lr_drop_factor: float = 0.001
    lr_drop_period: int = 500
    max_epochs: int = 30
    early_stopping: bool = False
    val_fraction: float = 0.15
    patience: int = 5
    weight_decay: float = 0.0
    seed: int = 0
    clip_inputs: bool = True
    train_rate_hz: float | None = 5.0
    train_min_frames: int = 5000
    train_well_conditioned: bool = True
    base: str = "auto"

    @property
    def n_outputs(self) -> int:
        """1 for the angle head, 2 for the (sin, cos) head."""
        return 1 if self.head == "angle" else 2


@dataclass
class DCNNConfig(SwivelConfig):
    """DCNN (paper Fig. 4). Defaults: Adam lr 0.001, batch 50, drop x0.001 every 500 epochs.

    Attributes:
        channels1: Kernels of the first 2x2 convolution.
        channels2: Kernels of the second 2x2 convolution.
        dropout: Dropout before the fully connected layer.
    """

    channels1: int = 5
    channels2: int = 8
    dropout: float = 0.3
    max_epochs: int = 15


@dataclass
class FFNNConfig(SwivelConfig):
    """Feed-forward network: one hidden layer of ``hidden`` tanh units (ours: Adam lr 0.01)."""

    hidden: int = 20
    lr: float = 1e-2
    lr_drop_factor: float = 0.1
    lr_drop_period: int = 40
    max_epochs: int = 10


@dataclass
class CFNNConfig(FFNNConfig):
    """Cascade-forward network: the FFNN plus a direct linear input -> output connection."""


@dataclass
class LSTMConfig(SwivelConfig):
    """LSTM (paper: 150 units, dropout 0.3, Adam lr 0.01, batch 50, drop x0.02 every 5 epochs).

    Attributes:
        hidden: LSTM units.
        dropout: Dropout on the last hidden state.
        window: Number of past hand poses fed to the LSTM (current included); at 30 Hz the
            default 10 covers the last third of a second.
    """

    hidden: int = 150
    dropout: float = 0.3
    window: int = 10
    lr: float = 1e-2
    lr_drop_factor: float = 0.02
    lr_drop_period: int = 5
    max_epochs: int = 6


MODEL_KINDS = ("dcnn", "ffnn", "cfnn", "lstm")

_CONFIGS: dict[str, type[SwivelConfig]] = {
    "dcnn": DCNNConfig,
    "ffnn": FFNNConfig,
    "cfnn": CFNNConfig,
    "lstm": LSTMConfig,
}


def config_class(kind: str) -> type[SwivelConfig]:
    """The config dataclass of a model kind."""
    return _CONFIGS[kind]


def config_fields(kind: str) -> list[str]:
    """Names of the config fields of a model kind."""
    return [f.name for f in fields(_CONFIGS[kind])]


class DCNN(nn.Module):
    """The paper's DCNN on the ``(n, 1, d, 3)`` homogeneous input (Eq. 1)."""

    def __init__(self, n_features: int, cfg: DCNNConfig) -> None:
        super().__init__()
        # 'same' padding of a 2x2 kernel = one zero row/column after the data (PyTorch's
        # convention for even kernels), done explicitly in forward() (faster than padding="same")
        self.conv1 = nn.Conv2d(1, cfg.channels1, 2)
        self.bn1 = nn.BatchNorm2d(cfg.channels1)
        self.conv2 = nn.Conv2d(cfg.channels1, cfg.channels2, 2)
        self.bn2 = nn.BatchNorm2d(cfg.channels2)
        self.drop = nn.Dropout(cfg.dropout)
        self.fc = nn.Linear(cfg.channels2 * n_features * 3, cfg.n_outputs)

    def forward(self, xh: torch.Tensor) -> torch.Tensor:
        """``(n, 1, d, 3)`` -> ``(n, n_outputs)``."""
        h = torch.relu(self.bn1(self.conv1(nn.functional.pad(xh, (0, 1, 0, 1)))))
        h = torch.relu(self.bn2(self.conv2(nn.functional.pad(h, (0, 1, 0, 1)))))
        return self.fc(self.drop(h.flatten(1)))


class FFNN(nn.Module):
    """One hidden tanh layer on standardised inputs ``(n, d)``."""

    def __init__(self, n_features: int, cfg: FFNNConfig) -> None:
        super().__init__()
        self.hidden = nn.Linear(n_features, cfg.hidden)
        self.out = nn.Linear(cfg.hidden, cfg.n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(n, d)`` -> ``(n, n_outputs)``."""
        return self.out(torch.tanh(self.hidden(x)))


class CFNN(FFNN):
    """FFNN plus a direct linear input -> output path (cascade-forward)."""

    def __init__(self, n_features: int, cfg: CFNNConfig) -> None:
        super().__init__(n_features, cfg)
        self.direct = nn.Linear(n_features, cfg.n_outputs, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(n, d)`` -> ``(n, n_outputs)``."""
        return self.out(torch.tanh(self.hidden(x))) + self.direct(x)


class LSTM(nn.Module):
    """LSTM over a window of standardised poses ``(n, window, d)``; output from the last step."""

    def __init__(self, n_features: int, cfg: LSTMConfig) -> None:
        super().__init__()
        self.lstm = nn.LSTM(n_features, cfg.hidden, batch_first=True)
        self.drop = nn.Dropout(cfg.dropout)
        self.out = nn.Linear(cfg.hidden, cfg.n_outputs)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """``(n, window, d)`` -> ``(n, n_outputs)``."""
        h, _ = self.lstm(x)
        return self.out(self.drop(h[:, -1]))


_MODULES: dict[str, type[nn.Module]] = {"dcnn": DCNN, "ffnn": FFNN, "cfnn": CFNN, "lstm": LSTM}


MAX_SEED = 2**63 - 1
"""Largest seed (torch's generators take 64-bit seeds; an ensemble adds its member index)."""
MAX_HIDDEN = 4096
"""Most hidden units of the FFNN/CFNN/LSTM (a stored config is built before its weights load)."""
MAX_CHANNELS = 1024
"""Most kernels of a DCNN convolution."""
MAX_WINDOW = 10000
"""Longest LSTM window [frames] (the single-sample path keeps one window of inputs)."""

# field -> (kind of check, its arguments); the kinds: "number" (lo, hi, lo_open, hi_open),
# "int" (lo, hi), "choice" (choices), "flag" (a bool), "rate" (None or a number > 0)
_FIELDS: dict[str, tuple[str, tuple]] = {
    "head": ("choice", HEADS),
    "lr": ("number", (0.0, None, True, False)),
    "batch_size": ("int", (1, None)),
    "lr_drop_factor": ("number", (0.0, 1.0, True, False)),
    "lr_drop_period": ("int", (1, None)),
    "max_epochs": ("int", (1, None)),
    "early_stopping": ("flag", ()),
    "val_fraction": ("number", (0.0, 1.0, True, True)),
    "patience": ("int", (1, None)),
    "weight_decay": ("number", (0.0, None, False, False)),
    "seed": ("int", (0, MAX_SEED)),
    "clip_inputs": ("flag", ()),
    "train_rate_hz": ("rate", ()),
    "train_min_frames": ("int", (1, None)),
    "train_well_conditioned": ("flag", ()),
    "base": ("choice", BASES),
    "channels1": ("int", (1, MAX_CHANNELS)),
    "channels2": ("int", (1, MAX_CHANNELS)),
    "dropout": ("number", (0.0, 1.0, False, True)),
    "hidden": ("int", (1, MAX_HIDDEN)),
    "window": ("int", (1, MAX_WINDOW)),
}


def _check_number(value: object, name: str, lo, hi, lo_open: bool, hi_open: bool) -> None:
    if isinstance(value, bool):  # a bool is a number to Python, never a setting's value
        raise InvalidInputError(f"Expected {name} to be a number, got {value!r}")
    check_range(value, name, lo, hi, lo_open=lo_open, hi_open=hi_open)


def _check_choice(value: object, name: str, choices: tuple[str, ...]) -> None:
    if not (isinstance(value, str) and value in choices):
        raise InvalidInputError(f"Expected {name} in {choices}, got {value!r}")


def _check_flag(value: object, name: str) -> None:
    if not isinstance(value, bool):
        raise InvalidInputError(f"Expected {name} True or False, got {value!r}")


def _check_rate(value: object, name: str) -> None:
    if value is not None:
        if isinstance(value, bool):
            raise InvalidInputError(f"Expected {name} > 0 [Hz] or None, got {value!r}")
        check_range(value, name, 0.0, None, "[Hz]", lo_open=True)


def check_config(cfg: SwivelConfig, *, trained: bool = False) -> SwivelConfig:
    """Check every field of a model config for its type and range; return ``cfg``.

    One check per kind of field: numbers in an interval (``lr`` > 0, ``lr_drop_factor`` in
    (0, 1], ``val_fraction`` in (0, 1), ``dropout`` in [0, 1), ``weight_decay`` >= 0),
    integers in a range (``batch_size``, ``max_epochs``, ``lr_drop_period``, ``patience``,
    ``train_min_frames`` >= 1; ``seed`` in 0..2**63-1; ``hidden`` <= :data:`MAX_HIDDEN`,
    ``channels1``/``channels2`` <= :data:`MAX_CHANNELS`, ``window`` <= :data:`MAX_WINDOW`),
    choices (``head``, ``base``), flags (bools) and ``train_rate_hz`` (None or > 0).

    Args:
        cfg: The config (any of :class:`DCNNConfig` ...).
        trained: The config of a trained model: ``base`` must be ``"none"`` or ``"prior"``
            (``"auto"`` is resolved at training).

    Raises:
        InvalidInputError: The first bad field, named with what was expected:
            ``Expected lr in (0, inf), got nan``, ``Expected hidden an integer in 1..4096,
            got 2.5``, ``Expected head in ('angle', 'sincos'), got 'x'``.
    """
    for f in fields(cfg):
        spec = _FIELDS.get(f.name)
        if spec is None:
            continue
        kind, args = spec
        value = getattr(cfg, f.name)
        if kind == "number":
            _check_number(value, f.name, *args)
        elif kind == "int":
            check_int(value, f.name, *args)
        elif kind == "choice":
            choices = ("none", "prior") if f.name == "base" and trained else args
            _check_choice(value, f.name, choices)
        elif kind == "flag":
            _check_flag(value, f.name)
        else:
            _check_rate(value, f.name)
    return cfg


def build_module(kind: str, n_features: int, cfg: SwivelConfig) -> nn.Module:
    """Instantiate the network of ``kind`` for ``n_features`` inputs (3 or 6)."""
    return _MODULES[kind](n_features, cfg)
