"""The plant's one assembly sequence, and the bare contact plant.

`assemble_plant(builder, scenario)` adds the MultibodyPlant and SceneGraph of a
scenario: the robot, the visible supports, (the `compliant_shear` pads,) one
compliant half space per contact; finalized, collision filters applied. It is used
by the station (`loop.station.add_station`), by `make_contact_plant` (the plant
alone in a Diagram: continuous plants, a single contact's supports, the
identification experiments of `bfc_drake.identification`) and, with the pads, by
`make_shear_contact_plant`.
"""

import dataclasses as dc

from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlant, MultibodyPlantConfig
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from bfc_drake.config.schema import Scenario
from bfc_drake.plant import compliant_shear
from bfc_drake.plant.contacts import Contact
from bfc_drake.plant.environment import (
    add_contacts,
    add_supports,
    apply_collision_filters,
    scene_graph_config,
)
from bfc_drake.robot.record import Robot


def make_plant_config(scenario: Scenario) -> MultibodyPlantConfig:
    """The plant's configuration; `scenario.plant.friction_model` picks the solver.

    `stiction` and `compliant_shear`: SAP (near-rigid stiction, linear dissipation;
    the second with its pads, `plant/compliant_shear.py`). `regularized`:
    Drake's `lagged` convex approximation, regularized friction with the stiction
    tolerance and Hunt–Crossley dissipation (set per half space in `add_contacts`).
    """
    v_s = scenario.plant.resolved_stiction_tolerance()
    config = MultibodyPlantConfig(
        time_step=scenario.time_step,
        contact_model="hydroelastic_with_fallback",
        discrete_contact_approximation="sap" if v_s is None else "lagged",
        contact_surface_representation=scenario.contact_surface_representation,
    )
    if v_s is not None:
        config.stiction_tolerance = v_s
    return config


@dc.dataclass
class PlantParts:
    """What `assemble_plant` added: a finalized plant and its SceneGraph."""

    plant: MultibodyPlant
    scene_graph: SceneGraph
    robot: ModelInstanceIndex
    contacts: dict[str, Contact]  # by name, in the scenario's order
    robot_spec: Robot  # the scenario's robot, whose model `robot` is
    shear_pads: compliant_shear.ShearPads | None = None  # with the compliant_shear pads


def assemble_plant(builder: DiagramBuilder, scenario: Scenario, *, time_step: float | None = None,
                   with_supports: bool = True, shear_pads: bool | None = None,
                   shear_springs: dict | None = None,
                   pad: compliant_shear.PadConfig | None = None) -> PlantParts:
    """The plant and SceneGraph of `scenario`, in `builder`: its robot (`Scenario.robot`),
    visible supports, (shear pads,) compliant contacts; finalized, collision filters applied.

    Args:
        time_step: overrides the scenario's (0 = continuous; pads without springs).
        with_supports: add the visible floor, table and panels (`add_supports`).
        shear_pads: put each contact's patches on a `compliant_shear` pad; None = when
            `scenario.plant.friction_model` is `compliant_shear`. On a discrete plant
            the pads' desired state (0) is connected (`connect_shear_pads`).
        shear_springs, pad: the pads' springs and body (`compliant_shear.add_shear_pads`).
    """
    if shear_pads is None:
        shear_pads = scenario.plant.friction_model == "compliant_shear"
    config = make_plant_config(scenario)
    if time_step is not None:
        config.time_step = time_step
    plant, scene_graph = AddMultibodyPlant(config, scene_graph_config(), builder)
    plant.set_name("plant")
    robot_spec = scenario.robot.load()
    robot = robot_spec.add_to(plant)
    if with_supports:
        add_supports(plant, scenario)
    pads = compliant_shear.add_shear_pads(plant, scenario, shear_springs, pad) if shear_pads else None
    contacts = add_contacts(plant, scenario, patch_bodies=pads.pads if pads else None)
    plant.Finalize()
    apply_collision_filters(plant, scene_graph, robot, contacts)
    if pads is not None and plant.time_step() > 0:
        compliant_shear.connect_shear_pads(builder, plant, pads)
    return PlantParts(plant, scene_graph, robot, contacts, robot_spec, pads)


@dc.dataclass
class ContactPlant:
    """A plant with the robot, the supports and the contacts of a scenario."""

    diagram: object
    plant: object
    scene_graph: object
    robot: object
    contacts: dict[str, Contact]
    robot_spec: Robot  # the scenario's robot, whose model `robot` is
    patch_bodies: dict | None = None  # name -> body carrying the patches; None = sole/palm
    shear_pads: compliant_shear.ShearPads | None = None  # with the pads

    def patch_body(self, name: str):
        """The body that carries contact `name`'s patches (the sole/palm or its pad)."""
        if self.patch_bodies and name in self.patch_bodies:
            return self.patch_bodies[name]
        return self.plant.GetBodyByName(self.contacts[name].body)


def make_contact_plant(scenario: Scenario, time_step: float | None = None,
                       with_supports: bool = True, **options) -> ContactPlant:
    """The closed loop's plant (no controllers), optionally with another time step.

    `time_step=0` gives a continuous plant, whose contact results depend on the
    state alone. `options`: `assemble_plant`'s pad options (`shear_pads`,
    `shear_springs`, `pad`); by default the pads of `plant.friction_model:
    compliant_shear`.
    """
    builder = DiagramBuilder()
    parts = assemble_plant(builder, scenario, time_step=time_step, with_supports=with_supports, **options)
    diagram = builder.Build()
    pads = parts.shear_pads
    return ContactPlant(diagram, parts.plant, parts.scene_graph, parts.robot, parts.contacts,
                        parts.robot_spec, pads.pads if pads is not None else None, pads)


def make_shear_contact_plant(scenario: Scenario, time_step: float | None = None,
                             springs: dict[str, compliant_shear.ShearSpring] | None = None,
                             pad: compliant_shear.PadConfig | None = None, with_supports: bool = True):
    """`make_contact_plant` with the pads: (ContactPlant, ShearPads)."""
    cp = make_contact_plant(scenario, time_step=time_step, with_supports=with_supports,
                            shear_pads=True, shear_springs=springs, pad=pad)
    return cp, cp.shear_pads
