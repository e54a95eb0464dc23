"""Just-in-time compilation of the per-cycle numeric kernels (Numba).

The control loop and the single-sample swivel-model path run at 1 kHz on arrays of 3 to 30
entries, where a NumPy call costs more in dispatch (about 0.3-1 us) than in arithmetic. Their
numeric cores are therefore small functions compiled by Numba in nopython mode: one call does the
work of tens of NumPy calls. The Python classes stay the public interface and keep validation at
their boundary; the kernels trust their inputs (float64, C-contiguous, shapes documented).

``kernel`` is the one decorator used for them: ``cache=True`` (the machine code is written beside
the module, or to Numba's user cache, and reused by later processes: the first import on a fresh
install compiles for a few seconds), ``error_model="numpy"`` (a division by zero gives inf/NaN
like NumPy, which the callers' finiteness checks catch, instead of raising).

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (for debugging; slow).
"""

from __future__ import annotations

from numba import njit

__all__ = ["kernel"]

kernel = njit(cache=True, error_model="numpy")
"""Decorator: compile a function in nopython mode, cached on disk."""
