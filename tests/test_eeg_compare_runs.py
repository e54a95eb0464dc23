"""``humanlike eeg compare`` on the runs a folder holds: a subset of the imagined runs is
compared, the runs used are named, and too few for a split or the transfer are refused first.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.exceptions import InvalidInputError

EEG = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"
needs_data = pytest.mark.skipif(
    not all((EEG / "S001" / f"S001R{r:02d}.edf").exists() for r in (3, 8, 12)),
    reason="needs ../shared/data/eegmmidb (S001 runs 3, 8 and 12)",
)


def _linked(tmp_path: Path, runs: tuple[int, ...]) -> Path:
    """A folder with symbolic links to some of the shared recordings of S001."""
    root = tmp_path / "eeg"
    (root / "S001").mkdir(parents=True)
    for r in runs:
        (root / "S001" / f"S001R{r:02d}.edf").symlink_to(EEG / "S001" / f"S001R{r:02d}.edf")
    return root


def _named(tmp_path: Path, names: tuple[str, ...]) -> Path:
    """A folder of empty files with EEGMMIDB names: only the names are read before a refusal."""
    root = tmp_path / "eeg"
    for n in names:
        p = root / n[:4] / n
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"")
    return root


@needs_data
def test_cli_compare_on_two_imagined_runs(tmp_path):
    """Runs 8 and 12 only (no run 4): leave one run out has two folds, the report says so."""
    root, out = _linked(tmp_path, (8, 12)), tmp_path / "rep"
    res = CliRunner().invoke(
        main,
        ["eeg", "compare", "--data", str(root), "--out", str(out), "--decoders", "csp_lda",
         "--splits", "leave_one_run_out", "--no-transfer", "--jobs", "1", "--no-progress"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert f"wrote {out / 'report.md'} (subject S001, imagined runs [8, 12];" in res.output
    data = json.loads((out / "results.json").read_text())
    assert data["data"]["imagined_runs"] == [8, 12] and data["data"]["n_trials"] == 30
    assert [Path(f).name for f in data["data"]["files"]] == ["S001R08.edf", "S001R12.edf"]
    (r,) = data["results"]
    assert [f["fold"] for f in r["folds"]] == ["run 8", "run 12"]
    assert 0.5 < r["window"]["accuracy"] <= 1.0  # better than chance on this subject
    text = (out / "report.md").read_text()
    assert "imagined left/right fist runs [8, 12] (run 4 not in the folder): 30 trials" in text


def test_subject_runs_picks_the_protocol_runs_there(tmp_path):
    from humanlike.eeg.compare import CompareConfig, subject_runs

    root = _named(tmp_path, ("S001R03.edf", "S001R05.edf", "S001R08.edf", "S001R12.edf",
                             "S002R04.edf"))  # fmt: skip
    subject, imagined, executed = subject_runs(root, CompareConfig())
    assert subject == 1
    assert [p.name for p in imagined] == ["S001R08.edf", "S001R12.edf"]
    assert [p.name for p in executed] == ["S001R03.edf"]
    # a second subject missing runs does not matter when the first is compared
    _, imagined, executed = subject_runs(root, CompareConfig(subject=2, splits=("random_windows",),
                                                             transfer=False))  # fmt: skip
    assert [p.name for p in imagined] == ["S002R04.edf"] and executed == []


@pytest.mark.parametrize(
    ("names", "options", "message"),
    [
        (
            ("S001R08.edf", "S001R03.edf"),
            {},
            "Expected two or more imagined left/right runs from (4, 8, 12) of subject S001 for "
            "the leave_one_run_out split and the transfer (leaving one imagined run out), got "
            "runs [8]; leave them out (splits without leave_one_run_out, --splits; "
            "transfer=False, --no-transfer)",
        ),
        (
            ("S001R08.edf",),
            {"transfer": False},
            "Expected two or more imagined left/right runs from (4, 8, 12) of subject S001 for "
            "the leave_one_run_out split (leaving one imagined run out), got runs [8]; leave it "
            "out (splits without leave_one_run_out, --splits; transfer=False, --no-transfer)",
        ),
        (
            ("S001R08.edf", "S001R12.edf", "S001R05.edf"),
            {},
            "Expected one or more executed left/right runs from (3, 7, 11) of subject S001 for "
            "the transfer, got none (the folder holds its runs [5, 8, 12]); leave it out "
            "(transfer=False, --no-transfer)",
        ),
        (
            ("S001R03.edf", "S001R06.edf"),
            {"transfer": False},
            "Expected imagined left/right runs from (4, 8, 12) of subject S001, got none (the "
            "folder holds its runs [3, 6])",
        ),
    ],
)
def test_too_few_runs_are_refused_before_reading(tmp_path, names, options, message):
    """The files are empty: the refusal comes from their names, before any is read."""
    from humanlike.eeg.compare import CompareConfig, compare

    root = _named(tmp_path, names)
    with pytest.raises(InvalidInputError) as e:
        compare(root, CompareConfig(**options))
    assert str(e.value) == message
    out = tmp_path / "o"
    args = ["--no-transfer"] if options.get("transfer") is False else []
    res = CliRunner().invoke(
        main, ["eeg", "compare", "--data", str(root), "--out", str(out), *args, "--no-progress"]
    )
    assert res.exit_code == 2 and f"Error: {message}\n" in res.output, res.output
    assert not out.exists()


@needs_data
def test_one_imagined_run_with_the_splits_that_do_not_leave_a_run_out(tmp_path):
    """The advice of the refusal works: run 8 alone, grouped by trial, no transfer."""
    from humanlike.eeg.compare import CompareConfig, compare

    cfg = CompareConfig(
        decoders=("csp_lda",), splits=("grouped_by_trial",), folds=2, transfer=False, n_boot=20
    )
    res = compare(_linked(tmp_path, (8,)), cfg)
    assert res["data"]["imagined_runs"] == [8] and res["data"]["executed_runs"] == []
    assert res["data"]["n_trials"] == 15
    assert [f["fold"] for f in res["results"][0]["folds"]] == ["trials 1/2", "trials 2/2"]


@pytest.mark.slow
@needs_data
def test_cli_compare_on_two_imagined_runs_and_one_executed_run(tmp_path):
    """The transfer on run 3 alone, leaving run 8 or 12 out; the report names the runs."""
    root, out = _linked(tmp_path, (3, 8, 12)), tmp_path / "rep"
    res = CliRunner().invoke(
        main,
        ["eeg", "compare", "--data", str(root), "--out", str(out), "--decoders", "csp_lda",
         "--folds", "2", "--jobs", "1", "--no-progress"],
    )  # fmt: skip
    assert res.exit_code == 0, res.output
    assert "(subject S001, imagined runs [8, 12], executed runs [3];" in res.output
    data = json.loads((out / "results.json").read_text())
    assert data["data"]["executed_runs"] == [3]
    assert {t["variant"] for t in data["transfer"]} == {"executed_only", "executed_then_imagined"}
    for t in data["transfer"]:
        assert [f["fold"] for f in t["folds"]] == ["run 8", "run 12"]
    text = (out / "report.md").read_text()
    assert "Executed left/right fist runs [3] (runs 7, 11 not in the folder)." in text
