"""The environment: visible supports and one compliant half space per contact.

As docs/modelling_notes.md §9 states it: each contact is a set of open rigid
patches on the sole or palm (OBJ meshes from `models/meshes/`) pressing into its own
compliant hydroelastic half space, posed at the contact's support surface. Collision
filters restrict each half space to its own contact's patches, so each contact gets
its own Table I stiffness and damping; the visible floor, table and panel use
ordinary collision geometry and never touch the patches, so any other robot body
touching them is a fall.
"""


import numpy as np
from pydrake.geometry import (
    AddCompliantHydroelasticPropertiesForHalfSpace,
    AddRigidHydroelasticProperties,
    CollisionFilterDeclaration,
    GeometrySet,
    HalfSpace,
    Mesh,
    ProximityProperties,
    SceneGraph,
    SceneGraphConfig,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import CoulombFriction, MultibodyPlant

from bfc_drake.bfc.friction_split import min_friction_wrenches
from bfc_drake.config.schema import Scenario
from bfc_drake.plant.contacts import Contact
from bfc_drake.resources import PACKAGE_XML
from bfc_drake.robot.contact_model import (
    effective_stiffness,
    hydroelastic_parameters,
    patch_layout,
    static_normal_forces,
)
from bfc_drake.robot.posture import contact_pose_target

# The smallest static load a regularized contact's Hunt–Crossley dissipation is
# calibrated at (N): d = (c − δt·k)/f_n diverges for an unloaded contact.
MIN_CALIBRATION_LOAD = 10.0


def add_supports(plant: MultibodyPlant, scenario: Scenario) -> None:
    """Add the visible floor, table and panels (static, ordinary collision geometry).

    Static SDFormat models are welded when parsed, so each is placed by an
    `<include>` that carries its pose.
    """
    includes = []
    for sup in scenario.supports:
        xyz = " ".join(f"{v:.9g}" for v in sup.position)
        rpy = " ".join(f"{v:.12g}" for v in np.radians(sup.rpy_deg))
        includes.append(
            f"<include><uri>package://bfc_models/environment/{sup.kind}.sdf</uri>"
            f"<name>{sup.name}</name><pose>{xyz} {rpy}</pose></include>"
        )
    sdf = (
        '<?xml version="1.0"?><sdf version="1.9"><model name="supports">'
        + "".join(includes)
        + "</model></sdf>"
    )
    parser = Parser(plant)
    parser.package_map().AddPackageXml(str(PACKAGE_XML))
    parser.AddModelsFromString(sdf, "sdf")


def static_normal_loads(scenario: Scenario, mass: float, targets, loaded=None) -> np.ndarray:
    """Each contact's normal load (N) holding the robot still at `initial.com`, with the
    contact frames at `targets` (RigidTransforms, the scenario's contact order); `loaded`:
    which contacts carry (default all; the others, starting free, carry 0).

    The scenario's `split` decides it: `least_norm`, the normal parts of the least-squares
    contact wrenches (`contact_model.static_normal_forces`); `min_friction`, those of the
    least largest friction utilization (`friction_split.min_friction_wrenches`, with the
    internal_forces block's CoP margin and least normal force).
    """
    keep = np.ones(len(targets), bool) if loaded is None else np.asarray(loaded, bool)
    idx = np.flatnonzero(keep)
    targets = [targets[i] for i in idx]
    contacts = [scenario.contacts[i] for i in idx]
    com = np.asarray(scenario.initial.com, float)
    positions = [t.translation() for t in targets]
    out = np.zeros(len(keep))
    if scenario.split == "min_friction":
        fc = scenario.internal_forces
        specs = scenario.robot.load().contacts
        out[idx] = min_friction_wrenches(
            mass, com, positions, [t.rotation().matrix() for t in targets],
            [c.friction for c in contacts], [specs[c.name].half_size for c in contacts],
            cop_margin=fc.split_region_margin, min_normal_force=fc.min_normal_force)[:, 2]
    else:
        out[idx] = static_normal_forces(mass, com, positions, [t.rotation().col(2) for t in targets])
    return out


def static_contact_loads(scenario: Scenario) -> dict[str, float]:
    """Each contact's normal load in the scenario's initial stance (N), as the preload
    uses it (`static_normal_loads`, the scenario's split)."""
    cp = scenario.robot.load().make_controller_plant()
    mass = cp.CalcTotalMass(cp.CreateDefaultContext())
    targets = [contact_pose_target(c.position, c.rpy_deg) for c in scenario.contacts]
    fn = static_normal_loads(scenario, mass, targets)
    return {c.name: float(f) for c, f in zip(scenario.contacts, fn, strict=True)}


def scene_graph_config() -> SceneGraphConfig:
    """SceneGraph's configuration for every plant of the project.

    Drake's default proximity properties give every geometry without one a
    hydroelastic `resolution_hint` of 0.02 m. A geometry with a resolution hint and
    a hydroelastic modulus is also registered for deformable contact, which our
    compliant half spaces cannot take: Drake then warns "Rigid (non-deformable) half
    spaces are not currently supported for deformable contact"
    (`geometry/proximity/deformable_contact_internal.cc`). No default hint: no
    geometry here needs one (the patches are rigid meshes, the half spaces use their
    slab thickness, the rest has no hydroelastic compliance and falls back to point
    contact): the logs of short runs of every friction model are bitwise unchanged.
    """
    config = SceneGraphConfig()
    config.default_proximity_properties.resolution_hint = None
    return config


def add_contacts(
    plant: MultibodyPlant,
    scenario: Scenario,
    modulus_calibration: float = 1.0,
    patch_bodies: dict | None = None,
) -> dict[str, Contact]:
    """Register each contact's rigid patches and its own compliant half space; its
    `Contact` record, by name, in the scenario's order.

    With `plant.friction_model: regularized` each half space also gets the
    Hunt–Crossley dissipation that gives Table I's damping at the contact's static
    load (`static_contact_loads`, at least MIN_CALIBRATION_LOAD).

    `patch_bodies` gives, per contact name, the body that carries its patches (the
    pads of `compliant_shear.add_shear_pads`, whose frame is the contact frame at
    rest); by default the sole or palm link of the scenario's robot (`Scenario.robot`).
    """
    out = {}
    v_s = scenario.plant.resolved_stiction_tolerance()
    loads = static_contact_loads(scenario) if v_s is not None else {}
    robot = scenario.robot.load()
    for c in scenario.contacts:
        spec = robot.contacts[c.name]
        patches = patch_layout(spec.kind, scenario.contact_layout, spec.size)
        params = hydroelastic_parameters(
            c.stiffness,
            c.damping,
            patches,
            scenario.time_step,
            friction=c.friction,
            modulus_calibration=modulus_calibration,
            static_load=max(loads[c.name], MIN_CALIBRATION_LOAD) if v_s is not None else None,
            stiction_tolerance=v_s,
        )
        body = (patch_bodies or {}).get(c.name) or plant.GetBodyByName(spec.body)
        patch_ids = []
        for k, patch in enumerate(patches):
            props = ProximityProperties()
            AddRigidHydroelasticProperties(properties=props)
            props.AddProperty("material", "coulomb_friction", CoulombFriction(c.friction, c.friction))
            props.AddProperty("material", "relaxation_time", params.relaxation_time_patch)
            X_BP = RigidTransform([patch.offset[0], patch.offset[1], 0.0])
            patch_ids.append(
                plant.RegisterCollisionGeometry(
                    body, X_BP, Mesh(str(patch.mesh)), f"{c.name}_patch_{k}", props
                )
            )
        X_WC = contact_pose_target(c.position, c.rpy_deg)
        props = ProximityProperties()
        AddCompliantHydroelasticPropertiesForHalfSpace(
            params.slab_thickness, params.hydroelastic_modulus, props
        )
        props.AddProperty("material", "coulomb_friction", CoulombFriction(c.friction, c.friction))
        props.AddProperty("material", "relaxation_time", params.relaxation_time_half_space)
        if params.hunt_crossley_dissipation is not None:
            # Used by Drake's `lagged` model (SAP ignores it); a rigid patch against
            # this half space takes the half space's value.
            props.AddProperty("material", "hunt_crossley_dissipation", params.hunt_crossley_dissipation)
        normal = X_WC.rotation().col(2)
        X_WH = HalfSpace.MakePose(normal, X_WC.translation())
        hs_id = plant.RegisterCollisionGeometry(
            plant.world_body(), X_WH, HalfSpace(), f"{c.name}_half_space", props
        )
        stiffness = effective_stiffness(
            params, patches, scenario.time_step, scenario.contact_surface_representation
        )
        out[c.name] = Contact(
            name=c.name, kind=spec.kind, body=spec.body, frame=spec.frame, support=c.support, X_WC=X_WC,
            stiffness=stiffness, friction=c.friction, half_size=spec.half_size, params=params,
            half_space_id=hs_id, patch_ids=tuple(patch_ids),
        )
    return out


def apply_collision_filters(
    plant: MultibodyPlant,
    scene_graph: SceneGraph,
    robot_instance,
    contacts: dict[str, Contact],
) -> None:
    """Each half space sees only its own patches; patches see nothing else.

    Also filters the robot's self-collisions. Call after `plant.Finalize()`.
    """
    inspector = scene_graph.model_inspector()
    all_ids = set(inspector.GetAllGeometryIds())
    half_spaces = {g.half_space_id for g in contacts.values()}
    patches = {pid for g in contacts.values() for pid in g.patch_ids}
    robot_ids = set()
    for body_index in plant.GetBodyIndices(robot_instance):
        robot_ids.update(plant.GetCollisionGeometriesForBody(plant.get_body(body_index)))
    manager = scene_graph.collision_filter_manager()
    decl = CollisionFilterDeclaration()
    for g in contacts.values():
        others = all_ids - set(g.patch_ids) - {g.half_space_id}
        decl.ExcludeBetween(_set(g.half_space_id), _set(*others))
    decl.ExcludeBetween(_set(*patches), _set(*(all_ids - patches - half_spaces)))
    decl.ExcludeWithin(_set(*patches))  # also when they are not the robot's (shear pads)
    decl.ExcludeWithin(_set(*robot_ids))
    manager.Apply(decl)


def _set(*ids) -> GeometrySet:
    s = GeometrySet()
    for i in ids:
        s.Add(i)
    return s


def contact_normal(X_WC: RigidTransform) -> np.ndarray:
    return X_WC.rotation().col(2)
