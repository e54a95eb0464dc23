"""EEG motor imagery opens and closes the robot's gripper (seeds/003, issue 13).

PhysioNet EEGMMIDB recordings (EDF+, read with MNE-Python: the ``eeg`` extra) ->
preprocessing (causal band-pass 0.5-40 Hz, notch at the 60 Hz mains of the recording,
windows, per-window normalisation, augmentations) -> decoders behind one interface (the paper's
CNN-LSTM, EEGNet, CSP + LDA, Riemannian tangent space) -> evaluation without leakage -> a
decision rule streamed window by window -> the Panda's gripper in a grasp episode with the
controller of :mod:`humanlike.control`. See ``docs/eeg.md``.

Modules: :mod:`.runs` (the run protocol), :mod:`.loader`, :mod:`.preprocessing`,
:mod:`.augment`, :mod:`.decoders`, :mod:`.splits`, :mod:`.metrics`, :mod:`.compare`,
:mod:`.report`, :mod:`.decision`, :mod:`.streaming`, :mod:`.gripper`, :mod:`.episode`.
Importing this package loads neither MNE nor torch.
"""

from __future__ import annotations

from humanlike.eeg.decoders import DECODERS, Decoder, make_decoder
from humanlike.eeg.exceptions import (
    ChannelSetError,
    DecoderError,
    EEGFileError,
    MissingAnnotationsError,
    MissingClassesError,
    SamplingRateError,
    TruncatedFileError,
)
from humanlike.eeg.loader import EEGRun, find_runs, load_run, load_runs
from humanlike.eeg.preprocessing import Windows, cut_windows, filter_run, normalize_windows
from humanlike.eeg.runs import (
    CHANNELS,
    EXECUTED_LEFT_RIGHT,
    IMAGINED_LEFT_RIGHT,
    MAINS_HZ,
    RUN_TASKS,
    SFREQ,
)

__all__ = [
    "CHANNELS",
    "ChannelSetError",
    "DECODERS",
    "Decoder",
    "DecoderError",
    "EEGFileError",
    "EEGRun",
    "EXECUTED_LEFT_RIGHT",
    "IMAGINED_LEFT_RIGHT",
    "MAINS_HZ",
    "MissingAnnotationsError",
    "MissingClassesError",
    "RUN_TASKS",
    "SFREQ",
    "SamplingRateError",
    "TruncatedFileError",
    "Windows",
    "cut_windows",
    "filter_run",
    "find_runs",
    "load_run",
    "load_runs",
    "make_decoder",
    "normalize_windows",
]
