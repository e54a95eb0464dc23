"""Animate the LWR4 elbow sweeping its swivel angle while the hand stays still (closed-form IK).

Writes a self-contained HTML animation (meshcat's static export) that opens in any browser:

    python examples/vis_lwr4_elbow_sweep.py --out out/lwr4_elbow_sweep.html [--frames 120]
    python examples/vis_lwr4_elbow_sweep.py --quick     # 24 frames, a coarser psi grid

The hand pose is that of a bent reaching posture; psi is swept over the part of the circle that
the joint limits allow, there and back. The script prints the psi range and the worst hand
error over the sweep. ``--quick`` sweeps 24 frames and searches the feasible range on a 5 deg
grid instead of a 1 deg one (for checking that the script works). Either takes a few
seconds (6.5 s and 5 s of wall time at load 5, mostly imports and the meshcat server).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import humanlike
from humanlike.exceptions import HumanlikeError, IKError
from humanlike.viz import Viewer


def feasible_psi(arm, pose, q_seed, n: int = 361) -> np.ndarray:
    """The swivel angles [rad] on a grid for which the IK has a solution within limits."""
    ok = []
    for psi in np.linspace(-np.pi, np.pi, n):
        try:
            arm.ik(pose, psi, q_seed)
            ok.append(psi)
        except IKError:
            pass
    return np.array(ok)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/lwr4_elbow_sweep.html"))
    parser.add_argument("--frames", type=int, default=120, help="animation frames")
    parser.add_argument("--no-viewer", action="store_true", help="compute only, write no HTML")
    parser.add_argument("--quick", action="store_true", help="24 frames, a 5 deg psi grid")
    args = parser.parse_args()
    if args.frames < 4:
        parser.error(f"--frames: expected at least 4 (there, back and return), got {args.frames}")
    frames, n_grid = (24, 73) if args.quick else (args.frames, 361)

    arm = humanlike.load_robot("kuka_lwr4")
    q0 = np.array([0.0, 0.7, 0.0, -1.3, 0.0, 0.9, 0.0])
    pose = arm.fk(q0)
    psis = feasible_psi(arm, pose, q0, n=n_grid)
    psi0 = arm.swivel(q0)
    # the largest contiguous feasible interval around the start posture; a gap is at least one
    # infeasible grid point (the grid spacing is 2 pi / (n_grid - 1))
    gaps = np.flatnonzero(np.diff(psis) > max(0.05, 3 * np.pi / (n_grid - 1)))
    chunks = np.split(psis, gaps + 1)
    if len(chunks) > 1 and chunks[0][0] <= -np.pi + 1e-9 and chunks[-1][-1] >= np.pi - 1e-9:
        chunks = [np.concatenate([chunks[-1], chunks[0] + 2 * np.pi])] + chunks[1:-1]
    chunk = min(chunks, key=lambda c: 0.0 if c[0] <= psi0 <= c[-1] else np.abs(c - psi0).min())
    lo, hi = chunk[0], chunk[-1]
    quarter = frames // 4  # start -> hi, hi -> lo (the rest), lo -> start: `frames` in all
    if not lo <= psi0 <= hi:
        psi0 += 2 * np.pi
    sweep = np.concatenate(
        [
            np.linspace(psi0, hi, quarter),
            np.linspace(hi, lo, frames - 2 * quarter),
            np.linspace(lo, psi0, quarter),
        ]
    )
    qs, q = [], q0
    for psi in sweep:
        q = arm.ik(pose, psi, q_seed=q)
        qs.append(q)
    qs = np.array(qs)
    err = max(np.linalg.norm(arm.fk(q).translation - pose.translation) for q in qs)
    print(
        f"psi swept over [{np.degrees(lo):.1f}, {np.degrees(hi):.1f}] deg, {len(qs)} frames; "
        f"worst hand position error {err:.2e} m"
    )
    if args.no_viewer:
        return
    with Viewer(arm) as viewer:
        viewer.show_frame("hand_target", pose)
        viewer.animate(qs, dt=1.0 / 30.0)
        try:
            path = viewer.export_html(args.out)
        except HumanlikeError as exc:  # an --out that cannot be written
            parser.error(" ".join(str(exc).split()))
    # None: the viewer is off (HUMANLIKE_NO_VIEWER=1), nothing was written
    print(f"wrote {path}" if path else "viewer off (HUMANLIKE_NO_VIEWER): no HTML written")


if __name__ == "__main__":
    main()
