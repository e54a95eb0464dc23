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


# ---- one degeneracy rule in every path (NumPy, scalar, compiled gradient, SRSArm) ----

_TOL = 1e-6  # DEFAULT_TOL


def _rotate_x(v, a):
    c, s = np.cos(a), np.sin(a)
    return np.array([v[0], c * v[1] - s * v[2], s * v[1] + c * v[2]])


def _near_reference_parallel(eps):
    """Axis S -> W ``eps`` rad from the reference (down), elbow well off the axis."""
    S = np.array([0.1, -0.2, 0.3])
    W = S + _rotate_x(np.array([0.0, 0.0, -0.6]), eps)
    E = S + np.array([0.2, 0.1, -0.3])
    return S, E, W


def _near_elbow_on_axis(k):
    """Elbow at ``k * tol * L`` from the shoulder-wrist line (``L = |E - S|``)."""
    S = np.array([0.0, 0.1, 0.2])
    u = np.array([1.0, 0.3, 0.2]) / np.linalg.norm([1.0, 0.3, 0.2])
    W = S + 0.6 * u
    perp = np.cross(u, [0.0, 0.0, 1.0])
    perp /= np.linalg.norm(perp)
    L = 0.35
    d = k * _TOL * L
    E = S + np.sqrt(L * L - d * d) * u + d * perp
    return S, E, W


def _near_wrist_on_shoulder(k):
    """Wrist ``k * tol * L`` from the shoulder, ``L = |E - S| = 0.3`` m."""
    S = np.array([0.2, 0.0, 0.1])
    E = S + np.array([0.3, 0.0, 0.0])
    W = S + k * _TOL * 0.3 * np.array([0.0, 0.6, 0.8])
    return S, E, W


def _paths(S, E, W):
    """``(defined?, psi)`` of each path: NumPy, scalar, compiled gradient (and its wrapper)."""
    from humanlike.swivel.geometry import (
        swivel_gradient,
        swivel_gradient_conditioned,
        swivel_scalar,
    )

    out = {}
    for name, fn in (
        ("numpy", lambda: swivel_angle(S, E, W)),
        ("numpy batch", lambda: float(swivel_angle(S[None], E[None], W[None])[0])),
        ("scalar", lambda: swivel_scalar(S, E, W)),
        ("gradient", lambda: swivel_gradient(S, E, W).psi),
    ):
        try:
            out[name] = (True, fn())
        except DegenerateGeometryError:
            out[name] = (False, None)
    psi, gE, gW, cond = swivel_gradient_conditioned(S, E, W)
    out["kernel"] = (cond > 0.0, psi if cond > 0.0 else None)
    if cond > 0.0:
        assert np.all(np.isfinite(gE)) and np.all(np.isfinite(gW))
    return out


@pytest.mark.parametrize(
    "case, values, flips_at",
    [
        # |u x v| < sqrt(tol) = 1e-3: (the angle eps is its arcsine)
        ("reference", [0.1, 2e-3, 1.01e-3, 0.99e-3, 1e-4, 1e-6, 0.0], 1e-3),
        # |u x r| < tol L
        ("elbow", [100.0, 2.0, 1.01, 0.99, 0.5, 1e-3, 0.0], 1.0),
        # |W - S| < tol L
        ("wrist", [100.0, 2.0, 1.01, 0.99, 0.5, 0.0], 1.0),
    ],
)
def test_every_path_applies_the_same_degeneracy_rule(case, values, flips_at):
    make = {
        "reference": _near_reference_parallel,
        "elbow": _near_elbow_on_axis,
        "wrist": _near_wrist_on_shoulder,
    }[case]
    for x in values:
        got = _paths(*make(x))
        defined = {k: v[0] for k, v in got.items()}
        expect = np.sin(x) >= flips_at if case == "reference" else x >= flips_at
        assert set(defined.values()) == {expect}, (case, x, defined)
        if expect:
            psis = [v[1] for v in got.values()]
            assert max(abs(float(angle_diff(p, psis[0]))) for p in psis) < 1e-8, (case, x, psis)


def test_srs_arm_swivel_and_jacobian_agree_near_a_vertical_arm():
    """The issue's case: the arm axis 1e-4 rad from vertical raised in ``swivel`` while the
    Jacobian returned a 2e4 rad/m gradient; now both refuse it, and both answer at 1e-2.
    """
    from scipy.optimize import brentq

    arm = humanlike.load_robot("kuka_lwr4")
    q = np.array([0.0, 0.0, 0.0, 1.2, 0.0, 0.0, 0.0])

    def tilt(q2):
        qq = q.copy()
        qq[1] = q2
        S, _, W = arm.centres(qq)
        a = (W - S) / np.linalg.norm(W - S)
        return qq, float(np.arctan2(a[0], a[2]))  # signed angle from vertical (x-z plane)

    q_vert = brentq(lambda x: tilt(x)[1], 0.0, 1.0)  # S-W straight up (q2 = 0.6 rad)
    for eps, defined in ((1e-2, True), (2e-3, True), (1e-4, False), (0.0, False)):
        qq, _ = tilt(brentq(lambda x, e=eps: tilt(x)[1] - e, q_vert - 0.2, q_vert + 0.2))
        if defined:
            psi = arm.swivel(qq)
            J = arm.swivel_jacobian(qq)
            assert np.isfinite(psi) and np.all(np.isfinite(J))
        else:
            with pytest.raises(DegenerateGeometryError):
                arm.swivel(qq)
            with pytest.raises(DegenerateGeometryError):
                arm.swivel_jacobian(qq)
