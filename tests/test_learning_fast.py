"""The compiled single-sample path (humanlike.learning._kernels) against the NumPy/torch paths."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from humanlike.control.teleop import HumanSwivelSource
from humanlike.datasets import default_demonstrations
from humanlike.datasets.features import NEUTRAL_HAND, REFERENCE_ARM_LENGTH, mirror_pose
from humanlike.exceptions import InvalidInputError
from humanlike.learning import _kernels as K
from humanlike.learning import fit_swivel

torch.set_num_threads(1)


@pytest.fixture(scope="module")
def small():
    return [d.select(slice(0, 300)) for d in default_demonstrations(0)]


@pytest.fixture(scope="module")
def models(small):
    out = {}
    for kind in ("dcnn", "ffnn", "cfnn"):
        for head in ("angle", "sincos"):
            for clip in (True, False):
                out[kind, head, clip] = fit_swivel(
                    small, kind, head=head, clip_inputs=clip, max_epochs=1
                )
    return out


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    # around the training workspace and far outside it (clipping)
    P = rng.normal([0.2, -0.1, -0.3], 0.25, (n, 3))
    P[::5] *= 4.0
    Rs = Rotation.random(n, random_state=seed).as_matrix()
    return P, np.ascontiguousarray(Rs)


def _reference_psi(m, p, R, side="right", arm_length=None):
    """predict_pose as computed before the kernels: NumPy features, clip, dense forward, head."""
    if side == "left":
        p, R = mirror_pose(p, R)
    s = 1.0 if arm_length is None else REFERENCE_ARM_LENGTH / arm_length
    rv = Rotation.from_matrix(NEUTRAL_HAND.T @ R).as_rotvec()
    x = np.concatenate([p * s, rv])[: m.n_features_]
    psi = float(m._predict_rows(x[None])[0])  # np.clip + predict_batch + _finish
    return -psi if side == "left" else psi


def test_kernels_spell_out_the_neutral_hand():
    """``_kernels._rotvec9`` writes ``NEUTRAL_HAND^T`` entry by entry (no matrix argument): a
    changed neutral hand in ``datasets.features`` must fail here, not bend every prediction."""
    np.testing.assert_allclose(
        NEUTRAL_HAND.T, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], rtol=0, atol=1e-15
    )


def test_rotvec_kernel_matches_scipy():
    _, Rs = _poses(300, seed=3)
    for R in Rs:
        ref = Rotation.from_matrix(NEUTRAL_HAND.T @ R).as_rotvec()
        if np.linalg.norm(ref) > math.pi - 1e-6:  # +-pi: either sign is right
            continue
        np.testing.assert_allclose(K.rotvec_rel_neutral(R), ref, atol=1e-12)
    assert np.allclose(K.rotvec_rel_neutral(NEUTRAL_HAND), 0.0, atol=1e-15)


def test_wrap_kernel():
    for a in np.linspace(-20, 20, 401):
        w = K.wrap(float(a))
        assert -math.pi < w <= math.pi and math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
    assert K.wrap(-math.pi) == pytest.approx(math.pi)


@pytest.mark.parametrize("kind", ["dcnn", "ffnn", "cfnn"])
@pytest.mark.parametrize("head", ["angle", "sincos"])
@pytest.mark.parametrize("clip", [True, False])
def test_pose_kernel_matches_numpy_path(models, kind, head, clip):
    m = models[kind, head, clip]
    assert m._net is not None
    P, Rs = _poses(60, seed=1)
    pairs = list(zip(P, Rs, strict=True))
    for side in ("right", "left"):
        for L in (None, 0.7):
            got = [m.predict_pose(p, R, side=side, arm_length=L) for p, R in pairs]
            ref = [_reference_psi(m, p, R, side, L) for p, R in pairs]
            np.testing.assert_allclose(got, ref, rtol=0, atol=1e-9)
    # and the eager torch module (float32)
    X = np.array([np.concatenate([p, Rotation.from_matrix(NEUTRAL_HAND.T @ R).as_rotvec()])
                  for p, R in zip(P, Rs, strict=True)])  # fmt: skip
    one = np.array([m.predict_one(np.ascontiguousarray(x)) for x in X])
    d = np.abs(np.angle(np.exp(1j * (one - m.torch_forward(X)))))
    assert d.max() < 2e-5


def test_predict_one_kernel_equals_batch(models, small):
    m = models["dcnn", "angle", True]
    X = np.vstack([small[0].features()[:50], small[0].features()[:50] * 3.0])
    np.testing.assert_allclose([m.predict(x) for x in X], m.predict(X), rtol=0, atol=1e-12)
    raw = m._fast.predict_one(np.ascontiguousarray(X[0]))
    np.testing.assert_allclose(raw, m._fast.predict_batch(np.clip(X[:1], m.x_lo_, m.x_hi_))[0])


def test_position_only_model_uses_the_kernel(small):
    m = fit_swivel(small, "dcnn", use_orientation=False, max_epochs=1)
    P, Rs = _poses(20, seed=4)
    for p in P:
        assert m.predict_pose(p) == pytest.approx(_reference_psi(m, p, np.eye(3)), abs=1e-9)


def test_predict_pose_validation(models):
    m = models["dcnn", "angle", True]
    with pytest.raises(InvalidInputError, match="finite"):
        m.predict_pose([np.nan, 0, 0], np.eye(3))
    with pytest.raises(InvalidInputError, match="finite"):
        m.predict_pose([0.2, 0, 0], np.full((3, 3), np.inf))
    with pytest.raises(InvalidInputError, match="side"):
        m.predict_pose([0.2, 0, 0], np.eye(3), side="up")
    # other array layouts and list inputs give the same result
    P, Rs = _poses(3, seed=5)
    a = m.predict_pose(P[0], Rs[0])
    assert m.predict_pose(list(P[0]), np.asfortranarray(Rs[0])) == a
    assert m.predict_pose(P[:, 0] * 0 + P[0], Rs[0].T.copy().T) == a


class _Generic:
    """Hides pose_predictor: HumanSwivelSource takes its NumPy path."""

    def __init__(self, m):
        self.m = m

    def predict_pose(self, p, R):
        return self.m.predict_pose(p, R)


@pytest.mark.parametrize("kind", ["dcnn", "ffnn", "cfnn"])
@pytest.mark.parametrize("identity", [True, False])
def test_human_swivel_source_fast_path_equals_generic(models, kind, identity):
    m = models[kind, "angle", True]
    S = np.array([0.0, 0.0, 0.31])
    w_in_hand = np.array([0.0, 0.0, -0.078])
    R_off = np.eye(3) if identity else Rotation.from_euler("xyz", [0.1, 0.2, 0.3]).as_matrix()
    args = (S, w_in_hand, 1.4, np.array([0.1, 0.0, 0.2]), R_off)
    fast = HumanSwivelSource(m, *args)
    slow = HumanSwivelSource(_Generic(m), *args)
    assert fast._fast is not None and slow._fast is None
    P, Rs = _poses(50, seed=2)
    P = P * 1.4 + S
    got = [fast(p, R) for p, R in zip(P, Rs, strict=True)]
    ref = [slow(p, R) for p, R in zip(P, Rs, strict=True)]
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
    with pytest.raises(InvalidInputError, match="finite"):
        fast(np.array([np.nan, 0.0, 0.0]), Rs[0])


def test_lstm_keeps_its_path(small):
    m = fit_swivel(small, "lstm", max_epochs=1)
    assert m._net is None and m.pose_predictor() is None
    src = HumanSwivelSource(m, np.zeros(3), np.zeros(3), 1.0, np.zeros(3), np.eye(3))
    P, Rs = _poses(2, seed=6)
    m.reset()
    a = src(P[0], Rs[0])
    m.reset()
    assert a == pytest.approx(m.predict_pose(P[0], Rs[0]), abs=1e-12)


@pytest.mark.parametrize("kind", ["dcnn", "lstm"])
def test_a_deep_copy_has_its_own_work_buffers(models, small, kind):
    """The class docstring's advice for threads: a copy predicts the same from its own buffers."""
    m = models["dcnn", "angle", True] if kind == "dcnn" else fit_swivel(small, "lstm", max_epochs=1)
    c = copy.deepcopy(m)
    if kind == "dcnn":
        assert c._net is c._fast.single
        assert not np.shares_memory(c._net.work, m._net.work)
    else:
        assert not np.shares_memory(c._fast._buf, m._fast._buf)
    X = small[1].features()[:20]
    m.reset()
    c.reset()
    mine = [m.predict(x) for x in X]
    m.predict(X[0] * 2.0)  # the original's state moves on; the copy's does not
    assert [c.predict(x) for x in X] == mine
