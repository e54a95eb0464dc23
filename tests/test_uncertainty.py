"""Ensembles and the calibrated standard deviation of the swivel models (issue 9, point 7)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from helpers import rotate_elbow

import humanlike
from humanlike.datasets import default_demonstrations
from humanlike.exceptions import InvalidInputError, ModelFileError
from humanlike.learning import SwivelModel, fit_swivel, load_swivel
from humanlike.learning.ensemble import (
    calibrated_std,
    circular_stats,
    coverage,
    fit_calibration,
)
from humanlike.swivel import angle_diff

torch.set_num_threads(1)

DATA = Path(__file__).parent / "data"
NO_STD = (
    "Expected a model with an uncertainty estimate for return_std=True (an ensemble, "
    "fit_swivel(..., ensemble=5), or a calibrated model, calibrate=True), got a single "
    "uncalibrated network"
)


@pytest.fixture(scope="module")
def small():
    return [d.select(slice(0, 300)) for d in default_demonstrations(0)]


@pytest.fixture(scope="module")
def ens(small):
    return fit_swivel(small, "ffnn", ensemble=3, max_epochs=2, head="sincos", calibration_folds=3)


@pytest.fixture(scope="module")
def single(small):
    return fit_swivel(small, "ffnn", max_epochs=2, head="sincos")


def test_rotate_elbow_adds_to_psi(small):
    d = small[0]
    np.testing.assert_allclose(angle_diff(rotate_elbow(d, 0.3, "x").psi(), d.psi()), 0.3, atol=1e-9)


# ---------------------------------------------------------------- shapes and paths
def test_return_std_shapes_and_finite(ens, small):
    X = small[1].features()
    psi, sd = ens.predict(X, return_std=True)
    assert psi.shape == sd.shape == (300,)
    assert np.all(np.isfinite(psi)) and np.all(np.isfinite(sd)) and np.all(sd > 0)
    np.testing.assert_array_equal(psi, ens.predict(X))  # the same mean with or without std
    one = ens.predict(X[7], return_std=True)
    assert isinstance(one, tuple) and all(isinstance(v, float) for v in one)
    np.testing.assert_allclose(one, (psi[7], sd[7]), rtol=0, atol=1e-12)
    d_psi, d_sd = ens.predict_demo(small[1], return_std=True)
    np.testing.assert_array_equal(d_psi, psi)
    np.testing.assert_array_equal(d_sd, sd)
    assert ens.has_std and ens.n_members == 3 and ens.seeds_ == [0, 1, 2]
    assert ens.uncertainty_["source"] == "out-of-fold" and ens.uncertainty_["by"] == "subject"


def test_single_sample_kernels_equal_the_batch_path(ens, small):
    X = np.ascontiguousarray(small[2].features()[:40])
    psi, sd = ens.predict(X, return_std=True)
    one = np.array([ens.predict_one(np.ascontiguousarray(x)) for x in X])
    both = np.array([ens.predict_one_std(np.ascontiguousarray(x)) for x in X])
    np.testing.assert_allclose(one, psi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(both, np.stack([psi, sd], 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ens.torch_forward(X), psi, atol=2e-5)
    # the pose paths: predict_pose and the compiled pose_predictor (the controller's call)
    pos, rot = small[2].hand_pose_in_shoulder_frame()
    L = sum(small[2].arm_lengths())
    pred = ens.pose_predictor(arm_length=L, return_std=True)
    pred_mean = ens.pose_predictor(arm_length=L)
    for side in ("right", "left"):
        p_s = ens.pose_predictor(side=side, arm_length=L, return_std=True)
        for i in (0, 13, 39):
            p, R = pos[i].copy(), np.ascontiguousarray(rot[i])
            v = ens.predict_pose(p, R, side=side, arm_length=L, return_std=True)
            assert v == p_s(p, R)
            assert ens.predict_pose(p, R, side=side, arm_length=L) == v[0]
            if side == "right":
                np.testing.assert_allclose(v, (psi[i], sd[i]), rtol=0, atol=1e-9)
                assert pred(p, R) == v and pred_mean(p, R) == v[0]
    with pytest.raises(InvalidInputError, match="finite hand pose"):
        pred(np.full(3, np.nan), np.ascontiguousarray(rot[0]))


def test_members_differ_and_predict_their_circular_mean(ens, small):
    w = [m.state_dict()["hidden.weight"] for m in ens.members]
    assert not torch.equal(w[0], w[1]) and not torch.equal(w[1], w[2])
    X = small[3].features()
    P = ens._member_rows(X)
    assert P.shape == (3, 300) and np.ptp(P, axis=0).max() > 1e-3
    mean, spread = circular_stats(P)
    np.testing.assert_allclose(ens.predict(X), mean, atol=1e-12)
    a, b = ens.uncertainty_["a"], ens.uncertainty_["b"]
    np.testing.assert_allclose(ens.predict(X, return_std=True)[1], calibrated_std(spread, a, b))


def test_circular_stats_across_pi():
    P = np.array([[np.pi - 0.1], [-np.pi + 0.1]])
    mean, spread = circular_stats(P)
    assert abs(abs(mean[0]) - np.pi) < 1e-12
    assert spread[0] == pytest.approx(np.sqrt(-2 * np.log(np.cos(0.1))), rel=1e-12)
    assert circular_stats(np.zeros((1, 4)))[1].tolist() == [0.0] * 4


def test_std_grows_away_from_the_training_data(small):
    m = fit_swivel(
        small, "ffnn", ensemble=5, max_epochs=3, head="sincos", calibrate=False, clip_inputs=False
    )
    assert m.uncertainty_ is None and m.has_std  # raw spread: a = 1, b = 0
    X = np.concatenate([d.features() for d in small])
    near = np.median(m.predict(X, return_std=True)[1])
    span = X.max(0) - X.min(0)
    far = [np.median(m.predict(X + k * span, return_std=True)[1]) for k in (1.0, 3.0)]
    assert near < far[0] < far[1] and far[1] > 3 * near


# ---------------------------------------------------------------- calibration
@pytest.mark.parametrize("method", ["coverage", "ml"])
def test_fit_calibration_recovers_a_known_law(method):
    rng = np.random.default_rng(0)
    s = rng.uniform(0.01, 0.1, 20000)
    sigma = np.sqrt((2.0 * s) ** 2 + 0.1**2)
    e = rng.normal(0.0, sigma)
    a, b = fit_calibration(e, s, method=method)
    assert a == pytest.approx(2.0, rel=0.15) and b == pytest.approx(0.1, rel=0.1)
    sig = calibrated_std(s, a, b)
    assert coverage(e, sig, 1) == pytest.approx(0.683, abs=0.015)
    assert coverage(e, sig, 2) == pytest.approx(0.954, abs=0.01)
    # a fixed a: only the floor is fitted
    assert fit_calibration(e, s, a=2.0, method=method)[1] == pytest.approx(0.1, rel=0.1)
    # a single model (no spread): b alone, the error scale
    e1 = rng.normal(0.0, 0.2, 20000)
    assert fit_calibration(e1, np.zeros_like(e1), method=method) == pytest.approx(
        (1.0, 0.2), rel=0.05
    )


def test_fit_calibration_validates():
    with pytest.raises(InvalidInputError, match=r"one non-empty shape, got \(3,\) and \(2,\)"):
        fit_calibration(np.zeros(3), np.zeros(2))
    with pytest.raises(InvalidInputError, match="Expected method in"):
        fit_calibration(np.zeros(3), np.zeros(3), method="bayes")


def test_calibrated_std_covers_new_people_on_a_constructed_problem(small):
    """Every 'person' (a 25-frame piece of a recording) has its own psi offset, drawn from
    N(0, 0.3 rad): an ensemble trained on 40 people does not know a new person's offset, and
    the out-of-fold calibration has to widen its raw spread to cover it. (Seeds 0-3 of this
    construction: the raw spread covers 23-42 % of the errors within 2 std; the calibrated std
    75-91 % within 1 and 95-100 % within 2, wide like on real people with few folds.)"""
    rng = np.random.default_rng(0)
    people = []
    for i, d in enumerate(small):
        for k in range(12):
            piece = d.select(slice(25 * k, 25 * (k + 1)), name=f"{d.name}{k}")
            person = rotate_elbow(piece, float(rng.normal(0.0, 0.3)), piece.name)
            person.subject = f"p{i}{k}"
            people.append(person)
    order = rng.permutation(len(people))
    train = [people[i] for i in order[:40]]
    test = [people[i] for i in order[40:]]
    m = fit_swivel(train, "ffnn", ensemble=3, max_epochs=4, head="sincos", calibration_folds=4)
    es, ss, rs = [], [], []
    for d in test:
        psi, sd = m.predict_demo(d, return_std=True)
        es.append(np.asarray(angle_diff(psi, d.psi())))
        ss.append(sd)
        rs.append(circular_stats(m._member_rows(d.features()))[1])  # the raw spread
    e, s, r = np.concatenate(es), np.concatenate(ss), np.concatenate(rs)
    assert coverage(e, r, 2) < 0.5  # the members' spread alone is over-confident ...
    assert 0.5 <= coverage(e, s, 1) <= 0.95  # ... the calibrated std is not
    assert coverage(e, s, 2) >= 0.9


def test_a_calibrated_single_network_reports_its_floor(small):
    m = fit_swivel(small, "ffnn", max_epochs=2, calibrate=True, calibration_folds=2)
    assert m.n_members == 1 and m.has_std and m.uncertainty_["n_folds"] == 2
    psi, sd = m.predict(small[0].features(), return_std=True)
    np.testing.assert_array_equal(sd, m.uncertainty_["b"])
    u = m.uncertainty_
    assert 0.3 * u["rmse"] < u["b"] < 2.0 * u["rmse"]  # the held-out error scale
    p, R = (a[5] for a in small[0].hand_pose_in_shoulder_frame())
    assert m.predict_pose(p, R, return_std=True) == (m.predict_pose(p, R), m.uncertainty_["b"])
    assert m.pose_predictor(return_std=True)(p, np.ascontiguousarray(R))[1] == m.uncertainty_["b"]


def test_return_std_of_a_single_uncalibrated_model_is_refused(single, small):
    x = small[0].features()
    for call in (
        lambda: single.predict(x, return_std=True),
        lambda: single.predict(x[0], return_std=True),
        lambda: single.predict_one_std(np.ascontiguousarray(x[0])),
        lambda: single.predict_demo(small[0], return_std=True),
        lambda: single.pose_predictor(return_std=True),
    ):
        with pytest.raises(InvalidInputError) as exc:
            call()
        assert str(exc.value) == NO_STD


def test_ensembles_need_matching_members(small, single):
    other = fit_swivel(small, "ffnn", max_epochs=2, head="angle")
    with pytest.raises(InvalidInputError, match="config \\(but the seed\\)"):
        SwivelModel.from_members([single, other])
    with pytest.raises(InvalidInputError, match="at least 2 calibration folds, got 1"):
        fit_swivel(small, "ffnn", ensemble=2, max_epochs=1, calibration_folds=1)
    with pytest.raises(InvalidInputError, match="at least 2 recordings or subjects"):
        fit_swivel(small[:1], "ffnn", ensemble=2, max_epochs=1)
    with pytest.raises(InvalidInputError, match="at least 1 member, got 0"):
        fit_swivel(small, "ffnn", ensemble=0, max_epochs=1)


def test_deep_copy_has_its_own_ensemble_buffers(ens, small):
    c = copy.deepcopy(ens)
    assert c._ens.work is not ens._ens.work
    x = np.ascontiguousarray(small[0].features()[3])
    assert c.predict_one_std(x) == ens.predict_one_std(x)


def test_lstm_ensemble(small):
    m = fit_swivel(small, "lstm", ensemble=2, max_epochs=1, hidden=8, calibrate=False)
    X = small[0].features()[:20]
    psi, sd = m.predict(X, return_std=True)
    assert psi.shape == sd.shape == (20,) and np.all(np.isfinite(sd))
    m.reset()
    one = [m.predict_one_std(np.ascontiguousarray(x)) for x in X[:3]]
    assert all(np.isfinite(v).all() for v in one)


# ---------------------------------------------------------------- files
def test_ensemble_save_load_round_trip(ens, small, tmp_path):
    path = ens.save(tmp_path / "ens.safetensors")
    back = load_swivel(path)
    assert back.n_members == 3 and back.seeds_ == ens.seeds_
    assert back.uncertainty_ == ens.uncertainty_
    for a, b in zip(back.members, ens.members, strict=True):
        for k, v in b.state_dict().items():
            assert torch.equal(a.state_dict()[k], v), k
    X = small[4].features()
    got_want = zip(back.predict(X, return_std=True), ens.predict(X, return_std=True), strict=True)
    for got, want in got_want:
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    from safetensors import safe_open

    with safe_open(str(path), framework="pt") as fh:
        meta = json.loads(fh.metadata()["humanlike"])
        keys = set(fh.keys())
    assert meta["format_version"] == 2 and meta["ensemble"] == {"n_members": 3, "seeds": [0, 1, 2]}
    assert {"member1.hidden.weight", "member2.out.bias", "module.hidden.weight"} <= keys


def test_single_models_are_still_written_as_version_1(single, tmp_path):
    from safetensors import safe_open

    path = single.save(tmp_path / "one.safetensors")
    with safe_open(str(path), framework="pt") as fh:
        meta = json.loads(fh.metadata()["humanlike"])
    assert meta["format_version"] == 1 and "ensemble" not in meta


@pytest.mark.parametrize("kind", ["dcnn", "ffnn"])
def test_old_files_load_without_uncertainty(kind):
    expected = json.loads((DATA / "swivel_format1_expected.json").read_text())
    m = load_swivel(DATA / f"swivel_{kind}_format1.safetensors")
    assert m.n_members == 1 and not m.has_std and m.uncertainty_ is None
    np.testing.assert_allclose(
        m.predict(np.array(expected["x"])), expected[kind]["psi"], rtol=0, atol=1e-12
    )
    with pytest.raises(InvalidInputError) as exc:
        m.predict(np.array(expected["x"]), return_std=True)
    assert str(exc.value) == NO_STD


def test_corrupt_ensemble_files_fail_clearly(ens, tmp_path):
    from safetensors import safe_open
    from safetensors.torch import save_file

    good = ens.save(tmp_path / "good.safetensors")
    with safe_open(str(good), framework="pt") as fh:
        meta = json.loads(fh.metadata()["humanlike"])
        tensors = {k: fh.get_tensor(k) for k in fh.keys()}

    def write(name, meta_, tensors_=tensors):
        p = tmp_path / name
        save_file(tensors_, str(p), metadata={"humanlike": json.dumps(meta_)})
        return p

    no2 = {k: v for k, v in tensors.items() if not k.startswith("member2.")}
    with pytest.raises(ModelFileError, match=r"needs weights under \['member1', 'member2'\]"):
        load_swivel(write("no2.safetensors", meta, no2))
    fewer = dict(meta, ensemble={"n_members": 2, "seeds": [0, 1]})
    with pytest.raises(ModelFileError, match=r"found \['member1', 'member2'\]"):
        load_swivel(write("fewer.safetensors", fewer))
    bad_w = dict(tensors, **{"member1.hidden.weight": torch.zeros(3, 6)})
    with pytest.raises(ModelFileError, match="weight shapes of member 1 do not match"):
        load_swivel(write("badw.safetensors", meta, bad_w))
    neg = dict(meta, uncertainty=dict(meta["uncertainty"], b=-1.0))
    with pytest.raises(ModelFileError, match="bad ensemble or uncertainty metadata"):
        load_swivel(write("neg.safetensors", neg))
    with pytest.raises(
        ModelFileError, match="format version 3, this humanlike reads versions 1, 2"
    ):
        load_swivel(write("v3.safetensors", dict(meta, format_version=3)))
    assert humanlike.load_swivel(good).n_members == 3


def test_ensemble_kernels_equal_their_python_source(ens, small):
    """The compiled ensemble kernels against their own source run as Python (py_func)."""
    from humanlike.learning import _kernels as K

    e = ens._ens
    x = np.ascontiguousarray(small[0].features()[11])
    pos, rot = small[0].hand_pose_in_shoulder_frame()
    p, R = pos[11].copy(), np.ascontiguousarray(rot[11])
    args = (e.fpar, e.ipar, e.work, e.eo)
    assert K._ens_sum(x, *args) == pytest.approx(K._ens_sum.py_func(x, *args), abs=1e-14)
    assert K.ens_x_psi(x, *args) == pytest.approx(K.ens_x_psi.py_func(x, *args), abs=1e-14)
    assert K.ens_x_psi_std(x, *args, e.cal) == pytest.approx(
        K.ens_x_psi_std.py_func(x, *args, e.cal), abs=1e-14
    )
    for s_, c_, n in ((0.3, 2.9, 3), (0.0, 0.0, 2), (0.0, 3.0, 3)):
        assert K._spread(s_, c_, n, e.cal) == K._spread.py_func(s_, c_, n, e.cal)
    for mirror in (False, True):
        pose = (p, R, 1.1, mirror, *args, e.cal, e.xbuf)
        assert K.ens_pose_psi_std(*pose) == pytest.approx(
            K.ens_pose_psi_std.py_func(*pose), abs=1e-14
        )
    pre = np.zeros(K.PRE_SIZE)
    pre[0], pre[1:4], pre[7] = 1.3, (0.0, 0.0, -0.08), 0.0
    pre[8:17] = np.eye(3)[[1, 0, 2]].ravel()
    mapped = (p, R, pre, 1.0, False, *args, e.cal, e.xbuf)
    assert K.ens_mapped_pose_psi_std(*mapped) == pytest.approx(
        K.ens_mapped_pose_psi_std.py_func(*mapped), abs=1e-14
    )
    assert K._map_pose9(p, R, pre) == pytest.approx(K._map_pose9.py_func(p, R, pre), abs=1e-15)


def test_members_that_cancel_give_the_floor_not_nan_when_a_is_zero():
    """R = 0 (members exactly opposed) makes the spread infinite; with a = 0 the calibrated
    std is the constant b on both paths, never 0 * inf = NaN."""
    from humanlike.learning import _kernels as K

    cal = np.array([0.0, 0.2])
    assert K._spread(0.0, 0.0, 2, cal) == pytest.approx(0.2)
    assert calibrated_std(np.array([np.inf, 0.1]), 0.0, 0.2) == pytest.approx([0.2, 0.2])
    assert np.isinf(K._spread(0.0, 0.0, 2, np.array([1.0, 0.2])))
