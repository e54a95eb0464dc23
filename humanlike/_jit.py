"""Just-in-time compilation of the per-cycle numeric kernels (Numba).

The control loop and the single-sample swivel-model path run at 1 kHz on arrays of 3 to 30
entries, where a NumPy call costs more in dispatch (about 0.3-1 us) than in arithmetic. Their
numeric cores are therefore small functions compiled by Numba in nopython mode: one call does the
work of tens of NumPy calls. The Python classes stay the public interface and keep validation at
their boundary; the kernels trust their inputs (float64, shapes documented).

:func:`kernel` is the one decorator used for them: ``error_model="numpy"`` (a division by zero
gives inf/NaN like NumPy, which the callers' finiteness checks catch, instead of raising) and an
on-disk cache, so that only the first use after an install compiles (a few seconds). The cache
goes to ``NUMBA_CACHE_DIR`` if set, else beside the module (its ``__pycache__``), else to
Numba's user cache directory; where none is writable the kernels are compiled in memory in every
process instead.

Numba keys a cached kernel on its own source file only: a kernel that calls a kernel of another
module keeps its compiled copy of the callee when the callee's file changes. After editing a
kernel in a checkout, delete the caches (``find humanlike -name '*.nb[ic]' -delete``); an
installed release is not affected (docs/kernels.md lists the kernels).

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (for debugging; slow).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from numba import njit

__all__ = ["kernel"]


def kernel(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Compile ``fn`` in nopython mode, cached on disk where a cache location is writable."""
    try:
        return njit(cache=True, error_model="numpy")(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available" (read-only install)
        return njit(cache=False, error_model="numpy")(fn)
