"""The LWR4 plays a real recorded human arm motion (human_assembly), elbow included.

The wrist of one arm of a RealSense + OpenPose recording (position only: the hand keeps its
start orientation) is scaled to the robot, centred in the scenario's workspace and followed by
the hand; psi_hat is the swivel angle measured in the recording or, with --learned, the
prediction of a position-only DCNN fitted on the *other* recordings (this one held out). The
robot sits on the human-like shoulder mount (base z out to the side and 45 deg down), where the
elbow can take human postures. Each run is compared with the same run without the swivel task.

    python examples/sim_teleop_recording_lwr4.py [--data FILE] [--side right|left]
        [--learned] [--full | --quick] [--html] [--out out/sim_teleop_recording_lwr4]

``--quick`` took 11 s of wall time at load 3.8 on the shared 2-core machine. Without the
recording it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import warnings
from pathlib import Path

from humanlike._io import output_dir
from humanlike.control.runner import run_and_save
from humanlike.control.scenarios import ScenarioConfig
from humanlike.exceptions import HumanlikeError

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "human_assembly"


def _fit_position_only(args: argparse.Namespace, out: Path) -> Path:
    """Fit a position-only DCNN on the folder's other recordings; the saved model's path."""
    from humanlike.datasets import load_demonstrations
    from humanlike.learning import fit_swivel

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # dropped rows and unusable arms (skipped)
        folder = load_demonstrations(args.data.parent, side=args.side)
    train = [d for d in folder if Path(d.source).resolve() != args.data.resolve()]
    model = fit_swivel(train, "dcnn", use_orientation=False, seed=0)
    path = model.save(out / "dcnn_position_only.safetensors")
    print(f"fitted a position-only DCNN on {len(train)} other recordings")
    return path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA / "Task1_Human1_trial1.txt")
    ap.add_argument("--side", choices=("right", "left"), default="right")
    ap.add_argument("--mount", choices=("upright", "ceiling", "shoulder"), default="shoulder")
    ap.add_argument("--learned", action="store_true", help="psi_hat from a DCNN (held out)")
    length = ap.add_mutually_exclusive_group()
    length.add_argument("--full", action="store_true", help="30 s instead of 6 s")
    length.add_argument("--quick", action="store_true", help="1 s instead of 6 s (smoke test)")
    ap.add_argument("--html", action="store_true", help="write a meshcat animation")
    ap.add_argument("--out", type=Path, default=Path("out/sim_teleop_recording_lwr4"))
    args = ap.parse_args()
    if not args.data.is_file():
        raise SystemExit(f"recording not found: {args.data} (the human_assembly data set)")
    cfg = ScenarioConfig(
        name="teleop",
        full=args.full,
        duration=1.0 if args.quick else None,
        teleop_data=str(args.data),
        teleop_side=args.side,
        teleop_mount=args.mount,
        swivel_model="recorded",  # position-only recordings: the 6-D human model cannot serve
    )
    try:  # --out checked before the work, and removed again while empty if the run refuses
        with output_dir(args.out, "--out", parents=True) as out:
            if args.learned:
                cfg.swivel_model = str(_fit_position_only(args, out))
            metrics = run_and_save(cfg, out, html=args.html)
    except HumanlikeError as exc:  # a bad --out, --data, --side, ...
        ap.error(" ".join(str(exc).split()))
    keys = [
        "demonstration",
        "psi_hat_source",
        "hand_pos_rmse_m",
        "without_swivel_hand_pos_rmse_m",
        "hand_error_ratio_with_vs_without",
        "swivel_rmse_rad",
        "swivel_vs_recorded_rmse_rad",
        "without_swivel_swivel_vs_recorded_rmse_rad",
        "max_abs_torque_ratio",
        "joint_limit_violations",
        "nan_count",
    ]
    print(json.dumps({k: metrics[k] for k in keys}, indent=2))


if __name__ == "__main__":
    main()
