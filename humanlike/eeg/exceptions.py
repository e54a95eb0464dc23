"""Exceptions of :mod:`humanlike.eeg`, subclasses of the roots in :mod:`humanlike.exceptions`.

Every message of an :class:`EEGFileError` names the file, what was expected and what came.
"""

from __future__ import annotations

from humanlike.exceptions import DataFormatError, HumanlikeError

__all__ = [
    "EEGFileError",
    "SamplingRateError",
    "ChannelSetError",
    "MissingAnnotationsError",
    "MissingClassesError",
    "TruncatedFileError",
    "DecoderError",
]


class EEGFileError(DataFormatError):
    """An EEG recording is missing, unreadable, or not of the PhysioNet EEGMMIDB layout."""


class SamplingRateError(EEGFileError):
    """The recording's sampling rate is not the one expected (160 Hz for EEGMMIDB)."""


class ChannelSetError(EEGFileError):
    """The recording's channels are not the 64 EEGMMIDB channels in their order."""


class MissingAnnotationsError(EEGFileError):
    """The recording carries no T0/T1/T2 event annotations."""


class MissingClassesError(EEGFileError):
    """The run lacks one of its two classes (no T1 or no T2 event)."""


class TruncatedFileError(EEGFileError):
    """The file is shorter than its EDF header says (a cut download or a damaged copy)."""


class DecoderError(HumanlikeError):
    """A decoder was used before ``fit``, or given data of another shape than it was fitted on."""
