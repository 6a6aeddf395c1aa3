"""`HorizonBalanceForceController`, the MPC BFC in the loop, and its scenario fields.

At rest no constraint binds: its u is the paper's BFC's, bit for bit, over a closed-loop
run. A spent solver budget falls back to the paper's BFC with events, and the run goes
on. Bad fields, and work that grows with one number, are refused by name before any
work. The closed-loop targets of issue 18 for the MPC are strict xfails with the
measured numbers (docs/results/mpc.md, "The MPC BFC").
"""

import dataclasses as dc
from pathlib import Path

import numpy as np
import pytest

from bfc_drake import cli
from bfc_drake.config.loading import load_scenario
from bfc_drake.config.schema import BalanceForceConfig, HorizonBalanceForceConfig
from bfc_drake.loop.simulate import run

ROOT = Path(__file__).resolve().parents[1]
MPC_A = ROOT / "scenarios" / "a_two_feet_push_mpc.yaml"


def _error_lines(capsys, argv):
    code = cli.main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, [line for line in err.splitlines() if line.startswith("error:")], err


def test_the_scenario_file_loads_as_the_mpc_bfc():
    s = load_scenario(MPC_A)
    assert isinstance(s.stabilizer, HorizonBalanceForceConfig)
    assert isinstance(s.stabilizer.bfc, BalanceForceConfig)
    assert s.stabilizer.nodes * s.stabilizer.node_period >= 1.0  # a horizon of at least 1 s


def test_at_rest_its_u_is_the_papers_bfc_bit_for_bit():
    """(a) before its push, the MPC around the paper's own reference: every plan is v = 0
    (inactive), and u, the torques and the state equal the paper's BFC's exactly."""
    s = load_scenario(MPC_A)
    s = dc.replace(s, duration=0.3, stabilizer=dc.replace(s.stabilizer, reference_inside_constraints=False))
    paper = dc.replace(s, stabilizer=s.stabilizer.bfc)
    mpc_run, bfc_run = (run(x, out_dir=None, record=False, progress=False) for x in (s, paper))
    status = mpc_run.log["stabilizer_log_mpc"][:, 0]
    assert np.all(status == 0.0)
    for key in ("u", "tau", "q", "v", "wrench_true"):
        np.testing.assert_array_equal(mpc_run.log[key], bfc_run.log[key], err_msg=key)
    assert mpc_run.metrics["stabilizer_stats"]["solves"] == 30  # every 10 ms from t = 0 to 0.29 s


def test_a_spent_budget_falls_back_to_the_papers_bfc_and_the_run_goes_on():
    s = load_scenario(MPC_A)
    s = dc.replace(s, duration=0.7, stabilizer=dc.replace(s.stabilizer, max_iterations=1))
    r = run(s, out_dir=None, record=False, progress=False)
    assert r.metrics["completed"] and not r.metrics["fell"]
    kinds = {e["kind"] for e in r.metrics["events"]}
    assert "mpc_fallback" in kinds
    stats = r.metrics["stabilizer_stats"]
    assert stats["mpc_fallbacks"] > 0 and stats["mpc_active"] == stats["mpc_relaxed"] == 0
    status = r.log["stabilizer_log_mpc"][:, 0]
    assert set(np.unique(status)) <= {0.0, -1.0}


@pytest.mark.parametrize(("override", "field"), [
    ("stabilizer.nodes=1000000", "stabilizer.nodes"),
    ("stabilizer.nodes=0", "stabilizer.nodes"),
    ("stabilizer.moves=26", "stabilizer.moves"),
    ("stabilizer.node_period=0.0405", "stabilizer.node_period"),
    ("stabilizer.solve_period=0.05", "stabilizer.solve_period"),
    ("stabilizer.solve_period=0.0015", "stabilizer.solve_period"),
    ("stabilizer.solver=cvxopt", "stabilizer.solver"),
    ("stabilizer.max_iterations=1e9", "stabilizer.max_iterations"),
    ("stabilizer.max_correction=0", "stabilizer.max_correction"),
    ("stabilizer.slack_quadratic=0", "stabilizer.slack_quadratic"),
    ("stabilizer.friction_margin=1.0", "stabilizer.friction_margin"),
    ("stabilizer.friction_facets=1000", "stabilizer.friction_facets"),
    ("stabilizer.cop_margin=0.07", "stabilizer.cop_margin"),
    ("stabilizer.light_contact_load=1.0", "stabilizer.light_contact_load"),
    ("stabilizer.light_contact_load=-0.1", "stabilizer.light_contact_load"),
    ("stabilizer.bfc.p_contact=-1", "stabilizer.bfc.p_contact"),
])
def test_bad_fields_are_refused_by_name(tmp_path, capsys, override, field):
    code, lines, err = _error_lines(capsys, ["run", MPC_A, "--no-record", "--out", tmp_path / "out",
                                             "--set", override])
    assert code == 2, err
    assert len(lines) == 1 and f"field '{field}'" in lines[0], err
    assert "Traceback" not in err and not (tmp_path / "out").exists()


def test_a_qp_too_large_to_hold_is_refused_before_any_work(tmp_path, capsys):
    """400 nodes, 100 moves and 64 facets on scenario (b)'s four contacts: 110 400 rows ×
    4 000 variables, refused naming its size (two contacts, 13 rows a contact: accepted)."""
    big = tmp_path / "big_mpc.yaml"
    big.write_text(f"base: {ROOT / 'scenarios' / 'b_four_table_push.yaml'}\nname: big_mpc\n"
                   "stabilizer: !HorizonBalanceForceConfig\n"
                   "  {nodes: 400, moves: 100, node_period: 0.02, solve_period: 0.02, friction_facets: 64}\n")
    code, lines, err = _error_lines(capsys, ["run", big, "--no-record", "--out", tmp_path / "out"])
    assert code == 2, err
    assert len(lines) == 1 and "field 'stabilizer.nodes'" in lines[0] and "entries" in lines[0], err
    assert not (tmp_path / "out").exists()


@pytest.fixture(scope="module")
def scenario_a_mpc():
    """Scenario (a) with the MPC BFC, its whole 5 s (about 6 s of wall time)."""
    return run(load_scenario(MPC_A), out_dir=None, record=False, progress=False).metrics


def test_scenario_a_mpc_survives_within_the_com_bound(scenario_a_mpc):
    """Met: it stands, the CoM within 60 mm (measured 54.9 mm), nothing slides (0.73 mm)."""
    m = scenario_a_mpc
    assert m["completed"] and not m["fell"] and m["verdict"] == "stood"
    assert m["com_error_max_m"] <= 0.060
    assert max(c["slip_max_m"] for c in m["contacts"].values()) < 1e-3


@pytest.mark.xfail(strict=True, reason="issue 18 target for the MPC BFC in (a): max friction ratio <= 0.176 "
                   "(the paper's); measured 0.272 / 0.271 (RF / LF), from 0.324 with the regulated BFC alone")
def test_scenario_a_mpc_friction_is_the_papers(scenario_a_mpc):
    assert max(c["friction_ratio_max"] for c in scenario_a_mpc["contacts"].values()) <= 0.176


@pytest.mark.xfail(strict=True, reason="issue 18 target for the MPC BFC in (a): settled within 5 mm <= 3 s "
                   "after the push (t <= 3.5 s); measured 4.20 s")
def test_scenario_a_mpc_settles_within_3_s_of_the_push(scenario_a_mpc):
    assert scenario_a_mpc["com_settling_time_s"] is not None
    assert scenario_a_mpc["com_settling_time_s"] <= 0.5 + 3.0


@pytest.mark.xfail(strict=True, reason="issue 18 target for the MPC BFC in (a): every CoP margin >= 0; "
                   "measured -0.19 / -0.18 mm (RF / LF: the soles reach their toe edge while braking)")
def test_scenario_a_mpc_keeps_every_cop_inside(scenario_a_mpc):
    assert min(c["cop_margin_min_m"] for c in scenario_a_mpc["contacts"].values()) >= 0.0
