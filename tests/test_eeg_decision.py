"""The decision rule (threshold, dwell, hysteresis, cue gate) and the action metrics."""

from __future__ import annotations

import numpy as np
import pytest

from humanlike.eeg.decision import (
    CLOSED,
    OPEN,
    Action,
    DecisionRule,
    action_metrics,
    cue_gate,
    decide,
)
from humanlike.exceptions import InvalidInputError

STEP = 0.25
RULE = DecisionRule(threshold=0.7, dwell=0.5, hysteresis=0.1)


def _t(p):
    return np.arange(len(p)) * STEP


def test_one_confident_window_does_not_flip_the_gripper():
    p = np.array([0.5, 0.5, 0.95, 0.5, 0.5, 0.5])
    assert decide(_t(p), p, RULE) == []


def test_evidence_for_the_dwell_time_closes_then_opens():
    p = np.array([0.5, 0.8, 0.8, 0.8, 0.5, 0.2, 0.2, 0.2, 0.2])
    acts = decide(_t(p), p, RULE)
    assert acts == [Action(0.75, CLOSED), Action(1.75, OPEN)]


def test_hysteresis_keeps_evidence_through_a_small_dip():
    p = np.array([0.5, 0.75, 0.65, 0.75, 0.5])  # 0.65 >= 0.7 - 0.1
    assert decide(_t(p), p, RULE) == [Action(0.75, CLOSED)]
    p2 = np.array([0.5, 0.75, 0.55, 0.75, 0.5])  # 0.55 < 0.6: evidence restarts
    assert decide(_t(p2), p2, RULE) == []
    no_h = DecisionRule(0.7, 0.5, 0.0)
    assert decide(_t(p), p, no_h) == []


def test_refractory_time_blocks_the_change_back():
    p = np.array([0.5, 0.8, 0.8, 0.8, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2, 0.2])
    assert decide(_t(p), p, RULE) == [Action(0.75, CLOSED), Action(1.5, OPEN)]
    slow = DecisionRule(0.7, 0.5, 0.1, refractory=1.5)  # no evidence counts before 2.25 s
    assert decide(_t(p), p, slow) == [Action(0.75, CLOSED), Action(2.75, OPEN)]


def test_no_action_towards_the_current_state_and_gate():
    p = np.full(10, 0.1)  # open evidence while open: nothing to do
    assert decide(_t(p), p, RULE) == []
    p = np.full(10, 0.9)
    gate = np.zeros(10, dtype=bool)
    gate[6:] = True
    assert decide(_t(p), p, RULE, gate) == [Action(2.0, CLOSED)]


def test_cue_gate_half_window_overlap():
    t = np.array([4.9, 5.2, 9.0, 9.5])
    g = cue_gate(t, np.array([4.2]), np.array([4.1]), 2.0)
    assert g.tolist() == [False, True, True, False]


def test_action_metrics():
    onsets = np.array([4.2, 12.5, 20.8])
    labels = np.array([CLOSED, OPEN, CLOSED])
    acts = [
        Action(1.0, CLOSED),  # before the first cue: false
        Action(6.0, OPEN),  # wrong direction in a close trial: false
        Action(7.0, CLOSED),  # correct, latency 2.8 s
        Action(14.0, OPEN),  # correct, latency 1.5 s
        Action(15.0, CLOSED),  # a second change in the window: false
    ]
    m = action_metrics(acts, onsets, labels, duration=60.0)
    assert (m["correct"], m["false"]) == (2, 3)
    assert m["false_per_min"] == pytest.approx(3.0)
    assert m["latencies_s"] == pytest.approx([2.8, 1.5])
    assert m["latency_median_s"] == pytest.approx(2.15)
    assert m["cued_state_fraction"] == pytest.approx(2 / 3)  # closed at the ends of 1 and 3


def test_rule_checks():
    with pytest.raises(InvalidInputError, match=r"Expected a threshold in \[0.5, 1\), got 1.2"):
        DecisionRule(threshold=1.2)
    for value in (-1.0, float("nan"), float("inf")):  # inf: one change in a whole run
        with pytest.raises(InvalidInputError) as e:
            DecisionRule(dwell=value)
        assert str(e.value) == f"Expected a finite dwell time >= 0 [s], got {value}"
        with pytest.raises(InvalidInputError) as e:
            DecisionRule(refractory=value)
        assert str(e.value) == f"Expected a finite refractory time >= 0 [s], got {value}"
    with pytest.raises(InvalidInputError, match="Expected t and p1 of one shape"):
        decide(np.zeros(3), np.zeros(4), RULE)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (  # a NaN was no evidence and 1.5 evidence, silently
            {"p1": np.r_[np.nan, np.ones(9)]},
            "Expected p1 to be probabilities in [0, 1], got nan at index 0",
        ),
        ({"p1": np.full(10, 1.5)}, "Expected p1 to be probabilities in [0, 1], got 1.5 at index 0"),
        (  # gave no action at all
            {"t": np.arange(10)[::-1] * 0.25},
            "Expected increasing decision times t [s], got 2.25 then 2 at index 1",
        ),
        (
            {"t": np.r_[np.nan, np.arange(9.0)]},
            "Expected finite decision times t [s], got NaN or inf",
        ),
        (  # zip()'s ValueError
            {"gate": np.ones(3, dtype=bool)},
            "Expected a gate of the shape of t (10,), got (3,)",
        ),
        ({"initial": 5}, "Expected an initial state OPEN (0) or CLOSED (1), got 5"),
    ],
)
def test_decide_refuses_streams_it_would_misread(change, message):
    args = {"t": np.arange(10) * 0.25, "p1": np.ones(10), "rule": RULE, **change}
    with pytest.raises(InvalidInputError) as e:
        decide(**args)
    assert str(e.value) == message
