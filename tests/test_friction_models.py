"""The plant block (`plant.friction_model`): what each model builds."""

from pathlib import Path

import pytest

from bfc_drake.config.loading import load_scenario
from bfc_drake.loop.diagram import build_diagram
from bfc_drake.plant.assembly import make_contact_plant, make_plant_config
from bfc_drake.plant.environment import static_contact_loads
from bfc_drake.robot.contact_model import hunt_crossley_dissipation

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml"))


def test_stiction_is_the_sap_plant():
    """`stiction` builds exactly the plant of every earlier result: SAP, Drake's default
    stiction tolerance, no Hunt–Crossley property on the half spaces."""
    s = load_scenario(ROOT / "scenarios" / "a_two_feet_push.yaml", ["plant.friction_model=stiction"])
    config = make_plant_config(s)
    assert config.discrete_contact_approximation == "sap"
    assert config.stiction_tolerance == pytest.approx(1e-4)  # MultibodyPlantConfig's default
    h = build_diagram(s)
    inspector = h.scene_graph.model_inspector()
    for g in h.contacts.values():
        assert g.params.hunt_crossley_dissipation is None
        props = inspector.GetProximityProperties(g.half_space_id)
        assert not props.HasProperty("material", "hunt_crossley_dissipation")


@pytest.mark.parametrize("path", SCENARIO_FILES, ids=[p.stem for p in SCENARIO_FILES])
def test_regularized_builds_on_every_scenario(path):
    """Lagged approximation with the tolerance, and each half space's d gives Table I's
    damping at its contact's static load: δt·k + d·f_n = c."""
    s = load_scenario(path, ["plant.friction_model=regularized", "plant.stiction_tolerance=2e-3"])
    config = make_plant_config(s)
    assert config.discrete_contact_approximation == "lagged"
    assert config.stiction_tolerance == pytest.approx(2e-3)
    h = make_contact_plant(s)  # the closed loop's plant, without the controllers
    loads = static_contact_loads(s)
    inspector = h.scene_graph.model_inspector()
    for c in s.contacts:
        g = h.contacts[c.name]
        d = inspector.GetProximityProperties(g.half_space_id).GetProperty(
            "material", "hunt_crossley_dissipation")
        assert d == pytest.approx(g.params.hunt_crossley_dissipation)
        f_n = max(loads[c.name], 10.0)
        assert s.time_step * c.stiffness + d * f_n == pytest.approx(c.damping, rel=1e-12)
        assert g.stiffness.linear_damping[2] == pytest.approx(c.damping, rel=1e-12)
        assert g.stiffness.creep_damping == pytest.approx(c.friction * f_n / 2e-3)


def test_paper_scenarios_default_to_regularized_and_stands_to_stiction():
    """The choice of docs/results/contacts.md ("Tangential contact models")."""
    for name in ("a_two_feet_push", "a_two_feet_push_k50", "a_two_feet_push_k70", "b_four_table_push",
                 "c_four_noncoplanar_push"):
        s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        assert s.plant.friction_model == "regularized"
        assert s.plant.resolved_stiction_tolerance() == pytest.approx(1e-4)
    for name in ("stand_two_feet", "stand_four_table", "stand_four_noncoplanar", "a_two_feet_push_rigid"):
        assert load_scenario(ROOT / "scenarios" / f"{name}.yaml").plant.friction_model == "stiction"


def test_hunt_crossley_calibration_errors():
    assert hunt_crossley_dissipation(3e4, 1e3, 1e-3, 377.0) == pytest.approx((1e3 - 30.0) / 377.0)
    with pytest.raises(ValueError, match="static load"):
        hunt_crossley_dissipation(3e4, 1e3, 1e-3, 0.0)
    with pytest.raises(ValueError, match="below what the implicit step adds"):
        hunt_crossley_dissipation(3e4, 20.0, 1e-3, 377.0)


def test_compliant_shear_keeps_the_robot_ports_and_tares_the_pads():
    """`compliant_shear` adds the pads in their own model instance: the robot's state is
    the same size, the F/T sensors tare the pad with the link, and the plant is SAP."""
    path = ROOT / "scenarios" / "stand_two_feet.yaml"
    plain = build_diagram(load_scenario(path))
    shear = build_diagram(load_scenario(path, ["plant.friction_model=compliant_shear"]))
    assert make_plant_config(load_scenario(path, ["plant.friction_model=compliant_shear"])
                             ).discrete_contact_approximation == "sap"
    assert shear.plant.HasModelInstanceNamed("shear_pads")
    assert not plain.plant.HasModelInstanceNamed("shear_pads")
    assert (shear.plant.get_state_output_port(shear.robot).size()
            == plain.plant.get_state_output_port(plain.robot).size())
    for (mg_shear, _), (mg_plain, _) in zip(shear.sensors._weight, plain.sensors._weight, strict=True):
        assert mg_shear[2] - mg_plain[2] == pytest.approx(-0.1 * 9.81)  # the 0.1 kg pad
