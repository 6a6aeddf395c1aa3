"""WholeBodyQP (eq. 23) in both modes, checked against the plant's equations.

Kinematic mode (BFC, hold): the contact tasks are met and the base acceleration
satisfies the floating-base rows of eq. (2) with the given wrenches. Contact-force
mode (baseline): the solution satisfies the floating-base rows with its own wrenches,
the friction pyramids, the CoP limits and f_z ≥ f_min.
"""

import numpy as np
import pytest

from bfc_drake.config.schema import Scenario, WholeBodyQpConfig
from bfc_drake.math.wrenches import contact_wrench_cone
from bfc_drake.plant.posture import initial_posture
from bfc_drake.robot.humanoid import BASE_BODY, CONTACTS, HUMANOID, make_controller_plant
from bfc_drake.systems.sensors import unpack_wrenches
from bfc_drake.systems.whole_body_qp import WholeBodyQP


def generalized_contact_forces(contacts, wrenches) -> np.ndarray:
    """F of eq. (3): Σ J_cᵀ w_c, with w_c = (f, τ) in the contact frame, contact by contact
    (the reference the QP's compiled Jᵀ F is checked against)."""
    F = 0.0
    for k, (f, tau) in zip(contacts, unpack_wrenches(wrenches), strict=True):
        R = k.X_WC.rotation().matrix()
        F = F + k.J_W.T @ np.concatenate([R @ tau, R @ f])
    return F


NAMES = ["RF", "LF"]


@pytest.fixture(scope="module")
def setup():
    plant = make_controller_plant()
    posture = initial_posture(Scenario(), plant)
    limits = [(*CONTACTS[n].half_size, 1.0) for n in NAMES]
    # Posture weight 0: the contact tasks alone fix the legs, so they must be met exactly.
    specs = HUMANOID.specs(NAMES)
    kin_qp = WholeBodyQP(plant, specs, BASE_BODY, posture.q, WholeBodyQpConfig(posture_weight=0.0))
    force_qp = WholeBodyQP(plant, specs, BASE_BODY, posture.q, WholeBodyQpConfig(), contact_force_mode=True,
                           contact_limits=limits)
    rng = np.random.default_rng(0)
    v = 0.1 * rng.standard_normal(plant.num_velocities())
    x = np.concatenate([posture.q, v])
    static = np.tile([0.0, 0.0, 377.7, 0.0, 0.0, 0.0], 2)
    return plant, posture, kin_qp, force_qp, x, static, limits


def test_kinematic_mode_meets_contact_tasks_and_base_rows(setup):
    plant, posture, qp, _, x, wrenches, _ = setup
    u = np.random.default_rng(1).standard_normal(12)
    vdot, status = qp.solve(x, u, wrenches)
    assert status == "ok"
    kin = qp._kin
    kin.set_state(x)
    for k, c in enumerate(kin.contacts()):
        achieved = c.J_rel @ vdot + c.bias_rel
        np.testing.assert_allclose(achieved, u[6 * k:6 * k + 6], atol=1e-5 * (1 + np.abs(u).max()))
    M, Cv, tau_g = kin.dynamics()
    F = generalized_contact_forces(kin.contacts(), wrenches)
    residual = (M @ vdot + Cv - tau_g - F)[kin.base_v]
    assert np.abs(residual).max() < 1e-8


def test_contact_force_mode_satisfies_dynamics_and_cones(setup):
    plant, posture, _, qp, x, static, limits = setup
    rng = np.random.default_rng(2)
    a_des = 0.5 * rng.standard_normal(12)
    com_acc = np.array([0.3, -0.1, 0.2])
    # A target that violates the cones (too much tangential force): the QP must not follow it.
    target = static + np.tile([300.0, 0, 0, 0, 0, 0], 2)
    vdot, w, status = qp.solve_contact_force(x, a_des, com_acc, target)
    assert status == "ok"
    kin = qp._kin
    kin.set_state(x)
    M, Cv, tau_g = kin.dynamics()
    F = generalized_contact_forces(kin.contacts(), w)
    residual = (M @ vdot + Cv - tau_g - F)[kin.base_v]
    assert np.abs(residual).max() < 1e-6
    for k, (hx, hy, mu) in enumerate(limits):
        wk = w[6 * k:6 * k + 6]
        assert np.all(contact_wrench_cone(mu, hx, hy) @ wk <= 1e-6)
        assert wk[2] >= 15.0 - 1e-6
        assert abs(wk[0]) <= mu * wk[2] + 1e-6 and abs(wk[1]) <= mu * wk[2] + 1e-6
        assert abs(wk[4]) <= hx * wk[2] + 1e-6 and abs(wk[3]) <= hy * wk[2] + 1e-6


def test_contact_force_mode_tracks_a_feasible_wrench_target(setup):
    plant, posture, _, qp, x, static, _ = setup
    x0 = x.copy()
    x0[plant.num_positions():] = 0.0
    vdot, w, status = qp.solve_contact_force(x0, np.zeros(12), np.zeros(3), static)
    assert status == "ok"
    # At rest with a static target, the wrenches hold the weight and stay near the target.
    assert abs(w[2] + w[8] - 77.0 * 9.81) < 0.02 * 77 * 9.81
    np.testing.assert_allclose(w[[2, 8]], static[[2, 8]], rtol=0.05)
