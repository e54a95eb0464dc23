"""The closed loop: streaming equals the offline windows, the Panda gripper, the episode."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from humanlike.eeg.decision import CLOSED, OPEN, Action
from humanlike.eeg.decoders.base import Decoder
from humanlike.eeg.gripper import GraspObject, panda_gripper, simulate_gripper
from humanlike.eeg.preprocessing import cut_windows
from humanlike.eeg.streaming import StreamingDecoder, stream_run
from humanlike.eeg.synthetic import synthetic_run, write_edf

EEG = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "eegmmidb"


class _Probe(Decoder):
    """Returns a fixed function of the window: its first sample of channel 8 (C3)."""

    name = "probe"

    def _fit(self, X, y):
        pass

    def _predict_proba(self, X):
        v = X[:, 8, 0].astype(float)
        return np.column_stack([v, -v])


def test_streamed_windows_equal_the_offline_windows():
    run = synthetic_run(4, duration=30.0, seed=2)
    w = cut_windows([run])
    dec = _Probe().fit(w.X[:2], np.array([0, 1]))
    st = stream_run(run, dec, step=0.25)
    matched = 0
    for x, start in zip(w.X, w.start, strict=True):
        k = int(np.argmin(np.abs(st.t - (start + 2.0))))
        if abs(st.t[k] - (start + 2.0)) < 1e-9:  # a decision ends where this window ends
            assert st.p1[k] == pytest.approx(-float(x[8, 0]), abs=1e-5)
            matched += 1
    assert matched >= 5
    assert np.all(np.diff(st.t) == pytest.approx(0.25)) and st.t[0] == pytest.approx(2.0)
    from humanlike.eeg.exceptions import DecoderError

    with pytest.raises(DecoderError, match="Expected a decoder of 320-sample windows"):
        StreamingDecoder(_Probe().fit(w.X[:2, :, :100], np.array([0, 1])))


def test_streaming_decoder_refuses_a_decoder_it_cannot_use_at_construction():
    """An unfitted decoder, or one of another channel count, failed only at the first full
    window (2 s into the stream) with a DecoderError from predict_proba.
    """
    from humanlike.eeg.exceptions import DecoderError
    from humanlike.exceptions import InvalidInputError

    X = np.random.default_rng(0).standard_normal((2, 64, 320))
    with pytest.raises(DecoderError) as e:
        StreamingDecoder(_Probe())
    assert str(e.value) == "probe: expected a fitted decoder to stream into, got one before fit()"
    with pytest.raises(DecoderError) as e:
        StreamingDecoder(_Probe().fit(X, np.array([0, 1])), n_channels=32)
    assert str(e.value) == (
        "Expected a decoder of 32-channel windows (the stream's), got one fitted on 64"
    )
    with pytest.raises(InvalidInputError) as e:  # was ValueError: cannot convert float NaN
        StreamingDecoder(_Probe().fit(X, np.array([0, 1])), window=float("nan"))
    assert str(e.value) == "Expected window to be a finite scalar [s], got nan"


def test_grasp_object_and_its_width_checked():
    from humanlike.exceptions import InvalidInputError

    for kw, message in (
        ({"position": (1.0, 2.0)}, "Expected position to have shape (3,) [m], got shape (2,)"),
        ({"width": -1.0}, "Expected width in (0, inf) [m], got -1.0"),
        ({"tolerance": float("nan")}, "Expected tolerance to be a finite scalar [m], got nan"),
    ):
        with pytest.raises(InvalidInputError) as e:
            GraspObject(**{"position": (0.5, 0.0, 0.3), **kw})
        assert str(e.value) == message
    spec = panda_gripper()
    t = np.arange(0, 1, 0.02)
    with pytest.raises(InvalidInputError) as e:  # it was never grasped, without a word
        simulate_gripper(t, np.zeros((t.size, 3)), [], spec, GraspObject((0, 0, 0), width=0.1))
    assert str(e.value) == (
        "Expected an object at most 0.08 m wide (the gripper's opening, 2 x its stroke of "
        "0.04 m), got 0.1 m"
    )


def test_panda_gripper_from_the_urdf():
    spec = panda_gripper()
    assert (spec.stroke, spec.speed) == (0.04, 0.2)
    assert spec.finger_origin == pytest.approx((0.0, 0.0, -0.045))
    assert np.abs(spec.finger_axis) == pytest.approx((0.0, 1.0, 0.0))


def test_gripper_grasps_only_at_the_object():
    spec = panda_gripper()
    t = np.arange(0, 10, 0.02)
    obj = GraspObject((0.5, 0.0, 0.3), width=0.04, tolerance=0.01)
    at = np.tile(obj.position, (t.size, 1))
    acts = [Action(2.0, CLOSED), Action(5.0, OPEN), Action(7.0, CLOSED)]
    tr = simulate_gripper(t, at, acts, spec, obj)
    # let go where it was held, the object is between the fingers again for the second close
    assert tr.grasps == [(2.0, True), (7.0, True)]
    assert not tr.held[(t > 5.05) & (t < 7.0)].any()
    assert tr.held[t < 2.0].sum() == 0 and tr.held[(t > 2.2) & (t < 5.0)].all()
    assert tr.finger[(t > 2.2) & (t < 5.0)] == pytest.approx(0.02)  # half the object's width
    far = at + [0.0, 0.05, 0.0]
    tr2 = simulate_gripper(t, far, acts[:1], spec, obj)
    assert tr2.grasps == [(2.0, False)] and tr2.finger[-1] == 0.0
    # 0.04 m at 0.2 m/s: closed 0.2 s after the action
    i = np.searchsorted(t, 2.0)
    assert tr2.finger[i + 5] > 0.0 and tr2.finger[i + 11] == 0.0


def _stream_two_trials():
    """Cue 1 (close) at 2 s, cue 2 (open) at 10 s, 20 s; p(close) 0.95, a dip to 0.35 after the
    close, 0.95 again, then 0.35 in the open cue (see test_select_rule_...).
    """
    from humanlike.eeg.streaming import Stream

    t = np.arange(1, 81) * 0.25
    p = np.full(t.size, 0.5)
    p[(t >= 3.0) & (t < 4.5)] = 0.95
    p[(t >= 4.5) & (t < 5.5)] = 0.35
    p[(t >= 5.5) & (t < 7.5)] = 0.95
    p[(t >= 11.0) & (t < 15.0)] = 0.35
    trials = (np.array([2.0, 10.0]), np.array([4.1, 4.1]), np.array([CLOSED, OPEN]))
    return Stream(t, p, np.zeros(t.size)), trials, 20.0


def test_select_rule_fewest_false_actions_under_the_correct_action_constraint():
    from humanlike.eeg.episode import select_rule

    inner = [_stream_two_trials()]
    grid = {"threshold": (0.6, 0.9), "dwell": (0.5,), "hysteresis": (0.0,), "refractory": (0.0,)}
    # threshold 0.6: close (correct), open on the dip, close again (both false), open in cue 2
    # (correct): 2 correct, 2 false in 1/3 min; 0.9: the close only (3 correct/min, 0 false)
    chosen, rows = select_rule(inner, "cue", 2.0, grid=grid)
    got = [x for r in rows for x in (r["correct_per_min"], r["false_per_min"])]
    assert got == pytest.approx([6.0, 6.0, 3.0, 0.0])
    assert chosen["threshold"] == 0.9 and chosen["feasible"]
    chosen, _ = select_rule(inner, "cue", 5.0, grid=grid)
    assert chosen["threshold"] == 0.6 and chosen["feasible"]
    chosen, _ = select_rule(inner, "cue", 10.0, grid=grid)  # none reaches it: most correct
    assert chosen["threshold"] == 0.6 and not chosen["feasible"]
    # a refractory time of 4 s stops the change back on the dip and the re-close
    grid_r = {**grid, "threshold": (0.6,), "refractory": (0.0, 4.0)}
    chosen, rows = select_rule(inner, "cue", 5.0, grid=grid_r)
    assert chosen["refractory"] == 4.0 and rows[1]["false_per_min"] == 0.0
    assert rows[1]["correct_per_min"] == pytest.approx(6.0)
    chosen, rows = select_rule(inner, "cue", 2.0, fixed={"threshold": 0.6}, grid=grid)
    assert chosen["threshold"] == 0.6 and len(rows) == 1
    with pytest.raises(Exception, match="Expected at least one training-run stream"):
        select_rule([], "cue")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (  # was taken as "none", silently
            {"gate": "Cue"},
            "Expected a gate in ('cue', 'none'), got 'Cue'",
        ),
        (  # was ignored, silently
            {"fixed": {"thresh": 0.6}},
            "Expected fixed settings among ['threshold', 'dwell', 'hysteresis', 'refractory'], "
            "got ['thresh']",
        ),
        (  # a KeyError
            {"grid": {"threshold": (0.6,), "dwell": (0.5,)}},
            "Expected a grid (or fixed value) of every setting, got no ['hysteresis', "
            "'refractory']",
        ),
        (  # NaN made every setting infeasible, silently
            {"min_correct_per_min": float("nan")},
            "Expected min_correct_per_min to be a finite scalar [1/min], got nan",
        ),
    ],
)
def test_select_rule_refuses_arguments_it_would_misread(args, message):
    from humanlike.eeg.episode import select_rule
    from humanlike.exceptions import InvalidInputError

    with pytest.raises(InvalidInputError) as e:
        select_rule([_stream_two_trials()], **args)
    assert str(e.value) == message


def test_tradeoff_refuses_an_unknown_gate():
    from humanlike.eeg.episode import tradeoff
    from humanlike.exceptions import InvalidInputError

    stream, (on, du, lab), duration = _stream_two_trials()
    with pytest.raises(InvalidInputError) as e:
        tradeoff(stream, on, du, lab, duration, "always", 0.5, 0.0)
    assert str(e.value) == "Expected a gate in ('cue', 'none'), got 'always'"


@pytest.fixture(scope="module")
def synthetic_folder(tmp_path_factory):
    pytest.importorskip("edfio")
    root = tmp_path_factory.mktemp("eegmmidb")
    for r in (4, 8, 12):
        write_edf(synthetic_run(r, duration=42.0, seed=5), root / "S001" / f"S001R{r:02d}.edf")
    return root


def test_episode_without_the_arm(synthetic_folder):
    from humanlike.eeg.episode import EpisodeConfig, run_episode

    given = dict(threshold=0.7, dwell=0.5, hysteresis=0.1, refractory=0.0)
    cfg = EpisodeConfig(run=12, decoder="csp_lda", simulate_arm=False, **given)
    res = run_episode(synthetic_folder, cfg)
    assert res["train_runs"] == [4, 8] and res["test_run"] == 12
    assert res["chosen_on_training_runs"] == [] and res["selection"] == []
    assert res["rule"] == given and res["threshold"] == 0.7
    m = res["metrics"]
    assert m["correct"] + m["false"] == len(res["actions"])
    assert m["correct"] >= 1  # the synthetic ERD is easy
    st = res["records"]["stream"]
    assert all(a["t"] in set(st.t.tolist()) for a in res["actions"])
    assert set(res["tradeoff"]) == {"cue", "none"} and len(res["tradeoff"]["cue"]) == 10
    with pytest.raises(Exception, match=r"Expected an imagined left/right run"):
        run_episode(synthetic_folder, EpisodeConfig(run=3))


def test_rule_is_chosen_without_the_held_out_run(synthetic_folder, tmp_path):
    """The selection sees the training runs only: another recording in place of the held-out
    run changes its actions, never the chosen rule or the selection table.
    """
    import shutil

    from humanlike.eeg.episode import EpisodeConfig, run_episode

    other = tmp_path / "other"
    shutil.copytree(synthetic_folder, other)
    write_edf(synthetic_run(12, duration=42.0, seed=11), other / "S001" / "S001R12.edf")
    cfg = EpisodeConfig(run=12, decoder="csp_lda", simulate_arm=False, dwell=0.5)
    a, b = run_episode(synthetic_folder, cfg), run_episode(other, cfg)
    assert a["chosen_on_training_runs"] == ["threshold", "hysteresis", "refractory"]
    assert a["selection_runs"] == [4, 8] and a["rule"]["dwell"] == 0.5
    assert a["rule"] == b["rule"] and a["selection"] == b["selection"]
    assert a["records"]["stream"].p1.tolist() != b["records"]["stream"].p1.tolist()
    rows = a["selection"]
    assert len(rows) == 10 * 2 * 3 and all(r["dwell"] == 0.5 for r in rows)
    from humanlike.eeg.episode import MIN_CORRECT_PER_MIN

    assert cfg.min_correct_per_min is None  # the default, recorded as the value used:
    assert a["config"]["min_correct_per_min"] == MIN_CORRECT_PER_MIN
    ok = [r for r in rows if r["correct_per_min"] >= MIN_CORRECT_PER_MIN]
    best = min(r["false_per_min"] for r in (ok or rows))
    pick = next(r for r in rows if all(r[k] == a["rule"][k] for k in a["rule"]))
    assert a["selection_feasible"] == bool(ok)
    if ok:
        assert pick["false_per_min"] == best


@pytest.mark.slow
@pytest.mark.skipif(
    not (EEG / "S001" / "S001R12.edf").exists(), reason="needs ../shared/data/eegmmidb"
)
def test_real_episode_with_arm_and_animation(tmp_path):
    from humanlike.eeg.episode import EpisodeConfig, run_episode
    from humanlike.eeg.episode_report import write_episode

    res = run_episode(EEG, EpisodeConfig(run=12, duration=40.0, decoder="csp_lda"))
    assert res["selection_runs"] == [4, 8] and len(res["selection"]) == 180
    assert len(res["chosen_on_training_runs"]) == 4
    m = res["metrics"]
    assert m["hand_error_after_reach_max_m"] < 0.005 and m["qp_failures"] == 0
    paths = write_episode(res, tmp_path / "ep", tmp_path / "ep.html")
    for key in ("probability", "tradeoff"):
        assert Path(paths[key]).stat().st_size > 0
    assert (tmp_path / "ep" / "episode.json").exists()
