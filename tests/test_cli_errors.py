"""The CLI's one error handler (issue 11): for every verb, a refused input is one line on stderr,
``Error: <what was expected>``, exit code 2, no traceback; and a bad output location is refused
before the verb starts its work (the work function is replaced by one that fails the test).
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner
from test_bad_input_io import UNWRITABLE, make_unwritable

from humanlike.cli import main
from humanlike.exceptions import ControlError, RobotModelError


def _run(args):
    return CliRunner().invoke(main, [str(a) for a in args])


def _refused(res, *fragments):
    """Exit code 2, one line on stderr that starts with 'Error: ' and holds each fragment."""
    assert res.exit_code == 2, (res.exit_code, res.output, res.exception)
    assert res.exception is None or isinstance(res.exception, SystemExit), res.exception
    lines = res.stderr.strip().splitlines()
    assert lines, res.output
    last = lines[-1]  # click's usage errors print "Usage: ..." lines before the error line
    assert last.startswith("Error: "), res.stderr
    if len(lines) > 1:
        assert lines[0].startswith("Usage: "), res.stderr
    assert "Traceback" not in res.output
    for f in fragments:
        assert f in last, (f, last)
    return last


@pytest.fixture
def no_work(monkeypatch):
    """Replace the functions that do a verb's work: reaching one fails the test."""

    def forbidden(*args, **kwargs):
        raise AssertionError("the work started before the output location was checked")

    import humanlike.cli.learning as learning_cli
    import humanlike.cli.op3 as op3_cli
    import humanlike.control.runner as runner_module
    import humanlike.demo as demo_module
    import humanlike.op3.train as train_module

    monkeypatch.setattr(runner_module, "run_scenario", forbidden)
    monkeypatch.setattr(learning_cli, "run_comparison", forbidden)
    monkeypatch.setattr(learning_cli, "fit_swivel", forbidden)
    monkeypatch.setattr(op3_cli, "generate_dataset", forbidden)
    monkeypatch.setattr(train_module, "run_training", forbidden)
    monkeypatch.setattr(demo_module, "run_demo", forbidden)


@pytest.fixture
def a_file(tmp_path):
    p = tmp_path / "a_file.txt"
    p.write_text("x")
    return p


# ------------------------------------------------------------------ the handler, per verb
def test_robots(monkeypatch):
    import humanlike.robots

    def broken():
        raise RobotModelError("robots folder damaged:\nexpected robots/<name>/model.urdf")

    monkeypatch.setattr(humanlike.robots, "available_robots", broken)
    last = _refused(_run(["robots"]), "robots folder damaged: expected robots/<name>/model.urdf")
    assert last == "Error: robots folder damaged: expected robots/<name>/model.urdf"


def test_simulate(monkeypatch, tmp_path):
    import humanlike.control.scenarios as scenarios

    def refuse(**kwargs):
        raise ControlError("expected a 7-DoF arm, got a 6-DoF one")

    monkeypatch.setattr(scenarios, "ScenarioConfig", refuse)
    _refused(_run(["simulate", "--out", tmp_path / "sim"]), "expected a 7-DoF arm")


def test_compare_refuses_a_recording_that_is_not_one(tmp_path):
    bad = tmp_path / "notes.csv"
    bad.write_text("hello,world\n1,2\n")
    _refused(
        _run(["compare", "--data", bad, "--out", tmp_path / "out", "--quick"]),
        "cannot tell the format",
    )


def test_fit_refuses_a_written_left_arm_under_the_default_side(tmp_path):
    """--side defaults to right: a left arm CSV whose name says no side is refused, not read
    as a right arm (its header comment says left)."""
    from humanlike.datasets import TASKS, generate_demonstration, write_arm_csv

    demo = generate_demonstration(TASKS[0], seed=0, n_samples=100)
    p = write_arm_csv(replace(demo, side="left"), tmp_path / "mine.csv")
    _refused(
        _run(["fit", "--data", p, "--out", tmp_path / "m.safetensors"]),
        "got mine.csv, whose header comment says side = left (line 3); pass side='left'",
    )
    assert not (tmp_path / "m.safetensors").exists()


def test_compare_bad_jobs(tmp_path, no_work):
    for jobs in ("-1", "0"):
        _refused(
            _run(["compare", "--jobs", jobs, "--out", tmp_path / "o"]),
            f"Invalid value for '--jobs': {jobs} is not in the range x>=1.",
        )


def test_fit_epochs_zero_is_refused_not_the_default(tmp_path, no_work):
    _refused(
        _run(["fit", "--epochs", "0", "--out", tmp_path / "m.safetensors"]),
        "Invalid value for '--epochs': 0 is not in the range x>=1.",
    )


def test_fit_epochs_reaches_the_training(tmp_path, monkeypatch):
    import humanlike.cli.learning as learning_cli

    seen = {}

    def capture(data, model, **kw):
        seen.update(kw)
        raise ControlError("stop here")

    monkeypatch.setattr(learning_cli, "fit_swivel", capture)
    _refused(_run(["fit", "--epochs", "1", "--out", tmp_path / "m.safetensors"]), "stop here")
    assert seen["max_epochs"] == 1


def test_op3_summary(tmp_path):
    _refused(_run(["op3", "summary", "--height", "90"]), "too small for Model 1")


@pytest.mark.parametrize(
    ("option", "value"),
    [("--n-images", "0"), ("--height", "0"), ("--width", "-3"), ("--seed", "-1")],
)
def test_op3_generate_bad_sizes(tmp_path, no_work, option, value):
    _refused(
        _run(["op3", "generate", option, value, "--out", tmp_path / "d.npz"]),
        f"Invalid value for '{option}': {value} is not in the range",
    )


@pytest.mark.parametrize(
    ("option", "value"), [("--threads", "0"), ("--epochs", "0"), ("--lookahead", "-1")]
)
def test_op3_train_bad_options(tmp_path, no_work, option, value):
    _refused(
        _run(["op3", "train", "--preset", "quick", option, value, "--out", tmp_path / "o"]),
        f"Invalid value for '{option}': {value} is not in the range",
    )


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        ("{not json", "expected the JSON written by humanlike op3 train, got invalid JSON"),
        ("[]", "expected a JSON object, got []"),
        (json.dumps({"joint": "yaw"}), "expected the field 'resolution', missing"),
    ],
)
def test_op3_report_on_a_corrupt_results_json(tmp_path, content, fragment):
    (tmp_path / "results.json").write_text(content)
    _refused(_run(["op3", "report", tmp_path]), str(tmp_path / "results.json"), fragment)
    assert not (tmp_path / "report.md").exists()


def test_op3_report_without_results_json(tmp_path):
    _refused(_run(["op3", "report", tmp_path]), "results.json not found")


# ------------------------------------------------------------------ output locations
def _out_cases(tmp_path, a_file):
    missing = tmp_path / "no"
    parent = "Expected the parent folder of --out"
    return [
        # (argv, fragment of the message): click refuses a file for a folder and the reverse,
        # humanlike a missing or unusable parent folder
        (["compare", "--quick", "--out", a_file], f"Directory '{a_file}' is a file."),
        (["compare", "--quick", "--out", missing / "o"], f"{parent} '{missing / 'o'}' to exist"),
        (["fit", "--out", missing / "m.safetensors"], f"got no folder '{missing}'"),
        (["fit", "--out", tmp_path], f"File '{tmp_path}' is a directory."),
        (["fit", "--out", a_file / "m.safetensors"], f"got no folder '{a_file}'"),
        (["op3", "generate", "--out", missing / "d.npz"], f"got no folder '{missing}'"),
        (["op3", "generate", "--out", tmp_path], f"File '{tmp_path}' is a directory."),
        (["op3", "train", "--preset", "quick", "--out", missing / "o"], f"{parent} '"),
        (["op3", "train", "--preset", "quick", "--out", a_file], "is a file."),
        (["demo", "--out", missing / "r"], f"got no folder '{missing}'"),
        (["demo", "--out", a_file], f"Directory '{a_file}' is a file."),
    ]


@pytest.mark.parametrize("case", range(11))
def test_a_bad_output_location_is_refused_before_the_work(tmp_path, a_file, no_work, case):
    args, fragment = _out_cases(tmp_path, a_file)[case]
    _refused(_run(args), fragment)
    assert not (tmp_path / "no").exists()


def test_fit_card_location_is_checked_first(tmp_path, no_work):
    (tmp_path / "m.md").mkdir()  # the card's place is taken by a folder
    _refused(
        _run(["fit", "--card", "--out", tmp_path / "m.safetensors"]),
        "Expected --card to be a file name",
    )


@pytest.fixture
def restore_modes(tmp_path):
    yield
    for p in [tmp_path, *tmp_path.rglob("*")]:
        if p.is_dir():
            p.chmod(0o755)


VERBS = {
    "compare": ("o", []),
    "fit": ("m.safetensors", []),
    "op3 generate": ("d.npz", []),
    "op3 train": ("o", ["--preset", "quick"]),
    "demo": ("r", []),
    "simulate": ("s", []),
}


@pytest.mark.parametrize("how", UNWRITABLE)
@pytest.mark.parametrize("verb", list(VERBS))
def test_an_unwritable_output_folder_is_refused_before_the_work(
    tmp_path, monkeypatch, no_work, restore_modes, verb, how
):
    # CI runs as root: the "kernel" (/sys) and "probe" (file creation refused) ways run there
    ro = make_unwritable(how, tmp_path, monkeypatch)
    name, extra = VERBS[verb]
    last = _refused(_run([*verb.split(), *extra, "--out", ro / name]), "which cannot be written")
    assert last == (
        f"Error: Expected --out in a writable folder, got {str(ro)!r}, which cannot be written "
        "(Permission denied)"
    )


def test_simulate_refuses_an_output_under_a_file(tmp_path, a_file, no_work):
    _refused(_run(["simulate", "--out", a_file / "s"]), "Expected the parent folder of --out")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--seed", "-1"], "Invalid value for '--seed': -1 is not in the range x>=0."),
        (["--duration", "-1"], "Invalid value for '--duration': Expected --duration in (0, inf)"),
        (["--duration", "0"], "Invalid value for '--duration': Expected --duration in (0, inf)"),
        (
            ["--duration", "nan"],
            "Invalid value for '--duration': Expected --duration to be a finite scalar, got nan",
        ),
        (
            ["--scenario", "teleop", "--teleop-offset", "nan", "nan", "nan"],
            "Invalid value for '--teleop-offset': Expected --teleop-offset to be a finite scalar",
        ),
        (
            ["--scenario", "impedance", "--force", "inf"],
            "Invalid value for '--force': Expected --force to be a finite scalar, got inf",
        ),
    ],
)
def test_simulate_bad_numbers(tmp_path, no_work, args, message):
    # issue 11, section 5: --duration -1 exited 0 with null metrics, nan and -1 seeds crashed
    _refused(_run(["simulate", *args, "--out", tmp_path / "s"]), message)
    assert not (tmp_path / "s").exists()


def test_compare_bad_folds_names_the_option(tmp_path, no_work, monkeypatch):
    import humanlike.cli.learning as learning_cli
    from humanlike.learning import evaluation

    def forbidden(*args, **kwargs):
        raise AssertionError("the work started before the folds were checked")

    # the real run_comparison, which refuses the folds before it runs a job, on three short
    # recordings (the synthetic default data would take seconds to generate)
    monkeypatch.setattr(learning_cli, "run_comparison", evaluation.run_comparison)
    monkeypatch.setattr(evaluation, "run_jobs", forbidden)
    from humanlike.datasets import Demonstration, write_arm_csv

    data = tmp_path / "data"
    data.mkdir()
    n = 60
    t = np.arange(n) * 0.01
    S, E, W = np.zeros((n, 3)), np.tile([0.05, 0.05, -0.3], (n, 1)), np.zeros((n, 3))
    W[:, 0], W[:, 1], W[:, 2] = 0.3, 0.1 * np.sin(3 * t), -0.35
    for name in ("a", "b", "c"):
        write_arm_csv(Demonstration(t, S, E, W, name=name), data / f"{name}.csv")
    args = ["compare", "--data", data, "--quick", "--folds", "1", "--out", tmp_path / "o"]
    _refused(_run(args), "Expected 2 <= folds <= 3 recordings, got 1")


def test_a_command_refused_after_the_check_leaves_no_empty_out_folder(tmp_path):
    # the model file is checked after --out (nav eval), and compare's labels after its --out
    out = tmp_path / "eval"
    _refused(_run(["nav", "eval", "--model", tmp_path / "missing.safetensors", "--out", out]))
    assert not out.exists()
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "x.csv").write_text("t,a\n0,1\n")
    kept = tmp_path / "kept"
    kept.mkdir()
    _refused(_run(["compare", "--data", tmp_path / "data", "--out", kept]))
    assert kept.is_dir()  # it was the user's: kept


def test_python_m_prints_one_line_and_exits_2(tmp_path):
    (tmp_path / "results.json").write_text("{broken")
    r = subprocess.run(
        [sys.executable, "-m", "humanlike.cli", "op3", "report", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("Error: "), r.stderr
    assert "invalid JSON" in r.stderr and r.stdout == ""
