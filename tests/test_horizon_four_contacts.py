"""The MPC BFC (`HorizonBalanceForceController`) on the paper's four-contact scenarios (b)
and (c), `scenarios/{b,c}_*_mpc.yaml`, their whole 4 s (issue 18 §3).

Met: each stands, no contact slides and the final slip is under 1 mm. Not met: every
contact within 1.25× its Table II value; strict xfails carry the measured numbers
(docs/results/mpc.md, "The MPC BFC in (b) and (c)").
"""

from pathlib import Path

import pytest

from bfc_drake.batch.claims import SLIP_FINAL_MAX_M, TABLE_II
from bfc_drake.config.loading import load_scenario
from bfc_drake.config.schema import HorizonBalanceForceConfig
from bfc_drake.loop.simulate import run

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
FILES = {"b": SCENARIOS / "b_four_table_push_mpc.yaml", "c": SCENARIOS / "c_four_noncoplanar_push_mpc.yaml"}
TABLE_II_FACTOR = 1.25  # issue 18: every contact <= 1.25x its Table II value


def _metrics(key):
    """The metrics of the file's whole run (the module fixtures run each file once)."""
    scenario = load_scenario(FILES[key])
    assert isinstance(scenario.stabilizer, HorizonBalanceForceConfig)
    return run(scenario, out_dir=None, record=False, progress=False).metrics


@pytest.fixture(scope="module")
def run_b():
    return "b", _metrics("b")


@pytest.fixture(scope="module")
def run_c():
    return "c", _metrics("c")


@pytest.fixture(params=["b", "c"])
def mpc_run(request):
    return request.getfixturevalue(f"run_{request.param}")


def test_mpc_stands_without_slip(mpc_run):
    """Met: no fall, no lost contact, nothing slid, final slip < 1 mm on every contact
    (measured: (b) at most 0.75 mm, LH; (c) 0.88 mm, the panel hand LH)."""
    key, m = mpc_run
    assert m["completed"] and not m["fell"] and m["verdict"] == "stood", (key, m["verdict"])
    for name, c in m["contacts"].items():
        assert not c["slid"] and not c["lost_contact"], (key, name)
        assert c["slip_final_m"] < SLIP_FINAL_MAX_M, (key, name, c["slip_final_m"])
    assert m["stabilizer_stats"]["mpc_fallbacks"] == 0 and m["stabilizer_stats"]["nan_guards"] == 0


def _over_table_ii(key, m):
    """{contact: its max friction ratio} of the contacts above 1.25x Table II."""
    return {n: round(c["friction_ratio_max"], 3) for n, c in m["contacts"].items()
            if c["friction_ratio_max"] > TABLE_II_FACTOR * TABLE_II[key][n]}


@pytest.mark.xfail(strict=True, reason="issue 18 target for the MPC BFC: every contact <= 1.25x Table II "
                   "(b: RF 0.39, LF 0.44, RH 0.47, LH 0.44); measured RF 0.63, LF 0.64, RH 0.70, LH 0.61 "
                   "(the regulated BFC: 0.60, 0.58, 0.71, 0.71)")
def test_mpc_b_friction_within_table_ii(run_b):
    key, m = run_b
    assert not _over_table_ii(key, m)


@pytest.mark.xfail(strict=True, reason="issue 18 target for the MPC BFC: every contact <= 1.25x Table II "
                   "(c: RF 0.35, LF 0.24, RH 0.45, LH 0.45); measured RF 0.57, LF 0.38, RH 0.52, LH 0.90 "
                   "(the panel hand; its planned wrenches kept 0.4, slack 0: the prediction is wrong there)")
def test_mpc_c_friction_within_table_ii(run_c):
    key, m = run_c
    assert not _over_table_ii(key, m)
