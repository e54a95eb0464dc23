"""Time of one closed-loop EEG decision: preprocessing of the newest window + the decoder.

Run: ``python benchmarks/eeg_decision.py [--calls 500] [--decoders cnn_lstm,...]``; ``--quick``
times 50 calls per decoder (a check that it runs). One decision is what the closed loop does
every 0.25 s (:class:`humanlike.eeg.streaming.StreamingDecoder.push`): the causal band-pass +
60 Hz notch of the 40 new samples (64 channels), the shift into the 2 s buffer, the per-window
normalisation and the decoder's probability for that one window. Everything on one core (one
BLAS thread, one torch thread). The decoders are fitted on runs 4 and 8 of
``../shared/data/eegmmidb`` (synthetic runs of the same layout where that folder is absent); the
PyTorch ones for one epoch only, since their weights do not change the time of a forward pass.
Prints the median wall and CPU time [ms] per decoder and the preprocessing alone, then one JSON
line. ``--quick`` took 23 s of wall time at load 5.4 on the shared 2-core machine, most of it
fitting the four decoders.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from humanlike.eeg.decoders import DECODERS, make_decoder
from humanlike.eeg.loader import load_runs
from humanlike.eeg.preprocessing import StreamingFilter, cut_windows, normalize_windows
from humanlike.eeg.streaming import StreamingDecoder
from humanlike.eeg.synthetic import synthetic_run

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"
CHUNK = 40  # samples: 0.25 s at 160 Hz


def median_ms(fn, calls: int) -> tuple[float, float]:
    """Median wall time and median CPU time of this thread [ms] of ``calls`` calls.

    On a shared machine the wall time counts the waits for a core; the thread's CPU time
    (``time.thread_time``, read over batches of 10 calls; one BLAS and one torch thread, so
    the work is this thread's) is the work itself.
    """
    for _ in range(10):  # warm-up
        fn()
    wall = []
    for _ in range(calls):
        t = time.perf_counter()
        fn()
        wall.append(time.perf_counter() - t)
    cpu = []
    for _ in range(max(1, calls // 10)):
        c = time.thread_time()
        for _ in range(10):
            fn()
        cpu.append((time.thread_time() - c) / 10)
    return float(np.median(wall) * 1e3), float(np.median(cpu) * 1e3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=500, help="timed decisions per decoder")
    ap.add_argument("--decoders", default=",".join(DECODERS), help="comma list of decoders")
    ap.add_argument("--quick", action="store_true", help="50 calls per decoder")
    args = ap.parse_args()
    calls = 50 if args.quick else args.calls
    if calls < 1:
        ap.error(f"--calls: expected a positive number of calls, got {calls}")
    decoders = [d.strip() for d in args.decoders.split(",")]
    if bad := [d for d in decoders if d not in DECODERS]:
        ap.error(f"--decoders: expected some of {', '.join(DECODERS)}, got {', '.join(bad)}")
    import torch
    from threadpoolctl import threadpool_limits

    torch.set_num_threads(1)
    if (DATA / "S001" / "S001R04.edf").exists():
        runs = load_runs(DATA, [1], [4, 8, 12])
        source = str(DATA)
    else:
        runs = [synthetic_run(r) for r in (4, 8, 12)]
        source = "synthetic runs"
    train = cut_windows(runs[:2])
    stream = runs[2].data
    out: dict[str, tuple[float, float]] = {}
    with threadpool_limits(1):
        f = StreamingFilter(64)
        pos = [0]

        def prep() -> None:
            a = pos[0] % (stream.shape[1] - CHUNK)
            f.push(stream[:, a : a + CHUNK])
            normalize_windows(stream[:, a : a + 320])
            pos[0] += CHUNK

        out["preprocessing"] = median_ms(prep, calls)
        for name in decoders:
            dec = make_decoder(name, epochs=1).fit(train.X, train.y)
            sd = StreamingDecoder(dec)
            sd.push(stream[:, :320])
            pos[0] = 320

            def step(sd: StreamingDecoder = sd) -> None:
                a = pos[0] % (stream.shape[1] - CHUNK)
                sd.push(stream[:, a : a + CHUNK])
                pos[0] += CHUNK

            out[name] = median_ms(step, calls)
    print(f"one decision (newest 2 s window, 64 channels, one core), median of {calls} calls;")
    print(f"data: {source}; load average {os.getloadavg()[0]:.1f}")
    print(f"  {'':<28} {'wall':>8}    {'CPU':>8}")
    for k, (wall, cpu) in out.items():
        label = "filter + normalise only" if k == "preprocessing" else f"{k} (all of it)"
        print(f"  {label:<28} {wall:8.3f} ms {cpu:8.3f} ms")
    print(
        json.dumps(
            {
                f"{k}_{m}_ms": round(v[i], 4)
                for k, v in out.items()
                for i, m in enumerate(("wall", "cpu"))
            }
        )
    )


if __name__ == "__main__":
    main()
