"""Relative contact kinematics (docs/modelling_notes.md §4) and the Coriolis matrix (eq. 24, §6).

J_rel and its bias J̇_rel·v are checked against finite differences of the plant's
kinematics; C against C v = bias and the skew property of Ṁ − 2C.
"""

import numpy as np
import pytest

from bfc_drake.plant.kinematics import RobotKinematics
from bfc_drake.robot.humanoid import BASE_BODY, HUMANOID, make_controller_plant, nominal_positions

NAMES = ["RF", "LF", "RH", "LH"]


@pytest.fixture(scope="module")
def kin():
    plant = make_controller_plant()
    return RobotKinematics(plant, HUMANOID.specs(NAMES), BASE_BODY)


def random_state(kin, seed, speed=1.0):
    rng = np.random.default_rng(seed)
    plant = kin.plant
    q = nominal_positions(plant, reaching=("r", "l"))
    base = plant.GetBodyByName("pelvis")
    i = base.floating_positions_start()
    quat = q[i:i + 4] + 0.2 * rng.standard_normal(4)
    q[i:i + 4] = quat / np.linalg.norm(quat)
    joints = np.ones(len(q), bool)
    joints[i:i + 7] = False
    q[joints] += 0.2 * rng.standard_normal(joints.sum())
    v = speed * rng.standard_normal(plant.num_velocities())
    return q, v


def relative_pose(kin, q):
    """(p_rel, R_rel) per contact at positions q."""
    plant, ctx = kin.plant, kin.context
    plant.SetPositions(ctx, q)
    return [(c.p_rel.copy(), c.R_rel.copy()) for c in kin.contacts(with_jacobians=False)]


def integrate(kin, q, v, vdot, h):
    """Second-order exact step q(h) for constant v̇ (quaternion-aware)."""
    plant, ctx = kin.plant, kin.context
    plant.SetPositions(ctx, q)
    # Midpoint integration with small substeps: accurate to O(h³) overall.
    n = 20
    dt = h / n
    qq, vv = q.copy(), v.copy()
    for _ in range(n):
        plant.SetPositions(ctx, qq)
        vm = vv + 0.5 * dt * vdot
        qq = qq + dt * plant.MapVelocityToQDot(ctx, vm)
        i = plant.GetBodyByName("pelvis").floating_positions_start()
        qq[i:i + 4] /= np.linalg.norm(qq[i:i + 4])
        vv = vv + dt * vdot
    return qq


def vee_log(R):
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    aa = RotationMatrix(R).ToAngleAxis()
    assert isinstance(aa, AngleAxis)
    return aa.axis() * aa.angle()


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_relative_jacobian_and_bias_match_finite_differences(kin, seed):
    q, v = random_state(kin, seed)
    rng = np.random.default_rng(100 + seed)
    vdot = rng.standard_normal(kin.nv)
    kin.plant.SetPositionsAndVelocities(kin.context, np.concatenate([q, v]))
    analytic = kin.contacts()
    h = 1e-3
    q_p = integrate(kin, q, v, vdot, h)
    q_m = integrate(kin, q, -v, vdot, h)  # backwards in time: q(−h) with v̇ the same
    poses_0 = relative_pose(kin, q)
    poses_p = relative_pose(kin, q_p)
    poses_m = relative_pose(kin, q_m)
    for k, c in enumerate(analytic):
        # Linear part: second central difference of p_rel is p̈_rel = J_rel v̇ + bias.
        p0, pp, pm = poses_0[k][0], poses_p[k][0], poses_m[k][0]
        acc_fd = (pp - 2 * p0 + pm) / h**2
        acc = c.J_rel[:3] @ vdot + c.bias_rel[:3]
        np.testing.assert_allclose(acc, acc_fd, atol=2e-3 * (1 + np.abs(acc_fd).max()))
        vel_fd = (pp - pm) / (2 * h)
        np.testing.assert_allclose(c.J_rel[:3] @ v, vel_fd, atol=1e-5 * (1 + np.abs(vel_fd).max()))
        # Angular part: ω_rel from the relative rotation; its derivative from ω_rel(t ± h).
        R0, Rp, Rm = poses_0[k][1], poses_p[k][1], poses_m[k][1]
        w_fd = (vee_log(Rp @ R0.T) - vee_log(Rm @ R0.T)) / (2 * h)
        # ω_rel is expressed in the base (CoM) frame: Ṙ_rel = S(ω_rel) R_rel.
        np.testing.assert_allclose(c.J_rel[3:] @ v, w_fd, atol=1e-5 * (1 + np.abs(w_fd).max()))


@pytest.mark.parametrize("seed", [3, 4])
def test_relative_angular_acceleration_matches_finite_differences(kin, seed):
    q, v = random_state(kin, seed)
    vdot = np.random.default_rng(200 + seed).standard_normal(kin.nv)
    h = 1e-4
    out = []
    for sign in (1, -1):
        qh = integrate(kin, q, v, vdot, sign * h) if sign > 0 else integrate(kin, q, -v, vdot, h)
        vh = v + sign * h * vdot
        kin.plant.SetPositionsAndVelocities(kin.context, np.concatenate([qh, vh]))
        out.append([c.w_rel.copy() for c in kin.contacts(with_jacobians=False)])
    kin.plant.SetPositionsAndVelocities(kin.context, np.concatenate([q, v]))
    for k, c in enumerate(kin.contacts()):
        wdot_fd = (out[0][k] - out[1][k]) / (2 * h)
        wdot = c.J_rel[3:] @ vdot + c.bias_rel[3:]
        np.testing.assert_allclose(wdot, wdot_fd, atol=1e-4 * (1 + np.abs(wdot_fd).max()))


def test_relative_kinematics_do_not_depend_on_the_base(kin):
    q, v = random_state(kin, 7)
    kin.plant.SetPositionsAndVelocities(kin.context, np.concatenate([q, v]))
    for c in kin.contacts():
        assert np.abs(c.J_rel[:, kin.base_v]).max() < 1e-10


@pytest.mark.parametrize("seed", [0, 5])
def test_coriolis_matrix_reproduces_bias_and_is_passive(kin, seed):
    q, v = random_state(kin, seed, speed=2.0)
    plant, ctx = kin.plant, kin.context
    plant.SetPositionsAndVelocities(ctx, np.concatenate([q, v]))
    M, Cv, _ = kin.dynamics()
    C = kin.coriolis_matrix(M, Cv)
    np.testing.assert_allclose(C @ v, Cv, atol=1e-9 * (1 + np.abs(Cv).max()))
    # Ṁ by a finite difference independent of the one inside coriolis_matrix.
    eps = 1e-5
    qd = plant.MapVelocityToQDot(ctx, v)
    plant.SetPositions(ctx, q + eps * qd)
    Mp = plant.CalcMassMatrix(ctx)
    plant.SetPositions(ctx, q - eps * qd)
    Mm = plant.CalcMassMatrix(ctx)
    plant.SetPositions(ctx, q)
    N = (Mp - Mm) / (2 * eps) - 2 * C
    assert np.abs(N + N.T).max() < 1e-6 * (1 + np.abs(N).max())
    # And the property the passivity proof uses: xᵀ(Ṁ − 2C)x = 0 for any x.
    x = np.random.default_rng(seed).standard_normal(len(v))
    assert abs(x @ N @ x) < 1e-6 * (1 + np.abs(N).max()) * (x @ x)


def test_biased_positions_rotate_the_base_only():
    # The BFC's reference x* is built from these (the state as the estimator sees it).
    from pydrake.math import RollPitchYaw

    from bfc_drake.systems.sensors import bias_rotation, biased_positions

    plant = make_controller_plant()
    q = nominal_positions(plant)
    ctx = plant.CreateDefaultContext()
    base = plant.GetBodyByName(BASE_BODY)
    plant.SetPositions(ctx, q)
    X = base.EvalPoseInWorld(ctx)
    plant.SetPositions(ctx, biased_positions(plant, q, (0.0, 5.0, 0.0), BASE_BODY))
    Xb = base.EvalPoseInWorld(ctx)
    R_bias = bias_rotation((0.0, 5.0, 0.0))
    np.testing.assert_allclose(Xb.rotation().matrix(), R_bias @ X.rotation().matrix(), atol=1e-12)
    np.testing.assert_allclose(Xb.translation(), X.translation(), atol=1e-12)
    np.testing.assert_allclose(RollPitchYaw(R_bias).vector(), [0, np.radians(5), 0], atol=1e-12)
    joints = np.ones(plant.num_positions(), bool)
    joints[base.floating_positions_start():base.floating_positions_start() + 7] = False
    np.testing.assert_array_equal(biased_positions(plant, q, (0, 5, 0), BASE_BODY)[joints], q[joints])


@pytest.mark.parametrize("seed", [1, 7])
def test_com_terms_and_gravity_from_the_base_rows_equal_drakes(kin, seed):
    """J_com, J̇_com v and τ_g from the floating base's rows of M and C v."""
    from pydrake.multibody.tree import JacobianWrtVariable

    q, v = random_state(kin, seed, speed=2.0)
    plant, ctx, W = kin.plant, kin.context, kin.world
    plant.SetPositionsAndVelocities(ctx, np.concatenate([q, v]))
    J_com, a_com = kin.com_jacobian_bias()
    kV = JacobianWrtVariable.kV
    J_ref = plant.CalcJacobianCenterOfMassTranslationalVelocity(ctx, kV, W, W)
    a_ref = plant.CalcBiasCenterOfMassTranslationalAcceleration(ctx, kV, W, W)
    np.testing.assert_allclose(J_com, J_ref, atol=1e-12 * (1 + np.abs(J_ref).max()))
    np.testing.assert_allclose(a_com, a_ref, atol=1e-10 * (1 + np.abs(a_ref).max()))
    _, _, tau_g = kin.dynamics()
    g_ref = plant.CalcGravityGeneralizedForces(ctx)
    np.testing.assert_allclose(tau_g, g_ref, atol=1e-10 * (1 + np.abs(g_ref).max()))


def test_shared_kinematics_are_memoized_per_state():
    """One instance per plant and contacts; the same state (bit for bit) reuses the
    results, another state recomputes them, and the Coriolis matrix's perturbed
    positions leave the shared context alone."""
    plant = make_controller_plant()
    a = RobotKinematics.shared(plant, HUMANOID.specs(NAMES), BASE_BODY)
    assert RobotKinematics.shared(plant, HUMANOID.specs(NAMES), BASE_BODY) is a
    assert RobotKinematics.shared(plant, HUMANOID.specs(NAMES[:2]), BASE_BODY) is not a
    assert RobotKinematics.shared(make_controller_plant(), HUMANOID.specs(NAMES), BASE_BODY) is not a
    q, v = random_state(a, 3)
    x = np.concatenate([q, v])
    a.set_state(x)
    M, Cv, _ = a.dynamics()
    contacts = a.contacts(with_jacobians=False)
    assert contacts[0].J_rel is not None  # memoized with the Jacobians the QP needs
    C = a.coriolis_matrix(M, Cv)
    a.set_state(x.copy())
    assert a.dynamics()[0] is M and a.contacts() is contacts and a.coriolis_matrix(M, Cv) is C
    np.testing.assert_array_equal(plant.GetPositions(a.context), q)  # Ṁ left it alone
    fresh = RobotKinematics(plant, HUMANOID.specs(NAMES), BASE_BODY)
    plant.SetPositionsAndVelocities(fresh.context, x)
    np.testing.assert_array_equal(fresh.contacts()[2].J_rel, contacts[2].J_rel)
    x2 = x.copy()
    x2[-1] += 1e-3
    a.set_state(x2)
    assert a.dynamics()[0] is not M
    assert not np.array_equal(a.contacts()[0].v_rel, contacts[0].v_rel)
    w = np.arange(6.0 * len(NAMES))
    F = a.generalized_contact_forces(w)
    ref = 0.0
    for k, c in enumerate(a.contacts()):
        R = c.X_WC.rotation().matrix()
        ref = ref + c.J_W.T @ np.concatenate([R @ w[6 * k + 3:6 * k + 6], R @ w[6 * k:6 * k + 3]])
    np.testing.assert_allclose(F, ref, rtol=0, atol=1e-12 * np.abs(ref).max())
    assert a.generalized_contact_forces(w.copy()) is F
    # The estimator's stacked contact states, and the torque layer's C e (eq. 24) without
    # forming C: `passivity_torques` with only C v and C e left (B = I).
    flat = np.concatenate([np.concatenate([c.p_rel, c.R_rel.ravel(), c.v_rel, c.w_rel])
                           for c in a.contacts()])
    np.testing.assert_array_equal(a.contact_states(), flat)
    M2, Cv2, _ = a.dynamics()
    e = np.random.default_rng(4).standard_normal(len(Cv2))
    Ce = a.coriolis_matrix(M2, Cv2) @ e
    from bfc_drake.math.compiled_kernels import passivity_torques

    nv, zero = len(Cv2), np.zeros(len(Cv2))
    v2 = x2[plant.num_positions():]
    Ce_kernel = passivity_torques(M2, Cv2, zero, zero, a.mass_matrix_derivative(), v2, zero, e, 0.0,
                                  np.eye(nv)) - Cv2
    np.testing.assert_allclose(Ce_kernel, Ce, rtol=0, atol=1e-9 * np.abs(Ce).max())


@pytest.mark.parametrize("seed", [0, 4])
def test_base_pose_velocity_and_com_velocity_from_the_state_equal_drakes(kin, seed):
    """R_WB from the floating joint's quaternion (not unit: Drake's 2/‖q‖²
    scaling), ω_WB from its velocities and v_com = J_com v."""
    q, v = random_state(kin, seed, speed=2.0)
    i = kin.plant.GetBodyByName("pelvis").floating_positions_start()
    q[i:i + 4] *= 1.03
    for memoized in (False, True):
        k = RobotKinematics(kin.plant, HUMANOID.specs(NAMES), BASE_BODY)
        plant, ctx = k.plant, k.context
        if memoized:
            k.set_state(np.concatenate([q, v]))
        else:
            plant.SetPositionsAndVelocities(ctx, np.concatenate([q, v]))
        R, w = k.base_pose_velocity()
        np.testing.assert_allclose(R, k.base.EvalPoseInWorld(ctx).rotation().matrix(), rtol=0, atol=1e-15)
        np.testing.assert_allclose(w, k.base.EvalSpatialVelocityInWorld(ctx).rotational(), rtol=0, atol=0)
        p_com, v_com = k.com()
        np.testing.assert_array_equal(p_com, plant.CalcCenterOfMassPositionInWorld(ctx))
        v_ref = plant.CalcCenterOfMassTranslationalVelocityInWorld(ctx)
        np.testing.assert_allclose(v_com, v_ref, rtol=0, atol=1e-13 * (1 + np.abs(v_ref).max()))


def test_the_bases_angular_jacobian_and_bias_are_constant_and_drakes(kin):
    """The floating base's J_ω selects ω_WB and J̇_ω v = 0, so the per-tick
    Drake calls are skipped; here they are compared with Drake's at random states."""
    from pydrake.multibody.tree import JacobianWrtVariable

    J, alpha = kin._constant_base_angular_terms()
    assert J is not None, "the robot's base is a floating joint with ω_WB first"
    plant, ctx, W, kV = kin.plant, kin.context, kin.world, JacobianWrtVariable.kV
    for seed in range(4):
        q, v = random_state(kin, seed, speed=3.0)
        plant.SetPositionsAndVelocities(ctx, np.concatenate([q, v]))
        np.testing.assert_array_equal(
            plant.CalcJacobianSpatialVelocity(ctx, kV, kin.base_frame, np.zeros(3), W, W)[:3], J)
        np.testing.assert_array_equal(
            plant.CalcBiasSpatialAcceleration(ctx, kV, kin.base_frame, np.zeros(3), W, W).rotational(), alpha)
