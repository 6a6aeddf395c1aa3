"""The BFC constrained over a horizon: `bfc_drake.bfc.mpc` and its solvers.

The paper's BFC is the MPC's special case: with the LQR's Riccati matrix as terminal cost
the MPC's cost is Σ h vᵀPv (checked against the cost integrated along the trajectory),
so without an active constraint its first move is u = u* − K y^Δ to 1e-9. The soft
constraints hold when they can and are relaxed, never infeasible, when they cannot;
every solver agrees on the condensed and the sparse form.
"""

from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from bfc_drake.bfc.constrained import WrenchLimits
from bfc_drake.bfc.model import COM_V
from bfc_drake.bfc.mpc import (
    MpcLayout,
    build_horizon_qp,
    horizon_prediction,
    riccati_matrix,
    trajectory_cost,
)
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.diagram import build_diagram
from bfc_drake.math.qp_solvers import SOLVERS, QpProblem, QpSolver, solve_qp

ROOT = Path(__file__).resolve().parents[1]
HALF_SOLE = (0.115, 0.065)


@pytest.fixture(scope="module")
def gains():
    """Scenario (a)'s BFC design (its controller's model, the believed stiffness)."""
    return build_diagram(load_scenario(ROOT / "scenarios" / "a_two_feet_push.yaml")).stabilizer.gains


def _limits(friction_margin=0.85):
    return [WrenchLimits(mu=1.0, half_size=HALF_SOLE, friction_margin=friction_margin, min_normal_force=20.0,
                         cop_margin=0.01)] * 2


def _pushed(gains, speed):
    """y^Δ of a CoM moving forward at `speed` (m/s), nothing else off."""
    y = np.zeros(gains.A_y.shape[0])
    y[COM_V.start] = speed  # the CoM block of eq. (6): position, velocity, orientation, ω
    return y


def test_riccati_matrix_is_the_lqr_of_the_gains(gains):
    S = riccati_matrix(gains)
    np.testing.assert_allclose(np.linalg.solve(gains.P, gains.B_y.T @ S), gains.K, rtol=1e-9, atol=1e-9)
    BPB = gains.B_y @ np.linalg.solve(gains.P, gains.B_y.T)
    residual = gains.A_y.T @ S + S @ gains.A_y - S @ BPB @ S + gains.Q
    assert np.abs(residual).max() < 1e-6 * np.abs(gains.Q).max()


@pytest.mark.parametrize("layout", [MpcLayout.uniform(0.04, 25), MpcLayout.uniform(0.02, 50, 8),
                                    MpcLayout(0.05, (1, 2, 3, 14))])
def test_the_mpc_cost_is_the_lqr_cost_integrated_along_the_trajectory(gains, layout):
    """∫ yᵀQy + u^Δᵀ P u^Δ + y(T)ᵀ S y(T), integrated exactly along u^Δ = −K y + v, equals
    y_0ᵀ S y_0 + Σ h vᵀPv for random y_0 and plans: the terminal cost S prices the LQR's tail."""
    S = riccati_matrix(gains)
    rng = np.random.default_rng(7)
    m = gains.B_y.shape[1]
    for _ in range(3):
        y0 = rng.normal(0.0, 1e-2, gains.A_y.shape[0])
        V = rng.normal(0.0, 2.0, (len(layout.blocks), m))
        mpc = y0 @ S @ y0 + sum(layout.node_period * b * V[k] @ gains.P @ V[k]
                                for k, b in enumerate(layout.blocks))
        assert trajectory_cost(gains, S, layout, y0, V) == pytest.approx(mpc, rel=1e-8)


def test_prediction_is_the_closed_loop_of_the_blended_model(gains):
    """y_j from the condensed prediction against a fine integration of ẏ = A_y y + B_y(−K y + v)."""
    layout = MpcLayout(0.04, (2, 3))
    pred = horizon_prediction(gains, layout)
    rng = np.random.default_rng(3)
    y0 = rng.normal(0.0, 1e-2, gains.A_y.shape[0])
    V = rng.normal(0.0, 1.0, (2, gains.B_y.shape[1]))
    from scipy.integrate import solve_ivp

    Acl = gains.A_y - gains.B_y @ gains.K
    y = y0.copy()
    for j, b in enumerate(layout.node_block()):
        sol = solve_ivp(lambda _t, x, v=V[b]: Acl @ x + gains.B_y @ v, (0.0, 0.04), y, rtol=1e-11, atol=1e-13)
        y = sol.y[:, -1]
        np.testing.assert_allclose(pred.states(y0, V)[j], y, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("solver", ["daqp", "proxsuite", "clarabel"])
def test_without_an_active_constraint_the_first_move_is_the_papers_u(gains, solver):
    """A state the LQR brings back inside every constraint: the QP, solved (not skipped),
    gives v = 0, so the MPC's u is u* − K y^Δ to 1e-9."""
    qp = build_horizon_qp(gains, _limits(friction_margin=0.3), MpcLayout.uniform(0.04, 25, 8))
    y0 = _pushed(gains, 0.02)
    w0 = gains.wrenches_local.reshape(-1)
    assert np.all(qp.rhs(w0, y0) >= 0)  # v = 0 is feasible: no constraint binds
    sol = qp.solve(w0, y0, solver=solver, always=True)
    assert sol.status == "active"
    u_lqr = gains.u_star - gains.K @ y0
    np.testing.assert_allclose(u_lqr + sol.plan[0], u_lqr, atol=1e-9)
    assert qp.solve(w0, y0).status == "inactive"  # and the controller does not solve it at all


def test_active_constraints_are_kept_when_they_can_be(gains):
    """A push the LQR alone brakes beyond the pyramid: the plan keeps every predicted wrench
    inside it (no slack) at the least cost Σ h vᵀPv, and v = 0 would not."""
    limits = _limits(friction_margin=0.8)
    qp = build_horizon_qp(gains, limits, MpcLayout.uniform(0.04, 25, 8), max_correction=50.0)
    y0, w0 = _pushed(gains, 0.1), gains.wrenches_local.reshape(-1)
    zero = qp.prediction.wrenches(w0, y0, np.zeros(qp.n_moves))
    ratio0 = np.linalg.norm(zero[:, :, :2], axis=2) / zero[:, :, 2]
    assert ratio0.max() > limits[0].friction_limit
    sol = qp.solve(w0, y0, solver="daqp")
    assert sol.status == "active" and sol.slack.max() < 1e-6
    W = qp.prediction.wrenches(w0, y0, sol.V)
    ratio = np.linalg.norm(W[:, :, :2], axis=2) / W[:, :, 2]
    assert ratio.max() <= limits[0].friction_limit + 1e-6
    assert np.all(W[:, :, 2] >= 20.0 - 1e-6)


def test_a_light_contacts_friction_rows_are_dropped_where_it_is_light(gains):
    """`light_contact_friction_offset`: BIG on exactly the friction rows of a contact below
    the fraction of the mean reference load at a node, nothing on its normal and CoP rows or on
    the other contact; with them dropped, a measured tangential force past that contact's
    pyramid no longer makes the plan act."""
    from bfc_drake.bfc.mpc import BIG, scaled_constraint_rows

    limits = _limits(friction_margin=0.8)
    qp = build_horizon_qp(gains, limits, MpcLayout.uniform(0.04, 25, 8))
    N = len(qp.prediction.times)
    fz = np.tile([377.0, 377.0], (N, 1))
    fz[10:, 0] = 40.0  # the right foot light from the 11th node on
    assert not np.any(qp.light_contact_friction_offset(fz, 0.0))
    off = qp.light_contact_friction_offset(fz, 0.9).reshape(N, -1)
    names = scaled_constraint_rows(limits[0])[2]
    friction = np.array([n.startswith("friction") for n in names])
    per = len(names)
    assert not np.any(off[:10]) and not np.any(off[:, per:])
    np.testing.assert_array_equal(off[10:, :per][:, friction], BIG)
    assert not np.any(off[10:, :per][:, ~friction])
    # The right foot at 40 N pushed sideways past its 0.2 μ pyramid: the plan acts on its rows,
    # and with the rows dropped where it is light (everywhere here) it does not.
    w0 = gains.wrenches_local.copy().reshape(2, 6)
    w0[0, 2], w0[0, 1], w0[1, 2] = 40.0, 20.0, 714.0
    y0 = np.zeros(gains.A_y.shape[0])
    assert qp.solve(w0.reshape(-1), y0).status != "inactive"
    everywhere = qp.light_contact_friction_offset(np.tile([40.0, 714.0], (N, 1)), 0.9)
    assert qp.solve(w0.reshape(-1), y0, rhs_offset=everywhere).status == "inactive"


def test_impossible_constraints_are_relaxed_not_infeasible(gains):
    """A push no bounded correction can brake inside the pyramid: every slack ≥ 0, the plan
    at its bound, status relaxed (never a failed QP)."""
    qp = build_horizon_qp(gains, _limits(friction_margin=0.95), MpcLayout.uniform(0.04, 25, 8),
                          max_correction=1.0)
    sol = qp.solve(gains.wrenches_local.reshape(-1), _pushed(gains, 0.5), solver="daqp")
    assert sol.status == "relaxed"
    assert sol.slack.min() >= -1e-9 and sol.slack.max() > 1.0
    assert np.abs(sol.V).max() <= 1.0 + 1e-9


@pytest.mark.parametrize("solver", [
    "osqp", "clarabel", "piqp", "proxsuite", "osqp_sparse", "piqp_sparse",
    pytest.param("clarabel_sparse", marks=pytest.mark.xfail(strict=True, reason=(
        "measured: Clarabel 0.11 stops at AlmostSolved after 11 iterations on the sparse form "
        "(the dynamics as equalities), at tolerances 1e-6 and 1e-7; the condensed form solves"))),
])
def test_every_solver_finds_daqps_plan(gains, solver):
    """The same QP on the other solvers, condensed or sparse, to their tolerance."""
    qp = build_horizon_qp(gains, _limits(friction_margin=0.8), MpcLayout.uniform(0.04, 25, 8))
    y0, w0 = _pushed(gains, 0.1), gains.wrenches_local.reshape(-1)
    ref = qp.solve(w0, y0, solver="daqp")
    assert ref.status == "active"
    sol = qp.solve(w0, y0, solver=solver, always=True, tol=1e-6, max_iter=20_000)
    assert sol.status in ("active", "relaxed"), sol.message
    scale = max(1.0, np.abs(ref.V).max())
    np.testing.assert_allclose(sol.V, ref.V, atol=2e-3 * scale)


def test_qp_solvers_agree_on_a_small_problem():
    """`math.qp_solvers` on a QP with equalities, inequalities and bounds, solved by hand:
    min ½‖x‖² + x₀ s.t. x₀ + x₁ = 1, x₁ − x₂ ≤ 0.2, 0 ≤ x ≤ 1."""
    import scipy.optimize as so

    H, f = np.eye(3), np.array([1.0, 0.0, 0.0])
    A = np.array([[1.0, 1.0, 0.0], [0.0, 1.0, -1.0]])
    problem = QpProblem(H=H, f=f, A=A, lower=np.array([1.0, -np.inf]), upper=np.array([1.0, 0.2]),
                        x_lower=np.zeros(3), x_upper=np.ones(3))
    cons = [{"type": "eq", "fun": lambda x: x[0] + x[1] - 1.0},
            {"type": "ineq", "fun": lambda x: 0.2 - x[1] + x[2]}]
    ref = so.minimize(lambda x: 0.5 * x @ x + f @ x, np.full(3, 0.3), constraints=cons, bounds=[(0, 1)] * 3,
                      method="SLSQP", tol=1e-12).x
    for name in SOLVERS:
        sparse = QpProblem(**{**problem.__dict__, "H": sp.csc_matrix(H), "A": sp.csc_matrix(A)})
        for form in (problem, sparse):
            if name in ("daqp", "proxsuite") and form is not problem:
                continue
            r = solve_qp(form, name, tol=1e-9)
            assert r.ok, (name, r.message)
            np.testing.assert_allclose(r.x, ref, atol=1e-5, err_msg=name)


def test_a_spent_budget_is_a_failure_not_a_hang(gains):
    """One iteration is not enough: the result says so (the controller then plans v = 0)."""
    qp = build_horizon_qp(gains, _limits(friction_margin=0.8), MpcLayout.uniform(0.04, 25, 8))
    sol = qp.solve(gains.wrenches_local.reshape(-1), _pushed(gains, 0.1), solver="daqp", max_iter=1)
    assert sol.status == "fallback" and not np.any(sol.plan)
    problem = qp.problem(gains.wrenches_local, _pushed(gains, 0.1))
    assert QpSolver("daqp", problem, max_iter=1).solve().ok is False


def test_bad_layout_and_solver_are_refused():
    with pytest.raises(ValueError, match="node_period"):
        MpcLayout(0.0, (1,))
    with pytest.raises(ValueError, match="blocks"):
        MpcLayout(0.04, (0, 2))
    with pytest.raises(ValueError, match="unknown QP solver"):
        QpSolver("cvxopt", QpProblem(np.eye(1), np.zeros(1), np.zeros((0, 1)), np.zeros(0), np.zeros(0),
                                     np.zeros(1), np.ones(1)))
