"""Depth frames per second of the nav camera (compiled 2.5-D column ray caster), one core.

    python benchmarks/nav_render.py [--worlds 3] [--poses 200] [--repeats 5]
    python benchmarks/nav_render.py --quick     # 1 world, 20 poses, 2 repeats: a few seconds

For each generated world (seeds 0, 1, ...), random free poses are rendered at 160 x 120: the
exact depth alone, the full camera image (exact depth, range cut, Kinect noise, dropout), one
step of the environment (base with collision sub-steps plus the image), and the NumPy 3-D
reference for comparison (on a few poses). Prints medians over ``repeats`` passes of the
per-frame time, frames per second, the load average (the machine may be shared) and, last, a
JSON line. Numba's threading is not used: one core.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time

import numpy as np

from humanlike.nav import DepthCamera, NavEnv, generate_world
from humanlike.nav.camera import exact_depth_reference


def _per_frame(fn, poses, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for p in poses:
            fn(p)
        times.append((time.perf_counter() - t0) / len(poses))
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", type=int, default=3, help="generated worlds (seeds 0, 1, ...)")
    ap.add_argument("--poses", type=int, default=200, help="random free poses per world")
    ap.add_argument("--repeats", type=int, default=5, help="timed passes over the poses")
    ap.add_argument("--quick", action="store_true", help="--worlds 1 --poses 20 --repeats 2")
    args = ap.parse_args()
    if args.quick:
        args.worlds, args.poses, args.repeats = 1, 20, 2
    for name in ("worlds", "poses", "repeats"):
        if getattr(args, name) < 1:
            ap.error(f"--{name}: expected a positive integer, got {getattr(args, name)}")
    cam = DepthCamera()
    rows = {"exact": [], "image": [], "env_step": [], "reference": []}
    n_obs = []
    for seed in range(args.worlds):
        world = generate_world(seed)
        n_obs.append(len(world.obstacles))
        env = NavEnv(world, camera=cam, seed=seed)
        poses = [env.free_start() for _ in range(args.poses)]
        rng = np.random.default_rng(seed)
        cam.render(world, poses[0], rng)  # compile / load the cache
        env.reset(poses[0])
        env.step(0.1)
        rows["exact"].append(
            _per_frame(lambda p, w=world: cam.exact_depth(w, p), poses, args.repeats)
        )
        rows["image"].append(
            _per_frame(lambda p, w=world, g=rng: cam.render(w, p, g), poses, args.repeats)
        )

        def step(p, env=env):
            env.reset(p)
            env.step(0.3)

        # reset + step renders two images; half of it is one step
        rows["env_step"].append(_per_frame(step, poses, args.repeats) / 2.0)
        rows["reference"].append(
            _per_frame(lambda p, w=world: exact_depth_reference(cam, w, p), poses[:5], 1)
        )
    load = os.getloadavg()[0]
    print(
        f"160 x 120 depth frames, {args.worlds} world(s) of {min(n_obs)}-{max(n_obs)} solids, "
        f"{args.poses} poses x {args.repeats} repeats, load average {load:.2f} (2-core machine)"
    )
    out = {}
    for name, vals in rows.items():
        med = statistics.median(vals)
        out[f"{name}_ms"] = med * 1e3
        print(f"  {name:<10} median {med * 1e3:8.3f} ms/frame  {1.0 / med:8.0f} frames/s")
    print(f"  ratio reference / compiled exact depth: {out['reference_ms'] / out['exact_ms']:.0f}x")
    out["load_average"] = load
    print(json.dumps(out))


if __name__ == "__main__":
    main()
