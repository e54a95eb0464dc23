"""The compiled (Numba) kernels of the control cycle against their references."""

import json
import os
import re
import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

from humanlike.control.impedance import saturate
from humanlike.control.kinematics import ArmKinematics
from humanlike.control.limits import LimitConfig, VelocityBox, VelocityBoxPair
from humanlike.control.tasks import as_target_pose
from humanlike.control.tasks.hand_pose_task import _jlog3, _log3


def _angles(rng, n):
    """Angles over the whole range and close to both ends (the delicate branches)."""
    return np.concatenate(
        [
            rng.uniform(0.0, np.pi, n),
            rng.uniform(0.0, 1e-3, n) * rng.uniform(0.0, 1.0, n),
            np.pi - rng.uniform(0.0, 2e-3, n) * rng.uniform(0.0, 1.0, n),
            [0.0, 1e-4, 1e-3, np.pi - 1e-3],
        ]
    )


def test_log3_and_jlog3_match_pinocchio_and_the_exact_rotation_vector():
    rng = np.random.default_rng(3)
    w, J = np.empty(3), np.empty((3, 3))
    for theta in _angles(rng, 500):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        R = pin.exp3(theta * axis)
        got = _log3(R, w)
        assert got == pytest.approx(theta, abs=1e-12)
        np.testing.assert_allclose(w, theta * axis, atol=1e-12)
        np.testing.assert_allclose(w, pin.log3(R), atol=1e-9)  # pinocchio: acos near the ends
        _jlog3(got, w, J)
        np.testing.assert_allclose(J, pin.Jlog3(R), atol=1e-8)


def test_jlog3_is_the_derivative_of_log3():
    rng = np.random.default_rng(4)
    h = 1e-6
    a, b, w, J = np.empty(3), np.empty(3), np.empty(3), np.empty((3, 3))
    for theta in (1e-5, 0.3, 1.7, 3.0):
        axis = rng.normal(size=3)
        R = pin.exp3(theta * axis / np.linalg.norm(axis))
        _jlog3(_log3(R, w), w, J)
        num = np.empty((3, 3))
        for k in range(3):
            d = np.zeros(3)
            d[k] = h
            _log3(R @ pin.exp3(d), a)
            _log3(R @ pin.exp3(-d), b)
            num[:, k] = (a - b) / (2 * h)
        np.testing.assert_allclose(J, num, atol=1e-7)


def test_arm_state_fresh_unless_reused(arm):
    kin = ArmKinematics(arm)
    q1, q2 = 0.2 * np.ones(7), -0.3 * np.ones(7)
    s1, s2 = kin.compute(q1), kin.compute(q2)
    for a, b in zip(s1[1:], s2[1:], strict=True):
        if isinstance(a, np.ndarray) and a is not kin._shoulder:
            assert not np.shares_memory(a, b)
    np.testing.assert_allclose(s1.hand_position, arm.fk(q1).translation, atol=1e-15)
    np.testing.assert_allclose(s1.hand_rotation, arm.fk(q1).rotation, atol=1e-15)
    r1 = kin.compute(q1, reuse=True)
    r2 = kin.compute(q2, reuse=True)
    assert r1.elbow is r2.elbow and r1.swivel_jacobian is r2.swivel_jacobian
    np.testing.assert_array_equal(r2.swivel_jacobian, s2.swivel_jacobian)
    np.testing.assert_array_equal(r2.hand_rotation, s2.hand_rotation)


@pytest.mark.parametrize("name", ["kuka_lwr4", "panda"])
def test_arm_state_hand_pose_and_jacobian_equal_pinocchios(name):
    """The hand pose and LOCAL_WORLD_ALIGNED Jacobian computed in the kernel from the joint
    placements equal pinocchio's ``updateFramePlacement`` and ``getFrameJacobian``."""
    import humanlike

    arm = humanlike.load_robot(name)
    kin = ArmKinematics(arm)
    m, d = arm.model, arm.model.createData()
    fid = m.getFrameId(arm.hand_frame)
    rng = np.random.default_rng(6)
    for _ in range(50):
        q = rng.uniform(arm.lower, arm.upper)
        st = kin.compute(q, reuse=True)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacement(m, d, fid)
        J = pin.getFrameJacobian(m, d, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(st.hand_jacobian, J, rtol=0, atol=1e-14)
        np.testing.assert_allclose(st.hand_position, d.oMf[fid].translation, rtol=0, atol=1e-15)
        np.testing.assert_allclose(st.hand_rotation, d.oMf[fid].rotation, rtol=0, atol=1e-15)


@pytest.mark.parametrize("name", ["kuka_lwr4", "panda"])
def test_arm_state_from_data_views_equals_copied_placements(name):
    """The strided views into pinocchio's ``oMi`` and ``J`` (the loop's path) are taken on
    this pinocchio, and give the same state as the fallback that copies the placements."""
    import humanlike

    arm = humanlike.load_robot(name)
    fast, slow = ArmKinematics(arm), ArmKinematics(arm)
    assert fast._oMi is not None and fast._J is not None
    slow._oMi = slow._J = None
    rng = np.random.default_rng(7)
    for _ in range(20):
        q = rng.uniform(arm.lower, arm.upper)
        a, b = fast.compute(q, reuse=True), slow.compute(q)
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


class _Homogeneous:
    """Anything with a ``homogeneous`` 4x4 (what check_pose accepts besides an SE3)."""

    def __init__(self, T):
        self.homogeneous = T


def test_target_pose_fast_path_accepts_and_refuses_as_check_pose():
    """as_target_pose's compiled path returns what check_pose returns and refuses what it
    refuses, with its message: rotation blocks off by less or more than its tolerance, NaN/inf
    entries (an SE3 holds any 3x3 block), bottom rows off by 1e-12 (accepted) or 1e-6."""
    from humanlike._checks import check_pose
    from humanlike.exceptions import InvalidInputError

    rng = np.random.default_rng(8)
    cases = []
    for _ in range(40):
        R, p = pin.exp3(rng.normal(size=3)), rng.normal(size=3)
        cases.append((R, p))
        for i, j, dv in ((0, 0, 1e-8), (1, 2, 1e-4), (2, 1, np.nan), (0, 2, -np.inf)):
            Rm = R.copy()
            Rm[i, j] += dv
            cases.append((Rm, p))
        cases.append((R, p + np.array([0.0, np.nan, 0.0])))
        cases.append((2.0 * R, p))
        for dv in (1e-12, 1e-6):
            H = pin.SE3(R, p).homogeneous
            H[3, int(rng.integers(4))] += dv
            cases.append((H, None))
    refused = 0
    for R, p in cases:
        T = pin.SE3(R, p) if p is not None else _Homogeneous(R)
        try:
            R_ref, p_ref = check_pose(T, "target")
        except InvalidInputError as exc:
            refused += 1
            with pytest.raises(InvalidInputError, match=f"^{re.escape(str(exc))}$"):
                as_target_pose(T)
            continue
        p_got, R_got = as_target_pose(T)
        np.testing.assert_array_equal(p_got, p_ref)
        np.testing.assert_array_equal(R_got, R_ref)
    assert 0 < refused < len(cases)


def test_smin_bound_is_a_lower_bound_and_exact_when_small():
    """The compiled bound on the smallest singular value of the hand rows (the singular flag):
    never above the SVD's, the AM-GM formula computed with NumPy where that is above
    ``exact_below``, else the SVD's value; plain Python alike."""
    from humanlike.control.hierarchy import _smin_bound_kernel

    rng = np.random.default_rng(9)
    for trial in range(600):
        m = int(rng.integers(1, 7))
        A = rng.normal(size=(m, 7)) * rng.uniform(1e-3, 3.0, size=(m, 1))
        if trial % 3 == 0 and m > 1:
            A[-1] = A[0] + 10.0 ** -rng.uniform(2, 8) * rng.normal(size=7)  # near rank loss
        s_true = np.linalg.svd(A, compute_uv=False)[-1]
        got = _smin_bound_kernel(A, 0.02)
        assert got == pytest.approx(_smin_bound_kernel.py_func(A, 0.02), rel=1e-12, abs=1e-15)
        assert got <= s_true * (1 + 1e-9) + 1e-7 * np.linalg.norm(A, 2)
        G = A @ A.T
        if m == 1:
            bound = np.sqrt(G[0, 0])
        else:
            bound = np.sqrt(max(np.linalg.det(G), 0.0)) / (np.trace(G) / (m - 1)) ** (0.5 * (m - 1))
        if m > 1 and bound > 0.02:
            assert got == pytest.approx(bound, rel=1e-10)
        else:  # from the Gram matrix's eigenvalues: accurate to about sqrt(eps) |A|
            assert got == pytest.approx(s_true, rel=1e-6, abs=1e-7 * np.linalg.norm(A, 2))


def test_saturate_clips_and_flags():
    limit = np.array([1.0, 2.0, 3.0])
    cmd = saturate(np.array([0.9, -5.0, np.nan]), limit)
    np.testing.assert_array_equal(cmd.tau, [0.9, -2.0, 0.0])
    np.testing.assert_array_equal(cmd.saturated, [False, True, True])
    cmd = saturate(np.array([1.0, np.inf, -3.0]), limit)
    np.testing.assert_array_equal(cmd.tau, [1.0, 0.0, -3.0])
    np.testing.assert_array_equal(cmd.saturated, [False, True, False])


def test_target_pose_does_not_alias_the_callers_se3():
    T = pin.SE3(pin.exp3(np.array([0.1, 0.2, 0.3])), np.array([0.4, 0.0, 0.5]))
    p, R = as_target_pose(T)
    T.translation = np.zeros(3)
    T.rotation = np.eye(3)
    np.testing.assert_allclose(p, [0.4, 0.0, 0.5])
    assert not np.allclose(R, np.eye(3))


def test_box_pair_into_a_buffer_equals_a_fresh_call(arm):
    cfg = LimitConfig()
    pair = VelocityBoxPair(
        VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg, 1e-3),
        VelocityBox(arm.lower, arm.upper, arm.velocity_limit, cfg, 1e-3, True),
    )
    rng = np.random.default_rng(5)
    buf = np.empty((4, 7))
    for _ in range(50):
        q = rng.uniform(arm.lower - 0.1, arm.upper + 0.1)
        v = rng.uniform(-2.0, 2.0, 7)
        fresh = [a.copy() for a in pair(q, v)]
        pair.write(q, v, buf)
        for a, b in zip(buf, fresh, strict=True):
            np.testing.assert_array_equal(a, b)


_SCRIPT = """
import json, numpy as np, pinocchio as pin, humanlike
from humanlike.control import HumanlikeController
arm = humanlike.load_robot("kuka_lwr4")
ctrl = HumanlikeController(arm, swivel_source=lambda p, R: 1.2 + 0.1 * p[1])
q, v = ctrl.q_d.copy(), np.zeros(7)
T0 = arm.fk(q)
taus = []
for k in range(30):
    T = pin.SE3(T0.rotation, T0.translation + 0.002 * k * np.array([0.0, 1.0, -0.5]))
    out = ctrl.step(q, v, T)
    q, v = out.q_d + 1e-4, out.v_d
    taus.append(out.tau.tolist())
print(json.dumps(taus))
"""


def test_kernels_give_the_same_control_as_plain_python():
    """NUMBA_DISABLE_JIT=1 (the documented debugging switch) runs the kernels as Python."""
    outs = []
    for disable in ("0", "1"):
        env = dict(os.environ, NUMBA_DISABLE_JIT=disable)
        r = subprocess.run(
            [sys.executable, "-c", _SCRIPT], env=env, capture_output=True, text=True, timeout=300
        )
        assert r.returncode == 0, r.stderr[-2000:]
        outs.append(np.array(json.loads(r.stdout.strip().splitlines()[-1])))
    np.testing.assert_allclose(outs[0], outs[1], rtol=1e-9, atol=1e-9)


def test_kernels_work_without_a_writable_cache():
    """A read-only install without a user cache directory compiles in memory instead."""
    script = (
        "import numba.core.caching as c\n"
        # no cache location anywhere (numba's internal list of locators; renamed in 0.6x)
        "impl = getattr(c, 'CacheImpl', None) or getattr(c, '_CacheImpl')\n"
        "impl._locator_classes = []\n"
        "import numpy as np, humanlike\n"
        "from humanlike.control import HumanlikeController\n"
        "arm = humanlike.load_robot('kuka_lwr4')\n"
        "ctrl = HumanlikeController(arm)\n"
        "q = ctrl.q_d.copy()\n"
        "out = ctrl.step(q, np.zeros(7), arm.fk(q))\n"
        "assert np.all(np.isfinite(out.tau))\n"
        "print('ok')\n"
    )
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip().endswith("ok")
