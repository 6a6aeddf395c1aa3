"""The MPC BFC along a moving reference (issue 19 §1, `TrackingHorizonBalanceForceController`):
the horizon's rows shifted by the reference's wrench increments, the static MPC on a still
reference, the refusals, and scenario (d) with it closed-loop (`d_weight_shift_mpc.yaml`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from bfc_drake import cli
from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.diagram import build_diagram, set_initial_state
from bfc_drake.loop.simulate import run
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


def test_a_moving_reference_gives_increments_where_it_moves(weight_shift_mpc):
    _, _, h = weight_shift_mpc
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
    robot = h.station.robot_spec
    static = HorizonBalanceForceController(
        h.controller_plant, robot.specs(h.contact_names), robot.base_body, h.q0,
        {n: c.stiffness for n, c in h.contacts.items()}, {n: c.friction for n, c in h.contacts.items()},
        s.model_error, s.stabilizer,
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


def test_compare_takes_the_mpc_on_a_motion_with_contact_events():
    from bfc_drake.config.schema import HorizonBalanceForceConfig
    from bfc_drake.experiments.compare import controller_variants

    s = load_scenario(F)
    mpc = controller_variants(s, ("bfc", "mpc"))["mpc"]  # tuned by f_single_support_mpc.yaml
    assert isinstance(mpc.stabilizer, HorizonBalanceForceConfig) and mpc.motion == s.motion
    assert mpc.stabilizer.bfc == s.stabilizer
    assert mpc.stabilizer == load_scenario(str(ROOT / "scenarios" / "f_single_support_mpc.yaml")).stabilizer


# --------------------------------------------------------------------------- scenario (d) with the MPC


@pytest.fixture(scope="module")
def weight_shift_mpc():
    """(d) with the MPC in full: (metrics, log, the diagram's handles)."""
    r = run(load_scenario(D_MPC), out_dir=None, record=False, progress=False)
    return r.metrics, r.log, r.handles


def test_d_mpc_stands_and_tracks(weight_shift_mpc):
    m, _, _ = weight_shift_mpc
    assert m["completed"] and not m["fell"]
    assert m["motion"]["com_error_rms_m"] <= 0.005 and m["motion"]["com_error_max_m"] <= 0.010
    for name, c in m["contacts"].items():
        assert c["slip_final_m"] < 0.001, (name, c["slip_final_m"])


def test_d_mpc_plans_along_the_reference_and_never_falls_back(weight_shift_mpc):
    m, log, _ = weight_shift_mpc
    stats = m["stabilizer_stats"]
    assert stats["solves"] == 600 and stats["mpc_fallbacks"] == 0 and stats["nan_guards"] == 0
    assert stats["mpc_active"] > 100  # the moving reference's rows bind
    status = log["stabilizer_log_mpc"][:, 0]
    assert np.any(status == 1.0)


def test_d_light_foot_holds_without_the_squeeze(weight_shift_mpc, weight_shift):
    """In the hold at 80 % (2.0–3.0 s) the right foot carries 79 N. With the torque layer's
    leaky reference and the load-weighted splits, both the MPC and the tracking BFC keep its
    friction ratio below 0.25 (measured 0.05 each; with the plain integral the BFC kept a
    40-70 N squeeze there, 0.54, and the MPC 0.37: docs/results/moving_references.md)."""
    _, log, _ = weight_shift_mpc
    _, _, bfc_log = weight_shift

    def hold_max(lg):
        t = lg["t"]
        return lg["friction_ratio"][(t >= 2.0) & (t < 3.0), 0].max()

    mpc, bfc = hold_max(log), hold_max(bfc_log)
    assert mpc < 0.25 and bfc < 0.25, (mpc, bfc)


def test_d_mpc_friction(weight_shift_mpc):
    """Every contact's friction ratio at most 0.3 (measured 0.12; 0.79 with the least-norm splits)."""
    m, _, _ = weight_shift_mpc
    for name, c in m["contacts"].items():
        assert c["friction_ratio_max"] <= 0.3, (name, c["friction_ratio_max"])


def test_d_mpc_cop_margins(weight_shift_mpc):
    """Every CoP at least 10 mm inside its sole (measured 48 mm; with the torque layer's plain
    reference integral the light foot's CoP reached its edge, -0.6 mm)."""
    m, _, _ = weight_shift_mpc
    for name, c in m["contacts"].items():
        assert c["cop_margin_min_m"] >= 0.010, (name, c["cop_margin_min_m"])


@pytest.mark.xfail(strict=True, reason="measured 0.120 of the weight (LF): the share's error is the "
                   "tracking BFC's (0.120)")
def test_d_mpc_normal_forces_follow_the_static_share(weight_shift_mpc):
    m, _, _ = weight_shift_mpc
    for name, c in m["motion"]["contacts"].items():
        assert c["normal_force_share_error_max_fraction"] <= 0.10, (name, c)


# --------------------------------------------------------------------------- contact events


F_MPC = str(ROOT / "scenarios" / "f_single_support_mpc.yaml")


@pytest.fixture(scope="module")
def single_support():
    """(f) with the MPC in full: (scenario, handles, metrics)."""
    s = load_scenario(F_MPC)
    r = run(s, out_dir=None, record=False, progress=False)
    return s, r.handles, r.metrics


def test_one_horizon_qp_per_contact_set_each_the_transition_gains_design(single_support):
    """(f)'s sets: both feet, then the left foot alone. Each QP's design is the static design of
    that sub-model where the set first holds: its K is the transition gains' K there on the
    set's rows and columns (the gains the tracking BFC runs)."""
    from bfc_drake.bfc.motion.horizon_phases import sub_model_design_at
    from bfc_drake.bfc.motion.transition_gains import _input_rows, _state_columns

    _, h, _ = single_support
    st = h.stabilizer
    names = h.contact_names
    assert [tuple(names[i] for i in k) for k in st.sets.phases] == [("RF", "LF"), ("LF",)]
    for idx, phase in st.sets.phases.items():
        ny = 12 + 12 * len(idx)
        assert phase.qp.n_contacts == len(idx) and phase.qp.prediction.Phi.shape == (ny, ny)
        K = st.gain_schedule.gain(phase.design_time)
        K_set = K[np.ix_(_input_rows(idx), _state_columns(idx))]
        design = sub_model_design_at(st.reference, st.sets._weights, idx, phase.design_time)
        np.testing.assert_allclose(design.K, K_set, rtol=1e-6, atol=1e-6 * np.abs(K_set).max())


def test_the_rows_follow_the_schedule_over_the_horizon(single_support):
    """From 0.5 s before the right foot's switch: its normal row relaxed to half its reference
    load where that is below f_min, all its rows dropped where its gains blend out or it is
    out of the model; the left foot's rows untouched."""
    from bfc_drake.bfc.mpc import BIG

    s, h, _ = single_support
    st = h.stabilizer
    sched = st.reference.schedule
    lift = next(e for e in sched.events if e.action == "remove")
    unloaded = lift.boundaries[1]  # the switch begins
    tau = unloaded - 0.5
    both = st.sets.phase_for(st.sets.in_model(tau))
    assert both.contacts == (0, 1)
    times = tau + st.layout.node_period * np.arange(1, st.layout.nodes + 1)
    fz = st.table.field_at("wrenches_local", times)[:, :, 2]
    off = st.sets.schedule_rhs_offset(both, tau, fz)
    f_min = s.stabilizer.min_normal_force
    dropped = relaxed = 0
    for j, t in enumerate(times):
        ph = sched.phases(t)[0]
        rf_rows, lf_rows = both.contact_rows[0][j], both.contact_rows[1][j]
        assert not np.any(off[lf_rows])
        if ph.beta > 0 or not ph.in_model:
            assert np.all(off[rf_rows] >= BIG)
            dropped += 1
            continue
        normal = both.normal_rows[0][j]
        expect = both.normal_scale[0] * max(0.0, f_min - 0.5 * fz[j, 0])
        assert off[normal] == pytest.approx(expect, abs=1e-9)
        relaxed += expect > 0
        assert not np.any(np.delete(off[rf_rows], np.flatnonzero(rf_rows == normal)))
    assert dropped >= 5 and relaxed >= 3, (dropped, relaxed)


def test_in_single_support_the_plan_is_the_stance_foots_and_zero_on_the_free_one(single_support):
    _, h, _ = single_support
    st = h.stabilizer
    lift = next(e for e in st.reference.schedule.events if e.action == "remove")
    tau = lift.boundaries[3] + 0.2  # risen: the left foot alone
    n = len(h.contact_names)
    w = st.table.at(tau).wrenches_local.copy()
    w[1, 0] += 0.6 * w[1, 2]  # the stance foot past its 0.4 μ pyramid: the MPC acts
    y = np.zeros(12 + 12 * n)
    p = st.phase_problem(tau, w, y)
    assert p.qp is st.sets.phases[(1,)].qp and p.wrenches.shape == (1, 6) and p.y.shape == (24,)
    sol = p.qp.solve(p.wrenches, p.y, wrench_increments=p.increments, rhs_offset=p.rhs_offset)
    assert sol.status in ("active", "relaxed") and np.abs(sol.plan).max() > 1e-3
    full = p.to_full(sol.plan)
    assert full.shape == (st.layout.nodes, 6 * n)
    assert not np.any(full[:, 0:6])  # the free right foot: its free-contact task alone
    np.testing.assert_array_equal(full[:, 6:12], sol.plan)


def test_f_mpc_stands(single_support):
    """(f) with the MPC stands to the end, nothing sliding, the put-back foot where it landed
    (measured: slip since its join 0.10 mm, no plan relaxed, none fell back). The light
    contact's friction rows are dropped (`light_contact_load` 0.9): with them, and (d)'s
    light-contact settings, the plan diverged at 3.0-3.7 s; without those settings it fell
    at 9.83 s, after the touch-down."""
    _, _, m = single_support
    assert not m["fell"] and m["completed"], m["fall_reason"]
    assert m["verdict"] == "stood"
    assert m["motion"]["contact_events"][1]["slip_since_join_max_m"] <= 0.001
    assert m["motion"]["com_error_max_m"] <= 0.010
    stats = m["stabilizer_stats"]
    assert stats["mpc_fallbacks"] == 0 and stats["mpc_active"] > 0


def test_f_mpc_friction_ratio_within_the_target(single_support):
    """Every contact's friction ratio ≤ 0.7 while in the model (measured: RF 0.535; 0.73 with the
    regulator's CoP regions 2 cm inside the soles, a 10 ms transient at 15 N after the join)."""
    _, _, m = single_support
    assert all(c["friction_ratio_max"] <= 0.7 for c in m["contacts"].values())


E_MPC = str(ROOT / "scenarios" / "e_hand_on_table_mpc.yaml")


@pytest.fixture(scope="module")
def hand_on_table_mpc(scenario_run):
    _, metrics, log = scenario_run(E_MPC, "e_mpc")
    return metrics, log


def test_e_mpc_puts_the_hand_down_loads_it_and_holds_the_com(hand_on_table_mpc):
    """(e) with the MPC: the hand's targets (peak ≤ 1.5 × load + 20 N, slip ≤ 1 mm), its 20 %
    load, and the CoM within 10 mm outside the push (measured 4.4 mm)."""
    m, log = hand_on_table_mpc
    assert not m["fell"] and m["completed"], m["fall_reason"]
    add, remove = m["motion"]["contact_events"]
    assert add["joined_s"] is not None and remove["end_s"] is not None
    assert add["load_at_ramp_end_n"] == pytest.approx(0.2 * m["motion"]["weight_n"], rel=0.15)
    assert add["touch_down_peak_n"] <= 1.5 * add["load_at_ramp_end_n"] + 20.0
    assert add["slip_since_join_max_m"] <= 0.001
    t = log["t"]
    push = (t >= 4.8) & (t <= 5.8)
    assert np.linalg.norm(log["com_error"][~push], axis=1).max() <= 0.010
    stats = m["stabilizer_stats"]
    assert stats["mpc_fallbacks"] == 0 and stats["mpc_active"] > 0


def test_e_mpc_friction_ratio_within_the_target_outside_the_push(hand_on_table_mpc):
    """Every contact's friction ratio ≤ 0.7 outside the push and the 0.9 s after it (measured 0.49
    at most, the left hand), and none slides."""
    from push_windows import friction_ratio_max_outside

    m, log = hand_on_table_mpc
    assert max(friction_ratio_max_outside(log, 4.8, 5.8).values()) <= 0.7
    assert m["verdict"] == "stood"


@pytest.mark.xfail(strict=True, reason="measured: friction 0.80 of mu (0.5 asked), the right foot's in the "
                   "push (the tracking BFC alone: 0.84)")
def test_e_mpc_friction_within_half_mu(hand_on_table_mpc):
    m, _ = hand_on_table_mpc
    assert all(c["friction_ratio_max"] <= 0.5 * c["friction"] for c in m["contacts"].values())
