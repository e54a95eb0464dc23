"""Personalisation: SwivelModel.adapt from a few seconds of a new person (issue 9, point 6)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import rotate_elbow

from humanlike.datasets import Demonstration, default_demonstrations, load_demonstrations
from humanlike.exceptions import InvalidInputError
from humanlike.learning import fit_swivel, load_swivel
from humanlike.learning.ensemble import adaptation_frames, shift_output
from humanlike.swivel import angle_diff, angle_rmse

torch.set_num_threads(1)

UE_ADL = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "ue_adl"
OFFSET = 0.35  # the new person's elbow sits 0.35 rad (20 deg) further round than the data's


@pytest.fixture(scope="module")
def demos():
    return default_demonstrations(0)


@pytest.fixture(scope="module")
def base(demos):
    """A model of the data's people: every task, 5 Hz."""
    return fit_swivel([d.select(slice(0, None, 6)) for d in demos], "ffnn", max_epochs=10)


@pytest.fixture(scope="module")
def person(demos):
    """A new person: later motion of the same tasks, the elbow OFFSET further round."""
    return [rotate_elbow(d.select(slice(300, 900)), OFFSET, f"new_{d.name}") for d in demos]


def _rmse(model, ds):
    return float(np.sqrt(np.mean([angle_rmse(model.predict_demo(d), d.psi()) ** 2 for d in ds])))


def test_the_new_person_is_offset(person, demos):
    np.testing.assert_allclose(
        angle_diff(person[0].psi(), demos[0].psi()[300:900]), OFFSET, atol=1e-9
    )


@pytest.mark.parametrize("method", ["offset", "finetune", "offset+finetune"])
def test_adapt_reduces_the_error_on_the_rest_of_the_person(base, person, method):
    # adapt on the first 10 s of the first task; score on the person's other tasks
    # 10 s of one task: the brief default fine-tune alone needs more steps for a 20 deg offset
    more = {"epochs": 30, "lr": 1e-3} if method == "finetune" else {}
    adapted = base.adapt(person[:1], seconds=10.0, method=method, **more)
    before, after = _rmse(base, person[1:]), _rmse(adapted, person[1:])
    assert before > 0.25  # the offset dominates before ...
    assert after < 0.6 * before  # ... and is mostly gone after
    info = adapted.adaptation_
    assert info["method"] == method and info["recordings"] == ["new_reach"]
    assert info["seconds_used"] == pytest.approx(10.0, abs=1e-9)
    assert info["n_frames"] == 300  # 30 Hz under the 25 Hz cap: every frame
    if method != "finetune":
        assert info["offset"] == pytest.approx(OFFSET, abs=0.1)


def test_adapt_does_not_change_the_original(base, person):
    state = {k: v.clone() for k, v in base.module.state_dict().items()}
    X = person[2].features()
    psi = base.predict(X)
    adapted = base.adapt(person[:2], seconds=8.0)
    assert adapted is not base and adapted.module is not base.module
    for k, v in base.module.state_dict().items():
        assert torch.equal(v, state[k]), k
    np.testing.assert_array_equal(base.predict(X), psi)
    assert base.adaptation_ is None
    assert not np.allclose(adapted.predict(X), psi)
    np.testing.assert_array_equal(adapted.x_mean_, base.x_mean_)  # normalisation kept


def test_adapt_uses_only_the_first_seconds(person):
    blocks, info = adaptation_frames(person, seconds=25.0, rate=10.0)
    # 600 frames (20 s) of the first recording, then 5 s (150 frames) of the second
    assert [b.n_window for b in blocks] == [600, 150]
    assert info["recordings"] == ["new_reach", "new_wipe"]
    assert info["seconds_used"] == pytest.approx(25.0, abs=1e-6)
    assert all(np.all(np.diff(b.idx) == 3) for b in blocks)  # 30 Hz -> every 3rd frame
    assert info["n_frames"] == 200 + 50


def test_adapt_refuses_too_little_motion(base, person):
    with pytest.raises(InvalidInputError) as exc:
        base.adapt(person[0], seconds=2.0)
    assert str(exc.value) == (
        "Expected at least 3 s of well-conditioned motion to adapt to, got 2.00 s (60 "
        "well-conditioned of 60 frames in the first 2.00 s of 1 recording(s))"
    )
    # a recording whose arm hangs along gravity: no well-conditioned frame at all
    d = person[0].select(slice(0, 300))
    hang = Demonstration(
        t=d.t,
        shoulder=d.shoulder,
        elbow=d.shoulder + [0.0, 0.0, -0.3],
        wrist=d.shoulder + [0.0, 0.0, -0.55],
        hand_quat=d.hand_quat,
        name="hanging",
    )
    with pytest.raises(InvalidInputError) as exc:
        base.adapt([hang], seconds=30.0, min_seconds=1.0)
    assert str(exc.value) == (
        "Expected at least 1 s of well-conditioned motion to adapt to, got 0.00 s (0 "
        "well-conditioned of 300 frames in the first 10.00 s of 1 recording(s))"
    )


def test_adapt_validates_its_options(base, person):
    with pytest.raises(InvalidInputError, match="Expected method in"):
        base.adapt(person, method="magic")
    with pytest.raises(InvalidInputError, match="Expected layers 'all' or 'last', got 'first'"):
        base.adapt(person, layers="first")
    with pytest.raises(InvalidInputError, match="Expected seconds > 0, got -1"):
        base.adapt(person, seconds=-1)
    with pytest.raises(InvalidInputError, match="Expected one or more Demonstration objects"):
        base.adapt(["a.csv"])
    pos_only = Demonstration(
        t=person[0].t, shoulder=person[0].shoulder, elbow=person[0].elbow, wrist=person[0].wrist
    )
    with pytest.raises(InvalidInputError, match="position-only"):
        base.adapt(pos_only)


@pytest.mark.parametrize("kind,head", [("cfnn", "sincos"), ("dcnn", "angle"), ("lstm", "sincos")])
def test_shift_output_adds_a_constant_exactly(demos, kind, head):
    size = {"hidden": 8} if kind == "lstm" else {}
    m = fit_swivel([d.select(slice(0, 100)) for d in demos], kind, max_epochs=1, head=head, **size)
    X = demos[0].features()[:50]
    psi = m.predict(X)
    for mod in m.members:
        shift_output(mod, kind, head, 0.4)
    shifted = m._replace(m.members)  # recompiled fast path
    np.testing.assert_allclose(angle_diff(shifted.predict(X), psi), 0.4, atol=1e-5)


def test_an_adapted_ensemble_keeps_its_std_and_refits_the_floor(demos, person):
    ens = fit_swivel(
        [d.select(slice(0, 300, 2)) for d in demos], "ffnn", ensemble=2, max_epochs=3,
        calibration_folds=2,
    )  # fmt: skip
    a0, b0 = ens.uncertainty_["a"], ens.uncertainty_["b"]
    short = [d.select(slice(0, 150)) for d in person[:2]]  # 5 s each
    for split in ("halves", "recording"):
        ad = ens.adapt(short, seconds=10.0, epochs=5, recalibrate=split)
        assert ad.n_members == 2 and ad.has_std
        u = ad.uncertainty_
        assert u["source"] == "adaptation out-of-fold" and u["by"] == split
        assert u["a"] == a0 and u["before"]["b"] == b0 and u["b"] > 0
        psi, sd = ad.predict(person[3].features(), return_std=True)
        assert np.all(np.isfinite(sd)) and sd.shape == psi.shape
    kept = ens.adapt(person[:1], seconds=8.0, recalibrate=False)
    assert kept.uncertainty_ == ens.uncertainty_
    with pytest.raises(InvalidInputError, match="Expected recalibrate True, False"):
        ens.adapt(person[:1], recalibrate="sometimes")


def test_an_adapted_model_round_trips(base, person, tmp_path):
    adapted = base.adapt(person[:1], seconds=5.0, method="offset")
    back = load_swivel(adapted.save(tmp_path / "me.safetensors"))
    assert back.adaptation_ == adapted.adaptation_
    X = person[1].features()
    np.testing.assert_allclose(back.predict(X), adapted.predict(X), rtol=0, atol=1e-12)


def test_adaptation_on_a_real_person():
    """ue_adl (right arm): a model of subjects 1-3 adapted on subject 4's first repetition of
    the two reaches (~7 s) is better on that subject's other reaches."""
    if not UE_ADL.is_dir():
        pytest.skip(f"real ue_adl recordings not found at {UE_ADL}")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        files = sorted((UE_ADL / "right").glob("ADL00[1-4]_[FA]R*_R.csv"))
        ds = load_demonstrations(files, side="right")
    train = [
        d.select(np.flatnonzero(d.well_conditioned())[::10]) for d in ds if d.subject != "ADL004"
    ]
    new = [d for d in ds if d.subject == "ADL004"]
    ad = [d for d in new if d.repetition == 1]
    test = [d for d in new if d.repetition != 1]
    m = fit_swivel(train, "ffnn", max_epochs=10, head="sincos")
    adapted = m.adapt(ad, seconds=30.0)
    assert adapted.adaptation_["recordings"] == ["ADL004_AR1_R", "ADL004_FR1_R"]

    def rmse(model):
        e = [angle_diff(model.predict_demo(d), d.psi())[d.well_conditioned()] for d in test]
        return float(np.sqrt(np.mean(np.concatenate(e) ** 2)))

    assert rmse(adapted) < 0.9 * rmse(m)
