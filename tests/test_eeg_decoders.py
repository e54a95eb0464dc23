"""The decoders behind one interface: input checks, learning a synthetic ERD, the tangent-space
fast path against pyriemann's pipeline, the CNN-LSTM's documented sizes, fine-tuning."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("sklearn")
pytest.importorskip("pyriemann")

from humanlike.eeg.decoders import DECODERS, make_decoder  # noqa: E402
from humanlike.eeg.exceptions import DecoderError  # noqa: E402
from humanlike.eeg.preprocessing import cut_windows  # noqa: E402
from humanlike.eeg.synthetic import synthetic_run  # noqa: E402
from humanlike.exceptions import InvalidInputError  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def one_blas_thread():
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):
        yield


@pytest.fixture(scope="module")
def data():
    """Synthetic windows of the 21 motor-strip channels (Fc5 ... Cp6), to keep fits cheap."""
    train = cut_windows([synthetic_run(r, duration=60.0, seed=1) for r in (4, 8)])
    test = cut_windows([synthetic_run(12, duration=60.0, seed=1)])
    keep = slice(0, 21)
    return (
        train._replace(X=np.ascontiguousarray(train.X[:, keep])),
        test._replace(X=np.ascontiguousarray(test.X[:, keep])),
    )


@pytest.mark.parametrize("name", ["csp_lda", "tangent_space"])
def test_classical_decoders_learn_the_synthetic_erd(data, name):
    train, test = data
    d = make_decoder(name).fit(train.X, train.y)
    p = d.predict_proba(test.X)
    assert p.shape == (len(test.y), 2)
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-9)
    assert np.mean(d.predict(test.X) == test.y) > 0.8
    if name == "tangent_space":  # the one-eigh fast path against pyriemann's own pipeline
        ref = d.pipeline_.predict_proba(test.X.astype(np.float64))
        np.testing.assert_allclose(p, ref, atol=1e-9)


def test_cnn_lstm_documented_sizes():
    torch = pytest.importorskip("torch")
    from humanlike.eeg.decoders.cnn_lstm import CNNLSTM, CNNLSTMConfig

    m = CNNLSTM(CNNLSTMConfig())
    assert sum(p.numel() for p in m.parameters()) == 19970
    h = m.block1(torch.zeros(2, 64, 320))
    assert tuple(h.shape) == (2, 32, 80)
    assert tuple(m.block2(h).shape) == (2, 32, 20)
    assert tuple(m(torch.zeros(2, 64, 320)).shape) == (2, 2)


@pytest.mark.parametrize("name", ["cnn_lstm", "eegnet"])
def test_torch_decoders_interface_seed_and_fine_tune(data, name):
    pytest.importorskip("torch")
    train, test = data
    idx = np.concatenate([np.flatnonzero(train.y == 0)[:10], np.flatnonzero(train.y == 1)[:10]])
    a = make_decoder(name, seed=3, epochs=1).fit(train.X[idx], train.y[idx])
    b = make_decoder(name, seed=3, epochs=1).fit(train.X[idx], train.y[idx])
    pa = a.predict_proba(test.X[:5])
    np.testing.assert_allclose(pa, b.predict_proba(test.X[:5]), atol=1e-6)
    np.testing.assert_allclose(pa.sum(axis=1), 1.0, atol=1e-6)
    before = [p.detach().clone() for p in a.model_.parameters()]
    a.fine_tune(test.X[idx % len(test.y)], train.y[idx], epochs=1)
    changed = any(
        not np.allclose(x.numpy(), y.detach().numpy())
        for x, y in zip(before, a.model_.parameters(), strict=True)
    )
    assert changed and len(a.history_) == 2


def test_eegnet_spatial_first_path_equals_the_written_layers():
    torch = pytest.importorskip("torch")
    import copy

    from humanlike.eeg.decoders.eegnet import EEGNet, EEGNetConfig, _window_moments

    torch.manual_seed(0)
    x = torch.randn(6, 21, 320, dtype=torch.float64).float()
    # the moments against the padded, unfolded windows (81 shifted copies)
    m, G = _window_moments(x, 81)
    xp = torch.nn.functional.pad(x.double(), (40, 40))
    U = xp.unfold(-1, 81, 1).reshape(-1, 81)  # (n * c * T, 81)
    assert torch.allclose(m, U.mean(0), atol=1e-12)
    assert torch.allclose(G, U.T @ U / U.shape[0], atol=1e-6)
    a = EEGNet(EEGNetConfig(n_channels=21))
    with torch.no_grad():
        a.temporal[1].weight.uniform_(0.5, 1.5)
        a.temporal[1].bias.normal_()
        a.temporal[1].running_mean.normal_()
    b = copy.deepcopy(a)
    y = torch.tensor([0, 1, 1, 0, 1, 0])
    for step in range(2):  # training mode: outputs, gradients, running statistics
        torch.manual_seed(step)  # the same dropout masks
        la = torch.nn.functional.cross_entropy(a(x), y)
        torch.manual_seed(step)
        lb = torch.nn.functional.cross_entropy(b.forward_reference(x), y)
        assert la.item() == pytest.approx(lb.item(), abs=1e-5)
        a.zero_grad()
        b.zero_grad()
        la.backward()
        lb.backward()
        for (name, pa), pb in zip(a.named_parameters(), b.parameters(), strict=True):
            scale = 1.0 + float(pb.grad.abs().max())
            assert torch.allclose(pa.grad, pb.grad, atol=2e-5 * scale), name
    for (name, ba), bb in zip(a.named_buffers(), b.buffers(), strict=True):
        assert torch.allclose(ba.double(), bb.double(), atol=1e-5), name
    a.eval()
    b.eval()
    with torch.no_grad():
        assert torch.allclose(a(x), b.forward_reference(x), atol=1e-5)


def test_tracked_fit_is_the_same_training_with_a_validation_loss_per_epoch(data):
    pytest.importorskip("torch")
    train, test = data
    idx = np.concatenate([np.flatnonzero(train.y == 0)[:10], np.flatnonzero(train.y == 1)[:10]])
    a = make_decoder("cnn_lstm", seed=2, epochs=2).fit(train.X[idx], train.y[idx])
    b = make_decoder("cnn_lstm", seed=2, epochs=2)
    b.fit_tracked(train.X[idx], train.y[idx], test.X[:12], test.y[:12])  # type: ignore[attr-defined]
    np.testing.assert_allclose(a.predict_proba(test.X), b.predict_proba(test.X), atol=1e-6)
    assert len(b.val_history_) == 2 and a.val_history_ == []  # type: ignore[attr-defined]
    p = b.predict_proba(test.X[:12])[:, 1]  # the last entry is the final network's loss
    nll = -np.mean(np.log(np.where(test.y[:12] == 1, p, 1 - p)))
    assert b.val_history_[-1] == pytest.approx(nll, rel=1e-4)  # type: ignore[attr-defined]


def test_decoder_input_checks(data):
    train, _ = data
    d = make_decoder("csp_lda")
    with pytest.raises(DecoderError, match=r"csp_lda: expected fit\(\) before predict_proba"):
        d.predict_proba(train.X[:2])
    with pytest.raises(DecoderError, match=r"cnn_lstm: expected fit\(\) before fine_tune"):
        make_decoder("cnn_lstm").fine_tune(train.X[:2], np.array([0, 1]))
    with pytest.raises(InvalidInputError, match="Expected both classes 0 and 1"):
        d.fit(train.X[:3], np.zeros(3, dtype=int))
    with pytest.raises(InvalidInputError, match=r"Expected labels of shape \(4,\), got \(3,\)"):
        d.fit(train.X[:4], np.array([0, 1, 0]))
    d.fit(train.X, train.y)
    with pytest.raises(DecoderError) as e:
        d.predict_proba(train.X[:2, :, :160])
    assert str(e.value) == "Expected windows of shape (n, 21, 320) as in fit, got (2, 21, 160)"
    bad = train.X[:2].copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(InvalidInputError, match="Expected finite numeric EEG windows"):
        d.predict_proba(bad)
    with pytest.raises(InvalidInputError, match=r"Expected a decoder name in \("):
        make_decoder("svm")
    assert DECODERS == ("cnn_lstm", "eegnet", "csp_lda", "tangent_space")


@pytest.mark.parametrize("name", ["csp_lda", "tangent_space"])
def test_flat_and_huge_windows_are_refused(data, name):
    """A flat window (no signal) gave NaN probabilities (tangent space) or a ValueError from
    sklearn (CSP + LDA); entries beyond float32's range a ValueError 'Input contains NaN'.
    """
    train, _ = data
    d = make_decoder(name).fit(train.X, train.y)
    X = train.X[:3].copy()
    X[1] = 0.0
    with pytest.raises(InvalidInputError) as e:
        d.predict_proba(X)
    assert str(e.value) == (
        "Expected EEG windows with signal, got 1 flat window(s) (every sample equal), the first "
        "at index 1"
    )
    with pytest.raises(InvalidInputError) as e:
        d.fit(np.zeros_like(train.X[:4]), np.array([0, 1, 0, 1]))
    assert "got 4 flat window(s)" in str(e.value)
    huge = train.X[:4].astype(np.float64) * 1e200
    with pytest.raises(InvalidInputError) as e:
        d.fit(huge, np.array([0, 1, 0, 1]))
    assert str(e.value) == (
        f"Expected EEG windows within float32's range (3.4e+38) in magnitude, got "
        f"{np.abs(huge).max():.3g} (the decoders take windows normalised by normalize_windows)"
    )


def test_a_failed_fit_leaves_the_decoder_unfitted(data):
    """The shape was recorded before the fit ran: after a refused fit the decoder looked fitted
    and predict_proba failed inside (AttributeError) instead of saying fit() is needed.
    """
    train, _ = data
    d = make_decoder("csp_lda")
    with pytest.raises(DecoderError) as e:
        d.fit(train.X[:3], np.array([0, 1, 1]))
    assert str(e.value) == (
        "csp_lda: expected at least 2 windows of each class to fit, got 1 of class 0 and 2 of "
        "class 1"
    )  # was sklearn's ValueError
    with pytest.raises(DecoderError, match=r"csp_lda: expected fit\(\) before predict_proba"):
        d.predict_proba(train.X[:2])


@pytest.mark.parametrize(("name", "least", "why"), [
    ("cnn_lstm", 16, "two average pools of 4"),
    ("eegnet", 32, "average pools of 4 and 8"),
])  # fmt: skip
def test_networks_refuse_windows_their_pools_reduce_to_nothing(data, name, least, why):
    """Windows of 8 samples raised torch's RuntimeError ('Output size is too small')."""
    train, _ = data
    d = make_decoder(name, epochs=1)
    with pytest.raises(DecoderError) as e:
        d.fit(train.X[:4, :, :8], np.array([0, 1, 0, 1]))
    assert str(e.value) == f"{name}: expected windows of at least {least} samples ({why}), got 8"
    assert d.n_channels_ is None
    d.fit(train.X[:4, :, :least], np.array([0, 1, 0, 1]))  # the least length trains
    assert d.predict_proba(train.X[:2, :, :least]).shape == (2, 2)


@pytest.mark.parametrize("name", ["cnn_lstm", "eegnet"])
def test_networks_refuse_to_return_nan_probabilities(data, name):
    """Windows near the top of float32's range (accepted) overflow inside the networks, which
    returned NaN probabilities without a word.
    """
    train, _ = data
    d = make_decoder(name, epochs=1).fit(train.X[:4], np.array([0, 1, 0, 1]))
    X = train.X[:2].astype(np.float64)
    X[0] *= 3e38 / np.abs(X[0]).max()  # window 1 is left as it is
    with pytest.raises(DecoderError) as e:
        d.predict_proba(X)
    assert str(e.value) == (
        f"{name}: expected finite probabilities, got NaN or inf for 1 window(s), the first at "
        "index 0 (largest |sample| 3e+38; the decoders take windows normalised by "
        "normalize_windows)"
    )
    assert np.isfinite(d.predict_proba(X[1:])).all()
