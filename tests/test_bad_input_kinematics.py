"""Bad inputs at the kinematics boundary (issue 11): every one an InvalidInputError naming it.

A 4x4 target whose bottom row is not (0, 0, 0, 1) or holds NaN, a NaN psi for the IK branches,
a seed too large for the branch distances (1e200 overflowed), on the S-R-S arm and on the
generic :class:`~humanlike.kinematics.Arm` (the Panda, numeric IK).
"""

from __future__ import annotations

import numpy as np
import pytest

from humanlike import angle_diff, angle_rmse, load_robot, swivel_angle, wrap_angle
from humanlike.exceptions import DegenerateGeometryError, InvalidInputError, RobotModelError
from humanlike.kinematics import as_pose
from humanlike.swivel import angle_mae, elbow_on_circle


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


# ------------------------------------------------------------------ any bad type, every entry
# issue 11, section 4: strings, dicts and ragged lists into swivel, fk, ik and swivel_angle
NOT_NUMBERS = {
    "text": ("0.1,0.2", "got str"),
    "dict": ({"q": 1.0}, "got dict"),
    "ragged": ([0.1, 0.2, [0.3, 0.4]], "got list"),
    "ragged rows": ([[0.1, 0.2], [0.3]], "got list"),
    "None": (None, "got NoneType"),
    "text entries": (["0.1"] * 7, "got an array of <U3"),
    "complex": (np.zeros(7) + 1e-9j, "got complex values (the imaginary part would be lost)"),
}


@pytest.mark.parametrize("case", sorted(NOT_NUMBERS))
@pytest.mark.parametrize("method", ["swivel", "fk", "swivel_jacobian", "within_limits"])
def test_q_that_is_not_numbers_is_refused_naming_q(lwr, method, case):
    value, got = NOT_NUMBERS[case]
    with pytest.raises(InvalidInputError) as exc:
        getattr(lwr, method)(value)
    assert str(exc.value) == (
        f"Expected q to be a numeric array of shape (7,) [rad] for kuka_lwr4, {got}"
    )


@pytest.mark.parametrize("case", sorted(NOT_NUMBERS))
def test_ik_target_and_psi_that_are_not_numbers(lwr, case):
    value, got = NOT_NUMBERS[case]
    with pytest.raises(InvalidInputError) as exc:
        lwr.ik(value, 0.3)
    assert str(exc.value) == (
        f"Expected hand_pose to be a pinocchio.SE3 or a 4x4 homogeneous matrix, {got}"
    )
    with pytest.raises(InvalidInputError, match=r"^Expected psi to be a finite scalar \[rad\]"):
        lwr.ik(_target(lwr), value)


@pytest.mark.parametrize("case", sorted(NOT_NUMBERS))
@pytest.mark.parametrize("argument", ["shoulder", "elbow", "wrist"])
def test_swivel_angle_points_that_are_not_numbers(argument, case):
    value, got = NOT_NUMBERS[case]
    points = {"shoulder": np.zeros(3), "elbow": [0.0, 0.1, -0.3], "wrist": [0.3, 0.0, -0.4]}
    points[argument] = value
    with pytest.raises(InvalidInputError) as exc:
        swivel_angle(**points)
    text = str(exc.value)
    assert text.startswith(f"Expected {argument} to ")
    if case in ("ragged", "ragged rows", "None", "text", "dict", "complex", "text entries"):
        assert text == (
            f"Expected {argument} to be a numeric array of shape (3,) or (n, 3) [m], {got}"
        )


def test_shape_message_shows_the_expected_and_the_given_shape(lwr):
    # issue 11, section 6: "expected q of shape (4, 8), got (4, 8)" said the same shape twice
    with pytest.raises(InvalidInputError) as exc:
        lwr.swivel(np.zeros((4, 8)))
    assert str(exc.value) == "Expected q to have shape (7,) [rad] for kuka_lwr4, got shape (4, 8)"


@pytest.mark.parametrize("value", [1e200, -1e200, 1e308])
def test_a_finite_huge_q_is_not_called_not_finite(lwr, value):
    # issue 11, section 6: 1e200 is finite; fk, the swivel and its Jacobian compute with it
    q = np.array(lwr.home, dtype=float)
    q[1] = value
    assert np.all(np.isfinite(lwr.fk(q).homogeneous))
    assert np.isfinite(lwr.swivel(q))
    assert np.all(np.isfinite(lwr.swivel_jacobian(q)))


# ------------------------------------------------------------------ swivel_angle options
S0, E0, W0 = np.zeros(3), np.array([0.0, 0.1, -0.3]), np.array([0.3, 0.0, -0.4])


@pytest.mark.parametrize(
    ("tol", "message"),
    [
        (np.nan, "Expected tol to be a finite scalar [-], got nan"),
        (-1.0, "Expected tol in (0, 1) [-], got -1.0"),
        (0.0, "Expected tol in (0, 1) [-], got 0.0"),
        (1.0, "Expected tol in (0, 1) [-], got 1.0"),
        (np.inf, "Expected tol to be a finite scalar [-], got inf"),
        ("1e-6", "Expected tol to be a finite scalar [-], got '1e-6'"),
    ],
)
def test_swivel_angle_refuses_a_bad_tol(tol, message):
    # issue 11, section 3: a NaN or negative tol returned 0.0 (or a wrong degeneracy)
    with pytest.raises(InvalidInputError) as exc:
        swivel_angle(S0, E0, W0, tol=tol)
    assert str(exc.value) == message
    assert swivel_angle(S0, E0, W0, tol=1e-3) == swivel_angle(S0, E0, W0)


def test_a_fallback_reference_parallel_too_is_refused_not_zero():
    # issue 11, section 3: the axis is vertical, so down and up are both parallel to it
    S, E, W = np.zeros(3), np.array([0.1, 0.0, -0.25]), np.array([0.0, 0.0, -0.5])
    with pytest.raises(DegenerateGeometryError) as exc:
        swivel_angle(S, E, W, fallback_reference=[0.0, 0.0, 1.0])
    assert str(exc.value) == (
        "swivel angle undefined: reference and fallback_reference both parallel to the "
        "shoulder-wrist axis at sample(s) [0]; expected a fallback_reference not parallel to "
        "the arm there"
    )
    # a batch: only the vertical sample falls back, and that fallback is parallel
    Sb, Eb, Wb = np.stack([S, S0]), np.stack([E, E0]), np.stack([W, W0])
    with pytest.raises(DegenerateGeometryError, match=r"both parallel .* at sample\(s\) \[0\]"):
        swivel_angle(Sb, Eb, Wb, fallback_reference=[0.0, 0.0, 1.0])
    # a usable fallback gives the angle from it
    psi = swivel_angle(S, E, W, fallback_reference=[-1.0, 0.0, 0.0])
    assert psi == pytest.approx(np.pi)


@pytest.mark.parametrize("bad", ["x", [0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [1.0, 0.0]])
def test_a_bad_fallback_reference_is_refused_even_where_unused(bad):
    with pytest.raises(InvalidInputError, match=r"fallback_reference"):
        swivel_angle(S0, E0, W0, fallback_reference=bad)


@pytest.mark.parametrize("scale", [1e151, 1e200, 1e300])
def test_centres_too_far_apart_are_refused_not_called_degenerate(scale):
    # 1e200 m overflowed the norms and was reported as "elbow on the shoulder-wrist line"
    with pytest.raises(InvalidInputError) as exc:
        swivel_angle(S0, E0 * scale, W0 * scale)
    assert str(exc.value) == (
        f"Expected shoulder, elbow and wrist within 1e+150 m of each other, got "
        f"{0.4 * scale:.3g} m apart at sample(s) [0]"
    )
    assert np.isfinite(swivel_angle(S0, E0 * 1e140, W0 * 1e140))  # still scale-free below


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"upper_arm": "0.3"}, "Expected upper_arm to be a finite scalar [m], got '0.3'"),
        ({"upper_arm": 0.0}, "Expected upper_arm in (0, inf) [m], got 0.0"),
        ({"forearm": np.nan}, "Expected forearm to be a finite scalar [m], got nan"),
    ],
)
def test_elbow_on_circle_refuses_bad_lengths(kw, message):
    args = {"upper_arm": 0.3, "forearm": 0.25, **kw}
    with pytest.raises(InvalidInputError) as exc:
        elbow_on_circle(S0, W0, args["upper_arm"], args["forearm"], 0.3)
    assert str(exc.value) == message


# ------------------------------------------------------------------ load_robot options
@pytest.mark.parametrize(
    ("name", "kw", "known"),
    [
        ("kuka_lwr4", {"foo": 1}, ["base_rotation"]),
        ("kuka_lwr4", {"upper_arm": 0.3}, ["base_rotation"]),
        ("human_right_arm", {"lenght": 0.3}, ["upper_arm", "forearm", "hand"]),
        ("panda", {"home": np.zeros(7)}, []),
        ("op3", {"x": 1}, []),
    ],
)
def test_load_robot_refuses_an_unknown_keyword_by_name(name, kw, known):
    # issue 11, section 4: a TypeError from the loader before
    with pytest.raises(InvalidInputError) as exc:
        load_robot(name, **kw)
    assert str(exc.value) == (
        f"Expected keyword arguments of load_robot({name!r}) among {known}, got unknown "
        f"{sorted(kw)}"
    )


def test_load_robot_urdf_refuses_an_unknown_keyword():
    with pytest.raises(InvalidInputError, match=r"^Expected keyword arguments of load_robot\(urdf"):
        load_robot(urdf="arm.urdf", shoulder="a", elbow="b", wrist="c", hand="d", shoulders="a")


def test_the_keyword_table_matches_the_loaders():
    """robots._KEYWORDS lists exactly the parameters of each loader (no option lost)."""
    import inspect

    from humanlike import robots
    from humanlike.kinematics.human_arm import load_human_arm
    from humanlike.kinematics.lwr4 import load_kuka_lwr4
    from humanlike.kinematics.panda import load_panda
    from humanlike.kinematics.urdf_arm import load_arm

    def params(f, drop=()):
        return tuple(p for p in inspect.signature(f).parameters if p not in drop)

    assert robots._KEYWORDS["kuka_lwr4"] == params(load_kuka_lwr4)
    assert robots._KEYWORDS["human_right_arm"] == params(load_human_arm, ("side",))
    assert robots._KEYWORDS["human_left_arm"] == params(load_human_arm, ("side",))
    assert robots._KEYWORDS["panda"] == params(load_panda)
    assert set(robots._URDF_KEYWORDS) == set(params(load_arm, ("urdf", "name"))) | {"robot_name"}
    assert set(robots._KEYWORDS) == set(robots.available_robots())


@pytest.mark.parametrize("value", ["0.3", True, None, [0.3], 1j])
def test_human_arm_lengths_must_be_numbers(value):
    with pytest.raises(InvalidInputError) as exc:
        load_robot("human_right_arm", upper_arm=value)
    assert str(exc.value) == f"Expected upper_arm in [0.01, 1.0] m, got {value!r}"


@pytest.mark.parametrize("length", [1e-6, 5.0, 1e300])
def test_a_reference_of_any_nonzero_length_gives_the_same_angle(length):
    # 1e300 overflowed the norm to inf, which made it the zero vector ("parallel to the axis")
    psi = swivel_angle(S0, E0, W0)
    assert swivel_angle(S0, E0, W0, reference=[0.0, 0.0, -length]) == pytest.approx(psi, abs=1e-15)
    with pytest.raises(InvalidInputError, match=r"^Expected reference to be a non-zero vector"):
        swivel_angle(S0, E0, W0, reference=[0.0, 0.0, 1e-13])


# ------------------------------------------------------------------ the angle helpers
@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: wrap_angle("0.3"), "Expected angles a to be real numbers [rad], got str"),
        (lambda: wrap_angle(1j), "Expected angles a to be real numbers [rad], got complex values"),
        (lambda: angle_diff(0.1, None), "Expected angles b to be real numbers [rad], got NoneType"),
        (
            lambda: angle_diff([1.0, 2.0], [1.0, 2.0, 3.0]),
            "Expected angles a and b of shapes that broadcast, got (2,) and (3,)",
        ),
        (
            lambda: angle_rmse([1.0, 2.0], [1.0]),  # broadcast to a number before
            "Expected pred and true of one non-empty shape, got (2,) and (1,)",
        ),
        (
            lambda: angle_rmse([], []),  # NaN and a RuntimeWarning before
            "Expected pred and true of one non-empty shape, got (0,) and (0,)",
        ),
        (lambda: angle_mae({"a": 1}, [1.0]), "Expected pred to be real numbers [rad], got dict"),
    ],
)
def test_angle_helpers_refuse_what_is_not_angles(call, message):
    with pytest.raises(InvalidInputError) as exc:
        call()
    assert str(exc.value).startswith(message)


def test_angle_helpers_still_wrap():
    assert wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert angle_diff(np.pi - 0.1, -np.pi + 0.1) == pytest.approx(-0.2)
    assert angle_rmse([3.1, 0.0], [-3.1, 0.0]) == pytest.approx(np.sqrt(0.5) * (2 * np.pi - 6.2))
    assert np.isnan(wrap_angle(np.nan))  # element-wise: NaN in, NaN out (documented)


def test_frame_names_and_generators_that_are_not_those(lwr):
    with pytest.raises(InvalidInputError) as exc:  # a pinocchio ArgumentError before
        lwr.frame_id(5)
    assert str(exc.value) == "Expected a frame name (str), got int"
    with pytest.raises(InvalidInputError, match=r"^Expected a frame name \(str\), got int$"):
        lwr.frame_placement(lwr.home, 5)
    with pytest.raises(InvalidInputError) as exc:  # an AttributeError before
        lwr.random_configuration("seed")
    assert str(exc.value) == "Expected rng as a numpy.random.Generator or None, got str"
    q = lwr.random_configuration(np.random.default_rng(0))
    assert lwr.within_limits(q)


# ------------------------------------------------------------------ a user's URDF arm
@pytest.fixture(scope="module")
def panda_urdf():
    from humanlike.kinematics.panda import PANDA_URDF
    from humanlike.kinematics.resources import example_robot_data_path

    return example_robot_data_path(PANDA_URDF)


POINTS = {"shoulder": "panda_joint2", "elbow": "panda_joint4", "wrist": "panda_joint6"}


@pytest.mark.parametrize(
    ("kw", "cls", "message"),
    [
        ({"urdf": 5}, RobotModelError, "Expected URDF file as a file name (str or os.PathLike)"),
        ({"shoulder": 5}, RobotModelError, "panda: expected shoulder_center as a name or (name,"),
        (
            {"swivel_reference": [0.0, 0.0, 0.0]},  # accepted, then psi undefined everywhere
            InvalidInputError,
            "Expected swivel_reference to be a non-zero vector for panda, got [0. 0. 0.]",
        ),
        ({"robot_name": 5}, InvalidInputError, "Expected the robot name as text, got int"),
        ({"home": "home"}, InvalidInputError, "Expected home to be a numeric array of shape (7,)"),
    ],
)
def test_a_urdf_arm_with_bad_options_is_refused(panda_urdf, kw, cls, message):
    args = {"urdf": panda_urdf, **POINTS, "hand": "panda_hand", **kw}
    with pytest.raises(cls) as exc:  # a TypeError for the first two before
        load_robot(**args)
    assert str(exc.value).startswith(message), str(exc.value)
