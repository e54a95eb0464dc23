import numpy as np
import pytest
import torch

from humanlike.exceptions import InvalidInputError
from humanlike.op3.augment import (
    AugmentConfig,
    add_label_noise,
    augment_batch,
    oversample_rare,
    split_indices,
)


def test_split_is_80_20_and_disjoint(rng):
    tr, va = split_indices(100, 0.2, rng)
    assert len(tr) == 80 and len(va) == 20
    assert set(tr).isdisjoint(va) and set(tr) | set(va) == set(range(100))


def test_oversampling_fills_rare_bins(rng):
    y = np.r_[np.zeros(90), np.ones(10)]
    idx = oversample_rare(y, bins=10, fraction=0.5, rng=rng)
    assert set(idx[:100]) == set(range(100))
    assert (y[idx] == 1).sum() == 45 and (y[idx] == 0).sum() == 90


def test_oversampling_bad_input(rng):
    with pytest.raises(InvalidInputError):
        oversample_rare(np.zeros((3, 2)), 10, 0.5, rng)


def test_augment_batch_changes_images_in_range():
    g = torch.Generator().manual_seed(0)
    x = torch.rand(4, 3, 40, 60)
    y = augment_batch(x, AugmentConfig(), g)
    assert y.shape == x.shape and y.min() >= 0 and y.max() <= 1
    assert not torch.equal(x, y)
    same = augment_batch(x, AugmentConfig(brightness=0, max_rotation=0), g)
    assert torch.allclose(same, x)


def test_label_noise_scale():
    g = torch.Generator().manual_seed(0)
    y = torch.zeros(20000)
    noisy = add_label_noise(y, 0.001, g)
    assert float(noisy.std()) == pytest.approx(0.001, rel=0.05)
