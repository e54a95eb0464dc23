"""Choose the swivel models' defaults on real people: a grid of settings, leave-one-subject-out.

Runs :func:`humanlike.run_comparison`-style comparisons (``humanlike.learning.run_comparison``)
on the ue_adl recordings (12 people x 4 daily tasks x both arms, ``../shared/data/ue_adl``; left
arms mirrored), one per setting, and prints one table row per setting: the pooled RMSE over the
well-conditioned held-out frames with its 95 % interval over people, and the training-mean floor
of the same folds. docs/learning.md ("Defaults, chosen on real people") quotes its output.

    python examples/select_swivel_defaults.py                 # the full grid: 14 comparisons
    python examples/select_swivel_defaults.py --quick         # 2 settings, 3 folds, 1 task
    python examples/select_swivel_defaults.py --split task    # leave-one-task-out instead
    python examples/select_swivel_defaults.py --runs 5 --only "dcnn sincos 15 ep 5 Hz"
                                                   # five seeds per fold, and their ensemble

With ``--runs`` above 1 a row's RMSE is the mean over the seeds of one network's pooled RMSE,
and the extra column is the same seeds scored as one ensemble. ``--only`` keeps every setting
whose label contains the text (``"dcnn sincos 15 ep 5 Hz"``: four of them).

How long: each row's wall time is printed; docs/learning.md gives 42-399 s per comparison of
the full grid on the shared 2-core machine. ``--quick`` took 2 min of wall time at load 5.5.
Without the recordings it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from humanlike.learning import run_comparison

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"

# (label, model, config overrides, position only); the rows without the residual base ran before
# it existed (base "none" then was the only choice)
GRID = [
    (
        "dcnn sincos 15 ep 5 Hz residual on the prior",
        "dcnn",
        {"base": "prior", "head": "sincos", "max_epochs": 15, "train_rate_hz": 5},
        0,
    ),
    (
        "ffnn sincos 10 ep 5 Hz residual on the prior",
        "ffnn",
        {"base": "prior", "head": "sincos", "max_epochs": 10, "train_rate_hz": 5},
        0,
    ),
    (
        "dcnn angle 15 ep 5 Hz",
        "dcnn",
        {"base": "none", "head": "angle", "max_epochs": 15, "train_rate_hz": 5},
        0,
    ),
    (
        "dcnn sincos 15 ep 5 Hz",
        "dcnn",
        {"base": "none", "head": "sincos", "max_epochs": 15, "train_rate_hz": 5},
        0,
    ),
    (
        "dcnn sincos 5 ep 5 Hz",
        "dcnn",
        {"base": "none", "head": "sincos", "max_epochs": 5, "train_rate_hz": 5},
        0,
    ),
    (
        "dcnn sincos 45 ep 5 Hz",
        "dcnn",
        {"base": "none", "head": "sincos", "max_epochs": 45, "train_rate_hz": 5},
        0,
    ),
    (
        "dcnn sincos 3 ep 25 Hz",
        "dcnn",
        {"base": "none", "head": "sincos", "max_epochs": 3, "train_rate_hz": 25},
        0,
    ),
    (
        "dcnn sincos 15 ep 5 Hz no clip",
        "dcnn",
        {
            "base": "none",
            "head": "sincos",
            "max_epochs": 15,
            "train_rate_hz": 5,
            "clip_inputs": False,
        },
        0,
    ),
    (
        "dcnn sincos 15 ep 5 Hz pos3",
        "dcnn",
        {"base": "none", "head": "sincos", "max_epochs": 15, "train_rate_hz": 5},
        1,
    ),
    (
        "ffnn angle 10 ep 5 Hz",
        "ffnn",
        {"base": "none", "head": "angle", "max_epochs": 10, "train_rate_hz": 5},
        0,
    ),
    (
        "ffnn sincos 10 ep 5 Hz",
        "ffnn",
        {"base": "none", "head": "sincos", "max_epochs": 10, "train_rate_hz": 5},
        0,
    ),
    (
        "ffnn sincos 30 ep 5 Hz",
        "ffnn",
        {"base": "none", "head": "sincos", "max_epochs": 30, "train_rate_hz": 5},
        0,
    ),
    (
        "cfnn sincos 10 ep 5 Hz",
        "cfnn",
        {"base": "none", "head": "sincos", "max_epochs": 10, "train_rate_hz": 5},
        0,
    ),
    (
        "lstm sincos 6 ep 5 Hz",
        "lstm",
        {"base": "none", "head": "sincos", "max_epochs": 6, "train_rate_hz": 5},
        0,
    ),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="2 settings, 3 folds, drinking only")
    ap.add_argument("--split", default="subject", choices=["subject", "task"])
    ap.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    ap.add_argument("--only", default=None, help="run only settings whose label contains this")
    ap.add_argument("--json", default=None, help="also write the rows to this JSON file")
    ap.add_argument("--runs", type=int, default=1, help="seeds per fold (default 1)")
    args = ap.parse_args()
    if args.runs < 1 or (args.jobs is not None and args.jobs < 1):
        ap.error(f"--runs and --jobs: expected positive integers, got {args.runs}, {args.jobs}")
    if not DATA.is_dir():
        raise SystemExit(f"needs the ue_adl recordings at {DATA}")
    grid = GRID[:2] if args.quick else GRID
    if args.only:
        grid = [g for g in grid if args.only in g[0]]
        if not grid:
            labels = "; ".join(g[0] for g in (GRID[:2] if args.quick else GRID))
            ap.error(f"--only: expected part of a setting's label ({labels}), got {args.only!r}")
    if args.quick:
        data = sorted(DATA.glob("*/ADL00[1-3]_D*.csv"))
        folds = 3 if args.split == "subject" else None
    else:
        data, folds = [DATA], None
    rows = []
    ens_head = f" ensemble of {args.runs} |" if args.runs > 1 else ""
    print(
        f"| setting | RMSE [rad] | 95 % interval | training mean | vs mean |{ens_head} wall [s] |"
    )
    print("|---|---|---|---|---|" + ("---|" if args.runs > 1 else "") + "---|")
    for label, model, cfg, pos3 in grid:
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:
            res = run_comparison(
                data,
                models=[model],
                runs=args.runs,
                folds=folds,
                out_dir=tmp,
                n_jobs=args.jobs,
                progress=False,
                side=None,
                config=cfg,
                use_orientation=False if pos3 else None,
                split=args.split,
                plots=False,
            )
        r, b = res[model], res["baseline_mean"]
        wall = time.perf_counter() - t0
        lo, hi = r["rmse_ci95"]
        rel = 100 * (r["rmse_pooled"] / b["rmse_pooled"] - 1)
        rows.append(
            {
                "setting": label,
                **{k: r[k] for k in ("rmse_pooled", "rmse_ci95")},
                "baseline_mean": b["rmse_pooled"],
                "wall_s": wall,
                "groups": {g: v["rmse"] for g, v in r["groups"].items()},
                "runs": args.runs,
                "ensemble": r.get("ensemble", {}).get("rmse_pooled"),
            }
        )
        ens = f" {r['ensemble']['rmse_pooled']:.4f} |" if "ensemble" in r else ""
        print(
            f"| {label} | {r['rmse_pooled']:.4f} | {lo:.4f} - {hi:.4f} | "
            f"{b['rmse_pooled']:.4f} | {rel:+.0f} % |{ens} {wall:.0f} |",
            flush=True,
        )
    print(
        f"baselines of the last run: task mean "
        f"{res.get('baseline_task_mean', {}).get('rmse_pooled', float('nan')):.4f}, "
        f"kNN {res['baseline_knn']['rmse_pooled']:.4f} (pooled RMSE [rad])"
    )
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
