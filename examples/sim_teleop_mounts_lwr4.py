"""Which base mounting lets the LWR4's elbow follow the human swivel angle in the teleop task?

A kinematic feasibility study (no simulation): the teleop hand trajectory of
``humanlike simulate --scenario teleop --full`` (the ``pour`` demonstration, scaled x1.403,
shifted by the scenario's offset) is placed in the world with the robot's shoulder centre on the
same world point for every mount; a mount is the rotation of the robot base in the world (the
URDF is untouched; gravity and the swivel reference are expressed in the rotated base). For
each sample (every 0.1 s over 30 s) it asks, with the closed-form IK over all branches:

* ``feasible_at_psi_hat``: is there a configuration with psi = psi_hat (the recorded human psi)
  within the joint limits, and within the 0.5 rad margin the controller keeps below the hand
  task (``LimitConfig.secondary_margin``)?
* ``pose_in_margin``: is there any psi (0.02 rad grid) with a configuration within the margin?
* ``best_swivel_rms``: over those samples, the RMS of the smallest |psi - psi_hat|: the swivel
  error the best possible elbow could reach.
* ``min_q2``, ``min_q6``: over the samples with psi = psi_hat within the margin, the smallest
  |q2| (0: axes 1 and 3 aligned) and |q6| (0: axes 5 and 7 aligned) of the branch farthest from
  those singularities.

The first six rows use ``--offset`` and the flange z forward at the start for every mount; the
last three use each ``--teleop-mount`` choice's own workspace shift and start hand orientation
(``TELEOP_MOUNT_OFFSETS``, ``TELEOP_MOUNT_HAND_RPY``), as ``humanlike simulate`` does.

Run: ``python examples/sim_teleop_mounts_lwr4.py [--offset 0.1 0 0.2] [--duration 30]``
(``--quick``: the first second only); prints one table and one JSON line. The default run took
2.3 min of wall time at load 5.4 on the shared 2-core machine (88 s of CPU); ``--quick`` 16 s.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pinocchio as pin

import humanlike
from humanlike.control.limits import LimitConfig
from humanlike.control.scenarios import ScenarioConfig
from humanlike.control.teleop import (
    TELEOP_MOUNT_OFFSETS,
    TELEOP_MOUNTS,
    mounted_lwr4,
    teleop_trajectory,
)

MOUNTS = {
    "upright (base z up)": pin.utils.rpyToMatrix(0.0, 0.0, 0.0),
    "ceiling (base z down)": pin.utils.rpyToMatrix(math.pi, 0.0, 0.0),
    "wall, base z forward (+x)": pin.utils.rpyToMatrix(0.0, math.pi / 2, 0.0),
    "wall, base z backward (-x)": pin.utils.rpyToMatrix(0.0, -math.pi / 2, 0.0),
    "wall, base z left (+y)": pin.utils.rpyToMatrix(-math.pi / 2, 0.0, 0.0),
    "wall, base z right (-y)": pin.utils.rpyToMatrix(math.pi / 2, 0.0, 0.0),
}


def _branches(arm, pose, psi: float, margin: float) -> list:
    """The IK branches for (pose, psi) that keep every joint ``margin`` [rad] inside."""
    lo, hi = arm.lower + margin, arm.upper - margin
    try:
        qs = arm.ik_all(pose, psi)
    except humanlike.HumanlikeError:  # wrist centre out of reach
        return []
    return [q for q in qs if np.all(q >= lo) and np.all(q <= hi)]


def _fits(arm, pose, psi: float, margin: float) -> bool:
    """Whether some IK branch for (pose, psi) keeps every joint ``margin`` [rad] inside."""
    return bool(_branches(arm, pose, psi, margin))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--offset", type=float, nargs=3, default=(0.1, 0.0, 0.2))
    ap.add_argument("--duration", type=float, default=30.0, help="trajectory length [s]")
    ap.add_argument("--quick", action="store_true", help="the first 1 s only (smoke test)")
    args = ap.parse_args()
    if args.quick:
        args.duration = 1.0
    if not args.duration >= 0.1:
        ap.error(f"--duration: expected at least one 0.1 s sample, got {args.duration}")
    arm = humanlike.load_robot("kuka_lwr4")
    margin = LimitConfig().secondary_margin
    grid = np.arange(-math.pi, math.pi, 0.02)
    ts = np.arange(0.0, args.duration, 0.1)
    common = ScenarioConfig(name="teleop", full=True, teleop_offset=tuple(args.offset))
    rows = [(name, R_m, common) for name, R_m in MOUNTS.items()]
    for mount, rpy in TELEOP_MOUNTS.items():
        off = TELEOP_MOUNT_OFFSETS[mount]
        cfg = ScenarioConfig(name="teleop", full=True, teleop_mount=mount)
        rows.append((f"--teleop-mount {mount} {off}", pin.utils.rpyToMatrix(*rpy), cfg))
    out = {}
    print(
        f"{'mount':40s} {'psi=psi_hat in limits':>10s} {'... in margin':>10s} "
        f"{'any psi in margin':>10s} {'best swivel RMS':>10s} {'min q2':>7s} {'min q6':>7s}"
    )
    trajectories = {}
    for name, R_m, cfg in rows:
        key = (cfg.teleop_mount if cfg.teleop_offset is None else None, cfg.teleop_offset)
        if key not in trajectories:
            trajectories[key] = teleop_trajectory(arm, cfg, args.duration)[:2]
        target, psi_rec = trajectories[key]
        a, p_m = mounted_lwr4(arm, R_m)
        ok_lim = ok_mar = 0
        best: list[float] = []
        q2: list[float] = []
        q6: list[float] = []
        for t in ts:
            p, R, _ = target(float(t))
            pose = pin.SE3(R_m.T @ R, R_m.T @ (p - p_m))
            psi_hat = psi_rec(float(t))

            ok_lim += _fits(a, pose, psi_hat, 0.0)
            good = _branches(a, pose, psi_hat, margin)
            ok_mar += bool(good)
            if good:
                q = max(good, key=lambda q: min(abs(q[1]), abs(q[5])))
                q2.append(abs(q[1]))
                q6.append(abs(q[5]))
            d = [
                abs(float(humanlike.wrap_angle(g - psi_hat)))
                for g in grid
                if _fits(a, pose, g, margin)
            ]
            if d:
                best.append(min(d))
        n = len(ts)
        rms = float(np.sqrt(np.mean(np.square(best)))) if best else float("nan")
        out[name] = dict(
            feasible_in_limits=ok_lim / n,
            feasible_in_margin=ok_mar / n,
            pose_in_margin=len(best) / n,
            best_swivel_rms=rms,
            min_q2=min(q2) if q2 else float("nan"),
            min_q6=min(q6) if q6 else float("nan"),
        )
        r = out[name]
        print(
            f"{name:40s} {ok_lim / n:10.2f} {ok_mar / n:10.2f} {len(best) / n:10.2f} {rms:10.3f} "
            f"{r['min_q2']:7.2f} {r['min_q6']:7.2f}"
        )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
