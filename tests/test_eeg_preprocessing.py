"""Preprocessing: causal filters (chunked = whole, the 60 Hz notch), normalisation, windows,
the three augmentations."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal as ss

from humanlike.eeg.augment import add_noise, augment_batch, flip_sign, frequency_shift
from humanlike.eeg.preprocessing import (
    StreamingFilter,
    cut_windows,
    filter_run,
    normalize_windows,
    preprocessing_sos,
)
from humanlike.eeg.synthetic import synthetic_run
from humanlike.exceptions import InvalidInputError

FS = 160.0


def _gain_db(freq: float, notch: float | None) -> float:
    t = np.arange(int(20 * FS)) / FS
    x = np.sin(2 * np.pi * freq * t)[None, :]
    y = filter_run(x, FS, notch=notch)[0, int(10 * FS) :]  # after the start transient
    return 20 * np.log10(y.std() / x[0, int(10 * FS) :].std())


def test_chunked_stream_equals_whole_run():
    rng = np.random.default_rng(0)
    x = rng.normal(0, 1e-5, (4, 3000)) + 1e-4  # with an offset: the steady-state start
    whole = filter_run(x, FS)
    f = StreamingFilter(4, FS)
    parts, a = [], 0
    for k in rng.integers(1, 200, 100):
        parts.append(f.push(x[:, a : a + k]))
        a += k
        if a >= x.shape[1]:
            break
    np.testing.assert_allclose(np.concatenate(parts, axis=1), whole[:, :a], atol=1e-15)


def test_passband_and_60_hz_notch():
    assert abs(_gain_db(10.0, 60.0)) < 1.0  # mu band passes
    assert abs(_gain_db(20.0, 60.0)) < 1.0  # beta band passes
    assert _gain_db(60.0, 60.0) < -60.0  # mains of the recording removed
    # the paper's 50 Hz notch leaves the US mains to the band-pass's roll-off alone
    assert _gain_db(60.0, 50.0) > -35.0
    assert preprocessing_sos(FS, notch=None).shape == (4, 6)


def test_filter_is_causal():
    x = np.zeros((1, 800))
    x[0, 400] = 1.0
    y = filter_run(x, FS)
    assert np.all(y[0, :400] == 0.0)


def test_normalize_windows_keeps_relative_channel_power():
    rng = np.random.default_rng(1)
    X = rng.normal(3.0, 1.0, (5, 3, 320)) * np.array([1.0, 2.0, 4.0])[None, :, None]
    Z = normalize_windows(X)
    assert Z.dtype == np.float32 and Z.shape == X.shape
    np.testing.assert_allclose(Z.mean(axis=-1), 0.0, atol=1e-5)
    np.testing.assert_allclose(Z.std(axis=(1, 2)), 1.0, rtol=1e-5)
    ratio = Z.std(axis=-1)[:, 2] / Z.std(axis=-1)[:, 0]
    np.testing.assert_allclose(ratio, 4.0, rtol=0.15)
    with pytest.raises(InvalidInputError, match=r"got \(320,\)"):
        normalize_windows(np.zeros(320))


def test_cut_windows_labels_trials_and_runs():
    runs = [synthetic_run(4, duration=40.0, seed=0), synthetic_run(8, duration=40.0, seed=0)]
    w = cut_windows(runs)
    n_trials = sum(len(r.trials()[0]) for r in runs)
    assert w.X.shape[1:] == (64, 320) and len(np.unique(w.trial)) == n_trials
    counts = np.bincount(w.trial)
    assert set(counts.tolist()) == {5}  # 2 s windows every 0.5 s in a 4.1 s trial
    for r in runs:
        on, _, lab = r.trials()
        sel = w.run == r.run
        starts = np.unique(np.round(w.start[sel] - 0.0, 6))
        assert starts.min() == pytest.approx(on[0])
        first = w.subset(sel & (w.trial == w.trial[sel].min()))
        assert np.all(first.y == lab[0])
    with pytest.raises(InvalidInputError, match="at least one EEG run"):
        cut_windows([])
    with pytest.raises(InvalidInputError, match="trials of at least 5 s"):
        cut_windows(runs[:1], length=5.0)


def test_augmentations():
    t = np.arange(320) / FS
    x = np.sin(2 * np.pi * 10.0 * t)[None, None, :] * np.ones((2, 3, 1))
    np.testing.assert_array_equal(flip_sign(x), -x)
    y = frequency_shift(x, 2.0, FS)
    spec = np.abs(np.fft.rfft(y[0, 0] * np.hanning(320)))
    assert np.fft.rfftfreq(320, 1 / FS)[np.argmax(spec)] == pytest.approx(12.0, abs=0.5)
    rng = np.random.default_rng(0)
    noisy = add_noise(x, rng, sigma=0.1)
    assert (noisy - x).std() == pytest.approx(0.1 * x.std(), rel=0.1)
    a = augment_batch(np.repeat(x, 20, axis=0), np.random.default_rng(3))
    b = augment_batch(np.repeat(x, 20, axis=0), np.random.default_rng(3))
    assert a.dtype == np.float32 and a.shape == (40, 3, 320)
    np.testing.assert_array_equal(a, b)
    with pytest.raises(InvalidInputError, match=r"\|shift\| < 40 Hz"):
        frequency_shift(x, 41.0, FS)
    # the shift keeps the spectrum's shape: the same band power, moved
    assert np.allclose(ss.welch(y[0, 0], FS)[1].sum(), ss.welch(x[0, 0], FS)[1].sum(), rtol=0.2)


def test_normalize_windows_refuses_nan():
    """A NaN window came out as a NaN window without a word."""
    X = np.ones((2, 4, 10))
    X[1, 2, 3] = np.nan
    with pytest.raises(InvalidInputError) as e:
        normalize_windows(X)
    assert str(e.value) == "Expected finite EEG windows to normalise, got NaN or inf"


def test_cut_windows_refuses_runs_it_cannot_window():
    """Runs of other shapes, or no trial inside the samples: these raised numpy's ValueError
    from np.stack ('all input arrays must have the same shape', 'need at least one array').
    """
    import copy
    from pathlib import Path

    run = synthetic_run(4, duration=20.0)
    run.path = Path("S001R04.edf")
    half = copy.copy(run)
    half.data, half.path = run.data[:32], Path("S001R08.edf")
    with pytest.raises(InvalidInputError) as e:
        cut_windows([run, half])
    assert str(e.value) == (
        "S001R08.edf: expected the 64 channels at 160 Hz of S001R04.edf to cut windows of one "
        "shape, got 32 channels at 160 Hz"
    )
    slow = copy.copy(run)
    slow.sfreq = 128.0
    with pytest.raises(InvalidInputError, match="got 64 channels at 128 Hz"):
        cut_windows([run, slow])
    short = copy.copy(run)
    short.data = run.data[:, :500]  # 3.1 s: the first cue starts at 4.2 s
    with pytest.raises(InvalidInputError) as e:
        cut_windows([short])
    assert str(e.value) == (
        "Expected trials inside the recorded samples to cut 2 s windows from, got none: every "
        "trial of ['S001R04.edf'] ends after its run's data"
    )
