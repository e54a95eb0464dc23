"""The closed loop of ``humanlike eeg run``: imagined movement opens and closes the Panda's
gripper while the arm reaches an object under :mod:`humanlike.control`.

1. A decoder is fitted on the subject's other imagined left/right runs (never the streamed one).
2. The decision rule's settings (threshold, dwell, hysteresis, refractory time; those not given)
   are chosen on the training runs only, by a nested leave-one-training-run-out: each training
   run is streamed through a decoder fitted on the remaining training run(s), every setting of
   :data:`RULE_GRID` is applied to those streams, and :func:`select_rule` keeps the one with
   the fewest false actions per minute (mean over the training runs) among those with at
   least ``min_correct_per_min`` correct actions per minute (mean), ties to more correct
   actions, then to the shorter latency. The held-out run never picks a parameter.
3. The held-out run is streamed window by window (:func:`~humanlike.eeg.streaming.stream_run`,
   a decision every 0.25 s from the newest 2 s) and turned into gripper actions by the rule of
   :mod:`~humanlike.eeg.decision`. ``gate="cue"`` takes decisions only while a cue is shown (a
   cue-paced BCI, as the recordings are); ``"none"`` decides all the time, rest periods
   included (an asynchronous BCI, harder: the decoder was never trained on rest).
4. The Panda (``load_robot("panda")``) reaches from its home to the object, 0.2 m lower and
   0.1 m forward, along a minimum-jerk path in 3 s (before the first cue at 4.2 s) and holds
   it, under :class:`~humanlike.control.HumanlikeController` in the 1 kHz simulator with
   sensor noise; the gripper (:mod:`~humanlike.eeg.gripper`) follows the actions.

Metrics: correct and false gripper actions per minute, decision latency (cue onset to the
correct action) and the compute time of one decision, grasp success (close actions that close
on the object), the cued state at the end of each trial, and the threshold trade-off curve of
the held-out run at the chosen dwell, hysteresis and refractory time (for the report only; it
chooses nothing). :func:`held_out_runs` runs the loop with each imagined run held out in turn.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from humanlike._checks import check_int, check_range, check_vector
from humanlike.eeg.decision import (
    CLOSED,
    DecisionRule,
    action_metrics,
    cue_gate,
    decide,
)
from humanlike.eeg.decoders import DECODERS, make_decoder
from humanlike.eeg.gripper import GraspObject, panda_gripper, simulate_gripper
from humanlike.eeg.loader import find_runs, load_run, parse_name
from humanlike.eeg.preprocessing import WINDOW_S, cut_windows
from humanlike.eeg.runs import IMAGINED_LEFT_RIGHT, SUBJECT_RANGE
from humanlike.eeg.streaming import DECISION_STEP_S, Stream, stream_run
from humanlike.exceptions import InvalidInputError

__all__ = [
    "EpisodeConfig",
    "run_episode",
    "held_out_runs",
    "tradeoff",
    "select_rule",
    "THRESHOLDS",
    "RULE_GRID",
    "GATES",
    "MIN_CORRECT_PER_MIN",
]

THRESHOLDS = tuple(round(0.5 + 0.05 * i, 2) for i in range(10))
"""Threshold grid of the trade-off curve and of the rule selection (0.50 ... 0.95)."""

RULE_GRID: dict[str, tuple[float, ...]] = {
    "threshold": THRESHOLDS,
    "dwell": (0.25, 0.5, 1.0),  # [s]: 2, 3 or 5 decisions in a row (never a single window)
    "hysteresis": (0.0, 0.1),
    "refractory": (0.0, 2.0, 4.0),  # [s]: 4 s is about one cue (4.1 s)
}
"""Settings of the decision rule that :func:`select_rule` chooses from (180 combinations)."""

GATES = ("cue", "none")

_RULE_KEYS = ("threshold", "dwell", "hysteresis", "refractory")
_RULE_DEFAULTS = {"threshold": 0.75, "dwell": 0.5, "hysteresis": 0.1, "refractory": 0.0}

MIN_CORRECT_PER_MIN = 2.0
"""Correct actions per minute the rule selection asks for by default [1/min] (the cues come at
7.2 a minute)."""


@dataclass
class EpisodeConfig:
    """Options of :func:`run_episode`.

    ``threshold``, ``dwell``, ``hysteresis`` and ``refractory`` left at None are chosen on the
    training runs (:func:`select_rule` over :data:`RULE_GRID`); a value given is used as is
    and the others are chosen with it held fixed. The selection keeps settings with at least
    ``min_correct_per_min`` correct actions per minute there (None:
    :data:`MIN_CORRECT_PER_MIN`); the results' ``config`` holds the value used (None when all
    four settings are given and nothing is chosen).

    Raises:
        InvalidInputError: At construction (and again in :func:`run_episode`), for a ``run``
            that is not an imagined left/right run (4, 8, 12), a ``duration`` or ``step`` that
            is not a finite number > 0, a ``min_correct_per_min`` that is not a finite number
            >= 0 (or None) or is given with all four rule settings (it would be ignored), a
            ``seed`` that is not an integer >= 0, a ``subject`` that is not an integer
            in 0..999, ``epochs`` that are not an integer >= 1, a ``reach_time`` or
            ``object_width`` that is not a finite number > 0, a ``reach_start`` that is not one
            >= 0, an ``object_offset`` that is not 3 finite numbers, or an unknown gate or
            decoder (an object wider than the gripper opens is refused by
            :func:`run_episode`, before any fitting):
            ``Expected duration in (0, inf) [s], got 0``.
    """

    run: int = 12  # the held-out imagined run that is streamed
    decoder: str = "tangent_space"
    subject: int | None = None  # None: the first subject of the folder
    threshold: float | None = None  # None: chosen on the training runs
    dwell: float | None = None  # [s]; None: chosen on the training runs
    hysteresis: float | None = None  # None: chosen on the training runs
    refractory: float | None = None  # [s]; None: chosen on the training runs
    gate: str = "cue"  # one of GATES
    min_correct_per_min: float | None = None  # selection's constraint; None: MIN_CORRECT_PER_MIN
    step: float = DECISION_STEP_S  # [s] between decisions
    duration: float | None = None  # [s] of the run to stream and simulate (None: all)
    reach_time: float = 3.0  # [s]
    reach_start: float = 0.5  # [s]
    object_offset: tuple[float, float, float] = (0.10, 0.0, -0.20)  # from the home hand [m]
    object_width: float = 0.04  # [m]
    simulate_arm: bool = True
    epochs: int | None = None
    seed: int = 0
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.check()

    def check(self) -> None:
        """Refuse the values :func:`run_episode` cannot use, before any file is read."""
        if self.run not in IMAGINED_LEFT_RIGHT:
            raise InvalidInputError(
                f"Expected an imagined left/right run {IMAGINED_LEFT_RIGHT} to stream, "
                f"got {self.run!r}"
            )
        if self.gate not in GATES:
            raise InvalidInputError(f"Expected a gate in {GATES}, got {self.gate!r}")
        if self.decoder not in DECODERS:
            raise InvalidInputError(f"Expected a decoder name in {DECODERS}, got {self.decoder!r}")
        if self.duration is not None:
            check_range(self.duration, "duration", 0.0, None, "[s]", lo_open=True)
        check_range(self.step, "step", 0.0, None, "[s]", lo_open=True)
        if self.min_correct_per_min is not None:
            check_range(self.min_correct_per_min, "min_correct_per_min", 0.0, None, "[1/min]")
            if all(getattr(self, k) is not None for k in _RULE_KEYS):
                raise InvalidInputError(
                    f"Expected min_correct_per_min (--min-correct) only while a rule setting is "
                    f"left to choose on the training runs, got {self.min_correct_per_min} with "
                    f"threshold, dwell, hysteresis and refractory all given; it would be "
                    f"ignored: leave it out"
                )
        check_int(self.seed, "seed", 0)
        if self.subject is not None:
            check_int(self.subject, "subject", *SUBJECT_RANGE)
        if self.epochs is not None:
            check_int(self.epochs, "epochs", 1)
        check_range(self.reach_time, "reach_time", 0.0, None, "[s]", lo_open=True)
        check_range(self.reach_start, "reach_start", 0.0, None, "[s]")
        check_vector(self.object_offset, 3, "object_offset", "[m]")
        check_range(self.object_width, "object_width", 0.0, None, "[m]", lo_open=True)


def _check_gate(gate: str) -> None:
    if gate not in GATES:
        raise InvalidInputError(f"Expected a gate in {GATES}, got {gate!r}")


def _rule_metrics(stream: Stream, trials, duration: float, gate: str, rule: DecisionRule):
    onsets, durations, labels = trials
    g = cue_gate(stream.t, onsets, durations, WINDOW_S) if gate == "cue" else None
    return action_metrics(decide(stream.t, stream.p1, rule, g), onsets, labels, duration)


def tradeoff(
    stream: Stream,
    onsets,
    durations,
    labels,
    duration: float,
    gate: str,
    dwell: float,
    hysteresis: float,
    thresholds=THRESHOLDS,
    refractory: float = 0.0,
) -> list[dict]:
    """False and correct actions per minute and latency for each threshold of a stream.

    Raises:
        InvalidInputError: A ``gate`` not in :data:`GATES` (any other name was taken as
            ``"none"``), or settings :class:`DecisionRule` refuses.
    """
    _check_gate(gate)
    rows = []
    for th in thresholds:
        rule = DecisionRule(th, dwell, hysteresis, refractory)
        m = _rule_metrics(stream, (onsets, durations, labels), duration, gate, rule)
        rows.append(
            {
                "threshold": th,
                "false_per_min": m["false_per_min"],
                "correct_per_min": m["correct_per_min"],
                "latency_median_s": m["latency_median_s"],
                "cued_state_fraction": m["cued_state_fraction"],
            }
        )
    return rows


def select_rule(
    inner: list[tuple[Stream, tuple, float]],
    gate: str = "cue",
    min_correct_per_min: float = MIN_CORRECT_PER_MIN,
    fixed: dict | None = None,
    grid: dict[str, tuple[float, ...]] | None = None,
) -> tuple[dict, list[dict]]:
    """Choose the decision rule's settings on streams of training runs (never the test run).

    Every combination of ``grid`` (default :data:`RULE_GRID`; a key of ``fixed`` is held at its
    value) is applied to each stream. Among the combinations whose mean correct actions per
    minute reach ``min_correct_per_min``, the one with the fewest mean false actions per minute
    is kept; ties go to more correct actions, then to the shorter mean median latency, then to
    the first in the grid's order (lower threshold, shorter dwell, less hysteresis, shorter
    refractory time). If none reaches the constraint, the combination with the most correct
    actions (then the fewest false) is kept.

    Args:
        inner: ``(stream, (onsets, durations, labels), duration)`` of each training run,
            streamed through a decoder that did not train on it.
        gate: ``"cue"`` or ``"none"``.
        min_correct_per_min: The constraint on the correct actions [1/min].
        fixed: Settings given by the user (``{"dwell": 0.5}``).
        grid: The settings to choose from.

    Returns:
        The chosen settings (``threshold``, ``dwell``, ``hysteresis``, ``refractory``,
        ``feasible``) and one row per combination (settings, mean false/correct actions per
        minute, mean latency, and each stream's false and correct actions per minute).

    Raises:
        InvalidInputError: No stream to choose on, a ``gate`` not in :data:`GATES` (any other
            name was taken as ``"none"``), a ``min_correct_per_min`` that is not a finite
            number >= 0, or keys of ``fixed`` or ``grid`` that are not the rule's settings
            (they were ignored).
    """
    import itertools

    if not inner:
        raise InvalidInputError("Expected at least one training-run stream to choose on, got 0")
    _check_gate(gate)
    check_range(min_correct_per_min, "min_correct_per_min", 0.0, None, "[1/min]")
    for what, d in (("fixed", fixed or {}), ("grid", grid or {})):
        unknown = sorted(set(d) - set(_RULE_KEYS))
        if unknown:
            raise InvalidInputError(
                f"Expected {what} settings among {list(_RULE_KEYS)}, got {unknown}"
            )
    missing = [
        k for k in _RULE_KEYS if grid is not None and k not in grid and k not in (fixed or {})
    ]
    if missing:  # a KeyError before
        raise InvalidInputError(
            f"Expected a grid (or fixed value) of every setting, got no {missing}"
        )
    g = dict(grid or RULE_GRID)
    for k, v in (fixed or {}).items():
        g[k] = (v,)
    keys = _RULE_KEYS
    rows: list[dict] = []
    for combo in itertools.product(*(g[k] for k in keys)):
        s = dict(zip(keys, combo, strict=True))
        if s["hysteresis"] >= s["threshold"]:
            continue
        rule = DecisionRule(**s)
        ms = [_rule_metrics(st, tr, du, gate, rule) for st, tr, du in inner]
        lats = [m["latency_median_s"] for m in ms if m["latency_median_s"] is not None]
        rows.append(
            {
                **s,
                "false_per_min": float(np.mean([m["false_per_min"] for m in ms])),
                "correct_per_min": float(np.mean([m["correct_per_min"] for m in ms])),
                "latency_median_s": float(np.mean(lats)) if lats else None,
                "per_run_false_per_min": [m["false_per_min"] for m in ms],
                "per_run_correct_per_min": [m["correct_per_min"] for m in ms],
            }
        )
    feasible = [r for r in rows if r["correct_per_min"] >= min_correct_per_min - 1e-9]

    def lat(r):
        return math.inf if r["latency_median_s"] is None else r["latency_median_s"]

    if feasible:
        best = min(feasible, key=lambda r: (r["false_per_min"], -r["correct_per_min"], lat(r)))
    else:
        best = min(rows, key=lambda r: (-r["correct_per_min"], r["false_per_min"], lat(r)))
    chosen = {k: best[k] for k in keys}
    chosen["feasible"] = bool(feasible)
    return chosen, rows


def _cut(run, duration: float | None):
    """The run's first ``duration`` seconds (events after it dropped)."""
    if duration is None or duration >= run.duration:
        return run
    import copy

    n = int(round(duration * run.sfreq))
    r = copy.copy(run)
    r.data = run.data[:, :n]
    keep = run.onsets < duration
    r.onsets, r.durations = (
        run.onsets[keep],
        np.minimum(run.durations[keep], duration - run.onsets[keep]),
    )
    r.codes = tuple(c for c, k in zip(run.codes, keep, strict=True) if k)
    return r


def _imagined_files(root, cfg: EpisodeConfig) -> list:
    """The files of the subject's imagined left/right runs in ``root``, the held-out run's
    among them (the subject: ``cfg.subject``, else the first of the folder).

    Raises:
        EEGFileError: No run in ``root``, or no file of the held-out run (the message names
            the one expected).
    """
    subject = cfg.subject
    if subject is None:
        subject = parse_name(find_runs(root)[0])[0]
    find_runs(root, [subject], [cfg.run])  # names the held-out run's file if it is missing
    return [f for f in find_runs(root, [subject]) if parse_name(f)[1] in IMAGINED_LEFT_RIGHT]


def _inner_streams(train_runs, cfg: EpisodeConfig) -> list[tuple[Stream, tuple, float]]:
    """Each training run streamed through a decoder fitted on the other training run(s)."""
    out = []
    for i, r in enumerate(train_runs):
        others = [x for j, x in enumerate(train_runs) if j != i]
        w = cut_windows(others)
        dec = make_decoder(cfg.decoder, seed=cfg.seed, epochs=cfg.epochs).fit(w.X, w.y)
        out.append((stream_run(r, dec, cfg.step), r.trials(), r.duration))
    return out


def _min_jerk(s: float) -> tuple[float, float]:
    s = min(max(s, 0.0), 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


def _simulate_arm(duration: float, cfg: EpisodeConfig, progress: bool):
    from humanlike.control import ControllerConfig, HumanlikeController, SimulationConfig, simulate
    from humanlike.kinematics.panda import load_panda

    arm = load_panda()  # what humanlike.load_robot("panda") returns (robots.py is a layer above)
    q0 = np.array(arm.home, dtype=float)
    oMh = arm.fk(q0)
    p0, R0 = np.array(oMh.translation), np.array(oMh.rotation)
    p1 = p0 + np.asarray(cfg.object_offset, dtype=float)
    psi0 = float(arm.swivel(q0))
    T, t0 = cfg.reach_time, cfg.reach_start
    zero3 = np.zeros(3)

    def target(t: float):
        s, ds = _min_jerk((t - t0) / T)
        v = (p1 - p0) * ds / T if t0 < t < t0 + T else zero3
        return p0 + (p1 - p0) * s, R0, np.concatenate([v, zero3])

    ccfg = ControllerConfig()
    ctrl = HumanlikeController(arm, ccfg, q0=q0)
    scfg = SimulationConfig(
        dt=ccfg.dt,
        duration=duration,
        noise_q=1e-4,
        noise_v=1e-3,
        seed=cfg.seed,
        record_every=int(round(0.02 / ccfg.dt)),
    )
    res = simulate(ctrl, q0, target, scfg, lambda t: psi0, progress=progress)
    return arm, res, p1


def run_episode(root, cfg: EpisodeConfig | None = None, progress: bool = False) -> dict:
    """Run the closed-loop episode; returns metrics, curves and the records (see module doc).

    The returned dictionary holds numpy arrays under ``"records"`` (for plots and the
    animation) beside JSON-ready entries.

    The imagined left/right runs of the subject that are in ``root`` are used: the held-out
    ``run`` must be there, and at least one other to train on (two or more where rule
    settings are left to choose).

    Raises:
        EEGFileError: A missing or bad recording (the held-out run's file missing included).
        InvalidInputError: ``run`` is not an imagined left/right run, the checks of
            :class:`EpisodeConfig`, no other imagined run to train on, or rule settings left
            to choose with fewer than two training runs, or a ``duration`` that ends before
            the held-out run's first cue (checked before any fitting).
    """
    from threadpoolctl import threadpool_limits

    cfg = cfg or EpisodeConfig()
    with threadpool_limits(1):  # one BLAS thread, as the decision benchmark measures
        return _run_episode(root, cfg, progress)


def _run_episode(root, cfg: EpisodeConfig, progress: bool) -> dict:
    cfg.check()  # a field may have been changed since construction
    if cfg.simulate_arm:  # an object the fingers cannot close on, before any fitting
        panda_gripper().check_width(cfg.object_width)
    given = {k: getattr(cfg, k) for k in _RULE_KEYS if getattr(cfg, k) is not None}
    DecisionRule(**{**_RULE_DEFAULTS, **given})  # validates what was given
    t_start = time.perf_counter()
    runs = [load_run(p) for p in _imagined_files(root, cfg)]
    subject = runs[0].subject
    test = next((r for r in runs if r.run == cfg.run), None)
    train = [r for r in runs if r.run != cfg.run]
    if test is None or not train:
        raise InvalidInputError(
            f"Expected run {cfg.run} and at least one other imagined run of subject "
            f"S{subject:03d}, got runs {[r.run for r in runs]}"
        )
    first_cue = float(test.trials()[0].min())  # load_run saw both classes: there is a cue
    if cfg.duration is not None and cfg.duration <= first_cue:
        raise InvalidInputError(
            f"Expected a duration that reaches the first cue of run {test.run} (at "
            f"{first_cue:g} s), got {cfg.duration:g} s"
        )
    selection: list[dict] = []
    inner_runs: list[int] = []
    chosen: dict = {**given, "feasible": None}
    min_correct = None  # the selection's constraint, where there is a selection
    if len(given) < len(_RULE_KEYS):
        if len(train) < 2:
            raise InvalidInputError(
                f"Expected two or more training runs to choose the rule's "
                f"{[k for k in _RULE_KEYS if k not in given]} on, got runs "
                f"{[r.run for r in train]}; give them"
            )
        inner = _inner_streams(train, cfg)
        inner_runs = [r.run for r in train]
        min_correct = (
            MIN_CORRECT_PER_MIN if cfg.min_correct_per_min is None else cfg.min_correct_per_min
        )
        chosen, selection = select_rule(inner, cfg.gate, min_correct, given)
    rule = DecisionRule(**{k: chosen[k] for k in _RULE_KEYS})
    w = cut_windows(train)
    decoder = make_decoder(cfg.decoder, seed=cfg.seed, epochs=cfg.epochs).fit(w.X, w.y)
    test = _cut(test, cfg.duration)
    stream = stream_run(test, decoder, cfg.step)
    onsets, durations, labels = test.trials()
    gate = cue_gate(stream.t, onsets, durations, WINDOW_S) if cfg.gate == "cue" else None
    actions = decide(stream.t, stream.p1, rule, gate)
    metrics = action_metrics(actions, onsets, labels, test.duration)
    metrics["decision_compute_ms_median"] = float(np.median(stream.compute_s) * 1e3)
    curves = {
        g: tradeoff(
            stream,
            onsets,
            durations,
            labels,
            test.duration,
            g,
            rule.dwell,
            rule.hysteresis,
            refractory=rule.refractory,
        )
        for g in GATES
    }
    out: dict = {
        "config": {**asdict(cfg), "min_correct_per_min": min_correct},  # the value used
        "subject": subject,
        "train_runs": [r.run for r in train],
        "test_run": test.run,
        "threshold": rule.threshold,
        "rule": asdict(rule),
        "chosen_on_training_runs": [k for k in _RULE_KEYS if k not in given],
        "selection_feasible": chosen["feasible"],
        "selection_runs": inner_runs,
        "selection": selection,
        "metrics": metrics,
        "tradeoff": curves,
        "actions": [
            {"t": a.t, "state": "closed" if a.state == CLOSED else "open"} for a in actions
        ],
        "trials": {
            "onsets": onsets.tolist(),
            "durations": durations.tolist(),
            "labels": labels.tolist(),
        },
    }
    records: dict = {"stream": stream, "gate": gate}
    if cfg.simulate_arm:
        arm, res, p_obj = _simulate_arm(test.duration, cfg, progress)
        spec = panda_gripper()
        trace = simulate_gripper(
            res.t, res.hand_pos, actions, spec, GraspObject(tuple(p_obj), cfg.object_width)
        )
        n_grasp = len(trace.grasps)
        ok = sum(1 for _, s in trace.grasps if s)
        ends = np.append(onsets[1:], test.duration)
        held_end = [
            bool(trace.held[min(np.searchsorted(res.t, e) - 1, len(res.t) - 1)])
            for e, lab in zip(ends, labels, strict=True)
            if lab == CLOSED
        ]
        reach_done = cfg.reach_start + cfg.reach_time
        after = res.t >= reach_done + 0.5
        metrics.update(
            close_actions=n_grasp,
            grasps_on_object=ok,
            grasp_success_fraction=ok / n_grasp if n_grasp else None,
            close_trials_holding_at_end=float(np.mean(held_end)) if held_end else None,
            hand_error_after_reach_max_m=float(np.max(res.hand_pos_err[after]))
            if after.any()
            else None,
            hand_error_reach_max_m=float(np.max(res.hand_pos_err)),
            qp_failures=int(np.sum(res.qp_failed)),
            object_position_m=[float(x) for x in p_obj],
            gripper={"stroke_m": spec.stroke, "speed_m_s": spec.speed},
        )
        records.update(arm=arm, sim=res, gripper=trace, spec=spec, object=p_obj)
    out["wall_seconds"] = time.perf_counter() - t_start
    out["records"] = records
    return out


def held_out_runs(root, cfg: EpisodeConfig | None = None, runs=IMAGINED_LEFT_RIGHT) -> list[dict]:
    """:func:`run_episode` with each imagined run of ``runs`` held out in turn (trained, and the
    rule chosen, on the others; the arm is not simulated unless ``cfg.simulate_arm``).

    Returns:
        One row per held-out run: ``test_run``, ``train_runs``, ``rule`` (the chosen settings),
        ``selection_feasible``, the inner selection's mean false and correct actions per
        minute at the chosen settings (``inner_false_per_min``, ``inner_correct_per_min``) and
        the held-out run's ``correct``, ``false``, ``correct_per_min``, ``false_per_min``,
        ``latency_median_s``, ``cued_state_fraction``, ``minutes``.
    """
    from dataclasses import replace

    base = cfg or EpisodeConfig(simulate_arm=False)
    rows = []
    for r in runs:
        res = run_episode(root, replace(base, run=int(r)))
        m = res["metrics"]
        pick = [x for x in res["selection"] if all(x[k] == res["rule"][k] for k in _RULE_KEYS)]
        rows.append(
            {
                "test_run": res["test_run"],
                "train_runs": res["train_runs"],
                "rule": res["rule"],
                "selection_feasible": res["selection_feasible"],
                "inner_false_per_min": pick[0]["false_per_min"] if pick else None,
                "inner_correct_per_min": pick[0]["correct_per_min"] if pick else None,
                **{
                    k: m[k]
                    for k in (
                        "correct",
                        "false",
                        "correct_per_min",
                        "false_per_min",
                        "latency_median_s",
                        "cued_state_fraction",
                        "minutes",
                    )
                },
            }
        )
    return rows


def jsonable(x):
    """``x`` with numpy scalars as Python numbers and non-finite floats as None."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items() if k != "records"}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if hasattr(x, "item"):
        return jsonable(x.item())
    return x
