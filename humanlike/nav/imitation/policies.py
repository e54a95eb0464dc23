"""SMIL and SMIL-LSTM (seeds/004; Xu et al. 2018) and the per-task baseline without sharing.

The networks of the paper, in three parts (its Fig. 3.1):

1. **Environmental interpretation**: an image encoder (:mod:`~humanlike.nav.imitation.encoders`;
   ResNet-18 in the paper, a small CNN as the fast alternative), 512 features per image.
2. **Temporal network** (SMIL-LSTM only): a unidirectional one-layer LSTM with 512 hidden units
   over the episode's images, its state reset at the start of every episode.
3. **Task sharing network** (:class:`TaskSharingHead`): one sub-policy per task, each of three
   fully connected layers ``l1, l2, l3``. *Every* sub-policy computes ``l2(relu(l1(z)))`` on the
   features ``z``; these second-layer outputs are summed over the sub-policies, and the sum goes
   through the ``l3`` of the sub-policy of the current task, which gives the action. The
   gradient of a sample of task ``n`` therefore reaches ``l1`` and ``l2`` of every sub-policy
   through the sum ("shared learning", the paper's Sec. 3.4) but only the ``l3`` of sub-policy
   ``n``. The task index selects the sub-policy (the paper's "which environment the robot
   detects"; here the task is given).

The widths of ``l1`` and ``l2`` (256, 128) are ours; the paper does not give them. Dropout 0.3
(the paper's) follows ``l1`` and the sum. Outputs are ``(a, w)``: linear acceleration [m/s^2]
and angular velocity [rad/s], the network's raw outputs multiplied by ``action_scale``.

:class:`PerTaskNet` is the baseline without sharing: one whole network (encoder, LSTM if any,
three plain FC layers) per task, each seeing only its task's samples.

Every network takes sequences: ``forward(x (N, T, C, H, W), task (N,), state)`` returns the
actions ``(N, T, 2)`` and the LSTM state (``None`` without LSTM, where the ``T`` images are
independent).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, cast

import torch
from torch import nn

from humanlike.exceptions import InvalidInputError
from humanlike.nav.imitation.encoders import ENCODERS, build_encoder
from humanlike.nav.imitation.exceptions import UnknownTaskError
from humanlike.nav.imitation.protocol import ACTION_SIZE

__all__ = [
    "MODELS",
    "PolicyConfig",
    "TaskSharingHead",
    "SMILNet",
    "PerTaskNet",
    "PolicyNet",
    "model_config",
    "build_policy_net",
]

MODELS = ("smil", "smil-lstm", "pertask", "pertask-lstm")
"""Model names: SMIL, SMIL-LSTM, and the per-task baselines without sharing."""

State = tuple[torch.Tensor, torch.Tensor] | None


@dataclass(frozen=True)
class PolicyConfig:
    """Configuration of a policy network (defaults: SMIL with the small encoder, four tasks).

    Attributes:
        n_tasks: Number of tasks (sub-policies).
        encoder: ``"resnet18"`` (the paper's) or ``"small"``.
        in_channels: Channels of the input image.
        lstm: Whether the temporal network (LSTM) follows the encoder (SMIL-LSTM).
        lstm_hidden: LSTM hidden units (the paper's 512).
        hidden: Widths of the sub-policies' ``l1`` and ``l2`` (ours; the paper gives none).
        dropout: Dropout probability after ``l1`` and after the sum (the paper's 0.3).
        sharing: ``"summed"`` (SMIL: second-layer outputs summed over the sub-policies) or
            ``"none"`` (one independent network per task).
        action_scale: Multipliers of the two raw outputs: ([m/s^2], [rad/s]).
    """

    n_tasks: int = 4
    encoder: str = "small"
    in_channels: int = 1
    lstm: bool = False
    lstm_hidden: int = 512
    hidden: tuple[int, int] = (256, 128)
    dropout: float = 0.3
    sharing: str = "summed"
    action_scale: tuple[float, float] = (1.0, 1.0)

    def __post_init__(self) -> None:
        if isinstance(self.n_tasks, bool) or not isinstance(self.n_tasks, int) or self.n_tasks < 1:
            raise InvalidInputError(f"expected n_tasks an integer >= 1, got {self.n_tasks!r}")
        if self.encoder not in ENCODERS:
            raise InvalidInputError(f"expected encoder in {list(ENCODERS)}, got {self.encoder!r}")
        if self.sharing not in ("summed", "none"):
            raise InvalidInputError(f"expected sharing 'summed' or 'none', got {self.sharing!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise InvalidInputError(f"expected dropout in [0, 1), got {self.dropout!r}")


def model_config(model: str, **kw: Any) -> PolicyConfig:
    """The :class:`PolicyConfig` of ``model`` (one of :data:`MODELS`), with overrides ``kw``.

    Raises:
        InvalidInputError: ``model`` is not one of :data:`MODELS`.
    """
    if model not in MODELS:
        raise InvalidInputError(f"expected a model in {list(MODELS)}, got {model!r}")
    base = PolicyConfig(
        lstm=model.endswith("lstm"), sharing="none" if "pertask" in model else "summed"
    )
    return replace(base, **kw)


class TaskSharingHead(nn.Module):
    """The sub-policies with summed second layers: ``(M, F)`` features and tasks -> ``(M, 2)``.

    Args:
        in_features: Width of the features.
        n_tasks: Number of sub-policies.
        hidden: Widths of ``l1`` and ``l2``.
        dropout: Dropout after ``l1`` and after the sum.
    """

    def __init__(
        self, in_features: int, n_tasks: int, hidden: tuple[int, int], dropout: float
    ) -> None:
        super().__init__()
        h1, h2 = hidden
        self.l1 = nn.ModuleList(nn.Linear(in_features, h1) for _ in range(n_tasks))
        self.l2 = nn.ModuleList(nn.Linear(h1, h2) for _ in range(n_tasks))
        self.l3 = nn.ModuleList(nn.Linear(h2, ACTION_SIZE) for _ in range(n_tasks))
        self.drop = nn.Dropout(dropout)
        self.width2 = h2
        self.in_features = in_features

    def summed(self, z: torch.Tensor) -> torch.Tensor:
        """Sum over the sub-policies of their second-layer outputs ``l2_k(relu(l1_k(z)))``."""
        total = torch.zeros(z.shape[0], self.width2, dtype=z.dtype)
        for l1, l2 in zip(self.l1, self.l2, strict=True):
            total = total + l2(self.drop(torch.relu(l1(z))))
        return total

    def forward(self, z: torch.Tensor, task: torch.Tensor) -> torch.Tensor:
        """Actions ``(M, 2)`` (raw): the summed second layers through each row's task's ``l3``."""
        s = self.drop(torch.relu(self.summed(z)))
        out = torch.zeros(z.shape[0], ACTION_SIZE, dtype=z.dtype)
        for n in torch.unique(task).tolist():
            rows = task == n
            out[rows] = self.l3[n](s[rows])
        return out


class _PlainHead(nn.Module):
    """Three FC layers of one task (the no-sharing baseline's head)."""

    def __init__(self, in_features: int, hidden: tuple[int, int], dropout: float) -> None:
        super().__init__()
        h1, h2 = hidden
        self.net = nn.Sequential(
            nn.Linear(in_features, h1),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(h1, h2),
            nn.ReLU(),
            nn.Dropout(dropout),
            nn.Linear(h2, ACTION_SIZE),
        )

    def forward(self, z: torch.Tensor, task: torch.Tensor) -> torch.Tensor:
        return self.net(z)


def _check_inputs(x: torch.Tensor, task: torch.Tensor, cfg: PolicyConfig) -> None:
    if x.ndim != 5 or x.shape[2] != cfg.in_channels:
        raise InvalidInputError(
            f"expected images of shape (N, T, {cfg.in_channels}, H, W), got {tuple(x.shape)}"
        )
    if task.shape != (x.shape[0],):
        raise InvalidInputError(
            f"expected one task index per sequence, shape ({x.shape[0]},), got {tuple(task.shape)}"
        )
    if task.numel() and (int(task.min()) < 0 or int(task.max()) >= cfg.n_tasks):
        bad = task[(task < 0) | (task >= cfg.n_tasks)][0].item()
        raise UnknownTaskError(f"expected task indices in 0..{cfg.n_tasks - 1}, got {bad}")


class SMILNet(nn.Module):
    """SMIL (``lstm=False``) or SMIL-LSTM (``lstm=True``) with the summed sub-policies.

    Args:
        cfg: The configuration (``sharing="summed"``; one task gives a plain three-layer head).
    """

    def __init__(self, cfg: PolicyConfig) -> None:
        super().__init__()
        self.cfg = cfg
        self.encoder = build_encoder(cfg.encoder, cfg.in_channels)
        feat = self.encoder.out_features
        self.lstm = nn.LSTM(feat, cfg.lstm_hidden, batch_first=True) if cfg.lstm else None
        width = cfg.lstm_hidden if cfg.lstm else feat
        self.head: nn.Module = TaskSharingHead(width, cfg.n_tasks, cfg.hidden, cfg.dropout)
        self.register_buffer("scale", torch.tensor(cfg.action_scale, dtype=torch.float32))

    def forward(
        self, x: torch.Tensor, task: torch.Tensor, state: State = None
    ) -> tuple[torch.Tensor, State]:
        """Actions ``(N, T, 2)`` [m/s^2, rad/s] for images ``(N, T, C, H, W)`` and tasks ``(N,)``.

        Raises:
            InvalidInputError: ``x`` or ``task`` has the wrong shape.
            UnknownTaskError: A task index is outside ``0..n_tasks-1``.
        """
        _check_inputs(x, task, self.cfg)
        n, t = x.shape[:2]
        z = self.encoder(x.reshape(n * t, *x.shape[2:]))
        new_state: State = None
        if self.lstm is not None:
            if t == 1 and not torch.is_grad_enabled():
                z, new_state = self._lstm_step(z, state)
            else:
                seq, new_state = self.lstm(z.reshape(n, t, -1), state)
                z = seq.reshape(n * t, -1)
        out = self.head(z, task.repeat_interleave(t))
        return (out * self.scale).reshape(n, t, ACTION_SIZE), new_state

    def _lstm_step(
        self, z: torch.Tensor, state: State
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """One LSTM step written out (gates i, f, g, o as in ``nn.LSTM``, the same weights).

        ``nn.LSTM`` costs several milliseconds per single-step call on a CPU, the same
        arithmetic done here about one; a test holds the two equal.
        """
        assert self.lstm is not None
        lstm = self.lstm
        w_ih, w_hh = cast(torch.Tensor, lstm.weight_ih_l0), cast(torch.Tensor, lstm.weight_hh_l0)
        bias = cast(torch.Tensor, lstm.bias_ih_l0) + cast(torch.Tensor, lstm.bias_hh_l0)
        if state is None:
            h = torch.zeros(z.shape[0], lstm.hidden_size)
            c = torch.zeros(z.shape[0], lstm.hidden_size)
        else:
            h, c = state[0][0], state[1][0]
        gates = torch.addmm(bias, z, w_ih.t())
        gates = torch.addmm(gates, h, w_hh.t())
        i, f, g, o = gates.chunk(4, 1)
        c = torch.sigmoid(f) * c + torch.sigmoid(i) * torch.tanh(g)
        h = torch.sigmoid(o) * torch.tanh(c)
        return h, (h[None], c[None])


class PerTaskNet(nn.Module):
    """The baseline without sharing: an independent encoder(-LSTM)-FC network per task.

    Args:
        cfg: The configuration (``sharing="none"``).
    """

    def __init__(self, cfg: PolicyConfig) -> None:
        super().__init__()
        self.cfg = cfg
        nets = []
        for _ in range(cfg.n_tasks):
            net = SMILNet(replace(cfg, n_tasks=1, sharing="summed"))
            width = cfg.lstm_hidden if cfg.lstm else net.encoder.out_features
            net.head = _PlainHead(width, cfg.hidden, cfg.dropout)
            nets.append(net)
        self.nets = nn.ModuleList(nets)

    def forward(
        self, x: torch.Tensor, task: torch.Tensor, state: State = None
    ) -> tuple[torch.Tensor, State]:
        """As :meth:`SMILNet.forward`; each sequence goes through its task's own network."""
        _check_inputs(x, task, self.cfg)
        n, t = x.shape[:2]
        out = torch.zeros(n, t, ACTION_SIZE, dtype=x.dtype)
        h = c = None
        if self.cfg.lstm:
            h = torch.zeros(1, n, self.cfg.lstm_hidden)
            c = torch.zeros(1, n, self.cfg.lstm_hidden)
        for k in torch.unique(task).tolist():
            rows = task == k
            sub_state = None if state is None else (state[0][:, rows], state[1][:, rows])
            zeros = torch.zeros(int(rows.sum()), dtype=torch.long)
            out[rows], s = self.nets[k](x[rows], zeros, sub_state)
            if s is not None and h is not None and c is not None:
                h[:, rows], c[:, rows] = s
        return out, (None if h is None or c is None else (h, c))


PolicyNet = SMILNet | PerTaskNet


def build_policy_net(cfg: PolicyConfig, seed: int = 0) -> SMILNet | PerTaskNet:
    """The network of ``cfg``, its weights drawn from ``torch.manual_seed(seed)``."""
    torch.manual_seed(seed)
    return PerTaskNet(cfg) if cfg.sharing == "none" else SMILNet(cfg)
