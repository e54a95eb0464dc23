"""The closed loop of ``humanlike eeg run``: imagined movement opens and closes the Panda's
gripper while the arm reaches an object under :mod:`humanlike.control`.

1. A decoder is fitted on the subject's other imagined left/right runs (never the streamed one).
2. The decision threshold is chosen on the training runs only: each training run is streamed
   through a decoder fitted on the remaining training run(s), and the lowest threshold whose
   false actions stay under ``max_false_per_min`` on all of them is kept (the highest of the
   grid if none does). The held-out run never picks a parameter.
3. The held-out run is streamed window by window (:func:`~humanlike.eeg.streaming.stream_run`,
   a decision every 0.25 s from the newest 2 s) and turned into gripper actions by the rule of
   :mod:`~humanlike.eeg.decision` (threshold, dwell, hysteresis). ``gate="cue"`` takes
   decisions only while a cue is shown (a cue-paced BCI, as the recordings are); ``"none"``
   decides all the time, rest periods included (an asynchronous BCI, harder: the decoder was
   never trained on rest).
4. The Panda (``load_robot("panda")``) reaches from its home to the object, 0.2 m lower and
   0.1 m forward, along a minimum-jerk path in 3 s (before the first cue at 4.2 s) and holds
   it, under :class:`~humanlike.control.HumanlikeController` in the 1 kHz simulator with
   sensor noise; the gripper (:mod:`~humanlike.eeg.gripper`) follows the actions.

Metrics: correct and false gripper actions per minute, decision latency (cue onset to the
correct action) and the compute time of one decision, grasp success (close actions that close
on the object), the cued state at the end of each trial, and the threshold trade-off curve of
the held-out run (for the report only; it chooses nothing).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from humanlike.eeg.decision import (
    CLOSED,
    DecisionRule,
    action_metrics,
    cue_gate,
    decide,
)
from humanlike.eeg.decoders import make_decoder
from humanlike.eeg.gripper import GraspObject, panda_gripper, simulate_gripper
from humanlike.eeg.loader import load_runs
from humanlike.eeg.preprocessing import WINDOW_S, cut_windows
from humanlike.eeg.runs import IMAGINED_LEFT_RIGHT
from humanlike.eeg.streaming import DECISION_STEP_S, Stream, stream_run
from humanlike.exceptions import InvalidInputError

__all__ = ["EpisodeConfig", "run_episode", "tradeoff", "THRESHOLDS", "GATES"]

THRESHOLDS = tuple(round(0.5 + 0.05 * i, 2) for i in range(10))
"""Threshold grid of the trade-off curve (0.50 ... 0.95)."""

GATES = ("cue", "none")


@dataclass
class EpisodeConfig:
    """Options of :func:`run_episode`."""

    run: int = 12  # the held-out imagined run that is streamed
    decoder: str = "tangent_space"
    subject: int | None = None  # None: the first subject of the folder
    threshold: float | None = None  # None: chosen on the training runs
    dwell: float = 0.5  # [s]
    hysteresis: float = 0.1
    gate: str = "cue"  # one of GATES
    max_false_per_min: float = 1.0  # threshold choice on the training runs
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
) -> list[dict]:
    """False and correct actions per minute and latency for each threshold of a stream."""
    g = cue_gate(stream.t, onsets, durations, WINDOW_S) if gate == "cue" else None
    rows = []
    for th in thresholds:
        acts = decide(stream.t, stream.p1, DecisionRule(th, dwell, hysteresis), g)
        m = action_metrics(acts, onsets, labels, duration)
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


def _choose_threshold(train_runs, cfg: EpisodeConfig) -> tuple[float, list[dict]]:
    curves: list[dict] = []
    if len(train_runs) < 2:
        return max(THRESHOLDS), curves
    for i, r in enumerate(train_runs):
        others = [x for j, x in enumerate(train_runs) if j != i]
        w = cut_windows(others)
        dec = make_decoder(cfg.decoder, seed=cfg.seed, epochs=cfg.epochs).fit(w.X, w.y)
        on, du, lab = r.trials()
        curve = tradeoff(
            stream_run(r, dec, cfg.step),
            on,
            du,
            lab,
            r.duration,
            cfg.gate,
            cfg.dwell,
            cfg.hysteresis,
        )
        curves.append({"run": r.run, "curve": curve})
    for k, th in enumerate(THRESHOLDS):
        if all(c["curve"][k]["false_per_min"] < cfg.max_false_per_min for c in curves):
            return th, curves
    return max(THRESHOLDS), curves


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

    Raises:
        EEGFileError: A missing or bad recording.
        InvalidInputError: ``run`` is not an imagined left/right run, an unknown gate or
            decoder, or no other imagined run to train on.
    """
    from threadpoolctl import threadpool_limits

    cfg = cfg or EpisodeConfig()
    with threadpool_limits(1):  # one BLAS thread, as the decision benchmark measures
        return _run_episode(root, cfg, progress)


def _run_episode(root, cfg: EpisodeConfig, progress: bool) -> dict:
    if cfg.run not in IMAGINED_LEFT_RIGHT:
        raise InvalidInputError(
            f"Expected an imagined left/right run {IMAGINED_LEFT_RIGHT} to stream, got {cfg.run}"
        )
    if cfg.gate not in GATES:
        raise InvalidInputError(f"Expected a gate in {GATES}, got {cfg.gate!r}")
    if cfg.threshold is not None:
        DecisionRule(cfg.threshold, cfg.dwell, cfg.hysteresis)  # validates
    t_start = time.perf_counter()
    subjects = None if cfg.subject is None else [cfg.subject]
    runs = load_runs(root, subjects, list(IMAGINED_LEFT_RIGHT))
    subject = runs[0].subject if cfg.subject is None else cfg.subject
    runs = [r for r in runs if r.subject == subject]
    test = next((r for r in runs if r.run == cfg.run), None)
    train = [r for r in runs if r.run != cfg.run]
    if test is None or not train:
        raise InvalidInputError(
            f"Expected run {cfg.run} and at least one other imagined run of subject "
            f"S{subject:03d}, got runs {[r.run for r in runs]}"
        )
    threshold, inner = (
        (cfg.threshold, []) if cfg.threshold is not None else _choose_threshold(train, cfg)
    )
    rule = DecisionRule(threshold, cfg.dwell, cfg.hysteresis)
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
        g: tradeoff(stream, onsets, durations, labels, test.duration, g, cfg.dwell, cfg.hysteresis)
        for g in GATES
    }
    out: dict = {
        "config": asdict(cfg),
        "subject": subject,
        "train_runs": [r.run for r in train],
        "test_run": test.run,
        "threshold": threshold,
        "threshold_chosen_on_training_runs": cfg.threshold is None,
        "inner_curves": inner,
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
