"""The regulator's per-tick distribution (`bfc.internal_forces.InternalDistribution`).

Its QP rows are built once: `solve` must give exactly (bit for bit) what the loop-built QP
of `least_internal_distribution` gives. Its closed form, (I − P) F_m + P F_a where no limit
binds, must be DAQP's solution to 1e-9 on random feasible cases, and must not be used
where an inequality binds (then DAQP runs, and the regulator's output is DAQP's).
"""

import daqp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bfc_drake.bfc.internal_forces import (
    INTERNAL_WRENCH_LENGTH,
    InternalDistribution,
    InternalForceConfig,
    friction_facets,
    grasp_matrix,
    internal_projector,
    least_internal_distribution,
)
from bfc_drake.math.wrenches import contact_wrench_cone
from bfc_drake.robot.humanoid import HUMANOID
from bfc_drake.systems.internal_force_regulator import InternalForceRegulator


def _loop_built_distribution(wrenches, positions, rotations, limits, min_normal_force, anchor=None,
                             length=INTERNAL_WRENCH_LENGTH):
    """The distribution's QP as it was built at every tick before `InternalDistribution`:
    the reference its rows must reproduce bit for bit."""
    F_m = np.asarray(wrenches, float).reshape(-1)
    n = len(positions)
    s = np.tile(np.r_[np.ones(3), np.full(3, 1.0 / length)], n)
    G = grasp_matrix(positions, rotations, reference=np.zeros(3))
    rows, upper, lower = [G / s], [G @ F_m], [G @ F_m]
    f_min = np.broadcast_to(np.asarray(min_normal_force, float), (n,))
    for i, (mu, hx, hy) in enumerate(limits):
        C = np.vstack([friction_facets(mu), contact_wrench_cone(mu, hx, hy)[4:]])
        C = C / np.linalg.norm(C, axis=1, keepdims=True)
        block = np.zeros((C.shape[0] + 1, 6 * n))
        block[:C.shape[0], 6 * i:6 * i + 6] = C
        block[C.shape[0], 6 * i + 2] = 1.0
        rows.append(block / s)
        upper.append(np.r_[np.zeros(C.shape[0]), 1e30])
        lower.append(np.r_[np.full(C.shape[0], -1e30), f_min[i]])
    A = np.vstack(rows)
    sense = np.zeros(A.shape[0], dtype=np.int32)
    sense[:6] = 5
    f = np.zeros(6 * n) if anchor is None else -(s * np.asarray(anchor, float).reshape(-1))
    x, _, exitflag, _ = daqp.solve(np.eye(6 * n), f, A, np.concatenate(upper), np.concatenate(lower), sense)
    if exitflag != 1 or x is None or not np.all(np.isfinite(x)):
        return None
    return np.asarray(x) / s


def _case(rng, n, squeeze=20.0):
    """n contacts around the CoM (feet and hands, slightly tilted), limits, and measured
    wrenches that carry 750 N of weight, a net push and some internal squeeze."""
    positions = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n),
                                 rng.uniform(-0.8, 0.2, n)])
    rotations = Rotation.from_rotvec(rng.normal(0.0, 0.1, (n, 3))).as_matrix()
    limits = [(rng.uniform(0.4, 0.8), rng.uniform(0.04, 0.1), rng.uniform(0.03, 0.05)) for _ in range(n)]
    F = np.zeros((n, 6))
    F[:, 2] = 750.0 / n + rng.normal(0.0, 10.0, n)
    F[:, :2] = rng.normal(0.0, 10.0, (n, 2))
    F[:, 3:] = rng.normal(0.0, 1.0, (n, 3))
    W = F.reshape(-1)
    P = internal_projector(positions, rotations)
    W = W + P @ rng.normal(0.0, squeeze, 6 * n)  # an internal squeeze on top
    return positions, rotations, limits, W


@pytest.mark.parametrize("n", [1, 2, 3, 4])
def test_solve_is_the_loop_built_qp_bit_for_bit(n):
    rng = np.random.default_rng(n)
    hits = 0
    for k in range(40):
        p, R, limits, W = _case(rng, n, squeeze=20.0 if k % 2 else 200.0)
        anchor = None if k % 3 == 0 else W + rng.normal(0.0, 20.0, W.size)
        f_min = 15.0 if k % 4 else rng.uniform(5.0, 20.0, n)
        dist = InternalDistribution(limits)
        ref = _loop_built_distribution(W, p, R, limits, f_min, anchor)
        got = dist.solve(W, p, R, f_min, anchor)
        also = least_internal_distribution(W, p, R, limits, f_min, anchor=anchor)
        if ref is None:
            assert got is None and also is None
            continue
        hits += 1
        assert np.array_equal(got, ref) and np.array_equal(also, ref)
    assert hits > 10


@pytest.mark.parametrize("n", [2, 3, 4])
def test_projector_is_internal_projectors(n):
    rng = np.random.default_rng(10 + n)
    for _ in range(20):
        p, R, limits, _ = _case(rng, n)
        dist = InternalDistribution(limits)
        G = dist.grasp(p, R)
        np.testing.assert_array_equal(G, grasp_matrix(p, R, reference=np.zeros(3)))
        P = dist.projector(G)
        np.testing.assert_allclose(P, internal_projector(p, R), atol=1e-12)
        np.testing.assert_allclose(P @ P, P, atol=1e-12)
        np.testing.assert_allclose(G @ P, 0.0, atol=1e-10)


@pytest.mark.parametrize("n", [2, 3, 4])
def test_the_closed_form_is_daqps_solution_where_no_limit_binds(n):
    """Random feasible cases (a light squeeze, wide limits): the unconstrained split meets
    every limit, and it is DAQP's solution to 1e-9, with and without an anchor."""
    rng = np.random.default_rng(20 + n)
    checked = 0
    for k in range(60):
        p, R, limits, W = _case(rng, n, squeeze=5.0)
        limits = [(0.9, 0.1, 0.06)] * n
        anchor = None if k % 2 else W + internal_projector(p, R) @ rng.normal(0.0, 5.0, W.size)
        dist = InternalDistribution(limits)
        P = dist.projector(dist.grasp(p, R))
        F_u = dist.unconstrained(W, P, anchor)
        if not dist.satisfies_limits(F_u, 15.0):
            continue
        checked += 1
        F_qp = least_internal_distribution(W, p, R, limits, 15.0, anchor=anchor)
        np.testing.assert_allclose(F_u, F_qp, atol=1e-9)
    assert checked >= 20


def test_a_binding_limit_goes_to_daqp():
    """A net yaw and sideways force the least-internal split cannot carry within the
    friction pyramid: the closed form violates a limit, so it is not used, and the
    regulator's output is DAQP's distribution (to rounding in P)."""
    feet = np.array([[0.0, -0.1, -0.78], [0.0, 0.1, -0.78]])
    flat = np.array([np.eye(3), np.eye(3)])
    config = InternalForceConfig(mode="regulated")
    reg = InternalForceRegulator(HUMANOID.specs(["RF", "LF"]), {"RF": 1.0, "LF": 1.0}, 1e-3, config)
    F_m = np.zeros(12)
    F_m[2], F_m[8] = 500.0, 255.4
    F_m[0] = 450.0  # 450 N sideways on 755 N: the even split exceeds the lighter foot's pyramid
    dist = reg._distribution
    P = dist.projector(dist.grasp(feet, flat))
    F_u = dist.unconstrained(F_m, P)
    assert not dist.satisfies_limits(F_u, config.min_normal_force)
    F, error, P_out, infeasible = reg._target_and_status(F_m, feet, flat)
    assert not infeasible
    F_qp = least_internal_distribution(F_m, feet, flat, reg._limits, config.min_normal_force)
    P_ref = internal_projector(feet, flat)
    np.testing.assert_allclose(F, F_m + P_ref @ (F_qp - F_m), atol=1e-9)
    np.testing.assert_allclose(P_out, P_ref, atol=1e-12)
    assert not np.allclose(F, F_u, atol=1e-3)  # the limit moved the split


def test_the_moving_anchors_subsets_are_the_distribution_of_those_contacts():
    """A moving anchor that unloads a contact below f_min: the distribution of the loaded
    contacts (their floors min(f_min, ½ f_z of the anchor)), the others passed through."""
    feet = np.array([[0.0, -0.1, -0.78], [0.0, 0.1, -0.78], [0.3, 0.0, -0.2]])
    rot = np.array([np.eye(3)] * 3)
    config = InternalForceConfig(mode="regulated")
    reg = InternalForceRegulator(HUMANOID.specs(["RF", "LF", "RH"]), {"RF": 1.0, "LF": 1.0, "RH": 0.8}, 1e-3,
                                 config, moving_anchor=True)
    F_m = np.zeros(18)
    F_m[2], F_m[8], F_m[14] = 380.0, 370.0, 6.0
    anchor = F_m.copy()
    anchor[14] = 8.0  # the hand's anchor below f_min (15 N): its floor 4 N, the feet's 15 N
    F, error, P, infeasible = reg._target_and_status(F_m, feet, rot, anchor)
    assert not infeasible
    F_d = least_internal_distribution(F_m, feet, rot, reg._limits, [15.0, 15.0, 4.0], anchor=anchor)
    P_ref = internal_projector(feet, rot)
    np.testing.assert_allclose(F, F_m + P_ref @ (F_d - F_m), atol=1e-9)
    anchor[14] = 0.0  # a hand the anchor does not load: out of the distribution, passed through
    F, error, P, _ = reg._target_and_status(F_m, feet, rot, anchor)
    np.testing.assert_array_equal(F[12:], F_m[12:])
    np.testing.assert_array_equal(error[12:], 0.0)
    keep = np.r_[0:12]
    F_d = least_internal_distribution(F_m[keep], feet[:2], rot[:2], reg._limits[:2], 15.0,
                                      anchor=anchor[keep])
    P2 = internal_projector(feet[:2], rot[:2])
    np.testing.assert_allclose(F[keep], F_m[keep] + P2 @ (F_d - F_m[keep]), atol=1e-9)


def _light_foot_on_its_edge():
    """Scenario (a) pushed 320 N sideways (regulated with a 2 cm CoP margin, t = 0.662 s): the
    right foot carries 7.6 N with its CoP at the sole's inner edge; no split of the measured
    net wrench fits the limits (the 45 mm CoP region, f_z ≥ 15 N)."""
    feet = np.array([[0.02, -0.1, -0.78], [0.02, 0.1, -0.78]])
    flat = np.array([np.eye(3), np.eye(3)])
    F_m = np.array([8.9, -3.2, 7.6, 0.5, 0.2, -0.8, -11.9, -135.8, 669.1, 28.7, -1.2, 1.5])
    return feet, flat, F_m


@pytest.mark.parametrize("fallback", ["least_internal", "nearest_measured"])
def test_the_infeasible_fallbacks(fallback):
    """`least_internal`: (I − P) F_m, which steps the light foot's command to ~100 N;
    `nearest_measured`: the net wrench kept, f_z ≥ f_min, and otherwise F_m: the light foot's
    normal force raised to the floor by the least internal change, its tangential forces as
    measured, and a contact loaded above the floor unchanged but for that transfer. (With the
    hard limits the fallbacks are for: the default soft limits fall back only where the floors
    do not fit.)"""
    feet, flat, F_m = _light_foot_on_its_edge()
    config = InternalForceConfig(mode="regulated", infeasible_fallback=fallback, soft_limits=0.0,
                                 cop_margin=0.02)
    reg = InternalForceRegulator(HUMANOID.specs(["RF", "LF"]), {"RF": 1.0, "LF": 1.0}, 1e-3, config)
    F, error, P, infeasible = reg._target_and_status(F_m, feet, flat)
    assert infeasible
    G = grasp_matrix(feet, flat, reference=np.zeros(3))
    np.testing.assert_allclose(G @ F, G @ F_m, atol=1e-8)
    if fallback == "least_internal":
        np.testing.assert_allclose(F, F_m - P @ F_m, atol=1e-9)
        assert F[2] > 90.0  # the step: the least-norm share of the net normal force
        return
    np.testing.assert_allclose(F[2], config.min_normal_force, atol=1e-6)
    assert abs(F[2] - F_m[2]) < 10.0
    np.testing.assert_allclose(F[[0, 1]], F_m[[0, 1]], atol=1e-6)
    # The least change in the scaled metric that meets the floor with the net wrench held.
    s = np.tile(np.r_[np.ones(3), np.full(3, 1.0 / INTERNAL_WRENCH_LENGTH)], 2)
    A = np.vstack([G / s, np.eye(12)[2]])
    b = np.r_[G @ F_m, config.min_normal_force]
    x = s * F_m + np.linalg.lstsq(A, b - A @ (s * F_m), rcond=None)[0]
    np.testing.assert_allclose(F, x / s, atol=1e-6)
