"""Train the human swivel model that ships with humanlike, and write its model card.

The recipe: a DCNN ensemble (5 members, seeds 0-4, standard deviation calibrated out of fold
by subject) with the library's defaults, on all of ue_adl (12 adults x 4 daily activities x
both arms, left arms mirrored; ``../shared/data/ue_adl``, MIT). The card quotes the held-out
numbers of the same recipe from a leave-one-subject-out comparison with five seeds per fold,
scored one network at a time and as the five-member ensemble that ships (default
``docs/swivel_report/people_seeds/results.json``, produced by the command in
docs/learning.md), and keeps the recordings' licence notice.

    python examples/ship_human_model.py                      # writes humanlike/learning/shipped/
    python examples/ship_human_model.py --quick   # 2 members on 3 recordings, in a temp folder

The full run took 249 s on the 2-core development machine (its card says so), ``--quick`` 39 s
of wall time at load 4.4. Without the recordings it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch

from humanlike.learning import fit_swivel
from humanlike.learning.card import write_model_card

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "ue_adl"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument(
        "--out",
        default=None,
        help="output folder (default: humanlike/learning/shipped/; with --quick a temporary one)",
    )
    ap.add_argument(
        "--results", default=str(ROOT / "docs" / "swivel_report" / "people_seeds" / "results.json")
    )
    ap.add_argument("--quick", action="store_true", help="2 members on 3 recordings (a check)")
    args = ap.parse_args()
    if not DATA.is_dir():
        raise SystemExit(f"needs the ue_adl recordings at {DATA}")
    torch.set_num_threads(1)  # small batches: one thread is faster than two
    data = sorted(DATA.glob("right/ADL00[1-3]_DR1_R.csv")) if args.quick else [DATA]
    t0 = time.perf_counter()
    model = fit_swivel(
        data,
        "dcnn",
        side=None,
        ensemble=2 if args.quick else 5,
        calibration_folds=2 if args.quick else 5,
    )
    if args.out is None:  # a quick check must never overwrite the shipped model
        out = (
            Path(tempfile.mkdtemp()) if args.quick else ROOT / "humanlike" / "learning" / "shipped"
        )
    else:
        out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    path = model.save(out / "human.safetensors")
    # the held-out numbers are of the shipped recipe (5 members on all of ue_adl): a --quick
    # model (2 members, 3 recordings) is another recipe, and its card carries none
    evaluation = (
        json.loads(Path(args.results).read_text())
        if not args.quick and Path(args.results).is_file()
        else None
    )
    held_out = (
        "The held-out table above is the same recipe, five networks per fold with seeds "
        "0-4 like the ensemble's members (`humanlike compare --data ../shared/data/ue_adl "
        "--side both --split subject --models dcnn --runs 5`): the ensemble row scores "
        "their circular mean, the one-network row the mean of the five networks' RMSEs; "
        "the per-subject numbers are the ensemble's."
        if evaluation is not None
        else "No held-out evaluation is attached (--quick, or no --results file)."
    )
    card = write_model_card(
        model,
        out / "human.md",
        data=[Path("../shared/data/ue_adl")] if not args.quick else data,
        evaluation=evaluation,
        title='humanlike\'s human swivel model (load_swivel("human"))',
        notes=[
            f"Made by `python examples/ship_human_model.py{' --quick' if args.quick else ''}` "
            f"({time.perf_counter() - t0:.0f} s on the 2-core development machine). " + held_out,
            "Inputs: the wrist position (scaled to a reference arm) and hand orientation in the "
            "shoulder frame (x forward, y left, z up), right arm; a left arm is mirrored. Output: "
            "the swivel angle psi [rad] with gravity down as reference, and with "
            "`return_std=True` a calibrated standard deviation [rad].",
            "Limits: trained on four daily activities of 12 healthy adults; on other kinds of "
            "motion (for example cmu_mocap climbing or walking) it is not better than a "
            "constant. A person's own offset dominates its error on a new person: adapt it "
            "with `SwivelModel.adapt` (or `humanlike fit --init human --data NEW`).",
        ],
    )
    print(f"{model!r}: {model.train_info_.get('n_train')} frames -> {path}, card {card}")


if __name__ == "__main__":
    main()
