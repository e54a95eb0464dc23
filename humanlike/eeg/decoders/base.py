"""The one interface of every decoder: ``fit(X, y)`` and ``predict_proba(X)``."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import NDArray

from humanlike.eeg.exceptions import DecoderError
from humanlike.exceptions import InvalidInputError

__all__ = ["Decoder", "check_windows", "check_labels"]

_FLOAT32_MAX = float(np.finfo(np.float32).max)


def check_windows(X: object, n_channels: int | None = None, n_samples: int | None = None):
    """``X`` as float windows ``(n, n_channels, n_samples)``, finite, of the fitted shape, none
    of them flat.

    Raises:
        InvalidInputError: Wrong rank, empty, non-finite, entries beyond float32's range
            (the networks' precision; larger ones made NaN), or a flat window (every sample of
            every channel equal: no signal, such as a disconnected amplifier; its covariance
            is zero, on which the classical decoders returned NaN or failed inside sklearn).
        DecoderError: Another channel count or window length than the decoder was fitted on.
    """
    A = np.asarray(X)
    if A.ndim != 3 or A.shape[0] == 0:
        raise InvalidInputError(
            f"Expected windows of shape (n > 0, n_channels, n_samples), got {A.shape}"
        )
    if not np.issubdtype(A.dtype, np.number) or not np.all(np.isfinite(A)):
        raise InvalidInputError("Expected finite numeric EEG windows, got NaN, inf or non-numbers")
    big = float(np.max(np.abs(A)))
    if big > _FLOAT32_MAX:  # the networks run in float32; the classical covariances overflowed
        raise InvalidInputError(
            f"Expected EEG windows within float32's range ({_FLOAT32_MAX:.3g}) in magnitude, "
            f"got {big:.3g} (the decoders take windows normalised by normalize_windows)"
        )
    flat = np.flatnonzero(np.ptp(A.reshape(A.shape[0], -1), axis=1) == 0)
    if flat.size:
        raise InvalidInputError(
            f"Expected EEG windows with signal, got {flat.size} flat window(s) (every sample "
            f"equal), the first at index {flat[0]}"
        )
    if n_channels is not None and A.shape[1:] != (n_channels, n_samples):
        raise DecoderError(
            f"Expected windows of shape (n, {n_channels}, {n_samples}) as in fit, got {A.shape}"
        )
    return A


def check_labels(y: object, n: int) -> NDArray[np.int64]:
    """``y`` as ``(n,)`` labels in {0, 1} with both classes present.

    Raises:
        InvalidInputError: Wrong length, values other than 0/1, or a single class.
    """
    a = np.asarray(y)
    if a.shape != (n,):
        raise InvalidInputError(f"Expected labels of shape ({n},), got {a.shape}")
    if not np.all(np.isin(a, (0, 1))):
        raise InvalidInputError(f"Expected labels 0 and 1, got {sorted(set(a.tolist()))[:5]}")
    if len(set(a.tolist())) < 2:
        raise InvalidInputError(f"Expected both classes 0 and 1 in the labels, got only {a[0]}")
    return a.astype(np.int64)


class Decoder(ABC):
    """A binary EEG decoder of windows ``(n, n_channels, n_samples)``.

    Subclasses implement :meth:`_fit` and :meth:`_predict_proba`; the public methods check the
    input. Fitted attributes end with an underscore (``n_channels_``, ``n_samples_``).
    """

    name: str = "decoder"

    def __init__(self) -> None:
        self.n_channels_: int | None = None
        self.n_samples_: int | None = None

    def fit(self, X: NDArray, y: NDArray) -> Decoder:
        """Fit on windows ``X`` ``(n, n_channels, n_samples)`` and labels ``y`` ``(n,)``."""
        A = check_windows(X)
        lab = check_labels(y, A.shape[0])
        self.n_channels_ = self.n_samples_ = None  # not fitted until _fit has succeeded
        self._fit(A, lab)
        self.n_channels_, self.n_samples_ = int(A.shape[1]), int(A.shape[2])
        return self

    def predict_proba(self, X: NDArray) -> NDArray[np.float64]:
        """Class probabilities ``(n, 2)`` (column 1: class 1, T2) of windows ``X``.

        Raises:
            DecoderError: Not fitted, windows of another shape than in ``fit``, or
                probabilities that are not finite (windows far outside the normalised scale
                of :func:`~humanlike.eeg.preprocessing.normalize_windows` overflow the
                networks' float32: they returned NaN without a word).
        """
        if self.n_channels_ is None:
            raise DecoderError(f"{self.name}: expected fit() before predict_proba(), got neither")
        A = check_windows(X, self.n_channels_, self.n_samples_)
        p = np.asarray(self._predict_proba(A), dtype=np.float64)
        bad = np.flatnonzero(~np.all(np.isfinite(p), axis=1))
        if bad.size:
            scale = float(np.max(np.abs(A[bad[0]])))
            raise DecoderError(
                f"{self.name}: expected finite probabilities, got NaN or inf for {bad.size} "
                f"window(s), the first at index {bad[0]} (largest |sample| {scale:.3g}; the "
                f"decoders take windows normalised by normalize_windows)"
            )
        return p

    def predict(self, X: NDArray) -> NDArray[np.int64]:
        """Most probable class (0 or 1) of each window."""
        return np.argmax(self.predict_proba(X), axis=1).astype(np.int64)

    @abstractmethod
    def _fit(self, X: NDArray, y: NDArray[np.int64]) -> None: ...

    @abstractmethod
    def _predict_proba(self, X: NDArray) -> NDArray: ...
