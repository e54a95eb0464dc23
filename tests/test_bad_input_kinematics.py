"""Bad inputs at the kinematics boundary (issue 11): every one an InvalidInputError naming it.

A 4x4 target whose bottom row is not (0, 0, 0, 1) or holds NaN, a NaN psi for the IK branches,
a seed too large for the branch distances (1e200 overflowed), on the S-R-S arm and on the
generic :class:`~humanlike.kinematics.Arm` (the Panda, numeric IK).
"""

from __future__ import annotations

import numpy as np
import pytest

from humanlike import load_robot
from humanlike.exceptions import InvalidInputError
from humanlike.kinematics import as_pose


@pytest.fixture(scope="module")
def lwr():
    return load_robot("kuka_lwr4")


@pytest.fixture(scope="module")
def panda():
    return load_robot("panda")


def _target(arm):
    return arm.fk(arm.home).homogeneous.copy()


BAD_ROWS = [[1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 2.0], [0.0, 0.0, 0.0, np.nan], [0, 0, 0, 0]]


@pytest.mark.parametrize("row", BAD_ROWS)
@pytest.mark.parametrize("arm_name", ["lwr", "panda"])
def test_ik_refuses_a_bottom_row_that_is_not_0001(row, arm_name, request):
    arm = request.getfixturevalue(arm_name)
    T = _target(arm)
    T[3] = row
    text = f"Expected the bottom row of hand_pose to be (0, 0, 0, 1), got {np.asarray(row, float)}"
    with pytest.raises(InvalidInputError) as exc:
        arm.ik(T, 0.3)
    assert str(exc.value) == text
    if arm_name == "lwr":
        with pytest.raises(InvalidInputError, match="bottom row of hand_pose"):
            arm.ik_all(T, 0.3)


def test_a_good_matrix_and_an_se3_still_solve(lwr):
    T = _target(lwr)
    T[3] = [0.0, 0.0, 0.0, 1.0 + 1e-12]  # within the tolerance
    q = lwr.ik(T, 0.3)
    assert np.allclose(lwr.fk(q).homogeneous, _target(lwr), atol=1e-9)
    R, p = as_pose(lwr.fk(lwr.home))
    assert np.allclose(p, T[:3, 3])


@pytest.mark.parametrize("psi", [np.nan, np.inf, -np.inf, "0.3", None, [0.3]])
def test_ik_all_and_ik_refuse_a_psi_that_is_not_a_finite_number(lwr, psi):
    T = _target(lwr)
    for call in (lwr.ik_all, lwr.ik):
        with pytest.raises(InvalidInputError, match=r"Expected psi to be a finite scalar \[rad\]"):
            call(T, psi)


@pytest.mark.parametrize("arm_name", ["lwr", "panda"])
@pytest.mark.parametrize("value", [1e200, -1e200, 1e3])
def test_a_seed_far_outside_the_joint_ranges_is_refused(arm_name, value, request):
    arm = request.getfixturevalue(arm_name)
    seed = np.array(arm.home, dtype=float)
    seed[2] = value
    with pytest.raises(InvalidInputError) as exc:
        arm.ik(_target(arm), 0.3, q_seed=seed)
    assert str(exc.value) == (
        f"Expected q_seed within the joint ranges widened by 2 pi [rad] for {arm.name}, got "
        f"joint 3 = {value:.6g}"
    )


@pytest.mark.parametrize("arm_name", ["lwr", "panda"])
def test_a_seed_slightly_outside_the_ranges_still_picks_a_solution(arm_name, request):
    arm = request.getfixturevalue(arm_name)
    seed = np.array(arm.home, dtype=float)
    seed[0] = arm.upper[0] + 0.5
    T = _target(arm)
    psi = arm.swivel(arm.home)
    q = arm.ik(T, psi, q_seed=seed)
    assert np.allclose(arm.fk(q).homogeneous, T, atol=1e-7)


@pytest.mark.parametrize("seed", [np.full(7, np.nan), np.zeros(6), "home", [1] * 7 + [2]])
def test_a_malformed_seed_is_refused_naming_q_seed(lwr, seed):
    with pytest.raises(InvalidInputError, match="q_seed"):
        lwr.ik(_target(lwr), 0.3, q_seed=seed)
