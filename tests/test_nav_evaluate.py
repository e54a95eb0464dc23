"""The closed-loop evaluation's intervals over worlds (humanlike.nav.evaluate)."""

import numpy as np
import pytest

from humanlike.exceptions import InvalidInputError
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


@pytest.mark.parametrize(
    "dist, cols, match",
    [
        ([], [], "non-empty"),
        ([10.0, 20.0], [1], "one collision count per world"),
        ([10.0, 0.0], [1, 0], "distances > 0"),
        ([10.0, float("nan")], [1, 0], "distances > 0"),
        ([10.0, 20.0], [1, -1], "counts >= 0"),
    ],
)
def test_bad_runs_are_refused_with_what_was_expected(dist, cols, match):
    with pytest.raises(InvalidInputError, match=match):
        rate_interval(dist, cols)
    with pytest.raises(InvalidInputError, match=match):
        rate_difference_interval(dist, cols, [10.0] * len(dist), [0] * len(dist))


def test_a_difference_needs_the_same_worlds():
    with pytest.raises(InvalidInputError, match="same worlds"):
        rate_difference_interval([10.0, 20.0], [1, 2], [10.0], [1])


def test_controller_policy_maps_each_network_controller_to_its_rule():
    from humanlike.nav.evaluate import CONTROLLERS, controller_policy
    from humanlike.nav.tainet import TaiNet

    net = TaiNet()
    shift = np.zeros(5)
    got = {c: controller_policy(net, c, shift) for c in CONTROLLERS if c != "operator"}
    assert (got["confidence_raw"].rule, got["confidence_raw"].calibrated) == ("confidence", False)
    assert got["confidence"].calibrated and got["confidence_speed"].scale_speed
    assert got["wta_prior"].rule == "wta" and got["wta"].log_prior_shift is None
    assert got["confidence_prior"].log_prior_shift is shift
    for bad, args, match in (
        ("operator", (net,), "network controller"),
        ("wta", (None,), "Expected a network"),
        ("wta_prior", (net,), "log_prior_shift"),
    ):
        with pytest.raises(InvalidInputError, match=match):
            controller_policy(args[0], bad)
