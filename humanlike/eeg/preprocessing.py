"""Preprocessing of EEG, as seeds/003 describes it, each step one function.

1. **Band-pass 0.5-40 Hz** (:func:`bandpass_sos`): a 4th-order Butterworth, as second-order
   sections.
2. **Notch at the mains of the recording** (:func:`notch_sos`): 60 Hz for EEGMMIDB, not the
   paper's 50 Hz. The data were recorded in New York (BCI2000, Wadsworth Center), where mains is
   60 Hz; a 50 Hz notch removes nothing there (no line noise lies at 50 Hz) and takes signal out
   instead. Above the band-pass's 40 Hz corner the Butterworth already attenuates 60 Hz by about
   28 dB; the notch (Q = 30) takes the rest of the line peak out.
3. **Windowing** (:func:`cut_windows`): windows of ``length`` seconds every ``step`` seconds
   inside each T1/T2 trial, labelled with the trial's class and tagged with run and trial, so
   that a split can keep a trial's windows together.
4. **Per-window normalisation** (:func:`normalize_windows`): each channel's mean removed, then
   the whole window divided by its standard deviation over all channels and samples. One scale
   per window, not per channel: a per-channel z-score would erase the relative power of the
   channels, which is what motor imagery changes (the mu/beta desynchronisation over the
   contralateral motor cortex).

Filtering is **causal** (``scipy.signal.sosfilt`` with a state, :class:`StreamingFilter`): the
offline evaluation filters a run exactly as the closed loop does while the samples arrive, so a
decoder is tested on what it would see online and no window is filtered with samples from its
future. The filter state starts at the steady state of the first sample, which keeps the start
transient out of the first trial (T0 rest fills the first 4.2 s of every run).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.signal as ss
from numpy.typing import NDArray

from humanlike.eeg.runs import MAINS_HZ, SFREQ
from humanlike.exceptions import InvalidInputError

__all__ = [
    "BAND_HZ",
    "WINDOW_S",
    "STEP_S",
    "bandpass_sos",
    "notch_sos",
    "preprocessing_sos",
    "StreamingFilter",
    "filter_run",
    "normalize_windows",
    "Windows",
    "cut_windows",
]

BAND_HZ = (0.5, 40.0)
"""Pass band of the paper's band-pass [Hz]."""

WINDOW_S = 2.0
"""Window length [s] (320 samples at 160 Hz): half a trial, room for 5 windows every 0.5 s."""

STEP_S = 0.5
"""Window step inside a trial for training and offline evaluation [s]."""


def _check_fs(sfreq: float) -> float:
    if isinstance(sfreq, bool) or not isinstance(sfreq, (int, float)) or not sfreq > 0:
        raise InvalidInputError(f"Expected a sampling rate sfreq > 0 [Hz], got {sfreq!r}")
    return float(sfreq)


def bandpass_sos(
    sfreq: float = SFREQ, band: tuple[float, float] = BAND_HZ, order: int = 4
) -> NDArray[np.float64]:
    """Butterworth band-pass ``band`` [Hz] as second-order sections, shape ``(order, 6)``.

    Raises:
        InvalidInputError: ``band`` is not ``0 < low < high < sfreq / 2``.
    """
    fs = _check_fs(sfreq)
    lo, hi = (float(b) for b in band)
    if not 0.0 < lo < hi < fs / 2:
        raise InvalidInputError(
            f"Expected a band 0 < low < high < {fs / 2:g} Hz (Nyquist), got ({lo:g}, {hi:g})"
        )
    return ss.butter(order, [lo, hi], btype="bandpass", fs=fs, output="sos")


def notch_sos(
    sfreq: float = SFREQ, freq: float = MAINS_HZ, quality: float = 30.0
) -> NDArray[np.float64]:
    """IIR notch at ``freq`` [Hz] (quality factor ``quality``) as one second-order section.

    Raises:
        InvalidInputError: ``freq`` is not inside ``(0, sfreq / 2)``.
    """
    fs = _check_fs(sfreq)
    if not 0.0 < float(freq) < fs / 2:
        raise InvalidInputError(
            f"Expected a notch frequency in (0, {fs / 2:g}) Hz, got {freq!r} (the mains of "
            f"EEGMMIDB is {MAINS_HZ:g} Hz)"
        )
    b, a = ss.iirnotch(float(freq), float(quality), fs=fs)
    return ss.tf2sos(b, a)


def preprocessing_sos(
    sfreq: float = SFREQ,
    band: tuple[float, float] = BAND_HZ,
    notch: float | None = MAINS_HZ,
) -> NDArray[np.float64]:
    """The band-pass followed by the notch (``notch=None``: no notch), as one SOS cascade."""
    sos = bandpass_sos(sfreq, band)
    if notch is not None:
        sos = np.vstack([sos, notch_sos(sfreq, notch)])
    return sos


class StreamingFilter:
    """The causal band-pass + notch over a multichannel stream, chunk by chunk.

    ``push`` of a whole run gives the same samples as ``push`` of its pieces in order.

    Args:
        n_channels: Number of channels.
        sfreq: Sampling rate [Hz].
        band: Pass band [Hz].
        notch: Notch frequency [Hz], or None.
    """

    def __init__(
        self,
        n_channels: int,
        sfreq: float = SFREQ,
        band: tuple[float, float] = BAND_HZ,
        notch: float | None = MAINS_HZ,
    ) -> None:
        self.sos = preprocessing_sos(sfreq, band, notch)
        self.n_channels = int(n_channels)
        self._zi: NDArray[np.float64] | None = None

    def reset(self) -> None:
        """Forget the state: the next chunk starts a new stream."""
        self._zi = None

    def push(self, chunk: NDArray[np.float64]) -> NDArray[np.float64]:
        """Filter the next samples, shape ``(n_channels, n)`` [V]; returns the same shape.

        Raises:
            InvalidInputError: Wrong channel count or non-finite samples.
        """
        x = np.asarray(chunk, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] != self.n_channels:
            raise InvalidInputError(
                f"Expected a chunk of shape ({self.n_channels}, n_samples), got {x.shape}"
            )
        if x.shape[1] == 0:
            return x.copy()
        if not np.all(np.isfinite(x)):
            raise InvalidInputError("Expected finite EEG samples, got NaN or inf")
        if self._zi is None:  # steady state for a constant input equal to the first sample
            zi0 = ss.sosfilt_zi(self.sos)  # (n_sections, 2)
            self._zi = zi0[:, None, :] * x[None, :, 0, None]
        y, self._zi = ss.sosfilt(self.sos, x, axis=1, zi=self._zi)
        return y


def filter_run(
    data: NDArray[np.float64],
    sfreq: float = SFREQ,
    band: tuple[float, float] = BAND_HZ,
    notch: float | None = MAINS_HZ,
) -> NDArray[np.float64]:
    """Causal band-pass + notch of a whole run, shape ``(n_channels, n_samples)`` [V]."""
    x = np.asarray(data, dtype=np.float64)
    if x.ndim != 2:
        raise InvalidInputError(f"Expected data of shape (n_channels, n_samples), got {x.shape}")
    return StreamingFilter(x.shape[0], sfreq, band, notch).push(x)


def normalize_windows(X: NDArray) -> NDArray[np.float32]:
    """Per-window normalisation: channel means removed, one std per window divided out.

    Args:
        X: Windows, shape ``(n, n_channels, n_samples)`` or one window ``(n_channels,
            n_samples)``.

    Returns:
        float32 array of the same shape, each window of mean 0 per channel and std 1 overall.

    Raises:
        InvalidInputError: Another rank, or NaN or inf samples (they came out as NaN windows).
    """
    A = np.asarray(X, dtype=np.float64)
    if A.ndim not in (2, 3):
        raise InvalidInputError(
            f"Expected windows of shape (n, n_channels, n_samples) or (n_channels, n_samples), "
            f"got {A.shape}"
        )
    if not np.all(np.isfinite(A)):
        raise InvalidInputError("Expected finite EEG windows to normalise, got NaN or inf")
    A = A - A.mean(axis=-1, keepdims=True)
    sd = A.std(axis=(-2, -1), keepdims=True)
    return (A / np.maximum(sd, 1e-12)).astype(np.float32)


class Windows(NamedTuple):
    """Labelled windows of one or more runs.

    Attributes:
        X: Normalised windows, ``(n, n_channels, n_samples)`` float32.
        y: Class labels (0 = T1, 1 = T2), ``(n,)``.
        run: Run number of each window, ``(n,)``.
        trial: Trial index, unique over all runs given, ``(n,)``.
        start: Start of each window in its run [s], ``(n,)``.
    """

    X: NDArray[np.float32]
    y: NDArray[np.int64]
    run: NDArray[np.int64]
    trial: NDArray[np.int64]
    start: NDArray[np.float64]

    def subset(self, mask: NDArray) -> Windows:
        """The windows where ``mask`` (bool or index array) selects."""
        return Windows(*(a[mask] for a in self))


def cut_windows(
    runs: list,
    length: float = WINDOW_S,
    step: float = STEP_S,
    band: tuple[float, float] = BAND_HZ,
    notch: float | None = MAINS_HZ,
) -> Windows:
    """Filter each run (:func:`filter_run`), cut windows inside its T1/T2 trials, normalise.

    Args:
        runs: :class:`~humanlike.eeg.loader.EEGRun` objects.
        length: Window length [s].
        step: Step between window starts inside a trial [s].
        band: Band-pass [Hz].
        notch: Notch [Hz] or None.

    Returns:
        :class:`Windows` (trials numbered over all runs in the order given).

    Raises:
        InvalidInputError: No runs, ``length``/``step`` not > 0, trials shorter than a window,
            runs of another channel count or sampling rate than the first, or no window at all
            (every trial past the end of its run's samples).
    """
    if not runs:
        raise InvalidInputError("Expected at least one EEG run to cut windows from, got none")
    if not (length > 0 and step > 0):
        raise InvalidInputError(f"Expected length > 0 and step > 0 [s], got {length}, {step}")
    Xs, ys, rs, ts, st = [], [], [], [], []
    trial_id = 0
    first = runs[0]
    for r in runs:
        if (r.data.shape[0], r.sfreq) != (first.data.shape[0], first.sfreq):
            raise InvalidInputError(
                f"{r.path}: expected the {first.data.shape[0]} channels at {first.sfreq:g} Hz "
                f"of {first.path} to cut windows of one shape, got {r.data.shape[0]} channels "
                f"at {r.sfreq:g} Hz"
            )
        x = filter_run(r.data, r.sfreq, band, notch)
        n = int(round(length * r.sfreq))
        onsets, durations, labels = r.trials()
        for onset, dur, lab in zip(onsets, durations, labels, strict=True):
            starts = np.arange(0.0, dur - length + 1e-9, step)
            if starts.size == 0:
                raise InvalidInputError(
                    f"{r.path}: expected trials of at least {length:g} s for the windows, got "
                    f"one of {dur:g} s at {onset:g} s"
                )
            for s in starts:
                a = int(round((onset + s) * r.sfreq))
                if a + n > x.shape[1]:
                    break
                Xs.append(x[:, a : a + n])
                ys.append(lab)
                rs.append(r.run)
                ts.append(trial_id)
                st.append(onset + s)
            trial_id += 1
    if not Xs:
        raise InvalidInputError(
            f"Expected trials inside the recorded samples to cut {length:g} s windows from, got "
            f"none: every trial of {[str(r.path) for r in runs]} ends after its run's data"
        )
    return Windows(
        X=normalize_windows(np.stack(Xs)),
        y=np.asarray(ys, dtype=np.int64),
        run=np.asarray(rs, dtype=np.int64),
        trial=np.asarray(ts, dtype=np.int64),
        start=np.asarray(st, dtype=np.float64),
    )
