"""Does the CNN-LSTM gain from choosing its epochs on the training data (early stopping)?

On the two honest splits of ``humanlike eeg compare`` (``--split leave_one_run_out`` or
``grouped_by_trial``, the same folds), each outer fold's training data choose the number of
epochs alone, by an inner split of the same kind: leave one training run out (train on one
training run, validate on the other, both ways), or 2 folds over the training trials. The
network's cross entropy on the inner validation part is recorded after every epoch (up to
``--max-epochs``); the epoch count with the lowest mean is kept, and the network is trained
on all the fold's training data for that many epochs and tested on the fold's test part,
beside the paper's fixed 20 epochs and the tangent space on the same folds. The test part
chooses nothing. Prints one row per outer fold and the pooled window and trial accuracies::

    python examples/eeg_inner_epochs.py --data ../shared/data/eegmmidb --split leave_one_run_out

``--quick`` (4 epochs at most, 2 fixed) is a check that it runs: 47 s of wall time at load 4.4
on the shared 2-core machine. Without the data it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"


def main() -> None:
    """Parse the options, run the three folds, print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DATA)
    ap.add_argument("--network", default="cnn_lstm", choices=("cnn_lstm", "eegnet"))
    ap.add_argument("--max-epochs", type=int, default=60)
    ap.add_argument("--epochs", type=int, default=20, help="The fixed count to compare with.")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument(
        "--split", default="leave_one_run_out", choices=("leave_one_run_out", "grouped_by_trial")
    )
    ap.add_argument("--out", type=Path, default=None, help="Write the rows here (JSON).")
    ap.add_argument("--quick", action="store_true", help="4 epochs at most, 2 fixed (a check).")
    a = ap.parse_args()
    if a.quick:
        a.max_epochs, a.epochs = 4, 2
    if a.max_epochs < 1 or a.epochs < 1:
        ap.error(f"--max-epochs, --epochs: expected counts >= 1, got {a.max_epochs}, {a.epochs}")
    if a.seed < 0:  # refused by make_decoder only after the recordings were read
        ap.error(f"--seed: expected an integer >= 0, got {a.seed}")
    if not (a.data / "S001").exists():
        raise SystemExit(f"no EEGMMIDB folder at {a.data} (the PhysioNet layout S###/S###R##.edf)")
    from threadpoolctl import threadpool_limits

    from humanlike.eeg import IMAGINED_LEFT_RIGHT, cut_windows, load_runs
    from humanlike.eeg.decoders import make_decoder
    from humanlike.eeg.decoders.torch_decoder import TorchDecoder, TrainConfig
    from humanlike.eeg.metrics import trial_probabilities
    from humanlike.eeg.splits import grouped_by_trial, make_split

    runs = load_runs(a.data, None, list(IMAGINED_LEFT_RIGHT))
    runs = [r for r in runs if r.subject == runs[0].subject]
    w = cut_windows(runs)
    load = os.getloadavg()
    rows = []

    def inner_folds(train: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        if a.split == "leave_one_run_out":
            rr = sorted(set(w.run[train].tolist()))
            return [(train[w.run[train] != k], train[w.run[train] == k]) for k in rr]
        f = grouped_by_trial(w.trial[train], w.y[train], 2, a.seed)
        return [(train[x.train], train[x.test]) for x in f]

    n = len(w.y)
    p = {k: np.full(n, np.nan) for k in ("fixed", "chosen", "tangent_space")}
    with threadpool_limits(1):
        for fold in make_split(a.split, w, 5, a.seed):
            curves = []
            for tr, va in inner_folds(fold.train):
                dec = TorchDecoder(a.network, TrainConfig(epochs=a.max_epochs, seed=a.seed))
                dec.fit_tracked(w.X[tr], w.y[tr], w.X[va], w.y[va])
                curves.append(dec.val_history_)
            mean = np.mean(curves, axis=0)
            best = int(np.argmin(mean)) + 1
            row: dict = {
                "fold": fold.name,
                "chosen_epochs": best,
                "fixed_epochs": a.epochs,
                "inner_val_loss_at_fixed": float(mean[a.epochs - 1])
                if mean.size >= a.epochs
                else None,
                "inner_val_loss_at_chosen": float(mean[best - 1]),
                "inner_val_loss": mean.tolist(),
            }
            decs = {
                "fixed": TorchDecoder(a.network, TrainConfig(epochs=a.epochs, seed=a.seed)),
                "chosen": TorchDecoder(a.network, TrainConfig(epochs=best, seed=a.seed)),
                "tangent_space": make_decoder("tangent_space"),
            }
            for label, dec in decs.items():
                dec.fit(w.X[fold.train], w.y[fold.train])
                p[label][fold.test] = dec.predict_proba(w.X[fold.test])[:, 1]
                row[f"window_accuracy_{label}"] = float(
                    np.mean((p[label][fold.test] >= 0.5) == w.y[fold.test])
                )
            rows.append(row)
    print(
        f"{a.network}, {a.split}, epochs chosen on each fold's training data (1..{a.max_epochs}, "
        f"seed {a.seed}, load {load[0]:.1f})"
    )
    print(
        f"| fold | chosen epochs | inner val. loss at {a.epochs} / chosen | window acc. "
        f"{a.epochs} ep. | window acc. chosen | tangent space |"
    )
    print("|---|---|---|---|---|---|")

    def f(v):
        return "-" if v is None else f"{v:.3f}"

    for x in rows:
        print(
            f"| {x['fold']} | {x['chosen_epochs']} | {f(x['inner_val_loss_at_fixed'])} / "
            f"{x['inner_val_loss_at_chosen']:.3f} | {x['window_accuracy_fixed']:.3f} | "
            f"{x['window_accuracy_chosen']:.3f} | {x['window_accuracy_tangent_space']:.3f} |"
        )
    pooled = {}
    for label, q in p.items():
        ty, tp, _ = trial_probabilities(w.y, q, w.trial)
        pooled[label] = (float(np.mean((q >= 0.5) == w.y)), float(np.mean((tp >= 0.5) == ty)))
        epochs = str(a.epochs) if label == "fixed" else label
        name = f"{a.network}, {epochs} epochs" if label != "tangent_space" else label
        print(
            f"pooled {name}: window accuracy {pooled[label][0]:.3f}, trial {pooled[label][1]:.3f}"
        )
    rows.append({"pooled": pooled})
    if a.out is not None:
        a.out.write_text(json.dumps(rows, indent=1) + "\n")


if __name__ == "__main__":
    main()
