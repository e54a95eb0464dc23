"""Readers for recordings of a human arm: our arm CSV, Kinect v2 skeleton CSV, human_assembly.

**Bad-row policy** (all readers). Line numbers are 1-based lines of the file.

* A *broken* row - wrong number of columns, or text that is not a number - always raises
  :class:`~humanlike.exceptions.DataFormatError` naming the file and the offending lines: a broken
  file is not a sensor dropout and is never silently repaired.
* A *dropout* row - an empty field, ``nan``/``inf``, a zero quaternion, (OpenPose) a joint at
  exactly ``(0, 0, 0)``, or an arm whose swivel angle is undefined (elbow on the shoulder-wrist
  line, wrist on the shoulder) - is dropped with ``bad_rows="drop"`` (the default): it is
  counted, its line number stored in :attr:`Demonstration.dropped_lines`, and a
  :class:`DroppedRowsWarning` names them. With ``bad_rows="raise"`` it raises instead. If fewer
  than 2 rows or less than half of the rows survive, the reader raises.

**Arm CSV** (ours): comma-separated, one header line with the column names (any order; ``#``
lines are comments), then one row per sample::

    t,shoulder_x,shoulder_y,shoulder_z,elbow_x,elbow_y,elbow_z,wrist_x,wrist_y,wrist_z
    (optionally followed by ,hand_qx,hand_qy,hand_qz,hand_qw)

``t`` in seconds, positions in metres, all in one frame; the optional hand quaternion
``(x, y, z, w)`` is the orientation of the hand frame (see :mod:`humanlike.datasets.features`) in
that same frame. Gravity is given with ``down=`` (``(0, 0, -1)`` for a z-up frame, ``(0, -1, 0)``
for a y-up camera); the subject's forward direction with ``forward=`` (default: the file's x axis
made horizontal).

**Arm CSV header comment.** :func:`write_arm_csv` writes what the numbers alone do not say as
``key = value`` comment lines above the column names, after a first line that marks the file as
ours (here the file of ``read_human_assembly("Task1_Human1_trial1.txt")``)::

    # humanlike arm CSV: Task1_Human1_trial1
    # down = 0.0,1.0,0.0
    # side = right
    # left = 0.350482240319252,0.007821545004844666,0.024000048637390137
    t,shoulder_x,shoulder_y,shoulder_z,elbow_x,elbow_y,elbow_z,wrist_x,wrist_y,wrist_z

``down`` and ``side`` always, ``left`` (the subject's left direction, from the shoulder line)
and ``forward = x,y,z`` only when the recording has them; vectors as three comma-separated
numbers in the file's frame. :func:`read_arm_csv` takes each of them from the header when its
caller does not pass it; an argument that is passed wins, and an :class:`ArmCsvHeaderWarning`
says so when it disagrees with the header (a ``forward=`` given replaces the header's ``left``
and ``forward`` together, as both set the heading). Only files whose first comment starts with
``humanlike arm CSV`` are read this way (the older one-line form ``# humanlike arm CSV: NAME;
down = ...; side = ...`` too); other comments are ignored. The numbers are written to full
double precision, so ``read_arm_csv(write_arm_csv(demo, path))`` gives back the same times,
positions, down, side and heading bit for bit, and the hand quaternions to rounding (below
1e-15: the Demonstration makes them unit again); its :meth:`~Demonstration.target_psi` is the
same and its :meth:`~Demonstration.features` agree to rounding. The name is the file stem;
subject, task, repetition and ``meta`` are not written.

**Sets** (:func:`load_demonstrations`): folders are read with their subfolders; each file's name
gives its subject, task, repetition and arm side (:mod:`humanlike.datasets.naming`); the set is
checked for one frame and one length unit (:func:`humanlike.datasets.check_consistent`).
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import stat
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from humanlike._checks import as_real_array, check_scalar
from humanlike._io import as_path, atomic_path, check_output_file
from humanlike.datasets.checks import check_consistent
from humanlike.datasets.demonstration import Demonstration
from humanlike.datasets.features import orthonormal_hand_frame, rotation_to_quat
from humanlike.datasets.naming import (
    NAME_PATTERNS,
    NamePattern,
    ParsedName,
    PatternLike,
    parse_name,
    resolve_name_patterns,
)
from humanlike.exceptions import DataFormatError, InvalidInputError

__all__ = [
    "ARM_CSV_COLUMNS",
    "ARM_CSV_QUAT_COLUMNS",
    "MAX_FILE_BYTES",
    "ArmCsvHeaderWarning",
    "DroppedRowsWarning",
    "TooManyDropoutsError",
    "read_arm_csv",
    "write_arm_csv",
    "read_kinect_csv",
    "read_human_assembly",
    "load_demonstrations",
    "parse_vector",
]

ARM_CSV_COLUMNS = (
    "t",
    "shoulder_x",
    "shoulder_y",
    "shoulder_z",
    "elbow_x",
    "elbow_y",
    "elbow_z",
    "wrist_x",
    "wrist_y",
    "wrist_z",
)
ARM_CSV_QUAT_COLUMNS = ("hand_qx", "hand_qy", "hand_qz", "hand_qw")

HUMAN_ASSEMBLY_RATE = 30.0
"""Assumed frame rate of the human_assembly recordings [Hz] (the source does not state one)."""


class DroppedRowsWarning(UserWarning):
    """Rows with missing values were dropped by a reader (see the bad-row policy)."""


class ArmCsvHeaderWarning(UserWarning):
    """An argument of :func:`read_arm_csv` disagrees with the file's header comment (it wins)."""


class TooManyDropoutsError(DataFormatError):
    """Fewer than half of a recording's rows (or fewer than 2) are usable."""


def parse_vector(text: ArrayLike | str, name: str = "down") -> NDArray[np.float64]:
    """Parse ``"0,0,-1"`` (or a 3-sequence) into a unit 3-vector.

    Raises:
        InvalidInputError: Not three finite numbers, or a zero vector.
    """
    if isinstance(text, str):
        parts = [p for p in re.split(r"[,\s]+", text.strip()) if p]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            vals = []
    else:
        vals = list(as_real_array(text, f"{name} as three numbers like '0,0,-1'").reshape(-1))
    v = np.asarray(vals, dtype=float)
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) < 1e-12:
        raise InvalidInputError(f"Expected {name} as three numbers like '0,0,-1', got {text!r}")
    return v / np.linalg.norm(v)


def _check_policy(bad_rows: str) -> None:
    if not isinstance(bad_rows, str) or bad_rows not in ("drop", "raise"):
        raise InvalidInputError(f"Expected bad_rows 'drop' or 'raise', got {bad_rows!r}")


def _check_side(side: object) -> None:
    if not isinstance(side, str) or side not in ("right", "left"):
        raise InvalidInputError(f"Expected side 'right' or 'left', got {side!r}")


def _check_rate(rate: object) -> float:
    r = check_scalar(rate, "rate", "[Hz]")
    if not r > 0.0:
        raise InvalidInputError(f"Expected rate > 0 [Hz], got {rate!r}")
    return r


def _check_path(path: object) -> Path:
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidInputError(
            f"Expected path as a file name (str or os.PathLike), got {type(path).__name__}"
        )
    return Path(path)


def _fmt_lines(lines: list[int]) -> str:
    shown = ", ".join(str(x) for x in lines[:10])
    return shown + (f" ... ({len(lines)} in all)" if len(lines) > 10 else "")


MAX_FILE_BYTES = 1 << 30
"""Largest recording file the readers read [bytes] (1 GiB; the largest recording we know of, a
ue_adl arm CSV, is under 2 MB): a bigger one is refused before it fills the memory."""


def _read_text(path: Path, errors: str = "strict") -> str:
    """The text of a regular file of at most :data:`MAX_FILE_BYTES`, decoded as UTF-8.

    The file is opened without blocking and checked on its open descriptor (no race between the
    check and the read): a FIFO, a device (``/dev/zero``), a folder or a socket is refused
    instead of blocking forever or filling the memory.

    Raises:
        InvalidInputError: Missing, a folder, a symlink loop, not a regular file, unreadable.
        DataFormatError: Larger than :data:`MAX_FILE_BYTES`, or not UTF-8 text.
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise InvalidInputError(f"Expected a recording file, got {str(path)!r} (missing)") from None
    except IsADirectoryError:
        raise InvalidInputError(
            f"Expected a recording file, got {str(path)!r}, a folder (pass it to "
            "load_demonstrations to read every recording in it)"
        ) from None
    except OSError as exc:
        raise InvalidInputError(
            f"Expected a readable recording file, got {str(path)!r}: {exc.strerror or exc}"
        ) from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise InvalidInputError(
                f"Expected a recording file, got {str(path)!r}, a folder (pass it to "
                "load_demonstrations to read every recording in it)"
            )
        if not stat.S_ISREG(st.st_mode):
            raise InvalidInputError(
                f"Expected a regular recording file, got {str(path)!r}, a {_file_kind(st.st_mode)}"
            )
        if st.st_size > MAX_FILE_BYTES:
            raise DataFormatError(
                f"{path}: expected a recording of at most {MAX_FILE_BYTES >> 20} MiB, got "
                f"{st.st_size / 2**20:.0f} MiB"
            )
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise InvalidInputError(
            f"Expected a readable recording file, got {str(path)!r}: {exc.strerror or exc}"
        ) from None
    finally:
        os.close(fd)
    if len(raw) > MAX_FILE_BYTES:  # grew while read
        raise DataFormatError(f"{path}: expected a recording of at most {MAX_FILE_BYTES >> 20} MiB")
    try:
        return raw.decode("utf-8-sig", errors=errors)
    except UnicodeDecodeError as exc:
        raise DataFormatError(
            f"{path}: expected a UTF-8 text file, got binary data ({exc})"
        ) from None


def _file_kind(mode: int) -> str:
    for test, kind in (
        (stat.S_ISFIFO, "FIFO (named pipe)"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISSOCK, "socket"),
    ):
        if test(mode):
            return kind
    return "special file"


def _columns(path: Path, header: list[str]) -> dict[str, int]:
    """Column name (stripped, lower case) -> index; a name given twice is refused.

    Raises:
        DataFormatError: A duplicated column name (which of the two holds the data is unknown).
    """
    cols: dict[str, int] = {}
    for i, h in enumerate(header):
        key = h.strip().lower()
        if key in cols and key:
            raise DataFormatError(
                f"{path}: line 1: expected each column name once, got {h.strip()!r} twice "
                f"(columns {cols[key] + 1} and {i + 1})"
            )
        cols[key] = i
    return cols


def _read_table(
    path: Path, sep: str | None
) -> tuple[list[str] | None, NDArray[np.float64], NDArray[np.int64], list[tuple[int, str]]]:
    """Parse a delimited numeric table.

    Returns the header, the values (NaN for missing), their line numbers and the ``#`` comments
    as ``(line number, text after the #)``. ``sep=None`` means whitespace and no header. Broken
    rows raise DataFormatError.
    """
    text = _read_text(path)
    header: list[str] | None = None
    rows: list[list[float]] = []
    linenos: list[int] = []
    comments: list[tuple[int, str]] = []
    broken: list[tuple[int, str]] = []
    ncol: int | None = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            comments.append((lineno, line[1:].strip()))
            continue
        fields = [f.strip() for f in (line.split(sep) if sep else line.split())]
        if sep is not None and header is None:
            header = fields
            ncol = len(fields)
            continue
        if ncol is None:
            ncol = len(fields)
        if len(fields) != ncol:
            broken.append((lineno, f"{len(fields)} columns, expected {ncol}"))
            continue
        vals: list[float] = []
        for f in fields:
            if f == "":
                vals.append(math.nan)
                continue
            try:
                vals.append(float(f))
            except ValueError:
                broken.append((lineno, f"not a number: {f[:20]!r}"))
                break
        else:
            rows.append(vals)
            linenos.append(lineno)
    if broken:
        detail = "; ".join(f"line {ln}: {why}" for ln, why in broken[:10])
        more = f" ({len(broken)} broken rows in all)" if len(broken) > 10 else ""
        raise DataFormatError(f"{path}: malformed rows - {detail}{more}")
    if not rows:
        raise DataFormatError(f"{path}: expected data rows, found none")
    return header, np.asarray(rows, dtype=float), np.asarray(linenos), comments


def _apply_policy(
    path: Path, ok: NDArray[np.bool_], linenos: NDArray[np.int64], bad_rows: str, what: str
) -> list[int]:
    bad = [int(x) for x in linenos[~ok]]
    if not bad:
        if ok.size < 2:  # the Demonstration's own refusal would not name the file
            raise DataFormatError(f"{path}: expected at least 2 data rows, got {ok.size}")
        return []
    if bad_rows == "raise":
        raise DataFormatError(f"{path}: {what} at line(s) {_fmt_lines(bad)} (bad_rows='raise')")
    if ok.sum() < 2 or ok.sum() < 0.5 * ok.size:
        raise TooManyDropoutsError(
            f"{path}: {len(bad)} of {ok.size} rows have {what} (line(s) {_fmt_lines(bad)}); "
            "expected at least half of the rows to be usable"
        )
    warnings.warn(
        f"{path}: dropped {len(bad)} row(s) with {what} at line(s) {_fmt_lines(bad)}",
        DroppedRowsWarning,
        stacklevel=3,
    )
    return bad


def _arm_ok(S: NDArray[np.float64], E: NDArray[np.float64], W: NDArray[np.float64]):
    """Rows whose swivel angle is defined: finite, wrist off the shoulder, elbow off the S-W line.

    The thresholds (1e-4 of the segment lengths) are above those of
    :func:`humanlike.swivel_angle`, so a kept row never raises there.
    """
    with np.errstate(invalid="ignore", divide="ignore"):
        a = W - S
        r = E - S
        la = np.linalg.norm(a, axis=1)
        lr = np.linalg.norm(r, axis=1)
        rperp = np.linalg.norm(np.cross(a, r), axis=1) / np.maximum(la, 1e-300)
        ok = np.isfinite(rperp) & (la > 1e-4 * np.maximum(lr, 1e-3)) & (rperp > 1e-4 * lr)
    return ok


# ---------------------------------------------------------------------- arm CSV
_ARM_CSV_MARK = "humanlike arm CSV"  # the first comment of a file of write_arm_csv

_HEADER_KEYS = ("down", "side", "left", "forward")
_HEADER_LINE = re.compile(r"^\s*([a-z_]+)\s*=\s*(.*?)\s*$")


def _fmt_vector(v: NDArray[np.float64]) -> str:
    """Three numbers, each the shortest text that reads back as the same double."""
    return ",".join(repr(float(x)) for x in v)


def _arm_csv_header(
    p: Path, comments: list[tuple[int, str]], first_row: int
) -> dict[str, tuple[int, Any]]:
    """``key -> (line, value)`` of the header comment (see the module docstring); {} if not ours.

    Raises:
        DataFormatError: A key given twice, a side that is not right/left, or a vector that is
            not three finite numbers (the line named).
    """
    above = [(ln, c) for ln, c in comments if ln < first_row]
    if not above or not above[0][1].startswith(_ARM_CSV_MARK):
        return {}
    out: dict[str, tuple[int, Any]] = {}
    for ln, text in above:
        parts = text.split(";")
        for part in parts[1:] if text.startswith(_ARM_CSV_MARK) else parts:
            m = _HEADER_LINE.match(part)
            if m is None or m.group(1) not in _HEADER_KEYS:
                continue
            key, val = m.group(1), m.group(2)
            if key in out:
                raise DataFormatError(
                    f"{p}: line {ln}: expected {key} once in the header comment, got it again "
                    f"(first at line {out[key][0]})"
                )
            if key == "side":
                if val not in ("right", "left"):
                    raise DataFormatError(
                        f"{p}: line {ln}: expected side = right or left in the header comment, "
                        f"got {val!r}"
                    )
                out[key] = (ln, val)
                continue
            try:
                vec = parse_vector(val, key)
            except InvalidInputError:
                raise DataFormatError(
                    f"{p}: line {ln}: expected {key} as three numbers like '0,0,-1' in the "
                    f"header comment, got {val!r}"
                ) from None
            if key in ("left", "forward"):  # as the Demonstration keeps them: not made unit
                vec = np.array([float(x) for x in re.split(r"[,\s]+", val.strip()) if x])
            out[key] = (ln, vec)
    return out


def _same_direction(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    return bool(np.allclose(a / np.linalg.norm(a), b / np.linalg.norm(b), rtol=0.0, atol=1e-9))


def _header_mismatch(p: Path, line: int, key: str, header: str, given: str) -> None:
    warnings.warn(
        f"{p}: line {line}: the header comment gives {key} = {header}, the argument "
        f"{given}; using the argument",
        ArmCsvHeaderWarning,
        stacklevel=3,
    )


def read_arm_csv(
    path: str | Path,
    down: ArrayLike | str | None = None,
    *,
    side: str | None = None,
    forward: ArrayLike | str | None = None,
    bad_rows: str = "drop",
    name: str | None = None,
    subject: str = "",
    task: str = "",
) -> Demonstration:
    """Read one recording in the arm CSV format (see the module docstring).

    Args:
        path: CSV file.
        down: Gravity direction in the file's frame (3-vector or ``"0,0,-1"``); default the
            header's ``down`` (see the module docstring), else ``(0, 0, -1)``.
        side: Which arm was recorded, ``"right"`` or ``"left"``; default the header's, else
            ``"right"``.
        forward: The subject's forward direction in the file's frame; default the header's
            ``left``/``forward``, else the x axis. When given, the header's ``left`` is not used.
        bad_rows: ``"drop"`` or ``"raise"`` (see the bad-row policy).
        name: Demonstration name; default the file stem.
        subject: Subject label.
        task: Task label.

    Returns:
        The :class:`Demonstration` (with ``hand_quat`` when the quaternion columns are present).

    Raises:
        InvalidInputError: ``path`` is missing, a folder, a symlink loop or not a regular file
            (a FIFO, a device), or a bad ``side``, ``down``, ``forward`` or ``bad_rows``.
        DataFormatError: Missing or duplicated columns, malformed rows (with their line
            numbers), too many dropouts, a file over :data:`MAX_FILE_BYTES`, or a bad header
            comment (a key twice, a bad side or vector).

    Warns:
        ArmCsvHeaderWarning: ``down``, ``side`` or ``forward`` is passed and disagrees with the
            header comment (the argument is used).
    """
    _check_policy(bad_rows)
    if side is not None:
        _check_side(side)
    p = _check_path(path)
    down_v = None if down is None else parse_vector(down, "down")
    fwd = None if forward is None else parse_vector(forward, "forward")
    header, data, linenos, comments = _read_table(p, ",")
    meta = _arm_csv_header(p, comments, int(linenos[0]))
    if "down" in meta:
        ln, hdown = meta["down"]
        if down_v is None:
            down_v = hdown
        elif not _same_direction(down_v, hdown):
            _header_mismatch(p, ln, "down", _fmt_vector(hdown), f"down={_fmt_vector(down_v)}")
    file_meta: dict[str, Any] = {"format": "arm_csv"}
    if "side" in meta:
        ln, hside = meta["side"]
        file_meta["header_side"] = (hside, ln)
        if side is None:
            side = hside
        elif side != hside:
            _header_mismatch(p, ln, "side", hside, f"side={side!r}")
    left_v = None
    if fwd is None:
        left_v = meta["left"][1] if "left" in meta else None
        fwd = meta["forward"][1] if "forward" in meta else None
    else:
        for key in ("left", "forward"):
            if key in meta and (key == "left" or not _same_direction(fwd, meta[key][1])):
                ln, hv = meta[key]
                _header_mismatch(p, ln, key, _fmt_vector(hv), f"forward={_fmt_vector(fwd)}")
    use_down = np.array([0.0, 0.0, -1.0]) if down_v is None else down_v
    use_side = "right" if side is None else side
    assert header is not None
    cols = _columns(p, header)
    missing = [c for c in ARM_CSV_COLUMNS if c not in cols]
    if missing:
        raise DataFormatError(
            f"{p}: line 1: expected the columns {', '.join(ARM_CSV_COLUMNS)} (plus optional "
            f"{', '.join(ARM_CSV_QUAT_COLUMNS)}), missing {missing}; got header {header}"
        )
    quat_present = [c in cols for c in ARM_CSV_QUAT_COLUMNS]
    if any(quat_present) and not all(quat_present):
        raise DataFormatError(
            f"{p}: line 1: expected all of {ARM_CSV_QUAT_COLUMNS} or none, got only "
            f"{[c for c, k in zip(ARM_CSV_QUAT_COLUMNS, quat_present, strict=True) if k]}"
        )
    has_q = all(quat_present)
    use = list(ARM_CSV_COLUMNS) + (list(ARM_CSV_QUAT_COLUMNS) if has_q else [])
    vals = data[:, [cols[c] for c in use]]
    ok = np.all(np.isfinite(vals), axis=1)
    if has_q:
        qn = np.linalg.norm(vals[:, 10:14], axis=1)
        ok &= qn > 1e-6
    ok &= _arm_ok(vals[:, 1:4], vals[:, 4:7], vals[:, 7:10])
    dropped = _apply_policy(
        p, ok, linenos, bad_rows, "missing or non-finite values or a straight/folded arm"
    )
    vals = vals[ok]
    kept_lines = linenos[ok]
    dt = np.diff(vals[:, 0])
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0])
        raise DataFormatError(
            f"{p}: line {kept_lines[i + 1]}: expected strictly increasing t [s], got "
            f"{vals[i + 1, 0]} after {vals[i, 0]} (line {kept_lines[i]})"
        )
    if has_q:
        qn = np.linalg.norm(vals[:, 10:14], axis=1)
        far = np.abs(qn - 1.0) > 0.05
        if np.any(far):
            lines = [int(x) for x in kept_lines[far]]
            raise DataFormatError(
                f"{p}: expected unit hand quaternions (x, y, z, w), got norms like "
                f"{qn[far][0]:.3f} at line(s) {_fmt_lines(lines)}"
            )
    return Demonstration(
        t=vals[:, 0],
        shoulder=vals[:, 1:4],
        elbow=vals[:, 4:7],
        wrist=vals[:, 7:10],
        hand_quat=vals[:, 10:14] if has_q else None,
        name=name or p.stem,
        subject=subject,
        task=task,
        down=use_down,
        side=use_side,
        left=left_v,
        forward=fwd,
        source=str(p),
        dropped_lines=dropped,
        meta=file_meta,
    )


def write_arm_csv(demo: Demonstration, path: str | Path) -> Path:
    """Write a demonstration in the arm CSV format (positions in its own frame), atomically.

    Its ``down``, ``side`` and, when set, ``left`` and ``forward`` go into the header comment
    (see the module docstring), every number at full double precision, so that
    :func:`read_arm_csv` reads back the same demonstration without arguments (the hand
    quaternions to rounding).

    Raises:
        InvalidInputError: ``demo`` is not a Demonstration, or ``path`` is not a path, is a
            folder, or its folder is missing or cannot be written (checked before writing).
    """
    if not isinstance(demo, Demonstration):
        raise InvalidInputError(f"Expected demo as a Demonstration, got {type(demo).__name__}")
    p = check_output_file(as_path(path, "path"), "path")
    cols = list(ARM_CSV_COLUMNS)
    parts = [demo.t[:, None], demo.shoulder, demo.elbow, demo.wrist]
    if demo.hand_quat is not None:
        cols += list(ARM_CSV_QUAT_COLUMNS)
        parts.append(demo.hand_quat)
    table = np.hstack(parts)
    name = " ".join(str(demo.name).replace(";", ",").split())  # one line, no header keys
    lines = [f"# {_ARM_CSV_MARK}: {name}", f"# down = {_fmt_vector(demo.down)}"]
    lines.append(f"# side = {demo.side}")
    for key in ("left", "forward"):
        v = getattr(demo, key)
        if v is not None:
            lines.append(f"# {key} = {_fmt_vector(v)}")
    lines.append(",".join(cols))
    with atomic_path(p) as tmp, tmp.open("w", encoding="utf-8") as fh:
        fh.write("\n".join(lines) + "\n")
        fh.writelines(_csv_rows(table))
    return p


def _csv_rows(table: NDArray[np.float64]) -> Iterator[str]:
    """The rows of ``table`` as CSV lines, each number the shortest text of the same double."""
    for row in table.tolist():
        yield ",".join(map(repr, row)) + "\n"


# ---------------------------------------------------------------------- Kinect v2
_KINECT_JOINTS = ("Shoulder", "Elbow", "Wrist", "Hand", "HandTip", "Thumb")


def _kinect_column(cols: dict[str, int], joint: str, axis: str) -> int | None:
    for pat in (f"{joint}.{axis}", f"{joint}_{axis}", f"{joint}{axis}", f"{joint} {axis}"):
        i = cols.get(pat.lower())
        if i is not None:
            return i
    return None


def read_kinect_csv(
    path: str | Path,
    *,
    side: str = "right",
    down: ArrayLike | str = (0.0, -1.0, 0.0),
    rate: float = 30.0,
    bad_rows: str = "drop",
    name: str | None = None,
    subject: str = "",
    task: str = "",
) -> Demonstration:
    """Read a Kinect v2 skeleton CSV (25 joints, camera space, metres).

    Columns are named ``<Joint>.x`` (also ``<Joint>_x`` or ``<Joint>X``, any case), e.g.
    ``ShoulderRight.x ... HandTipRight.z, ThumbRight.z``; an optional ``t``/``time`` column
    [s] (default: ``rate`` Hz). The hand orientation is derived from the hand joints: the
    wrist -> hand-tip direction is the hand's long axis (``-y``) and hand -> thumb gives its
    ``x`` axis; the left direction comes from the shoulder line. Kinect camera space is y-up, so
    the default ``down`` is ``(0, -1, 0)`` (pass the sensor's tilt-corrected value if known).

    Raises:
        InvalidInputError: ``path`` is not a readable regular file (as :func:`read_arm_csv`),
            or a bad ``side``, ``down``, ``rate`` (> 0 [Hz]) or ``bad_rows``.
        DataFormatError: Missing or duplicated joint columns, malformed rows, too many dropouts.
    """
    _check_policy(bad_rows)
    _check_side(side)
    rate = _check_rate(rate)
    p = _check_path(path)
    down_v = parse_vector(down, "down")
    header, data, linenos, _ = _read_table(p, ",")
    assert header is not None
    cols = _columns(p, header)
    suffix = "Right" if side == "right" else "Left"
    other = "Left" if side == "right" else "Right"
    need = [(j + suffix) for j in _KINECT_JOINTS] + ["Shoulder" + other]
    idx: dict[str, list[int]] = {}
    missing = []
    for joint in need:
        ii = [_kinect_column(cols, joint, a) for a in "xyz"]
        if any(i is None for i in ii):
            missing.append(joint)
        else:
            idx[joint] = [int(i) for i in ii]  # type: ignore[arg-type]
    if missing:
        raise DataFormatError(
            f"{p}: line 1: expected Kinect joint columns like 'ShoulderRight.x', missing "
            f"{missing}; got header {header[:8]}..."
        )
    tcol = next((cols[c] for c in ("t", "time", "timestamp", "time_s") if c in cols), None)
    used = sum(idx.values(), []) + ([tcol] if tcol is not None else [])
    vals = data[:, used]
    ok = np.all(np.isfinite(vals), axis=1)
    for joint in need:  # Kinect writes an untracked joint as (0, 0, 0)
        ok &= np.any(data[:, idx[joint]] != 0.0, axis=1)
    ok &= _arm_ok(*(data[:, idx[j + suffix]] for j in ("Shoulder", "Elbow", "Wrist")))
    dropped = _apply_policy(
        p, ok, linenos, bad_rows, "missing joints (NaN or 0,0,0) or a straight/folded arm"
    )
    data = data[ok]
    get = {j: data[:, idx[j]] for j in need}
    if tcol is not None:
        t = data[:, tcol]
        if np.nanmax(t) > 1e6:  # Kinect RelativeTime in 100 ns ticks
            t = t * 1e-7
        t = t - t[0]
    else:
        t = (linenos[ok] - linenos[ok][0]).astype(float) / rate
    along = get["HandTip" + suffix] - get["Wrist" + suffix]
    thumb = get["Thumb" + suffix] - get["Hand" + suffix]
    R = orthonormal_hand_frame(along, thumb)
    left = np.median(get["ShoulderLeft"] - get["ShoulderRight"], axis=0)
    return Demonstration(
        t=t,
        shoulder=get["Shoulder" + suffix],
        elbow=get["Elbow" + suffix],
        wrist=get["Wrist" + suffix],
        hand_quat=rotation_to_quat(R),
        name=name or p.stem,
        subject=subject,
        task=task,
        down=down_v,
        side=side,
        left=left,
        source=str(p),
        dropped_lines=dropped,
        meta={"format": "kinect_v2"},
    )


# ---------------------------------------------------------------------- human_assembly
def read_human_assembly(
    path: str | Path,
    *,
    side: str = "right",
    down: ArrayLike | str = (0.0, 1.0, 0.0),
    rate: float = HUMAN_ASSEMBLY_RATE,
    bad_rows: str = "drop",
    name: str | None = None,
) -> Demonstration:
    """Read one human_assembly recording (RealSense D415 + OpenPose, camera frame, metres).

    Format: whitespace-separated, 18 columns ``[L wrist, R wrist, L elbow, R elbow, L shoulder,
    R shoulder]`` (xyz each), no header, no orientation (position-only inputs). OpenPose marks a
    lost joint as ``nan`` or ``(0, 0, 0)``: such rows are dropouts (bad-row policy).

    The camera frame is not gravity-aligned and its tilt is not recorded. The default ``down`` is
    the camera's ``+y`` axis (image down), which the shoulder frame then makes perpendicular to the
    shoulder line; this is exact for a camera without roll and leaves the camera pitch unknown (a
    constant offset of the swivel reference for all recordings of one setup). Pass ``down=`` if
    the true vertical is known. Time is ``row / rate`` (the sample rate is not stated; 30 Hz
    assumed).

    Args:
        path: ``Task{t}_Human{h}_trial{r}.txt`` (task ``Task{t}``, subject ``Human{h}`` and
            repetition ``r`` are parsed from that name).
        side: Which arm becomes the demonstration, ``"right"`` or ``"left"``.
        down: Gravity direction in the camera frame.
        rate: Frame rate [Hz].
        bad_rows: ``"drop"`` or ``"raise"``.
        name: Demonstration name; default the file stem (plus ``_left`` for the left arm).

    Raises:
        InvalidInputError: ``path`` is not a readable regular file (as :func:`read_arm_csv`),
            or a bad ``side``, ``down``, ``rate`` (> 0 [Hz]) or ``bad_rows``.
        DataFormatError: Not 18 columns, malformed rows, or too many dropouts.
    """
    _check_policy(bad_rows)
    _check_side(side)
    rate = _check_rate(rate)
    p = _check_path(path)
    down_v = parse_vector(down, "down")
    _, data, linenos, _ = _read_table(p, None)
    if data.shape[1] != 18:
        raise DataFormatError(
            f"{p}: line {linenos[0]}: expected 18 columns (L/R wrist, elbow, shoulder xyz), got "
            f"{data.shape[1]}"
        )
    blocks = [data[:, 3 * i : 3 * i + 3] for i in range(6)]
    lw, rw, le, re_, ls, rs = blocks
    sel = (rs, re_, rw) if side == "right" else (ls, le, lw)

    def found(b: NDArray[np.float64]) -> NDArray[np.bool_]:
        return np.all(np.isfinite(b), axis=1) & np.any(b != 0.0, axis=1)

    ok = found(sel[0]) & found(sel[1]) & found(sel[2])
    ok &= _arm_ok(*sel)
    dropped = _apply_policy(
        p, ok, linenos, bad_rows, f"lost {side}-arm joints (NaN or 0,0,0) or a straight arm"
    )
    stem = p.stem
    parsed = parse_name(stem, NAME_PATTERNS["human_assembly"])
    both = ok & found(ls) & found(rs)
    left = np.median((ls - rs)[both], axis=0) if both.any() else None
    return Demonstration(
        t=(linenos[ok] - linenos[ok][0]).astype(float) / rate,
        shoulder=sel[0][ok],
        elbow=sel[1][ok],
        wrist=sel[2][ok],
        hand_quat=None,
        name=name or (stem if side == "right" else f"{stem}_left"),
        subject="" if parsed is None else parsed.subject,
        task="" if parsed is None else parsed.task,
        repetition=None if parsed is None else parsed.repetition,
        down=down_v,
        side=side,
        left=left,
        source=str(p),
        dropped_lines=dropped,
        meta={"format": "human_assembly", "rate_hz": rate, **_name_meta(parsed)},
    )


# ---------------------------------------------------------------------- dispatch
def _sniff(path: Path) -> str:
    for line in _read_text(path, errors="replace").splitlines():
        s = line.strip()
        if s and not s.startswith("#"):
            low = s.lower()
            if "shoulder_x" in low:
                return "arm_csv"
            if "shoulderright" in low or "shoulderleft" in low:
                return "kinect"
            if len(s.split()) == 18 and "," not in s:
                return "human_assembly"
            break
    raise DataFormatError(
        f"{path}: cannot tell the format: expected an arm CSV header (t,shoulder_x,...), a "
        "Kinect v2 CSV header (ShoulderRight.x,...) or 18 whitespace-separated columns "
        "(human_assembly)"
    )


def _name_meta(parsed: ParsedName | None) -> dict[str, Any]:
    """The ``meta`` entries of a parsed file name (none when the name matched no pattern)."""
    if parsed is None:
        return {}
    return {"name_pattern": parsed.pattern, "name_fields": dict(parsed.fields)}


def _folder_files(folder: Path) -> list[Path]:
    """Every ``*.csv`` / ``*.txt`` under ``folder`` (subfolders too), sorted by relative path."""
    out = []
    for f in folder.rglob("*"):
        rel = f.relative_to(folder)
        if any(part.startswith(".") for part in rel.parts):
            continue
        if (
            f.is_file()
            and f.suffix.lower() in (".csv", ".txt")
            and not f.name.lower().startswith(("readme", "license"))
        ):
            out.append(f)
    return sorted(out, key=lambda f: f.relative_to(folder).parts)


def _read_one(
    p: Path,
    *,
    down: ArrayLike | str | None,
    side: str | None,
    bad_rows: str,
    forward: ArrayLike | str | None,
    patterns: tuple[NamePattern, ...],
    in_folder: bool,
) -> Demonstration | None:
    """Read one file, with the fields of its name; None when ``side`` filters it out."""
    parsed = parse_name(p.stem, patterns)
    named_side = None if parsed is None else parsed.side
    if side is not None and named_side is not None and named_side != side:
        if in_folder:
            return None
        raise InvalidInputError(
            f"Expected a {side}-arm recording (side={side!r}), got {p.name}, whose name says "
            f"{named_side} (name pattern {parsed.pattern if parsed else ''!r}); pass "
            f"side={named_side!r} or side=None"
        )
    use_side = side or named_side or "right"
    kind = _sniff(p)
    kw: dict[str, Any] = {} if down is None else {"down": down}
    if kind == "arm_csv" and named_side is None:  # the header comment says the arm, else right
        d = read_arm_csv(p, bad_rows=bad_rows, forward=forward, **kw)
        stated = d.meta.get("header_side")
        if side is not None and stated is not None and stated[0] != side:
            if in_folder:
                return None
            raise InvalidInputError(
                f"Expected a {side}-arm recording (side={side!r}), got {p.name}, whose header "
                f"comment says side = {stated[0]} (line {stated[1]}); pass side={stated[0]!r} "
                "or side=None"
            )
        if side is not None and d.side != side:  # no side in the header: read as asked
            d = dataclasses.replace(d, side=side)
    elif kind == "arm_csv":
        d = read_arm_csv(p, side=named_side, bad_rows=bad_rows, forward=forward, **kw)
    elif kind == "kinect":
        d = read_kinect_csv(p, side=use_side, bad_rows=bad_rows, **kw)
    else:
        d = read_human_assembly(p, side=use_side, bad_rows=bad_rows, **kw)
    if parsed is not None:
        d.subject = parsed.subject or d.subject
        d.task = parsed.task or d.task
        d.repetition = parsed.repetition if parsed.repetition is not None else d.repetition
        d.meta.update(_name_meta(parsed))
    return d


def load_demonstrations(
    data: str | Path | Demonstration | Sequence[str | Path | Demonstration],
    *,
    down: ArrayLike | str | None = None,
    side: str | None = None,
    bad_rows: str = "drop",
    forward: ArrayLike | str | None = None,
    name_pattern: PatternLike | Sequence[PatternLike] | None = None,
    check: bool = True,
) -> list[Demonstration]:
    """Load demonstrations from files, folders or objects, detecting each file's format.

    **Names.** Each file's stem is matched against ``name_pattern`` (default: the built-in
    patterns of ue_adl ``ADL001_FR1_R``, cmu_mocap ``01_02_R`` and human_assembly
    ``Task1_Human1_trial1``; see :mod:`humanlike.datasets.naming`), which sets ``subject``,
    ``task``, ``repetition`` and the arm ``side`` of the demonstration. A name that matches no
    pattern leaves them unknown (a split by subject or task then refuses the recording).

    **Sides.** With ``side=None`` each file gives the arm its name says (``_L``: a left arm,
    mirrored onto a right arm by the features), and when it says none the arm of an arm CSV's
    header comment (:func:`write_arm_csv`), else the right arm (for Kinect and human_assembly
    files, which hold both arms, the right one). ``side="right"`` or
    ``"left"`` asks for that arm: files holding both arms give it; a single-arm file whose name
    (or, when the name says none, whose arm CSV header comment) says the other arm is skipped
    when found in a folder (so ``ue_adl/`` with ``side="left"`` reads ``ue_adl/left/``) and
    refused when named directly; a file that says no side is read as ``side``.

    **Checks.** With ``check=True`` the loaded set goes through
    :func:`humanlike.datasets.check_consistent`: the files read here share one ``down``, and
    every recording (objects too) has arm lengths in one unit, metres. Demonstration objects keep
    their own ``down``: combine recordings of different frames as objects.

    Args:
        data: A file, a folder (every ``*.csv`` and ``*.txt`` in it and its subfolders, sorted by
            relative path; ``README*``, ``LICENSE*`` and hidden entries skipped), a
            :class:`Demonstration`, or a list of these.
        down: Gravity direction for the files (default: per format, ``(0, 0, -1)`` for arm CSV,
            ``(0, -1, 0)`` for Kinect, ``(0, 1, 0)`` for human_assembly).
        side: Arm side to read, ``"right"``, ``"left"`` or None (see Sides).
        bad_rows: Bad-row policy.
        forward: Forward hint for arm CSV files.
        name_pattern: A regex (text or compiled) with named groups ``subject``, ``task``,
            ``rep``, ``side``, a :class:`~humanlike.datasets.naming.NamePattern`, a list of
            them, or None for the built-in patterns.
        check: Run :func:`~humanlike.datasets.check_consistent` on the result.

    Returns:
        A list of demonstrations, in the order given (a folder's files in sorted order).

    Raises:
        DataFormatError: A file of unknown format or a malformed file.
        InconsistentRecordingsError: The files mix frames, or the recordings mix length units
            (``check=True``); the message names the odd files.
        InvalidInputError: Nothing to load, an item that is neither a path nor a
            Demonstration, a bad ``side`` or ``name_pattern``, a folder with no
            recording of the arm ``side``, or a named file of the other arm.
    """
    if side is not None and (not isinstance(side, str) or side not in ("right", "left")):
        raise InvalidInputError(f"Expected side 'right', 'left' or None, got {side!r}")
    patterns = resolve_name_patterns(name_pattern)
    items: list[str | Path | Demonstration] = (
        list(data) if isinstance(data, (list, tuple)) else [data]  # type: ignore[list-item]
    )
    out: list[Demonstration] = []
    from_files: list[Demonstration] = []
    opts: dict[str, Any] = {
        "down": down,
        "side": side,
        "bad_rows": bad_rows,
        "forward": forward,
        "patterns": patterns,
    }
    for item in items:
        if isinstance(item, Demonstration):
            out.append(item)
            continue
        if not isinstance(item, (str, os.PathLike)):
            raise InvalidInputError(
                "Expected data as recording files or folders (str or os.PathLike) or "
                f"Demonstration objects, got {type(item).__name__}"
            )
        p = Path(item)
        if p.is_dir():
            files = _folder_files(p)
            if not files:
                raise InvalidInputError(f"Expected recordings (*.csv, *.txt) in {p}, found none")
            got: list[Demonstration] = []
            filtered: list[Path] = []
            for f in files:
                try:
                    d = _read_one(f, in_folder=True, **opts)
                except TooManyDropoutsError as exc:
                    warnings.warn(f"skipped {f.name}: {exc}", DroppedRowsWarning, stacklevel=2)
                    continue
                if d is None:
                    filtered.append(f)
                else:
                    got.append(d)
            if not got and filtered:
                other = "left" if side == "right" else "right"
                raise InvalidInputError(
                    f"Expected {side}-arm recordings in {p}, got only {other}-arm ones by their "
                    f"names or header comments ({', '.join(f.name for f in filtered[:3])}"
                    f"{' ...' if len(filtered) > 3 else ''}); pass side={other!r}, or side=None "
                    "for both arms"
                )
            out.extend(got)
            from_files.extend(got)
            continue
        if not p.exists() and not p.is_symlink():
            raise InvalidInputError(
                f"Expected a recording file or folder, got {str(p)!r} (missing)"
            )
        d = _read_one(p, in_folder=False, **opts)
        assert d is not None  # a named file is refused rather than filtered
        out.append(d)
        from_files.append(d)
    if not out:
        raise InvalidInputError("Expected at least one demonstration, got none")
    if check:
        check_consistent(from_files, frames=True, units=False)
        check_consistent(out, frames=False, units=True)
    return out
