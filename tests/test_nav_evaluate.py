"""The closed-loop evaluation's intervals over worlds (humanlike.nav.evaluate)."""

import numpy as np
import pytest

from humanlike.nav.evaluate import rate_difference_interval, rate_interval


def test_rate_interval_brackets_the_pooled_rate_and_narrows_with_more_worlds():
    rng = np.random.default_rng(1)
    d = rng.uniform(80.0, 100.0, 40)
    c = rng.poisson(9.0, 40)
    pooled = 100.0 * c.sum() / d.sum()
    lo, hi = rate_interval(d.tolist(), c.tolist())
    assert lo < pooled < hi
    lo3, hi3 = rate_interval(d[:3].tolist(), c[:3].tolist())
    assert hi3 - lo3 > hi - lo


def test_rate_interval_of_identical_worlds_is_a_point():
    lo, hi = rate_interval([50.0] * 5, [2] * 5)
    assert lo == pytest.approx(4.0) and hi == pytest.approx(4.0)


def test_rate_difference_is_paired_and_counts_the_worlds():
    d = [100.0, 100.0, 100.0, 100.0]
    wta = [10, 2, 30, 5]
    conf = [9, 2, 29, 5]  # one fewer in two worlds: worlds differ a lot, the pairs do not
    r = rate_difference_interval(d, conf, d, wta)
    assert r["difference"] == pytest.approx(-0.5)
    assert r["interval"][1] <= 1e-9 and r["interval"][0] >= -1.0 - 1e-9
    assert r["worlds_fewer_same_more"] == [2, 2, 0]
    swapped = rate_difference_interval(d, wta, d, conf)
    assert swapped["difference"] == pytest.approx(0.5)
    assert swapped["worlds_fewer_same_more"] == [0, 2, 2]
