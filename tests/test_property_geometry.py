"""Property tests of the geometry (issue 11): on any input, a correct result or a HumanlikeError.

``swivel_angle``, ``fk``, ``swivel``, ``swivel_jacobian``, ``ik`` and ``ik_all`` of the LWR4
and the human arm, on random valid and invalid input drawn by hypothesis (floats of any size,
NaN and inf included; configurations within the limits; hand poses reachable or not). Each
call either returns a finite result that is right (psi equal to an independent computation and
unchanged by a rigid motion of the points; IK poses that reach the target with the asked psi
inside the joint limits) or raises a :class:`~humanlike.exceptions.HumanlikeError`; any other
exception fails the test. Example counts are bounded and the examples derandomised (the same
ones on every run: CI stays reproducible); no example database is written.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from humanlike import load_robot, swivel_angle
from humanlike.exceptions import (
    DegenerateGeometryError,
    IKError,
    InvalidInputError,
)

SETTINGS = settings(
    max_examples=100,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)

ANY_FLOAT = st.floats(allow_nan=True, allow_infinity=True, width=64)
ARM_FLOAT = st.floats(-2.0, 2.0, allow_nan=False)
POINT_ANY = arrays(np.float64, 3, elements=ANY_FLOAT)
POINT = arrays(np.float64, 3, elements=ARM_FLOAT)

ARMS = {name: load_robot(name) for name in ("kuka_lwr4", "human_right_arm")}


def _psi_by_projection(S, E, W, v):
    """psi from its definition: the reference and the elbow projected normal to the axis."""
    u = (W - S) / np.linalg.norm(W - S)
    a = v - (v @ u) * u
    b = (E - S) - ((E - S) @ u) * u
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    return float(np.arctan2(u @ np.cross(a, b), a @ b))


def _well_conditioned(S, E, W, v, eps=1e-3):
    a, r = W - S, E - S
    la = np.linalg.norm(a)
    if la < eps or np.linalg.norm(r) < eps:
        return False
    u = a / la
    return np.linalg.norm(np.cross(u, r)) > eps and np.linalg.norm(np.cross(u, v)) > eps


def _wrap(x):
    return (x + np.pi) % (2 * np.pi) - np.pi


# ------------------------------------------------------------------ swivel_angle
@SETTINGS
@given(S=POINT_ANY, E=POINT_ANY, W=POINT_ANY, ref=st.none() | POINT_ANY)
def test_swivel_angle_on_any_floats_is_a_number_in_range_or_refused(S, E, W, ref):
    try:
        psi = swivel_angle(S, E, W, ref)
    except (InvalidInputError, DegenerateGeometryError) as exc:
        event(type(exc).__name__)
        return
    event("psi")
    assert isinstance(psi, float) and -np.pi < psi <= np.pi


@SETTINGS
@given(
    S=POINT,
    E=POINT,
    W=POINT,
    ref=POINT,
    rotvec=arrays(np.float64, 3, elements=st.floats(-4.0, 4.0)),
    shift=POINT,
)
def test_swivel_angle_is_its_definition_and_moves_with_the_points(S, E, W, ref, rotvec, shift):
    assume(np.linalg.norm(ref) > 1e-3)
    v = ref / np.linalg.norm(ref)
    try:
        psi = swivel_angle(S, E, W, ref)
    except DegenerateGeometryError:
        assume(not _well_conditioned(S, E, W, v, eps=1e-2))  # degenerate only where it is
        return
    assert -np.pi < psi <= np.pi
    if not _well_conditioned(S, E, W, v):
        return
    event("compared")
    assert abs(_wrap(psi - _psi_by_projection(S, E, W, v))) < 1e-9
    # a rigid motion of the points and the reference leaves psi as it was
    R = pin.exp3(rotvec)
    moved = swivel_angle(R @ S + shift, R @ E + shift, R @ W + shift, R @ ref)
    assert abs(_wrap(moved - psi)) < 1e-8
    # turning the elbow about the axis by d adds d
    u = (W - S) / np.linalg.norm(W - S)
    d = 0.7
    E2 = S + pin.exp3(u * d) @ (E - S)
    assert abs(_wrap(swivel_angle(S, E2, W, ref) - psi - d)) < 1e-8


@SETTINGS
@given(n=st.integers(1, 6), data=st.data())
def test_swivel_angle_of_a_batch_is_the_angles_of_its_rows(n, data):
    S, E, W = (data.draw(arrays(np.float64, (n, 3), elements=ARM_FLOAT)) for _ in range(3))
    try:
        batch = swivel_angle(S, E, W)
    except DegenerateGeometryError:
        with pytest.raises(DegenerateGeometryError):
            for i in range(n):
                swivel_angle(S[i], E[i], W[i])
        return
    rows = [swivel_angle(S[i], E[i], W[i]) for i in range(n)]
    np.testing.assert_array_equal(batch, rows)


# ------------------------------------------------------------------ fk, swivel, Jacobian
@SETTINGS
@given(arm=st.sampled_from(sorted(ARMS)), q=arrays(np.float64, 7, elements=ANY_FLOAT))
def test_fk_swivel_and_jacobian_on_any_q(arm, q):
    a = ARMS[arm]
    finite = bool(np.all(np.isfinite(q)))
    try:
        T = a.fk(q)
    except InvalidInputError:
        event("refused")
        assert not finite  # a finite q, however large, is a configuration
        return
    assert finite and np.all(np.isfinite(T.homogeneous))
    try:
        psi = a.swivel(q)
        J = a.swivel_jacobian(q)
    except DegenerateGeometryError:
        return
    assert -np.pi < psi <= np.pi and J.shape == (7,) and np.all(np.isfinite(J))


def _within(a, scale=1.0):
    lo, hi = a.lower, a.upper
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * scale
    return st.tuples(*(st.floats(m - h, m + h) for m, h in zip(mid, half, strict=True))).map(
        np.array
    )


# ------------------------------------------------------------------ inverse kinematics
@SETTINGS
@given(arm=st.sampled_from(sorted(ARMS)), data=st.data())
def test_ik_of_a_reached_pose_reaches_it_with_its_psi(arm, data):
    a = ARMS[arm]
    q = data.draw(_within(a, 0.98), label="q")
    try:
        psi = a.swivel(q)
    except DegenerateGeometryError:
        return
    T = a.fk(q)
    q2 = a.ik(T, psi, q_seed=q)
    assert np.all(q2 >= a.lower - 1e-9) and np.all(q2 <= a.upper + 1e-9)
    assert np.allclose(a.fk(q2).homogeneous, T.homogeneous, atol=1e-8)
    assert abs(_wrap(a.swivel(q2) - psi)) < 1e-7
    for branch in a.ik_all(T, psi):  # every branch reaches the pose (limits aside)
        assert np.allclose(a.fk(branch).homogeneous, T.homogeneous, atol=1e-8)


@SETTINGS
@given(
    arm=st.sampled_from(sorted(ARMS)),
    rotvec=arrays(np.float64, 3, elements=st.floats(-4.0, 4.0)),
    azimuth=st.floats(-np.pi, np.pi),
    elevation=st.floats(-np.pi / 2, np.pi / 2),
    distance=st.floats(0.0, 1.2),
    psi=st.floats(-np.pi, np.pi) | ANY_FLOAT,
)
def test_ik_of_any_pose_is_right_or_refused(arm, rotvec, azimuth, elevation, distance, psi):
    a = ARMS[arm]
    # a hand around the shoulder, from on it to beyond the reach
    ce = np.cos(elevation)
    direction = np.array([ce * np.cos(azimuth), ce * np.sin(azimuth), np.sin(elevation)])
    p = a.shoulder + direction * distance * a.reach
    T = pin.SE3(pin.exp3(rotvec), p)
    try:
        q = a.ik(T, psi)
    except InvalidInputError:
        assert not np.isfinite(psi)
        return
    except (IKError, DegenerateGeometryError) as exc:
        event(type(exc).__name__)
        return
    event("solved")
    assert np.all(q >= a.lower - 1e-9) and np.all(q <= a.upper + 1e-9)
    assert np.allclose(a.fk(q).homogeneous, T.homogeneous, atol=1e-8)
    # a psi of 5e8 rad carries only its float's precision (ulp 6e-8) into the wrap
    assert abs(_wrap(a.swivel(q) - psi)) < 1e-8 + 4e-16 * abs(psi)


@SETTINGS
@given(
    data=st.data(),
    entry=st.none() | st.tuples(st.integers(0, 3), st.integers(0, 3)),
    value=ANY_FLOAT,
)
def test_ik_of_a_pose_matrix_with_any_entry_changed(data, entry, value):
    a = ARMS["kuka_lwr4"]
    q0 = data.draw(_within(a, 0.9), label="q0")
    M = a.fk(q0).homogeneous.copy()
    try:
        psi = a.swivel(q0)
    except DegenerateGeometryError:
        return
    if entry is not None:
        M[entry] = value
    try:
        q = a.ik(M, psi, q_seed=q0)
    except InvalidInputError:
        event("refused")
        assert entry is not None  # the true pose is never refused
        return
    except IKError as exc:
        event(type(exc).__name__)
        return
    event("solved")
    # only a true pose gets this far, and it is reached
    assert np.allclose(a.fk(q).homogeneous, M, atol=1e-6)
