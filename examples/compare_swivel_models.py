"""Compare DCNN, FFNN, CFNN and LSTM on the embedded synthetic data; writes a report folder.

Run: ``python examples/compare_swivel_models.py`` (quick, about a minute) or with ``--full``
(5 folds x 10 runs, a few minutes on 2 cores). Same as ``humanlike compare [--quick] --out DIR``.
"""

from __future__ import annotations

import argparse

from humanlike.learning import run_comparison


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the full 5 folds x 10 runs comparison")
    ap.add_argument("--out", default="swivel_report", help="output folder")
    ap.add_argument("--data", default=None, help="recording file/folder (default: synthetic)")
    args = ap.parse_args()
    res = run_comparison(data=args.data, quick=not args.full, runs=10, out_dir=args.out)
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
