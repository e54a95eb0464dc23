"""Time of one TaiNet steering decision (depth image -> angular velocity), one CPU thread.

    python benchmarks/nav_decision.py [--repeats 300] [--model PATH]
    python benchmarks/nav_decision.py --quick     # 20 repeats: 17 s of wall time at load 3

One decision is the whole single-frame path of :class:`humanlike.nav.decision.TaiNetPolicy`:
checking and scaling the 160 x 120 depth image, the network, the calibrated softmax and the
rule. Timed for the frozen TorchScript path (the default, ``fast=True``) and for the eager
PyTorch module, on rendered images of a generated world; ``torch.set_num_threads(1)``. Prints
medians and minima over ``repeats`` decisions, the load average (the machine may be shared: the
minimum is the better estimate of an idle core) and, last, a JSON line. Without ``--model`` the
weights are random (the time does not depend on them). The paper: 247 ms per decision.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import torch

from humanlike.nav import NavEnv, generate_world
from humanlike.nav.decision import TaiNetPolicy
from humanlike.nav.tainet import TaiNet, load_tainet


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=300, help="timed decisions per path")
    ap.add_argument("--model", default=None, help="a tainet.safetensors (default: random weights)")
    ap.add_argument("--quick", action="store_true", help="--repeats 20")
    args = ap.parse_args()
    if args.quick:
        args.repeats = 20
    if args.repeats < 1:
        ap.error(f"--repeats: expected a positive number of decisions, got {args.repeats}")
    if args.model and not Path(args.model).is_file():
        ap.error(f"--model: expected a tainet.safetensors file, got {args.model!r} (missing)")
    torch.set_num_threads(1)
    net = load_tainet(args.model)[0] if args.model else TaiNet().eval()
    env = NavEnv(generate_world(100), seed=0)
    images = [env.camera.render(env.world, env.free_start(), None) for _ in range(20)]
    out = {}
    for name, fast in (("frozen", True), ("eager", False)):
        pol = TaiNetPolicy(net, rule="confidence", fast=fast)
        for img in images[:5]:
            pol.decide(img)  # warm-up
        times = []
        for i in range(args.repeats):
            img = images[i % len(images)]
            t0 = time.perf_counter()
            pol.decide(img)
            times.append(time.perf_counter() - t0)
        med, lo = statistics.median(times), min(times)
        out[f"{name}_ms_median"], out[f"{name}_ms_min"] = med * 1e3, lo * 1e3
        print(f"{name:<7} one decision: median {med * 1e3:7.2f} ms  min {lo * 1e3:7.2f} ms")
    out["load_average"] = os.getloadavg()[0]
    print(
        f"ratio eager / frozen (medians) {out['eager_ms_median'] / out['frozen_ms_median']:.2f}; "
        f"paper 247 ms; load average {out['load_average']:.2f} on the 2-core machine"
    )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
