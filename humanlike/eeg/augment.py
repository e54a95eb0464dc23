"""The three augmentations of seeds/003: signal flipping, Gaussian noise, frequency shift.

The paper names them without saying how; these are our readings, each one that keeps the class
of a left/right motor-imagery window (none mirrors the head, which would swap left and right):

* :func:`flip_sign`: the polarity inverted (``-x``): the same power spectrum and spatial
  covariance, so the same mu/beta pattern;
* :func:`add_noise`: white Gaussian noise of ``sigma`` times the window's std;
* :func:`frequency_shift`: every frequency moved by ``shift`` Hz through the analytic signal
  (``Re(hilbert(x) exp(2 pi i shift t))``), which makes a mu rhythm of 10 Hz one of
  ``10 + shift`` Hz; small shifts (|shift| <= 2 Hz) mimic the spread of mu peaks across people.

:func:`augment_batch` applies one of the three, chosen at random, to each window of a training
batch (on the fly, each epoch anew), so the training set grows by the number of epochs and not in
memory.
"""

from __future__ import annotations

import numpy as np
import scipy.signal as ss
from numpy.typing import NDArray

from humanlike.eeg.runs import SFREQ
from humanlike.exceptions import InvalidInputError

__all__ = ["flip_sign", "add_noise", "frequency_shift", "augment_batch"]


def _windows(X: NDArray) -> NDArray[np.float64]:
    A = np.asarray(X, dtype=np.float64)
    if A.ndim < 2:
        raise InvalidInputError(
            f"Expected windows of shape (..., n_channels, n_samples), got {A.shape}"
        )
    return A


def flip_sign(X: NDArray) -> NDArray[np.float64]:
    """Polarity inversion ``-X`` (shape kept)."""
    return -_windows(X)


def add_noise(X: NDArray, rng: np.random.Generator, sigma: float = 0.1) -> NDArray[np.float64]:
    """``X`` plus white Gaussian noise of ``sigma`` x the std of each window (shape kept).

    Raises:
        InvalidInputError: ``sigma`` < 0.
    """
    if not sigma >= 0:
        raise InvalidInputError(f"Expected noise sigma >= 0 (a fraction of the std), got {sigma}")
    A = _windows(X)
    sd = A.std(axis=(-2, -1), keepdims=True)
    return A + rng.normal(0.0, 1.0, A.shape) * sigma * sd


def frequency_shift(X: NDArray, shift: float, sfreq: float = SFREQ) -> NDArray[np.float64]:
    """Every frequency component moved by ``shift`` [Hz] (single-sideband modulation).

    Args:
        X: Windows, shape ``(..., n_channels, n_samples)``.
        shift: Frequency shift [Hz], ``|shift| < sfreq / 4``.
        sfreq: Sampling rate [Hz].
    """
    if not abs(shift) < sfreq / 4:
        raise InvalidInputError(f"Expected |shift| < {sfreq / 4:g} Hz, got {shift}")
    A = _windows(X)
    n = A.shape[-1]
    t = np.arange(n) / sfreq
    analytic = ss.hilbert(A, axis=-1)
    return np.real(analytic * np.exp(2j * np.pi * shift * t))


def augment_batch(
    X: NDArray, rng: np.random.Generator, sfreq: float = SFREQ, max_shift: float = 2.0
) -> NDArray[np.float32]:
    """One augmentation per window, drawn uniformly from: none, flip, noise, frequency shift.

    Args:
        X: Windows ``(n, n_channels, n_samples)``.
        rng: Random generator.
        sfreq: Sampling rate [Hz].
        max_shift: Largest frequency shift [Hz] (uniform in ``[-max_shift, max_shift]``).

    Returns:
        float32 windows of the same shape.
    """
    A = _windows(X).copy()
    if A.ndim != 3:
        raise InvalidInputError(f"Expected windows (n, n_channels, n_samples), got {A.shape}")
    kind = rng.integers(0, 4, A.shape[0])
    if np.any(kind == 1):
        A[kind == 1] = flip_sign(A[kind == 1])
    if np.any(kind == 2):
        A[kind == 2] = add_noise(A[kind == 2], rng)
    for i in np.flatnonzero(kind == 3):
        A[i] = frequency_shift(A[i], float(rng.uniform(-max_shift, max_shift)), sfreq)
    return A.astype(np.float32)
