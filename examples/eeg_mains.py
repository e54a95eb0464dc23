"""Where the mains interference of the EEGMMIDB recordings lies: 50 Hz or 60 Hz.

Run: ``python examples/eeg_mains.py [--data ../shared/data/eegmmidb] [--quick]`` (``--quick``:
one run). Prints, per run, the raw power spectral density (Welch, 4 s segments, mean over the 64
channels) at 50 Hz and at 60 Hz, each relative to the median of its +-5 Hz neighbourhood (a
ratio of 1 is no line), and what the causal 0.5-40 Hz band-pass + 60 Hz notch of
``humanlike.eeg.preprocessing`` leaves of the 60 Hz power, without and with the notch.
Synthetic runs stand in where the default folder is absent (the first line says which data it
read); a ``--data`` folder that does not hold subject S001 is refused. A few seconds.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import scipy.signal as ss

from humanlike.eeg.loader import load_runs
from humanlike.eeg.preprocessing import filter_run
from humanlike.eeg.synthetic import synthetic_run

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"


def peak_ratio(f: np.ndarray, psd: np.ndarray, at: float) -> float:
    near = (np.abs(f - at) <= 5.0) & (np.abs(f - at) > 1.0)
    return float(psd[np.argmin(np.abs(f - at))] / np.median(psd[near]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--data", type=Path, default=None, help=f"EEGMMIDB folder (default {DATA}, else synthetic)"
    )
    ap.add_argument("--quick", action="store_true", help="one run")
    args = ap.parse_args()
    runs_wanted = [4] if args.quick else [3, 4, 7, 8, 11, 12]
    folder = DATA if args.data is None else args.data
    if (folder / "S001" / "S001R04.edf").exists():
        runs = load_runs(folder, [1], runs_wanted)
        print(f"data: subject S001 of {folder}")
    elif args.data is not None:
        ap.error(f"--data: expected the EEGMMIDB layout S001/S001R04.edf under {folder}")
    else:
        runs = [synthetic_run(r) for r in runs_wanted]
        print(f"data: synthetic runs ({folder} is absent)")
    print("run  50 Hz / neighbours  60 Hz / neighbours  60 Hz left: band-pass  + notch")
    for r in runs:
        f, p = ss.welch(r.data, r.sfreq, nperseg=int(4 * r.sfreq))
        psd = p.mean(axis=0)
        k60 = np.argmin(np.abs(f - 60.0))
        left = []
        for notch in (None, 60.0):
            _, q = ss.welch(filter_run(r.data, r.sfreq, notch=notch)[:, 800:], r.sfreq,
                            nperseg=int(4 * r.sfreq))  # fmt: skip
            left.append(q.mean(axis=0)[k60] / psd[k60])
        print(
            f"{r.run:>3}  {peak_ratio(f, psd, 50.0):18.2f}  {peak_ratio(f, psd, 60.0):18.2f}"
            f"  {10 * np.log10(left[0]):17.1f} dB  {10 * np.log10(left[1]):6.1f} dB"
        )


if __name__ == "__main__":
    main()
