"""Bad inputs at the prediction entry points and the fold options (issue 11, sections 3, 4, 6).

Strings, dicts, ragged lists and complex numbers into ``ComfortPrior.predict`` /
``predict_pose`` and ``SwivelModel.predict`` / ``predict_pose``; inputs so large that the
compiled prior overflows; the fold messages of a comparison. Cases whose fix lies outside the
files of this suite's owner are ``xfail(strict=True)`` with the owner area in the reason: they
fail today and turn the suite red the day they are fixed, so that the mark is removed then.
"""

from __future__ import annotations

import numpy as np
import pytest

from humanlike.datasets import ComfortPrior, Demonstration, group_folds
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError

# (value, the end of the message of humanlike._checks.as_real_array)
NOT_NUMBERS = {
    "text": ("abc", "got str"),
    "dict": ({"x": 1.0}, "got dict"),
    "ragged": ([[0.1, 0.2], [0.3]], "got list"),
    "text entries": ([["0.1"] * 6], "got an array of <U3"),
    "complex": (np.full(6, 0.1) + 1e-3j, "got complex values (the imaginary part would be lost)"),
}
POSITION = np.array([0.2, -0.1, -0.35])  # [m] a wrist below and in front of the shoulder


@pytest.fixture(scope="module")
def prior():
    return ComfortPrior()


# ------------------------------------------------------------------ the comfort prior
@pytest.mark.parametrize("case", sorted(NOT_NUMBERS))
def test_prior_predict_refuses_what_is_not_numbers(prior, case):
    value, got = NOT_NUMBERS[case]
    with pytest.raises(InvalidInputError) as exc:
        prior.predict(value)
    assert str(exc.value) == f"Expected x to be a numeric array of shape (6,) or (n, 6), {got}"


@pytest.mark.parametrize("case", sorted(NOT_NUMBERS))
def test_prior_predict_pose_refuses_what_is_not_numbers(prior, case):
    value, got = NOT_NUMBERS[case]
    if case == "complex":
        value = POSITION + 1e-3j
    with pytest.raises(InvalidInputError) as exc:
        prior.predict_pose(value, np.eye(3))
    assert str(exc.value) == f"Expected position to be a numeric array of shape (3,) [m], {got}"
    with pytest.raises(InvalidInputError, match=r"^Expected rotation to be a numeric array"):
        prior.predict_pose(POSITION, value if case != "complex" else np.eye(3) + 0j)


def test_prior_inputs_too_large_are_refused_not_called_a_wrist_on_the_shoulder(prior):
    # 1e200 m overflowed the kernel's norms: "Expected the wrist off the shoulder" was wrong
    x = np.tile([0.2, -0.1, -0.35, 0.1, 0.2, 0.3], (3, 1))
    x[1, 0] = 1e200
    with pytest.raises(InvalidInputError) as exc:
        prior.predict(x)
    assert str(exc.value) == (
        "Expected the entries of x within 1e+150 in magnitude (larger ones overflow), got 1e+200 "
        "at [1]"
    )
    x[1, 0] = 1e100  # finite and representable: the wrist is clipped to the reach
    assert np.all(np.isfinite(prior.predict(x)))
    with pytest.raises(InvalidInputError, match=r"^Expected the entries of the hand pose within"):
        prior.predict_pose(POSITION * 1e200, np.eye(3))
    # a wrist on the shoulder is still that
    x[1, :3] = 0.0
    with pytest.raises(
        DegenerateGeometryError, match=r"wrist off the shoulder, got it on at \[1\]"
    ):
        prior.predict(x)


# ------------------------------------------------------------------ the swivel models
@pytest.fixture(scope="module")
def model():
    import torch

    from humanlike.learning import load_swivel

    torch.set_num_threads(1)
    return load_swivel("human")


@pytest.mark.parametrize("case", ["complex", "dict", "ragged", "text"])
def test_swivel_model_predict_refuses_what_is_not_numbers(model, case):
    value, _ = NOT_NUMBERS[case]
    with pytest.raises(InvalidInputError, match=r"^Expected x to "):
        model.predict(value)


@pytest.mark.parametrize("case", ["complex", "dict", "text"])
def test_swivel_model_predict_pose_refuses_what_is_not_numbers(model, case):
    value = POSITION + 1e-3j if case == "complex" else NOT_NUMBERS[case][0]
    with pytest.raises(InvalidInputError, match=r"^Expected position to "):
        model.predict_pose(value, np.eye(3))


def test_swivel_model_refusals_that_hold(model):
    with pytest.raises(InvalidInputError, match=r"^Expected x to have shape \(6,\) or \(n, 6\)"):
        model.predict(np.zeros((2, 5)))
    with pytest.raises(InvalidInputError, match=r"^Expected finite inputs x, got NaN/inf"):
        model.predict(np.full(6, np.nan))
    with pytest.raises(InvalidInputError, match=r"^Expected arm_length in \(0, inf\) \[m\], got 0"):
        model.predict_pose(POSITION, np.eye(3), arm_length=0)


def test_load_swivel_refuses_a_path_that_is_not_one():
    from humanlike.exceptions import HumanlikeError
    from humanlike.learning import load_swivel

    with pytest.raises(HumanlikeError, match="5"):
        load_swivel(5)  # type: ignore[arg-type]


# ------------------------------------------------------------------ folds of a comparison
def _recording(name: str, subject: str, n: int) -> Demonstration:
    """A short recording of a bent arm (no generator run: the fold checks need none)."""
    t = np.arange(n) * 0.01
    a = 0.3 * np.sin(3 * t)
    S = np.zeros((n, 3))
    E = np.column_stack([np.full(n, 0.05), 0.05 * np.cos(a), np.full(n, -0.3)])
    W = np.column_stack([np.full(n, 0.3), 0.1 * np.sin(a), np.full(n, -0.35)])
    return Demonstration(t, S, E, W, name=name, subject=subject)


@pytest.fixture(scope="module")
def demos():
    return [_recording(name, "s1", 100) for name in ("reach", "wipe", "drink", "pour", "lift")]


def test_the_fold_messages_name_what_is_missing(demos, tmp_path):
    """Issue 11, section 6: "Expected 2 <= folds <= 1 recordings, got None" is gone.

    That was one recording and no ``folds``: a single recording is now cut into segments,
    and each impossible case says what it needed, before any work.
    """
    from humanlike.learning.evaluation import run_comparison

    with pytest.raises(InvalidInputError) as exc:
        group_folds(demos[:1])
    assert str(exc.value) == "Expected at least 2 recordings to leave one out, got 1"
    run = {"models": ["ffnn"], "quick": True, "progress": False}
    with pytest.raises(InvalidInputError) as exc:
        run_comparison(demos[0].select(slice(0, 15)), out_dir=tmp_path / "a", **run)
    assert str(exc.value) == (
        "Expected a recording of at least 20 samples to split into segments (2 or more, 10 "
        "samples each at least), got 'reach' of 15 samples"
    )
    with pytest.raises(InvalidInputError) as exc:
        run_comparison(demos[:1], split="subject", out_dir=tmp_path / "b", **run)
    assert str(exc.value) == "Expected at least 2 subjects (s1) to leave one out, got 1"
    with pytest.raises(InvalidInputError) as exc:
        run_comparison(demos[:1], folds=1, out_dir=tmp_path / "c", **run)
    assert str(exc.value) == (
        "Expected k segments with 2 <= k <= 10 (10 samples each at least) for 'reach' of 100 "
        "samples, got 1"
    )
    assert not any(tmp_path.iterdir())  # refused before the output folder was made


def test_group_folds_names_the_caller_s_option(demos):
    with pytest.raises(InvalidInputError) as exc:
        group_folds(demos[:3], k=1, name="folds")
    assert str(exc.value) == "Expected 2 <= folds <= 3 recordings, got 1"
    with pytest.raises(InvalidInputError) as exc:
        group_folds(demos[:3], k=9)
    assert str(exc.value) == "Expected 2 <= k <= 3 recordings, got 9"


def test_run_comparison_names_folds(demos, tmp_path):
    from humanlike.learning.evaluation import run_comparison

    with pytest.raises(InvalidInputError) as exc:
        run_comparison(demos[:3], models=["ffnn"], folds=1, quick=True, out_dir=tmp_path / "o")
    assert str(exc.value) == "Expected 2 <= folds <= 3 recordings, got 1"
