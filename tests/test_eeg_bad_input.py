"""Bad input to ``humanlike eeg ...`` and its configurations: refused before any work, with an
"expected ..., got ..." message and no output left behind.
"""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from humanlike.cli import main
from humanlike.exceptions import DataFormatError, InvalidInputError

_EPOCHS_IGNORED = (
    "Expected epochs (--epochs) only with a PyTorch decoder ('cnn_lstm', 'eegnet') in decoders "
    "(--decoders), got epochs 5 with decoders ('csp_lda', 'tangent_space'); it would be "
    "ignored: leave it out"
)
_FOLDS_IGNORED = (
    "Expected folds (--folds) only with a split of ('grouped_by_trial', 'random_windows') in "
    "splits (--splits), got folds 3 with splits ('leave_one_run_out',); it would be ignored: "
    "leave it out"
)
_MIN_CORRECT_IGNORED = (
    "Expected min_correct_per_min (--min-correct) only while a rule setting is left to choose "
    "on the training runs, got 1.0 with threshold, dwell, hysteresis and refractory all given; "
    "it would be ignored: leave it out"
)

# --- option ranges: click refuses them before the command starts (no --out folder made) ---


@pytest.mark.parametrize(
    ("verb", "args", "message"),
    [
        ("compare", ["--seed", "-1"], "Invalid value for '--seed': -1 is not in the range x>=0."),
        ("compare", ["--folds", "0"], "Invalid value for '--folds': 0 is not in the range x>=2."),
        ("compare", ["--folds", "1"], "Invalid value for '--folds': 1 is not in the range x>=2."),
        ("compare", ["--epochs", "0"], "Invalid value for '--epochs': 0 is not in the range x>=1."),
        (
            "compare",
            ["--epochs", "-3"],
            "Invalid value for '--epochs': -3 is not in the range x>=1.",
        ),
        ("run", ["--seed", "-1"], "Invalid value for '--seed': -1 is not in the range x>=0."),
        (
            "run",
            ["--duration", "0"],
            "Invalid value for '--duration': 0.0 is not in the range x>0.",
        ),
        (
            "run",
            ["--duration", "-5"],
            "Invalid value for '--duration': -5.0 is not in the range x>0.",
        ),
        (
            "run",
            ["--min-correct", "-1"],
            "Invalid value for '--min-correct': -1.0 is not in the range x>=0.",
        ),
        (
            "compare",
            ["--subject", "-1"],  # was looked up as S-01/S-01R04.edf
            "Invalid value for '--subject': -1 is not in the range 0<=x<=999.",
        ),
        (
            "compare",
            ["--subject", "1000"],  # S1000 is no EEGMMIDB name
            "Invalid value for '--subject': 1000 is not in the range 0<=x<=999.",
        ),
        (
            "run",
            ["--subject", "-1"],
            "Invalid value for '--subject': -1 is not in the range 0<=x<=999.",
        ),
        (
            "run",
            ["--subject", "1000"],
            "Invalid value for '--subject': 1000 is not in the range 0<=x<=999.",
        ),
        ("run", ["--run", "3"], "Invalid value for '--run': '3' is not one of '4', '8', '12'."),
        (
            "compare",
            ["--splits", "leave_one_out"],
            "Invalid value: expected comma-separated splits from ('leave_one_run_out', "
            "'grouped_by_trial', 'random_windows'), got 'leave_one_out'",
        ),
        (
            "run",
            ["--refractory", "inf"],  # was accepted: one change in the whole run
            "Error: Expected a finite refractory time >= 0 [s], got inf",
        ),
        # options that would be ignored (they were, silently); the first and the last are
        # CompareConfig's and EpisodeConfig's own refusals (one message for the API and CLI)
        (
            "compare",
            ["--decoders", "csp_lda,tangent_space", "--epochs", "5"],
            "Error: " + _EPOCHS_IGNORED,
        ),
        (
            "compare",
            ["--splits", "leave_one_run_out", "--folds", "3"],
            "Error: " + _FOLDS_IGNORED,
        ),
        (
            "run",
            [
                "--threshold",
                "0.6",
                "--dwell",
                "1",
                "--hysteresis",
                "0",
                "--refractory",
                "2",
                "--min-correct",
                "1",
            ],
            "Error: " + _MIN_CORRECT_IGNORED,
        ),
    ],
)
def test_options_out_of_range_are_refused_before_the_work(tmp_path, verb, args, message):
    out = tmp_path / "o"
    res = CliRunner().invoke(main, ["eeg", verb, "--data", str(tmp_path), "--out", str(out), *args])
    assert res.exit_code == 2 and message in res.output, res.output
    assert not out.exists()


def test_run_duration_nan_is_one_error_line_before_the_data(tmp_path):
    """click's FloatRange lets NaN through; EpisodeConfig refuses it before a file is read."""
    res = CliRunner().invoke(
        main, ["eeg", "run", "--data", str(tmp_path / "none"), "--out", str(tmp_path / "o"),
               "--duration", "nan"],
    )  # fmt: skip
    assert res.exit_code == 2
    assert "Error: Expected duration to be a finite scalar [s], got nan" in res.output


def test_run_checks_html_before_making_the_folder_beside_it(tmp_path):
    """--html naming a folder is refused before --out (by default <html>_files) is made."""
    (tmp_path / "q1").mkdir()
    res = CliRunner().invoke(
        main, ["eeg", "run", "--data", str(tmp_path), "--html", str(tmp_path / "q1")]
    )
    assert res.exit_code == 2
    assert f"Error: Expected --html to be a file name, got '{tmp_path / 'q1'}', a folder" in (
        res.output
    )
    assert not (tmp_path / "q1_files").exists()
    (tmp_path / "q1_files").write_text("x")  # the --out check would have failed first
    res = CliRunner().invoke(
        main, ["eeg", "run", "--data", str(tmp_path), "--html", str(tmp_path / "q1")]
    )
    assert res.exit_code == 2 and "Expected --html to be a file name" in res.output, res.output


# --- the same ranges for API users ---


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"folds": 0}, "Expected folds an integer >= 2, got 0"),
        ({"folds": 1}, "Expected folds an integer >= 2, got 1"),
        ({"epochs": 0}, "Expected epochs an integer >= 1, got 0"),
        ({"epochs": -3}, "Expected epochs an integer >= 1, got -3"),
        ({"seed": -1}, "Expected seed an integer >= 0, got -1"),
        ({"jobs": 0}, "Expected jobs an integer >= 1, got 0"),
        ({"decoders": ("svm",)}, "got 'svm'"),
        ({"subject": -1}, "Expected subject an integer in 0..999, got -1"),
        ({"subject": 1000}, "Expected subject an integer in 0..999, got 1000"),
        (
            {"imagined_runs": ()},
            "Expected imagined_runs to be distinct runs from (4, 8, 12), got ()",
        ),
        (
            {"imagined_runs": (3, 4)},
            "Expected imagined_runs to be distinct runs from (4, 8, 12), got (3, 4)",
        ),
        (
            {"imagined_runs": (4, 4)},
            "Expected imagined_runs to be distinct runs from (4, 8, 12), got (4, 4)",
        ),
        (
            {"executed_runs": (4,)},
            "Expected executed_runs to be distinct runs from (3, 7, 11), got (4,)",
        ),
        # these were accepted and refused (or not) only after the recordings were read
        ({"window": 0.0}, "Expected window in (0, inf) [s], got 0.0"),
        ({"step": float("nan")}, "Expected step to be a finite scalar [s], got nan"),
        ({"trial_seconds": 0.0}, "Expected trial_seconds in (0, inf) [s], got 0.0"),
        ({"band": (40.0, 0.5)}, "Expected a band 0 < low < high < 80 Hz (Nyquist), got (40, 0.5)"),
        (
            {"notch": 100.0},
            "Expected a notch frequency in (0, 80) Hz, got 100.0 (the mains of EEGMMIDB is 60 Hz)",
        ),
    ],
)
def test_compare_config_refuses_values_out_of_range(options, message):
    from humanlike.eeg.compare import CompareConfig, compare

    with pytest.raises(InvalidInputError) as e:
        CompareConfig(**options)
    assert str(e.value).endswith(message)
    cfg = CompareConfig()
    for k, v in options.items():  # a field changed after construction: compare checks again
        setattr(cfg, k, v)
    with pytest.raises(InvalidInputError, match="got"):
        compare("no-such-folder", cfg)


def test_configs_refuse_an_option_they_would_ignore():
    """The refusals of the CLI test above (epochs, folds, min_correct_per_min), raised by the
    configurations themselves."""
    from humanlike.eeg.compare import CompareConfig, compare
    from humanlike.eeg.episode import EpisodeConfig, run_episode

    classical = ("csp_lda", "tangent_space")
    with pytest.raises(InvalidInputError) as e:
        CompareConfig(decoders=classical, epochs=5)
    assert str(e.value) == _EPOCHS_IGNORED
    assert CompareConfig(decoders=("csp_lda", "eegnet"), epochs=5).epochs == 5
    cfg = CompareConfig(decoders=classical)
    cfg.epochs = 5  # changed after construction: compare checks again, before any file
    with pytest.raises(InvalidInputError) as e:
        compare("no-such-folder", cfg)
    assert str(e.value) == _EPOCHS_IGNORED
    with pytest.raises(InvalidInputError) as e:
        CompareConfig(splits=("leave_one_run_out",), folds=3)
    assert str(e.value) == _FOLDS_IGNORED
    assert CompareConfig(splits=("leave_one_run_out",)).n_folds == 5  # the default: no refusal
    assert CompareConfig(splits=("random_windows",), folds=3).n_folds == 3

    rule = {"threshold": 0.6, "dwell": 1.0, "hysteresis": 0.0, "refractory": 2.0}
    with pytest.raises(InvalidInputError) as e:
        EpisodeConfig(**rule, min_correct_per_min=1.0)
    assert str(e.value) == _MIN_CORRECT_IGNORED
    assert EpisodeConfig(**rule).min_correct_per_min is None  # default: nothing to choose
    three = {k: v for k, v in rule.items() if k != "refractory"}
    assert EpisodeConfig(**three, min_correct_per_min=1.0).min_correct_per_min == 1.0
    cfg = EpisodeConfig(**three, min_correct_per_min=1.0)
    cfg.refractory = 2.0
    with pytest.raises(InvalidInputError) as e:
        run_episode("no-such-folder", cfg)
    assert str(e.value) == _MIN_CORRECT_IGNORED


def test_make_decoder_refuses_epochs_and_seed_out_of_range():
    from humanlike.eeg.decoders import make_decoder
    from humanlike.eeg.decoders.torch_decoder import TrainConfig

    for name in ("cnn_lstm", "csp_lda"):
        with pytest.raises(InvalidInputError) as e:
            make_decoder(name, epochs=0)
        assert str(e.value) == "Expected epochs an integer >= 1, got 0"
        with pytest.raises(InvalidInputError) as e:
            make_decoder(name, seed=-1)
        assert str(e.value) == "Expected seed an integer >= 0, got -1"
    with pytest.raises(InvalidInputError) as e:
        TrainConfig(epochs=-3)
    assert str(e.value) == "Expected epochs an integer >= 1, got -3"
    with pytest.raises(InvalidInputError) as e:
        TrainConfig(lr=0.0)
    assert str(e.value) == "Expected lr in (0, inf), got 0.0"


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"duration": 0}, "Expected duration in (0, inf) [s], got 0"),
        ({"duration": -5.0}, "Expected duration in (0, inf) [s], got -5.0"),
        ({"min_correct_per_min": -1}, "Expected min_correct_per_min in [0, inf) [1/min], got -1"),
        ({"seed": -1}, "Expected seed an integer >= 0, got -1"),
        ({"epochs": 0}, "Expected epochs an integer >= 1, got 0"),
        ({"step": 0.0}, "Expected step in (0, inf) [s], got 0.0"),
        ({"run": 3}, "Expected an imagined left/right run (4, 8, 12) to stream, got 3"),
        ({"subject": -1}, "Expected subject an integer in 0..999, got -1"),
        ({"subject": 1000}, "Expected subject an integer in 0..999, got 1000"),
        ({"reach_time": 0.0}, "Expected reach_time in (0, inf) [s], got 0.0"),  # was 1/0
        ({"reach_start": -1.0}, "Expected reach_start in [0, inf) [s], got -1.0"),
        (
            {"object_offset": (0.1, float("nan"), 0.0)},
            "Expected object_offset to be finite [m], got [0.1 nan 0. ]",
        ),
        ({"object_width": 0.0}, "Expected object_width in (0, inf) [m], got 0.0"),
        ({"gate": "always"}, "Expected a gate in ('cue', 'none'), got 'always'"),
    ],
)
def test_episode_config_refuses_values_at_construction(options, message):
    from dataclasses import replace

    from humanlike.eeg.episode import EpisodeConfig, run_episode

    with pytest.raises(InvalidInputError) as e:
        EpisodeConfig(**options)
    assert str(e.value) == message
    with pytest.raises(InvalidInputError) as e:
        replace(EpisodeConfig(), **options)
    assert str(e.value) == message
    cfg = EpisodeConfig()
    for k, v in options.items():  # changed after construction: run_episode checks first
        setattr(cfg, k, v)
    with pytest.raises(InvalidInputError) as e:
        run_episode("no-such-folder", cfg)
    assert str(e.value) == message


def test_loader_refuses_run_numbers_and_two_files_of_one_run(tmp_path):
    from humanlike.eeg import find_runs
    from humanlike.eeg.exceptions import EEGFileError

    for runs in (["4"], [True], [0], [15]):  # '4' raised ValueError from the format code
        with pytest.raises(InvalidInputError) as e:
            find_runs(tmp_path, runs=runs)
        assert str(e.value) == f"Expected run numbers that are integers in 1..14, got {runs!r}"
    (tmp_path / "S001").mkdir()
    for p in (tmp_path / "S001R04.edf", tmp_path / "S001" / "S001R04.edf"):  # one was taken
        p.write_bytes(b"")
    with pytest.raises(EEGFileError) as e:
        find_runs(tmp_path)
    assert str(e.value) == (
        f"{tmp_path}: expected one file of S001R04, got two: {tmp_path / 'S001' / 'S001R04.edf'} "
        f"and {tmp_path / 'S001R04.edf'}; remove one"
    )


def test_loader_matches_names_in_any_case_and_refuses_two_files_of_one_run(tmp_path):
    """``s002/s002r08.EDF`` is found like ``S002/S002R08.edf`` (it was skipped: the search was
    case-sensitive while :func:`parse_name` is not); two spellings of one run are refused.
    """
    from humanlike.eeg import find_runs
    from humanlike.eeg.exceptions import EEGFileError

    (tmp_path / "probe").write_bytes(b"")
    if (tmp_path / "PROBE").exists():
        pytest.skip("the file system ignores case: two spellings cannot be made")
    for p in ("S001/S001R04.edf", "s002/s002r08.EDF", "S002/S002r12.Edf", "S003R03.edf"):
        (tmp_path / p).parent.mkdir(exist_ok=True)
        (tmp_path / p).write_bytes(b"")
    (tmp_path / "s004").mkdir()
    (tmp_path / "s004" / "notes.EDF").write_bytes(b"")  # not an EEGMMIDB name: skipped
    assert find_runs(tmp_path) == [
        tmp_path / p for p in ("S001/S001R04.edf", "s002/s002r08.EDF", "S002/S002r12.Edf",
                               "S003R03.edf")
    ]  # fmt: skip
    assert find_runs(tmp_path, [2], [8]) == [tmp_path / "s002" / "s002r08.EDF"]
    (tmp_path / "S001" / "s001r04.EDF").write_bytes(b"")
    with pytest.raises(EEGFileError) as e:
        find_runs(tmp_path)
    assert str(e.value) == (
        f"{tmp_path}: expected one file of S001R04, got two: {tmp_path / 'S001' / 'S001R04.edf'} "
        f"and {tmp_path / 'S001' / 's001r04.EDF'}; remove one"
    )


def test_loader_refuses_subjects_out_of_range(tmp_path):
    from humanlike.eeg import find_runs, load_runs

    for subjects in ([-1], [1000], [True], [1.0]):
        for f in (find_runs, load_runs):
            with pytest.raises(InvalidInputError) as e:
                f(tmp_path, subjects)
            assert str(e.value) == (
                f"Expected subject numbers that are integers in 0..999 (S###), got {subjects!r}"
            )


# --- eeg report on a damaged results.json: one error line, nothing written ---


@pytest.fixture(scope="module")
def results_json(tmp_path_factory):
    """A results.json of a small real comparison (synthetic recordings)."""
    pytest.importorskip("edfio")
    from humanlike.eeg.compare import CompareConfig, compare
    from humanlike.eeg.report import write_report
    from humanlike.eeg.synthetic import synthetic_run, write_edf

    root = tmp_path_factory.mktemp("eegmmidb")
    for r in (4, 8, 12):
        write_edf(synthetic_run(r, duration=42.0, seed=7), root / "S001" / f"S001R{r:02d}.edf")
    cfg = CompareConfig(
        decoders=("csp_lda",), splits=("leave_one_run_out",), transfer=False, n_boot=20
    )
    out = tmp_path_factory.mktemp("rep") / "rep"
    write_report(compare(root, cfg), out)
    return out / "results.json"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (
            lambda d: d.update(results="x"),
            "expected results to be a non-empty list, got the string 'x'",
        ),
        (
            lambda d: d.update(results=[]),
            "expected results to be a non-empty list, got a list of 0",
        ),
        (lambda d: d.update(transfer={}), "expected transfer to be a list, got an object"),
        (
            lambda d: d["results"][0]["window"].pop("kappa"),
            "expected results[0].window to have the fields ['accuracy', 'balanced_accuracy', "
            "'kappa', 'auc', 'itr_bits_per_min'], got no ['kappa']",
        ),
        (
            lambda d: d["results"][0]["trial_ci"].update(auc=[0.5]),
            "expected results[0].trial_ci.auc to be a list of 2, got a list of 1",
        ),
        (
            lambda d: d["results"][0]["folds"][0].update(accuracy="high"),
            "expected results[0].folds[0].accuracy to be a finite number or null, got the "
            "string 'high'",
        ),
        # these were read (NaN and Infinity are tokens Python's json reads) and written into
        # the report as nan, inf, 3.5 trials, S-03, or raised a ValueError in the leak plot
        (
            lambda d: d["results"][0].update(fit_seconds=float("nan")),
            "expected results[0].fit_seconds to be a finite number, got nan",
        ),
        (
            lambda d: d["results"][0]["window"].update(accuracy=float("inf")),
            "expected results[0].window.accuracy to be a finite number or null, got inf",
        ),
        (
            lambda d: d["config"].update(window=float("-inf")),
            "expected config.window to be a finite number, got -inf",
        ),
        (
            lambda d: d["data"].update(n_trials=3.5),
            "expected data.n_trials to be an integer >= 0, got 3.5",
        ),
        (
            lambda d: d["data"].update(subject=-3),
            "expected data.subject to be an integer in 0..999, got -3",
        ),
        (
            lambda d: d["results"][0]["confusion_trial"][1].__setitem__(0, -2),
            "expected results[0].confusion_trial[1][0] to be an integer >= 0, got -2",
        ),
        (
            lambda d: d["data"].update(imagined_runs=["4"]),
            "expected data.imagined_runs[0] to be an integer in 1..14, got the string '4'",
        ),
        (
            lambda d: d["results"][0]["folds"][0].update(fold={}),
            "expected results[0].folds[0].fold to be a string, got an object",
        ),
        (
            lambda d: d["results"][0].update(folds=[]),
            "expected results[0].folds to be a non-empty list, got a list of 0",
        ),
        (
            lambda d: d["timing"].update(jobs="2"),
            "expected timing.jobs to be an integer >= 1, got the string '2'",
        ),
        (
            lambda d: d["data"].update(subject=None),
            "expected data.subject to be an integer in 0..999, got null",
        ),
        (lambda d: d.update(timing=[]), "expected timing to be an object, got a list of 0"),
    ],
)
def test_report_refuses_a_damaged_results_json_and_writes_nothing(
    results_json, tmp_path, change, message
):
    from humanlike.eeg.report import read_results

    data = json.loads(results_json.read_text())
    change(data)
    bad = tmp_path / "results.json"
    bad.write_text(json.dumps(data))
    with pytest.raises(DataFormatError) as e:
        read_results(bad)
    assert str(e.value) == f"{bad}: {message}"
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["eeg", "report", "--results", str(bad), "--out", str(out)])
    assert res.exit_code == 2 and f"Error: {bad}: {message}" in res.output, res.output
    assert not out.exists()


def test_report_refuses_json_too_deep_or_unreadable(tmp_path):
    """Both were tracebacks (RecursionError, PermissionError), not one error line."""
    import os

    from humanlike.eeg.report import read_results

    deep = tmp_path / "results.json"
    deep.write_text("[" * 100_000)
    with pytest.raises(DataFormatError) as e:
        read_results(deep)
    assert str(e.value) == (
        f"{deep}: expected the JSON written by humanlike eeg compare, got JSON nested too deep "
        f"to read"
    )
    if os.name == "posix" and os.geteuid() != 0:  # root reads a file without read permission
        deep.chmod(0)
        with pytest.raises(DataFormatError) as e:
            read_results(deep)
        assert str(e.value) == f"{deep}: cannot read the file: Permission denied"


def test_report_names_a_read_error_in_one_line(tmp_path, monkeypatch):
    """The OSError branch of read_results, which the permission test above cannot reach as root
    (CI): a read that fails is one DataFormatError line with the system's reason."""
    import errno
    from pathlib import Path

    from humanlike.eeg.report import read_results

    f = tmp_path / "results.json"
    f.write_text("{}")

    def refuse(self, *args, **kwargs):
        raise PermissionError(errno.EACCES, "Permission denied", str(self))

    monkeypatch.setattr(Path, "read_text", refuse)
    with pytest.raises(DataFormatError) as e:
        read_results(f)
    assert str(e.value) == f"{f}: cannot read the file: Permission denied"


def test_report_draws_an_interval_that_does_not_hold_its_estimate(results_json, tmp_path):
    """A percentile interval need not hold the estimate (few draws, ``n_boot=1``): the leak
    plot drew it as error bars and matplotlib refused the negative one (a ValueError).
    """
    from humanlike.eeg.report import read_results, write_report

    data = json.loads(results_json.read_text())
    acc = data["results"][0]["window"]["accuracy"]
    data["results"][0]["window_ci"]["accuracy"] = [acc + 0.01, acc + 0.02]
    src = tmp_path / "results.json"
    src.write_text(json.dumps(data))
    out = write_report(read_results(src), tmp_path / "out").parent
    assert (out / "leak.png").stat().st_size > 0
    assert json.loads((out / "results.json").read_text()) == data


def test_report_from_json_with_an_undefined_metric(results_json, tmp_path):
    """A NaN metric is stored as null; the report is written again from it (as '-', 'nan')."""
    data = json.loads(results_json.read_text())
    data["results"][0]["window"]["kappa"] = None
    data["results"][0]["window_ci"]["kappa"] = [None, None]
    bad = tmp_path / "results.json"
    bad.write_text(json.dumps(data))
    out = tmp_path / "out"
    res = CliRunner().invoke(main, ["eeg", "report", "--results", str(bad), "--out", str(out)])
    assert res.exit_code == 0, res.output
    row = next(r for r in (out / "results.csv").read_text().splitlines() if ",window," in r)
    assert ",nan,nan,nan," in row


def test_write_report_renders_before_writing(results_json, tmp_path):
    """A results dictionary the plots cannot be drawn from leaves no file behind."""
    from humanlike.eeg.report import read_results, write_report

    res = read_results(results_json)
    res["results"][0]["confusion_trial"] = [[1, 2]]  # not 2 x 2: the confusion plot fails
    out = tmp_path / "out"
    with pytest.raises(IndexError):
        write_report(res, out)
    assert not out.exists()


# --- eeg run with the imagined runs that are there ---


@pytest.fixture(scope="module")
def two_runs(tmp_path_factory):
    """Imagined runs 8 and 12 only (no run 4)."""
    pytest.importorskip("edfio")
    from humanlike.eeg.synthetic import synthetic_run, write_edf

    root = tmp_path_factory.mktemp("eeg2")
    for r in (8, 12):
        write_edf(synthetic_run(r, duration=42.0, seed=5), root / "S001" / f"S001R{r:02d}.edf")
    return root


def test_episode_trains_on_the_one_other_imagined_run_there(two_runs):
    from humanlike.eeg.episode import EpisodeConfig, run_episode

    rule = dict(threshold=0.6, dwell=1.0, hysteresis=0.0, refractory=2.0)
    cfg = EpisodeConfig(run=12, decoder="csp_lda", simulate_arm=False, **rule)
    res = run_episode(two_runs, cfg)
    assert res["train_runs"] == [8] and res["test_run"] == 12 and res["rule"] == rule
    assert res["selection"] == [] and res["selection_runs"] == []
    assert res["config"]["min_correct_per_min"] is None  # no selection: no constraint used
    with pytest.raises(InvalidInputError) as e:
        run_episode(two_runs, EpisodeConfig(run=12, decoder="csp_lda", simulate_arm=False))
    assert str(e.value) == (
        "Expected two or more training runs to choose the rule's ['threshold', 'dwell', "
        "'hysteresis', 'refractory'] on, got runs [8]; give them"
    )
    with pytest.raises(DataFormatError) as e:  # the held-out run's file is named
        run_episode(two_runs, EpisodeConfig(run=4, decoder="csp_lda", simulate_arm=False, **rule))
    assert "expected S001/S001R04.edf, not found" in str(e.value)


@pytest.mark.parametrize("duration", [2.0, 4.2])
def test_episode_duration_before_the_first_cue_is_refused_before_fitting(two_runs, duration):
    """It raised ValueError (zip() argument 2 is shorter) after the fit and the arm's run."""
    from humanlike.eeg.episode import EpisodeConfig, run_episode

    rule = dict(threshold=0.6, dwell=1.0, hysteresis=0.0, refractory=2.0)
    with pytest.raises(InvalidInputError) as e:
        run_episode(two_runs, EpisodeConfig(run=12, decoder="csp_lda", duration=duration, **rule))
    assert str(e.value) == (
        f"Expected a duration that reaches the first cue of run 12 (at 4.2 s), got {duration:g} s"
    )


def test_episode_object_wider_than_the_gripper_is_refused_before_fitting(two_runs):
    """A 10 cm object in the Panda's 8 cm opening: every close action failed, silently."""
    from humanlike.eeg.episode import EpisodeConfig, run_episode

    rule = dict(threshold=0.6, dwell=1.0, hysteresis=0.0, refractory=2.0)
    with pytest.raises(InvalidInputError) as e:
        run_episode(two_runs, EpisodeConfig(run=12, decoder="csp_lda", object_width=0.1, **rule))
    assert str(e.value) == (
        "Expected an object at most 0.08 m wide (the gripper's opening, 2 x its stroke of "
        "0.04 m), got 0.1 m"
    )


def test_episode_without_a_training_run(two_runs, tmp_path):
    import shutil

    from humanlike.eeg.episode import EpisodeConfig, run_episode

    (tmp_path / "S001").mkdir()
    shutil.copy(two_runs / "S001" / "S001R12.edf", tmp_path / "S001")
    rule = dict(threshold=0.6, dwell=1.0, hysteresis=0.0, refractory=2.0)
    with pytest.raises(InvalidInputError) as e:
        run_episode(tmp_path, EpisodeConfig(run=12, simulate_arm=False, **rule))
    assert str(e.value) == (
        "Expected run 12 and at least one other imagined run of subject S001, got runs [12]"
    )


def test_the_shipped_report_passes_the_checks_and_is_written_again_the_same():
    """The checks of read_results accept the shipped comparison (docs/eeg_report), whose
    report.md is written again from its results.json alone.
    """
    from pathlib import Path

    from humanlike.eeg.report import _markdown, read_results

    rep = Path(__file__).resolve().parents[1] / "docs" / "eeg_report"
    res = read_results(rep / "results.json")
    assert _markdown(res) == (rep / "report.md").read_text()
