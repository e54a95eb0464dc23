"""Exceptions of :mod:`humanlike.nav.imitation`, subclasses of :mod:`humanlike.exceptions`' roots.

Every message says what was expected and what came.
"""

from __future__ import annotations

from humanlike.exceptions import HumanlikeError, InvalidInputError, ModelFileError

__all__ = [
    "UnknownTaskError",
    "PolicyOutputError",
    "ExpertError",
    "CollectionStateError",
]


class UnknownTaskError(InvalidInputError):
    """A task index or name is not one of the tasks the policy or the world knows."""


class PolicyOutputError(InvalidInputError):
    """A policy returned an action of the wrong size or with a non-finite value."""


class ExpertError(HumanlikeError):
    """The expert returned an action that is not 2 finite numbers (NaN, inf, wrong size)."""


class CollectionStateError(ModelFileError):
    """A collection folder to resume from is corrupt or belongs to another configuration."""
