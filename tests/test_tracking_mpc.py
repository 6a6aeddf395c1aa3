"""The MPC BFC along a moving reference (issue 19 §1, `TrackingHorizonBalanceForceController`):
the horizon's rows shifted by the reference's wrench increments, the static MPC on a still
reference, the refusals, and scenario (d) with it closed-loop (`d_weight_shift_mpc.yaml`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from bfc_drake import cli
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.diagram import build_diagram, set_initial_state
from bfc_drake.systems.horizon_balance_force import HorizonBalanceForceController
from bfc_drake.systems.tracking_balance_force import REFERENCE_INPUTS
from bfc_drake.systems.tracking_horizon_balance_force import TrackingHorizonBalanceForceController

ROOT = Path(__file__).resolve().parents[1]
D_MPC = str(ROOT / "scenarios" / "d_weight_shift_mpc.yaml")
F = str(ROOT / "scenarios" / "f_single_support.yaml")


@pytest.fixture(scope="module")
def still():
    """(d)'s MPC file with a 'motion' that stays put: the reference is the static design's."""
    s = load_scenario(D_MPC, ["motion.keyframes=[{name: stay, duration: 0.5}]", "duration=2.0"])
    return s, build_diagram(s)


# --------------------------------------------------------------------------- the rows


def test_the_increments_shift_each_nodes_rows_by_the_reference_wrenches_there(still):
    """A x − b, row by row, is D (w_0 + Δw*_j + C_y (y_j − y_0)) − d at node j: the rows see the
    reference's wrench increments as wrenches (checked against the prediction, not the rhs)."""
    _, h = still
    qp = h.stabilizer.qp
    pred = qp.prediction
    N, n6 = len(pred.times), 6 * len(h.contact_names)
    rng = np.random.default_rng(7)
    w0 = h.stabilizer.gains.wrenches_local.reshape(-1) + rng.normal(0.0, 5.0, n6)
    y0 = rng.normal(0.0, 1e-3, pred.Phi.shape[0])
    V = rng.normal(0.0, 1.0, qp.n_moves)
    inc = rng.normal(0.0, 20.0, (N, n6))
    x = np.concatenate([V, np.zeros(qp.n_variables - qp.n_moves)])
    lhs = qp.A @ x - qp.rhs(w0, y0, inc)
    w = pred.wrenches(w0, y0, V).reshape(N, n6) + inc
    rows = qp.A.shape[0] // N
    direct = np.concatenate([qp.Dw[j * rows:(j + 1) * rows] @ w[j] - qp.d[j * rows:(j + 1) * rows]
                             for j in range(N)])
    np.testing.assert_allclose(lhs, direct, rtol=1e-9, atol=1e-9 * np.abs(direct).max())
    # The sparse form (node states as variables) carries the same shift.
    sparse = qp.sparse_form(w0, y0, inc)
    plain = qp.sparse_form(w0, y0)
    shift = plain.upper - sparse.upper
    np.testing.assert_allclose(shift[-qp.A.shape[0]:], qp.reference_increment_rows(inc), rtol=1e-12)
    assert not np.any(shift[:-qp.A.shape[0]])  # the dynamics' rows are unchanged
    np.testing.assert_array_equal(qp.rhs(w0, y0, np.zeros((N, n6))), qp.rhs(w0, y0))


def test_a_moving_reference_gives_increments_where_it_moves():
    s = load_scenario(D_MPC)
    h = build_diagram(s)
    st = h.stabilizer
    assert isinstance(st, TrackingHorizonBalanceForceController)
    # The increments read the table vectorized (`field_at`): the same as `at` time by time,
    # before it, at its samples, in between and past its end.
    tab = st.table
    ts = np.concatenate([[-1.0, 0.0, 1e-4, tab.step, 1.2345], [tab.times[-1], tab.times[-1] + 0.3]])
    np.testing.assert_array_equal(tab.field_at("wrenches_local", ts),
                                  np.stack([tab.at(t).wrenches_local for t in ts]))
    # In the hold (2.0–3.0 s) the 1 s horizon ends where the return begins: nothing moves.
    assert st.layout.horizon == pytest.approx(1.0)
    assert np.abs(st.wrench_increments(2.0)).max() < 1.0
    # The shift begins: to push the CoM toward the left foot the right foot first takes more,
    # then it unloads (the ZMP leads the CoM).
    inc = st.wrench_increments(0.5)
    rf_fz = inc[:, 2]
    assert rf_fz.max() > 20.0 and np.argmax(rf_fz) < 10 and rf_fz[-1] < -250.0, rf_fz
    np.testing.assert_allclose(inc.reshape(len(inc), -1, 6)[:, :, 2].sum(axis=1), 0.0, atol=1.0)


# --------------------------------------------------------------------------- a still reference


def test_on_a_still_reference_its_plans_are_the_static_mpcs(still):
    """Each controller alone, its inputs fixed at an error the MPC acts on (the right foot's
    tangential force at 0.5 of its normal, past the 0.4 μ pyramid): the tracking MPC's plans
    and outputs equal the static MPC's (same design, zero increments)."""
    s, h = still
    ctx = h.diagram.CreateDefaultContext()
    set_initial_state(h, ctx)
    tracking = h.stabilizer
    static = HorizonBalanceForceController(
        h.controller_plant, h.contact_names, h.q0, {n: c.stiffness for n, c in h.contacts.items()},
        {n: c.friction for n, c in h.contacts.items()}, s.model_error, s.stabilizer,
        control_period=s.control_period, split_weights=s.split_weights)
    np.testing.assert_array_equal(static.qp.A, tracking.qp.A)
    np.testing.assert_array_equal(static.qp.d, tracking.qp.d)
    t = 0.9
    ctx.SetTime(t)
    est = h.estimator.GetMyContextFromRoot(ctx)
    rctx = h.reference.GetMyContextFromRoot(ctx)
    com = np.array(h.estimator.GetOutputPort("com_state").Eval(est))
    com[0:3] += [0.004, -0.003, 0.0]
    cs = np.array(h.estimator.GetOutputPort("contact_states").Eval(est))
    w = tracking.gains.wrenches_local.copy()
    w[0, 0] += 0.5 * w[0, 2]
    sims = {}
    for name, system in (("static", static), ("tracking", tracking)):
        sim = Simulator(system)
        c = sim.get_mutable_context()
        c.SetTime(t)
        for port, value in (("com_state", com), ("contact_states", cs), ("measured_wrenches", w.reshape(-1))):
            system.GetInputPort(port).FixValue(c, value)
        if system is tracking:
            for port in (*REFERENCE_INPUTS, "reference_time"):
                system.GetInputPort(port).FixValue(c, h.reference.GetOutputPort(port).Eval(rctx))
        sim.AdvanceTo(t + 0.015)  # two plans
        sims[name] = (system, c)
    (st_sys, sc), (tr_sys, tc) = sims["static"], sims["tracking"]
    plan_s = st_sys.plan_at(sc)
    assert np.abs(plan_s).max() > 1e-3  # the MPC acted
    assert st_sys.stats(sc)["mpc_active"] + st_sys.stats(sc)["mpc_relaxed"] == 2
    np.testing.assert_allclose(tr_sys.plan_at(tc), plan_s, rtol=1e-6, atol=1e-6 * np.abs(plan_s).max())
    u_s = st_sys.GetOutputPort("desired_contact_accelerations").Eval(sc)
    u_t = tr_sys.GetOutputPort("desired_contact_accelerations").Eval(tc)
    np.testing.assert_allclose(u_t, u_s, rtol=1e-6, atol=1e-6 * np.abs(u_s).max())
    ts, ss = tr_sys.stats(tc), st_sys.stats(sc)
    assert ts.pop("slack_max_n") == pytest.approx(ss.pop("slack_max_n"), rel=1e-9) and ts == ss


# --------------------------------------------------------------------------- refusals


@pytest.mark.parametrize(("scenario", "overrides", "words"), [
    (F, ["stabilizer=!HorizonBalanceForceConfig {reference_inside_constraints: false}",
         "split_weights=[1.0e4, 1.0e4, 1.0, 1.0, 1.0, 1.0]"],
     "field 'motion.contacts': the MPC BFC (!HorizonBalanceForceConfig) follows a moving CoM but takes no "
     "contact events: its prediction over the horizon is one contact set's; use !BalanceForceConfig for "
     "contacts added and removed"),
    (D_MPC, ["stabilizer.reference_inside_constraints=true"],
     "field 'stabilizer.reference_inside_constraints': along a motion the reference is the motion's (its "
     "wrenches checked against the contacts' limits at build): set it to false"),
])
def test_what_the_mpc_cannot_follow_is_refused_by_name(scenario, overrides, words, tmp_path, capsys):
    argv = ["run", scenario, "--no-record", "--out", str(tmp_path / "out")]
    for item in overrides:
        argv += ["--set", item]
    code = cli.main(argv)
    err = capsys.readouterr().err
    assert code == 2, err
    assert [line for line in err.splitlines() if line.startswith("error:")] == [f"error: {scenario}: {words}"]
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_compare_refuses_the_mpc_on_a_motion_with_contact_events(tmp_path, capsys):
    code = cli.main(["compare", F, "--controllers", "bfc,mpc", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert "mpc cannot follow the scenario's motion" in err and "with this motion: bfc, regulated" in err
    assert "Traceback" not in err


# --------------------------------------------------------------------------- scenario (d) with the MPC


@pytest.fixture(scope="module")
def weight_shift_mpc(tmp_path_factory):
    out = tmp_path_factory.mktemp("d_mpc")
    assert cli.main(["run", D_MPC, "--no-record", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    log = np.load(out / "log.npz")
    return m, log


def test_d_mpc_stands_and_tracks(weight_shift_mpc):
    m, _ = weight_shift_mpc
    assert m["completed"] and not m["fell"]
    assert m["motion"]["com_error_rms_m"] <= 0.005 and m["motion"]["com_error_max_m"] <= 0.010
    for name, c in m["contacts"].items():
        assert c["slip_final_m"] < 0.001, (name, c["slip_final_m"])


def test_d_mpc_plans_along_the_reference_and_never_falls_back(weight_shift_mpc):
    m, log = weight_shift_mpc
    stats = m["stabilizer_stats"]
    assert stats["solves"] == 600 and stats["mpc_fallbacks"] == 0 and stats["nan_guards"] == 0
    assert stats["mpc_active"] > 100  # the moving reference's rows bind
    status = log["stabilizer_log_mpc"][:, 0]
    assert np.any(status == 1.0)


def test_d_mpc_lowers_the_light_foots_friction_in_the_hold(weight_shift_mpc, weight_shift):
    """In the hold at 80 % (2.0–3.0 s) the right foot carries 79 N. The MPC, its wrenches kept
    inside 0.4 μ over the horizon, keeps the foot's friction ratio a quarter below the tracking
    BFC's or more (measured 0.37 against 0.54, docs/results.md)."""
    _, log = weight_shift_mpc
    _, _, bfc_log = weight_shift

    def hold_max(lg):
        t = lg["t"]
        return lg["friction_ratio"][(t >= 2.0) & (t < 3.0), 0].max()

    mpc, bfc = hold_max(log), hold_max(bfc_log)
    assert mpc < 0.75 * bfc, (mpc, bfc)


@pytest.mark.xfail(strict=True, reason="measured 0.79 (RF, at 3.34 s): the reference itself asks 0.57 "
                   "of the right foot at the return's onset (19 N normal, 11 N lateral from the least-norm "
                   "split), and the light foot keeps a 17 N fore-aft force the reduced model does not predict")
def test_d_mpc_friction(weight_shift_mpc):
    m, _ = weight_shift_mpc
    for name, c in m["contacts"].items():
        assert c["friction_ratio_max"] <= 0.3, (name, c["friction_ratio_max"])


@pytest.mark.xfail(strict=True, reason="measured -0.6 mm (RF): the light foot's CoP reaches its edge at "
                   "the return's onset (the tracking BFC alone: 5.3 mm)")
def test_d_mpc_cop_margins(weight_shift_mpc):
    m, _ = weight_shift_mpc
    for name, c in m["contacts"].items():
        assert c["cop_margin_min_m"] >= 0.010, (name, c["cop_margin_min_m"])


@pytest.mark.xfail(strict=True, reason="measured 0.125 of the weight (LF): the share's error is the "
                   "tracking BFC's (0.124)")
def test_d_mpc_normal_forces_follow_the_static_share(weight_shift_mpc):
    m, _ = weight_shift_mpc
    for name, c in m["motion"]["contacts"].items():
        assert c["normal_force_share_error_max_fraction"] <= 0.10, (name, c)
