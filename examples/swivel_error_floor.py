"""Where the held-out error of a swivel model lies: people's own style, or the model.

Leave-one-subject-out (or leave-one-task-out) on real recordings, then the pooled RMSE of the
held-out predictions as scored, and with a constant offset removed per held-out subject, per
(subject, task), per (subject, task, arm) and per recording. An offset removed that way is what
a model that sees only the hand pose cannot know (it needs the person's own elbow), so the RMSE
left after it is the part the model itself could still improve; the drop is the person's own
style. The right and left arms are also scored apart. Every number is on well-conditioned
frames only, as in ``humanlike compare``.

Run: ``python examples/swivel_error_floor.py --data ../shared/data/ue_adl`` (the DCNN and the
comfort prior, 12 folds: about 18 min of wall time at a load of 10-20 on the shared 2-core
machine, docs/learning.md), ``--split task`` for the four tasks,
``--quick`` for a small check (three subjects, the FFNN with few epochs and no prior; 15 s of
wall time at load 4). Without the recordings it says so and exits with status 1.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from humanlike.datasets import group_folds, load_demonstrations
from humanlike.learning import fit_swivel
from humanlike.learning.evaluation import score_mask
from humanlike.learning.training import circular_mean
from humanlike.swivel import wrap_angle

UE_ADL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"


def _rmse(errors: list[np.ndarray]) -> float:
    """Pooled RMSE [rad] (NaN without errors, e.g. a side the data do not have)."""
    if not errors:
        return float("nan")
    return float(np.sqrt(np.mean(np.concatenate(errors) ** 2)))


def _minus_offsets(errors: dict[str, np.ndarray], key) -> float:
    """Pooled RMSE after removing each group's circular-mean error (groups by ``key(name)``)."""
    groups: dict[str, list[np.ndarray]] = defaultdict(list)
    for name, e in errors.items():
        groups[key(name)].append(e)
    out = []
    for es in groups.values():
        e = np.concatenate(es)
        out.append(np.asarray(wrap_angle(e - circular_mean(e))))
    return _rmse(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(UE_ADL), help="recording folder (default: ue_adl)")
    ap.add_argument("--split", choices=("subject", "task"), default="subject")
    ap.add_argument("--quick", action="store_true", help="three subjects, the FFNN, few epochs")
    args = ap.parse_args()
    if not Path(args.data).exists():
        raise SystemExit(f"needs recordings at {args.data} (the ue_adl data set; pass --data)")

    demos = load_demonstrations(args.data)
    if args.quick:
        keep = sorted({d.subject for d in demos})[:3]
        demos = [d for d in demos if d.subject in keep]
    quick = {"ffnn": {"max_epochs": 3, "base": "none"}}
    models = quick if args.quick else {"dcnn": {}, "prior": {}}
    info = {d.name: (d.subject, d.task, d.side) for d in demos}
    errors: dict[str, dict[str, np.ndarray]] = {m: {} for m in (*models, "training mean")}
    for fold in group_folds(demos, by=args.split):
        train = [demos[i] for i in fold.train]
        test = [demos[i] for i in fold.test]
        mean = circular_mean(np.concatenate([d.target_psi()[score_mask(d)] for d in train]))
        fitted = {m: fit_swivel(train, model=m, side=None, **kw) for m, kw in models.items()}
        for d in test:
            y, mask = d.target_psi(), score_mask(d)
            errors["training mean"][d.name] = np.asarray(wrap_angle(mean - y))[mask]
            for m, model in fitted.items():
                errors[m][d.name] = np.asarray(wrap_angle(model.predict(d.features()) - y))[mask]
        print(f"fold {fold.name} done", flush=True)

    rows = {}
    for m, e in errors.items():
        rows[m] = {
            "rmse": _rmse(list(e.values())),
            "right": _rmse([v for n, v in e.items() if info[n][2] == "right"]),
            "left": _rmse([v for n, v in e.items() if info[n][2] == "left"]),
            "minus_subject_offset": _minus_offsets(e, lambda n: info[n][0]),
            "minus_subject_task_offset": _minus_offsets(e, lambda n: info[n][:2]),
            "minus_subject_task_arm_offset": _minus_offsets(e, lambda n: info[n]),
            "minus_recording_offset": _minus_offsets(e, lambda n: n),
        }
    n = sum(len(v) for v in errors["training mean"].values())
    print(f"\nleave-one-{args.split}-out, {len(demos)} recordings, {n} scored frames; RMSE [rad]")
    head = ("model", "pooled", "right", "left", "-subject", "-subj,task", "-subj,task,arm")
    head = (*head, "-recording")
    print(f"{head[0]:<15}" + "".join(f"{h:>15}" for h in head[1:]))
    for m, r in rows.items():
        print(f"{m:<15}" + "".join(f"{v:>15.4f}" for v in r.values()))
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
