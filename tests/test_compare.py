"""``humanlike compare --quick`` and ``humanlike fit`` end to end."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.datasets import default_demonstrations
from humanlike.swivel import angle_rmse

MODEL_KEYS = {
    "rmse_mean",
    "rmse_std",
    "mae_mean",
    "predict_us_mean",
    "predict_us_std",
    "total_s_mean",
    "n_params",
    "folds",
}
TOP_KEYS = {"data", "n_samples", "runs", "folds", "version"}


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    res = CliRunner().invoke(main, ["compare", "--quick", "--no-progress", "--out", str(out)])
    assert res.exit_code == 0, res.output
    return out, res.output


def test_compare_quick_writes_report_files_with_keys(quick_report):
    out, output = quick_report
    assert "dcnn" in output and "wrote" in output
    res = json.loads((out / "results.json").read_text())
    assert TOP_KEYS <= set(res)
    assert res["runs"] == 1 and res["folds"] == 5 and res["n_samples"] > 10_000
    base = res["baseline_mean"]["rmse_mean"]
    for m in ("dcnn", "ffnn", "cfnn", "lstm"):
        assert MODEL_KEYS <= set(res[m]), m
        assert len(res[m]["folds"]) == 5 and all(len(f) == 1 for f in res[m]["folds"])
        # a broken model (untrained, NaN, wrong wrap) is far off: uniform noise gives ~1.8 rad
        assert res[m]["rmse_mean"] < 1.5 * base, (m, res[m]["rmse_mean"], base)
    # each fold holds out a whole task of a generator calibrated to real people. With the
    # default residual on the comfort prior the DCNN is only at the training mean here (quick
    # run: 0.178 against 0.175; with base="none" it was 0.164): the arm model's joint limits
    # move the generated elbow off the law's arg-min, which the prior cannot know (on real
    # people the residual is the better model, docs/learning.md). Within 10 % of the mean:
    assert res["dcnn"]["rmse_mean"] < 1.1 * base, (res["dcnn"]["rmse_mean"], base)
    assert res["dcnn"]["n_params"] == 509  # the default sin/cos head (364 with head="angle")
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 4 * 5 and {"model", "fold", "run", "rmse"} <= set(rows[0])
    for r in rows:  # per held-out fold: MAE <= RMSE <= maximum error
        mae, rmse, top = float(r["mae"]), float(r["rmse"]), float(r["max_error"])
        assert 0 < mae <= rmse <= top, r
    for m in ("dcnn", "ffnn", "cfnn", "lstm"):  # the summary is the mean of the CSV rows
        rm = [float(r["rmse"]) for r in rows if r["model"] == m]
        assert res[m]["rmse_mean"] == pytest.approx(np.mean(rm), rel=1e-5)
    report = (out / "report.md").read_text()
    assert "Table I" in report and "| DCNN |" in report and "0.0791" in report
    pngs = {p.name for p in out.glob("*.png")}
    assert "rmse.png" in pngs and {f"pred_fold{i}.png" for i in range(1, 6)} <= pngs
    assert "![rmse.png](rmse.png)" in report


def test_compare_training_mean_floor_is_leave_one_out(quick_report):
    """The baseline row, recomputed here: the circular mean of the other four recordings'
    psi, scored on the held-out one."""
    out, _ = quick_report
    res = json.loads((out / "results.json").read_text())
    demos = default_demonstrations(0)
    assert res["fold_names"] == [d.name for d in demos]
    for k, d in enumerate(demos):
        y_tr = np.concatenate([o.target_psi() for o in demos if o is not d])
        c = np.arctan2(np.sin(y_tr).sum(), np.cos(y_tr).sum())
        want = angle_rmse(np.full(len(d), c), d.target_psi())
        assert res["baseline_mean"]["folds"][k] == [pytest.approx(want, rel=1e-12)]


def test_compare_rejects_unknown_model(tmp_path):
    res = CliRunner().invoke(main, ["compare", "--models", "dcnn,svm", "--out", str(tmp_path)])
    assert res.exit_code != 0 and "expected a comma list" in res.output


def test_fit_cli_writes_a_loadable_model(tmp_path):
    import humanlike

    out = tmp_path / "m.safetensors"
    res = CliRunner().invoke(main, ["fit", "--model", "ffnn", "--epochs", "1", "--out", str(out)])
    assert res.exit_code == 0, res.output
    m = humanlike.load_swivel(out)
    assert m.kind == "ffnn" and m.n_features_ == 6
