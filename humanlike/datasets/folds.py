"""Leave-one-group-out folds over a list of recordings: by trajectory, subject or task.

:func:`group_folds` answers "which recordings does fold ``j`` train on and which does it test
on?" for the split protocols of an evaluation:

* ``by="trajectory"``: each recording is a group (the paper's leave-one-trajectory-out); with
  ``k`` groups fewer than recordings, the recordings are dealt round-robin (recording ``i`` goes
  to fold ``i mod k``), the order :mod:`humanlike.learning.evaluation` has always used;
* ``by="subject"`` / ``by="task"``: the recordings of one :attr:`~Demonstration.subject`
  (:attr:`~Demonstration.task`) form a group; the groups are sorted by label, and with ``k``
  given the sorted labels are dealt round-robin into ``k`` folds (label ``j`` to fold
  ``j mod k``). The labels come from the file names (:mod:`humanlike.datasets.naming`).

Folds are deterministic: the same recordings in the same order give the same folds.
"""

from __future__ import annotations

from collections.abc import Sequence
from numbers import Integral
from typing import NamedTuple

from humanlike.datasets.demonstration import Demonstration
from humanlike.datasets.exceptions import MissingGroupKeyError
from humanlike.datasets.naming import NAME_PATTERNS
from humanlike.exceptions import InvalidInputError

__all__ = ["GROUP_KEYS", "Fold", "group_folds"]

GROUP_KEYS = ("trajectory", "subject", "task")
"""What :func:`group_folds` can group by."""


class Fold(NamedTuple):
    """One fold of a leave-one-group-out split.

    Attributes:
        name: The held-out group(s): subject or task labels joined by ``+``, or the recording
            names (``a+b``, ``a+3`` for more than two).
        train: Indices of the training recordings in the list given, increasing.
        test: Indices of the held-out recordings, increasing.
    """

    name: str
    train: list[int]
    test: list[int]


def group_folds(
    demos: Sequence[Demonstration],
    by: str = "trajectory",
    k: int | None = None,
    *,
    name: str = "k",
) -> list[Fold]:
    """Leave-one-group-out folds (see the module doc).

    Args:
        demos: The recordings, in the order the indices refer to.
        by: ``"trajectory"``, ``"subject"`` or ``"task"``.
        k: Number of folds; None means one per group. ``2 <= k <=`` the number of groups.
        name: What the messages call ``k`` (a caller's own option, ``"folds"``).

    Returns:
        ``k`` (or one per group) :class:`Fold` ``(name, train, test)``, in fold order; every
        recording is in exactly one ``test``.

    Raises:
        MissingGroupKeyError: ``by`` is ``"subject"`` or ``"task"`` and some recordings have no
            such label (their file names matched no pattern with that group); the message names
            them and the patterns expected.
        InvalidInputError: An item that is not a Demonstration, an unknown ``by``, fewer than 2
            groups, or ``k`` out of range.
    """
    demos = list(demos)
    odd = [i for i, d in enumerate(demos) if not isinstance(d, Demonstration)]
    if odd:
        raise InvalidInputError(
            f"Expected demos as Demonstration objects, got {type(demos[odd[0]]).__name__} at "
            f"index {odd[0]}"
        )
    if by not in GROUP_KEYS:
        raise InvalidInputError(f"Expected by among {GROUP_KEYS}, got {by!r}")
    n = len(demos)
    if by == "trajectory":
        n_groups = n
        k = _check_k(n if k is None else k, n_groups, "recordings", name)
        groups = [list(range(i, n, k)) for i in range(k)]
        names = [
            "+".join(demos[j].name for j in g)
            if len(g) <= 2
            else f"{demos[g[0]].name}+{len(g) - 1}"
            for g in groups
        ]
    else:
        labels = [str(getattr(d, by)) for d in demos]
        missing = [i for i, lab in enumerate(labels) if not lab]
        if missing:
            shown = ", ".join(demos[i].source_name for i in missing[:8])
            more = f" and {len(missing) - 8} more" if len(missing) > 8 else ""
            known = "; ".join(p.describe() for p in NAME_PATTERNS.values())
            raise MissingGroupKeyError(
                f"Expected a {by} label on every recording to split by {by}, got none on "
                f"{len(missing)} of {n}: {shown}{more}. The {by} comes from the file name: "
                f"built-in patterns {known}; pass name_pattern= with a (?P<{by}>...) group for "
                "other names"
            )
        keys = sorted(set(labels))
        shown_keys = ", ".join(keys[:5]) + (" ..." if len(keys) > 5 else "")
        k = _check_k(len(keys) if k is None else k, len(keys), f"{by}s ({shown_keys})", name)
        fold_keys = [keys[j::k] for j in range(k)]
        groups = [[i for i, lab in enumerate(labels) if lab in set(fk)] for fk in fold_keys]
        names = ["+".join(fk) for fk in fold_keys]
    out = []
    for name, test in zip(names, groups, strict=True):
        held = set(test)
        out.append(Fold(name, [i for i in range(n) if i not in held], test))
    return out


def _check_k(k: object, n_groups: int, what: str, name: str) -> int:
    if n_groups < 2:
        raise InvalidInputError(f"Expected at least 2 {what} to leave one out, got {n_groups}")
    if isinstance(k, bool) or not isinstance(k, Integral) or not 2 <= int(k) <= n_groups:
        raise InvalidInputError(f"Expected 2 <= {name} <= {n_groups} {what}, got {k!r}")
    return int(k)
