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
module keeps its compiled copy of the callee when the callee's file changes. So that an edited
checkout never runs such a stale copy, :func:`drop_stale_kernel_caches` runs once when this module
is imported: where a file that defines kernels has changed since the last import (its size or
modification time), every cache beside the package's modules is deleted and the kernels compile
afresh at their next use. It does not look into ``NUMBA_CACHE_DIR``: with that set, delete the
caches there yourself after editing a kernel (docs/kernels.md).

Set ``NUMBA_DISABLE_JIT=1`` to run the kernels as plain Python (for debugging; slow).
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from numba import njit

__all__ = ["kernel", "drop_stale_kernel_caches"]

_STAMP = "kernel_sources.json"  # in the package's __pycache__: (mtime, size, kernels?) per file


def drop_stale_kernel_caches(root: Path) -> bool:
    """Delete the Numba caches under ``root`` if a module that defines kernels changed.

    A module defines kernels if its source contains ``@kernel``. The size and modification time
    of every ``.py`` file under ``root`` are kept in ``root/__pycache__/kernel_sources.json``;
    only files whose stamp changed are read again. Where a kernel module was changed, added or
    removed since the last call, or no stamp exists yet while caches do, every ``*.nbi`` and
    ``*.nbc`` file in the ``__pycache__`` folders under ``root`` is deleted (the kernels then
    compile afresh, a few seconds each process until the caches are written again). Anything
    that cannot be read or written (a read-only install) leaves the caches as they are.

    Args:
        root: The package folder.

    Returns:
        Whether caches were deleted.
    """
    stamp_path = root / "__pycache__" / _STAMP
    try:
        old = json.loads(stamp_path.read_text())
        if not isinstance(old, dict):
            old = None
    except (OSError, ValueError):
        old = None
    new: dict[str, list] = {}
    changed = False
    caches: list[Path] = []
    try:
        for folder, dirs, files in os.walk(root):
            dirs[:] = [d for d in dirs if d != "__pycache__" and not d.startswith(".")]
            here = Path(folder)
            for name in files:
                if not name.endswith(".py"):
                    continue
                path = here / name
                st = path.stat()
                rel = path.relative_to(root).as_posix()
                prev = old.get(rel) if old else None
                if isinstance(prev, list) and prev[:2] == [st.st_mtime_ns, st.st_size]:
                    has_kernel = bool(prev[2])
                else:
                    has_kernel = b"@kernel" in path.read_bytes()
                    was_kernel = isinstance(prev, list) and bool(prev[2])
                    changed |= has_kernel or was_kernel
                new[rel] = [st.st_mtime_ns, st.st_size, has_kernel]
            cache_dir = here / "__pycache__"
            if cache_dir.is_dir():
                caches += [p for p in cache_dir.iterdir() if p.suffix in (".nbi", ".nbc")]
        if old is None:
            changed = bool(caches)
        else:
            changed |= any(isinstance(v, list) and v[2] and k not in new for k, v in old.items())
        if changed:
            for p in caches:
                p.unlink(missing_ok=True)
        if new != old:
            stamp_path.parent.mkdir(exist_ok=True)
            tmp = stamp_path.with_name(f"{_STAMP}.{os.getpid()}")
            tmp.write_text(json.dumps(new))
            os.replace(tmp, stamp_path)
    except OSError:
        return False
    return changed


if not os.environ.get("NUMBA_CACHE_DIR"):
    drop_stale_kernel_caches(Path(__file__).resolve().parent)


def kernel(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Compile ``fn`` in nopython mode, cached on disk where a cache location is writable."""
    try:
        return njit(cache=True, error_model="numpy")(fn)
    except RuntimeError:  # "cannot cache function ...: no locator available" (read-only install)
        return njit(cache=False, error_model="numpy")(fn)
