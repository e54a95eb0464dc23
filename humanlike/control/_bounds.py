"""Range checks of the control layer's configuration fields and callable outputs.

Thin adapters of :func:`humanlike._checks.check_range`, :func:`~humanlike._checks.check_int`
and :func:`~humanlike._checks.check_vector` (one wording per kind of check) for the bounds a
field's meaning needs (a gain > 0, a count >= 1, a mass >= 0), plus ``True``/``False`` fields,
``+inf`` as a documented "off" value and the rule that every dataclass field has a check.
Every refusal is an :class:`~humanlike.exceptions.InvalidInputError` naming the field, what was
expected and what came.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import fields

import numpy as np

from humanlike._checks import check_int, check_range, check_vector
from humanlike.exceptions import InvalidInputError

__all__ = ["check_bool", "check_count", "check_number", "check_numbers", "check_fields"]


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def check_number(
    x: object,
    name: str,
    unit: str = "",
    *,
    low: float | None = None,
    high: float | None = None,
    strict: bool = False,
    allow_inf: bool = False,
) -> float:
    """One real number in a range (:func:`humanlike._checks.check_range`); return it as a float.

    Args:
        x: The value.
        name: Its name in the message (``"ControllerConfig.hand_gain"``).
        unit: Its unit in the message (``"[1/s]"``).
        low: Lower bound, or None.
        high: Upper bound (inclusive), or None.
        strict: ``x > low`` instead of ``x >= low``.
        allow_inf: Accept ``+inf`` (a documented "off" value).

    Raises:
        InvalidInputError: A bool, not a real number, NaN, inf (unless allowed) or out of
            range: ``Expected ControllerConfig.hand_gain in (0, inf) [1/s], got 0.0``.
    """
    if isinstance(x, (bool, np.bool_)):
        raise InvalidInputError(f"Expected {name} to be a number{_unit(unit)}, got {x!r}")
    if allow_inf and isinstance(x, numbers.Real) and x == math.inf and high is None:
        return math.inf
    return check_range(x, name, low, high, unit, lo_open=strict)


def check_count(x: object, name: str, low: int = 1) -> int:
    """An integer ``>= low`` (a cycle count): :func:`humanlike._checks.check_int`.

    Raises:
        InvalidInputError: ``Expected ControllerConfig.conditioning_every an integer >= 1,
            got 0``.
    """
    return check_int(x, name, low)


def check_bool(x: object, name: str) -> bool:
    """A ``bool`` (or NumPy bool).

    Raises:
        InvalidInputError: ``Expected AdaptiveConfig.enabled to be True or False, got 'yes'``.
    """
    if not isinstance(x, (bool, np.bool_)):
        raise InvalidInputError(f"Expected {name} to be True or False, got {x!r}")
    return bool(x)


def check_numbers(
    x: object, name: str, unit: str = "", *, low: float | None = None, n: int | None = None
) -> tuple[float, ...]:
    """A finite 1-D sequence of numbers ``>= low`` (a per-joint gain); return it as a tuple.

    Raises:
        InvalidInputError: Wrong shape, NaN/inf, or an entry below ``low``:
            ``Expected ImpedanceConfig.stiffness in [0, inf) [N m/rad], got (2000.0, -1.0)``.
    """
    a = check_vector(x, n, name, unit)  # type: ignore[arg-type]
    if low is not None and np.any(a < low):
        raise InvalidInputError(f"Expected {name} in [{low:g}, inf){_unit(unit)}, got {x!r}")
    return tuple(float(v) for v in a)


def check_fields(cfg: object, rules: dict) -> None:
    """Validate every dataclass field of ``cfg`` with ``rules[name](value, "Class.name")``.

    A field without a rule is a programming error (every field is validated): it raises
    ``AssertionError`` rather than passing unchecked.
    """
    cls = type(cfg).__name__
    for f in fields(cfg):  # type: ignore[arg-type]
        if f.name not in rules:
            raise AssertionError(f"{cls}.{f.name} has no validation rule")
        rule = rules[f.name]
        if rule is not None:
            rule(getattr(cfg, f.name), f"{cls}.{f.name}")
