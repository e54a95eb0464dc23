"""Exceptions of :mod:`humanlike.nav`, subclasses of the roots in :mod:`humanlike.exceptions`."""

from __future__ import annotations

from humanlike.exceptions import DataFormatError, InvalidInputError, ModelFileError

__all__ = ["WorldFileError", "CollisionError", "DepthImageError", "NavModelFileError"]


class WorldFileError(DataFormatError):
    """A world file is missing, does not parse, or is not of the documented format."""


class CollisionError(InvalidInputError):
    """A pose asked for (a start pose) puts the robot's footprint inside an obstacle."""


class DepthImageError(InvalidInputError):
    """A depth image or batch has the wrong shape, dtype, or non-finite values."""


class NavModelFileError(ModelFileError):
    """A saved TaiNet model file cannot be read or is of another kind or version."""
