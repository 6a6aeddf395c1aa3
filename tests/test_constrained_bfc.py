"""The constrained balance-force controller (beyond the paper: the QP its §VI suggests).

Unit tests of `bfc_drake.bfc.constrained`: the wrench prediction against the reduced
model's nonlinear simulation (``bfc.model.rk4_step``/``contact_wrenches``, the
ground truth), the constraint rows, and the QP (constraints hold at the solution, it
is inactive when u_LQR is feasible, an infeasible problem falls back to u_LQR). Then
the LeafSystem in a diagram context with fixed inputs, and (slow) the closed loop of
scenario (a) with its targets: those not met are strict xfails with the
measured values.
"""

import re
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

from bfc_drake.bfc import constrained as cb
from bfc_drake.bfc.design import blended_error, design_balance_force_controller
from bfc_drake.bfc.model import ReducedContact, contact_wrenches, retract, rk4_step

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"
FOOT = (0.115, 0.065)
DT = 1e-3


def _gains(n_contacts=2):
    """Scenario (a)'s BFC as the controller believes it: Table I (a) −20 % / −10 %."""
    specs = [ReducedContact(nm, [0.02, y, 0.0], np.eye(3), 2.4e4, 900.0, 320.0, 13.5,
                            half_size=FOOT, mu=1.0) for nm, y in (("RF", -0.1), ("LF", 0.1))]
    return design_balance_force_controller(77.0, np.diag([8.0, 7.0, 2.0]), [0.02, 0.0, 0.78],
                                              np.eye(3), specs)


@pytest.fixture(scope="module")
def gains():
    return _gains()


def _limits(friction_margin=0.85, f_min=20.0, cop_margin=0.01, mu=1.0):
    return [cb.WrenchLimits(mu, FOOT, friction_margin, f_min, cop_margin)] * 2


def _simulate(g, x, steps, delta, closed_loop, substeps=4):
    """Nonlinear reduced model, the 1 kHz controller u = u* − K y(x) + δ held over each tick."""
    y0 = blended_error(g, x, contact_wrenches(g.model, x, "contact"))
    out = {}
    for j in range(1, max(steps) + 1):
        y = blended_error(g, x, contact_wrenches(g.model, x, "contact")) if closed_loop else y0
        u = g.u_star - g.K @ y + delta
        for _ in range(substeps):
            x = rk4_step(g.model, x, DT / substeps, u)
        if j in steps:
            out[j] = contact_wrenches(g.model, x, "contact")
    return np.stack([out[j] for j in steps])


@pytest.mark.parametrize("prediction", ["closed_loop", "open_loop"])
def test_wrench_prediction_matches_the_nonlinear_reduced_model(gains, prediction):
    """w_j = w_0 + G_j y_0 + E_j δ against an RK4 simulation of eq. (13) (finite steps)."""
    pred = cb.wrench_prediction(gains, DT, 0.03, 3, prediction)
    assert list(pred.steps) == [10, 20, 30]
    rng = np.random.default_rng(3)
    d0 = rng.normal(size=gains.model.n_state)
    delta0 = rng.normal(size=12)
    errors = []
    for scale in (1e-3, 1e-4):
        x = retract(gains.x_star, scale * d0)
        delta = 100 * scale * delta0
        w0 = contact_wrenches(gains.model, x, "contact")
        y0 = blended_error(gains, x, w0)
        truth = _simulate(gains, x, list(pred.steps), delta, prediction == "closed_loop")
        predicted = pred.predict(w0, y0, delta)
        change = np.abs(truth - w0[None]).max()
        err = np.abs(truth - predicted).max()
        assert change > 1.0 * scale / 1e-3  # the wrenches do move (N)
        assert err < 0.01 * change  # 1 % of the change (measured 0.3 % at 1e-3)
        errors.append(err)
    # The error is the linearization's: second order in the perturbation.
    assert errors[0] / errors[1] == pytest.approx(100.0, rel=0.2)


def test_one_step_sensitivity_is_the_contact_damping(gains):
    """Over one tick u changes the wrench through ṗ_c only: ∂f_z/∂u_z ≈ −K_f,d δt − K_f,p δt²/2."""
    pred = cb.wrench_prediction(gains, DT, DT, 1, "open_loop")
    E = pred.E[0]
    expected = -(900.0 * DT + 2.4e4 * DT**2 / 2)
    assert E[2, 2] == pytest.approx(expected, rel=0.02)
    assert E[8, 8] == pytest.approx(expected, rel=0.02)  # LF f_z against LF u_z
    assert E[3, 3] == pytest.approx(-(13.5 * DT + 320.0 * DT**2 / 2), rel=0.05)  # t_x vs ω̇_x


def test_constraint_rows_bound_the_friction_ratio_and_the_cop():
    lim = cb.WrenchLimits(mu=0.8, half_size=FOOT, friction_margin=0.25, min_normal_force=20.0,
                          cop_margin=0.01, facets=8)
    assert lim.friction_limit == pytest.approx(0.6)
    rng = np.random.default_rng(0)
    D, d, names = cb.constraint_rows(lim)
    assert len(names) == D.shape[0] == 1 + 8 + 4
    for _ in range(2000):
        w = rng.normal(size=6) * [150, 150, 100, 20, 20, 5] + [0, 0, 200, 0, 0, 0]
        inside = np.all(D @ w <= d)
        ratio = np.hypot(w[0], w[1]) / w[2] if w[2] > 0 else np.inf
        cop = np.array([-w[4], w[3]]) / w[2] if w[2] > 0 else np.array([np.inf, np.inf])
        if inside:
            assert w[2] >= 20.0 and ratio <= 0.6 + 1e-12
            assert abs(cop[0]) <= 0.105 + 1e-12 and abs(cop[1]) <= 0.055 + 1e-12
        elif w[2] >= 20.0 and abs(cop[0]) <= 0.105 and abs(cop[1]) <= 0.055:
            assert ratio > 0.6 * np.cos(np.pi / 8) - 1e-12  # only the inscribed polygon cuts
    with pytest.raises(ValueError, match="friction_margin"):
        cb.WrenchLimits(mu=1.0, half_size=FOOT, friction_margin=1.0)
    with pytest.raises(ValueError, match="cop_margin"):
        cb.WrenchLimits(mu=1.0, half_size=FOOT, cop_margin=0.07)


@pytest.fixture(scope="module")
def qp(gains):
    return cb.build_constraint_qp(gains, _limits(), DT, 0.03, 3, max_correction=50.0)


def test_qp_is_inactive_and_returns_u_lqr_exactly_when_it_is_feasible(gains, qp):
    rng = np.random.default_rng(1)
    w0 = gains.wrenches_local.copy()
    for _ in range(20):
        y0 = 1e-4 * rng.normal(size=gains.model.n_state)
        u_lqr = gains.u_star - gains.K @ y0
        res = qp.solve(u_lqr, w0, y0)
        assert res.status == "inactive"
        assert np.array_equal(res.u, u_lqr)
        assert not np.any(res.delta)
        # and u_LQR's own prediction is inside every constraint
        for w in qp.prediction.predict(w0, y0, 0 * u_lqr):
            assert np.all(cb.wrench_violation(qp.limits, w) <= 0)


def _pushed_state(gains):
    """Both feet's tangential force at 0.14·f_z (inside 0.15) and the CoM moving forward at
    0.15 m/s: u_LQR's prediction leaves the cone within 30 ms (by 17 N)."""
    w0 = gains.wrenches_local.copy()
    w0[:, 0] = -0.14 * w0[:, 2]
    x = gains.x_star.copy()
    x.v_com = x.v_com + [0.15, 0.0, 0.0]
    y0 = blended_error(gains, x, w0)
    return w0, y0


def test_qp_constraints_hold_at_its_solution_and_it_is_minimal(gains, qp):
    w0, y0 = _pushed_state(gains)
    u_lqr = gains.u_star - gains.K @ y0
    lqr_pred = qp.prediction.predict(w0, y0, np.zeros(12))
    assert max(cb.wrench_violation(qp.limits, w).max() for w in lqr_pred) > 1.0  # u_LQR violates
    res = qp.solve(u_lqr, w0, y0)
    assert res.status == "active" and res.exitflag == 1
    np.testing.assert_allclose(res.u, u_lqr + res.delta)
    for w in qp.prediction.predict(w0, y0, res.delta):
        assert cb.wrench_violation(qp.limits, w).max() <= 1e-6
        ratio = np.hypot(w[:, 0], w[:, 1]) / w[:, 2]
        assert np.all(ratio <= 0.15 + 1e-8)
    assert np.all(np.abs(res.delta) <= 50.0 + 1e-9)
    # Minimal in the P metric: an independent solver (SLSQP) finds no smaller feasible δ.
    b = qp.rhs(w0, y0)
    ref = minimize(lambda d: 0.5 * d @ qp.H @ d, np.zeros(12), jac=lambda d: qp.H @ d,
                   constraints=[{"type": "ineq", "fun": lambda d: b - qp.A @ d, "jac": lambda d: -qp.A}],
                   bounds=[(-50, 50)] * 12, method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})
    assert ref.success
    cost = 0.5 * res.delta @ qp.H @ res.delta
    assert cost <= 0.5 * ref.x @ qp.H @ ref.x * (1 + 1e-6) + 1e-9


def test_infeasible_qp_falls_back_to_u_lqr(gains):
    # A foot almost unloaded (5 N < f_min = 20 N) and corrections bounded at 1e-3 m/s²:
    # no δ can restore f_min within the horizon.
    qp = cb.build_constraint_qp(gains, _limits(), DT, 0.03, 3, max_correction=1e-3)
    w0 = gains.wrenches_local.copy()
    w0[0, 2] = 5.0
    y0 = np.zeros(gains.model.n_state)
    u_lqr = gains.u_star - gains.K @ y0 + 0.3
    res = qp.solve(u_lqr, w0, y0)
    assert res.status == "fallback" and res.exitflag < 1
    assert np.array_equal(res.u, u_lqr)


def test_relaxed_form_never_falls_back_and_violates_only_by_its_slack(gains):
    """soft_weight ρ > 0: the problem the hard form gives up on has a solution."""
    w0 = gains.wrenches_local.copy()
    w0[0, 2] = 5.0
    y0 = np.zeros(gains.model.n_state)
    u_lqr = gains.u_star + 0.3
    hard = cb.build_constraint_qp(gains, _limits(), DT, 0.03, 1, max_correction=1.0)
    soft = cb.build_constraint_qp(gains, _limits(), DT, 0.03, 1, max_correction=1.0, soft_weight=10.0)
    assert hard.solve(u_lqr, w0, y0).status == "fallback"
    res = soft.solve(u_lqr, w0, y0)
    assert res.status == "relaxed" and res.exitflag == 1
    assert np.all(np.abs(res.delta) <= 1.0 + 1e-9)
    # It uses its bounded correction to reduce the violation (f_z is raised towards f_min).
    before = cb.wrench_violation(soft.limits, soft.prediction.predict(w0, y0, 0 * u_lqr)[0]).max()
    after = cb.wrench_violation(soft.limits, soft.prediction.predict(w0, y0, res.delta)[0]).max()
    assert after < before - 1.0
    # Feasible cases are unchanged: inactive, u_LQR exactly.
    assert soft.solve(u_lqr, gains.wrenches_local, y0).status == "inactive"


def test_barrier_form_is_the_hard_constraint_at_zero_and_lets_a_violation_recover(gains):
    hard = cb.build_constraint_qp(gains, _limits(), DT, 0.03, 3, max_correction=50.0)
    soft = cb.build_constraint_qp(gains, _limits(), DT, 0.03, 3, max_correction=50.0, barrier_time=0.02)
    np.testing.assert_array_equal(hard.decay, 1.0)
    np.testing.assert_allclose(soft.decay[:13], 1 - np.exp(-0.5))
    # Outside the cone now (ratio 0.2 > 0.15): the hard form needs the violation gone at
    # 10 ms, the barrier form only e^{-t/τ} of it.
    w0 = gains.wrenches_local.copy()
    w0[:, 0] = -0.2 * w0[:, 2]
    y0 = np.zeros(gains.model.n_state)
    u = gains.u_star.copy()
    r_hard, r_soft = hard.solve(u, w0, y0), soft.solve(u, w0, y0)
    assert r_soft.status == "active"
    assert np.linalg.norm(r_soft.delta) < np.linalg.norm(r_hard.delta) or r_hard.status == "fallback"


# --------------------------------------------------------------------------- LeafSystem


@pytest.fixture(scope="module")
def leaf():
    from pydrake.systems.framework import DiagramBuilder

    from bfc_drake.config.loading import load_scenario
    from bfc_drake.plant.assembly import assemble_plant
    from bfc_drake.plant.posture import initial_posture
    from bfc_drake.robot.humanoid import BASE_BODY, HUMANOID, make_controller_plant
    from bfc_drake.systems.constrained_balance_force import ConstrainedBalanceForceController

    s = load_scenario(SCENARIOS / "a_two_feet_push_constrained.yaml", ["record=false"])
    contacts = assemble_plant(DiagramBuilder(), s).contacts
    cp = make_controller_plant()
    posture = initial_posture(s, cp)
    builder = DiagramBuilder()
    ctrl = builder.AddNamedSystem("stabilizer", ConstrainedBalanceForceController(
        cp, HUMANOID.specs(["RF", "LF"]), BASE_BODY, posture.q, {n: g.stiffness for n, g in contacts.items()},
        {c.name: c.friction for c in s.contacts}, s.model_error, s.stabilizer, s.control_period))
    diagram = builder.Build()
    return diagram, ctrl, s


def _evaluate(leaf, wrenches, t, ctx=None):
    diagram, ctrl, _ = leaf
    ctx = diagram.CreateDefaultContext() if ctx is None else ctx
    ctx.SetTime(t)
    c = ctrl.GetMyMutableContextFromRoot(ctx)
    xs = ctrl.gains.x_star.as_array()
    ctrl.GetInputPort("com_state").FixValue(c, xs[:18])
    ctrl.GetInputPort("contact_states").FixValue(c, xs[18:])
    ctrl.GetInputPort("measured_wrenches").FixValue(c, np.asarray(wrenches).reshape(-1))
    u = ctrl.GetOutputPort("desired_contact_accelerations").Eval(c)
    log = ctrl.GetOutputPort("log_constraint_qp").Eval(c)
    return u, log


def test_leaf_system_ports_and_its_three_outcomes(leaf):
    _, ctrl, s = leaf
    g = ctrl.gains
    names_in = [ctrl.get_input_port(i).get_name() for i in range(ctrl.num_input_ports())]
    assert names_in == ["com_state", "contact_states", "measured_wrenches"]
    assert ctrl.HasOutputPort("desired_contact_accelerations") and ctrl.HasOutputPort("log_y_delta")
    assert ctrl.qp.limits[0].friction_limit == pytest.approx(1 - s.stabilizer.friction_margin)
    # At the reference, u_LQR = u* is feasible: the output is the paper's BFC exactly.
    u, log = _evaluate(leaf, g.wrenches_local, 0.25)
    y = blended_error(g, g.x_star, g.wrenches_local)
    np.testing.assert_array_equal(u, g.u_star - g.K @ y)
    assert log[0] == 0.0
    # Tangential forces at 0.2·f_z (outside the 0.15 cone): the QP corrects u.
    w = g.wrenches_local.copy()
    w[:, 0] = -0.2 * w[:, 2]
    u, log = _evaluate(leaf, w, 0.26)
    y = blended_error(g, g.x_star, w)
    delta = u - (g.u_star - g.K @ y)
    assert log[0] == 1.0 and np.abs(delta).max() == pytest.approx(log[1]) and log[1] > 0
    for wp in ctrl.qp.prediction.predict(w, y, delta)[ctrl.qp.prediction.steps >= 30]:
        assert cb.wrench_violation(ctrl.qp.limits, wp).max() <= 1e-6
    # An almost unloaded foot with a large tangential force: infeasible, u_LQR and an event.
    w = g.wrenches_local.copy()
    w[0, 2], w[0, 0] = 2.0, 1000.0
    ctx = leaf[0].CreateDefaultContext()
    c = ctrl.GetMyContextFromRoot(ctx)
    n_events, n_fallbacks = len(ctrl.events(c)), ctrl.stats(c)["qp_fallbacks"]
    u, log = _evaluate(leaf, w, 0.27, ctx)
    y = blended_error(g, g.x_star, w)
    np.testing.assert_array_equal(u, g.u_star - g.K @ y)
    assert log[0] == -1.0
    ev = ctrl.events(c)[n_events:]
    assert len(ev) == 1 and set(ev[0]) == {"time", "system", "kind", "detail"}
    assert ev[0]["kind"] == "qp_infeasible" and ev[0]["time"] == 0.27
    assert ctrl.stats(c)["qp_fallbacks"] == n_fallbacks + 1  # counted once per tick
    _evaluate(leaf, w, 0.27, ctx)  # the inputs fixed again: solved again, at the same time
    assert ctrl.stats(c)["qp_fallbacks"] == n_fallbacks + 1


def test_constrained_config_values_are_checked():
    from bfc_drake.config.errors import ScenarioError
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.config.schema import ConstrainedBalanceForceConfig

    path = SCENARIOS / "a_two_feet_push_constrained.yaml"
    s = load_scenario(path)
    assert isinstance(s.stabilizer, ConstrainedBalanceForceConfig)
    assert type(load_scenario(SCENARIOS / "a_two_feet_push.yaml").stabilizer).__name__ == "BalanceForceConfig"
    for field, value in [("friction_margin", 1.0), ("friction_margin", -0.1), ("min_normal_force", -1.0),
                         ("cop_margin", -0.001), ("cop_margin", 0.07), ("horizon", 0.0),
                         ("horizon_points", 0), ("prediction", "mpc"), ("max_correction", 0.0),
                         ("barrier_time", -0.01), ("friction_facets", 2), ("soft_weight", -1.0),
                         ("bfc.p_contact", 0.0), ("bfc.q_contact[0]", 0.0)]:
        with pytest.raises(ScenarioError, match=re.escape(f"field 'stabilizer.{field}'")):
            load_scenario(path, [f"stabilizer.{field}={value}"])


def test_design_failures_name_the_bfc_block():
    from bfc_drake.config.design_errors import design_error_fields
    from bfc_drake.config.schema import BalanceForceConfig, ConstrainedBalanceForceConfig
    from bfc_drake.math.lqr import WeightMatrixError

    e = WeightMatrixError("P is not positive definite")
    assert design_error_fields(e, BalanceForceConfig()) == ["stabilizer.p_contact"]
    assert design_error_fields(e, ConstrainedBalanceForceConfig()) == ["stabilizer.bfc.p_contact"]
    assert design_error_fields(RuntimeError("x"), ConstrainedBalanceForceConfig()) is None


# --------------------------------------------------------------------------- closed loop

def _simulate_scenario(name, *overrides):
    from bfc_drake.config.loading import load_scenario
    from bfc_drake.loop.simulate import run

    return run(load_scenario(SCENARIOS / f"{name}.yaml", ["record=false", *overrides]), None,
               progress=False)


@pytest.fixture(scope="module")
def constrained_a():
    return _simulate_scenario("a_two_feet_push_constrained").metrics


@pytest.mark.slow
def test_constrained_bfc_survives_scenario_a_with_its_cop_inside(constrained_a):
    m = constrained_a
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["stabilizer_stats"]["qp_active"] > 100  # it does act (measured 898 ticks)
    for c in m["contacts"].values():
        assert not c["lost_contact"]
        assert c["cop_margin_min_m"] >= 0.0  # the paper's BFC: -0.3 mm
        assert c["friction_ratio_max"] < 0.5  # measured 0.33; the paper's BFC: 0.51


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured: max friction ratio 0.33 (regularized plant; 0.27 on stiction; target 0.2): the "
    "QP keeps the predicted ratio at 0.15 but, during the push recovery, alternates between "
    "bounded corrections and infeasible ticks (fallback to u_LQR), whose spikes reach 0.33"))
def test_constrained_bfc_friction_ratio_at_most_0_2(constrained_a):
    for c in constrained_a["contacts"].values():
        assert c["friction_ratio_max"] <= 0.2


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured: the CoM does not settle within 5 mm before the end (6.1 mm at 5 s; max 79 mm "
    "against the paper's BFC's 52.5 mm): with the CoP held 1 cm inside the toe the push is "
    "stopped later, and the LQR's slowest mode (-0.53 /s) sets the return"))
def test_constrained_bfc_settles_within_3_s(constrained_a):
    t = constrained_a["com_settling_time_s"]
    assert t is not None and t <= 3.0


@pytest.mark.slow
def test_constrained_bfc_lateral_push_keeps_friction_below_0_8():
    """150 N along +y at 1 s (measured 0.17; the paper's BFC: RF at 1.00)."""
    m = _simulate_scenario("a_two_feet_push_constrained", "pushes[0].force=[0,150,0]",
                           "pushes[0].start=1.0").metrics
    assert m["completed"] and not m["fell"], m["fall_reason"]
    for c in m["contacts"].values():
        assert not c["lost_contact"]
        assert c["friction_ratio_max"] < 0.8  # measured 0.17


# Table II of the paper (as in tests/test_closed_loop.py); the target: ≤ 1.2× each.
PAPER_TABLE_II = {
    "b_four_table_push": {"RF": 0.31, "LF": 0.354, "RH": 0.372, "LH": 0.355},
    "c_four_noncoplanar_push": {"RF": 0.278, "LF": 0.193, "RH": 0.361, "LH": 0.359},
}


@pytest.fixture(scope="module", params=list(PAPER_TABLE_II))
def constrained_bc(request):
    return request.param, _simulate_scenario(f"{request.param}_constrained").metrics


@pytest.mark.slow
def test_constrained_bfc_survives_both_pushes_on_four_contacts(constrained_bc):
    _, m = constrained_bc
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["stabilizer_stats"]["qp_fallbacks"] == 0  # measured 0 in (b) and (c)
    assert m["com_error_max_m"] < 0.02  # measured 7.5 mm (b), 2.3 mm (c)
    for c in m["contacts"].values():
        assert not c["lost_contact"]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason=(
    "measured (regularized plant): (b) RF 0.31, LF 0.51, RH 0.55, LH 0.46 (the paper's BFC: "
    "0.77, 0.66, 0.92, 0.86); (c) RF 0.60, LF 0.46, RH 0.57, LH 1.01 (the panel hand slides, "
    "as with the paper's BFC) against 1.2x Table II's 0.19-0.37"))
def test_constrained_bfc_friction_within_1_2_table_ii(constrained_bc):
    name, m = constrained_bc
    for contact, bound in PAPER_TABLE_II[name].items():
        assert m["contacts"][contact]["friction_ratio_max"] <= 1.2 * bound
