"""Models, fit_swivel, the fast path, save/load, wrap-aware metrics."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

import humanlike
from humanlike.datasets import Demonstration, default_demonstrations
from humanlike.exceptions import InvalidInputError, ModelFileError
from humanlike.learning import (
    DCNNConfig,
    FFNNConfig,
    SwivelConfig,
    SwivelModel,
    fit_swivel,
    load_swivel,
)
from humanlike.learning.inputs import homogeneous_input, network_input
from humanlike.learning.models import DCNN
from humanlike.learning.training import training_rows, wrapped_mse
from humanlike.swivel import angle_rmse, wrap_angle

torch.set_num_threads(1)

DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def demos():
    return default_demonstrations(0)


@pytest.fixture(scope="module")
def small(demos):
    """A few hundred samples of every task (fast fits)."""
    return [d.select(slice(0, 300)) for d in demos]


@pytest.fixture(scope="module")
def trained(small):
    return {k: fit_swivel(small, k, max_epochs=1) for k in ("dcnn", "ffnn", "cfnn", "lstm")}


# ---------------------------------------------------------------- the DCNN of SPEC.md
def test_dcnn_has_364_parameters_and_spec_shapes():
    """The paper's DCNN (one angle output): 364 parameters; the default sin/cos head adds the
    second output's 144 weights and bias."""
    net = DCNN(6, DCNNConfig(head="angle"))
    assert sum(p.numel() for p in net.parameters() if p.requires_grad) == 364
    two = DCNN(6, DCNNConfig())
    assert sum(p.numel() for p in two.parameters() if p.requires_grad) == 364 + 145
    x = torch.zeros(7, 1, 6, 3)
    net.eval()
    h1 = torch.relu(net.bn1(net.conv1(torch.nn.functional.pad(x, (0, 1, 0, 1)))))
    assert h1.shape == (7, 5, 6, 3)  # 'same' padding
    h2 = torch.relu(net.bn2(net.conv2(torch.nn.functional.pad(h1, (0, 1, 0, 1)))))
    assert h2.shape == (7, 8, 6, 3) and h2.flatten(1).shape[1] == 144
    assert net(x).shape == (7, 1)
    assert net.fc.in_features == 144 and net.drop.p == 0.3
    # same padding as PyTorch's padding="same" for the even 2x2 kernel
    ref = torch.nn.Conv2d(1, 5, 2, padding="same")
    ref.load_state_dict(net.conv1.state_dict())
    x = torch.randn(3, 1, 6, 3)
    torch.testing.assert_close(ref(x), net.conv1(torch.nn.functional.pad(x, (0, 1, 0, 1))))


def test_paper_optimiser_defaults():
    from humanlike.learning import LSTMConfig

    c = DCNNConfig()
    assert (c.lr, c.batch_size, c.lr_drop_factor, c.lr_drop_period) == (1e-3, 50, 1e-3, 500)
    c = LSTMConfig()
    assert (c.hidden, c.dropout, c.lr, c.batch_size, c.lr_drop_factor, c.lr_drop_period) == (
        150,
        0.3,
        1e-2,
        50,
        0.02,
        5,
    )


def test_homogeneous_input_eq1():
    X = np.array([[1.0, 2.0], [3.0, 6.0]])
    m, s = np.array([2.0, 4.0]), np.array([1.0, 2.0])
    xh = homogeneous_input(X, m, s)
    assert xh.shape == (2, 1, 2, 3)
    np.testing.assert_array_equal(xh[0, 0], [[1, -1, -1], [2, -2, -1]])


def test_eq1_uses_training_statistics_only(demos):
    """x_mean_/x_std_ are the training features' statistics; test data cannot move them."""
    train, test = demos[:4], demos[4]
    m = fit_swivel(train, "dcnn", max_epochs=1)
    # the statistics of the frames trained on (well conditioned, thinned: training_rows)
    rows = training_rows(train, m.config)
    X = np.concatenate([d.features()[r] for d, r in zip(train, rows, strict=True)])
    assert len(X) == m.train_info_["n_train"]
    np.testing.assert_allclose(m.x_mean_, X.mean(0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.x_std_, X.std(0), rtol=0, atol=1e-12)
    Xt = test.features()
    assert not np.allclose(m.x_mean_, Xt.mean(0), atol=1e-3)
    # each prediction depends on its own sample only (no statistics of the test batch)
    p_all = m.predict(Xt)
    p_half = m.predict(Xt[:100] + 0.0)
    p_shift = m.predict(np.vstack([Xt[:100], Xt[100:] + 5.0]))
    # (to rounding: a batch's matrix products may sum in another order)
    np.testing.assert_allclose(p_all[:100], p_half, rtol=0, atol=1e-12)
    np.testing.assert_allclose(p_all[:100], p_shift[:100], rtol=0, atol=1e-12)
    assert m.predict(Xt[7]) == pytest.approx(p_all[7], abs=1e-12)


def test_fit_swivel_default_data_beats_training_mean(demos):
    """DCNN via fit_swivel, default data, held-out last quarter of every trajectory."""
    cut = [int(0.75 * len(d)) for d in demos]
    train = [d.select(slice(0, c)) for d, c in zip(demos, cut, strict=True)]
    test = [d.select(slice(c, None)) for d, c in zip(demos, cut, strict=True)]
    m = fit_swivel(train, "dcnn")
    assert m.n_params == 509  # the default sin/cos head
    y = np.concatenate([d.psi() for d in test])
    p = np.concatenate([m.predict_demo(d) for d in test])
    rmse = angle_rmse(p, y)
    base = angle_rmse(np.full_like(y, m.psi_center_), y)
    # the generator is calibrated to real people (datasets.prior), whose psi a learned model
    # explains only in part: measured 0.124 against 0.163 (0.76x) with seed 0
    assert rmse < 0.85 * base, (rmse, base)


def test_fit_swivel_none_means_default_data_and_validates():
    with pytest.raises(InvalidInputError, match="Unknown dcnn config option"):
        fit_swivel(None, "dcnn", hiddn=3)
    with pytest.raises(InvalidInputError, match="Expected model in"):
        fit_swivel(None, "svm")
    m = humanlike.fit_swivel(model="ffnn", max_epochs=1)
    assert m.train_info_["n_demos"] == 5 and m.n_features_ == 6


def test_import_humanlike_loads_torch_only_when_a_learning_name_is_used():
    code = (
        "import sys, humanlike\n"
        "before = 'torch' in sys.modules\n"
        "humanlike.load_swivel\n"
        "print(before, 'torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "True"]


# ---------------------------------------------------------------- wrap awareness
def test_wrap_aware_rmse_across_pi():
    assert angle_rmse([np.pi - 0.1], [-np.pi + 0.1]) == pytest.approx(0.2)
    assert angle_rmse(
        [-np.pi + 0.05, np.pi - 0.05], [np.pi - 0.05, -np.pi + 0.05]
    ) == pytest.approx(0.1)
    loss = wrapped_mse(torch.tensor([np.pi - 0.1]), torch.tensor([-np.pi + 0.1]))
    assert float(loss) == pytest.approx(0.04, rel=1e-5)


def _flip_elbow(d: Demonstration) -> Demonstration:
    """Move the elbow to the opposite side of its circle: psi -> psi + pi (near +-pi)."""
    a = d.wrist - d.shoulder
    u = a / np.linalg.norm(a, axis=1, keepdims=True)
    r = d.elbow - d.shoulder
    c = d.shoulder + np.sum(r * u, axis=1, keepdims=True) * u
    return replace(d, elbow=2 * c - d.elbow, meta={})


@pytest.mark.parametrize("head", ["angle", "sincos"])
def test_models_learn_across_the_pi_cut(demos, head):
    """Targets straddling +-pi are learned as well as the same targets away from it."""
    flipped = [_flip_elbow(d.select(slice(0, 1500))) for d in demos]
    y = np.concatenate([d.psi() for d in flipped])
    assert np.mean(np.abs(y) > 2.5) > 0.3 and y.min() < -2.5 and y.max() > 2.5
    m = fit_swivel(flipped, "ffnn", head=head, max_epochs=15)
    p = np.concatenate([m.predict_demo(d) for d in flipped])
    assert angle_rmse(p, y) < 0.25
    assert np.all(np.abs(p) <= np.pi)


# ---------------------------------------------------------------- prediction API
def test_predict_shapes_and_errors(trained, small):
    m = trained["dcnn"]
    X = small[0].features()
    assert isinstance(m.predict(X[0]), float)
    assert m.predict(X[:5]).shape == (5,)
    with pytest.raises(
        InvalidInputError, match=r"Expected x to have shape \(6,\) or \(n, 6\).*got \(5, 3\)"
    ):
        m.predict(X[:5, :3])
    with pytest.raises(InvalidInputError, match="finite"):
        m.predict(np.full(6, np.nan))
    po = fit_swivel(small, "ffnn", use_orientation=False, max_epochs=1)
    assert po.n_features_ == 3 and po.predict(X[:4, :3]).shape == (4,)
    with pytest.raises(InvalidInputError, match=r"\(3,\) or \(n, 3\)"):
        po.predict(X[:4])


@pytest.mark.parametrize("kind", ["dcnn", "ffnn", "cfnn", "lstm"])
def test_fast_path_matches_eager_torch(trained, small, kind):
    m = trained[kind]
    X = small[2].features()[:200]
    np.testing.assert_allclose(m.predict(X), m.torch_forward(X), atol=2e-5)
    # the single-sample path gives the batch result (LSTM: consumed as a stream)
    m.reset()
    one = np.array([m.predict(x) for x in X[:30]])
    np.testing.assert_allclose(one, m.predict(X[:30]), atol=1e-9)


def test_predict_pose_matches_features(trained, small):
    m = trained["dcnn"]
    d = small[1]
    pos, rot = d.hand_pose_in_shoulder_frame()
    L = sum(d.arm_lengths())
    ref = m.predict(d.features())
    got = [m.predict_pose(pos[i], rot[i], arm_length=L) for i in range(0, 300, 37)]
    np.testing.assert_allclose(got, ref[::37], atol=1e-9)
    # a left arm: the mirrored pose gives the negated swivel angle
    M = np.diag([1.0, -1.0, 1.0])
    left = m.predict_pose(M @ pos[5], M @ rot[5] @ np.diag([1.0, 1, -1]), side="left", arm_length=L)
    assert left == pytest.approx(-ref[5], abs=1e-9)
    with pytest.raises(InvalidInputError, match="hand rotation"):
        m.predict_pose(pos[0])
    with pytest.raises(InvalidInputError, match=r"shape \(3,\)"):
        m.predict_pose(pos[:2], rot[0])


# ---------------------------------------------------------------- save / load
@pytest.mark.parametrize("kind", ["dcnn", "ffnn", "cfnn", "lstm"])
def test_save_load_round_trip_is_exact(trained, small, kind, tmp_path):
    m = trained[kind]
    path = m.save(tmp_path / f"{kind}.safetensors")
    back = humanlike.load_swivel(path)
    assert isinstance(back, SwivelModel) and back.kind == kind
    assert back.config == m.config
    np.testing.assert_array_equal(back.x_mean_, m.x_mean_)
    np.testing.assert_array_equal(back.x_std_, m.x_std_)
    assert back.psi_center_ == m.psi_center_
    for k, v in m.module.state_dict().items():
        assert torch.equal(back.module.state_dict()[k], v), k
    X = small[3].features()
    np.testing.assert_array_equal(back.predict(X), m.predict(X))
    assert back.library_version_ == humanlike.__version__


@pytest.mark.parametrize("kind", ["dcnn", "ffnn"])
def test_files_of_format_1_still_load(kind):
    """Files written at commit b056777 (config class then named TrainConfig) load, predict as
    they did then, and get today's config class: the JSON stores the kind and the fields only."""
    expected = json.loads((DATA / "swivel_format1_expected.json").read_text())
    m = load_swivel(DATA / f"swivel_{kind}_format1.safetensors")
    assert m.kind == kind and m.n_params == expected[kind]["n_params"]
    assert type(m.config) is {"dcnn": DCNNConfig, "ffnn": FFNNConfig}[kind]
    assert isinstance(m.config, SwivelConfig) and m.config.max_epochs == 2
    x = np.array(expected["x"])
    np.testing.assert_allclose(m.predict(x), expected[kind]["psi"], rtol=0, atol=1e-12)


def test_corrupt_or_mismatched_files_fail_clearly(trained, tmp_path):
    from safetensors import safe_open
    from safetensors.torch import save_file

    good = trained["ffnn"].save(tmp_path / "good.safetensors")
    raw = good.read_bytes()
    (tmp_path / "trunc.safetensors").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ModelFileError, match="truncated or corrupt"):
        load_swivel(tmp_path / "trunc.safetensors")
    (tmp_path / "junk.safetensors").write_bytes(b"\x00\x01garbage" * 50)
    with pytest.raises(ModelFileError, match="truncated or corrupt"):
        load_swivel(tmp_path / "junk.safetensors")
    with pytest.raises(ModelFileError, match="no such model file"):
        load_swivel(tmp_path / "missing.safetensors")
    save_file({"w": torch.zeros(3)}, str(tmp_path / "other.safetensors"))
    with pytest.raises(ModelFileError, match="not a humanlike swivel model"):
        load_swivel(tmp_path / "other.safetensors")

    with safe_open(str(good), framework="pt") as fh:
        meta = json.loads(fh.metadata()["humanlike"])
        tensors = {k: fh.get_tensor(k) for k in fh.keys()}

    def write(name, meta_, tensors_=tensors):
        p = tmp_path / name
        save_file(tensors_, str(p), metadata={"humanlike": json.dumps(meta_)})
        return p

    with pytest.raises(ModelFileError, match="format version 99"):
        load_swivel(write("v99.safetensors", dict(meta, format_version=99)))
    with pytest.raises(ModelFileError, match="weight shapes do not match"):
        load_swivel(write("shape.safetensors", dict(meta, config=dict(meta["config"], hidden=21))))
    with pytest.raises(ModelFileError, match="do not match a dcnn network"):
        load_swivel(write("kind.safetensors", dict(meta, kind="dcnn")))
    with pytest.raises(ModelFileError, match="unknown model kind"):
        load_swivel(write("kind2.safetensors", dict(meta, kind="svm")))
    t2 = {k: v for k, v in tensors.items() if k != "x_std"}
    with pytest.raises(ModelFileError, match="incomplete"):
        load_swivel(write("nostd.safetensors", meta, t2))


def _validation_loss(m: SwivelModel, demos: list[Demonstration], frac: float = 0.15) -> float:
    """The angle head's loss on the last ``frac`` of every demonstration, with m's weights."""
    xs, ys = [], []
    for d in demos:
        X, y = d.features(), d.target_psi()
        k = int(round(len(X) * (1.0 - frac)))
        xs.append(network_input(m.kind, X[k:], m.x_mean_, m.x_std_))
        ys.append(np.asarray(wrap_angle(y[k:] - m.psi_center_)))
    xv = torch.as_tensor(np.concatenate(xs), dtype=torch.float32)
    yv = torch.as_tensor(np.concatenate(ys)[:, None], dtype=torch.float32)
    with torch.no_grad():
        return float(wrapped_mse(m.module(xv), yv))


def test_early_stopping_keeps_best_validation_epoch(small):
    # the angle head on every frame, no residual base: the loss _validation_loss recomputes
    m = fit_swivel(
        small,
        "ffnn",
        early_stopping=True,
        max_epochs=30,
        patience=3,
        head="angle",
        train_rate_hz=None,
        base="none",
    )
    info = m.train_info_
    v = np.array(info["val_loss"])
    assert len(v) == info["epochs"] < 30  # it stopped early ...
    assert info["best_epoch"] == int(np.argmin(v)) + 1
    assert info["epochs"] == info["best_epoch"] + 3  # ... after `patience` epochs without gain
    # the weights are the best epoch's, not the last one's (whose loss is clearly higher)
    assert v[-1] > 1.02 * v.min()
    assert _validation_loss(m, small) == pytest.approx(v.min(), rel=1e-5)


def test_inputs_outside_the_training_range_are_clipped(trained, small):
    m = trained["dcnn"]
    assert m.config.clip_inputs
    x = small[0].features()[0].copy()
    far = x.copy()
    far[0] = 50.0  # 50 m in front of the shoulder
    edge = x.copy()
    edge[0] = m.x_hi_[0]
    # the networks see the clipped input; a residual model's prior sees the pose as it is
    assert m.base_ is not None

    def net(a):
        return np.asarray(wrap_angle(np.asarray(m.predict(a)) - m.base_.predict(a)))

    assert net(far) == pytest.approx(float(net(edge)), abs=1e-12)
    np.testing.assert_allclose(net(np.vstack([far, x])), [net(edge), net(x)], rtol=0, atol=1e-12)
    # the bounds: the range of every training feature, widened by 5 % of it on each side
    rows = training_rows(small, m.config)
    X = np.concatenate([d.features()[r] for d, r in zip(small, rows, strict=True)])
    span = X.max(0) - X.min(0)
    assert np.all(span > 0)
    np.testing.assert_allclose(m.x_lo_, X.min(0) - 0.05 * span, rtol=0, atol=1e-12)
    np.testing.assert_allclose(m.x_hi_, X.max(0) + 0.05 * span, rtol=0, atol=1e-12)


def test_training_rows_thin_to_the_rate_but_keep_a_floor(demos):
    """5 Hz of 30 Hz recordings is every 6th frame, unless fewer than train_min_frames would
    remain: then the step shrinks so that at least that many are kept."""
    from humanlike.learning.models import FFNNConfig

    n = sum(len(d) for d in demos)  # every frame is well conditioned in these data
    rows = training_rows(demos, FFNNConfig(train_rate_hz=5.0, train_min_frames=1))
    assert sum(int(r.sum()) for r in rows) == sum(-(-len(d) // 6) for d in demos)
    rows = training_rows(demos, FFNNConfig(train_rate_hz=5.0, train_min_frames=n // 3))
    kept = sum(int(r.sum()) for r in rows)
    assert kept >= n // 3 and all(np.all(np.flatnonzero(r) % 3 == 0) for r in rows)
    rows = training_rows(demos, FFNNConfig(train_rate_hz=None))
    assert sum(int(r.sum()) for r in rows) == n
