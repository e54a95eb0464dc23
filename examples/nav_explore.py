"""Let the human-like operator explore a generated world; save the map with its path and a few
depth images.

    python examples/nav_explore.py [--seed 3] [--seconds 120] [--out out/nav_explore]
    python examples/nav_explore.py --quick     # 20 s of driving, about 15 s of wall time

Writes ``map.png`` (the floor plan, the solids below the robot's height in red, the path),
``depth.png`` (four camera images along the way, missing pixels black) and prints the distance,
the collisions and the share of each of the five joystick classes.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from humanlike.nav import CLASS_NAMES, HumanOperator, NavEnv, generate_world
from humanlike.nav.evaluate import plot_map


def main() -> None:
    ap = argparse.ArgumentParser(
        description="Let the human-like operator explore a generated world; save the map and "
        "depth images."
    )
    ap.add_argument("--seed", type=int, default=3, help="world seed")
    ap.add_argument("--seconds", type=float, default=120.0, help="driving time [s]")
    ap.add_argument("--out", default="out/nav_explore", help="output folder")
    ap.add_argument("--quick", action="store_true", help="--seconds 20")
    args = ap.parse_args()
    if args.quick:
        args.seconds = 20.0
    if not args.seconds >= 0.1:
        ap.error(f"--seconds: expected at least 0.1 s of driving, got {args.seconds}")
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        ap.error(f"--out: expected a folder that can be made, got {args.out!r} ({exc.strerror})")
    world = generate_world(args.seed)
    env = NavEnv(world, seed=0)
    op = HumanOperator(world, env.base, seed=0)
    obs = env.reset()
    op.reset(obs.pose)
    poses, labels, shots = [obs.pose], [], []
    distance, collisions = 0.0, 0
    n = int(round(args.seconds / env.dt))
    for k in range(n):
        cmd = op(obs)
        labels.append(cmd.label)
        if k % max(1, n // 4) == 0 and len(shots) < 4:
            shots.append((obs.t, obs.depth))
        obs = env.step(cmd.omega)
        poses.append(obs.pose)
        if obs.collided:
            distance += obs.distance
            collisions += 1
            obs = env.reset()
            op.reset(obs.pose)
    P = np.array(poses)
    fig, ax = plt.subplots(figsize=(8, 6))
    plot_map(ax, world)
    ax.plot(P[:, 0], P[:, 1], lw=0.8)
    fig.savefig(out / "map.png", dpi=100, bbox_inches="tight")
    fig, axs = plt.subplots(1, len(shots), figsize=(4 * len(shots), 3))
    for ax, (t, d) in zip(np.atleast_1d(axs), shots, strict=True):
        ax.imshow(d, vmin=0.0, vmax=4.0, cmap="viridis")
        ax.set_title(f"t = {t:.1f} s")
        ax.axis("off")
    fig.savefig(out / "depth.png", dpi=100, bbox_inches="tight")
    share = np.bincount(labels, minlength=5) / len(labels)
    distance += obs.distance
    print(f"world {args.seed}: {distance:.1f} m in {args.seconds:.0f} s, {collisions} collisions")
    for name, s in zip(CLASS_NAMES, share, strict=True):
        print(f"  {name:<11} {s:6.1%}")
    print(f"-> {out / 'map.png'}, {out / 'depth.png'}")


if __name__ == "__main__":
    main()
