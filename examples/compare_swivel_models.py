"""Compare DCNN, FFNN, CFNN and LSTM on the embedded synthetic data; writes a report folder.

Run: ``python examples/compare_swivel_models.py`` (the quick comparison: four models, 5 folds,
few epochs, 1 run; about a minute on 2 cores), with ``--full`` (5 folds x 10 runs, a few minutes)
or with ``--quick`` (a check that it runs: DCNN and FFNN only, 2 folds, about 20 s). The default
and ``--full`` are ``humanlike compare [--quick] --out DIR``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from humanlike.exceptions import HumanlikeError
from humanlike.learning import MODEL_KINDS, run_comparison


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the full 5 folds x 10 runs comparison")
    ap.add_argument("--out", default="swivel_report", help="output folder")
    ap.add_argument("--data", default=None, help="recording file/folder (default: synthetic)")
    ap.add_argument(
        "--quick", action="store_true", help="smallest setting: DCNN and FFNN, 2 folds, few epochs"
    )
    args = ap.parse_args()
    if args.quick and args.full:
        ap.error("--quick and --full exclude each other")
    if args.data is not None and not Path(args.data).exists():
        ap.error(f"--data: expected a recording file or folder, got {args.data!r} (missing)")
    try:
        res = run_comparison(
            data=args.data,
            models=("dcnn", "ffnn") if args.quick else MODEL_KINDS,
            folds=2 if args.quick else None,
            quick=not args.full,
            runs=10,
            out_dir=args.out,
        )
    except HumanlikeError as exc:  # an unwritable --out, recordings it cannot read
        ap.error(" ".join(str(exc).split()))
    print(f"{'model':<8}{'RMSE [rad]':>20}{'predict [us]':>15}{'total [s]':>11}")
    for m in res["models"]:
        r = res[m]
        print(
            f"{m:<8}{r['rmse_mean']:>11.4f} +- {r['rmse_std']:.4f}"
            f"{r['predict_us_mean']:>15.1f}{r['total_s_mean']:>11.2f}"
        )
    print(f"{'mean':<8}{res['baseline_mean']['rmse_mean']:>11.4f}  (predicting the training mean)")
    print(f"report: {args.out}/report.md")


if __name__ == "__main__":
    main()
