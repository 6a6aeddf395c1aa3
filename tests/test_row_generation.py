"""DAQP by row generation (`math.qp_solvers.RowGenerationLdp`): the MPC's QP on the rows
that matter, the same optimum as DAQP on all of them.

A relaxation's optimum that satisfies every row is the full problem's, so the plan must
equal DAQP's on the whole condensed QP to DAQP's tolerances: cold, warm-started from the
previous solution and its working set, with rows dropped by a right-hand side offset, on
random QPs of the same structure (a non-diagonal cost over the shared variables too),
and a spent budget is a failure (the controller's fallback), never a hang.
"""

from pathlib import Path

import daqp
import numpy as np
import pytest

from bfc_drake.bfc.constrained import WrenchLimits
from bfc_drake.bfc.model import COM_V
from bfc_drake.bfc.mpc import BIG, MpcLayout, build_horizon_qp
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.diagram import build_diagram
from bfc_drake.math.qp_solvers import RowGenerationLdp

ROOT = Path(__file__).resolve().parents[1]
HALF_SOLE = (0.115, 0.065)


@pytest.fixture(scope="module")
def gains():
    """Scenario (a)'s BFC design (its controller's model, the believed stiffness)."""
    return build_diagram(load_scenario(ROOT / "scenarios" / "a_two_feet_push.yaml")).stabilizer.gains


def _qp(gains, friction_margin=0.8, max_correction=10.0):
    limits = [WrenchLimits(mu=1.0, half_size=HALF_SOLE, friction_margin=friction_margin,
                           min_normal_force=20.0, cop_margin=0.01)] * 2
    return build_horizon_qp(gains, limits, MpcLayout.uniform(0.04, 25, 8), max_correction=max_correction,
                            slack_linear=1.0, slack_quadratic=0.1)


def _state(gains, rng, speed):
    """y^Δ of a CoM pushed at `speed` (m/s) plus a random perturbation of every component."""
    y = rng.normal(0.0, 2e-3, gains.A_y.shape[0])
    y[COM_V.start] += speed
    return y


def _assert_same_plan(qp, a, b, w0, y0, tol=1e-7):
    """Two solutions of one QP: the same plan and slacks, the same cost (to DAQP's tolerances)."""
    assert a.status == b.status, (a.status, b.status, a.message, b.message)
    scale = max(1.0, np.abs(b.V).max(), np.abs(b.slack).max())
    np.testing.assert_allclose(a.V, b.V, atol=tol * scale)
    np.testing.assert_allclose(a.slack, b.slack, atol=tol * scale)
    xa = np.concatenate([a.V.reshape(-1), a.slack.reshape(-1)])
    xb = np.concatenate([b.V.reshape(-1), b.slack.reshape(-1)])

    def cost(x):
        return 0.5 * x @ qp.H @ x + qp.f @ x

    assert cost(xa) == pytest.approx(cost(xb), rel=1e-9, abs=1e-9)
    assert np.max(qp.A @ xa - qp.rhs(w0, y0)) <= 1e-6


@pytest.mark.parametrize("friction_margin, speed", [(0.8, 0.1), (0.8, 0.3), (0.95, 0.5), (0.6, 0.2)])
def test_row_generation_finds_daqps_plan_on_every_row(gains, friction_margin, speed):
    """Active and relaxed plans (pushes the pyramid holds, and pushes it cannot) on random
    states: row generation's plan is DAQP's on the full QP."""
    qp = _qp(gains, friction_margin)
    w0 = gains.wrenches_local.reshape(-1)
    rng = np.random.default_rng(11)
    statuses = set()
    for _ in range(4):
        y0 = _state(gains, rng, speed)
        full = qp.solve(w0, y0, always=True, row_generation=False)
        rows = qp.solve(w0, y0, always=True)
        _assert_same_plan(qp, rows, full, w0, y0)
        statuses.add(rows.status)
    assert statuses & {"active", "relaxed"}


def test_the_warm_start_keeps_the_plan(gains):
    """A sequence of states as the controller sees them (a push decaying): each solve warm-
    started from the last solution and its working set gives the cold full solve's plan."""
    qp = _qp(gains)
    w0 = gains.wrenches_local.reshape(-1)
    rng = np.random.default_rng(5)
    warm, active = None, None
    base = _state(gains, rng, 0.25)
    for k in range(8):
        y0 = base * (1.0 - 0.08 * k) + rng.normal(0.0, 1e-4, base.size)
        sol = qp.solve(w0, y0, warm_start=warm, warm_active=active, always=True)
        _assert_same_plan(qp, sol, qp.solve(w0, y0, always=True, row_generation=False), w0, y0)
        warm = np.concatenate([sol.V.reshape(-1), sol.slack.reshape(-1)])
        active = sol.active
        assert active is not None and active.size == qp.n_working_set


def test_dropped_and_moved_rows_are_honoured(gains):
    """A right-hand side offset (rows dropped with ≥ BIG, a bound moved) as a contact
    schedule gives it: the same plan as DAQP on the full QP with that offset."""
    qp = _qp(gains)
    w0 = gains.wrenches_local.reshape(-1)
    y0 = _state(gains, np.random.default_rng(2), 0.3)
    offset = np.zeros(qp.A.shape[0])
    per_node = qp.A.shape[0] // len(qp.prediction.times)
    offset[:3 * per_node] = BIG  # the first three nodes' rows dropped
    offset[3 * per_node::per_node] = 5.0  # the first row of every later node relaxed by 5 N
    full = qp.solve(w0, y0, always=True, rhs_offset=offset, row_generation=False)
    rows = qp.solve(w0, y0, always=True, rhs_offset=offset)
    b = np.minimum(qp.rhs(w0, y0) + offset, BIG)
    xa = np.concatenate([rows.V.reshape(-1), rows.slack.reshape(-1)])
    assert np.max(qp.A @ xa - b) <= 1e-6
    scale = max(1.0, np.abs(full.V).max())
    np.testing.assert_allclose(rows.V, full.V, atol=1e-7 * scale)


def test_a_spent_budget_is_a_failure_not_a_hang(gains):
    """One iteration is not enough: not ok, and the plan is v = 0 with status fallback."""
    qp = _qp(gains)
    sol = qp.solve(gains.wrenches_local.reshape(-1), _state(gains, np.random.default_rng(1), 0.3), max_iter=1)
    assert sol.status == "fallback" and not np.any(sol.plan) and sol.active is None


def _random_problem(rng, n_shared, n_slacks, rows, diagonal):
    """A QP of `RowGenerationLdp`'s structure: every row touches one slack (or none)."""
    if diagonal:
        Hy = np.diag(rng.uniform(0.5, 3.0, n_shared))
    else:
        L = rng.normal(size=(n_shared, n_shared))
        Hy = L @ L.T + n_shared * np.eye(n_shared)
    H = np.zeros((n_shared + n_slacks,) * 2)
    H[:n_shared, :n_shared] = Hy
    H[n_shared:, n_shared:] = np.diag(rng.uniform(0.05, 1.0, n_slacks))
    f = np.concatenate([rng.normal(0.0, 0.1, n_shared), rng.uniform(0.0, 2.0, n_slacks)])
    A = np.zeros((rows, n_shared + n_slacks))
    A[:, :n_shared] = rng.normal(size=(rows, n_shared))
    owner = rng.integers(-1, n_slacks, rows)  # −1: a row without a slack
    for r, j in enumerate(owner):
        if j >= 0:
            A[r, n_shared + j] = -rng.uniform(0.5, 2.0)
    lower = np.concatenate([np.full(n_shared, -2.0), np.zeros(n_slacks)])
    upper = np.concatenate([np.full(n_shared, 2.0), np.full(n_slacks, BIG)])
    b = rng.normal(1.0, 2.0, rows)
    return H, f, A, lower, upper, b


@pytest.mark.parametrize("diagonal", [True, False])
def test_random_problems_of_the_structure_match_daqp(diagonal):
    rng = np.random.default_rng(3 if diagonal else 4)
    for _ in range(20):
        H, f, A, lower, upper, b = _random_problem(rng, 6, 5, 30, diagonal)
        rg = RowGenerationLdp(H, f, A, lower, upper, 6)
        res = rg.solve(b)
        bu = np.concatenate([np.minimum(upper, 1e20), b])
        bl = np.concatenate([lower, np.full(b.size, -1e20)])
        x, _, flag, _ = daqp.solve(H, f, A, bu, bl, np.zeros(bu.size, dtype=np.int32))
        if flag != 1:  # the rows without a slack can make it infeasible: both must say so
            assert not res.ok
            continue
        assert res.ok, res.message
        np.testing.assert_allclose(res.x, x, atol=1e-7)
        # Warm-started from its own working set on a nearby right-hand side: the same optimum.
        b2 = b + rng.normal(0.0, 0.05, b.size)
        warm = rg.solve(b2, res.x[:6], res.active)
        bu2 = np.concatenate([bu[:len(H)], b2])
        x2, _, flag2, _ = daqp.solve(H, f, A, bu2, bl, np.zeros(bu.size, dtype=np.int32))
        if flag2 == 1:
            np.testing.assert_allclose(warm.x, x2, atol=1e-7)


def test_the_structure_is_checked():
    rng = np.random.default_rng(0)
    H, f, A, lower, upper, _ = _random_problem(rng, 4, 3, 10, True)
    A2 = A.copy()
    A2[0, 4:7] = -1.0  # one row, three slacks
    with pytest.raises(ValueError, match="more than one slack"):
        RowGenerationLdp(H, f, A2, lower, upper, 4)
    f2 = f.copy()
    f2[4] = -1.0  # a slack whose cost falls from its bound: not at rest there
    with pytest.raises(ValueError, match="lower bound"):
        RowGenerationLdp(H, f2, A, lower, upper, 4)
