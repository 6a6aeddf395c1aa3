"""Tests of bfc_drake.bfc.friction_split: the split of a net wrench with the least largest
friction utilization (docs/modelling_notes.md §18)."""

from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RollPitchYaw
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation
from split_stances import random_tilted_contact

from bfc_drake.bfc.equilibrium import distribute_wrenches
from bfc_drake.bfc.errors import InfeasibleWrenchError
from bfc_drake.bfc.friction_split import (
    SplitContact,
    UnboundedSqueezeError,
    excess_friction,
    friction_utilization,
    min_friction_split,
    static_net_wrench,
)
from bfc_drake.bfc.internal_forces import grasp_matrix
from bfc_drake.bfc.model import ReducedContact

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
MASS = 77.0
MG = MASS * 9.81
SOLE = (0.115, 0.065)
TOL = 1e-8  # N or N·m: the split's constraints at the solution (DAQP's primal tolerance is 1e-9)


def net_of(split_wrenches, contacts, reference):
    G = grasp_matrix(np.stack([c.position for c in contacts]), np.stack([c.rotation for c in contacts]),
                     reference)
    return G @ np.asarray(split_wrenches).reshape(-1)


def assert_limits(wrenches, contacts, u_cap, cop_shrink=1.0, f_min=0.0):
    """Every contact inside its limits, with the *true* cone ‖f_t‖ ≤ u_cap μ f_z (the
    pyramid is inscribed, so its gauge bounds the cone's ratio)."""
    for c, (fx, fy, fz, tx, ty, tz) in zip(contacts, wrenches, strict=True):
        hx, hy = c.half_size
        tmu = c.mu * min(c.half_size) if getattr(c, "torsion_mu", None) is None else c.torsion_mu
        assert fz >= f_min - TOL
        assert np.hypot(fx, fy) <= u_cap * c.mu * fz + TOL
        assert abs(tx) <= cop_shrink * hy * fz + TOL
        assert abs(ty) <= cop_shrink * hx * fz + TOL
        assert abs(tz) <= tmu * fz + TOL


# ----------------------------------------------------------------- a brute-force u*

def vrep_feasible(contacts, w, reference, u, cop_shrink=1.0, f_min=0.0, facets=8):
    """Whether a split with every utilization ≤ u exists, written in the pyramid's
    V-representation: f_i = Σ_j α_ij (u μ cos φ_j, u μ sin φ_j, 1), α ≥ 0, φ_j the
    inscribed polygon's vertices (2j + 1)π/N, so f_z = Σ_j α_ij (HiGHS)."""
    n, N = len(contacts), facets
    phi = (2 * np.arange(N) + 1) * np.pi / N
    k = N + 3  # per contact: α (N), τ (3)
    A_eq = np.zeros((6, n * k))
    rows, b = [], []
    for i, c in enumerate(contacts):
        o = i * k
        f_world = c.rotation @ np.stack([u * c.mu * np.cos(phi), u * c.mu * np.sin(phi), np.ones(N)])
        A_eq[:3, o:o + N] = f_world
        A_eq[3:, o:o + N] = np.cross(c.position - reference, f_world.T).T
        A_eq[3:, o + N:o + k] = c.rotation
        hx, hy = cop_shrink * np.asarray(c.half_size)
        for j, lim in enumerate((hy, hx, c.mu * min(c.half_size))):
            for sign in (1.0, -1.0):
                row = np.zeros(n * k)
                row[o + N + j], row[o:o + N] = sign, -lim
                rows.append(row)
                b.append(0.0)
        row = np.zeros(n * k)
        row[o:o + N] = -1.0  # f_z ≥ f_min
        rows.append(row)
        b.append(-f_min)
    bounds = [(0, None) if j % k < N else (None, None) for j in range(n * k)]
    res = linprog(np.zeros(n * k), A_ub=np.array(rows), b_ub=np.array(b), A_eq=A_eq, b_eq=w, bounds=bounds,
                  method="highs", options={"primal_feasibility_tolerance": 1e-10})
    return res.status == 0


def brute_force_u(contacts, w, reference, cop_shrink, f_min, tol=1e-9):
    """u* by bisection on u with the feasibility LP above."""
    if vrep_feasible(contacts, w, reference, 0.0, cop_shrink, f_min):
        return 0.0
    lo, hi = 0.0, 1.0
    while not vrep_feasible(contacts, w, reference, hi, cop_shrink, f_min):
        lo, hi = hi, 2 * hi
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if vrep_feasible(contacts, w, reference, mid, cop_shrink, f_min):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def random_stance(rng):
    """2–4 contacts tilted up to 35° from vertical, random μ, sizes, CoP shrink and f_min,
    and a net wrench made by a split inside the limits (so a split exists)."""
    n = int(rng.integers(2, 5))
    cop_shrink = float(rng.choice([1.0, 0.6]))
    f_min = float(rng.choice([0.0, 10.0]))
    contacts, F0 = [], []
    for _ in range(n):
        position, R, mu, half = random_tilted_contact(rng)
        contacts.append(SplitContact(position, R, mu, half))
        fz = rng.uniform(f_min + 10.0, 300.0)
        ft, a = rng.uniform(0, 0.8) * mu * fz * np.cos(np.pi / 8), rng.uniform(0, 2 * np.pi)
        s = 0.9 * cop_shrink
        F0.append([ft * np.cos(a), ft * np.sin(a), fz, rng.uniform(-s, s) * half[1] * fz,
                   rng.uniform(-s, s) * half[0] * fz, rng.uniform(-0.9, 0.9) * mu * min(half) * fz])
    reference = rng.uniform([-0.2, -0.2, 0.7], [0.2, 0.2, 1.0])
    return (contacts, net_of(F0, contacts, reference), reference, cop_shrink, f_min), np.array(F0)


@pytest.fixture(scope="module")
def random_cases():
    """50 seeded stances: ((contacts, w, reference, cop_shrink, f_min), F0, brute-force u*)."""
    rng = np.random.default_rng(20220)
    cases = [random_stance(rng) for _ in range(50)]
    return [(case, F0, brute_force_u(*case)) for case, F0 in cases]


# ----------------------------------------------------------------- tests

def test_flat_four_contact_stance_needs_no_friction():
    """Four contacts on one horizontal plane, the CoM above their hull: the split is
    vertical-only (u* = 0, tangential forces below 1e-6 N)."""
    contacts = [SplitContact(np.array([x, y, 0.0]), np.eye(3), 0.7, SOLE)
                for x, y in ((0.2, 0.15), (0.2, -0.15), (-0.2, 0.15), (-0.2, -0.15))]
    com = np.array([0.05, -0.03, 0.8])
    w = static_net_wrench(MASS)
    split = min_friction_split(contacts, w, com)
    assert split.u_star == 0.0
    assert split.least_norm
    assert np.abs(split.wrenches[:, :2]).max() < 1e-6
    assert split.utilization.max() <= 1e-9
    assert np.abs(net_of(split.wrenches, contacts, com) - w).max() < 1e-9
    assert_limits(split.wrenches, contacts, 1e-9)


def scenario_b_stance():
    """Scenario (b)'s contacts as `ReducedContact`s, posed from its positions and rpy (no
    simulation), with the robot's mass and the scenario's CoM target."""
    from bfc_drake.config import load_scenario  # noqa: PLC0415 - parses the robot (Drake)
    from bfc_drake.robot.humanoid import CONTACTS, kinematic_reach  # noqa: PLC0415

    s = load_scenario(SCENARIOS / "b_four_table_push.yaml")
    contacts = [ReducedContact(c.name, np.asarray(c.position, float),
                               RollPitchYaw(np.radians(c.rpy_deg)).ToRotationMatrix().matrix(),
                               c.stiffness, c.damping, 100.0, 10.0, mu=c.friction,
                               half_size=CONTACTS[c.name].half_size)
                for c in s.contacts]
    return kinematic_reach().mass, np.asarray(s.initial.com, float), contacts


def test_scenario_b_stance_below_least_norm():
    """Scenario (b) at rest (feet on the floor, hands on the table, CoM target
    (0.07, 0, 0.78), m = 77 kg, μ = 1): u* = 0, a vertical-only split (the table is
    horizontal and the CoM is above the four contacts' hull). distribute_wrenches's split
    leans on friction: with its default weights (1e4 on tangential forces) feet −0.0084 N,
    hands +0.0084 N of x-force, utilization 3.5e-5 (feet) and 5.9e-5 (hands) (8-facet
    gauge 6.4e-5); the unweighted least norm (weights 1): feet −21.5 N, hands +21.5 N,
    utilization 0.107 (feet) and 0.121 (hands) (gauge 0.131)."""
    mass, com, contacts = scenario_b_stance()
    w = static_net_wrench(mass)
    split = min_friction_split(contacts, w, com)
    assert split.u_star == 0.0
    assert np.abs(split.wrenches[:, :2]).max() < 1e-6
    assert np.abs(net_of(split.wrenches, contacts, com) - w).max() < 1e-9
    assert_limits(split.wrenches, contacts, 1e-9)
    mu = [c.mu for c in contacts]
    for weights, u_least_norm in ((None, 5.9e-5), ((1.0,) * 6, 0.121)):
        least_norm = distribute_wrenches(mass, com, contacts, weights=weights)
        u = friction_utilization(least_norm, mu, facets=None)
        assert u.max() == pytest.approx(u_least_norm, rel=0.01)
        assert split.u_star < u.max()
        assert excess_friction(least_norm, contacts, com) == pytest.approx(
            friction_utilization(least_norm, mu).max() - split.u_star, abs=1e-12)


@pytest.mark.parametrize("lp_solver", ["daqp", "highs"])
def test_random_stances_match_brute_force(random_cases, lp_solver):
    """u* on 50 seeded random stances equals the bisection on the V-representation
    feasibility LP (an independent formulation) to 1e-6; the net wrench is kept to 1e-9
    N (N·m), and the limits hold at the solution with the true cone."""
    positive = 0
    for (contacts, w, c, cop_shrink, f_min), _, u_brute in random_cases:
        split = min_friction_split(contacts, w, c, cop_shrink=cop_shrink, f_min=f_min, lp_solver=lp_solver)
        assert split.u_star == pytest.approx(u_brute, abs=1e-6)
        assert split.least_norm
        assert np.abs(net_of(split.wrenches, contacts, c) - w).max() < 1e-9
        u_cap = split.u_star * (1 + 1e-6) + 1e-9
        assert split.utilization.max() <= u_cap + 1e-10
        assert_limits(split.wrenches, contacts, u_cap, cop_shrink, f_min)
        positive += split.u_star > 1e-3
    assert positive >= 40  # most need friction: the comparison is not only of zeros


def test_excess_friction(random_cases):
    """The min_friction split's own excess is 0 (to the slack); the split that made the
    net wrench (inside the limits, same net wrench) has excess = its utilization − u* ≥ 0."""
    for (contacts, w, c, cop_shrink, f_min), F0, _ in random_cases[:12]:
        split = min_friction_split(contacts, w, c, cop_shrink=cop_shrink, f_min=f_min)
        own = excess_friction(split.wrenches, contacts, c, cop_shrink=cop_shrink, f_min=f_min)
        assert 0.0 <= own <= 1e-6 * split.u_star + 2e-9
        given = excess_friction(F0, contacts, c, cop_shrink=cop_shrink, f_min=f_min)
        mu = [x.mu for x in contacts]
        assert given == pytest.approx(friction_utilization(F0, mu).max() - split.u_star, abs=1e-9)
        assert given >= 0.0


def test_excess_friction_of_a_pulled_contact_is_infinite():
    contacts = [SplitContact(np.array([0.0, y, 0.0]), np.eye(3), 0.7, SOLE) for y in (0.1, -0.1)]
    wrenches = np.array([[5.0, 0, MG + 50.0, 0, 0, 0], [0.0, 0, -50.0, 0, 0, 0]])
    assert np.isinf(friction_utilization(wrenches, 0.7)).tolist() == [False, True]
    assert excess_friction(wrenches, contacts, np.array([0, 0, 0.8])) == np.inf


@pytest.mark.parametrize("facets", [4, 8, 16])
def test_two_walls_squeeze_to_f_max(facets):
    """A box held between two walls (normals ±y, no floor): each wall carries m g / 2
    along its frame's y axis, so u* = (m g/2)/(μ cos(π/N) f_max), every normal force at
    f_max (the pyramid's facet at θ = π/2 is the binding one); without f_max the squeeze
    has no end and the default cap refuses it."""
    walls = [SplitContact(np.array([0.0, y, 0.8]), Rotation.from_euler("x", a, degrees=True).as_matrix(),
                          0.7, (0.05, 0.05)) for y, a in ((0.2, 90.0), (-0.2, -90.0))]
    w = static_net_wrench(MASS)
    c = np.array([0.0, 0.0, 0.8])
    split = min_friction_split(walls, w, c, f_max=2000.0, facets=facets)
    assert split.u_star == pytest.approx(MG / 2 / (0.7 * np.cos(np.pi / facets) * 2000.0), rel=1e-9)
    u_cap = split.u_star * (1 + 1e-6) + 1e-9  # stage 2 lowers the squeeze as far as u ≤ u_cap allows
    fz = split.wrenches[:, 2]
    assert np.all(fz <= 2000.0 + TOL)
    assert np.all(fz >= MG / 2 / (0.7 * np.cos(np.pi / facets) * u_cap) - TOL)
    with pytest.raises(UnboundedSqueezeError, match="f_max"):
        min_friction_split(walls, w, c, facets=facets)


@pytest.mark.parametrize("case", ["pull", "cop", "f_min", "no_normal"])
def test_infeasible_input_raises(case):
    """No split within the limits: the net wrench pulls the feet off, needs a CoP outside
    the soles, more than the f_min the feet can share, or a tangential force on a contact
    that carries no normal force."""
    feet = [SplitContact(np.array([0.0, y, 0.0]), np.eye(3), 0.7, SOLE) for y in (0.1, -0.1)]
    c = np.array([0.0, 0.0, 0.8])
    kwargs = {}
    if case == "pull":
        w = np.array([0.0, 0.0, -100.0, 0.0, 0.0, 0.0])
    elif case == "cop":
        w = static_net_wrench(MASS, desired=[0.0, 0.0, 0.0, 0.0, 0.2 * MG, 0.0])  # CoP 0.2 m ahead
    elif case == "f_min":
        w, kwargs = static_net_wrench(MASS), {"f_min": 0.6 * MG}
    else:
        feet = feet[:1]
        w = np.array([50.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        c = feet[0].position
    with pytest.raises(InfeasibleWrenchError):
        min_friction_split(feet, w, c, **kwargs)
    with pytest.raises(InfeasibleWrenchError):
        min_friction_split(feet, w, c, lp_solver="highs", **kwargs)
