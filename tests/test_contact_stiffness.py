"""Each contact's stiffness and damping, measured in a Drake plant (bfc_drake.identify).

The normal stiffness must be what the scenario requests (Table I); the rotational
stiffness and the damping what contact_model.py predicts, since the controller's
model is built from those predictions.
"""

import dataclasses as dc
from pathlib import Path

import pytest

from bfc_drake.identify import measure_contact_damping, measure_contact_stiffness
from bfc_drake.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

# (scenario file, contact): Table I (a) feet at 3e4 N/m, a palm on a table at 2e4 N/m
# (Table I (b)), a palm on the 45° panel at 1e4 N/m (Table I (c)), near-rigid feet.
CASES = [
    ("stand_two_feet", "RF"),
    ("stand_two_feet", "LF"),
    ("stand_four_table", "RH"),
    ("stand_four_noncoplanar", "LH"),
    ("a_two_feet_push_rigid", "RF"),  # near-rigid pads, 1e6 N/m
]


@pytest.mark.parametrize("representation", ["polygon", "triangle"])
@pytest.mark.parametrize("layout", ["corners", "flat"])
@pytest.mark.parametrize("scenario_name, contact", CASES)
def test_static_stiffness(scenario_name, contact, layout, representation):
    base = load_scenario(SCENARIOS / f"{scenario_name}.yaml")
    scenario = dc.replace(base, contact_layout=layout, contact_surface_representation=representation)
    r = measure_contact_stiffness(scenario, contact)
    requested = r["requested"]["k_z"]
    measured, predicted = r["measured"], r["predicted"]
    assert measured["k_z"] == pytest.approx(requested, rel=0.02), r
    # The spring is linear from zero: the static load is k·δ.
    assert r["normal_force_n"] == pytest.approx(requested * r["depth_m"], rel=0.02), r
    assert predicted["k_z"] == pytest.approx(requested, rel=1e-9), r
    for axis in ("k_roll", "k_pitch"):
        assert measured[axis] > 0, r
        assert measured[axis] == pytest.approx(predicted[axis], rel=0.05), (axis, r)


def test_corner_feet_match_design_numbers():
    """design.md: centred corner patches give k_pitch 397.6 and k_roll 127.6 per foot."""
    r = measure_contact_stiffness(load_scenario(SCENARIOS / "stand_two_feet.yaml"), "RF")
    assert r["measured"]["k_pitch"] == pytest.approx(397.6, abs=0.5)
    assert r["measured"]["k_roll"] == pytest.approx(127.6, abs=0.5)


def test_stiffness_is_linear_in_depth():
    scenario = load_scenario(SCENARIOS / "stand_two_feet.yaml")
    a = measure_contact_stiffness(scenario, "RF", depth=0.002)
    b = measure_contact_stiffness(scenario, "RF", depth=0.02)
    for key in ("k_z", "k_roll", "k_pitch"):
        assert a["measured"][key] == pytest.approx(b["measured"][key], rel=1e-3)


def test_unknown_contact_is_an_error():
    with pytest.raises(ValueError, match="no contact 'RH'"):
        measure_contact_stiffness(load_scenario(SCENARIOS / "stand_two_feet.yaml"), "RH")


@pytest.mark.parametrize("layout", ["corners", "flat"])
def test_damping_in_sap_plant(layout):
    """Rigid robot on two feet in the 1 ms SAP plant: c = (τ + δt)·k as requested."""
    scenario = dc.replace(load_scenario(SCENARIOS / "stand_two_feet.yaml"), contact_layout=layout)
    result = measure_contact_damping(scenario)
    for name, r in result.items():
        req, meas, pred = r["requested"], r["measured"], r["predicted"]
        assert meas["k_z"] == pytest.approx(req["k_z"], rel=0.02), (name, r)
        assert meas["c_z"] == pytest.approx(req["c_z"], rel=0.02), (name, r)
        assert pred["c_z"] == pytest.approx(req["c_z"], rel=1e-9), (name, r)
        for key in ("k_roll", "k_pitch", "c_roll", "c_pitch"):
            assert meas[key] == pytest.approx(pred[key], rel=0.05), (name, key, r)
