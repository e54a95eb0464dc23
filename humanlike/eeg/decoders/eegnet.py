"""EEGNet-8,2 (Lawhern et al., J. Neural Eng. 15:056013, 2018), the compact CNN of EEG decoding.

Written from the paper's Table 2 at our 160 Hz: the first kernel is half a second (81 samples,
odd for a symmetric padding; the paper's 64 at 128 Hz), the separable convolution 17 samples
(the paper's 16, made odd) after a pool of 4, pools 4 and 8, dropout 0.5 (the paper's
cross-subject value; its within-subject 0.25 is ``EEGNetConfig(dropout=0.25)``). The max-norm
constraints of the paper (1 on the depthwise filters, 0.25 on the dense layer) are applied
after every optimiser step (:meth:`EEGNet.apply_constraints`).

The first block runs spatial filters first (:func:`_temporal_bn_depthwise`): the same function,
parameters and batch-norm statistics as the layers in the written order
(:meth:`EEGNet.forward_reference`, equal to float rounding, tested), at about a sixteenth of
the filters' multiply-adds.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

__all__ = ["EEGNetConfig", "EEGNet"]


def _window_moments(x: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """First and second moments of the zero-padded, shifted inputs of a ``k``-tap filter.

    With ``xp`` the windows padded by ``k // 2`` zeros at both ends, ``m[j]`` is the mean over
    windows, channels and times ``t`` of ``xp[t + j]`` and ``G[i, j]`` that of
    ``xp[t + i] xp[t + j]`` (``(k,)`` and ``(k, k)``, float64). A filter ``f``'s output
    ``y = f * x`` then has the mean ``f . m`` and the mean square ``f G f``, the statistics of
    a batch norm after it. ``G`` is summed from the time-by-time Gram matrix of the windows
    (zero-padded) along its diagonals.
    """
    n, c, T = x.shape
    a = k // 2
    N = n * c * T
    xd = x.detach().to(torch.float64).reshape(n * c, T)
    cs = torch.cat([xd.new_zeros(1), torch.cumsum(xd.sum(0), 0)])
    j = torch.arange(k)
    lo, hi = (j - a).clamp(0, T), (j - a + T).clamp(0, T)
    m = (cs[hi] - cs[lo]) / N
    L = T + 2 * a
    gram = torch.zeros(L, L, dtype=torch.float64)
    xf = x.detach().reshape(n * c, T)
    gram[a : a + T, a : a + T] = (xf.T @ xf).to(torch.float64)  # float32 products, 2048 terms
    # G[i, j] = sum_t gram[t + i, t + j]: a (k, k, T) view, rows i, columns j, diagonal t
    G = gram.as_strided((k, k, T), (L, 1, L + 1)).sum(-1) / N
    return m, G


def _temporal_bn_depthwise(net: EEGNet, x: torch.Tensor) -> torch.Tensor:
    """EEGNet's first block up to the depthwise convolution, spatial filters first.

    The temporal filters ``f_k`` (one input channel, ``same`` padding), the batch norm over
    their outputs and the depthwise spatial filters ``w_o`` (output ``o`` reads filter
    ``k = o // D``) are linear but for the batch norm's per-filter affine map, so

        sum_c w_o[c] BN_k(f_k * x_c) = g_k (f_k * (w_o . x) - mu_k S_o) / sd_k + b_k S_o

    with ``S_o = sum_c w_o[c]`` and ``mu_k``, ``sd_k`` the batch norm's statistics of
    ``f_k * x`` over windows, channels and times: from the batch (training, the running
    statistics updated as :class:`torch.nn.BatchNorm2d` does) through
    :func:`_window_moments`, or the running ones (evaluation). The spatial projection first
    turns 8 filters x 64 channels of 81-tap convolutions into 16 signals' (13 M multiply-adds
    a window into 0.8 M), and the ``(n, 8, 64, 320)`` tensor of the written order is never
    made (in training the batch's Gram matrix adds about 6.6 M multiply-adds a window). Equal to
    :meth:`EEGNet.forward_reference` to float rounding, gradients and running statistics
    included (tested).
    """
    conv: nn.Conv2d = net.temporal[0]  # type: ignore[assignment]
    bn: nn.BatchNorm2d = net.temporal[1]  # type: ignore[assignment]
    f = conv.weight[:, 0, 0, :]  # (F1, K)
    w = net.depthwise.weight[:, 0, :, 0]  # (F2, C)
    f1, k = f.shape
    depth = w.shape[0] // f1
    fo = f.repeat_interleave(depth, 0)  # (F2, K): the temporal filter each output reads
    s = torch.einsum("oc,nct->not", w, x)  # (n, F2, T)
    u = torch.nn.functional.conv1d(s, fo[:, None, :], padding=k // 2, groups=w.shape[0])
    rm, rv = bn.running_mean, bn.running_var
    assert rm is not None and rv is not None and bn.num_batches_tracked is not None
    if bn.training:
        m, G = _window_moments(x, k)
        f64 = f.to(torch.float64)
        mu = f64 @ m
        var = torch.einsum("kj,ji,ki->k", f64, G, f64) - mu**2
        with torch.no_grad():
            n_stat = x.shape[0] * x.shape[1] * x.shape[2]
            mom = bn.momentum if bn.momentum is not None else 0.1
            rm.mul_(1 - mom).add_(mom * mu.to(rm.dtype))
            unbiased = var * n_stat / max(n_stat - 1, 1)
            rv.mul_(1 - mom).add_(mom * unbiased.to(rv.dtype))
            bn.num_batches_tracked.add_(1)
        mu, var = mu.to(x.dtype), var.to(x.dtype)
    else:
        mu, var = rm, rv
    scale = (bn.weight / torch.sqrt(var + bn.eps)).repeat_interleave(depth)  # (F2,)
    mu_o, beta_o = mu.repeat_interleave(depth), bn.bias.repeat_interleave(depth)
    S = w.sum(1)  # (F2,)
    out = scale[None, :, None] * (u - (mu_o * S)[None, :, None]) + (beta_o * S)[None, :, None]
    return out.unsqueeze(2)  # (n, F2, 1, T), as the depthwise convolution gives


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
        h = self.block1(_temporal_bn_depthwise(self, x))
        h = self.separable(h)
        return self.dense(h.flatten(1))

    def forward_reference(self, x: torch.Tensor) -> torch.Tensor:
        """:meth:`forward` as the layers are written (temporal filters on every channel, batch
        norm, depthwise spatial filters): the definition the fused path is tested against.
        """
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
