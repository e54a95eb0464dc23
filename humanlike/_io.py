"""Files that are written whole or not at all, and output locations checked before the work.

* :func:`atomic_path`: a context manager that yields a temporary path in the target's folder
  for a writer that wants a file name (``savefig``, ``safetensors``, ``numpy.savez``); on
  success the temporary file replaces the target (:func:`os.replace`, atomic on POSIX and
  Windows), on an exception it is removed and the target is left as it was.
* :func:`atomic_write_text` / :func:`atomic_write_bytes`: the same for content in memory.
* :func:`check_output_dir` / :func:`check_output_file`: refuse an output location that cannot be
  written (missing parent folder, a file where a folder belongs, a read-only folder) with an
  :class:`~humanlike.exceptions.InvalidInputError` naming the option, *before* a long
  computation starts. Writability is probed by creating and removing a temporary file (a
  permission check would pass for root on a read-only file system). The folders
  :func:`check_output_dir` creates are remembered, so that a command refused after the check
  (a bad input found later) can remove them again while they are empty
  (:func:`remove_created_empty_dirs`; the CLI does it for every verb).

This module imports only the standard library and the exceptions.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from humanlike.exceptions import InvalidInputError

__all__ = [
    "as_path",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_dir",
    "check_output_file",
    "check_regular_file",
    "forget_created_dirs",
    "make_output_file",
    "memory_bytes",
    "output_dir",
    "remove_created_empty_dirs",
]

_UMASK = os.umask(0)
os.umask(_UMASK)

_CREATED_DIRS: list[Path] = []
"""Folders :func:`check_output_dir` created in this process, outermost first."""


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary file name beside ``path``; it becomes ``path`` when the block succeeds.

    The temporary name keeps the suffix of ``path`` (writers such as ``savefig`` choose the
    format by it). The parent folder must exist.

    Raises:
        OSError: The folder cannot be written (from :func:`tempfile.mkstemp`).
    """
    p = Path(path)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{p.name}.", suffix=f".tmp{p.suffix}", dir=p.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # mkstemp makes 0600, and some writers (safetensors) recreate the file: set the usual
        # mode of a new file on what was written, just before it takes the target's name
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file in the same folder, then rename)."""
    p = Path(path)
    with atomic_path(p) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return p


def atomic_write_text(path: str | Path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode(encoding))


def as_path(path: object, name: str, error: type[Exception] = InvalidInputError) -> Path:
    """``path`` as a :class:`~pathlib.Path`, or ``error`` if it is not a str or os.PathLike.

    Raises:
        error: ``Expected <name> as a file name (str or os.PathLike), got int``.
    """
    if not isinstance(path, (str, os.PathLike)):
        raise error(
            f"Expected {name} as a file name (str or os.PathLike), got {type(path).__name__}"
        )
    return Path(path)


def _probe_writable(folder: Path, what: str) -> None:
    try:
        fd, name = tempfile.mkstemp(prefix=".humanlike-probe-", dir=folder)
    except OSError as exc:
        raise InvalidInputError(
            f"Expected {what} in a writable folder, got {str(folder)!r}, which cannot be "
            f"written ({exc.strerror or exc})"
        ) from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(name)


def check_output_dir(path: str | Path, name: str = "--out", *, parents: bool = False) -> Path:
    """Check that the output folder ``path`` can be created or written; create it.

    The folder may be missing (it is then created), but its parent folder must exist, or with
    ``parents`` its nearest existing ancestor (the missing folders between are created).

    Args:
        path: The output folder.
        name: The option or argument named in the messages.
        parents: Create missing parent folders too (``humanlike simulate --out sim/teleop``).

    Returns:
        ``path`` as a :class:`~pathlib.Path`; the folder exists afterwards.

    Raises:
        InvalidInputError: ``path`` is a file, its parent folder is missing or a file, or the
            folder is not writable. The messages::

                Expected --out to be a folder, got 'x.txt', an existing file
                Expected the parent folder of --out 'a/b/c' to exist, got no folder 'a/b'
                Expected --out in a writable folder, got 'ro', which cannot be written (...)
    """
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InvalidInputError(f"Expected {name} to be a folder, got {str(p)!r}, an existing file")
    if not p.exists():
        parent = p.absolute().parent
        if parents:
            while not parent.exists() and parent != parent.parent:
                parent = parent.parent
        if not parent.is_dir():
            raise InvalidInputError(
                f"Expected the parent folder of {name} {str(p)!r} to exist, got no folder "
                f"{str(p.parent)!r}"
            )
        _probe_writable(parent, name)
        missing = [p.absolute()]
        while not missing[-1].parent.exists():
            missing.append(missing[-1].parent)
        try:
            p.mkdir(parents=parents)
        except OSError as exc:
            raise InvalidInputError(
                f"Expected {name} {str(p)!r} to be creatable, got {exc.strerror or exc}"
            ) from None
        _CREATED_DIRS.extend(reversed(missing))
    _probe_writable(p, name)
    return p


def _remove_created_since(start: int) -> list[Path]:
    """Remove the folders created after the first ``start`` that are still empty; forget them."""
    removed = []
    for d in reversed(_CREATED_DIRS[start:]):
        with contextlib.suppress(OSError):
            d.rmdir()
            removed.append(d)
    del _CREATED_DIRS[start:]
    return removed


def remove_created_empty_dirs() -> list[Path]:
    """Remove the folders :func:`check_output_dir` created that are still empty; forget all.

    Only empty folders are removed (:meth:`pathlib.Path.rmdir`), innermost first, so nothing a
    command wrote is ever deleted. Called when a command fails after checking its output.

    Returns:
        The folders removed.
    """
    return _remove_created_since(0)


@contextlib.contextmanager
def output_dir(path: str | Path, name: str = "--out", *, parents: bool = False) -> Iterator[Path]:
    """:func:`check_output_dir` for a block of work: where the block raises (a refusal found
    later, a bug, Ctrl-C), the folders created since it began are removed again while they are
    still empty, innermost first, and the exception goes on. For a library function that checks
    its own output folder (``run_and_save``); the CLI does the same for every verb.
    """
    start = len(_CREATED_DIRS)
    p = check_output_dir(path, name, parents=parents)
    try:
        yield p
    except BaseException:
        _remove_created_since(start)
        raise


def forget_created_dirs() -> None:
    """Forget the folders created so far (a command starts; its own folders are its to keep)."""
    _CREATED_DIRS.clear()


def check_output_file(path: str | Path, name: str = "--out") -> Path:
    """Check that the output file ``path`` can be written (atomically, beside its final name).

    Args:
        path: The file to be written (it may exist: it will be replaced).
        name: The option or argument named in the messages.

    Raises:
        InvalidInputError: ``path`` is a folder, its parent folder is missing, or that folder
            is not writable (same messages as :func:`check_output_dir`).
    """
    p = Path(path)
    if p.is_dir():
        raise InvalidInputError(f"Expected {name} to be a file name, got {str(p)!r}, a folder")
    parent = p.absolute().parent
    if not parent.is_dir():
        raise InvalidInputError(
            f"Expected the parent folder of {name} {str(p)!r} to exist, got no folder "
            f"{str(p.parent)!r}"
        )
    _probe_writable(parent, name)
    return p


def make_output_file(path: object, name: str = "path") -> Path:
    """Check an output file whose missing parent folders are made: :func:`check_output_file`
    after creating the folders, refusing a file where a folder belongs.

    Raises:
        InvalidInputError: Not a path, a file among its parents, a parent that cannot be
            made, or the messages of :func:`check_output_file`.
    """
    p = as_path(path, name)
    file_above = next((a for a in p.parents if a.exists() and not a.is_dir()), None)
    if file_above is not None:
        raise InvalidInputError(
            f"Expected {name} {str(p)!r} under folders, got {str(file_above)!r}, a file"
        )
    try:
        p.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InvalidInputError(
            f"Expected {name} {str(p)!r} in a folder that can be made, got {exc.strerror or exc}"
        ) from None
    return check_output_file(p, name)


def check_regular_file(
    path: str | Path, what: str, error: type[Exception] = InvalidInputError
) -> os.stat_result:
    """Check that ``path`` is an existing regular file before it is opened; return its stat.

    A FIFO would block the reader forever and a device such as ``/dev/zero`` would fill the
    memory, so anything but a regular file (after following symlinks) is refused.

    Args:
        path: The file.
        what: What it should be, for the message (``"OP3 model file"``).
        error: The exception class to raise (a :class:`~humanlike.HumanlikeError` subclass).

    Raises:
        error: ``<what> not found: <path>``, or ``expected <what> ..., got a folder / FIFO /
            device / a symlink loop``.
    """
    as_path(path, what, error)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except OSError as exc:
        raise error(f"expected {what} at {path}, got {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = "a folder" if stat.S_ISDIR(st.st_mode) else "not a regular file (FIFO, device)"
        raise error(f"expected {what} at {path}, got {kind}")
    return st


def memory_bytes() -> int | None:
    """Physical memory of this machine [bytes], or None where the platform does not say."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return None
