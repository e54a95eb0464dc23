"""Residual models on the comfort prior and the prior as a model of its own (issue 9, point 4)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

import humanlike
from humanlike.control.teleop import HumanSwivelSource
from humanlike.datasets import ComfortPrior, default_demonstrations
from humanlike.datasets.features import REFERENCE_ARM_LENGTH, rotvec_to_rotation
from humanlike.datasets.prior import REFERENCE_LENGTHS, _feature_psi
from humanlike.exceptions import InvalidInputError, ModelFileError
from humanlike.learning import SwivelModel, fit_swivel, load_swivel
from humanlike.learning.training import make_config, train_swivel_model
from humanlike.swivel import angle_diff, wrap_angle

torch.set_num_threads(1)

# a prior unlike the default, so that "the base is added" cannot pass by accident
PRIOR = ComfortPrior(
    w_wrist=0.9, w_pronation=0.4, w_torso=2.0, w_back=1.5, phi0=-0.4, psi_offset=0.3
)


@pytest.fixture(scope="module")
def small():
    return [d.select(slice(0, 300)) for d in default_demonstrations(0)]


@pytest.fixture(scope="module")
def residual(small):
    cfg = make_config("dcnn", base="prior", max_epochs=2)
    return train_swivel_model("dcnn", small, cfg, base=PRIOR)


@pytest.fixture(scope="module")
def residual_ens(small):
    cfg = make_config("ffnn", base="prior", max_epochs=2)
    members = [
        train_swivel_model("ffnn", small, replace(cfg, seed=s), base=PRIOR) for s in range(3)
    ]
    return SwivelModel.from_members(members, {"a": 1.2, "b": 0.05})


def _network_alone(m: SwivelModel) -> SwivelModel:
    """The same networks without the base (what the residual model adds the prior to)."""
    return SwivelModel(
        m.kind, replace(m.config, base="none"), m.members[0], m.x_mean_, m.x_std_,
        m.psi_center_, x_range=(m.x_lo_, m.x_hi_), extra_members=m.members[1:],
        seeds=m.seeds_, uncertainty=m.uncertainty_,
    )  # fmt: skip


def _mean_dev(a, b) -> float:
    return float(np.max(np.abs(angle_diff(a, b))))


# ---------------------------------------------------------------- the prior's fast paths
def test_prior_predict_one_matches_predict_and_the_plain_python_kernel(small):
    X = small[2].features()
    batch = PRIOR.predict(X)
    one = np.array([PRIOR.predict_one(np.ascontiguousarray(x)) for x in X])
    assert _mean_dev(one, batch) < 1e-9
    p, R = np.empty(3), np.empty((3, 3))
    L1, L2 = REFERENCE_LENGTHS
    py = [_feature_psi.py_func(x, L1, L2, PRIOR.as_array(), p, R) for x in X[:50]]
    assert _mean_dev(np.array(py), one[:50]) < 1e-12
    assert np.isnan(PRIOR.predict_one(np.full(6, np.nan)))


@pytest.mark.parametrize("side", ["right", "left"])
def test_prior_pose_predictor_is_predict_pose_of_the_mapped_pose(side):
    rng = np.random.default_rng(1)
    Q = Rotation.random(random_state=2).as_matrix()
    f = PRIOR.pose_predictor(1.3, (0.01, 0.02, 0.0), (0.1, 0.0, 0.2), Q, side=side, arm_length=0.6)
    k = 0.6 / REFERENCE_ARM_LENGTH
    for _ in range(20):
        p = np.array([0.35, 0.15 * rng.standard_normal(), -0.2])
        R = rotvec_to_rotation(rng.normal(size=(1, 3)))[0]
        pm = 1.3 * p + R @ np.array([0.01, 0.02, 0.0]) - np.array([0.1, 0.0, 0.2])
        ref = PRIOR.predict_pose(
            pm, R @ Q, side=side, lengths=(REFERENCE_LENGTHS[0] * k, REFERENCE_LENGTHS[1] * k)
        )
        assert f(p, R) == pytest.approx(ref, abs=1e-12)
    with pytest.raises(InvalidInputError, match="Expected a finite hand pose"):
        f(np.full(3, np.nan), np.eye(3))


def test_prior_pose_predictor_refuses_std_and_bad_mappings():
    with pytest.raises(InvalidInputError, match="no uncertainty estimate"):
        PRIOR.pose_predictor(return_std=True)
    with pytest.raises(InvalidInputError, match="Expected arm_length > 0"):
        PRIOR.pose_predictor(arm_length=0.0)
    with pytest.raises(InvalidInputError, match="rotation_offset of shape"):
        PRIOR.pose_predictor(rotation_offset=np.eye(2))
    with pytest.raises(InvalidInputError, match="finite pose mapping"):
        PRIOR.pose_predictor(float("nan"))


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        (
            {"hand_offset": (1.0, 2.0)},
            "hand_offset, origin of shape (3,), got shapes (), (2,), (3,)",
        ),
        ({"origin": "ab"}, "Expected origin to be real numbers [m], got str"),
        ({"position_scale": "x"}, "Expected position_scale to be a real number, got str"),
        ({"rotation_offset": [[1j, 0, 0]] * 3}, "rotation_offset to be real numbers, got complex"),
    ],
)
def test_both_pose_predictors_name_a_bad_mapping(kw, message):
    """The prior's and a model's pose_predictor share one check (a bare ValueError before)."""
    model = fit_swivel(default_demonstrations(0)[:1], max_epochs=1, base="none")
    for owner in (PRIOR, model):
        with pytest.raises(InvalidInputError) as err:
            owner.pose_predictor(**kw)
        assert message in str(err.value)


def test_the_prior_drives_the_teleop_swivel_source_like_a_model():
    src = HumanSwivelSource(PRIOR, np.zeros(3), np.zeros(3), 1.0, np.zeros(3), np.eye(3))
    p, R = np.array([0.3, -0.1, -0.25]), rotvec_to_rotation(np.array([[0.2, -0.3, 0.1]]))[0]
    assert src(p, R) == pytest.approx(PRIOR.predict_pose(p, R), abs=1e-12)


# ---------------------------------------------------------------- the residual model
def test_residual_model_is_the_prior_plus_the_network(residual, small):
    X = small[1].features()
    net = _network_alone(residual).predict(X)
    want = wrap_angle(net + PRIOR.predict(X))
    assert _mean_dev(residual.predict(X), want) < 1e-9
    # and the base matters: the network alone is far from the residual model's psi
    assert _mean_dev(residual.predict(X), net) > 0.1


def test_residual_paths_agree(residual, small):
    X = small[3].features()
    batch = residual.predict(X)
    one = np.array([residual.predict(np.ascontiguousarray(x)) for x in X])
    assert _mean_dev(one, batch) < 1e-9
    assert _mean_dev(residual.torch_forward(X), batch) < 1e-5
    d = small[3]
    assert _mean_dev(residual.predict_demo(d), batch) < 1e-12


@pytest.mark.parametrize("side", ["right", "left"])
def test_residual_pose_paths_match_the_feature_path(residual, side):
    rng = np.random.default_rng(3)
    Q = Rotation.random(random_state=4).as_matrix()
    fast = residual.pose_predictor(1.2, (0.0, 0.01, 0.02), (0.05, 0.0, 0.1), Q, side=side)
    for _ in range(10):
        p = np.array([0.35, 0.1 * rng.standard_normal(), -0.2])
        R = rotvec_to_rotation(rng.normal(size=(1, 3)))[0]
        pm = 1.2 * p + R @ np.array([0.0, 0.01, 0.02]) - np.array([0.05, 0.0, 0.1])
        ref = residual.predict_pose(pm, R @ Q, side=side)
        assert fast(p, R) == pytest.approx(ref, abs=1e-9)


def test_residual_ensemble_std_is_the_networks(residual_ens, small):
    X = small[0].features()
    psi, sd = residual_ens.predict(X, return_std=True)
    net_psi, net_sd = _network_alone(residual_ens).predict(X, return_std=True)
    np.testing.assert_allclose(sd, net_sd, atol=1e-12)
    assert _mean_dev(psi, wrap_angle(net_psi + PRIOR.predict(X))) < 1e-9
    one = [residual_ens.predict_one_std(np.ascontiguousarray(x)) for x in X[:40]]
    assert _mean_dev(np.array([a for a, _ in one]), psi[:40]) < 1e-9
    np.testing.assert_allclose([s for _, s in one], sd[:40], atol=1e-12)
    f = residual_ens.pose_predictor(return_std=True)
    p, R = np.array([0.3, -0.05, -0.2]), rotvec_to_rotation(np.array([[0.1, 0.2, -0.1]]))[0]
    assert f(p, R) == pytest.approx(residual_ens.predict_pose(p, R, return_std=True), abs=1e-9)


def test_residual_file_round_trip_and_a_file_without_its_base(residual, small, tmp_path):
    X = small[0].features()
    path = residual.save(tmp_path / "r.safetensors")
    back = load_swivel(path)
    assert back.base_ == PRIOR and back.config.base == "prior"
    np.testing.assert_array_equal(back.predict(X), residual.predict(X))
    # drop the stored prior: refused, not silently a different model
    from safetensors import safe_open
    from safetensors.torch import save_file

    with safe_open(str(path), framework="pt") as fh:
        meta = json.loads(fh.metadata()["humanlike"])
        tensors = {k: fh.get_tensor(k) for k in fh.keys()}
    del meta["base"]
    bad = tmp_path / "nobase.safetensors"
    save_file(tensors, str(bad), metadata={"humanlike": json.dumps(meta)})
    with pytest.raises(ModelFileError, match="config.base is 'prior' but the file holds no base"):
        load_swivel(bad)
    meta["base"] = {"format": "something else"}
    save_file(tensors, str(bad), metadata={"humanlike": json.dumps(meta)})
    with pytest.raises(ModelFileError, match="base: expected format"):
        load_swivel(bad)


def test_residual_adaptation_adapts_the_networks_to_the_residual(residual, small):
    d = small[1]
    before = residual.predict_demo(d)
    adapted = residual.adapt([d], method="offset", seconds=30.0, min_seconds=0.5)
    assert adapted.base_ == PRIOR
    # the person's offset is the circular mean of the residual on the adaptation frames
    off = adapted.adaptation_["offset"]
    assert np.isfinite(off)
    assert _mean_dev(adapted.predict_demo(d), wrap_angle(before + off)) < 1e-5
    tuned = residual.adapt([d], method="finetune", epochs=2, seconds=30.0, min_seconds=0.5)
    assert np.all(np.isfinite(tuned.predict_demo(d)))


def test_cli_set_keeps_words_for_word_fields():
    from humanlike.cli.learning import _parse_select, _parse_set

    assert _parse_set(("base=none", "head=angle", "train_rate_hz=none")) == {
        "base": "none",
        "head": "angle",
        "train_rate_hz": None,
    }
    assert _parse_select(("base=none,prior",)) == {"base": ["none", "prior"]}


def test_residual_config_errors(small):
    with pytest.raises(InvalidInputError, match=r"Expected base in \('auto', 'none', 'prior'\)"):
        make_config("dcnn", base="ridge")
    cfg = make_config("ffnn", base="prior", max_epochs=1)
    with pytest.raises(InvalidInputError, match="needs the hand orientation"):
        train_swivel_model("ffnn", small, cfg, use_orientation=False)
    m = train_swivel_model("ffnn", small, make_config("ffnn", max_epochs=1, base="none"))
    with pytest.raises(InvalidInputError, match="exactly when config.base == 'prior'"):
        SwivelModel(m.kind, m.config, m.module, m.x_mean_, m.x_std_, 0.0, base=PRIOR)
    with pytest.raises(InvalidInputError, match="config.base 'none' or 'prior', got 'auto'"):
        SwivelModel(m.kind, replace(m.config, base="auto"), m.module, m.x_mean_, m.x_std_, 0.0)


def test_the_default_base_is_the_prior_for_pose_inputs_and_none_for_positions(small):
    pose = fit_swivel(small[:2], "ffnn", max_epochs=1)
    assert pose.config.base == "prior" and pose.base_ is not None
    pos = fit_swivel(small[:2], "ffnn", max_epochs=1, use_orientation=False)
    assert pos.config.base == "none" and pos.base_ is None and pos.n_features_ == 3
    # one prior fit per training set: a second model on the same recordings reuses it
    again = fit_swivel(small[:2], "dcnn", max_epochs=1)
    assert again.base_ is pose.base_


def test_fit_swivel_trains_a_residual_on_a_prior_fitted_from_the_hand_chosen_start(small):
    m = fit_swivel(small[:2], "ffnn", base="prior", max_epochs=1)
    assert m.base_ is not None and m.base_.fit_info["n_recordings"] == 2
    assert m.base_ == ComfortPrior.hand_chosen().fit(small[:2])


# ---------------------------------------------------------------- fit_swivel(model="prior")
def test_fit_swivel_prior_returns_a_fitted_comfort_prior(small):
    p = humanlike.fit_swivel(small, model="prior", maxiter=30)
    assert isinstance(p, ComfortPrior)
    assert p.fit_info["maxiter"] == 30 and p.fit_info["n_recordings"] == len(small)
    assert p == ComfortPrior().fit(small, maxiter=30)
    with pytest.raises(InvalidInputError, match=r"Unknown prior option\(s\) \['hidden'\]"):
        humanlike.fit_swivel(small, model="prior", hidden=3)
    with pytest.raises(InvalidInputError, match="ensemble=1, no calibration and 6-D inputs"):
        humanlike.fit_swivel(small, model="prior", ensemble=3)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        (0.0, r"Expected arm_length in \(0, inf\) \[m\], got 0.0"),
        (-1.0, r"Expected arm_length in \(0, inf\) \[m\], got -1.0"),
        ("0.5", r"Expected arm_length > 0 \[m\] as a number, got '0.5'"),
        (float("nan"), r"Expected arm_length to be a finite scalar \[m\], got nan"),
    ],
)
def test_pose_paths_refuse_a_bad_arm_length(residual, value, message):
    p, R = np.array([0.3, -0.05, -0.2]), np.eye(3)
    with pytest.raises(InvalidInputError, match=message):
        residual.predict_pose(p, R, arm_length=value)
    with pytest.raises(InvalidInputError, match=message):
        residual.pose_predictor(arm_length=value)
