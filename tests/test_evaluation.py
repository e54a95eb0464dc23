"""The comparison's split protocols, scoring mask, grouped metrics and baselines."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from helpers import rotate_elbow

from humanlike.cli import main
from humanlike.datasets import Fold, MissingGroupKeyError, default_demonstrations
from humanlike.exceptions import InvalidInputError
from humanlike.learning import fit_swivel
from humanlike.learning.evaluation import (
    baselines,
    ensemble_of_runs,
    group_errors,
    make_jobs,
    run_comparison,
    summarise_groups,
)
from humanlike.swivel import angle_rmse

UE_ADL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl" / "right"


def _labelled(n_subjects: int = 3):
    """The five synthetic trajectories, relabelled as subjects s0.. doing tasks t0.."""
    demos = default_demonstrations(0)
    return [
        replace(d, subject=f"s{i % n_subjects}", task=f"t{i // n_subjects}")
        for i, d in enumerate(demos)
    ]


def test_group_errors_and_summary_match_a_direct_computation(rng):
    pred = [rng.normal(size=50), rng.normal(size=30), rng.normal(size=40)]
    true = [rng.normal(size=50), rng.normal(size=30), rng.normal(size=40)]
    masks = [rng.random(50) > 0.3, np.ones(30, bool), rng.random(40) > 0.5]
    labels = ["a", "b", "a"]
    ge = group_errors(pred, true, masks, labels)
    assert set(ge) == {"a", "b"}
    pa = np.concatenate([pred[0][masks[0]], pred[2][masks[2]]])
    ya = np.concatenate([true[0][masks[0]], true[2][masks[2]]])
    s = summarise_groups([ge])
    assert s["groups"]["a"]["rmse"] == pytest.approx(angle_rmse(pa, ya), rel=1e-12)
    assert s["groups"]["a"]["n"] == int(masks[0].sum() + masks[2].sum())
    p_all = np.concatenate([pa, pred[1]])
    y_all = np.concatenate([ya, true[1]])
    assert s["rmse_pooled"] == pytest.approx(angle_rmse(p_all, y_all), rel=1e-12)
    assert s["n_scored"] == len(p_all)
    lo, hi = s["rmse_ci95"]
    assert lo <= s["rmse_pooled"] <= hi and lo < hi
    mean_g = np.mean([s["groups"][g]["rmse"] for g in ("a", "b")])
    assert s["rmse_group_mean"] == pytest.approx(mean_g)


def test_ensemble_of_runs_scores_the_circular_mean_of_the_runs_predictions():
    demos = _labelled(3)[:3]  # three subjects, one recording each
    folds = [Fold(d.subject, [j for j in range(3) if j != i], [i]) for i, d in enumerate(demos)]
    rng = np.random.default_rng(1)
    records, expect_p, expect_y = [], [], []
    for f, d in enumerate(demos):
        y = d.psi()
        # two runs straddling +-pi (pi - a and -pi + b): their circular mean is pi + (b - a) / 2,
        # an arithmetic mean of the numbers would land near 0
        a, b = rng.uniform(0.05, 0.3, len(y)), rng.uniform(0.05, 0.3, len(y))
        for r, p in enumerate((np.pi - a, -np.pi + b)):
            records.append({"model": "ffnn", "fold": f, "run": r, "preds": [p.tolist()]})
        m = d.well_conditioned()
        expect_p.append((np.pi + (b - a) / 2)[m])
        expect_y.append(y[m])
    ens = ensemble_of_runs(records, "ffnn", demos, folds, by="subject")
    assert ens["members"] == 2
    assert set(ens["groups"]) == {"s0", "s1", "s2"}
    want = angle_rmse(np.concatenate(expect_p), np.concatenate(expect_y))
    assert ens["rmse_pooled"] == pytest.approx(want, rel=1e-9)
    # a fold with a single run has no ensemble
    assert ensemble_of_runs(records[:-1], "ffnn", demos, folds, by="subject") == {}


def test_make_jobs_seeds_count_up_from_the_configs_seed():
    folds = [Fold("a", [1], [0]), Fold("b", [0], [1])]
    seeds = sorted({j["config"]["seed"] for j in make_jobs(["ffnn"], folds, 2, config={"seed": 3})})
    assert seeds == [3, 4]
    assert sorted({j["config"]["seed"] for j in make_jobs(["ffnn"], folds, 2)}) == [0, 1]


def test_offset_free_rmse_takes_each_groups_mean_error_off():
    true = [np.zeros(2), np.zeros(2), np.zeros(3)]
    pred = [np.array([0.1, 0.3]), np.array([-0.2, -0.2]), np.array([0.5, 0.5, 0.5])]
    masks = [np.ones(2, bool), np.ones(2, bool), np.array([True, True, False])]
    s = summarise_groups([group_errors(pred, true, masks, ["a", "b", "c"])])
    # a: errors 0.2 +- 0.1; b and c: constant errors (nothing left once the offset is off)
    assert s["rmse_offset_free"] == pytest.approx(np.sqrt(0.02 / 6), rel=1e-9)
    assert s["rmse_pooled"] == pytest.approx(np.sqrt((0.01 + 0.09 + 0.08 + 0.5) / 6))
    old = summarise_groups([{"a": [0.1, 0.2, 2.0]}])  # sums of a cache from before the field
    assert np.isnan(old["rmse_offset_free"]) and old["rmse_pooled"] > 0


def test_baselines_task_mean_is_exact_when_the_task_decides_psi():
    """Psi constant per task: the per-task mean is exact on held-out subjects, the overall
    mean is not, and kNN on inputs that carry no task information is no better than it."""
    demos = _labelled(3)
    const = {"t0": -0.6, "t1": 0.2}
    fixed = []
    for d in demos:
        # a recording whose psi is exactly the task's constant: rotate the elbow about S-W
        psi = d.target_psi()
        fixed.append((d, const[d.task] - psi))
    demos = [rotate_elbow(d, dp, d.name) for d, dp in fixed]
    for d in demos:
        np.testing.assert_allclose(d.target_psi(), const[d.task], atol=1e-9)
    from humanlike.datasets import group_folds

    folds = group_folds(demos, "subject")
    b = baselines(demos, folds, by="subject")
    assert b["baseline_task_mean"]["rmse_pooled"] < 1e-9
    assert b["baseline_mean"]["rmse_pooled"] > 0.3
    assert set(b["baseline_task_mean"]["groups"]) == {"s0", "s1", "s2"}
    assert b["baseline_knn"]["k"] > 0


def test_split_subject_without_labels_is_refused_before_any_work(tmp_path):
    with pytest.raises(MissingGroupKeyError, match="Expected a subject label on every"):
        run_comparison(
            [replace(d, subject="") for d in default_demonstrations(0)],
            models=["ffnn"],
            split="subject",
            out_dir=tmp_path / "r",
            progress=False,
        )
    assert not (tmp_path / "r").exists()


def test_unknown_split_is_refused(tmp_path):
    with pytest.raises(InvalidInputError, match="Expected split among"):
        run_comparison(models=["ffnn"], split="person", out_dir=tmp_path, progress=False)


def test_position_only_test_set_for_a_6d_training_set_is_refused(tmp_path):
    demos = default_demonstrations(0)
    test = [replace(demos[0], hand_quat=None, name="blind")]
    with pytest.raises(InvalidInputError, match="Expected test recordings with hand orient"):
        run_comparison(demos[1:], models=["ffnn"], test_data=test, out_dir=tmp_path / "r")
    assert not (tmp_path / "r").exists()


def test_split_subject_end_to_end_groups_scores_and_baselines(tmp_path):
    demos = _labelled(3)
    res = run_comparison(
        demos,
        models=["ffnn"],
        split="subject",
        quick=True,
        out_dir=tmp_path,
        n_jobs=1,
        progress=False,
        plots=False,
    )
    assert res["split"] == "subject" and res["folds"] == 3
    assert res["fold_names"] == ["s0", "s1", "s2"]
    assert set(res["ffnn"]["groups"]) == {"s0", "s1", "s2"}
    assert res["n_scored"] == sum(int(d.well_conditioned().sum()) for d in demos)
    assert {"baseline_mean", "baseline_task_mean", "baseline_knn"} <= set(res)
    # the model's pooled RMSE is the frame-weighted combination of its group RMSEs
    g = res["ffnn"]["groups"]
    pooled = np.sqrt(sum(v["rmse"] ** 2 * v["n"] for v in g.values()) / res["n_scored"])
    assert res["ffnn"]["rmse_pooled"] == pytest.approx(pooled, rel=1e-9)
    report = (tmp_path / "report.md").read_text()
    assert "leave-one-subject-out" in report and "95 % interval" in report
    assert "| s1 |" in report and "per-task training mean" in report


def test_several_runs_are_also_reported_as_their_ensemble(tmp_path):
    res = run_comparison(
        _labelled(3),
        models=["ffnn"],
        runs=2,
        split="subject",
        config={"max_epochs": 2, "hidden": 4},
        out_dir=tmp_path,
        n_jobs=1,
        progress=False,
        plots=False,
    )
    ens = res["ffnn"]["ensemble"]
    assert ens["members"] == 2 and set(ens["groups"]) == {"s0", "s1", "s2"}
    assert ens["n_scored"] == res["ffnn"]["n_scored"]
    report = (tmp_path / "report.md").read_text()
    assert f"| FFNN, ensemble of the 2 runs | {ens['rmse_pooled']:.4f} |" in report
    assert "FFNN (one network, mean over runs)" in report
    runs_rmse = res["ffnn"]["rmse_pooled_runs"]
    assert len(runs_rmse) == 2 and res["ffnn"]["rmse_pooled"] == pytest.approx(np.mean(runs_rmse))
    # each run's pooled RMSE from its per-fold RMSEs (one subject per fold), frames as weights
    n = np.array([res["ffnn"]["groups"][name]["n"] for name in res["fold_names"]])
    for r in range(2):
        per_fold = np.array([res["ffnn"]["folds"][f][r] for f in range(3)])
        assert runs_rmse[r] == pytest.approx(np.sqrt(np.sum(per_fold**2 * n) / n.sum()), rel=1e-9)
    assert (
        "Pooled RMSE of each run (seed) [rad]: FFNN " + ", ".join(f"{v:.4f}" for v in runs_rmse)
        in report
    )


def test_the_runs_ensemble_is_what_fit_swivel_with_that_ensemble_predicts(tmp_path):
    demos = default_demonstrations(0)
    train, test = demos[:4], demos[4:]
    cfg = {"max_epochs": 2, "hidden": 4}
    res = run_comparison(
        train,
        models=["ffnn"],
        runs=2,
        test_data=test,
        config=cfg,
        out_dir=tmp_path,
        n_jobs=1,
        progress=False,
        plots=False,
    )
    model = fit_swivel(train, "ffnn", ensemble=2, calibrate=False, **cfg)
    p = np.concatenate([model.predict_demo(d)[d.well_conditioned()] for d in test])
    y = np.concatenate([d.psi()[d.well_conditioned()] for d in test])
    assert res["ffnn"]["ensemble"]["rmse_pooled"] == pytest.approx(angle_rmse(p, y), rel=1e-9)


def test_test_data_trains_on_data_and_tests_on_the_other_set(tmp_path):
    demos = default_demonstrations(0)
    res = run_comparison(
        demos[:3],
        models=["ffnn"],
        test_data=demos[3:],
        quick=True,
        out_dir=tmp_path,
        n_jobs=1,
        progress=False,
        plots=False,
    )
    assert res["folds"] == 1 and res["test_data"]
    # one group per held-out recording (their subject label is shared: grouped by subject)
    assert res["group_by"] == "subject"
    y = np.concatenate([d.target_psi() for d in demos[:3]])
    c = np.arctan2(np.sin(y).mean(), np.cos(y).mean())
    yt = np.concatenate([d.target_psi() for d in demos[3:]])
    want = angle_rmse(np.full(len(yt), c), yt)
    assert res["baseline_mean"]["rmse_pooled"] == pytest.approx(want, rel=1e-9)


@pytest.mark.skipif(not UE_ADL.is_dir(), reason=f"real recordings not found at {UE_ADL}")
def test_cli_split_subject_on_real_recordings_scores_only_well_conditioned_frames(tmp_path):
    files = sorted(UE_ADL.glob("ADL00[1-3]_DR[12]_R.csv"))
    args = ["compare", "--models", "ffnn", "--quick", "--split", "subject", "--no-progress"]
    for f in files:
        args += ["--data", str(f)]
    res = CliRunner().invoke(main, [*args, "--jobs", "1", "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    out = json.loads((tmp_path / "results.json").read_text())
    assert out["fold_names"] == ["ADL001", "ADL002", "ADL003"]
    assert out["n_scored"] <= out["n_test_frames"]
    assert "pooled over" in res.output and "baseline_knn" in res.output


def test_nested_selection_picks_on_inner_folds_and_reports_it(tmp_path):
    """A learning rate that learns against one that cannot (1e-9: the initial net, about the
    training mean, which every trained model beats on this data): the inner folds must pick
    the one that learns, in every outer fold."""
    demos = default_demonstrations(0)
    res = run_comparison(
        demos[:4],
        models=["ffnn"],
        runs=1,
        folds=2,
        out_dir=tmp_path,
        n_jobs=1,
        progress=False,
        plots=False,
        config={"max_epochs": 5},
        select={"lr": [1e-9, 1e-2]},
    )
    picks = res["ffnn"]["picked"]
    assert len(picks) == 2 and all(p["lr"] == 1e-2 for p in picks)
    assert res["select"] == {"lr": [1e-9, 1e-2]}
    report = (tmp_path / "report.md").read_text()
    assert "Nested model selection" in report and "0.01 (2x)" in report


def test_select_config_never_sees_the_outer_test_set(monkeypatch):
    from humanlike.learning import evaluation

    demos = default_demonstrations(0)
    seen: list[str] = []
    real = evaluation.train_swivel_model

    def spy(kind, train, cfg, use_orientation=None):
        seen.extend(d.name for d in train)
        return real(kind, train, cfg, use_orientation)

    monkeypatch.setattr(evaluation, "train_swivel_model", spy)
    picked, scores = evaluation.select_config(
        "ffnn", demos[1:], {"max_epochs": 1}, {"head": ["angle", "sincos"]}, "trajectory", True
    )
    assert demos[0].name not in seen and set(seen) == {d.name for d in demos[1:]}
    assert picked["head"] in ("angle", "sincos") and set(scores) == {"head=angle", "head=sincos"}
    assert scores[f"head={picked['head']}"] == min(scores.values())


def test_cli_select_parses_and_refuses_bad_text(tmp_path):
    res = CliRunner().invoke(
        main, ["compare", "--quick", "--models", "ffnn", "--select", "head", "--out", str(tmp_path)]
    )
    assert res.exit_code != 0 and "expected KEY=V1,V2" in res.output
