"""Median time of one policy step (preprocessed depth image in, action out) on one CPU core.

    python benchmarks/imitation_step.py [--steps 300] [--sizes 60x80,120x160]
    python benchmarks/imitation_step.py --quick     # 60x80, small encoder, 30 steps

For each encoder (small CNN, ResNet-18), model (SMIL, SMIL-LSTM) and image size, prints the
median of ``steps`` single-image ``Learner.act`` calls (eager PyTorch, one torch thread,
untrained weights: the cost does not depend on them), the ratio to the small SMIL at the first
size, and the parameter count (four tasks). The depth mapping (``depth_to_input``) is timed
apart. The issue's target: <= 5 ms for the small encoder. Numbers depend on the machine and its
load: say both. ``--quick`` takes 4 s of wall time (load 3); the default run is dominated by
the ResNet-18 rows (65-130 ms per step each): ``--steps 200`` took 101 s of wall time at load 9
on the shared 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import torch

from humanlike.nav.imitation.encoders import ENCODERS
from humanlike.nav.imitation.learner import Learner
from humanlike.nav.imitation.policies import model_config
from humanlike.nav.imitation.tasks import depth_to_input


def _median_ms(fn, steps: int) -> float:
    for _ in range(5):
        fn()
    ts = []
    for _ in range(steps):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return 1e3 * statistics.median(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300, help="timed steps per row (median)")
    ap.add_argument("--sizes", default="60x80,120x160", help="comma list of HxW image sizes")
    ap.add_argument("--encoders", default="small,resnet18", help=f"comma list of {ENCODERS}")
    ap.add_argument("--quick", action="store_true", help="60x80, small encoder, 30 steps")
    args = ap.parse_args()
    if args.quick:
        args.sizes, args.encoders, args.steps = "60x80", "small", 30
    if args.steps < 1:
        ap.error(f"--steps: expected a positive number of steps, got {args.steps}")
    sizes = []
    for size in args.sizes.split(","):
        hw = size.strip().split("x")
        if len(hw) != 2 or not all(s.isdigit() and int(s) > 0 for s in hw):
            ap.error(f"--sizes: expected sizes like 60x80,120x160, got {size!r}")
        sizes.append((int(hw[0]), int(hw[1])))
    encoders = [e.strip() for e in args.encoders.split(",")]
    if bad := [e for e in encoders if e not in ENCODERS]:
        ap.error(f"--encoders: expected some of {', '.join(ENCODERS)}, got {', '.join(bad)}")
    torch.set_num_threads(1)
    print(f"load average {os.getloadavg()[0]:.2f}, torch {torch.__version__}, 1 thread")
    rng = np.random.default_rng(0)
    base = None
    for h, w in sizes:
        depth = rng.uniform(0.0, 4.5, (h, w)).astype(np.float32)
        t_map = _median_ms(lambda d=depth: depth_to_input(d, 0.8, 4.0), args.steps)
        print(f"{h}x{w}: depth mapping {t_map * 1e3:.0f} us")
        obs = depth_to_input(depth, 0.8, 4.0)
        for enc in encoders:
            for model in ("smil", "smil-lstm"):
                learner = Learner(model_config(model, encoder=enc))
                n = sum(p.numel() for p in learner.net.parameters())
                t = _median_ms(lambda lr=learner, o=obs: lr.act(o, 1), args.steps)
                base = base or t
                print(
                    f"  {enc:9s} {model:10s} {t:7.2f} ms per step  ({t / base:.1f}x small SMIL)"
                    f"  {n:,} parameters"
                )


if __name__ == "__main__":
    main()
