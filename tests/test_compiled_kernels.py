"""The compiled per-tick kernels (`bfc_drake/math/compiled_kernels.py`) against the numpy they replace.

Each reference below is the numpy formula the kernel took over (written out here, as
it was in the systems), on random inputs; they must agree to round-off. The
relative contact kinematics are also checked against finite differences of the
plant's kinematics in `test_kinematics.py`, and the closed loop's metrics against
the numpy code's in docs/results/performance.md ("Behaviour check").
"""

import subprocess
import sys
import textwrap

import daqp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bfc_drake.bfc.design import blended_error, design_balance_force_controller
from bfc_drake.bfc.model import ReducedContact, ReducedState
from bfc_drake.math import compiled_kernels as ck


@pytest.fixture
def rng():
    """Each test's own generator: the inputs do not depend on which tests ran before."""
    return np.random.default_rng(11)


def _skew(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _rotations(n, rng):
    return Rotation.random(n, random_state=rng).as_matrix()


@pytest.mark.parametrize("n", [2, 4])
def test_relative_contact_kinematics_equals_the_numpy_formulas(n, rng):
    nv = 32
    R_WC, R = _rotations(n, rng), _rotations(1, rng)[0]
    X = np.concatenate([R_WC, rng.normal(size=(n, 3, 1))], axis=2)
    v, J_W, A = rng.normal(size=nv), rng.normal(size=(n, 6, nv)), rng.normal(size=(n, 6))
    J_B, alpha_B, w = rng.normal(size=(3, nv)), rng.normal(size=3), rng.normal(size=3)
    p_com, v_com, a_com = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    J_com = rng.normal(size=(3, nv))
    out = ck.relative_contact_kinematics(X, v, J_W, A, J_B, alpha_B, R, w, p_com, v_com, J_com, a_com)
    # The numpy of kinematics._contacts before the compiled kernels.
    V = np.einsum("kij,j->ki", J_W, v)
    r = X[:, :, 3] - p_com
    rdot, dw = V[:, 3:] - v_com, V[:, :3] - w
    Sw_T = _skew(w).T
    w_x_r = r @ Sw_T
    J_wB = J_B
    Sr = np.stack([np.outer(r[:, 1], J_wB[2]) - np.outer(r[:, 2], J_wB[1]),
                   np.outer(r[:, 2], J_wB[0]) - np.outer(r[:, 0], J_wB[2]),
                   np.outer(r[:, 0], J_wB[1]) - np.outer(r[:, 1], J_wB[0])], axis=1)
    J_rel = np.concatenate([R.T @ (J_W[:, 3:] - J_com + Sr), R.T @ (J_W[:, :3] - J_wB)], axis=1)
    bias = np.concatenate([
        (A[:, 3:] - a_com - r @ _skew(alpha_B).T - 2 * (rdot @ Sw_T) + w_x_r @ Sw_T) @ R,
        (A[:, :3] - alpha_B - dw @ Sw_T) @ R], axis=1)
    p_rel, R_rel, v_rel, w_rel = r @ R, R.T @ R_WC, (rdot - w_x_r) @ R, dw @ R
    flat = np.concatenate([p_rel, R_rel.reshape(n, 9), v_rel, w_rel], axis=1).reshape(-1)
    for got, ref in zip(out, (p_rel, R_rel, v_rel, w_rel, J_rel, bias, flat), strict=True):
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * (1 + np.abs(ref).max()))


def test_generalized_contact_forces_is_the_sum_of_the_jacobian_transposes(rng):
    n, nv = 3, 20
    R_WC = _rotations(n, rng)
    X = np.concatenate([R_WC, rng.normal(size=(n, 3, 1))], axis=2)
    J_W, w = rng.normal(size=(n, 6, nv)), rng.normal(size=6 * n)
    wr = w.reshape(n, 6)
    ref = sum(J_W[k].T @ np.concatenate([R_WC[k] @ wr[k, 3:], R_WC[k] @ wr[k, :3]]) for k in range(n))
    got = ck.generalized_contact_forces(J_W, X, w)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * np.abs(ref).max())


@pytest.mark.parametrize("still", [False, True])
def test_passivity_torques_equal_eq2_with_the_coriolis_matrix(still, rng):
    nv, nu = 12, 6
    L = rng.normal(size=(nv, nv))
    M, Mdot = L @ L.T + nv * np.eye(nv), rng.normal(size=(nv, nv))
    Mdot = Mdot + Mdot.T
    Cv, tau_g, F, a, e = (rng.normal(size=nv) for _ in range(5))
    v = np.zeros(nv) if still else rng.normal(size=nv)
    B = np.zeros((nv, nu))
    B[nv - nu:, :] = np.eye(nu)
    C = 0.5 * Mdot
    if not still:
        r = Cv - 0.5 * Mdot @ v
        C = C + (np.outer(r, v) - np.outer(v, r)) / (v @ v)
    ref = B.T @ (M @ a + Cv - tau_g - F + C @ e + 0.7 * (M @ e))
    got = ck.passivity_torques(np.asfortranarray(M), Cv, tau_g, F, Mdot, v, a, e, 0.7, B)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-11 * np.abs(ref).max())


def test_saturate_and_all_finite():
    u, finite = ck.saturate(np.array([3.0, -5.0, 0.5]), np.array([1.0, 2.0, 1.0]))
    assert finite and np.array_equal(u, [1.0, -2.0, 0.5])
    u, finite = ck.saturate(np.array([3.0, np.nan, 0.5]), np.ones(3))
    assert not finite and np.array_equal(u, np.zeros(3))
    assert ck.all_finite(np.ones((3, 4))) and ck.all_finite(np.ones(5))
    for bad in (np.nan, np.inf, -np.inf):
        a = np.ones((3, 4))
        a[2, 1] = bad
        assert not ck.all_finite(a) and not ck.all_finite(a.reshape(-1))


@pytest.mark.parametrize("four", [False, True])
def test_blended_error_equals_the_reduced_models(four, rng):
    from bfc_drake.systems.balance_force import blended_error_arguments

    foot, hand = (0.115, 0.065), (0.0525, 0.0675)
    panel = Rotation.from_euler("x", 45.0, degrees=True).as_matrix()
    specs = [ReducedContact("RF", [0.02, -0.1, 0.0], np.eye(3), 3e4, 4e3, 400.0, 60.0, half_size=foot),
             ReducedContact("LF", [0.02, 0.1, 0.0], np.eye(3), 25e3, 3e3, 350.0, 60.0, half_size=foot)]
    if four:
        specs += [ReducedContact("RH", [0.45, -0.25, 0.8], np.eye(3), 2e4, 4e3, 180.0, 30.0, half_size=hand,
                                 f_min=30.0),
                  ReducedContact("LH", [0.35, 0.35, 0.9], panel, 1e4, 4e3, 90.0, 30.0, half_size=hand,
                                 f_min=30.0)]
    base = Rotation.from_rotvec([0.1, -0.05, 0.3]).as_matrix()
    g = design_balance_force_controller(77.0, np.diag([8.0, 7.0, 2.0]), [0.0, 0.0, 0.8], base, specs)
    n = len(specs)
    xs = g.x_star
    tilt = Rotation.from_rotvec(0.05 * rng.normal(size=3)).as_matrix()
    x = ReducedState(xs.p_com + 0.01 * rng.normal(size=3), rng.normal(size=3), tilt @ xs.R,
                        rng.normal(size=3),
                        xs.p_c + 0.01 * rng.normal(size=(n, 3)),
                        Rotation.from_rotvec(0.05 * rng.normal(size=(n, 3))).as_matrix() @ xs.R_cb,
                        rng.normal(size=(n, 3)), rng.normal(size=(n, 3)))
    wrenches = g.wrenches_local + 20.0 * rng.normal(size=(n, 6))
    flat = x.as_array()
    got = ck.blended_error(flat[:18], flat[18:], wrenches.reshape(-1), *blended_error_arguments(g))
    ref = blended_error(g, x, wrenches)
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * (1 + np.abs(ref).max()))


def test_whole_body_qp_terms_are_the_stacked_least_squares(rng):
    n, nv = 2, 14
    iv = np.arange(6, nv)
    iq = iv + 1
    J_rel, bias, u = rng.normal(size=(n, 6, nv)), rng.normal(size=(n, 6)), rng.normal(size=6 * n)
    q, v, q_ref = rng.normal(size=nv + 1), rng.normal(size=nv), rng.normal(size=len(iv))
    kp, kd, wc, wp, reg = 25.0, 10.0, 100.0, 1.0, 1e-4
    H, f = ck.whole_body_qp_terms(J_rel, bias, u, q, v, iq, iv, q_ref, kp, kd, wc, wp, reg)
    A = np.vstack([J_rel[:, :, iv].reshape(6 * n, -1), np.eye(len(iv))])
    b = np.concatenate([u - bias.reshape(-1), kp * (q_ref - q[iq]) - kd * v[iv]])
    Wt = np.concatenate([np.full(6 * n, wc), np.full(len(iv), wp)])
    np.testing.assert_allclose(H, A.T @ (Wt[:, None] * A) + reg * np.eye(len(iv)), rtol=1e-13, atol=1e-10)
    np.testing.assert_allclose(f, -A.T @ (Wt * b), rtol=1e-13, atol=1e-10)


@pytest.mark.parametrize("binds", [False, True])
def test_interior_box_qp_is_daqps_solution_or_defers_to_it(binds, rng):
    L = rng.normal(size=(8, 8))
    H, f = L @ L.T + np.eye(8), rng.normal(size=8)
    free = np.linalg.solve(H, -f)
    # The box: twice the free minimizer's largest entry, or half of it (then a bound binds).
    box = np.full(8, (0.5 if binds else 2.0) * np.abs(free).max())
    x, inside = ck.interior_box_qp(H, f, box)
    ref, _, exitflag, _ = daqp.solve(H, f, np.zeros((0, 8)), box, -box)
    assert exitflag >= 1
    if not binds:
        assert inside
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-10 * np.abs(ref).max())
        np.testing.assert_allclose(x, free, rtol=0, atol=1e-12 * np.abs(free).max())
    else:  # a bound binds: DAQP's solution is on it, and the kernel says so
        assert not inside and np.isclose(np.abs(ref).max(), box[0])


def test_base_acceleration_solves_the_unactuated_rows(rng):
    nv = 12
    L = rng.normal(size=(nv, nv))
    M = np.asfortranarray(L @ L.T + nv * np.eye(nv))
    tau_g, F, Cv, qdd = rng.normal(size=nv), rng.normal(size=nv), rng.normal(size=nv), rng.normal(size=nv - 6)
    base, iv = np.arange(6), np.arange(6, nv)
    vdot = ck.base_acceleration(M, tau_g, F, Cv, qdd, base, iv)
    assert np.array_equal(vdot[iv], qdd)
    np.testing.assert_allclose((M @ vdot)[base], (tau_g + F - Cv)[base], rtol=0, atol=1e-11)


def test_sensor_wrenches_are_the_childs_statics(rng):
    n = 3
    R_WC = _rotations(n, rng)
    X = np.concatenate([R_WC, rng.normal(size=(n, 3, 1))], axis=2)
    reactions, mg_W, p = rng.normal(size=(n, 6)), rng.normal(size=(n, 3)), rng.normal(size=(n, 3))
    got = ck.sensor_wrenches(reactions, X, mg_W, p).reshape(n, 6)
    for k in range(n):
        mg_C = R_WC[k].T @ mg_W[k]
        np.testing.assert_allclose(got[k, :3], -reactions[k, 3:] - mg_C, atol=1e-14)
        np.testing.assert_allclose(got[k, 3:], -reactions[k, :3] - np.cross(p[k], mg_C), atol=1e-14)


def test_warm_up_covers_the_closed_loops_argument_types():
    """After `warm_up`, the loops of (a), (b) and a stand compile no new specialization:
    the kernels' loading is all in the build (a fresh process, so other tests' calls
    cannot hide a miss)."""
    script = textwrap.dedent("""
        from pydrake.systems.analysis import Simulator
        from bfc_drake.math import compiled_kernels as ck
        from bfc_drake.loop.diagram import build_diagram
        from bfc_drake.config.loading import load_scenario
        from bfc_drake.loop.diagram import set_initial_state

        def signatures():
            return {k: set(f.signatures) for k, f in vars(ck).items() if hasattr(f, "signatures")}

        ck.warm_up()
        before = signatures()
        for name in ("a_two_feet_push", "b_four_table_push", "stand_two_feet"):
            h = build_diagram(load_scenario(f"scenarios/{name}.yaml"))
            sim = Simulator(h.diagram)
            set_initial_state(h, sim.get_mutable_context())
            sim.Initialize()
            sim.AdvanceTo(0.005)
        after = signatures()
        assert all(before[k] for k in before if not k.startswith("_")), before
        extra = {k: after[k] - before[k] for k in after if after[k] - before[k]}
        print("extra:", extra)
        assert not extra
    """)
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr


def test_interior_box_qp_refuses_a_matrix_that_is_not_positive_definite():
    H = np.diag([1.0, -1.0, 2.0])
    _, inside = ck.interior_box_qp(H, np.ones(3), np.full(3, 1e6))
    assert not inside


@pytest.mark.parametrize("leak", [0.0, 2.0])
def test_integrate_reference_velocity_is_the_leaky_integral_with_the_base_reset(leak, rng):
    a_r, a_dot, v = rng.normal(size=10), rng.normal(size=10), rng.normal(size=10)
    ref = a_r + 1e-3 * a_dot
    if leak:
        ref -= (1.0 - np.exp(-leak * 1e-3)) * (ref - v)
    ref[2:5] = v[2:5]
    got = ck.integrate_reference_velocity(a_r, a_dot, 1e-3, leak, v, 2, 5)
    np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(ck.integrate_reference_velocity(a_r, a_dot, 1e-3, 0.0, v, 0, 0),
                                  a_r + 1e-3 * a_dot)
