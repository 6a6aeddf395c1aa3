"""Closed-loop outcomes in the full Drake simulation (slow: a few runs only).

The hold stabilizer keeps the robot standing on two feet (5 s) and on four
contacts (3 s); the balance-force controller survives scenario (a)'s 250 N
push. Thresholds are stated in each test; the paper's own claims that do not
reproduce here are kept as strict xfails, with the measured numbers.
"""

from pathlib import Path

import pytest

from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.simulate import run

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

pytestmark = pytest.mark.slow


def simulate(name, *overrides):
    scenario = load_scenario(SCENARIOS / f"{name}.yaml", ["record=false", *overrides])
    return run(scenario, None, progress=False)


@pytest.fixture(scope="module")
def scenario_a():
    return simulate("a_two_feet_push")


def test_hold_stands_on_two_feet_for_5_s():
    r = simulate("stand_two_feet")
    m = r.metrics
    assert m["completed"] and not m["fell"]
    assert m["duration_s"] == pytest.approx(5.0, abs=2e-3)
    assert m["com_error_max_m"] < 0.01  # the target: CoM drift under 1 cm
    for c in m["contacts"].values():
        assert not c["lost_contact"]
        assert c["cop_margin_min_m"] > 0.03


@pytest.mark.parametrize("name", ["stand_four_table", "stand_four_noncoplanar"])
def test_hold_stands_on_four_contacts_for_3_s(name):
    m = simulate(name).metrics
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["com_error_max_m"] < 0.01
    for c in m["contacts"].values():
        assert not c["lost_contact"]
        assert c["friction_ratio_max"] < 1.0  # μ = 1: no contact slides
        assert c["cop_margin_min_m"] > 0.0


def test_balance_force_controller_survives_the_push(scenario_a):
    m = scenario_a.metrics
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["num_events"] == 0  # no QP fallback, no NaN guard
    # The push moves the CoM 6–7 cm forward (capture point near the toes); it comes back.
    assert m["com_error_max_m"] < 0.10
    assert m["com_error_final_m"] < 0.01
    for c in m["contacts"].values():
        assert not c["lost_contact"]
        assert c["friction_ratio_max"] < 1.0  # below μ: the feet do not slide


@pytest.mark.xfail(strict=True, reason=(
    "Does not reproduce: during the push the CoP of both feet reaches the toe edge "
    "(margin about -0.4 mm: the feet pivot on their front patches) - see docs/results/paper_scenarios.md"))
def test_balance_force_controller_keeps_every_cop_inside_its_sole(scenario_a):
    for c in scenario_a.metrics["contacts"].values():
        assert c["cop_margin_min_m"] >= 0.0


@pytest.mark.xfail(strict=True, reason=(
    "Does not reproduce: the paper reports a friction ratio <= 0.176; here it peaks "
    "near 0.7-0.8 when the feet roll onto their toes - see docs/results/paper_scenarios.md"))
def test_balance_force_friction_ratio_as_in_paper(scenario_a):
    for c in scenario_a.metrics["contacts"].values():
        assert c["friction_ratio_max"] <= 0.176


def test_a_link_touching_the_floor_ends_the_run_as_a_fall():
    """Pushed far past its limit, with the CoM checks off, the robot falls until a link other
    than its pads touches the floor: the monitor stops the run there and names the link."""
    from bfc_drake.robot.humanoid import CONTACTS

    m = simulate("a_two_feet_push", "duration=1.2", "monitor.com_height_min=0.0", "monitor.com_error_max=100",
                 "pushes[0].force=[1500,0,0]", "pushes[0].duration=0.2").metrics
    assert m["fell"] and m["verdict"] == "fell", m["fall_reason"]
    reason = m["fall_reason"]
    assert reason.startswith("body '") and reason.endswith("' touched the environment"), reason
    body = reason.split("'")[1]
    assert body not in {c.body for c in CONTACTS.values()}, body  # not a pad's own link
    assert 0.5 < m["fall_time_s"] < 1.2 and m["duration_s"] == pytest.approx(m["fall_time_s"], abs=2e-3)


@pytest.fixture(scope="module", params=["b_four_table_push", "c_four_noncoplanar_push"])
def scenario_bc(request):
    return request.param, simulate(request.param)


def test_balance_force_controller_survives_both_pushes_on_four_contacts(scenario_bc):
    _, r = scenario_bc
    m = r.metrics
    assert m["completed"] and not m["fell"], m["fall_reason"]
    assert m["num_events"] == 0
    # Measured: 5.5 mm (b) and 3.3 mm (c) max; the hands hold the CoM against the pushes.
    assert m["com_error_max_m"] < 0.02
    assert m["com_error_final_m"] < 0.01
    for c in m["contacts"].values():
        assert not c["lost_contact"]


# Table II of the paper: the max friction ratio per contact in scenarios (b) and (c).
# The xfail allows 10 % above each value: it fails on more than reading precision.
PAPER_TABLE_II = {
    "b_four_table_push": {"RF": 0.31, "LF": 0.354, "RH": 0.372, "LH": 0.355},
    "c_four_noncoplanar_push": {"RF": 0.278, "LF": 0.193, "RH": 0.361, "LH": 0.359},
}


@pytest.mark.xfail(strict=True, reason=(
    "Does not reproduce: one hand reaches the friction limit (ratio 1.0: RH in (b), LH "
    "in (c)) and the feet peak near 0.75, against Table II's 0.19-0.37 - see "
    "docs/results/paper_scenarios.md"))
def test_balance_force_friction_ratio_as_in_table_ii(scenario_bc):
    name, r = scenario_bc
    for contact, bound in PAPER_TABLE_II[name].items():
        assert r.metrics["contacts"][contact]["friction_ratio_max"] <= bound * 1.1
