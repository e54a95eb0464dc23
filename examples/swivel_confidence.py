"""The shipped human model's psi_hat std on real recordings, and what the controller makes of it.

Run: ``python examples/swivel_confidence.py [--data ../shared/data/ue_adl] [--side right]
[--every 1]``; ``--quick`` (a check that it runs, numbers not worth quoting) reads every 40th
recording. For every well-conditioned frame of the recordings it predicts ``(psi, std)`` with
``load_swivel("human")`` and prints the std's percentiles, then per std band (cut at those
percentiles) the model's RMSE against the recorded psi and the swivel task's weight
``w = 1 / (1 + (max(std - std_min, 0) / std0)^2)`` at the band's centre, with the
``ControllerConfig`` defaults of ``swivel_std_min`` and ``swivel_std0`` (docs/control.md,
"Confidence-scaled swivel task"). The shipped model was trained on all of ue_adl, so its errors
here are in-sample; its std is calibrated on out-of-fold errors (its model card).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from humanlike.control.controller import ControllerConfig, swivel_confidence_weight
from humanlike.datasets import load_demonstrations
from humanlike.learning import load_swivel
from humanlike.swivel import angle_diff

DEFAULT_DATA = Path(__file__).resolve().parents[2] / "shared" / "data" / "ue_adl"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="a folder with right/ and left/")
    ap.add_argument("--side", default="right", choices=["right", "left"])
    ap.add_argument("--every", type=int, default=1, help="read every n-th recording")
    ap.add_argument("--quick", action="store_true", help="every 40th recording")
    args = ap.parse_args()
    if args.every < 1:
        ap.error(f"--every: expected a positive integer, got {args.every}")
    torch.set_num_threads(1)
    files = sorted((Path(args.data) / args.side).glob("*.csv"))[:: 40 if args.quick else args.every]
    if not files:
        raise SystemExit(f"no recordings under {Path(args.data) / args.side}")
    model = load_swivel("human")
    stds, errs = [], []
    for f in files:
        demo = load_demonstrations(f, side=args.side)[0]
        ok = demo.well_conditioned()
        psi, sd = model.predict_demo(demo, return_std=True)
        rec = np.asarray(demo.psi(), dtype=float)  # predict_demo's psi is geometric too
        ok = ok & np.isfinite(rec)
        stds.append(sd[ok])
        errs.append(np.asarray(angle_diff(psi[ok], rec[ok])))
    std, err = np.concatenate(stds), np.concatenate(errs)
    cfg = ControllerConfig()
    print(
        f"{len(files)} recordings ({args.side}), {std.size} well-conditioned frames; "
        f"swivel_std_min = {cfg.swivel_std_min} rad, swivel_std0 = {cfg.swivel_std0} rad"
    )
    pct = [0, 25, 50, 75, 90, 95, 99, 100]
    q = np.percentile(std, pct)
    print(
        "std percentiles [rad]: " + ", ".join(f"p{p} {v:.3f}" for p, v in zip(pct, q, strict=True))
    )
    print(f"{'std band [rad]':>16} {'frames':>7} {'RMSE [rad]':>10} {'w(centre)':>9}")
    for lo, hi in zip(q[:-1], q[1:], strict=True):
        m = (std >= lo) & (std <= hi)
        rmse = float(np.sqrt(np.mean(err[m] ** 2)))
        w = swivel_confidence_weight(0.5 * (lo + hi), cfg.swivel_std_min, cfg.swivel_std0)
        print(f"{lo:7.3f} - {hi:6.3f} {int(m.sum()):7d} {rmse:10.3f} {w:9.3f}")
    for name, m in (
        ("std <= std_min", std <= cfg.swivel_std_min),
        ("std >  std_min", std > cfg.swivel_std_min),
    ):
        rmse = float(np.sqrt(np.mean(err[m] ** 2))) if m.any() else float("nan")
        print(f"{name}: {m.mean():.3f} of the frames, RMSE {rmse:.3f} rad")


if __name__ == "__main__":
    main()
