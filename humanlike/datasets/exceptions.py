"""The exceptions of :mod:`humanlike.datasets`, subclasses of :class:`humanlike.HumanlikeError`.

Readers raise :class:`~humanlike.exceptions.DataFormatError` for a malformed file and
:class:`~humanlike.exceptions.InvalidInputError` for a bad argument; the classes here name the
failures of a *set* of recordings.
"""

from __future__ import annotations

from humanlike.exceptions import DataFormatError, InvalidInputError

__all__ = ["InconsistentRecordingsError", "MissingGroupKeyError"]


class InconsistentRecordingsError(DataFormatError):
    """Recordings loaded together disagree on their frame (``down``) or their length unit.

    The message names the odd recordings and what the others have.
    """


class MissingGroupKeyError(InvalidInputError):
    """A split asks for a grouping key (subject, task) that some recordings do not carry.

    The message names the recordings without it and the file-name pattern that was expected.
    """
