"""The MPC BFC's row in `bfc-drake bench` and `bench --controllers` (issue 18 §3, "Cost").

One in-process `bfc-drake bench scenarios/a_two_feet_push.yaml --controllers bfc,mpc`
of 0.2 s: the MPC's re-plan is its own row (time per solve, one per `solve_period`),
the paper's BFC has none, and the two runs are compared as ratios. No wall-time
threshold is asserted: the timings are the machine's.
"""

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from bfc_drake import cli
from bfc_drake.config.loading import load_scenario
from bfc_drake.experiments import bench

ROOT = Path(__file__).resolve().parents[1]
BFC = ROOT / "scenarios" / "a_two_feet_push.yaml"
MPC = ROOT / "scenarios" / "a_two_feet_push_mpc.yaml"
DURATION = 0.2


@pytest.fixture(scope="module")
def bench_pair(tmp_path_factory):
    """(the report file, stdout) of one `bench --controllers bfc,mpc` run."""
    json_path = tmp_path_factory.mktemp("bench") / "bench.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(["bench", str(BFC), "--controllers", "bfc,mpc", "--duration", str(DURATION),
                         "--plant-steps", "5", "--json", str(json_path)])
    assert code == 0, out.getvalue()
    return json.loads(json_path.read_text()), out.getvalue()


def _reports(full: dict) -> dict:
    return {r["controller"]: r for r in full["scenarios"]}


@pytest.mark.slow
def test_mpc_row_only_for_the_mpc(bench_pair):
    full, stdout = bench_pair
    reports = _reports(full)
    assert list(reports) == ["bfc", "mpc"]
    assert reports["mpc"]["scenario"] == "a_two_feet_push_mpc"
    assert "mpc_solve" in reports["mpc"] and bench.MPC_SOLVE in reports["mpc"]["systems_ms"]
    assert "mpc_solve" not in reports["bfc"] and bench.MPC_SOLVE not in reports["bfc"]["systems_ms"]
    assert stdout.count("| MPC solve, per solve |") == 1
    summary = json.loads(stdout.strip().splitlines()[-1])["bench"]["scenarios"]
    assert "mpc_solve_ms" in summary[1] and "mpc_solve_ms" not in summary[0]


@pytest.mark.slow
def test_mpc_row_counts_every_solve(bench_pair):
    solve = _reports(bench_pair[0])["mpc"]["mpc_solve"]
    period = load_scenario(MPC).stabilizer.solve_period
    assert solve["callback"] == "stabilizer._replan"
    assert abs(solve["count"] - DURATION / period) <= 1
    assert solve["count"] == solve["solves"]  # the timer saw every solve the system counted
    assert 0 < solve["median"] <= solve["p99"] <= solve["max"]
    assert solve["solver"] == "daqp"
    assert 0 <= solve["fallback_fraction"] <= 1 and 0 <= solve["budget_hit_fraction"] <= 1
    outcomes = ("inactive", "active", "relaxed", "fallbacks", "nan_guards")
    assert sum(solve[k] for k in outcomes) == solve["solves"]
    # The solves that ran the QP, told apart by the log (one row per solve).
    assert solve["qp_solved"]["count"] == solve["active"] + solve["relaxed"] + solve["fallbacks"]


@pytest.mark.slow
def test_stabilizer_row_is_its_outputs(bench_pair):
    """The stabilizer's row is its outputs, the re-plan has its own per-tick row: its
    time per solve spread over the ticks (`test_profiling` checks the split exactly)."""
    report = _reports(bench_pair[0])["mpc"]
    rows, solve = report["systems_ms"], report["mpc_solve"]
    assert rows["stabilizer"]["mean"] > 0
    ticks_per_solve = report["steps_timed"] / solve["count"]
    np.testing.assert_allclose(rows[bench.MPC_SOLVE]["mean"] * ticks_per_solve, solve["mean"], rtol=1e-9)


@pytest.mark.slow
def test_controllers_compared_as_ratios(bench_pair):
    full, stdout = bench_pair
    comparison = full["comparisons"]["a_two_feet_push"]
    assert comparison["baseline"] == "bfc"
    runs = comparison["runs"]
    assert runs["bfc"]["wall_ratio"] == 1.0 and runs["bfc"]["median_step_ratio"] == 1.0
    for label, r in runs.items():
        assert r["realtime_factor"] > 0 and r["wall_per_simulated_s"] > 0, label
        assert r["cpu_per_simulated_s"] > 0 and 0 < r["cpu_share"], label
    assert runs["bfc"]["cpu_ratio"] == 1.0
    reports = _reports(full)
    expected = (reports["mpc"]["wall_time_s"] / reports["mpc"]["duration_s"]) / (
        reports["bfc"]["wall_time_s"] / reports["bfc"]["duration_s"])
    np.testing.assert_allclose(runs["mpc"]["wall_ratio"], expected)
    assert runs["mpc"]["mpc_solve_median_ms"] == reports["mpc"]["mpc_solve"]["median"]
    assert runs["bfc"]["mpc_solve_median_ms"] is None
    assert "### Controllers compared (ratios to bfc" in stdout


def test_solve_log_one_row_per_solve():
    """Each solve's status and iterations, once per solve, from the held log; zeros before
    the first."""
    rows = [[0, 0, 0, 0, 0], [0, 0, 0, 0, 1], [0, 0, 0, 0, 1], [1, 0.1, 0, 7, 2], [-1, 0, 0, 50, 3],
            [-1, 0, 0, 50, 3]]
    status, iterations = bench.solve_log({"stabilizer_log_mpc": np.array(rows, float)})
    np.testing.assert_array_equal(status, [0, 1, -1])
    np.testing.assert_array_equal(iterations, [0, 7, 50])
    assert bench.solve_log({})[0].size == 0
