"""From a stream of probabilities to gripper actions: threshold, dwell time and hysteresis.

Class 1 (T2, imagined right fist) means **close**, class 0 (T1, left fist) **open**. With ``p``
the probability of class 1 of the newest window:

* *threshold* ``theta``: ``p >= theta`` is evidence for close, ``p <= 1 - theta`` for open;
* *hysteresis* ``h``: once evidence for a change has started, it continues while ``p`` stays
  beyond ``theta - h`` (for close; ``1 - theta + h`` for open), so one window that dips just
  under the threshold does not restart the count;
* *dwell* ``tau``: the gripper changes state only after the evidence has lasted ``tau`` seconds
  (counted from the first window with evidence), and never for evidence of the state it is in;
* *refractory time* ``r``: after a change no evidence is counted for ``r`` seconds, so the
  gripper does not change back on the tail of the same imagery (0 turns it off).

A single uncertain window therefore never flips the gripper. :func:`action_metrics` scores the
actions against the cues of the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from humanlike.exceptions import InvalidInputError

__all__ = [
    "DecisionRule",
    "Action",
    "decide",
    "cue_gate",
    "action_metrics",
    "OPEN",
    "CLOSED",
]

OPEN, CLOSED = 0, 1
"""Gripper states (and the class that asks for them: 0 = T1 open, 1 = T2 close)."""


@dataclass
class DecisionRule:
    """Parameters of :func:`decide`."""

    threshold: float = 0.7  # probability for evidence, in (0.5, 1)
    dwell: float = 0.5  # [s] evidence needed before a change
    hysteresis: float = 0.1  # how far below the threshold evidence may dip and continue
    refractory: float = 0.0  # [s] after a change before new evidence counts

    def __post_init__(self) -> None:
        """Raises InvalidInputError for a threshold outside [0.5, 1), a dwell time that is not
        finite and >= 0, h outside [0, threshold), a refractory time that is not finite and
        >= 0 (an infinite one would allow one change in a whole run, and silently).
        """
        if not 0.5 <= self.threshold < 1.0:
            raise InvalidInputError(f"Expected a threshold in [0.5, 1), got {self.threshold}")
        if not 0 <= self.dwell < math.inf:
            raise InvalidInputError(f"Expected a finite dwell time >= 0 [s], got {self.dwell}")
        if not 0 <= self.hysteresis < self.threshold - 0.0:
            raise InvalidInputError(
                f"Expected a hysteresis in [0, threshold), got {self.hysteresis}"
            )
        if not 0 <= self.refractory < math.inf:
            raise InvalidInputError(
                f"Expected a finite refractory time >= 0 [s], got {self.refractory}"
            )


class Action(NamedTuple):
    """A gripper action: time [s] and the new state (:data:`OPEN` or :data:`CLOSED`)."""

    t: float
    state: int


def decide(
    t: NDArray,
    p1: NDArray,
    rule: DecisionRule,
    gate: NDArray | None = None,
    initial: int = OPEN,
) -> list[Action]:
    """Gripper actions of a probability stream.

    Args:
        t: Decision times [s], increasing, ``(n,)``.
        p1: Probability of class 1 (close) at each time, ``(n,)``.
        rule: :class:`DecisionRule`.
        gate: Optional bool ``(n,)``: decisions are taken only where True (a cue-paced BCI);
            the evidence is reset where False.
        initial: The gripper's state at the start.

    Raises:
        InvalidInputError: ``t`` and ``p1`` not of one shape ``(n,)``, ``t`` not finite and
            increasing, ``p1`` not probabilities in [0, 1] (a NaN counted as no evidence and
            1.5 as evidence, silently), ``gate`` of another shape, or an ``initial`` state
            that is neither :data:`OPEN` nor :data:`CLOSED`.
    """
    tt, pp = np.asarray(t, dtype=float), np.asarray(p1, dtype=float)
    if tt.shape != pp.shape or tt.ndim != 1:
        raise InvalidInputError(f"Expected t and p1 of one shape (n,), got {tt.shape}, {pp.shape}")
    bad = np.flatnonzero(~((pp >= 0.0) & (pp <= 1.0)))
    if bad.size:
        raise InvalidInputError(
            f"Expected p1 to be probabilities in [0, 1], got {pp[bad[0]]} at index {bad[0]}"
        )
    if not np.all(np.isfinite(tt)):
        raise InvalidInputError("Expected finite decision times t [s], got NaN or inf")
    back = np.flatnonzero(np.diff(tt) <= 0)
    if back.size:
        i = back[0]
        raise InvalidInputError(
            f"Expected increasing decision times t [s], got {tt[i]:g} then {tt[i + 1]:g} at "
            f"index {i + 1}"
        )
    if gate is not None and np.shape(gate) != tt.shape:
        raise InvalidInputError(
            f"Expected a gate of the shape of t {tt.shape}, got {np.shape(gate)}"
        )
    if initial not in (OPEN, CLOSED):
        raise InvalidInputError(
            f"Expected an initial state OPEN ({OPEN}) or CLOSED ({CLOSED}), got {initial!r}"
        )
    g = np.ones(tt.shape, dtype=bool) if gate is None else np.asarray(gate, dtype=bool)
    state = initial
    cand: int | None = None
    since = 0.0
    last = -np.inf  # time of the last change
    out: list[Action] = []
    th, h = rule.threshold, rule.hysteresis
    for ti, p, ok in zip(tt, pp, g, strict=True):
        if not ok or ti - last < rule.refractory - 1e-9:
            cand = None
            continue
        want = CLOSED if state == OPEN else OPEN
        if cand is None:
            strong = p >= th if want == CLOSED else p <= 1.0 - th
            if strong:
                cand, since = want, ti
        else:
            held = p >= th - h if cand == CLOSED else p <= 1.0 - th + h
            if not held:
                cand = None
        if cand is not None and ti - since >= rule.dwell - 1e-9:
            state = cand
            out.append(Action(float(ti), state))
            cand = None
            last = ti
    return out


def cue_gate(t: NDArray, onsets: NDArray, durations: NDArray, window: float) -> NDArray:
    """True where the window ending at ``t`` overlaps a cue by at least half its length."""
    tt = np.asarray(t, dtype=float)
    g = np.zeros(tt.shape, dtype=bool)
    for on, dur in zip(onsets, durations, strict=True):
        overlap = np.minimum(tt, on + dur) - np.maximum(tt - window, on)
        g |= overlap >= 0.5 * window
    return g


def action_metrics(
    actions: list[Action], onsets: NDArray, labels: NDArray, duration: float
) -> dict:
    """Score gripper actions against the cues of a run.

    Each trial's *response window* runs from its cue onset to the next cue onset (the end of
    the run for the last). An action is **correct** when it is the first change, in the
    response window, to the state the cue asks for (T2 close, T1 open), and **false**
    otherwise (a change to the other state, a second change in the window, or any change
    before the first cue). Latency: cue onset to the correct action.

    Returns:
        ``correct``, ``false`` (counts), ``correct_per_min``, ``false_per_min``,
        ``latency_median_s``, ``latencies_s``, ``cued_state_fraction`` (trials whose cued
        state holds at the end of their response window), ``minutes``.
    """
    on = np.asarray(onsets, dtype=float)
    lab = np.asarray(labels, dtype=int)
    ends = np.append(on[1:], duration)
    correct = 0
    false = 0
    lat: list[float] = []
    done = np.zeros(on.size, dtype=bool)
    for a in actions:
        k = int(np.searchsorted(on, a.t, side="right")) - 1
        if k >= 0 and a.state == lab[k] and not done[k]:
            done[k] = True
            correct += 1
            lat.append(a.t - on[k])
        else:
            false += 1
    state_at = []
    for e in ends:
        prior = [a.state for a in actions if a.t <= e]
        state_at.append(prior[-1] if prior else OPEN)
    minutes = duration / 60.0
    return {
        "correct": correct,
        "false": false,
        "correct_per_min": correct / minutes,
        "false_per_min": false / minutes,
        "latency_median_s": float(np.median(lat)) if lat else None,
        "latencies_s": lat,
        "cued_state_fraction": float(np.mean(np.asarray(state_at) == lab)) if lab.size else None,
        "minutes": minutes,
    }
