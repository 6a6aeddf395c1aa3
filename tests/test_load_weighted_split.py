"""Tests of bfc_drake.bfc.load_weighted_split: the least-norm split whose tangential weights
follow the contacts' loads (its limit where every contact is loaded, its smoothness, its
friction margin against the min_friction LP's floor)."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from split_stances import random_tilted_contact

from bfc_drake.bfc.equilibrium import distribute_wrenches
from bfc_drake.bfc.errors import InfeasibleWrenchError
from bfc_drake.bfc.friction_split import SplitContact, min_friction_utilization
from bfc_drake.bfc.load_weighted_split import (
    LoadWeighting,
    load_scale,
    load_scheduled_input_weights,
    load_weighted_wrenches,
)

MASS = 77.0
GRAVITY = np.array([0.0, 0.0, -9.81])
SOLE = (0.115, 0.065)
D_WEIGHTS = (1e4, 1e4, 1.0, 1e4, 1e4, 1e4)  # scenario (d)'s split_weights
TOL = 1e-8  # N: a constraint at the solution (DAQP's primal tolerance is 1e-9 here)


def feet(mu=1.0):
    """Scenario (a)'s two feet, flat, 0.2 m apart."""
    return [SplitContact(np.array([0.02, y, 0.0]), np.eye(3), mu, SOLE, mu * min(SOLE)) for y in (-0.1, 0.1)]


def ratio(w, mu):
    return np.hypot(w[:, 0], w[:, 1]) / (mu * w[:, 2])


def test_load_scale_is_one_above_the_threshold_and_twice_differentiable_at_it():
    f_thr, f_floor = 200.0, 20.0
    assert np.array_equal(load_scale([200.0, 250.0, 1e4], f_thr, f_floor), np.ones(3))
    assert np.array_equal(load_scale([10.0, 50.0], 0.0, f_floor), np.ones(2))  # off
    s = load_scale(np.array([1.0, 50.0, 100.0, 199.0]), f_thr, f_floor)
    assert np.all(np.diff(s) < 0) and np.all(s > 1.0)
    # (f_thr / f)² where the floor and the threshold are far (f = 50: r³ = 0.42).
    assert load_scale([1.0], 1e4, 1.0)[0] == pytest.approx(0.5 * 1e8, rel=1e-3)
    # C²: one-sided first and second differences at f_thr agree (both zero).
    h = 1e-3
    left = load_scale(f_thr - np.array([0.0, h, 2 * h]), f_thr, f_floor)
    right = load_scale(f_thr + np.array([0.0, h, 2 * h]), f_thr, f_floor)
    assert abs(left[0] - left[1]) / h < 1e-9 and abs(right[1] - right[0]) / h == 0.0
    assert abs(left[0] - 2 * left[1] + left[2]) / h ** 2 < 1e-5


def test_every_contact_above_the_threshold_is_the_least_norm_split_bit_for_bit():
    """Scenario (a)'s stance at rest (each foot carries the mean load) and a lean that keeps
    both above the threshold: the split is distribute_wrenches', to the last bit."""
    contacts = feet()
    for com, acc in (([0.02, 0.0, 0.78], [0.0, 0.0, 0.0]), ([0.05, 0.02, 0.78], [0.3, -0.2, 0.0])):
        g = GRAVITY - np.array(acc)
        least = distribute_wrenches(MASS, com, contacts, D_WEIGHTS, g)
        for weighting in (LoadWeighting(), LoadWeighting(threshold=0.6)):
            assert np.array_equal(load_weighted_wrenches(MASS, com, contacts, weighting, D_WEIGHTS, g), least)


def test_a_light_foot_is_asked_less_tangential_force():
    """Scenario (d)'s return's onset: the CoM 80 % toward the left foot accelerating right;
    least norm gives the 49 N right foot the same lateral force as the 706 N left one."""
    contacts = feet()
    com, g = np.array([0.02, 0.064, 0.78]), GRAVITY - np.array([0.0, -0.3, 0.0])
    least = distribute_wrenches(MASS, com, contacts, D_WEIGHTS, g)
    weighted = load_weighted_wrenches(MASS, com, contacts, LoadWeighting(threshold=0.6), D_WEIGHTS, g)
    assert least[0, 2] < 0.1 * least[1, 2]
    assert least[0, 1] == pytest.approx(least[1, 1], rel=1e-6)  # the same share
    assert ratio(weighted, 1.0)[0] < 0.25 * ratio(least, 1.0)[0]
    # The same net wrench: the force and the moment about the CoM.
    for w in (least, weighted):
        f = w[:, :3].sum(0)
        assert np.allclose(f, -MASS * g, atol=1e-6)
    assert np.allclose(np.cross(np.stack([c.position for c in contacts]) - com, weighted[:, :3]).sum(0)
                       + weighted[:, 3:].sum(0), 0.0, atol=1e-6)


def test_the_split_is_continuous_along_a_path_that_unloads_a_foot():
    """The CoM from the middle to 95 % toward the left foot with a lateral acceleration: the
    split's step between samples halves when the sampling step halves (Lipschitz, no jump),
    while the right foot goes from 377 N to about 20 N."""
    contacts = feet()
    weighting = LoadWeighting(threshold=0.6, friction_margin=0.5)

    def splits(k):
        s = np.linspace(0.0, 1.0, k)
        return np.stack([load_weighted_wrenches(
            MASS, [0.02, 0.095 * si, 0.78], contacts, weighting, D_WEIGHTS,
            GRAVITY - np.array([0.0, -0.25 * np.sin(np.pi * si), 0.0])) for si in s])

    coarse, fine = splits(201), splits(401)
    assert coarse[-1, 0, 2] < 40.0 < 370.0 < coarse[0, 0, 2]
    step_coarse = np.abs(np.diff(coarse, axis=0)).max()
    step_fine = np.abs(np.diff(fine, axis=0)).max()
    assert step_fine < 0.6 * step_coarse
    assert step_coarse < 10.0  # N or N·m, over 0.5 mm of the CoM


def random_stance(rng):
    """2–4 contacts tilted up to 35° from vertical (a support a hand or a foot could have),
    random μ and sizes, and a net wrench made by a split inside the limits."""
    n = int(rng.integers(2, 5))
    contacts, F0 = [], []
    for _ in range(n):
        position, R, mu, half = random_tilted_contact(rng)
        contacts.append(SplitContact(position, R, mu, half, mu * min(half)))
        fz = rng.uniform(5.0, 300.0)
        ft, a = rng.uniform(0, 0.9) * mu * fz * np.cos(np.pi / 8), rng.uniform(0, 2 * np.pi)
        F0.append([ft * np.cos(a), ft * np.sin(a), fz, rng.uniform(-0.9, 0.9) * half[1] * fz,
                   rng.uniform(-0.9, 0.9) * half[0] * fz, rng.uniform(-0.9, 0.9) * mu * min(half) * fz])
    reference = rng.uniform([-0.2, -0.2, 0.7], [0.2, 0.2, 1.0])
    F0 = np.array(F0)
    net = np.zeros(6)
    for c, w in zip(contacts, F0, strict=True):
        f = c.rotation @ w[:3]
        net[:3] += f
        net[3:] += np.cross(c.position - reference, f) + c.rotation @ w[3:]
    return contacts, net, reference


@pytest.mark.parametrize("margin", [0.3, 0.5])
def test_the_margin_holds_wherever_the_lp_says_a_split_with_it_exists(margin):
    """40 seeded random stances: where the min_friction LP's floor u* (the same limits, the
    same inscribed pyramid) is at most 1 − margin, every contact of the split is inside its
    cone shrunk by the margin; elsewhere the split is still inside the limits. Both kinds
    occur."""
    rng = np.random.default_rng(20240)
    weighting = LoadWeighting(threshold=0.6, friction_margin=margin)
    kinds = set()
    for _ in range(40):
        contacts, net, reference = random_stance(rng)
        # distribute_wrenches splits m(−g) − applied: with m = 1, g = 0 and applied = −net, net.
        try:
            split = load_weighted_wrenches(1.0, reference, contacts, weighting, None, np.zeros(3), -net)
        except InfeasibleWrenchError:
            continue
        u_star = min_friction_utilization(contacts, net, reference)
        mu = np.array([c.mu for c in contacts])
        f_t, f_z = np.hypot(split[:, 0], split[:, 1]), split[:, 2]
        if u_star <= 1.0 - margin - 1e-6:
            kinds.add("margin exists")
            assert np.all(f_t <= (1.0 - margin) * mu * f_z + TOL), (u_star, f_t / (mu * f_z))
        else:
            kinds.add("no margin")  # the square pyramid |f_x|, |f_y| ≤ μ f_z
            assert np.all(np.abs(split[:, :2]) <= (mu * f_z)[:, None] + TOL)
    assert kinds == {"margin exists", "no margin"}


def test_problems_name_each_field_out_of_range():
    assert LoadWeighting().problems() == []
    assert not LoadWeighting().active and LoadWeighting(threshold=0.5).active
    bad = LoadWeighting(threshold=1.0, floor=0.0, friction_margin=-0.1, facets=2, input_power=9.0)
    assert [name for name, _ in bad.problems()] == ["threshold", "floor", "friction_margin", "facets",
                                                    "input_power"]
    assert [name for name, _ in LoadWeighting(input_power=2.0).problems()] == ["input_power"]


# --------------------------------------------------------------------------- the LQR's inputs

def test_input_weights_grow_on_a_light_contacts_tangential_rows_only():
    P = np.diag(np.arange(1.0, 13.0))
    loads = np.array([[0, 0, 40.0, 0, 0, 0], [0, 0, 700.0, 0, 0, 0]])
    tilt = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    rotations = np.stack([tilt, np.eye(3)])
    w = LoadWeighting(threshold=0.9, input_power=2.0)
    out = load_scheduled_input_weights(P, loads, rotations, np.eye(3), w)
    s = load_scale([40.0], 0.9 * 370.0, 0.05 * 370.0)[0] ** 2
    # The light contact's linear block: S^½ P S^½ in its own frame, S = diag(s, s, 1).
    R = tilt
    root = R @ np.diag([np.sqrt(s), np.sqrt(s), 1.0]) @ R.T
    np.testing.assert_allclose(out[:3, :3], root @ P[:3, :3] @ root, rtol=1e-12)
    assert np.allclose(out, out.T) and np.all(np.linalg.eigvalsh(out) > 0)
    np.testing.assert_array_equal(out[3:, 3:], P[3:, 3:])  # its torques, the loaded contact
    # In the contact's frame the normal row keeps its weight.
    local = R.T @ out[:3, :3] @ R
    assert local[2, 2] == pytest.approx((R.T @ P[:3, :3] @ R)[2, 2], rel=1e-12)
    # Nothing to do: no input power, no threshold, or every contact loaded.
    even = np.array([[0, 0, 370.0, 0, 0, 0]] * 2)
    for weighting, L in ((LoadWeighting(threshold=0.9), loads), (None, loads),
                         (LoadWeighting(threshold=0.5, input_power=2.0), even)):
        assert load_scheduled_input_weights(P, L, rotations, np.eye(3), weighting) is P


# --------------------------------------------------------------------------- the regulator's split

def test_weighted_projector_keeps_the_net_wrench_and_moves_tangential_force_off_a_heavy_weight():
    from bfc_drake.bfc.internal_forces import InternalDistribution

    feet_xy = [(0.02, -0.1), (0.02, 0.1)]
    positions = np.array([[x, y, 0.0] for x, y in feet_xy])
    rotations = np.stack([np.eye(3)] * 2)
    dist = InternalDistribution([(0.7, 0.095, 0.045)] * 2)
    G = dist.grasp(positions, rotations)
    F_m = np.array([3.0, 12.0, 30.0, 0.2, -0.1, 0.0, -1.0, -20.0, 700.0, 1.0, 2.0, 0.1])
    plain = dist.projector(G)
    np.testing.assert_allclose(dist.projector(G, np.ones(12)), plain, atol=1e-12)
    w = np.ones(12)
    w[[0, 1]] = 50.0  # the light right foot's f_x, f_y
    P = dist.projector(G, w)
    np.testing.assert_allclose(G @ P, 0.0, atol=1e-9)
    np.testing.assert_allclose(P @ P, P, atol=1e-9)  # a projector (oblique)
    F_plain, F_w = F_m - plain @ F_m, F_m - P @ F_m
    np.testing.assert_allclose(G @ F_w, G @ F_m, atol=1e-9)
    assert np.hypot(*F_w[:2]) < 0.1 * np.hypot(*F_plain[:2])
    # Where no limit binds the QP (DAQP, the same metric) is the closed form.
    anchor = np.array([0.0, 0.0, 40.0, 0, 0, 0, 0.0, -8.0, 690.0, 0, 0, 0])
    closed = dist.unconstrained(F_m, P, anchor)
    assert dist.satisfies_limits(closed, 15.0)
    np.testing.assert_allclose(dist.solve(F_m, positions, rotations, 15.0, anchor, G, w), closed, atol=1e-7)
