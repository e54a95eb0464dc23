"""EDF+ recordings of the PhysioNet EEGMMIDB layout (``S###/S###R##.edf``), read with MNE-Python.

:func:`load_run` reads one file and checks it against the dataset's format before anything
uses it; :func:`find_runs` and :func:`load_runs` take the folder layout for whichever subjects
and runs the user has (nothing is downloaded). Each refused file raises a subclass of
:class:`~humanlike.eeg.exceptions.EEGFileError` whose message names the file:

* :class:`~humanlike.eeg.exceptions.TruncatedFileError`: the file is shorter than its EDF
  header says (checked from the header itself, before MNE reads it);
* :class:`~humanlike.eeg.exceptions.SamplingRateError`: not 160 Hz;
* :class:`~humanlike.eeg.exceptions.ChannelSetError`: not the 64 EEGMMIDB channels in order;
* :class:`~humanlike.eeg.exceptions.MissingAnnotationsError`: no T0/T1/T2 annotations;
* :class:`~humanlike.eeg.exceptions.MissingClassesError`: a task run without both T1 and T2.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from humanlike.eeg.exceptions import (
    ChannelSetError,
    EEGFileError,
    MissingAnnotationsError,
    MissingClassesError,
    SamplingRateError,
    TruncatedFileError,
)
from humanlike.eeg.runs import CHANNELS, SFREQ, SUBJECT_RANGE, RunTask, run_task
from humanlike.exceptions import InvalidInputError

__all__ = ["EEGRun", "load_run", "find_runs", "load_runs", "parse_name"]

_NAME = re.compile(r"^S(\d{3})R(\d{2})\.edf$", re.IGNORECASE)
_SUBJECT_DIR = re.compile(r"^S\d{3}$", re.IGNORECASE)
_EVENT_CODES = ("T0", "T1", "T2")


@dataclass
class EEGRun:
    """One EEGMMIDB run.

    Attributes:
        path: The EDF file.
        subject: Subject number (``S001`` -> 1).
        run: Run number 3-14.
        task: The run's task (:class:`~humanlike.eeg.runs.RunTask`).
        data: EEG [V], shape ``(64, n_samples)``.
        sfreq: Sampling rate [Hz].
        ch_names: Channel names, 64.
        onsets: Event onsets [s], shape ``(n_events,)`` (T0, T1 and T2 events in file order).
        durations: Event durations [s], shape ``(n_events,)``.
        codes: Event codes, ``"T0"``, ``"T1"`` or ``"T2"``, ``(n_events,)``.
    """

    path: Path
    subject: int
    run: int
    task: RunTask
    data: NDArray[np.float64]
    sfreq: float
    ch_names: tuple[str, ...]
    onsets: NDArray[np.float64]
    durations: NDArray[np.float64]
    codes: tuple[str, ...]

    @property
    def duration(self) -> float:
        """Length of the recording [s]."""
        return self.data.shape[1] / self.sfreq

    def trials(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]]:
        """The T1/T2 trials: ``(onsets [s], durations [s], labels)``, label 0 = T1, 1 = T2."""
        keep = [i for i, c in enumerate(self.codes) if c in ("T1", "T2")]
        labels = np.array([1 if self.codes[i] == "T2" else 0 for i in keep], dtype=np.int64)
        return self.onsets[keep], self.durations[keep], labels


def parse_name(path: str | Path) -> tuple[int, int]:
    """``(subject, run)`` from a PhysioNet file name ``S###R##.edf`` (in any case).

    Raises:
        EEGFileError: The name is not of that form.
    """
    m = _NAME.match(Path(path).name)
    if m is None:
        raise EEGFileError(
            f"{path}: expected an EEGMMIDB file name like S001R04.edf, got {Path(path).name!r}"
        )
    return int(m.group(1)), int(m.group(2))


def _header_field(head: bytes, start: int, size: int, path: Path, what: str, base: int = 0) -> int:
    """An integer field of ``head``, the file's bytes from ``base`` on (for the message)."""
    text = head[start : start + size].decode("ascii", "replace").strip()
    try:
        return int(float(text))
    except ValueError:
        raise EEGFileError(
            f"{path}: expected an EDF header with an integer {what} at byte {base + start}, "
            f"got {text!r}"
        ) from None


def _header_number(head: bytes, start: int, path: Path, what: str, base: int = 256) -> float:
    """A number field of 8 bytes of a signal header block (the file's bytes from 256 on)."""
    text = head[start : start + 8].decode("ascii", "replace").strip()
    try:
        return float(text)
    except ValueError:
        raise EEGFileError(
            f"{path}: expected an EDF header with a number as {what} at byte {base + start}, "
            f"got {text!r}"
        ) from None


def _check_scaling(sig: bytes, ns: int, path: Path) -> None:
    """Refuse a signal whose digital range is empty or whose physical range is zero: MNE would
    scale its samples by a division by zero or by 0 (absurd or flat values, read silently).
    """
    for k in range(ns):
        label = sig[16 * k : 16 * k + 16].decode("ascii", "replace").strip()
        pmin = _header_number(sig, 104 * ns + 8 * k, path, "physical minimum")
        pmax = _header_number(sig, 112 * ns + 8 * k, path, "physical maximum")
        dmin = _header_number(sig, 120 * ns + 8 * k, path, "digital minimum")
        dmax = _header_number(sig, 128 * ns + 8 * k, path, "digital maximum")
        if not (dmax > dmin and pmax != pmin):
            raise EEGFileError(
                f"{path}: expected each signal's digital maximum above its minimum and its "
                f"physical minimum and maximum apart (the EDF header), got signal {k + 1} "
                f"({label!r}) with digital {dmin:g}..{dmax:g} and physical {pmin:g}..{pmax:g}; "
                f"the header is damaged"
            )


def _check_size(path: Path) -> None:
    """Refuse a file shorter than its EDF header implies (header bytes + records x samples),
    a negative number of records other than -1 (unknown), and signals that cannot be scaled.
    """
    try:
        size = path.stat().st_size
        with open(path, "rb") as fh:
            head = fh.read(256)
            if len(head) < 256:
                raise TruncatedFileError(
                    f"{path}: expected an EDF header of at least 256 bytes, got a file of "
                    f"{size} bytes"
                )
            header_bytes = _header_field(head, 184, 8, path, "header size")
            n_records = _header_field(head, 236, 8, path, "number of data records")
            ns = _header_field(head, 252, 4, path, "number of signals")
            sig = fh.read(ns * 256)
    except OSError as exc:
        raise EEGFileError(f"{path}: cannot read the file: {exc}") from exc
    if len(sig) < ns * 256 or header_bytes != 256 * (ns + 1):
        raise TruncatedFileError(
            f"{path}: expected an EDF header of {256 * (ns + 1)} bytes for {ns} signals, got "
            f"{min(size, header_bytes)} bytes"
        )
    off = 216 * ns  # samples per record: after labels 16, transducer 80, dim/min/max 8 x 5
    spr = [_header_field(sig, off + 8 * k, 8, path, "samples per record", 256) for k in range(ns)]
    _check_scaling(sig, ns, path)
    if n_records < -1:
        raise EEGFileError(
            f"{path}: expected an EDF header with a number of data records >= 0 (or -1, "
            f"unknown), got {n_records}; the header is damaged"
        )
    if n_records == -1:  # unknown, allowed by EDF while recording; nothing to check against
        return
    expected = header_bytes + n_records * sum(spr) * 2
    if size < expected:
        raise TruncatedFileError(
            f"{path}: truncated: expected {expected} bytes ({n_records} data records of "
            f"{sum(spr)} samples), got {size} bytes; the file is cut or damaged, fetch it again"
        )


def load_run(path: str | Path, sfreq: float = SFREQ) -> EEGRun:
    """Read and check one EEGMMIDB run.

    Args:
        path: An EDF+ file named ``S###R##.edf`` (the name gives subject and run).
        sfreq: The sampling rate to expect [Hz].

    Returns:
        :class:`EEGRun`.

    Raises:
        EEGFileError: The file is missing, unreadable or misnamed; its subclasses
            (``TruncatedFileError``, ``SamplingRateError``, ``ChannelSetError``,
            ``MissingAnnotationsError``, ``MissingClassesError``) for the checks above.
        InvalidInputError: The name's run is not a task run (1, 2 or above 14).
    """
    p = Path(path)
    subject, run = parse_name(p)
    task = run_task(run)
    if not p.is_file():
        raise EEGFileError(f"{p}: expected an EDF file, found none")
    _check_size(p)
    import mne

    try:
        raw = mne.io.read_raw_edf(p, preload=True, verbose="ERROR")
    except Exception as exc:  # MNE raises ValueError, RuntimeError, OSError, ...
        raise EEGFileError(f"{p}: MNE cannot read the file as EDF+: {exc}") from exc
    fs = float(raw.info["sfreq"])
    if abs(fs - sfreq) > 1e-6:
        raise SamplingRateError(f"{p}: expected a sampling rate of {sfreq:g} Hz, got {fs:g} Hz")
    names = tuple(raw.ch_names)
    if names != CHANNELS:
        missing = [c for c in CHANNELS if c not in names]
        extra = [c for c in names if c not in CHANNELS]
        detail = (
            f"missing {missing[:5]}{'...' if len(missing) > 5 else ''}, "
            f"extra {extra[:5]}{'...' if len(extra) > 5 else ''}"
            if missing or extra
            else "the same names in another order"
        )
        raise ChannelSetError(
            f"{p}: expected the {len(CHANNELS)} EEGMMIDB channels in file order, got "
            f"{len(names)} channels ({detail})"
        )
    ann = raw.annotations
    codes = [str(d) for d in ann.description]
    keep = [i for i, c in enumerate(codes) if c in _EVENT_CODES]
    if not keep:
        raise MissingAnnotationsError(
            f"{p}: expected T0/T1/T2 event annotations, got "
            f"{'none' if not codes else sorted(set(codes))[:5]}"
        )
    kept = tuple(codes[i] for i in keep)
    absent = [c for c in ("T1", "T2") if c not in kept]
    if absent:
        raise MissingClassesError(
            f"{p}: expected both classes of run {run} ({task.name}: T1 {task.classes[0]}, T2 "
            f"{task.classes[1]}), got no {' and no '.join(absent)} event"
        )
    data = raw.get_data().astype(np.float64, copy=False)
    if not np.all(np.isfinite(data)):
        raise EEGFileError(f"{p}: expected finite samples, got NaN or inf")
    return EEGRun(
        path=p,
        subject=subject,
        run=run,
        task=task,
        data=data,
        sfreq=fs,
        ch_names=names,
        onsets=np.asarray(ann.onset, dtype=float)[keep],
        durations=np.asarray(ann.duration, dtype=float)[keep],
        codes=kept,
    )


def _entries(folder: Path) -> list[Path]:
    try:
        return sorted(folder.iterdir())
    except OSError as exc:
        raise EEGFileError(f"{folder}: cannot list the folder: {exc}") from exc


def _named_files(root: Path) -> list[Path]:
    """The entries ``S###R##.edf`` of ``root`` and of its subject folders ``S###``, the names
    matched in any case (``s001/s001r04.EDF`` too), sorted by path.
    """
    top = _entries(root)
    files = [f for f in top if _NAME.match(f.name)]
    for d in top:
        if _SUBJECT_DIR.match(d.name) and d.is_dir():
            files += [f for f in _entries(d) if _NAME.match(f.name)]
    return sorted(files)


def find_runs(
    root: str | Path, subjects: list[int] | None = None, runs: list[int] | None = None
) -> list[Path]:
    """The EDF files of ``root`` in the PhysioNet layout, sorted by subject and run.

    Folder and file names are matched in any case (``s001/s001r04.EDF`` as ``S001/S001R04.edf``),
    as :func:`parse_name` reads them.

    Args:
        root: Folder holding ``S###/S###R##.edf`` (or one subject folder ``S###`` itself).
        subjects: Subject numbers to keep (None: all found).
        runs: Run numbers to keep (None: all found task runs 3-14).

    Raises:
        EEGFileError: ``root`` is not a folder, or a requested subject/run is not there (the
            message lists what is).
        InvalidInputError: ``subjects`` that are not integers in 0..999 (``S###``), ``runs``
            that are not integers in 1..14.
        EEGFileError: Two files of one subject and run (``S001R04.edf`` both in ``root`` and
            in ``root/S001``, or beside ``s001r04.EDF``): which one is meant is not known; a
            folder that cannot be listed.
    """
    lo, hi = SUBJECT_RANGE
    if subjects is not None and any(
        isinstance(s, bool) or not isinstance(s, int) or not lo <= s <= hi for s in subjects
    ):
        raise InvalidInputError(
            f"Expected subject numbers that are integers in {lo}..{hi} (S###), got {subjects!r}"
        )
    if runs is not None and any(
        isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 14 for n in runs
    ):
        raise InvalidInputError(f"Expected run numbers that are integers in 1..14, got {runs!r}")
    r = Path(root)
    if not r.is_dir():
        raise EEGFileError(f"{r}: expected a folder of S###/S###R##.edf files, found no folder")
    found: dict[tuple[int, int], Path] = {}
    for f in _named_files(r):
        key = parse_name(f)
        if key in found:
            raise EEGFileError(
                f"{r}: expected one file of S{key[0]:03d}R{key[1]:02d}, got two: {found[key]} and "
                f"{f}; remove one"
            )
        found[key] = f
    want_runs = runs
    out = [
        f
        for (s, n), f in sorted(found.items())
        if (subjects is None or s in subjects) and (n in (want_runs or range(3, 15)))
    ]
    have = sorted(found)
    for s in subjects or sorted({s for s, _ in have}):
        for n in want_runs or []:
            if (s, n) not in found:
                raise EEGFileError(
                    f"{r}: expected S{s:03d}/S{s:03d}R{n:02d}.edf, not found; there are "
                    f"{len(have)} runs: " + ", ".join(f"S{a:03d}R{b:02d}" for a, b in have[:20])
                )
    if not out:
        raise EEGFileError(
            f"{r}: expected EEGMMIDB runs (S###/S###R##.edf) for subjects {subjects or 'any'} and "
            f"runs {runs or '3-14'}, found none"
        )
    return out


def load_runs(
    root: str | Path, subjects: list[int] | None = None, runs: list[int] | None = None
) -> list[EEGRun]:
    """:func:`load_run` for every file :func:`find_runs` returns.

    Raises:
        InvalidInputError: A run in ``runs`` that is not a task run 3-14, or the subjects
            :func:`find_runs` refuses; before any file is read.
    """
    if runs is not None:
        for n in runs:
            run_task(n)
    return [load_run(f) for f in find_runs(root, subjects, runs)]
