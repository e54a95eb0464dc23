"""A run replayed as it would arrive: samples in chunks, one decision per chunk from the newest
window.

:class:`StreamingDecoder` keeps the causal filter's state (:class:`~humanlike.eeg.
preprocessing.StreamingFilter`) and the last ``window`` seconds of filtered samples; every
:meth:`~StreamingDecoder.push` of a chunk (``step`` seconds, 0.25 s = 40 samples by default)
gives the probability of class 1 for the newest window, normalised as in training. Nothing of
the future enters a decision: this is what the offline windows of
:func:`~humanlike.eeg.preprocessing.cut_windows` are, and the same numbers come out for a window
that is in both (tested).
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from humanlike._checks import check_range
from humanlike.eeg.decoders.base import Decoder
from humanlike.eeg.exceptions import DecoderError
from humanlike.eeg.preprocessing import BAND_HZ, WINDOW_S, StreamingFilter, normalize_windows
from humanlike.eeg.runs import MAINS_HZ, SFREQ
from humanlike.exceptions import InvalidInputError

__all__ = ["StreamingDecoder", "Stream", "stream_run", "DECISION_STEP_S"]

DECISION_STEP_S = 0.25
"""Time between decisions of the closed loop [s] (4 decisions per second)."""


class StreamingDecoder:
    """Filter, buffer and decode a multichannel stream.

    Args:
        decoder: A fitted :class:`~humanlike.eeg.decoders.Decoder` of windows
            ``(n_channels, window x sfreq)``.
        n_channels: Channels of the stream.
        sfreq: Sampling rate [Hz].
        window: Window length [s].
        band: Band-pass [Hz].
        notch: Notch [Hz] or None.

    Raises:
        DecoderError: ``decoder`` is not fitted, or was fitted on windows of another channel
            count or length (it would fail only once the first window is full).
        InvalidInputError: ``window`` or ``sfreq`` not a finite number > 0.
    """

    def __init__(
        self,
        decoder: Decoder,
        n_channels: int = 64,
        sfreq: float = SFREQ,
        window: float = WINDOW_S,
        band: tuple[float, float] = BAND_HZ,
        notch: float | None = MAINS_HZ,
    ) -> None:
        check_range(window, "window", 0.0, None, "[s]", lo_open=True)
        check_range(sfreq, "sfreq", 0.0, None, "[Hz]", lo_open=True)
        self.decoder = decoder
        self.n = int(round(window * sfreq))
        if decoder.n_channels_ is None:
            raise DecoderError(
                f"{decoder.name}: expected a fitted decoder to stream into, got one before fit()"
            )
        if decoder.n_samples_ != self.n:
            raise DecoderError(
                f"Expected a decoder of {self.n}-sample windows ({window:g} s at {sfreq:g} Hz), "
                f"got one fitted on {decoder.n_samples_}"
            )
        if decoder.n_channels_ != n_channels:
            raise DecoderError(
                f"Expected a decoder of {n_channels}-channel windows (the stream's), got one "
                f"fitted on {decoder.n_channels_}"
            )
        self.filter = StreamingFilter(n_channels, sfreq, band, notch)
        self.buffer = np.zeros((n_channels, self.n))
        self.filled = 0

    def reset(self) -> None:
        """Start a new stream (filter state and buffer cleared)."""
        self.filter.reset()
        self.buffer[:] = 0.0
        self.filled = 0

    def push(self, chunk: NDArray[np.float64]) -> float | None:
        """Add samples ``(n_channels, k)`` [V]; the probability of class 1 for the newest
        window, or None while fewer than a window's samples have come.
        """
        y = self.filter.push(chunk)
        k = y.shape[1]
        if k >= self.n:
            self.buffer[:] = y[:, -self.n :]
        elif k:
            self.buffer[:, :-k] = self.buffer[:, k:]
            self.buffer[:, -k:] = y
        self.filled = min(self.n, self.filled + k)
        if self.filled < self.n:
            return None
        w = normalize_windows(self.buffer)[None]
        return float(self.decoder.predict_proba(w)[0, 1])


class Stream(NamedTuple):
    """Decisions of a streamed run: time of the newest sample [s], probability of class 1, and
    the wall time each decision took (filtering the chunk, normalising, decoding) [s].
    """

    t: NDArray[np.float64]
    p1: NDArray[np.float64]
    compute_s: NDArray[np.float64]


def stream_run(run, decoder: Decoder, step: float = DECISION_STEP_S, **options) -> Stream:
    """Replay ``run`` (:class:`~humanlike.eeg.loader.EEGRun`) chunk by chunk through
    :class:`StreamingDecoder`; one decision every ``step`` seconds once a window is full.
    """
    if not step > 0:
        raise InvalidInputError(f"Expected a decision step > 0 [s], got {step}")
    sd = StreamingDecoder(decoder, run.data.shape[0], run.sfreq, **options)
    k = max(1, int(round(step * run.sfreq)))
    ts, ps, cs = [], [], []
    for a in range(0, run.data.shape[1] - k + 1, k):
        t0 = time.perf_counter()
        p = sd.push(run.data[:, a : a + k])
        if p is not None:
            cs.append(time.perf_counter() - t0)
            ts.append((a + k) / run.sfreq)
            ps.append(p)
    return Stream(np.asarray(ts), np.asarray(ps), np.asarray(cs))
