"""``humanlike compare --quick`` and ``humanlike fit`` end to end."""

from __future__ import annotations

import csv
import json

import pytest
from click.testing import CliRunner

from humanlike.cli import main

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
    for m in ("dcnn", "ffnn", "cfnn", "lstm"):
        assert MODEL_KEYS <= set(res[m]), m
        assert len(res[m]["folds"]) == 5 and all(len(f) == 1 for f in res[m]["folds"])
        assert 0 < res[m]["rmse_mean"] < 3.2
    assert res["dcnn"]["n_params"] == 364
    rows = list(csv.DictReader((out / "results.csv").open()))
    assert len(rows) == 4 * 5 and {"model", "fold", "run", "rmse"} <= set(rows[0])
    report = (out / "report.md").read_text()
    assert "Table I" in report and "| DCNN |" in report and "0.0791" in report
    pngs = {p.name for p in out.glob("*.png")}
    assert "rmse.png" in pngs and {f"pred_fold{i}.png" for i in range(1, 6)} <= pngs
    assert "![rmse.png](rmse.png)" in report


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
