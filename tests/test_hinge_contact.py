"""The whole-body QP's hinge task and the torque layer's hinge friction limit
(`systems/hinge_contact.py`).

The pivot's Jacobian is checked against finite differences of the point's world position,
its acceleration rows (v̇ from the floating-base rows of eq. 2) against finite differences
of its world velocity along that v̇, the angular rows likewise; the blend, the QP terms'
reweighting and the friction limit against their formulas; the fields by validation.
"""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable

from bfc_drake.config.errors import ScenarioError
from bfc_drake.config.loading import load_scenario
from bfc_drake.math.compiled_kernels import base_acceleration
from bfc_drake.plant.kinematics import RobotKinematics
from bfc_drake.resources import SCENARIOS_DIR
from bfc_drake.robot.humanoid import BASE_BODY, HUMANOID, make_controller_plant
from bfc_drake.systems.hinge_contact import (
    LOAD_FLOOR,
    add_hinge_tasks,
    angular_rows,
    friction_limited_wrenches,
    hinge_blend,
    joint_acceleration_map,
    pivot_point,
    pivot_rows,
)
from tests.test_kinematics import integrate, random_state

NAMES = ["RF", "LF"]
LIMITS = [(0.115, 0.065, 1.0)] * 2
COP = np.array([0.04, 0.063])  # at the inner side edge


@pytest.fixture(scope="module")
def kin():
    return RobotKinematics(make_controller_plant(), HUMANOID.specs(NAMES), BASE_BODY)


def _terms(kin, x, seed):
    kin.set_state(x)
    M, Cv, tau_g = kin.dynamics()
    rng = np.random.default_rng(seed)
    F = kin.generalized_contact_forces(np.tile([5.0, -3.0, 350.0, 1.0, -2.0, 0.3], len(NAMES))
                                       + rng.standard_normal(6 * len(NAMES)))
    base = np.arange(kin.base_v.start, kin.base_v.stop)
    return M, Cv, tau_g, F, base, kin.joint_v


def _step(kin, q, v, vdot, h):
    """(q, v) a time h along constant v̇ (h < 0: backward)."""
    qh = integrate(kin, q, v, vdot, h) if h > 0 else integrate(kin, q, -v, vdot, -h)
    return qh, v + h * vdot


def test_the_joint_map_is_the_base_rows_of_eq_2(kin):
    q, v = random_state(kin, 3)
    M, Cv, tau_g, F, base, iv = _terms(kin, np.concatenate([q, v]), 3)
    E, e = joint_acceleration_map(M, tau_g, F, Cv, base, iv)
    qdd = np.random.default_rng(4).standard_normal(len(iv))
    np.testing.assert_allclose(E @ qdd + e, base_acceleration(M, tau_g, F, Cv, qdd, base, iv), atol=1e-9)


@pytest.mark.parametrize("k", [0, 1])
def test_the_pivot_jacobian_matches_finite_differences_of_its_position(kin, k):
    """(p_P(q ⊕ h v) − p_P(q ⊕ −h v)) / 2h = J_P v, P the sole's point at the CoP."""
    q, v = random_state(kin, 21 + k, speed=0.5)
    M, Cv, tau_g, F, base, iv = _terms(kin, np.concatenate([q, v]), 21 + k)
    E, e = joint_acceleration_map(M, tau_g, F, Cv, base, iv)
    _, _, J_P = pivot_rows(kin, k, COP, E, e)
    plant, ctx, frame = kin.plant, kin.context, kin.frames[k]

    def position(h):
        plant.SetPositions(ctx, _step(kin, q, v, np.zeros_like(v), h)[0])
        return frame.CalcPoseInWorld(ctx).multiply(pivot_point(COP))

    h = 1e-5
    fd = (position(h) - position(-h)) / (2 * h)
    kin.set_state(np.concatenate([q, v]))
    np.testing.assert_allclose(J_P @ v, fd, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("k", [0, 1])
def test_the_pivot_and_angular_rows_match_finite_differences(kin, k):
    """(V(t + h) − V(t − h)) / 2h along v̇ = E q̈ + e equals A q̈ + c, for the pivot's
    velocity J_P v and the sole's angular velocity."""
    q, v = random_state(kin, 11 + k, speed=0.5)
    x = np.concatenate([q, v])
    M, Cv, tau_g, F, base, iv = _terms(kin, x, 11 + k)
    E, e = joint_acceleration_map(M, tau_g, F, Cv, base, iv)
    qdd = np.random.default_rng(5 + k).standard_normal(len(iv))
    vdot = E @ qdd + e
    kin.set_state(x)
    A_p, c_p, _ = pivot_rows(kin, k, COP, E, e)
    A_w, c_w, _ = angular_rows(kin, k, E, e)
    predicted = np.concatenate([A_p @ qdd + c_p, A_w @ qdd + c_w])
    plant, ctx, W, kV = kin.plant, kin.context, kin.world, JacobianWrtVariable.kV

    def velocity(h):
        qh, vh = _step(kin, q, v, vdot, h)
        plant.SetPositions(ctx, qh)
        plant.SetVelocities(ctx, vh)
        J_P = plant.CalcJacobianTranslationalVelocity(ctx, kV, kin.frames[k], pivot_point(COP), W, W)
        J_w = plant.CalcJacobianSpatialVelocity(ctx, kV, kin.frames[k], np.zeros(3), W, W)[:3]
        return np.concatenate([J_P @ vh, J_w @ vh])

    h = 1e-4
    fd = (velocity(h) - velocity(-h)) / (2 * h)
    kin.set_state(x)
    np.testing.assert_allclose(predicted, fd, rtol=1e-4, atol=1e-4 * (1 + np.abs(fd).max()))


def _wrench(fz, cop, ft=(0.0, 0.0)):
    """A local wrench (f, τ) with normal force fz and CoP `cop`."""
    return np.array([ft[0], ft[1], fz, cop[1] * fz, -cop[0] * fz, 0.0])


def test_the_blend_is_the_product_of_its_load_edge_and_floor_factors():
    args = (LIMITS[:1], 40.0, 15.0, 0.6, 0.85)
    cases = [  # (f_z, CoP, r)
        (10.0, (0.0, 0.063), 1.0),          # light, at the side edge
        (27.5, (0.0, 0.063), 0.5),          # half way between the loads
        (40.0, (0.0, 0.063), 0.0),          # loaded
        (10.0, (0.0, 0.0), 0.0),            # light, CoP at the centre
        (10.0, (0.0, 0.725 * 0.065), 0.5),  # half way between the edge ratios
        (10.0, (0.115, 0.0), 1.0),          # at the toe edge
        (1.5 * LOAD_FLOOR, (0.0, 0.063), 0.5),  # the CoP's load floor
        (LOAD_FLOOR, (0.0, 0.063), 0.0),
        (0.0, (0.0, 0.063), 0.0),           # no contact
    ]
    for fz, cop, r in cases:
        got, c, _ = hinge_blend(_wrench(fz, cop), *args)
        np.testing.assert_allclose(got, [r], atol=1e-12, err_msg=f"f_z {fz}, CoP {cop}")
        if fz > 0.0:
            np.testing.assert_allclose(c[0], cop, atol=1e-12)


def test_the_edge_axis_is_the_sole_x_at_a_side_edge_and_y_at_the_toe():
    w = np.concatenate([_wrench(10.0, (0.02, -0.064)), _wrench(10.0, (0.114, 0.01))])
    _, _, axis = hinge_blend(w, LIMITS, 40.0, 15.0, 0.6, 0.85)
    assert list(axis) == [0, 1]


def test_the_hinge_terms_move_the_weight_from_the_relative_task_to_the_hinge(kin):
    """½ξᵀHξ + fᵀξ changes by w r (½‖A_h ξ − b_h‖² − ½‖A_rel ξ − b_rel‖²) up to a constant;
    r = 0 leaves the terms unchanged."""
    q, v = random_state(kin, 31, speed=0.5)
    x = np.concatenate([q, v])
    M, Cv, tau_g, F, base, iv = _terms(kin, x, 31)
    E, e = joint_acceleration_map(M, tau_g, F, Cv, base, iv)
    kin.set_state(x)
    J_rel, bias = kin.relative_jacobians()
    rng = np.random.default_rng(32)
    u = rng.standard_normal(6 * len(NAMES))
    H0 = np.eye(len(iv))
    f0 = rng.standard_normal(len(iv))
    cops = np.array([COP, COP])
    axes = np.array([0, 0])
    weight, d, r = 1e3, 20.0, 0.7
    H, f = add_hinge_tasks(H0, f0, kin, J_rel, bias, u, v, [0.0, 0.0], cops, axes, d, 0.0, weight, E, e, iv)
    np.testing.assert_array_equal(H, H0)
    np.testing.assert_array_equal(f, f0)
    H, f = add_hinge_tasks(H0, f0, kin, J_rel, bias, u, v, [r, 0.0], cops, axes, d, 0.0, weight, E, e, iv)
    A_p, c_p, J_p = pivot_rows(kin, 0, COP, E, e)
    A_w, c_w, J_w = angular_rows(kin, 0, E, e)
    R = kin.contacts()[0].X_WC.rotation().matrix()
    n, edge = R[:, 2], R[:, 0]
    rows = [A_p, (n @ A_w)[None], (np.cross(n, edge) @ A_w)[None]]
    targets = [-d * (J_p @ v) - c_p, [-d * n @ (J_w @ v) - n @ c_w],
               [-d * np.cross(n, edge) @ (J_w @ v) - np.cross(n, edge) @ c_w]]
    A_h, b_h = np.vstack(rows), np.concatenate(targets)
    A_rel, b_rel = J_rel[0][:, iv], u[:6] - bias[0]

    def change(xi):
        new = 0.5 * xi @ H @ xi + f @ xi
        old = 0.5 * xi @ H0 @ xi + f0 @ xi
        tasks = 0.5 * weight * r * (np.sum((A_h @ xi - b_h) ** 2) - np.sum((A_rel @ xi - b_rel) ** 2))
        return new - old - tasks

    xi1, xi2 = rng.standard_normal((2, len(iv)))
    assert change(xi1) == pytest.approx(change(xi2), rel=1e-9, abs=1e-6 * weight)


def test_the_friction_limit_scales_a_hinge_contacts_tangential_force():
    measured = np.concatenate([_wrench(10.0, COP), _wrench(300.0, (0.0, 0.0))])
    command = np.concatenate([_wrench(12.0, COP, (-6.0, 8.0)), _wrench(300.0, (0.0, 0.0), (40.0, 0.0))])
    full = friction_limited_wrenches(command, measured, [1.0, 1.0], 0.5)
    np.testing.assert_allclose(full[:2], [-3.0, 4.0])  # ‖f_t‖ = 0.5 · 10 N
    np.testing.assert_array_equal(full[2:], command[2:])  # f_z, τ and the cone's inside untouched
    half = friction_limited_wrenches(command, measured, [0.5, 0.0], 0.5)
    np.testing.assert_allclose(half[:2], [-4.5, 6.0])
    np.testing.assert_array_equal(friction_limited_wrenches(command, measured, [0.0, 0.0], 0.5), command)


@pytest.mark.parametrize("override, field", [
    ("qp.hinge_load_high=-1.0", "qp.hinge_load_high"),
    ("qp.hinge_load_high=10.0", "qp.hinge_load_low"),
    ("qp.hinge_edge_low=0.9", "qp.hinge_edge_high"),
    ("qp.hinge_damping=-1.0", "qp.hinge_damping"),
    ("torque.hinge_friction=0.5", "torque.hinge_friction"),
    ("torque.hinge_friction=-0.5", "torque.hinge_friction"),
])
def test_bad_hinge_fields_are_refused_naming_the_field(override, field):
    with pytest.raises(ScenarioError, match=rf"field '{field}'"):
        load_scenario(SCENARIOS_DIR / "a_two_feet_push.yaml", [override])
