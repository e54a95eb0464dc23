"""The comfort prior on real people: leave-one-subject-out and leave-one-task-out on ue_adl.

Run: ``python examples/prior_ue_adl.py [--data ../shared/data/ue_adl] [--split subject task]
[--side both] [--jobs 2] [--out prior_ue_adl.json]``; ``--quick`` (a check that it runs, about
20 s, numbers not worth quoting) uses the right arm, 3 subject folds and small fits.

For every fold of :func:`humanlike.datasets.group_folds` (by subject: 12 folds, a held-out
subject's two arms both held out; by task: 4 folds) the prior is fitted on the training
recordings, starting from the hand-chosen weights (``ComfortPrior.hand_chosen()``: no weight
of the start comes from ue_adl), with ``ComfortPrior.fit``'s defaults (at most 4000
well-conditioned frames, Nelder-Mead from 2 starts). It is scored on every well-conditioned
frame of the held-out recordings against the circular mean of the training recordings'
well-conditioned psi (right-arm convention, left arms mirrored), the floor any model must beat.
RMSE [rad], wrap-aware: per held-out group, pooled over all held-out frames, and per side.
Prints Markdown tables, then the results as one JSON line (also written to ``--out``).

``--calibrate`` fits the prior on every recording instead (same start and settings) and prints
the weights as the constants of the synthetic generator (``SubjectParams``' defaults), with the
in-sample RMSE (and that of the hand-chosen start) and the spread of the offset between
people: the standard deviation over subject x side of the circular mean of the residual (the
generator's ``random_subject`` draws ``psi_offset`` with it), and how often the arm model's joint
limits move the elbow of the default synthetic data away from the law.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from humanlike.datasets import (
    Demonstration,
    default_demonstrations,
    group_folds,
    load_demonstrations,
)
from humanlike.datasets.prior import WEIGHT_NAMES, ComfortPrior

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data" / "ue_adl"

_DEMOS: list[Demonstration] = []


def _wrap(a: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - a, 2 * np.pi)


def _circ_mean(a: np.ndarray) -> float:
    return math.atan2(float(np.mean(np.sin(a))), float(np.mean(np.cos(a))))


def _run_fold(job: tuple[str, list[int], list[int], dict[str, Any]]) -> dict[str, Any]:
    name, train, test, fit_kw = job
    demos = _DEMOS
    t0 = time.perf_counter()
    prior = ComfortPrior.hand_chosen().fit([demos[i] for i in train], **fit_kw)
    fit_s = time.perf_counter() - t0
    ytr = np.concatenate([demos[i].target_psi()[demos[i].well_conditioned()] for i in train])
    c = _circ_mean(ytr)
    sums: dict[str, dict[str, list[float]]] = {}
    for i in test:
        d = demos[i]
        m = d.well_conditioned()
        y = d.target_psi()[m]
        sign = -1.0 if d.side == "left" else 1.0
        pred = {"prior": sign * prior.predict_demo(d)[m], "mean": np.full(len(y), c)}
        for method, p in pred.items():
            e = _wrap(p - y)
            for key in ("all", d.side):
                acc = sums.setdefault(method, {}).setdefault(key, [0.0, 0.0])
                acc[0] += float(np.sum(e * e))
                acc[1] += float(e.size)
    return {
        "fold": name,
        "weights": prior.weights(),
        "fit_info": prior.fit_info,
        "fit_s": fit_s,
        "train_mean": c,
        "sums": sums,
    }


def _rmse(acc: list[float]) -> float:
    return math.sqrt(acc[0] / acc[1]) if acc[1] else float("nan")


def evaluate(by: str, k: int | None, fit_kw: dict[str, Any], jobs: int) -> dict[str, Any]:
    folds = group_folds(_DEMOS, by, k)
    work = [(f.name, f.train, f.test, fit_kw) for f in folds]
    if jobs > 1:
        with mp.get_context("fork").Pool(jobs) as pool:
            rows = pool.map(_run_fold, work, chunksize=1)
    else:
        rows = [_run_fold(w) for w in work]
    out: dict[str, Any] = {"split": by, "folds": {}, "pooled": {}}
    total: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        entry = {
            m: {s: {"rmse": _rmse(a), "n": int(a[1])} for s, a in v.items()}
            for m, v in r["sums"].items()
        }
        out["folds"][r["fold"]] = {
            **entry,
            "weights": r["weights"],
            "train_mean": r["train_mean"],
            "fit_s": r["fit_s"],
            "rmse_train": r["fit_info"]["rmse_train"],
        }
        for m, v in r["sums"].items():
            for s, a in v.items():
                t = total.setdefault(m, {}).setdefault(s, [0.0, 0.0])
                t[0] += a[0]
                t[1] += a[1]
    for m, v in total.items():
        out["pooled"][m] = {s: {"rmse": _rmse(a), "n": int(a[1])} for s, a in v.items()}
    for m in total:
        out["pooled"][m]["group_mean"] = float(
            np.mean([out["folds"][f][m]["all"]["rmse"] for f in out["folds"]])
        )
    prior_g = [out["folds"][f]["prior"]["all"]["rmse"] for f in out["folds"]]
    mean_g = [out["folds"][f]["mean"]["all"]["rmse"] for f in out["folds"]]
    out["prior_beats_mean_in"] = int(sum(p < m for p, m in zip(prior_g, mean_g, strict=True)))
    out["n_folds"] = len(rows)
    w = np.array([[out["folds"][f]["weights"][n] for n in WEIGHT_NAMES] for f in out["folds"]])
    out["weights_median_min_max"] = {
        n: [float(np.median(w[:, j])), float(w[:, j].min()), float(w[:, j].max())]
        for j, n in enumerate(WEIGHT_NAMES)
    }
    return out


def print_tables(res: dict[str, Any]) -> None:
    by = res["split"]
    print(f"\n### leave-one-{by}-out ({res['n_folds']} folds)\n")
    sides = [s for s in ("right", "left") if s in res["pooled"]["prior"]]
    head = "".join(f" mean / prior ({s}) |" for s in sides)
    print(f"| held-out {by} | frames | training mean | prior | prior vs mean |{head}")
    print("|---|---|---|---|---|" + "---|" * len(sides))
    for f, v in res["folds"].items():
        m, p = v["mean"]["all"]["rmse"], v["prior"]["all"]["rmse"]
        cols = "".join(
            f" {v['mean'][s]['rmse']:.4f} / {v['prior'][s]['rmse']:.4f} |"
            if s in v["prior"]
            else " - |"
            for s in sides
        )
        print(
            f"| {f} | {v['prior']['all']['n']} | {m:.4f} | {p:.4f} | {100 * (p / m - 1):+.0f} % |"
            + cols
        )
    for s in ("all", "right", "left"):
        if s not in res["pooled"]["prior"]:
            continue
        m, p = res["pooled"]["mean"][s]["rmse"], res["pooled"]["prior"][s]["rmse"]
        print(
            f"| pooled ({s}) | {res['pooled']['prior'][s]['n']} | {m:.4f} | {p:.4f} | "
            f"{100 * (p / m - 1):+.0f} % |" + " |" * len(sides)
        )
    m, p = res["pooled"]["mean"]["group_mean"], res["pooled"]["prior"]["group_mean"]
    print(
        f"| mean over {by}s | | {m:.4f} | {p:.4f} | {100 * (p / m - 1):+.0f} % |"
        + " |" * len(sides)
    )
    print(
        f"\nprior below the training mean in {res['prior_beats_mean_in']} of {res['n_folds']} "
        "held-out groups"
    )
    print(
        "fitted weights over folds, median [min, max]: "
        + "; ".join(
            f"{n} {v[0]:.3g} [{v[1]:.3g}, {v[2]:.3g}]"
            for n, v in res["weights_median_min_max"].items()
        )
    )


def calibrate(fit_kw: dict[str, Any]) -> dict[str, Any]:
    t = time.perf_counter()
    prior = ComfortPrior.hand_chosen().fit(_DEMOS, **fit_kw)
    fit_s = time.perf_counter() - t
    res: dict[str, list[float]] = {}
    sq, n = 0.0, 0
    for d in _DEMOS:
        m = d.well_conditioned()
        r = _wrap(d.psi()[m] - prior.predict_demo(d)[m])
        sq += float(np.sum(r * r))
        n += int(m.sum())
        if d.side == "left":
            r = -r  # right-arm convention: the offset adds to the mirrored psi
        res.setdefault(f"{d.subject} {d.side}", []).extend(r.tolist())
    offsets = np.array([_circ_mean(np.array(v)) for v in res.values()])
    out = {
        "weights": prior.weights(),
        "fit_info": prior.fit_info,
        "fit_s": fit_s,
        "rmse_in_sample": math.sqrt(sq / n),
        "n_scored": n,
        "offset_sd_between_subject_sides": float(np.std(offsets)),
        "n_subject_sides": len(offsets),
        "rmse_hand_chosen": ComfortPrior.hand_chosen().rmse(_DEMOS),
    }
    syn = default_demonstrations(0)  # the generator with its current (calibrated) defaults
    knots = sum(d.meta["ik_knots"] for d in syn)
    out["synthetic_ik_corrected"] = sum(d.meta["ik_corrected"] for d in syn) / knots
    out["synthetic_ik_infeasible"] = sum(d.meta["ik_infeasible"] for d in syn) / knots
    print("\n### calibration on every recording\n")
    for k, v in prior.weights().items():
        print(f"    {k}: float = {v:.6g}")
    print(
        f"in-sample RMSE {out['rmse_in_sample']:.4f} rad on {n} well-conditioned frames; "
        f"offset sd between {len(offsets)} subject x side: "
        f"{out['offset_sd_between_subject_sides']:.4f} rad; fit {fit_s:.0f} s; the hand-chosen "
        f"weights (the start): {out['rmse_hand_chosen']:.4f} rad"
    )
    print(
        f"default synthetic data (seed 0, the generator's current defaults): IK knots moved to a "
        f"feasible angle {100 * out['synthetic_ik_corrected']:.0f} %, left infeasible "
        f"{100 * out['synthetic_ik_infeasible']:.0f} %"
    )
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(DEFAULT_DATA), help="the ue_adl folder")
    ap.add_argument("--split", nargs="+", default=["subject", "task"], choices=["subject", "task"])
    ap.add_argument("--side", default="both", choices=["both", "right", "left"])
    ap.add_argument("--jobs", type=int, default=1, help="folds fitted in parallel (processes)")
    ap.add_argument("--out", default=None, help="write the results as JSON here")
    ap.add_argument("--quick", action="store_true", help="right arm, 3 subject folds, small fits")
    ap.add_argument(
        "--calibrate", action="store_true", help="fit on every recording: the generator's weights"
    )
    args = ap.parse_args()
    if args.jobs < 1:
        ap.error(f"--jobs: expected a positive number of processes, got {args.jobs}")
    data = Path(args.data)
    if not data.is_dir():
        raise SystemExit(f"no ue_adl recordings at {data} (pass --data)")
    sub = {"both": "", "right": "right", "left": "left"}["right" if args.quick else args.side]
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _DEMOS.extend(load_demonstrations(data / sub if sub else data))
    print(f"{len(_DEMOS)} recordings from {data / sub} in {time.perf_counter() - t0:.1f} s")
    fit_kw: dict[str, Any] = {}
    k: int | None = None
    splits = args.split
    if args.quick:
        fit_kw = {"max_frames": 500, "maxiter": 60, "n_random_starts": 0}
        k, splits = 3, ["subject"]
    results: dict[str, Any] = {"data": str(data / sub), "fit": fit_kw or "defaults"}
    if args.calibrate:
        results["calibration"] = calibrate(fit_kw)
        if args.out:
            Path(args.out).write_text(json.dumps(results, indent=1) + "\n")
        cal = results["calibration"]
        print(json.dumps({"rmse_in_sample": cal["rmse_in_sample"], **cal["weights"]}))
        return
    for by in splits:
        t = time.perf_counter()
        res = evaluate(by, k, fit_kw, args.jobs)
        res["wall_s"] = time.perf_counter() - t
        print_tables(res)
        print(f"wall {res['wall_s']:.0f} s")
        results[by] = res
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1) + "\n")
    summary = {
        f"{by}_{m}_pooled": results[by]["pooled"][m]["all"]["rmse"]
        for by in splits
        for m in ("mean", "prior")
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
