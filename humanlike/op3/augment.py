"""Augmentation of the paper: brightness, small rotations, oversampling of rare joint positions,
label noise, and the 80/20 split.

Oversampling and the split act on indices (numpy); brightness and rotation act on a torch batch
during training, a new draw per batch, so every epoch sees other variants of the same frames.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import check_int, check_range
from humanlike.exceptions import InvalidInputError
from humanlike.op3.paper import PAPER_LABEL_NOISE, PAPER_VAL_FRACTION

__all__ = ["AugmentConfig", "split_indices", "oversample_rare", "augment_batch", "add_label_noise"]


@dataclass
class AugmentConfig:
    """Augmentation settings.

    Attributes:
        brightness: Images are scaled by a factor drawn from ``[1 - b, 1 + b]`` (ours: the
            paper does not give the amplitude).
        max_rotation: Images are rotated by an angle drawn from ``[-r, r]`` [rad] (ours).
        oversample_bins: Bins of the label histogram (ours).
        oversample_fraction: Bins holding fewer than this fraction of the fullest bin are topped
            up to it by repeating random members (ours).
        label_noise: Standard deviation of the Gaussian noise added to training labels [rad]
            (the paper: about 0.001).
        val_fraction: Fraction of the frames held out for validation (the paper: 0.2).
    """

    brightness: float = 0.2
    max_rotation: float = math.radians(5.0)
    oversample_bins: int = 20
    oversample_fraction: float = 0.5
    label_noise: float = PAPER_LABEL_NOISE
    val_fraction: float = PAPER_VAL_FRACTION

    def __post_init__(self) -> None:
        """Refuse values the training cannot use (InvalidInputError naming the field)."""
        check_range(self.brightness, "brightness", 0.0, 1.0, hi_open=True)
        check_range(self.max_rotation, "max_rotation", 0.0, math.pi, "[rad]")
        check_int(self.oversample_bins, "oversample_bins", 1, 10_000)
        check_range(self.oversample_fraction, "oversample_fraction", 0.0, 1.0)
        check_range(self.label_noise, "label_noise", 0.0, None, "[rad]")
        check_range(self.val_fraction, "val_fraction", 0.0, 1.0, lo_open=True, hi_open=True)


def split_indices(
    n: int, val_fraction: float, rng: np.random.Generator
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Random ``(train, val)`` index split of ``n`` frames, ``val`` about ``val_fraction * n``.

    Raises:
        InvalidInputError: ``val_fraction`` outside (0, 1), or ``n`` not an integer >= 2.
    """
    if not 0.0 < val_fraction < 1.0:
        raise InvalidInputError(f"expected val_fraction in (0, 1), got {val_fraction}")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise InvalidInputError(f"expected at least 2 frames to split, got {n!r}")
    perm = rng.permutation(n)
    n_val = min(n - 1, max(1, int(round(val_fraction * n))))
    return np.sort(perm[n_val:]), np.sort(perm[:n_val])


def oversample_rare(
    labels: ArrayLike, bins: int, fraction: float, rng: np.random.Generator
) -> NDArray[np.intp]:
    """Indices into ``labels`` with the rare label values repeated.

    The labels' histogram has ``bins`` equal bins; a non-empty bin with fewer than
    ``fraction * max_count`` members gets random repeats of its members up to that count.

    Args:
        labels: Joint positions [rad], shape ``(n,)``.
        bins: Number of histogram bins.
        fraction: Target fill of the rare bins relative to the fullest, in [0, 1].
        rng: Random generator.

    Returns:
        All indices ``0..n-1`` plus the repeats (unsorted order: original, then repeats).

    Raises:
        InvalidInputError: ``labels`` not a non-empty 1-D array of finite numbers, ``bins``
            not an integer in 1..10000, or ``fraction`` outside [0, 1].
    """
    y = np.asarray(labels, dtype=float)
    if y.ndim != 1 or y.size == 0:
        raise InvalidInputError(f"expected labels of shape (n,), got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise InvalidInputError(
            f"expected finite labels [rad], got NaN/inf at {np.flatnonzero(~np.isfinite(y))[:10]}"
        )
    bins = check_int(bins, "bins", 1, 10_000)
    if not 0.0 <= fraction <= 1.0:
        raise InvalidInputError(f"expected fraction in [0, 1], got {fraction}")
    edges = np.histogram_bin_edges(y, bins=bins)
    which = np.clip(np.digitize(y, edges[1:-1]), 0, bins - 1)
    counts = np.bincount(which, minlength=bins)
    target = int(math.ceil(fraction * counts.max()))
    extra = []
    for b in range(bins):
        if 0 < counts[b] < target:
            members = np.nonzero(which == b)[0]
            extra.append(rng.choice(members, target - counts[b], replace=True))
    return np.concatenate([np.arange(y.size)] + extra) if extra else np.arange(y.size)


def augment_batch(x: torch.Tensor, cfg: AugmentConfig, gen: torch.Generator) -> torch.Tensor:
    """Random brightness and rotation of an image batch.

    Args:
        x: Images in [0, 1], shape ``(N, 3, H, W)``.
        cfg: Amplitudes.
        gen: Torch random generator.

    Returns:
        Augmented images in [0, 1], same shape.
    """
    n = x.shape[0]
    if cfg.max_rotation > 0:
        a = (torch.rand(n, generator=gen) * 2 - 1) * cfg.max_rotation
        h, w = x.shape[2], x.shape[3]
        c, s = torch.cos(a), torch.sin(a)
        # affine_grid works in normalised coordinates: correct for the aspect ratio.
        theta = torch.zeros(n, 2, 3)
        theta[:, 0, 0] = c
        theta[:, 0, 1] = -s * h / w
        theta[:, 1, 0] = s * w / h
        theta[:, 1, 1] = c
        grid = torch.nn.functional.affine_grid(theta, list(x.shape), align_corners=False)
        x = torch.nn.functional.grid_sample(x, grid, padding_mode="border", align_corners=False)
    if cfg.brightness > 0:
        f = 1 + (torch.rand(n, 1, 1, 1, generator=gen) * 2 - 1) * cfg.brightness
        x = x * f
    return x.clamp(0.0, 1.0)


def add_label_noise(y: torch.Tensor, std: float, gen: torch.Generator) -> torch.Tensor:
    """``y`` plus Gaussian noise of standard deviation ``std`` [rad]."""
    if std <= 0:
        return y
    return y + std * torch.randn(y.shape, generator=gen)
