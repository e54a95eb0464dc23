"""humanlike._checks: the one validation helper per kind of argument, used by every layer."""

import re
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from humanlike._checks import (
    _is_finite_rotation,
    all_finite,
    check_pose,
    check_rotation,
    check_scalar,
    check_vector,
)
from humanlike.exceptions import InvalidInputError


def _exactly(message: str):
    return pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$")


def test_vector_passes_float_arrays_through_and_converts_the_rest():
    a = np.linspace(0.0, 1.0, 7)
    assert check_vector(a, 7, "q") is a  # the control loop's path: no copy
    b = check_vector([1, 2, 3], 3, "p", "[m]")
    assert b.dtype == np.float64 and b.tolist() == [1.0, 2.0, 3.0]
    assert check_vector(np.arange(5), None, "q").shape == (5,)  # any length
    big = np.full(7, 1e200)  # finite; a dot-product test would overflow to inf
    assert check_vector(big, 7, "q") is big
    stack = check_vector(np.ones((4, 3)), 3, "wrist", batch=True)
    assert stack.shape == (4, 3)


def test_vector_messages():
    with _exactly("Expected q to have shape (7,) [rad] for kuka_lwr4, got shape (6,)"):
        check_vector(np.zeros(6), 7, "q", "[rad]", owner="kuka_lwr4")
    with _exactly("Expected q to have shape (7,), got shape (1, 7)"):
        check_vector(np.zeros((1, 7)), 7, "q")
    with _exactly("Expected elbow to have shape (3,) or (n, 3) [m], got shape (4, 2)"):
        check_vector(np.zeros((4, 2)), 3, "elbow", "[m]", batch=True)
    with _exactly("Expected q to be a numeric array of shape (n,) [rad], got dict"):
        check_vector({}, None, "q", "[rad]")
    with _exactly(f"Expected v to be finite [rad/s], got {np.array([0.0, np.inf])}"):
        check_vector([0.0, np.inf], 2, "v", "[rad/s]")
    x = np.zeros((30, 3))
    x[3:20, 1] = np.nan
    with _exactly("Expected w to be finite [m], got NaN/inf at sample(s) [3, 4, 5, 6, 7, 8, 9, "
                  "10, 11, 12]"):  # fmt: skip
        check_vector(x, 3, "w", "[m]", batch=True)


@pytest.mark.parametrize("value", [1, 2.5, np.float32(0.5), np.int64(3), np.array(0.25)])
def test_scalar_accepts_real_numbers(value):
    out = check_scalar(value, "psi", "[rad]")
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize(
    "value, shown",
    [(float("nan"), "nan"), (np.inf, "inf"), ("1.0", "'1.0'"), (1j, "1j"), ([1.0], "[1.0]")],
)
def test_scalar_refuses_the_rest(value, shown):
    with _exactly(f"Expected psi to be a finite scalar [rad], got {shown}"):
        check_scalar(value, "psi", "[rad]")


def test_pose_from_se3_and_matrix_gives_copies():
    T = pin.SE3(pin.utils.rpyToMatrix(0.3, -0.2, 1.0), np.array([0.1, 0.2, 0.3]))
    for pose in (T, T.homogeneous):
        R, p = check_pose(pose, "target")
        np.testing.assert_array_equal(R, T.rotation)
        np.testing.assert_array_equal(p, T.translation)
        R[0, 0], p[0] = 5.0, 5.0  # the caller's pose is untouched
    np.testing.assert_array_equal(T.homogeneous[:3, 3], [0.1, 0.2, 0.3])


def test_pose_and_rotation_messages():
    with _exactly("Expected T to be a pinocchio.SE3 or a 4x4 homogeneous matrix, got shape (3,)"):
        check_pose(np.zeros(3), "T")
    M = np.eye(4)
    M[2, 3] = np.inf
    with _exactly("Expected T to be finite, got NaN/inf entries"):
        check_pose(M, "T")
    M = np.eye(4)
    M[:3, :3] = np.diag([1.0, -1.0, 1.0])  # orthonormal, det -1: a reflection
    with _exactly("Expected the rotation block of T to be a rotation matrix (R^T R = I, det = +1)"):
        check_pose(M, "T")
    with _exactly("Expected R to be finite, got NaN/inf entries"):
        check_rotation(np.full((3, 3), np.nan), "R")
    R = check_rotation(pin.utils.rpyToMatrix(0.1, 0.2, 0.3).tolist(), "R")
    assert R.shape == (3, 3)


def test_rotation_tolerance_edges():
    R = pin.utils.rpyToMatrix(0.4, -0.3, 0.2)
    check_rotation(R * (1.0 + 4e-7), "R")  # |R^T R - I| = 8e-7 <= 1e-6
    with pytest.raises(InvalidInputError):
        check_rotation(R * (1.0 + 6e-7), "R")  # 1.2e-6


def test_kernels_equal_plain_python(rng):
    """The compiled checks give what their Python source gives (NUMBA_DISABLE_JIT=1 path)."""
    for _ in range(300):
        x = rng.normal(size=int(rng.integers(1, 9)))
        if rng.random() < 0.5:
            x[rng.integers(0, x.size)] = rng.choice([np.nan, np.inf, -np.inf])
        assert all_finite(x) == all_finite.py_func(x) == bool(np.all(np.isfinite(x)))
        R = pin.exp3(rng.normal(size=3)) + rng.choice([0.0, 1e-7, 1e-5]) * rng.normal(size=(3, 3))
        p = rng.normal(size=3)
        if rng.random() < 0.2:
            R[rng.integers(0, 3), rng.integers(0, 3)] = np.nan
        if rng.random() < 0.2:
            R = -R
        assert _is_finite_rotation(R, p) == _is_finite_rotation.py_func(R, p)


def test_checks_import_no_pinocchio():
    """Any layer may import it: numpy, numba and the exceptions only."""
    code = (
        "import sys, humanlike._checks; print('pinocchio' in sys.modules, 'torch' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split() == ["False", "False"]


def test_check_pose_refuses_a_bad_bottom_row_for_every_caller():
    # the hand task's target and the IK both go through check_pose (issue 11)
    from humanlike._checks import check_pose
    from humanlike.exceptions import InvalidInputError

    T = np.eye(4)
    for row in ([1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, np.nan], [0.0, 0.0, 0.0, 2.0]):
        T[3] = row
        with pytest.raises(InvalidInputError, match=r"Expected the bottom row of target to be"):
            check_pose(T, "target")
    T[3] = [0.0, 0.0, 0.0, 1.0 + 1e-12]
    R, p = check_pose(T, "target")
    assert R.shape == (3, 3) and p.shape == (3,)
