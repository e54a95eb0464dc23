"""Fit swivel-angle models on real recordings (human_assembly: RealSense + OpenPose, 2 subjects).

Position-only inputs (the recordings have no hand orientation). Trains on subject Human1 and
tests on subject Human2 (an unseen person, other sessions), for both arms, and compares with
predicting the training mean; then checks how a model trained on the synthetic default data
transfers to these real recordings. Run: ``python examples/fit_human_assembly.py [--data DIR]``
(``--epochs N`` overrides every model's default ``max_epochs``; ``--quick``, a check that it
runs in about 10 s, trains 2 epochs).
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np
import torch

from humanlike.datasets import DroppedRowsWarning, load_demonstrations
from humanlike.learning import fit_swivel
from humanlike.swivel import angle_rmse

DEFAULT = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "human_assembly"


def evaluate(model, demos) -> float:
    y = np.concatenate([d.psi() for d in demos])
    p = np.concatenate([model.predict_demo(d) for d in demos])
    return angle_rmse(p, y)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT)
    ap.add_argument("--epochs", type=int, default=None, help="max_epochs of every model")
    ap.add_argument("--quick", action="store_true", help="small setting: 2 epochs per model")
    args = ap.parse_args()
    if args.quick and args.epochs is None:
        args.epochs = 2
    if args.epochs is not None and args.epochs < 1:
        ap.error(f"--epochs: expected a positive number of epochs, got {args.epochs}")
    if not args.data.is_dir():
        raise SystemExit(f"human_assembly recordings not found at {args.data}")
    torch.set_num_threads(1)
    warnings.simplefilter("ignore", UserWarning)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", DroppedRowsWarning)
        demos = load_demonstrations(args.data, side="right") + load_demonstrations(
            args.data, side="left"
        )
    for w in caught:
        print("note:", str(w.message)[:160])
    train = [d for d in demos if d.subject == "Human1"]
    test = [d for d in demos if d.subject == "Human2"]
    print(
        f"{len(demos)} arm recordings ({sum(map(len, demos))} samples): train on Human1 "
        f"({len(train)}), test on Human2 ({len(test)})"
    )
    extra = {} if args.epochs is None else {"max_epochs": args.epochs}
    y_tr = np.concatenate([d.target_psi() for d in train])
    mean = float(np.arctan2(np.sin(y_tr).mean(), np.cos(y_tr).mean()))
    y_te = np.concatenate([d.target_psi() for d in test])
    print(f"  training mean          RMSE {angle_rmse(np.full_like(y_te, mean), y_te):.4f} rad")
    for kind in ("dcnn", "ffnn", "cfnn"):
        m = fit_swivel(train, kind, **extra)
        print(
            f"  {kind:<6} ({m.n_params:>3} params) RMSE {evaluate(m, test):.4f} rad "
            f"(train {evaluate(m, train):.4f})"
        )
    # synthetic -> real: position-only DCNN fitted on the embedded synthetic data
    syn = fit_swivel(None, "dcnn", use_orientation=False, **extra)
    print(
        f"  DCNN fitted on synthetic data only, on all real recordings: RMSE "
        f"{evaluate(syn, demos):.4f} rad (the camera's true vertical is unknown: see "
        "read_human_assembly)"
    )


if __name__ == "__main__":
    main()
