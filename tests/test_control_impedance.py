"""ImpedanceController.compute against the documented law, computed here with pinocchio.

``tau_T = M(q) a_d + C(q, v) v + g(q) + K (q_d - q) + D (v_d - v)``,
``D = 2 zeta sqrt(K_i M_ii(q)) + extra_damping``; each ImpedanceConfig flag changes it exactly as
its comment says. The reference uses CRBA, the Coriolis matrix and the generalised gravity (the
controller uses one RNEA pass), so the two computations share no code path.
"""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from humanlike.control import ControllerConfig, HumanlikeController
from humanlike.control.adaptive import AdaptiveConfig
from humanlike.control.impedance import ImpedanceConfig, ImpedanceController


def _inputs(arm, seed):
    rng = np.random.default_rng(seed)
    q = rng.uniform(arm.lower + 0.2, arm.upper - 0.2)
    v = rng.normal(size=7) * 0.5
    q_d = q + rng.normal(size=7) * 0.05
    v_d = v + rng.normal(size=7) * 0.2
    a_d = rng.normal(size=7) * 2.0
    return q, v, q_d, v_d, a_d


def _terms(arm, q, v):
    """``(M, C v, g)`` at ``(q, v)`` by CRBA, the Coriolis matrix and the gravity vector."""
    m = arm.model
    d = m.createData()
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T  # the lower triangle is not part of CRBA's contract
    C = pin.computeCoriolisMatrix(m, d, q, v)
    g = pin.computeGeneralizedGravity(m, d, q)
    return M, C @ v, g


def _reference(arm, cfg: ImpedanceConfig, q, v, q_d, v_d, a_d):
    M, Cv, g = _terms(arm, q, v)
    K = np.asarray(cfg.stiffness)
    D = 2.0 * cfg.damping_ratio * np.sqrt(K * np.diag(M)) + np.asarray(cfg.extra_damping)
    tau = K * (q_d - q) + D * (v_d - v)
    if cfg.inertia_feedforward:
        tau = tau + M @ a_d
    if cfg.gravity_coriolis_compensation:
        tau = tau + Cv + g
    return tau, D


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("inertia", [True, False])
@pytest.mark.parametrize("gravity", [True, False])
def test_compute_is_the_documented_law(arm, seed, inertia, gravity):
    cfg = ImpedanceConfig(inertia_feedforward=inertia, gravity_coriolis_compensation=gravity)
    q, v, q_d, v_d, a_d = _inputs(arm, seed)
    tau, D = ImpedanceController(arm.model, cfg).compute(q, v, q_d, v_d, a_d)
    tau_ref, D_ref = _reference(arm, cfg, q, v, q_d, v_d, a_d)
    np.testing.assert_allclose(D, D_ref, rtol=1e-12)
    np.testing.assert_allclose(tau, tau_ref, rtol=1e-10, atol=1e-9)


def test_each_flag_changes_the_torque_by_its_own_term(arm):
    q, v, q_d, v_d, a_d = _inputs(arm, 7)
    M, Cv, g = _terms(arm, q, v)
    base = ImpedanceConfig()

    def tau(cfg):
        return ImpedanceController(arm.model, cfg).compute(q, v, q_d, v_d, a_d)[0]

    t0 = tau(base)
    # inertia_feedforward=False removes exactly M(q) a_d
    np.testing.assert_allclose(
        t0 - tau(replace(base, inertia_feedforward=False)), M @ a_d, atol=1e-9
    )
    # gravity_coriolis_compensation=False removes exactly C(q, v) v + g(q)
    np.testing.assert_allclose(
        t0 - tau(replace(base, gravity_coriolis_compensation=False)), Cv + g, atol=1e-9
    )
    # both off: the pure spring-damper K e + D e_dot
    K = np.asarray(base.stiffness)
    D = 2.0 * base.damping_ratio * np.sqrt(K * np.diag(M))
    bare = replace(base, inertia_feedforward=False, gravity_coriolis_compensation=False)
    np.testing.assert_allclose(tau(bare), K * (q_d - q) + D * (v_d - v), rtol=1e-12)
    # extra_damping adds extra * (v_d - v) and nothing else
    extra = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    imp = ImpedanceController(arm.model, replace(base, extra_damping=tuple(extra)))
    t_extra, D_extra = imp.compute(q, v, q_d, v_d, a_d)
    np.testing.assert_allclose(D_extra - D, extra, atol=1e-12)
    np.testing.assert_allclose(t_extra - t0, extra * (v_d - v), atol=1e-9)
    # with a_d = 0 and the state at rest at the reference, only gravity is left
    z = np.zeros(7)
    np.testing.assert_allclose(
        ImpedanceController(arm.model).compute(q, z, q, z, z)[0], g, atol=1e-9
    )


def test_given_errors_replace_the_computed_ones(arm):
    q, v, q_d, v_d, a_d = _inputs(arm, 3)
    imp = ImpedanceController(arm.model)
    e, e_dot = np.full(7, 0.01), np.full(7, -0.02)
    tau, D = imp.compute(q, v, q_d, v_d, a_d, e=e, e_dot=e_dot)
    M, Cv, g = _terms(arm, q, v)
    K = np.asarray(imp.cfg.stiffness)
    np.testing.assert_allclose(tau, M @ a_d + Cv + g + K * e + D * e_dot, atol=1e-9)


def test_damping_is_held_between_refreshes(arm):
    """D follows M(q) every ``damping_update_every`` cycles and is held in between."""
    imp = ImpedanceController(arm.model, ImpedanceConfig(damping_update_every=3))
    K = np.asarray(imp.cfg.stiffness)
    qs = [_inputs(arm, s)[0] for s in range(7)]
    z = np.zeros(7)
    Ds = [imp.compute(q, z, q, z, z)[1].copy() for q in qs]
    for k, D in enumerate(Ds):
        q_last = qs[k - k % 3]  # refreshed at calls 0, 3, 6
        M = _terms(arm, q_last, z)[0]
        np.testing.assert_allclose(D, 2.0 * 0.9 * np.sqrt(K * np.diag(M)), rtol=1e-12)
    assert not np.allclose(Ds[0], Ds[3])


@pytest.mark.parametrize("scale", [1.0, 0.3])
def test_torque_limit_scale_saturates_at_that_fraction(arm, q0, scale):
    """The controller clips the unsaturated impedance torque at ``scale * effortLimit``."""
    cfg = ControllerConfig(
        impedance=ImpedanceConfig(torque_limit_scale=scale),
        adaptive=AdaptiveConfig(enabled=False),
    )
    ctrl = HumanlikeController(arm, cfg, q0=q0)
    limit = scale * np.asarray(arm.model.effortLimit)
    np.testing.assert_allclose(ctrl.limit, limit)
    imp = ImpedanceController(arm.model, cfg.impedance)  # the same law, D refreshed alike
    q = q0 + np.array([0.3, -0.3, 0.2, -0.2, 0.2, -0.2, 0.2])  # far from the reference
    v = np.full(7, 0.5)
    out = ctrl.step(q, v, arm.fk(q0), psi_hat=arm.swivel(q0))
    unsat = imp.compute(q, v, out.q_d, out.v_d, ctrl.a_d)[0]
    np.testing.assert_allclose(out.tau, np.clip(unsat, -limit, limit), rtol=1e-10, atol=1e-9)
    np.testing.assert_array_equal(out.info.saturated, np.abs(unsat) > limit)
    if scale < 1.0:
        assert out.info.saturated.any()  # the case is one that saturates
