"""The CNN-LSTM of seeds/003, with the layer sizes the paper does not give chosen here.

The paper says: convolutions over channels and time, an LSTM, dropout, batch normalisation and a
softmax over the two classes. Our sizes (:class:`CNNLSTMConfig`, 64 channels x 320 samples at
160 Hz)::

    input (64, 320)
    spatial conv   16 x (64 -> 1), 1 x 1            -> (16, 320)   spatial patterns
    batch norm
    temporal conv  32 x 33 samples, depthwise (x2)  -> (32, 320)   band-pass-like filters (0.2 s)
    batch norm, ELU, average pool 4, dropout        -> (32, 80)
    temporal conv  32 x 9 samples                   -> (32, 80)
    batch norm, ELU, average pool 4, dropout        -> (32, 20)    20 steps of 0.1 s
    LSTM, 32 hidden units, over the 20 steps        -> (32,)       its last state
    dropout, linear 32 -> 2, softmax

The spatial convolution comes first (both are linear, so the order changes what the network can
express little) because it cuts 64 channels to 16 before the temporal filters run: about 1.5 M
multiply-adds a window instead of 5.6 M with the temporal filters on all 64 channels, which
keeps a full comparison on two CPU cores within minutes. The softmax over two classes trained
with cross entropy is the paper's binary cross entropy on the probability of class 1. 20 k
parameters; the training set is 30 trials.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

__all__ = ["CNNLSTMConfig", "CNNLSTM"]


@dataclass
class CNNLSTMConfig:
    """Layer sizes of :class:`CNNLSTM`."""

    n_channels: int = 64  # EEG channels
    n_samples: int = 320  # window length [samples]
    spatial_filters: int = 16  # 1 x 1 convolution over the channels
    depth: int = 2  # temporal filters per spatial filter
    temporal_kernel: int = 33  # [samples] (0.2 s at 160 Hz)
    conv2_kernel: int = 9  # [samples] of the second temporal convolution
    pool: int = 4  # average pool after each block
    lstm_hidden: int = 32  # LSTM units
    dropout: float = 0.5  # after each block and before the output layer


class CNNLSTM(nn.Module):
    """Spatial conv -> depthwise temporal conv -> temporal conv -> LSTM -> linear (2 logits)."""

    def __init__(self, cfg: CNNLSTMConfig) -> None:
        super().__init__()
        self.cfg = cfg
        f1, f2 = cfg.spatial_filters, cfg.spatial_filters * cfg.depth
        k1, k2 = cfg.temporal_kernel, cfg.conv2_kernel
        self.block1 = nn.Sequential(
            nn.Conv1d(cfg.n_channels, f1, 1, bias=False),
            nn.BatchNorm1d(f1),
            nn.Conv1d(f1, f2, k1, padding=k1 // 2, groups=f1, bias=False),
            nn.BatchNorm1d(f2),
            nn.ELU(),
            nn.AvgPool1d(cfg.pool),
            nn.Dropout(cfg.dropout),
        )
        self.block2 = nn.Sequential(
            nn.Conv1d(f2, f2, k2, padding=k2 // 2, bias=False),
            nn.BatchNorm1d(f2),
            nn.ELU(),
            nn.AvgPool1d(cfg.pool),
            nn.Dropout(cfg.dropout),
        )
        self.lstm = nn.LSTM(f2, cfg.lstm_hidden, batch_first=True)
        self.head = nn.Sequential(nn.Dropout(cfg.dropout), nn.Linear(cfg.lstm_hidden, 2))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Logits ``(n, 2)`` of windows ``(n, n_channels, n_samples)``."""
        h = self.block2(self.block1(x))  # (n, f2, T')
        out, _ = self.lstm(h.transpose(1, 2))  # (n, T', hidden)
        return self.head(out[:, -1])
