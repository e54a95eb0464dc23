"""One frame and one length unit per set of recordings (:func:`check_consistent`).

:func:`humanlike.datasets.load_demonstrations` calls :func:`check_consistent` on what it loads:

* *one frame*: the recordings of a set declare one vertical ``down`` (within 1 deg). Files read in
  one call share their reader's frame; a mix means files of different setups (a y-up Kinect next
  to a z-up motion-capture file) were read under format defaults. Recordings of different frames
  are combined as :class:`~humanlike.datasets.Demonstration` objects, each with its own ``down``
  (``load_demonstrations(a, down=...) + load_demonstrations(b, down=...)``).
* *one unit*: every recording's arm (median upper arm + forearm, [m]) lies within a factor
  :data:`MAX_LENGTH_RATIO` (4) of the set's median, and within :data:`ARM_LENGTH_RANGE`
  (0.1-3 m). People differ by far less than a factor 4 (ue_adl: 0.46-0.60 m); a file in
  centimetres or millimetres is off by 100 or 1000.

Which way gravity points cannot be checked from one arm's joint centres alone: the upper arm of a
climbing or swinging subject (CMU trial 01_14) is above the shoulder in 72 % of the frames, so no
test on the data separates a wrong ``down`` from an unusual motion.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from humanlike.datasets.demonstration import Demonstration
from humanlike.datasets.exceptions import InconsistentRecordingsError
from humanlike.datasets.features import REFERENCE_ARM_LENGTH
from humanlike.exceptions import InvalidInputError

__all__ = [
    "ARM_LENGTH_RANGE",
    "MAX_DOWN_ANGLE",
    "MAX_LENGTH_RATIO",
    "check_consistent",
]

MAX_DOWN_ANGLE = float(np.deg2rad(1.0))
"""Largest angle between the ``down`` vectors of two recordings of one set [rad]."""

MAX_LENGTH_RATIO = 4.0
"""Largest ratio of one recording's arm length to the set's median (either way)."""

ARM_LENGTH_RANGE = (0.1, 3.0)
"""Plausible upper arm + forearm length of a recording in metres [m]."""


def _listing(demos: Sequence[Demonstration], idx: Sequence[int], limit: int = 8) -> str:
    names = [demos[i].source_name for i in idx[:limit]]
    more = f" and {len(idx) - limit} more" if len(idx) > limit else ""
    return ", ".join(names) + more


def check_consistent(
    demos: Sequence[Demonstration], *, frames: bool = True, units: bool = True
) -> None:
    """Refuse a set of recordings that mixes frames or length units (see the module doc).

    Args:
        demos: The recordings of one set.
        frames: Check that all declare one ``down`` (within :data:`MAX_DOWN_ANGLE`).
        units: Check every arm length against the set's median (:data:`MAX_LENGTH_RATIO`) and
            :data:`ARM_LENGTH_RANGE` [m].

    Raises:
        InconsistentRecordingsError: The message names the odd recordings (file names), their
            ``down`` or arm length, and what the rest of the set has.
        InvalidInputError: ``demos`` is not a sequence of Demonstration objects.
    """
    if isinstance(demos, (str, bytes, Demonstration)) or not hasattr(demos, "__iter__"):
        raise InvalidInputError(
            f"Expected demos as a sequence of Demonstration objects, got {type(demos).__name__}"
        )
    demos = list(demos)
    odd = [i for i, d in enumerate(demos) if not isinstance(d, Demonstration)]
    if odd:
        raise InvalidInputError(
            f"Expected demos as Demonstration objects, got {type(demos[odd[0]]).__name__} at "
            f"index {odd[0]}"
        )
    if not demos:
        return
    if frames and len(demos) > 1:
        downs = np.array([d.down for d in demos])
        # group the recordings by their down, the largest group first
        groups: list[list[int]] = []
        for i, v in enumerate(downs):
            for g in groups:
                if downs[g[0]] @ v >= np.cos(MAX_DOWN_ANGLE):
                    g.append(i)
                    break
            else:
                groups.append([i])
        if len(groups) > 1:
            groups.sort(key=len, reverse=True)
            parts = "; ".join(
                f"down = ({', '.join(f'{x:.3g}' for x in downs[g[0]])}) for {len(g)} "
                f"({_listing(demos, g)})"
                for g in groups
            )
            raise InconsistentRecordingsError(
                f"Expected the recordings of one set to share one frame (one down direction), "
                f"got {len(groups)}: {parts}. Read each setup with its own down= and combine the "
                "Demonstration lists"
            )
    if units:
        lengths = np.array([sum(d.arm_lengths()) for d in demos])
        ref = float(np.median(lengths))
        lo, hi = ARM_LENGTH_RANGE
        if len(demos) > 1 and ref > 0:
            ratio = lengths / ref
            odd = [
                i
                for i in range(len(demos))
                if not (1 / MAX_LENGTH_RATIO <= ratio[i] <= MAX_LENGTH_RATIO)
            ]
            if odd:
                detail = ", ".join(
                    f"{demos[i].source_name} ({lengths[i]:.4g} m, x{ratio[i]:.3g})" for i in odd[:8]
                )
                more = f" and {len(odd) - 8} more" if len(odd) > 8 else ""
                raise InconsistentRecordingsError(
                    f"Expected one length unit (metres) for all recordings: upper arm + forearm "
                    f"within a factor {MAX_LENGTH_RATIO:g} of the set's median {ref:.3g} m, got "
                    f"{detail}{more}{_unit_hint(ratio[odd])}"
                )
        bad = [i for i in range(len(demos)) if not (lo <= lengths[i] <= hi)]
        if bad:
            detail = ", ".join(f"{demos[i].source_name} ({lengths[i]:.4g})" for i in bad[:8])
            more = f" and {len(bad) - 8} more" if len(bad) > 8 else ""
            hint = _unit_hint(lengths[bad] / REFERENCE_ARM_LENGTH, relative=False)
            raise InconsistentRecordingsError(
                f"Expected positions in metres: upper arm + forearm between {lo:g} and {hi:g} m, "
                f"got {detail}{more}{hint}"
            )


def _unit_hint(ratios: NDArray[np.float64], relative: bool = True) -> str:
    """A guess at the unit from the typical ratio of the odd lengths to the expected ones."""
    r = float(np.median(ratios))
    guesses = [(1000.0, "millimetres?"), (100.0, "centimetres?")]
    if relative:
        guesses += [(0.01, "the others in centimetres?"), (0.001, "the others in millimetres?")]
    for factor, hint in guesses:
        if factor / 3 <= r <= factor * 3:
            return f" (about x{factor:g}: {hint})"
    return ""
