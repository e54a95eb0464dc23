"""``humanlike eeg compare`` and ``humanlike eeg run`` from the command line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from humanlike.cli import main

EEG = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"
needs_data = pytest.mark.skipif(
    not (EEG / "S001" / "S001R04.edf").exists(), reason="needs ../shared/data/eegmmidb (S001)"
)


@pytest.fixture(scope="module")
def synthetic_folder(tmp_path_factory):
    pytest.importorskip("edfio")
    from humanlike.eeg.synthetic import synthetic_run, write_edf

    root = tmp_path_factory.mktemp("eegmmidb")
    for r in (3, 4, 7, 8, 11, 12):
        write_edf(synthetic_run(r, duration=42.0, seed=7), root / "S001" / f"S001R{r:02d}.edf")
    return root


@pytest.mark.slow
def test_compare_writes_the_report(synthetic_folder, tmp_path):
    out = tmp_path / "report"
    res = CliRunner().invoke(
        main,
        ["eeg", "compare", "--data", str(synthetic_folder), "--out", str(out),
         "--decoders", "csp_lda", "--folds", "2", "--no-transfer", "--no-progress"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    for name in ("report.md", "results.json", "results.csv", "confusion.png", "leak.png",
                 "accuracy_per_fold.png"):  # fmt: skip
        assert (out / name).stat().st_size > 0, name
    data = json.loads((out / "results.json").read_text())
    assert {r["split"] for r in data["results"]} == {
        "leave_one_run_out", "grouped_by_trial", "random_windows"
    }  # fmt: skip
    loro = next(r for r in data["results"] if r["split"] == "leave_one_run_out")
    text = (out / "report.md").read_text()
    assert f"{loro['trial']['accuracy']:.3f}" in text and "trials are few" in text
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 3 * 2


def test_report_numbers_come_from_the_results(synthetic_folder, tmp_path):
    from humanlike.eeg.compare import CompareConfig, compare
    from humanlike.eeg.report import write_report

    cfg = CompareConfig(
        decoders=("csp_lda",), splits=("leave_one_run_out",), transfer=False, n_boot=200
    )
    res = compare(synthetic_folder, cfg)
    (r,) = res["results"]
    assert r["n_trials"] == res["data"]["n_trials"] and len(r["folds"]) == 3
    lo, hi = r["trial_ci"]["accuracy"]
    assert lo <= r["trial"]["accuracy"] <= hi
    path = write_report(res, tmp_path / "rep")
    text = path.read_text()
    assert f"{r['trial']['accuracy']:.3f} ({lo:.3f}-{hi:.3f})" in text
    assert json.loads((tmp_path / "rep" / "results.json").read_text())["results"][0]["folds"]
    assert "(the main process only)" not in text  # the CPU time counts the workers too
    # humanlike eeg report writes the same report again from results.json alone
    res2 = CliRunner().invoke(
        main, ["eeg", "report", "--results", str(tmp_path / "rep" / "results.json"),
               "--out", str(tmp_path / "rep2")],
    )  # fmt: skip
    assert res2.exit_code == 0, res2.output
    assert (tmp_path / "rep2" / "report.md").read_text() == text
    bad = tmp_path / "bad.json"
    bad.write_text('{"config": {}}')
    res3 = CliRunner().invoke(
        main, ["eeg", "report", "--results", str(bad), "--out", str(tmp_path / "rep3")]
    )
    assert res3.exit_code == 2 and "got no ['data', 'results', 'transfer', 'timing']" in res3.output


@pytest.mark.slow
def test_compare_results_do_not_depend_on_jobs(synthetic_folder):
    from humanlike.eeg.compare import CompareConfig, compare

    cfg = dict(decoders=("csp_lda", "cnn_lstm"), splits=("leave_one_run_out",), epochs=2)
    a = compare(synthetic_folder, CompareConfig(**cfg, transfer=True, n_boot=50, jobs=1))
    b = compare(synthetic_folder, CompareConfig(**cfg, transfer=True, n_boot=50, jobs=2))
    for x, y in zip(a["results"] + a["transfer"], b["results"] + b["transfer"], strict=True):
        assert x["window"] == pytest.approx(y["window"], abs=1e-6)


def test_bad_data_folder_is_one_error_line(tmp_path):
    res = CliRunner().invoke(
        main, ["eeg", "compare", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "o")]
    )
    assert res.exit_code == 2
    assert "Error:" in res.output and "found no folder" in res.output
    res = CliRunner().invoke(
        main, ["eeg", "compare", "--data", str(tmp_path), "--out", str(tmp_path / "o"),
               "--decoders", "svm"]
    )  # fmt: skip
    assert res.exit_code == 2 and "expected comma-separated decoders" in res.output


@pytest.mark.slow
@needs_data
def test_run_writes_the_episode_and_animation(tmp_path):
    html = tmp_path / "out.html"
    res = CliRunner().invoke(
        main,
        ["eeg", "run", "--data", str(EEG), "--run", "12", "--duration", "30", "--threshold",
         "0.7", "--html", str(html), "--no-progress"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert html.stat().st_size > 100_000
    ep = json.loads((tmp_path / "out_files" / "episode.json").read_text())
    assert ep["test_run"] == 12 and "grasp_success_fraction" in ep["metrics"]
