r"""Subject, task, repetition and arm side of a recording, parsed from its file name.

A *name pattern* is a regular expression matched in full (:meth:`re.Pattern.fullmatch`) against
the file's stem (the name without its extension, ``ADL001_FR1_R`` for ``ADL001_FR1_R.csv``). Its
named groups fill the :class:`~humanlike.datasets.Demonstration`:

* ``subject`` -> :attr:`~humanlike.datasets.Demonstration.subject` (the text as matched);
* ``task`` -> :attr:`~humanlike.datasets.Demonstration.task` (through :attr:`NamePattern.tasks`
  when the code is listed there, else as matched);
* ``rep`` -> :attr:`~humanlike.datasets.Demonstration.repetition` (digits, as an ``int``);
* ``side`` -> :attr:`~humanlike.datasets.Demonstration.side` (``R``/``L``/``right``/``left``, any
  case);
* any other named group (``trial`` of the CMU names) -> ``meta["name_fields"]``, which holds every
  group as matched, together with ``meta["name_pattern"]``, the pattern's name.

Built-in patterns (:data:`NAME_PATTERNS`, tried in this order; the first that matches wins):

==================  ==================================  ============================================
name                file names                          fields
==================  ==================================  ============================================
``ue_adl``          ``ADL{subject}_{task}{rep}_{R|L}``  subject ``ADL001``; task ``F?``/``A?``/
                                                        ``D?``/``C?`` (second letter: the arm) ->
                                                        ``forward_reach``, ``reach_across``,
                                                        ``drinking``, ``combing_hair``; rep; side
``cmu_mocap``       ``{subject}_{trial}_{R|L}``         subject ``01``; trial (meta); side
``human_assembly``  ``Task{t}_Human{h}_trial{r}``       task ``Task1``; subject ``Human1``; rep
==================  ==================================  ============================================

A file whose stem matches no pattern keeps empty ``subject``/``task`` (and ``repetition`` None):
loading never fails for its name, but a split by subject or task refuses it
(:func:`humanlike.datasets.group_folds`). Pass your own pattern as ``name_pattern=`` to
:func:`humanlike.datasets.load_demonstrations`, e.g.
``r"(?P<subject>P\d+)-(?P<task>[a-z]+)-(?P<rep>\d+)"`` for ``P07-reach-3.csv``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

from humanlike.exceptions import DataFormatError, InvalidInputError

__all__ = [
    "NAME_FIELDS",
    "NAME_PATTERNS",
    "NamePattern",
    "ParsedName",
    "parse_name",
    "resolve_name_patterns",
]

NAME_FIELDS = ("subject", "task", "rep", "side")
"""The named groups of a pattern that fill :class:`~humanlike.datasets.Demonstration` fields."""

_SIDES = {"r": "right", "right": "right", "l": "left", "left": "left"}


@dataclass(frozen=True)
class NamePattern:
    """A named file-name pattern.

    Attributes:
        name: Short name, stored in ``meta["name_pattern"]`` of what it parsed.
        regex: Matched in full against the file stem; named groups as in the module doc.
        tasks: Task code (as matched) -> task label; codes not listed are kept as matched.
        example: A file stem it matches, for error messages.
    """

    name: str
    regex: re.Pattern[str]
    tasks: Mapping[str, str] = field(default_factory=dict)
    example: str = ""

    def describe(self) -> str:
        """``name: regex (e.g. example)``, for messages."""
        ex = f" (e.g. {self.example})" if self.example else ""
        return f"{self.name}: {self.regex.pattern}{ex}"


@dataclass(frozen=True)
class ParsedName:
    """What a pattern read from one file stem.

    Attributes:
        pattern: The :attr:`NamePattern.name` that matched.
        subject: Subject label, ``""`` when the pattern has no ``subject`` group.
        task: Task label (mapped), ``""`` when none.
        repetition: Repetition number, None when none.
        side: ``"right"``/``"left"``, None when the name does not say.
        fields: Every named group as matched (None for a group that did not take part).
    """

    pattern: str
    subject: str = ""
    task: str = ""
    repetition: int | None = None
    side: str | None = None
    fields: Mapping[str, str | None] = field(default_factory=dict)


NAME_PATTERNS: Mapping[str, NamePattern] = MappingProxyType(
    {
        "ue_adl": NamePattern(
            "ue_adl",
            re.compile(r"(?P<subject>ADL\d+)_(?P<task>[FADC])[RL](?P<rep>\d+)_(?P<side>[RL])"),
            MappingProxyType(
                {
                    "F": "forward_reach",
                    "A": "reach_across",
                    "D": "drinking",
                    "C": "combing_hair",
                }
            ),
            "ADL001_FR1_R",
        ),
        "cmu_mocap": NamePattern(
            "cmu_mocap",
            re.compile(r"(?P<subject>\d+)_(?P<trial>\d+)_(?P<side>[RL])"),
            example="01_02_R",
        ),
        "human_assembly": NamePattern(
            "human_assembly",
            re.compile(r"(?P<task>Task\d+)_(?P<subject>Human\d+)_trial(?P<rep>\d+)"),
            example="Task1_Human2_trial1",
        ),
    }
)
"""The built-in patterns, in the order :func:`parse_name` tries them (see the module doc)."""


PatternLike = str | re.Pattern[str] | NamePattern


def resolve_name_patterns(
    name_pattern: PatternLike | Sequence[PatternLike] | None,
) -> tuple[NamePattern, ...]:
    """The patterns to try for ``name_pattern`` of :func:`~humanlike.datasets.load_demonstrations`.

    Args:
        name_pattern: None for the built-in :data:`NAME_PATTERNS`; a regex (text or compiled) or a
            :class:`NamePattern`; or a sequence of these, tried in order.

    Returns:
        The patterns, in the order to try them.

    Raises:
        InvalidInputError: A regex that does not compile or has none of the named groups
            ``subject``, ``task``, ``rep``, ``side``.
    """
    if name_pattern is None:
        return tuple(NAME_PATTERNS.values())
    items = (
        list(name_pattern)
        if isinstance(name_pattern, Sequence) and not isinstance(name_pattern, str)
        else [name_pattern]
    )
    out: list[NamePattern] = []
    for i, item in enumerate(items):
        if isinstance(item, NamePattern):
            pat = item
        elif isinstance(item, (str, re.Pattern)):
            try:
                rx = re.compile(item)
            except re.error as exc:
                raise InvalidInputError(
                    f"Expected name_pattern as a regular expression, got {item!r} ({exc})"
                ) from None
            pat = NamePattern("custom" if len(items) == 1 else f"custom{i + 1}", rx)
        else:
            raise InvalidInputError(
                "Expected name_pattern as a regex, a NamePattern or a list of them, got "
                f"{type(item).__name__}"
            )
        if not set(pat.regex.groupindex) & set(NAME_FIELDS):
            raise InvalidInputError(
                f"Expected name_pattern with at least one of the named groups "
                f"{', '.join(f'(?P<{g}>...)' for g in NAME_FIELDS)}, got {pat.regex.pattern!r}"
            )
        out.append(pat)
    if not out:
        raise InvalidInputError("Expected at least one name pattern, got an empty list")
    return tuple(out)


def parse_name(
    stem: str, patterns: PatternLike | Sequence[PatternLike] | None = None
) -> ParsedName | None:
    """Subject, task, repetition and side from a file stem, by the first pattern that matches.

    Args:
        stem: File name without its extension (``"ADL003_DL2_L"``).
        patterns: As ``name_pattern`` of :func:`resolve_name_patterns` (None: built-in).

    Returns:
        The :class:`ParsedName`, or None when no pattern matches the whole stem.

    Raises:
        DataFormatError: A ``rep`` group that is not digits or a ``side`` group that is not
            R/L/right/left.
        InvalidInputError: ``stem`` is not text, or a bad pattern (see
            :func:`resolve_name_patterns`).
    """
    if not isinstance(stem, str):
        raise InvalidInputError(f"Expected stem as a file name (str), got {type(stem).__name__}")
    for pat in resolve_name_patterns(patterns):
        m = pat.regex.fullmatch(stem)
        if m is None:
            continue
        g = m.groupdict()
        rep: int | None = None
        if g.get("rep") is not None:
            rep_text = str(g["rep"])
            if not rep_text.isdigit():
                raise DataFormatError(
                    f"{stem}: expected the repetition (?P<rep>...) of name pattern "
                    f"{pat.name!r} as digits, got {rep_text!r}"
                )
            rep = int(rep_text)
        side: str | None = None
        if g.get("side") is not None:
            side = _SIDES.get(str(g["side"]).lower())
            if side is None:
                raise DataFormatError(
                    f"{stem}: expected the side (?P<side>...) of name pattern {pat.name!r} as "
                    f"R, L, right or left, got {g['side']!r}"
                )
        task = g.get("task") or ""
        return ParsedName(
            pattern=pat.name,
            subject=g.get("subject") or "",
            task=pat.tasks.get(task, task),
            repetition=rep,
            side=side,
            fields=dict(g),
        )
    return None
