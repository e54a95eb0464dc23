import re

import numpy as np
import pytest

import humanlike
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError
from humanlike.kinematics.srs_ik import rotation_about
from humanlike.swivel import angle_diff, angle_rmse, elbow_on_circle, swivel_angle, wrap_angle


def random_arm(rng, n):
    S = rng.normal(size=(n, 3)) * 0.1
    W = S + rng.normal(size=(n, 3)) * 0.3
    E = S + rng.normal(size=(n, 3)) * 0.3
    return S, E, W


def test_known_values():
    S = np.zeros(3)
    W = np.array([0.5, 0.0, 0.0])  # arm forward along x, reference down
    assert swivel_angle(S, [0.25, 0.0, -0.2], W) == pytest.approx(0.0)
    # Right-hand rule about +x: a +90 deg turn takes the down vector -z to +y.
    assert swivel_angle(S, [0.25, 0.2, 0.0], W) == pytest.approx(np.pi / 2)
    assert swivel_angle(S, [0.25, -0.2, 0.0], W) == pytest.approx(-np.pi / 2)
    assert swivel_angle(S, [0.25, 0.0, 0.2], W) == pytest.approx(np.pi)  # (-pi, pi]


def test_rotating_everything_about_the_reference_changes_nothing(rng):
    S, E, W = random_arm(rng, 500)
    v = np.array([0.2, -0.3, -1.0])
    psi = swivel_angle(S, E, W, v)
    R = rotation_about(v / np.linalg.norm(v), 1.234)
    c = rng.normal(size=3)  # rotate about an axis parallel to v through any point
    psi_r = swivel_angle((S - c) @ R.T + c, (E - c) @ R.T + c, (W - c) @ R.T + c, v)
    assert np.max(np.abs(angle_diff(psi_r, psi))) < 1e-10


def test_moving_the_elbow_about_the_shoulder_wrist_axis_adds_the_angle(rng):
    S, E, W = random_arm(rng, 500)
    psi = swivel_angle(S, E, W)
    for d in (0.1, -2.0, 3.0):
        E2 = np.empty_like(E)
        for i in range(len(S)):
            u = (W[i] - S[i]) / np.linalg.norm(W[i] - S[i])
            E2[i] = S[i] + rotation_about(u, d) @ (E[i] - S[i])
        psi2 = swivel_angle(S, E2, W)
        assert np.max(np.abs(angle_diff(psi2, psi + d))) < 1e-10


def test_range_is_half_open(rng):
    S, E, W = random_arm(rng, 2000)
    psi = swivel_angle(S, E, W)
    assert np.all(psi > -np.pi) and np.all(psi <= np.pi)


def test_elbow_on_circle_inverts_swivel_angle(rng):
    S, W = np.zeros(3), np.array([0.1, 0.3, -0.4])
    psi = rng.uniform(-np.pi, np.pi, 50)
    E = elbow_on_circle(S, W, 0.3, 0.28, psi)
    assert np.allclose(np.linalg.norm(E - S, axis=1), 0.3)
    assert np.allclose(np.linalg.norm(W - E, axis=1), 0.28)
    assert (
        np.max(np.abs(angle_diff(swivel_angle(np.tile(S, (50, 1)), E, np.tile(W, (50, 1))), psi)))
        < 1e-12
    )


def test_degenerate_geometry_raises_with_indices():
    S = np.zeros((3, 3))
    E = np.array([[0.1, 0.0, -0.2], [0.0, 0.1, -0.2], [0.0, 0.0, -0.3]])
    W = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, -0.5], [0.0, 0.0, -0.6]])
    # sample 2: elbow on the S-W line
    with pytest.raises(DegenerateGeometryError, match=r"elbow on the shoulder-wrist line.*\[2\]"):
        swivel_angle(S, E, W)
    # sample 1: reference (down) parallel to S-W
    with pytest.raises(DegenerateGeometryError, match=r"reference vector parallel.*\[1\]"):
        swivel_angle(S[:2], E[:2], W[:2])
    with pytest.raises(DegenerateGeometryError, match="wrist on the shoulder"):
        swivel_angle(S[0], E[0], S[0])


def test_fallback_reference_is_used_only_where_needed():
    S = np.zeros((2, 3))
    E = np.array([[0.1, 0.0, -0.2], [0.1, 0.0, -0.2]])
    W = np.array([[0.3, 0.0, 0.0], [0.0, 0.0, -0.5]])
    psi = swivel_angle(S, E, W, fallback_reference=[1.0, 0.0, 0.0])
    assert psi[0] == pytest.approx(swivel_angle(S[0], E[0], W[0]))
    assert psi[1] == pytest.approx(0.0)  # elbow toward +x, the fallback direction
    assert np.all(np.isfinite(psi))


_NAN_ROW = np.zeros((4, 3))
_NAN_ROW[2, 1] = np.nan


@pytest.mark.parametrize(
    "args, message",
    [
        (
            (np.zeros(3), np.zeros(2), np.ones(3)),
            "Expected elbow to have shape (3,) or (n, 3) [m], got shape (2,)",
        ),
        (
            (np.zeros((4, 3)), np.zeros((5, 3)), np.ones((4, 3))),
            "Expected shoulder, elbow and wrist to have equal shapes (3,) or (n, 3), got "
            "(4, 3), (5, 3), (4, 3)",
        ),
        (
            (np.zeros(3), [np.nan, 0, 0], np.ones(3)),
            f"Expected elbow to be finite [m], got {np.array([np.nan, 0.0, 0.0])}",
        ),
        (
            (np.zeros((4, 3)), np.ones((4, 3)), _NAN_ROW),
            "Expected wrist to be finite [m], got NaN/inf at sample(s) [2]",
        ),
    ],
)
def test_bad_inputs(args, message):
    with pytest.raises(InvalidInputError, match=f"^{re.escape(message)}$"):
        swivel_angle(*args)


def test_zero_reference_is_rejected():
    msg = "Expected reference to be a non-zero vector, got [0. 0. 0.]"
    with pytest.raises(InvalidInputError, match=f"^{re.escape(msg)}$"):
        swivel_angle(np.zeros(3), [0.1, 0, -0.2], [0.3, 0, 0], reference=[0, 0, 0])
    msg = "Expected reference to have shape (3,) or (2, 3) (one per sample), got shape (3, 3)"
    with pytest.raises(InvalidInputError, match=f"^{re.escape(msg)}$"):
        swivel_angle(np.zeros((2, 3)), np.ones((2, 3)), np.eye(3)[:2], reference=np.ones((3, 3)))


def test_elbow_on_circle_checks_its_inputs():
    msg = "Expected wrist to have shape (3,) [m], got shape (2,)"
    with pytest.raises(InvalidInputError, match=f"^{re.escape(msg)}$"):
        elbow_on_circle(np.zeros(3), np.zeros(2), 0.3, 0.3, 0.0)
    msg = "Expected psi to be a finite scalar [rad], got nan"
    with pytest.raises(InvalidInputError, match=f"^{re.escape(msg)}$"):
        elbow_on_circle(np.zeros(3), [0.4, 0.0, 0.0], 0.3, 0.3, float("nan"))


def test_wrap_helpers_across_pi():
    assert angle_diff(np.pi - 0.1, -np.pi + 0.1) == pytest.approx(-0.2)
    assert wrap_angle(-np.pi) == pytest.approx(np.pi)
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    pred = np.array([np.pi - 0.05, -np.pi + 0.05])
    true = np.array([-np.pi + 0.05, np.pi - 0.05])
    assert angle_rmse(pred, true) == pytest.approx(0.1)
    assert humanlike.angle_rmse(true, true) == 0.0


def test_swivel_gradient_matches_finite_differences(rng):
    from humanlike.swivel import swivel_gradient

    for _ in range(50):
        S, E, W = (x[0] for x in random_arm(rng, 1))
        g = swivel_gradient(S, E, W)
        assert g.psi == pytest.approx(swivel_angle(S, E, W))
        for which, grad in ((0, g.d_shoulder), (1, g.d_elbow), (2, g.d_wrist)):
            fd = np.zeros(3)
            for k in range(3):
                pts_p = [S.copy(), E.copy(), W.copy()]
                pts_m = [S.copy(), E.copy(), W.copy()]
                pts_p[which][k] += 1e-7
                pts_m[which][k] -= 1e-7
                fd[k] = angle_diff(swivel_angle(*pts_p), swivel_angle(*pts_m)) / 2e-7
            assert np.allclose(grad, fd, atol=1e-5 * max(1.0, np.abs(fd).max()))
