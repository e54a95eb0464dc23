"""Network inputs of the swivel models: Eq. 1's homogeneous input, LSTM windows, standardisation.

Shared by training (:mod:`humanlike.learning.training`) and prediction
(:mod:`humanlike.learning.swivel_model`), so that both feed a network the same arrays.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["homogeneous_input", "lstm_windows", "network_input"]


def homogeneous_input(
    X: NDArray[np.float64], mean: NDArray[np.float64], std: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Eq. 1: ``x* = [x ; x - mean ; (x - mean) / std]``, shape ``(n, d) -> (n, 1, d, 3)``.

    ``mean`` and ``std`` are the *training-set* statistics stored with the model.
    """
    c = X - mean
    return np.stack([X, c, c / std], axis=-1)[:, None]


def lstm_windows(Z: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    """Windows of the last ``window`` rows of one recording, ``(n, d) -> (n, window, d)``.

    Row ``i`` holds samples ``i - window + 1 .. i``; before the start the first sample is
    repeated (as the online predictor does).
    """
    n = Z.shape[0]
    idx = np.arange(n)[:, None] + np.arange(-window + 1, 1)[None, :]
    return Z[np.clip(idx, 0, n - 1)]


def network_input(
    kind: str,
    X: NDArray[np.float64],
    mean: NDArray[np.float64],
    std: NDArray[np.float64],
    window: int = 1,
) -> NDArray[np.float64]:
    """The input array of a ``kind`` network for the rows ``X (n, d)`` of one recording.

    DCNN: Eq. 1, ``(n, 1, d, 3)``; LSTM: windows of the standardised rows, ``(n, window, d)``;
    FFNN / CFNN: the standardised rows, ``(n, d)``.
    """
    if kind == "dcnn":
        return homogeneous_input(X, mean, std)
    if kind == "lstm":
        return lstm_windows((X - mean) / std, window)
    return (X - mean) / std
