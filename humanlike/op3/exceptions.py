"""Exceptions of :mod:`humanlike.op3`, subclasses of the roots in :mod:`humanlike.exceptions`."""

from __future__ import annotations

from humanlike.exceptions import DataFormatError, InvalidInputError, ModelFileError

__all__ = ["ImageShapeError", "DatasetFileError", "CheckpointError"]


class ImageShapeError(InvalidInputError):
    """An image or image batch does not have the shape a renderer or model expects."""


class DatasetFileError(DataFormatError):
    """An OP3 demonstration file is missing, corrupt, or not of the documented format."""


class CheckpointError(ModelFileError):
    """A training checkpoint or saved OP3 model cannot be read or belongs to another run."""
