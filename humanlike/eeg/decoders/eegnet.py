"""EEGNet-8,2 (Lawhern et al., J. Neural Eng. 15:056013, 2018), the compact CNN of EEG decoding.

Written from the paper's Table 2 at our 160 Hz: the first kernel is half a second (81 samples,
odd for a symmetric padding; the paper's 64 at 128 Hz), the separable convolution 17 samples
(the paper's 16, made odd) after a pool of 4, pools 4 and 8, dropout 0.5 (the paper's
cross-subject value; its within-subject 0.25 is ``EEGNetConfig(dropout=0.25)``). The max-norm
constraints of the paper (1 on the depthwise filters, 0.25 on the dense layer) are applied
after every optimiser step (:meth:`EEGNet.apply_constraints`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

__all__ = ["EEGNetConfig", "EEGNet"]


@dataclass
class EEGNetConfig:
    """Sizes of :class:`EEGNet` (EEGNet-F1,D with F2 = F1 x D)."""

    n_channels: int = 64  # EEG channels
    n_samples: int = 320  # window length [samples]
    f1: int = 8  # temporal filters
    depth: int = 2  # spatial filters per temporal filter
    kernel: int = 81  # first temporal kernel [samples] (0.5 s at 160 Hz)
    separable_kernel: int = 17  # [samples] after the first pool
    pool1: int = 4
    pool2: int = 8
    dropout: float = 0.5


class EEGNet(nn.Module):
    """EEGNet: temporal conv, depthwise spatial conv, separable conv, dense (2 logits)."""

    def __init__(self, cfg: EEGNetConfig) -> None:
        super().__init__()
        self.cfg = cfg
        f1, f2 = cfg.f1, cfg.f1 * cfg.depth
        self.temporal = nn.Sequential(
            nn.Conv2d(1, f1, (1, cfg.kernel), padding="same", bias=False), nn.BatchNorm2d(f1)
        )
        self.depthwise = nn.Conv2d(f1, f2, (cfg.n_channels, 1), groups=f1, bias=False)
        self.block1 = nn.Sequential(
            nn.BatchNorm2d(f2), nn.ELU(), nn.AvgPool2d((1, cfg.pool1)), nn.Dropout(cfg.dropout)
        )
        self.separable = nn.Sequential(
            nn.Conv2d(f2, f2, (1, cfg.separable_kernel), padding="same", groups=f2, bias=False),
            nn.Conv2d(f2, f2, 1, bias=False),
            nn.BatchNorm2d(f2),
            nn.ELU(),
            nn.AvgPool2d((1, cfg.pool2)),
            nn.Dropout(cfg.dropout),
        )
        n_out = f2 * (cfg.n_samples // cfg.pool1 // cfg.pool2)
        self.dense = nn.Linear(n_out, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits ``(n, 2)`` of windows ``(n, n_channels, n_samples)``."""
        h = self.block1(self.depthwise(self.temporal(x.unsqueeze(1))))
        h = self.separable(h)
        return self.dense(h.flatten(1))

    @torch.no_grad()
    def apply_constraints(self) -> None:
        """The paper's max-norm constraints: depthwise filters <= 1, dense weights <= 0.25."""
        w = self.depthwise.weight
        w.copy_(torch.renorm(w, 2, 0, 1.0))
        d = self.dense.weight
        d.copy_(torch.renorm(d, 2, 0, 0.25))
