"""Median time to render one OP3 head-camera image with the numpy ray caster.

    python benchmarks/op3_render.py [--repeats 7] [--sizes 360x640,240x426,160x288]
    python benchmarks/op3_render.py --quick     # 160x288 only, 2 repeats: a few seconds

Prints, per resolution, the median over ``repeats`` renders of a grasp frame (arms, object and
table in view) and the rays per second. Single-threaded numpy; run on an idle machine.
``--quick`` checks that the benchmark runs; its one size and two repeats measure little.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from humanlike.op3 import load_op3
from humanlike.op3.render import Renderer
from humanlike.op3.scene import place_object


def _size(text: str) -> tuple[int, int]:
    """``HxW`` -> ``(H, W)`` [px], both at least 1."""
    try:
        h, w = (int(v) for v in text.split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected HEIGHTxWIDTH like 240x426, got {text!r}"
        ) from None
    if h < 1 or w < 1:
        raise argparse.ArgumentTypeError(f"expected positive sizes [px], got {text!r}")
    return h, w


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=None, help="timed renders per size (7)")
    ap.add_argument(
        "--sizes",
        default=None,
        help="comma-separated HEIGHTxWIDTH [px] (360x640,240x426,160x288)",
    )
    ap.add_argument("--quick", action="store_true", help="--sizes 160x288 --repeats 2 unless given")
    args = ap.parse_args()
    # --quick sets what was not given (it silently replaced an explicit --sizes before)
    sizes_text = args.sizes or ("160x288" if args.quick else "360x640,240x426,160x288")
    repeats = args.repeats if args.repeats is not None else (2 if args.quick else 7)
    if repeats < 1:
        ap.error(f"--repeats: expected a positive integer, got {repeats}")
    try:
        sizes = [_size(t) for t in sizes_text.split(",")]
    except argparse.ArgumentTypeError as exc:
        ap.error(f"--sizes: {exc}")
    robot = load_op3()
    obj = place_object("storage_box", np.random.default_rng(0))
    q = robot.symmetric_q(1.05, -0.9, 1.3)
    base = None
    for h, w in sizes:
        r = Renderer(robot, h, w)
        r.render(q, obj)  # warm-up
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            r.render(q, obj)
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        base = base or med
        print(
            f"{h}x{w}: median {med * 1e3:7.1f} ms/image  {h * w / med / 1e6:5.2f} Mrays/s  "
            f"ratio to first {med / base:4.2f}"
        )


if __name__ == "__main__":
    main()
