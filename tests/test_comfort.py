"""The comfort cost's one-pass arg-min against the NumPy expression it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from humanlike.datasets.comfort import (
    GRID_SIZE,
    CostTerms,
    comfort_cost,
    cost_argmin,
    cost_terms,
    grid_argmin,
)


def _random_terms(rng: np.random.Generator, n: int) -> CostTerms:
    W = rng.normal(size=(n, 3))
    W *= (rng.uniform(0.15, 0.5, n) / np.linalg.norm(W, axis=1))[:, None]
    along = rng.normal(size=(n, 3))
    along /= np.linalg.norm(along, axis=1, keepdims=True)
    thumb = np.cross(along, rng.normal(size=(n, 3)))
    thumb /= np.linalg.norm(thumb, axis=1, keepdims=True)
    return cost_terms(W, along, thumb, 0.28, 0.27)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cost_argmin_is_the_numpy_expression_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    terms = _random_terms(rng, 500)
    for _ in range(5):
        w = rng.lognormal(0.0, 1.5, 5)
        phi0 = float(rng.uniform(-4.0, 4.0))  # outside (-pi, pi] too: the wrap is exercised
        offset = float(rng.uniform(-4.0, 4.0))
        ref = grid_argmin(comfort_cost(terms, w[0], w[1], w[2], w[3], w[4], phi0), offset)
        got = cost_argmin(terms, w[0], w[1], w[2], w[3], w[4], phi0, offset)
        np.testing.assert_array_equal(got, ref)


def test_cost_argmin_flat_rows_nan_rows_and_no_rows():
    n = 4
    zeros = np.zeros((n, GRID_SIZE))
    phi = np.zeros((n, GRID_SIZE))
    height = np.zeros((n, GRID_SIZE))
    height[1, 7] = -1.0  # one clear minimum
    height[2, 3] = np.nan  # np.argmin takes the first NaN
    height[2, 9] = -5.0
    height[3, [0, 71]] = -1.0  # tie at the two ends of the circle: the first index wins
    terms = CostTerms(height, zeros, phi, zeros, zeros)
    ref = grid_argmin(comfort_cost(terms, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0), 0.1)
    got = cost_argmin(terms, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.1)
    np.testing.assert_array_equal(got, ref)
    from humanlike.datasets.comfort import GRID, GRID_STEP, _cost_argmin_rows

    plain = np.empty(n)  # the kernel's plain-Python source gives the same numbers
    _cost_argmin_rows.py_func(height, zeros, phi, zeros, zeros, 1.0, 0.5, 0.0, 0.0, 0.0, 0.0,
                              0.1, GRID, GRID_STEP, plain)  # fmt: skip
    np.testing.assert_array_equal(plain, ref)
    empty = CostTerms(*(np.zeros((0, GRID_SIZE)) for _ in range(5)))
    assert cost_argmin(empty, 1.0, 1.0, 1.0, 1.0, 1.0, 0.0).shape == (0,)


def test_compiled_wrap_is_numpys_wrap_bit_for_bit():
    from humanlike.datasets.comfort import _wrap_np
    from humanlike.swivel.angles import wrap_angle

    rng = np.random.default_rng(3)
    two_pi = 2.0 * np.pi
    edges = [k * np.pi + d for k in range(-7, 8) for d in (0.0, 1e-15, -1e-15, 4e-16, -4e-16)]
    edges += [np.nextafter(e, s) for e in (np.pi - two_pi, np.pi, np.pi - 2 * two_pi)
              for s in (-np.inf, np.inf)]  # fmt: skip
    x = np.concatenate([rng.uniform(-30.0, 30.0, 20000), edges, [0.0, -0.0, 1e300, -1e300]])
    got = np.array([_wrap_np(float(v)) for v in x])
    np.testing.assert_array_equal(got, wrap_angle(x))
    assert np.isnan(_wrap_np(float("nan"))) and np.isnan(_wrap_np(float("inf")))
