"""TaiNet, its model file, the decision rules, calibration and the frame sampling."""

import math

import numpy as np
import pytest
import torch

from humanlike.nav.dataset import Frames, balanced_subset, load_frames, stratified_split
from humanlike.nav.decision import (
    TaiNetPolicy,
    confidence_command,
    confidence_speed,
    expected_calibration_error,
    fit_temperature,
    local_confidence_command,
    prior_shift,
    winner_take_all,
)
from humanlike.nav.exceptions import DepthImageError, NavModelFileError
from humanlike.nav.operator import OMEGA_PRESETS
from humanlike.nav.tainet import TaiNet, load_tainet, n_parameters, prepare, save_tainet
from humanlike.nav.train import classification_metrics, mirror_symmetric, preset_with


@pytest.fixture(scope="module")
def net():
    torch.manual_seed(0)
    return TaiNet().eval()


def test_tainet_has_the_paper_shapes(net):
    x = torch.rand(2, 1, 120, 160)
    maps = net.feature_maps(x)
    assert tuple(maps.shape) == (2, 64, 15, 20)  # 64 maps of 20 x 15 (width x height)
    assert maps[0].numel() == 19200  # the paper's g_i in R^19200
    assert tuple(net(x).shape) == (2, 5)
    convs = [m for m in net.features if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [32, 32, 64]
    assert all(c.kernel_size == (5, 5) for c in convs)
    pools = [m for m in net.features if isinstance(m, torch.nn.MaxPool2d)]
    assert len(pools) == 3 and all(p.kernel_size == 2 and p.stride == 2 for p in pools)
    assert n_parameters(net) == (25 * 32 + 32) + (25 * 32 * 32 + 32) + (25 * 32 * 64 + 64) + (
        19200 * 5 + 5
    )
    c = net.confidences(x)
    torch.testing.assert_close(c.sum(1), torch.ones(2))


def test_prepare_scales_and_refuses_bad_images():
    d = np.full((120, 160), 2.0, dtype=np.float32)
    d[0, 0] = 0.0  # a missing pixel stays 0
    x = prepare(d)
    assert tuple(x.shape) == (1, 1, 120, 160) and float(x[0, 0, 5, 5]) == 0.5
    assert float(x[0, 0, 0, 0]) == 0.0
    with pytest.raises(DepthImageError, match=r"shape \(120, 160\) \[m\], got shape \(160, 120\)"):
        prepare(np.zeros((160, 120)))
    bad = d.copy()
    bad[3, 3] = np.nan
    with pytest.raises(DepthImageError, match="got NaN/inf at 1 pixel"):
        prepare(bad)
    bad[3, 3], bad[4, 4] = -1.0, -0.5
    with pytest.raises(DepthImageError, match="got 2 negative pixel"):
        prepare(bad)


def test_confidences_refuse_what_prepare_refuses_with_its_message(net):
    """``TaiNet.confidences`` is public: NaN input is refused as by the checked path, not
    turned into NaN confidences; its messages name the scaled unit it takes."""
    d = np.full((120, 160), 2.0, dtype=np.float32)
    d[3, 3], d[7, 9] = np.nan, np.inf
    with pytest.raises(DepthImageError) as checked:
        prepare(d)
    assert str(checked.value) == (
        "Expected a finite depth image [m] (missing pixels are 0), got NaN/inf at 2 pixel(s)"
    )
    x = torch.full((1, 1, 120, 160), 0.5)
    x[0, 0, 3, 3], x[0, 0, 7, 9] = float("nan"), float("inf")
    with pytest.raises(DepthImageError) as info:
        net.confidences(x)
    assert str(info.value) == (
        "Expected a finite depth image [depth / 4 m] (missing pixels are 0), got NaN/inf at "
        "2 pixel(s)"
    )
    with pytest.raises(DepthImageError) as info:
        net.confidences(-x.nan_to_num(0.0, 0.0))
    assert str(info.value).startswith(
        "Expected depths >= 0 [depth / 4 m] (missing pixels are 0), got "
    )
    with pytest.raises(DepthImageError) as info:
        net.confidences(torch.zeros(2, 1, 60, 80))
    assert str(info.value) == (
        "Expected a depth image of shape (n, 120, 160) [depth / 4 m], got shape (2, 1, 60, 80)"
    )
    with pytest.raises(DepthImageError) as info:
        net.confidences(np.zeros((1, 1, 120, 160)))
    assert str(info.value) == (
        "Expected a torch.Tensor of scaled depth images (prepare's output), got ndarray"
    )
    # a batch without the channel axis is taken as prepare takes it
    ok = prepare(np.stack([np.full((120, 160), 1.0), np.full((120, 160), 3.0)]), batch=True)
    c = net.confidences(ok[:, 0])
    torch.testing.assert_close(c, net.confidences(ok))
    assert bool(torch.isfinite(c).all()) and tuple(c.shape) == (2, 5)


def test_decision_rules():
    c = np.array([0.3, 0.29, 0.2, 0.11, 0.1])  # the paper's example: right barely wins
    assert winner_take_all(c) == OMEGA_PRESETS[0]
    assert confidence_command(c) == pytest.approx(float(c @ OMEGA_PRESETS))
    assert abs(confidence_command(c)) < abs(winner_take_all(c))  # the hedge of Eq. 3
    assert confidence_command(np.eye(5)).tolist() == pytest.approx(OMEGA_PRESETS.tolist())
    assert winner_take_all(np.eye(5)).tolist() == OMEGA_PRESETS.tolist()
    v = confidence_speed(np.array([[1, 0, 0, 0, 0], [0.2] * 5]), 0.3)
    assert v.tolist() == pytest.approx([0.3, 0.09])
    with pytest.raises(Exception, match=r"shape \(5,\) or \(n, 5\)"):
        winner_take_all(np.ones(4))


def test_local_confidence_rule_never_averages_the_two_sides():
    torn = np.array([0.45, 0.0, 0.1, 0.0, 0.44])  # a gap on each side of an obstacle
    assert abs(confidence_command(torn)) < 0.01  # Eq. 3: straight on, between the gaps
    # the winner (full right) and its one neighbour (half right, 0): a full right turn
    assert local_confidence_command(torn) == pytest.approx(OMEGA_PRESETS[0])
    c = np.array([0.3, 0.29, 0.2, 0.11, 0.1])  # the paper's case: the winner's neighbours
    near = c[:2] @ OMEGA_PRESETS[:2] / c[:2].sum()
    assert local_confidence_command(c) == pytest.approx(near)
    assert winner_take_all(c) < local_confidence_command(c) < 0.0
    mid = np.array([[0.0, 0.2, 0.6, 0.2, 0.0], [0.1, 0.2, 0.4, 0.2, 0.1]])
    assert local_confidence_command(mid) == pytest.approx([0.0, 0.0])
    assert local_confidence_command(np.eye(5)).tolist() == pytest.approx(OMEGA_PRESETS.tolist())


def test_prior_shift_is_bayes_rule_between_two_class_mixes():
    train, drive = [99, 99, 99, 99, 99], [9, 19, 59, 9, 0]
    shift = prior_shift(train, drive)
    want = np.log(np.array([10, 20, 60, 10, 1]) / 101) - np.log(np.full(5, 0.2))
    np.testing.assert_allclose(shift, want)
    # balanced posteriors times the driven prior, renormalised
    p_bal = np.array([0.1, 0.2, 0.3, 0.3, 0.1])
    z = np.log(p_bal) + shift
    post = np.exp(z) / np.exp(z).sum()
    pi = np.array([10, 20, 60, 10, 1]) / 101
    np.testing.assert_allclose(post, p_bal * pi / (p_bal * pi).sum())
    with pytest.raises(Exception) as e:
        prior_shift([1, 2, 3, 4], drive)
    assert str(e.value) == (
        "Expected two sets of 5 class counts >= 0, got [1.0, 2.0, 3.0, 4.0] and "
        "[9.0, 19.0, 59.0, 9.0, 0.0]"
    )


def test_temperature_recovers_a_known_one_and_lowers_the_ece():
    rng = np.random.default_rng(0)
    n = 4000
    true = rng.normal(size=(n, 5)) * 2.0
    p = np.exp(true) / np.exp(true).sum(1, keepdims=True)
    y = np.array([rng.choice(5, p=row) for row in p])
    over = true * 3.0  # an over-confident network: scores 3x too large
    T = fit_temperature(over, y)
    assert T == pytest.approx(3.0, rel=0.1)

    def soft(z):
        e = np.exp(z - z.max(1, keepdims=True))
        return e / e.sum(1, keepdims=True)

    assert expected_calibration_error(soft(over / T), y) < 0.5 * expected_calibration_error(
        soft(over), y
    )


def test_ece_of_a_perfectly_calibrated_case():
    conf = np.tile([0.8, 0.05, 0.05, 0.05, 0.05], (10, 1))
    y = np.array([0] * 8 + [1, 2])
    assert expected_calibration_error(conf, y) == pytest.approx(0.0, abs=1e-12)
    y2 = np.zeros(10, dtype=int)
    assert expected_calibration_error(conf, y2) == pytest.approx(0.2)


def test_classification_metrics_counts_left_right_confusions():
    y = np.array([0, 0, 1, 2, 3, 4, 4])
    pred = np.array([0, 4, 1, 2, 1, 4, 3])
    z = np.eye(5)[pred] * 10.0
    m = classification_metrics(z, y)
    assert m["accuracy"] == pytest.approx(4 / 7)
    assert m["left_right_confusions"] == 2  # 0 -> 4 and 3 -> 1; 4 -> 3 is same side
    assert m["confusion"][0][4] == 1 and m["confusion"][3][1] == 1
    assert m["class_mean_accuracy"] == pytest.approx(np.mean([0.5, 1, 1, 0, 0.5]))


def test_policy_matches_the_eager_network(net):
    rng = np.random.default_rng(1)
    d = rng.uniform(0.8, 4.0, size=(120, 160)).astype(np.float32)
    pol = TaiNetPolicy(net, rule="confidence", calibrated=False)
    with torch.no_grad():
        want = torch.softmax(net(prepare(d)), 1)[0].double().numpy()
    np.testing.assert_allclose(pol.confidences(d), want, atol=1e-4)
    dec = pol.decide(d)
    assert dec.omega == pytest.approx(float(dec.confidences @ OMEGA_PRESETS))
    assert TaiNetPolicy(net, rule="wta", fast=False).decide(d).omega in OMEGA_PRESETS
    loc = TaiNetPolicy(net, rule="local", fast=False).decide(d)
    assert loc.omega == pytest.approx(float(local_confidence_command(loc.confidences)))
    shift = np.array([-1.0, 0.0, 1.0, 0.5, -2.0])
    c = TaiNetPolicy(net, calibrated=False, fast=False, log_prior_shift=shift).confidences(d)
    np.testing.assert_allclose(c, want * np.exp(shift) / (want * np.exp(shift)).sum(), atol=1e-4)
    with pytest.raises(Exception, match=r"log_prior_shift of shape \(5,\)"):
        TaiNetPolicy(net, log_prior_shift=[0.0, 1.0])
    with pytest.raises(DepthImageError):
        pol.decide(np.zeros((120, 161)))
    with pytest.raises(Exception, match="rule in"):
        TaiNetPolicy(net, rule="vote")


def test_model_file_round_trip_and_corruption(tmp_path, net):
    net.temperature.fill_(1.7)
    p = save_tainet(net, tmp_path / "m.safetensors", {"preset": {"name": "x"}})
    back, meta = load_tainet(p)
    assert float(back.temperature) == pytest.approx(1.7) and meta["preset"]["name"] == "x"
    x = torch.rand(1, 1, 120, 160)
    torch.testing.assert_close(back(x), net(x))
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(p.read_bytes()[:-100])
    with pytest.raises(NavModelFileError, match="cannot read TaiNet model file"):
        load_tainet(bad)
    with pytest.raises(NavModelFileError, match="not found"):
        load_tainet(tmp_path / "none.safetensors")
    net.temperature.fill_(1.0)


def test_balanced_subset_and_stratified_split():
    rng = np.random.default_rng(0)
    labels = np.array([0] * 300 + [1] * 100 + [2] * 3000 + [3] * 500 + [4] * 210)
    idx = balanced_subset(labels, 1104, rng)
    counts = np.bincount(labels[idx], minlength=5)
    assert counts.sum() == 1104 and counts[1] == 100  # a short class gives all it has
    assert counts.max() - counts[[0, 2, 3, 4]].min() <= 1 or counts[4] == 210
    a, b = stratified_split(labels[idx], 750, rng)
    assert len(a) == 750 and len(b) == 354 and not set(a) & set(b)
    ratio = np.bincount(labels[idx][a], minlength=5) / counts
    assert np.all(np.abs(ratio - 750 / 1104) < 0.02)
    with pytest.raises(Exception, match="at least 2000 frames"):
        balanced_subset(labels[:10], 2000, rng)


def test_frames_file_round_trip_and_bad_file(tmp_path):
    n = 4
    f = Frames(
        depth_mm=np.arange(n * 120 * 160, dtype=np.uint16).reshape(n, 120, 160),
        axis=np.linspace(-1, 1, n),
        omega=np.linspace(-0.8, 0.8, n),
        label=np.array([0, 1, 3, 4]),
        pose=np.zeros((n, 3)),
        world=np.zeros(n, dtype=np.int64),
        t=np.arange(n) * 0.2,
    )
    back = load_frames(f.save(tmp_path / "f.npz"))
    assert np.array_equal(back.depth_mm, f.depth_mm) and back.label.tolist() == [0, 1, 3, 4]
    assert back.depth(np.array([1]))[0, 0, 0] == pytest.approx(19200 / 1000.0)
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(Exception, match="bad.npz: expected an npz frames file"):
        load_frames(tmp_path / "bad.npz")
    assert math.isfinite(float(back.t[-1]))


def test_mirror_augmentation_only_for_a_mirror_symmetric_operator():
    assert not mirror_symmetric(preset_with("paper"))  # exploring by sight: a habitual side
    assert mirror_symmetric(preset_with("paper", explore="graph"))
    assert not mirror_symmetric(preset_with("paper", explore="graph", flip=False))
    with pytest.raises(Exception) as e:
        preset_with("paper", explore="map")
    assert str(e.value) == "Expected explore in ('view', 'graph'), got 'map'"
