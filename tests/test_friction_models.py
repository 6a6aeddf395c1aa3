"""The plant block (`plant.friction_model`): what each model builds."""

from pathlib import Path

import pytest

from bfc_drake.contact_model import hunt_crossley_dissipation
from bfc_drake.diagram import build_diagram, make_plant_config
from bfc_drake.environment import static_contact_loads
from bfc_drake.identify import make_contact_plant
from bfc_drake.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
SCENARIO_FILES = sorted((ROOT / "scenarios").glob("*.yaml"))


def test_stiction_is_the_sap_plant():
    """`stiction` builds exactly the plant of every earlier result: SAP, Drake's default
    stiction tolerance, no Hunt–Crossley property on the half spaces."""
    s = load_scenario(ROOT / "scenarios" / "a_two_feet_push.yaml")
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


def test_hunt_crossley_calibration_errors():
    assert hunt_crossley_dissipation(3e4, 1e3, 1e-3, 377.0) == pytest.approx((1e3 - 30.0) / 377.0)
    with pytest.raises(ValueError, match="static load"):
        hunt_crossley_dissipation(3e4, 1e3, 1e-3, 0.0)
    with pytest.raises(ValueError, match="below what the implicit step adds"):
        hunt_crossley_dissipation(3e4, 20.0, 1e-3, 377.0)
