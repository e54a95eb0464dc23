"""Uncertainty and personalisation of the swivel models on real people (ue_adl, by subject).

Run: ``python examples/swivel_people.py [--side right] [--model ffnn] [--head sincos]
[--epochs 10] [--members 5] [--folds 11] [--train-step 20] [--scenario all-tasks] [--quick]``.
Reads ``../shared/data/ue_adl`` (12 subjects x 4 tasks x 5 repetitions per arm) and, for each
held-out subject:

1. trains an ensemble (``--members`` networks, seeds 0..) on the other 11 subjects' recordings
   (well-conditioned frames, every ``--train-step``-th: 5 Hz at the default 20) and calibrates
   its standard deviation out of fold inside them (``--folds`` folds, grouped by subject; the
   default 11 is leave-one-subject-out inside the 11; 4 folds gave a wider std, 75 % of the
   held-out errors within 1 std instead of 68 %);
2. scores it on every well-conditioned frame (100 Hz) of the held-out subject: RMSE [rad] and
   the fraction of errors within 1 and 2 predicted standard deviations (Gaussian: 68 %, 95 %);
3. adapts it (:meth:`humanlike.learning.SwivelModel.adapt`, at most 30 s) on the held-out
   subject's repetition 1 of every task in the order FR, AR, DR, CR (``--scenario all-tasks``,
   about 20 s of motion) or of the two reaches FR, AR only (``--scenario reaches``, about 7 s),
   and scores the ensemble before and after on that subject's *other* recordings (all
   repetitions 2-5, and for ``reaches`` also every repetition of DR and CR).

Prints one row per subject, the pooled RMSE over all scored frames and the mean over subjects,
then a JSON object. ``--quick``: 2 subjects, 2 members, 2 folds, 3 epochs, every 50th frame (a
check that it runs; numbers not worth quoting; 71 s of wall time at load 5.4 on the shared
2-core machine). One torch thread. Without the recordings it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
import time
import warnings
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from humanlike.datasets import Demonstration, load_demonstrations
from humanlike.learning import SwivelModel
from humanlike.learning.ensemble import coverage, out_of_fold, uncertainty_info
from humanlike.learning.training import make_config, train_swivel_model
from humanlike.swivel import angle_diff

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
ORDER = ("forward_reach", "reach_across", "drinking", "combing_hair")
SCENARIOS = {"all-tasks": ORDER, "reaches": ORDER[:2]}
# adaptation variants compared (the first is SwivelModel.adapt's default)
VARIANTS: dict[str, dict[str, Any]] = {
    "offset+finetune": {"method": "offset+finetune", "epochs": 10, "lr": 3e-4},
    "finetune": {"method": "finetune", "epochs": 10, "lr": 3e-4},
    "offset": {"method": "offset"},
    "finetune-last": {"method": "finetune", "layers": "last", "epochs": 30, "lr": 1e-3},
    "finetune-30": {"method": "finetune", "epochs": 30, "lr": 1e-3},
}
CALIBRATIONS = ("coverage", "ml")  # methods of humanlike.learning.ensemble.fit_calibration
RECALIBRATIONS = ("halves", "recording")  # SwivelModel.adapt(recalibrate=...)


def load(side: str) -> list[Demonstration]:
    """The ue_adl recordings of one side (``both``: left mirrored into the same set)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sides = ("right", "left") if side == "both" else (side,)
        return [d for s in sides for d in load_demonstrations(DATA / s, side=s)]


def training_view(d: Demonstration, step: int) -> Demonstration | None:
    """The well-conditioned frames of d, every step-th (None when fewer than 2)."""
    idx = np.flatnonzero(d.well_conditioned())[::step]
    return d.select(idx) if idx.size >= 2 else None


def score(model, demos: list[Demonstration]) -> tuple[np.ndarray, np.ndarray]:
    """Errors [rad] and predicted std [rad] on every well-conditioned frame of demos."""
    es, ss = [], []
    for d in demos:
        wc = d.well_conditioned()
        psi, sd = model.predict_demo(d, return_std=True)
        es.append(np.asarray(angle_diff(psi[wc], d.psi()[wc])))
        ss.append(sd[wc])
    return np.concatenate(es), np.concatenate(ss)


def rmse(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(e**2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--side", default="right", choices=("right", "left", "both"))
    ap.add_argument("--model", default="ffnn", help="dcnn, ffnn, cfnn or lstm")
    ap.add_argument("--head", default="sincos", choices=("sincos", "angle"))
    ap.add_argument("--epochs", type=int, default=None, help="training epochs (default 10)")
    ap.add_argument("--members", type=int, default=None, help="ensemble size (default 5)")
    ap.add_argument("--folds", type=int, default=None, help="calibration folds (default 11)")
    ap.add_argument("--train-step", type=int, default=None, help="every n-th frame (default 20)")
    ap.add_argument("--scenario", default="all-tasks", choices=tuple(SCENARIOS))
    ap.add_argument("--seconds", type=float, default=30.0, help="adaptation budget [s]")
    ap.add_argument("--variants", default=",".join(VARIANTS), help="adaptation variants")
    ap.add_argument("--subjects", type=int, default=None, help="first n subjects only")
    ap.add_argument("--out", default=None, help="write the JSON result here too")
    ap.add_argument("--quick", action="store_true", help="2 subjects, tiny models (a smoke run)")
    args = ap.parse_args()
    small = {"epochs": 3, "members": 2, "folds": 2, "train_step": 50, "subjects": 2}
    full = {"epochs": 10, "members": 5, "folds": 11, "train_step": 20, "subjects": None}
    for key, value in full.items():
        if getattr(args, key) is None:
            setattr(args, key, small[key] if args.quick else value)
    for key, least in (("epochs", 1), ("members", 1), ("folds", 2), ("train_step", 1)):
        if getattr(args, key) < least:
            flag = "--" + key.replace("_", "-")
            ap.error(f"{flag}: expected at least {least}, got {getattr(args, key)}")
    if args.subjects is not None and args.subjects < 1:
        ap.error(f"--subjects: expected a positive integer, got {args.subjects}")
    if not args.seconds > 0:
        ap.error(f"--seconds: expected a positive adaptation budget [s], got {args.seconds}")
    variants = [v for v in args.variants.split(",") if v]
    unknown = sorted(set(variants) - set(VARIANTS))
    if unknown:
        raise SystemExit(f"unknown variants {unknown}; expected some of {sorted(VARIANTS)}")
    if not DATA.is_dir():
        raise SystemExit(f"expected the ue_adl recordings at {DATA}, found nothing")
    torch.set_num_threads(1)
    t0 = time.perf_counter()
    demos = load(args.side)
    subjects = sorted({d.subject for d in demos})[: args.subjects]
    cfg = make_config(args.model, head=args.head, max_epochs=args.epochs)
    tasks = SCENARIOS[args.scenario]
    rows = []
    pooled: dict[str, list[np.ndarray]] = {}

    def add(key: str, e: np.ndarray, sd: np.ndarray | None = None) -> None:
        pooled.setdefault(key, []).append(e)
        if sd is not None:
            pooled.setdefault("sd_" + key, []).append(sd)

    main_v = variants[0]
    print(
        f"ue_adl {args.side}, leave-one-subject-out, {args.model} {args.head} {args.epochs} "
        f"epochs, {args.members} members, {args.folds} calibration folds, training frames every "
        f"{args.train_step}th; adaptation: {args.scenario} (repetition 1 of {', '.join(tasks)})"
    )
    for s in subjects:
        tr = [v for d in demos if d.subject != s if (v := training_view(d, args.train_step))]
        mine = [d for d in demos if d.subject == s]
        ad = [d for t in tasks for d in mine if d.task == t and d.repetition == 1]
        test = [d for d in mine if all(d is not a for a in ad)]
        ts = time.perf_counter()

        def train(ds: list[Demonstration], seed: int) -> SwivelModel:
            return train_swivel_model(args.model, ds, replace(cfg, seed=seed), True)

        members = [train(tr, k) for k in range(args.members)]
        e_oof, s_oof, where = out_of_fold(train, tr, args.members, folds=args.folds)
        models = {
            m: SwivelModel.from_members(
                members, uncertainty_info(e_oof, s_oof, method=m, source="out-of-fold", **where)
            )
            for m in CALIBRATIONS
        }
        model = models[CALIBRATIONS[0]]
        t_fit = time.perf_counter() - ts
        row: dict = {"subject": s, "fit_s": t_fit}
        for m, mdl in models.items():
            e_all, s_all = score(mdl, mine)
            row[f"loso_within_1sd_{m}"] = coverage(e_all, s_all, 1)
            row[f"loso_within_2sd_{m}"] = coverage(e_all, s_all, 2)
            unc = mdl.uncertainty_ or {}
            row[f"a_{m}"], row[f"b_{m}"] = unc["a"], unc["b"]
            add(f"loso_{m}", e_all, s_all)
        row["loso_rmse"] = rmse(e_all)
        e_b, s_b = score(model, test)
        row["before"] = rmse(e_b)
        add("before", e_b, s_b)
        for v in variants:
            ts = time.perf_counter()
            adapted = model.adapt(ad, seconds=args.seconds, recalibrate=False, **VARIANTS[v])
            row[f"{v}_s"] = time.perf_counter() - ts
            e_a, s_a = score(adapted, test)
            row[v] = rmse(e_a)
            add(v, e_a, s_a)
            if v == main_v:
                info = adapted.adaptation_ or {}
                row["adapt_seconds"] = info["seconds_used"]
                row["adapt_wc_seconds"] = info["well_conditioned_seconds"]
                row["adapt_recordings"] = info["recordings"]
        for split in RECALIBRATIONS:
            adapted = model.adapt(ad, seconds=args.seconds, recalibrate=split, **VARIANTS[main_v])
            e_a, s_a = score(adapted, test)
            row[f"b_after_{split}"] = (adapted.uncertainty_ or {})["b"]
            add(f"{main_v}_recal_{split}", e_a, s_a)
        rows.append(row)
        c0 = CALIBRATIONS[0]
        print(
            f"{s}: LOSO rmse {row['loso_rmse']:.4f} within 1/2 sd "
            f"{row[f'loso_within_1sd_{c0}']:.2f}/{row[f'loso_within_2sd_{c0}']:.2f} "
            f"(a {row[f'a_{c0}']:.2f}, b {row[f'b_{c0}']:.3f}) | adapt on "
            f"{row['adapt_seconds']:.1f} s ({', '.join(row['adapt_recordings'])}): before "
            f"{row['before']:.4f} | "
            + " ".join(f"{v} {row[v]:.4f}" for v in variants)
            + f" | fit {t_fit:.0f} s, {time.perf_counter() - t0:.0f} s in all",
            flush=True,
        )
    cat = {k: np.concatenate(v) for k, v in pooled.items()}
    out: dict[str, Any] = {
        "side": args.side,
        "model": f"{args.model}_{args.head}_{args.epochs}x{args.members}",
        "scenario": args.scenario,
        "n_subjects": len(rows),
        "loso_rmse_pooled": rmse(cat[f"loso_{CALIBRATIONS[0]}"]),
    }
    n_loso = cat[f"loso_{CALIBRATIONS[0]}"].size
    print(
        f"\nLOSO, every well-conditioned frame of the held-out subject ({n_loso} frames): "
        f"RMSE {out['loso_rmse_pooled']:.4f} rad"
    )
    for m in CALIBRATIONS:
        k = f"loso_{m}"
        out[f"loso_within_1sd_{m}"] = coverage(cat[k], cat["sd_" + k], 1)
        out[f"loso_within_2sd_{m}"] = coverage(cat[k], cat["sd_" + k], 2)
        out[f"loso_median_sd_{m}"] = float(np.median(cat["sd_" + k]))
        print(
            f"  calibration {m:<9}: within 1 sd {out[f'loso_within_1sd_{m}']:.3f}, within 2 sd "
            f"{out[f'loso_within_2sd_{m}']:.3f} (Gaussian 0.683 / 0.954), median sd "
            f"{out[f'loso_median_sd_{m}']:.3f} rad"
        )
    out["before_rmse_pooled"] = rmse(cat["before"])
    out["before_rmse_mean"] = float(np.mean([r["before"] for r in rows]))
    print(f"adaptation test frames {cat['before'].size}; RMSE [rad] pooled, mean over subjects:")
    print(f"  {'before':<18} {out['before_rmse_pooled']:.4f}  {out['before_rmse_mean']:.4f}")
    for v in variants:
        pv, mv = rmse(cat[v]), float(np.mean([r[v] for r in rows]))
        out[f"{v}_rmse_pooled"], out[f"{v}_rmse_mean"] = pv, mv
        out[f"{v}_change_pooled"] = pv / out["before_rmse_pooled"] - 1.0
        print(f"  {v:<18} {pv:.4f}  {mv:.4f}  ({100 * out[f'{v}_change_pooled']:+.0f} %)")
    print(f"std within 1 / 2 sd on the adaptation test frames ({main_v}):")
    cases = [("before", "before adaptation"), (main_v, "adapted, base calibration")] + [
        (f"{main_v}_recal_{sp}", f"adapted, recalibrated ({sp})") for sp in RECALIBRATIONS
    ]
    for key, label in cases:
        c1 = coverage(cat[key], cat["sd_" + key], 1)
        c2 = coverage(cat[key], cat["sd_" + key], 2)
        out[f"{key}_within_1sd"], out[f"{key}_within_2sd"] = c1, c2
        print(f"  {label:<34} {c1:.3f} / {c2:.3f}")
    out["wall_s"] = time.perf_counter() - t0
    if args.out:
        Path(args.out).write_text(json.dumps({"summary": out, "subjects": rows}, indent=1))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
