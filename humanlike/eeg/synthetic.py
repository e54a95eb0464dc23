"""Synthetic EEGMMIDB-like runs, for tests and for trying the pipeline without the recordings.

A run has the dataset's layout: 64 channels (:data:`~humanlike.eeg.runs.CHANNELS`) at 160 Hz,
125 s, rest (T0, 4.2 s) and cue (T1/T2, 4.1 s) alternating, 15 cues in random order. The signal
is made to carry what motor imagery carries, so that decoders have something to find:

* background: independent AR(1) noise per channel (about 20 uV), mixed with each channel's
  neighbours in file order (volume conduction);
* a 10 Hz mu rhythm over C3 and C4 (and, weaker, their neighbours C1/C5 and C2/C6) whose
  amplitude drops by ``erd`` during imagery of the contralateral hand (T1 left fist: C4 side;
  T2 right fist: C3 side), the event-related desynchronisation;
* 60 Hz mains interference of 5 uV on every channel.

:func:`write_edf` stores a run as EDF+ with MNE (``mne.export.export_raw``, which needs the
``edfio`` package), with the T0/T1/T2 annotations, so that the loader can be tested on files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from humanlike.eeg.loader import EEGRun
from humanlike.eeg.runs import CHANNELS, MAINS_HZ, SFREQ, run_task

__all__ = ["synthetic_run", "write_edf"]

_C3, _C4 = CHANNELS.index("C3.."), CHANNELS.index("C4..")
_SIDE = {1: (_C4, CHANNELS.index("C2.."), CHANNELS.index("C6..")),  # T1 left fist -> right hemi.
         2: (_C3, CHANNELS.index("C1.."), CHANNELS.index("C5.."))}  # fmt: skip


def synthetic_run(
    run: int = 4,
    subject: int = 1,
    seed: int = 0,
    erd: float = 0.6,
    duration: float = 125.0,
    sfreq: float = SFREQ,
    path: str | Path | None = None,
) -> EEGRun:
    """A synthetic run (see the module doc).

    Args:
        run: Run number 3-14 (gives the task and the class names).
        subject: Subject number.
        seed: Random seed.
        erd: Relative drop of the mu amplitude during imagery, in [0, 1).
        duration: Length [s].
        sfreq: Sampling rate [Hz].
        path: The path the run says it came from (default ``S###R##.edf``).
    """
    task = run_task(run)
    rng = np.random.default_rng(seed + 1000 * run + 100000 * subject)
    n = int(round(duration * sfreq))
    t = np.arange(n) / sfreq
    # events: T0 4.2 s, cue 4.1 s, ..., classes balanced and shuffled
    onsets, durations, codes = [], [], []
    cues = rng.permutation(np.array([1] * 8 + [2] * 7))
    pos, k = 0.0, 0
    while pos + 4.2 <= duration and k < 15:
        onsets.append(pos)
        durations.append(4.2)
        codes.append("T0")
        pos += 4.2
        if pos + 4.1 > duration:
            break
        onsets.append(pos)
        durations.append(4.1)
        codes.append(f"T{cues[k]}")
        pos += 4.1
        k += 1
    x = np.zeros((len(CHANNELS), n))
    e = rng.normal(0.0, 1.0, (len(CHANNELS), n))
    a = 0.95
    for i in range(1, n):  # AR(1), unit innovations
        x[:, i] = a * x[:, i - 1] + e[:, i]
    x *= 20e-6 * np.sqrt(1 - a**2)
    x = 0.6 * x + 0.2 * np.roll(x, 1, axis=0) + 0.2 * np.roll(x, -1, axis=0)
    gain = {ch: np.ones(n) for side in _SIDE.values() for ch in side}
    for on, du, c in zip(onsets, durations, codes, strict=True):
        if c == "T0":
            continue
        a0, a1 = int(round(on * sfreq)), int(round((on + du) * sfreq))
        for ch in _SIDE[int(c[1])]:
            gain[ch][a0:a1] = 1.0 - erd
    for ch, g in gain.items():
        amp = 15e-6 if ch in (_C3, _C4) else 7e-6
        phase = rng.uniform(0, 2 * np.pi)
        x[ch] += amp * g * np.sin(2 * np.pi * 10.0 * t + phase)
    x += 5e-6 * np.sin(2 * np.pi * MAINS_HZ * t)[None, :]
    return EEGRun(
        path=Path(path) if path is not None else Path(f"S{subject:03d}R{run:02d}.edf"),
        subject=subject,
        run=run,
        task=task,
        data=x,
        sfreq=float(sfreq),
        ch_names=CHANNELS,
        onsets=np.asarray(onsets),
        durations=np.asarray(durations),
        codes=tuple(codes),
    )


def write_edf(
    run: EEGRun,
    path: str | Path,
    ch_names: tuple[str, ...] | None = None,
    annotations: bool = True,
    codes: tuple[str, ...] | None = None,
) -> Path:
    """Write ``run`` as EDF+ with MNE (needs ``edfio``).

    Args:
        run: The run.
        path: File to write.
        ch_names: Other channel names to write (for tests of the channel check).
        annotations: False writes no annotations.
        codes: Other event codes to write (for tests of the class check).
    """
    import mne

    names = list(ch_names or run.ch_names)
    data = run.data[: len(names)]
    info = mne.create_info(names, run.sfreq, "eeg")
    raw = mne.io.RawArray(data, info, verbose="ERROR")
    if annotations:
        raw.set_annotations(mne.Annotations(run.onsets, run.durations, list(codes or run.codes)))
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    mne.export.export_raw(p, raw, fmt="edf", overwrite=True, verbose="ERROR")
    return p
