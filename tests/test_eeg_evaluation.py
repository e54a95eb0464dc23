"""Splits without leakage, the leaky one that shows it, and the metrics with their intervals."""

from __future__ import annotations

import numpy as np
import pytest

from humanlike.eeg.metrics import bootstrap_intervals, itr_bits_per_min, scores, trial_probabilities
from humanlike.eeg.splits import grouped_by_trial, leave_one_run_out, random_windows
from humanlike.exceptions import InvalidInputError

# 3 runs x 10 trials x 5 windows, classes alternating per trial
RUN = np.repeat([4, 8, 12], 50)
TRIAL = np.repeat(np.arange(30), 5)
Y = (TRIAL % 2).astype(int)


def test_leave_one_run_out():
    folds = leave_one_run_out(RUN)
    assert [f.name for f in folds] == ["run 4", "run 8", "run 12"]
    for f in folds:
        assert set(RUN[f.test].tolist()) == {int(f.name.split()[1])}
        assert not set(RUN[f.train].tolist()) & set(RUN[f.test].tolist())
    with pytest.raises(InvalidInputError, match="at least 2 runs"):
        leave_one_run_out(np.full(5, 4))


def test_grouped_by_trial_keeps_trials_whole_and_balanced():
    folds = grouped_by_trial(TRIAL, Y, k=5, seed=0)
    tested = np.concatenate([f.test for f in folds])
    assert sorted(tested.tolist()) == list(range(len(Y)))  # each window tested once
    for f in folds:
        assert not set(TRIAL[f.train].tolist()) & set(TRIAL[f.test].tolist())
        assert set(Y[f.test].tolist()) == {0, 1}
    with pytest.raises(InvalidInputError, match="at least 20 trials of class 0"):
        grouped_by_trial(TRIAL, Y, k=20)


def test_random_windows_split_shares_trials_the_leak():
    folds = random_windows(len(Y), k=5, seed=0)
    shared = [len(set(TRIAL[f.train].tolist()) & set(TRIAL[f.test].tolist())) for f in folds]
    assert min(shared) > 0
    assert sorted(np.concatenate([f.test for f in folds]).tolist()) == list(range(len(Y)))


def test_scores_against_sklearn():
    sk = pytest.importorskip("sklearn.metrics")
    rng = np.random.default_rng(0)
    y = rng.integers(0, 2, 200)
    p = np.clip(0.3 * y + rng.uniform(0, 0.7, 200), 0, 1)
    p[:10] = 0.5  # ties
    s = scores(y, p, 2.0)
    pred = (p >= 0.5).astype(int)
    assert s["accuracy"] == pytest.approx(sk.accuracy_score(y, pred))
    assert s["balanced_accuracy"] == pytest.approx(sk.balanced_accuracy_score(y, pred))
    assert s["kappa"] == pytest.approx(sk.cohen_kappa_score(y, pred))
    assert s["auc"] == pytest.approx(sk.roc_auc_score(y, p))


def test_itr():
    assert itr_bits_per_min(1.0, 60.0) == pytest.approx(1.0)  # 1 bit per decision, 1 a minute
    assert itr_bits_per_min(0.5, 4.1) == 0.0 and itr_bits_per_min(0.3, 4.1) == 0.0
    # Wolpaw at P = 0.8, N = 2: 1 + 0.8 log2 0.8 + 0.2 log2 0.2 = 0.2781 bits
    assert itr_bits_per_min(0.8, 4.1) == pytest.approx(0.27807 * 60 / 4.1, rel=1e-4)
    with pytest.raises(InvalidInputError, match="decision time > 0"):
        itr_bits_per_min(0.8, 0.0)


def test_trial_bootstrap_interval():
    rng = np.random.default_rng(1)
    p = np.clip(0.5 + (Y - 0.5) * 0.4 + rng.normal(0, 0.3, len(Y)), 0, 1)
    ci = bootstrap_intervals(Y, p, TRIAL, 2.0, n_boot=300, seed=0)
    s = scores(Y, p, 2.0)
    for m in ("accuracy", "kappa", "auc"):
        assert ci[m][0] <= s[m] <= ci[m][1]
    # windows of a trial move together: the interval over trials is wider than over windows
    ci_w = bootstrap_intervals(Y, p, np.arange(len(Y)), 2.0, n_boot=300, seed=0)
    ty, tp, ids = trial_probabilities(Y, p, TRIAL)
    assert len(ids) == 30 and np.all(ty == ids % 2)
    assert ci["accuracy"][1] - ci["accuracy"][0] > 0.8 * (ci_w["accuracy"][1] - ci_w["accuracy"][0])


@pytest.mark.parametrize("seed", [0, 3])
def test_weighted_bootstrap_equals_resampling_the_trials(seed):
    from humanlike.eeg.metrics import _bootstrap_by_resampling

    rng = np.random.default_rng(seed)
    trial = np.repeat(np.arange(12), 3)  # few trials: some draws hold one class and are skipped
    y = np.repeat(rng.integers(0, 2, 12), 3)
    p = np.round(rng.random(trial.size), 1)  # ties, and windows at exactly 0.5
    p[:3] = 0.5
    fast = bootstrap_intervals(y, p, trial, 4.1, n_boot=400, seed=seed)
    slow = _bootstrap_by_resampling(y, p, trial, 4.1, n_boot=400, seed=seed)
    assert fast.keys() == slow.keys()
    for m in fast:
        assert fast[m] == pytest.approx(slow[m], abs=1e-12), m


@pytest.mark.parametrize(
    ("y", "p1", "message"),
    [
        (
            [0, 1, 0, 1],
            [0.2, 0.8, 0.4, np.nan],
            "Expected probabilities in [0, 1], got nan at index 3",
        ),
        (
            [0, 1, 0, 1],
            [0.2, 1.2, 0.4, 0.6],
            "Expected probabilities in [0, 1], got 1.2 at index 1",
        ),
        ([0, 2, 0, 1], [0.2, 0.8, 0.4, 0.6], "Expected labels 0 and 1, got 2"),
        ([0, 0.7, 0, 1], [0.2, 0.8, 0.4, 0.6], "Expected labels 0 and 1, got 0.7"),
    ],
)
def test_scores_refuse_what_they_would_miscount(y, p1, message):
    """A NaN probability was scored as a prediction of class 0, a label 2 as a third class and
    0.7 as 0, each without a word.
    """
    for f in (
        lambda: scores(np.array(y), np.array(p1), 2.0),
        lambda: bootstrap_intervals(np.array(y), np.array(p1), np.arange(4), 2.0, n_boot=5),
        lambda: trial_probabilities(np.array(y), np.array(p1), np.arange(4)),
    ):
        with pytest.raises(InvalidInputError) as e:
            f()
        assert str(e.value) == message


def test_trial_probabilities_and_bootstrap_refuse_mismatched_groups():
    y, p = np.array([0, 0, 1, 1]), np.array([0.2, 0.3, 0.7, 0.9])
    with pytest.raises(InvalidInputError) as e:  # the first window's label was taken
        trial_probabilities(y, p, np.array([0, 1, 1, 2]))
    assert str(e.value) == "Expected one label per trial, got both in trial 1"
    with pytest.raises(InvalidInputError) as e:
        trial_probabilities(y, p, np.array([0, 1]))
    assert str(e.value) == "Expected trial ids of the shape of the labels (4,), got (2,)"
    with pytest.raises(InvalidInputError) as e:
        bootstrap_intervals(y, p, np.array([0, 1]), 2.0)
    assert str(e.value) == "Expected groups of the shape of the labels (4,), got (2,)"
    with pytest.raises(InvalidInputError) as e:
        bootstrap_intervals(y, p, np.arange(4), 2.0, n_boot=0)
    assert str(e.value) == "Expected n_boot an integer >= 1, got 0"


def test_splits_refuse_fold_counts_they_cannot_make():
    """k=1 gave one fold with nothing to train on; k=0 raised ZeroDivisionError (grouped) or
    numpy's ValueError (random); a negative seed numpy's ValueError.
    """
    for k in (0, 1):
        with pytest.raises(InvalidInputError) as e:
            grouped_by_trial(TRIAL, Y, k)
        assert str(e.value) == f"Expected k an integer >= 2, got {k}"
        with pytest.raises(InvalidInputError) as e:
            random_windows(TRIAL.size, k)
        assert str(e.value) == f"Expected k an integer >= 2, got {k}"
    with pytest.raises(InvalidInputError) as e:
        grouped_by_trial(TRIAL, Y, 2, seed=-1)
    assert str(e.value) == "Expected seed an integer >= 0, got -1"
    with pytest.raises(InvalidInputError) as e:
        grouped_by_trial(TRIAL, Y[:10], 2)
    assert str(e.value) == "Expected trial ids and labels of one shape (n,), got (150,), (10,)"
