"""Refusals of the swivel models' public paths that the review of the learning area found open.

A single sample with a wrist on the shoulder or entries over 1e150 gave a silent NaN on a
residual model where the batch refused; empty batches, bad save paths and member lists, bad
``adapt`` options; ``compare`` and ``fit`` options that were checked late or ignored.
"""

from __future__ import annotations

import numpy as np
import pytest
import torch
from test_bad_input_api import _recording

from humanlike.exceptions import DegenerateGeometryError, InvalidInputError

torch.set_num_threads(1)

HUGE = (
    "Expected the entries of x within 1e+150 in magnitude (larger ones overflow), got 1e+200 at [0]"
)
ON_SHOULDER = "Expected the wrist off the shoulder, got it on at [0]"


@pytest.fixture(scope="module")
def human():
    from humanlike.learning import load_swivel

    return load_swivel("human")  # a residual ensemble: its comfort prior gives the NaN


# ------------------------------------------------------------------ no silent NaN
@pytest.mark.parametrize("std", [False, True])
def test_one_sample_on_the_shoulder_is_refused_like_the_batch(human, std):
    for x in (np.zeros(6), np.zeros((1, 6))):
        with pytest.raises(DegenerateGeometryError) as exc:
            human.predict(x, return_std=std)
        assert str(exc.value) == ON_SHOULDER


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.parametrize("std", [False, True])
def test_one_huge_sample_is_refused_like_the_batch(human, std):
    x = np.array([1e200, 0, 0, 0, 0, 0])
    for a in (x, x[None]):
        with pytest.raises(InvalidInputError) as exc:
            human.predict(a, return_std=std)
        assert str(exc.value) == HUGE
    # finite entries whose sum overflows are not called NaN/inf
    with pytest.raises(InvalidInputError, match=r"^Expected the entries of x within 1e\+150"):
        human.predict(np.full(6, 1e308))


@pytest.mark.parametrize("std", [False, True])
def test_predict_pose_on_the_shoulder_or_huge_is_refused(human, std):
    R = np.eye(3)
    for side in ("right", "left"):
        with pytest.raises(DegenerateGeometryError) as exc:
            human.predict_pose(np.zeros(3), R, side=side, return_std=std)
        assert str(exc.value) == "Expected the wrist off the shoulder, got |position| = 0 m"
        with pytest.raises(InvalidInputError) as exc2:
            human.predict_pose(np.array([1e200, 0, 0]), R, side=side, return_std=std)
        assert str(exc2.value) == (
            "Expected the entries of the hand pose within 1e+150 in magnitude (larger ones "
            "overflow), got 1e+200"
        )
    # a good pose still works on both paths, and the left arm is still mirrored
    p = np.array([0.2, -0.1, -0.35])
    assert np.isfinite(human.predict_pose(p, R))
    psi, sd = human.predict_pose(p, R, side="left", return_std=True)
    assert np.isfinite(psi) and sd > 0


@pytest.mark.parametrize("std", [False, True])
def test_pose_predictor_names_the_cause_of_a_nan(human, std):
    f = human.pose_predictor(return_std=std)
    with pytest.raises(DegenerateGeometryError) as exc:
        f(np.zeros(3), np.eye(3))
    assert str(exc.value) == (
        "Expected the mapped wrist off the shoulder, got position [0.0, 0.0, 0.0]"
    )
    with pytest.raises(InvalidInputError) as exc2:
        f(np.array([1e200, 0.0, 0.0]), np.eye(3))
    assert str(exc2.value) == (
        "Expected the entries of the hand pose within 1e+150 in magnitude (larger ones "
        "overflow), got 1e+200"
    )
    with pytest.raises(InvalidInputError) as exc3:
        f(np.array([np.nan, 0.0, 0.0]), np.eye(3))
    assert str(exc3.value) == "Expected a finite hand pose, got NaN/inf"


def test_an_empty_batch_is_refused(human):
    with pytest.raises(InvalidInputError) as exc:
        human.predict(np.zeros((0, 6)))
    assert str(exc.value) == "Expected at least one input row in x, got shape (0, 6)"


# ------------------------------------------------------------------ compare: checked before work
@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"select": {"head": ["cos"]}}, "Expected head in ('angle', 'sincos'), got 'cos'"),
        ({"select": {"head": ["angle", "sincos"], "foo": [1, 2]}}, None),
        (
            {"config": {"base": "prior"}},
            "Expected 6-D pose inputs for base='prior' (the comfort prior needs the hand "
            "orientation), got position-only inputs",
        ),
        (
            {"select": {"base": ["none", "prior"]}},
            "Expected 6-D pose inputs for base='prior' (the comfort prior needs the hand "
            "orientation), got position-only inputs",
        ),
    ],
)
def test_compare_refuses_bad_choices_before_any_fit(tmp_path, kw, message):
    from humanlike.learning.evaluation import run_comparison

    demos = [_recording(n, "s1", 100) for n in ("reach", "wipe", "drink")]
    out = tmp_path / "out"
    with pytest.raises(InvalidInputError) as exc:
        run_comparison(demos, models=["ffnn"], quick=True, progress=False, out_dir=out, **kw)
    if message is None:
        assert str(exc.value).startswith("Unknown ffnn config option(s) ['foo']; expected some of")
    else:
        assert str(exc.value) == message
    assert not out.exists()  # no folder, no .compare-cache: nothing ran


# ------------------------------------------------------------------ no raw Python exceptions
@pytest.mark.parametrize(("path", "got"), [(123, "int"), (None, "NoneType"), (b"x", "bytes")])
def test_save_refuses_a_path_that_is_not_one(human, path, got):
    with pytest.raises(InvalidInputError) as exc:
        human.save(path)
    assert str(exc.value) == f"Expected path as a file name (str or os.PathLike), got {got}"


def test_from_members_refuses_what_is_not_a_list_of_models():
    from humanlike.learning import SwivelModel

    for value, got in ((None, "NoneType"), (5, "int"), ("abc", "str")):
        with pytest.raises(InvalidInputError) as exc:
            SwivelModel.from_members(value)  # type: ignore[arg-type]
        assert str(exc.value) == f"Expected models as a sequence of SwivelModel, got {got}"
    with pytest.raises(InvalidInputError) as exc:
        SwivelModel.from_members([1, "a"])  # type: ignore[list-item]
    assert str(exc.value) == "Expected SwivelModel members, got ['int', 'str']"


def test_adapt_refuses_a_file_name_a_negative_seed_and_zero_epochs(human):
    with pytest.raises(InvalidInputError) as exc:
        human.adapt("path.csv")  # type: ignore[arg-type]
    assert str(exc.value) == (
        "Expected one or more Demonstration objects to adapt to (read files with "
        "humanlike.datasets.load_demonstrations), got str"
    )
    with pytest.raises(InvalidInputError) as exc:
        human.adapt([], seed=-1)
    assert str(exc.value) == "Expected seed an integer in 0..9223372036854775807, got -1"
    for method in ("finetune", "offset+finetune"):
        with pytest.raises(InvalidInputError) as exc:
            human.adapt([], epochs=0, method=method)
        assert str(exc.value) == (f"Expected epochs an integer >= 1 for method {method!r}, got 0")
    with pytest.raises(InvalidInputError, match=r"^Expected one or more Demonstration"):
        human.adapt([], epochs=0, method="offset")  # epochs unused: the data is refused


# ------------------------------------------------------------------ fit: no option ignored
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ["--init", "human", "--model", "ffnn", "--epochs", "3", "--head", "angle",
             "--set", "max_epochs=2"],
            "Error: --init adapts the given model as it is; --model, --epochs, --head, --set "
            "would be ignored: leave them out",
        ),
        (
            ["--init", "human", "--early-stopping", "--ensemble", "1"],
            "Error: --init adapts the given model as it is; --early-stopping, --ensemble would "
            "be ignored: leave them out",
        ),
        (
            ["--seconds", "20"],
            "Error: --seconds is the motion budget of --init; without --init it would be "
            "ignored: leave it out",
        ),
        (
            ["--card-eval", "subject"],
            "Error: --card-eval evaluates for the model card; without --card it would be "
            "ignored: give --card too",
        ),
        (
            ["--init", "human", "--seed", "-1"],
            "Error: Invalid value for '--seed': -1 is not in the range x>=0.",
        ),
    ],
)  # fmt: skip
def test_fit_refuses_options_it_would_ignore(tmp_path, args, message):
    from click.testing import CliRunner

    from humanlike.cli import main

    out = tmp_path / "m.safetensors"
    res = CliRunner().invoke(main, ["fit", "--data", str(tmp_path), *args, "--out", str(out)])
    assert res.exit_code == 2, res.output
    assert res.output.strip().splitlines()[-1] == message
    assert not out.exists()


# ------------------------------------------------------------------ model cards say what is so
@pytest.fixture(scope="module")
def small():
    return [_recording(f"r{i}", f"s{i}", 300) for i in range(3)]


def _frames_line(model, tmp_path) -> str:
    from humanlike.learning.card import write_model_card

    card = write_model_card(model, tmp_path / "m.md", data=None).read_text()
    return next(line for line in card.splitlines() if "training frames" in line)


def test_the_card_names_the_frames_the_training_used(small, tmp_path):
    from humanlike.learning import fit_swivel

    every = fit_swivel(small, "ffnn", max_epochs=1, train_rate_hz=5.0, train_min_frames=10**6)
    n = every.train_info_["n_eligible"]
    assert every.train_info_["n_kept"] == every.train_info_["n_train"] == n
    # train_min_frames kept every frame: "at most 5.0 frames per second" was wrong
    assert f"training frames (every one of the {n} well-conditioned frames)" in _frames_line(
        every, tmp_path
    )
    thin = fit_swivel(small, "ffnn", max_epochs=1, train_rate_hz=5.0, train_min_frames=1)
    k = thin.train_info_["n_kept"]
    assert 0 < k < n == thin.train_info_["n_eligible"]
    assert (
        f"training frames ({k} of the {n} well-conditioned frames, thinned to at most 5.0 per "
        "second of each recording, at least 1 in all)"
    ) in _frames_line(thin, tmp_path)


def test_a_calibrated_single_network_stores_no_spread_scale(small):
    from humanlike.learning import fit_swivel
    from humanlike.learning.ensemble import circular_stats

    assert np.array_equal(circular_stats(np.array([[0.1, -2.0, 3.0]]))[1], np.zeros(3))
    m = fit_swivel(small, "ffnn", max_epochs=1, calibrate=True, calibration_folds=2)
    assert m.n_members == 1 and m.uncertainty_["a"] == 0.0  # it was 2.6e7 times a rounding
    assert m.uncertainty_["b"] > 0
    _, sd = m.predict(small[0].features()[:5], return_std=True)
    np.testing.assert_array_equal(sd, m.uncertainty_["b"])


@pytest.mark.slow
def test_ship_human_model_quick_attaches_no_evaluation(tmp_path):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    if not (root.parent / "shared" / "data" / "ue_adl").is_dir():
        pytest.skip("needs ../shared/data/ue_adl")
    script = root / "examples" / "ship_human_model.py"
    subprocess.run([sys.executable, str(script), "--quick", "--out", str(tmp_path)], check=True)
    card = (tmp_path / "human.md").read_text()
    assert "Held-out evaluation" not in card and "0.1729" not in card
    assert "No held-out evaluation is attached (--quick, or no --results file)." in card


# ------------------------------------------------------------------ messages that say what is so
def test_fit_swivel_names_every_model_it_accepts():
    from humanlike.learning import fit_swivel

    with pytest.raises(InvalidInputError) as exc:
        fit_swivel(None, model="xyz")
    assert str(exc.value) == (
        "Expected model in ('dcnn', 'ffnn', 'cfnn', 'lstm', 'prior'), got 'xyz'"
    )


def test_the_forward_example_is_not_the_default_down():
    from click.testing import CliRunner

    from humanlike.cli import main

    res = CliRunner().invoke(main, ["fit", "--help"], terminal_width=200)
    text = " ".join(res.output.split())
    assert "e.g. 0,1,0 (default: the file's x axis made horizontal)" in text
    assert "forward direction in single-arm (arm CSV) files, e.g. 0,0,-1" not in text


def test_compare_quick_trains_fewer_epochs_than_the_defaults():
    from humanlike.datasets import Fold
    from humanlike.learning.evaluation import QUICK_EPOCHS, make_jobs
    from humanlike.learning.models import MODEL_KINDS
    from humanlike.learning.training import make_config

    jobs = make_jobs(MODEL_KINDS, [Fold("f", [0], [1])], 1, quick=True)
    for job in jobs:  # "few epochs": each model's quick run is shorter than its default one
        kind = job["model"]
        assert job["config"]["max_epochs"] == QUICK_EPOCHS[kind]
        assert QUICK_EPOCHS[kind] <= make_config(kind).max_epochs // 2, kind
